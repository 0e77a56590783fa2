"""Confidence intervals that keep their level at the 3-10 seeds a configuration has.

A percentile bootstrap over 3 seeds covers far less than its nominal 95% (each group has only 10
distinct resample means); t intervals, which widen with the few degrees of freedom, do not:

* `linear_combination`: Σ w_k · mean_k over independent groups with the Welch-Satterthwaite
  degrees of freedom. One group with weight 1 is the Student-t interval of a mean; (1, -1) is
  Welch's interval of a difference.
* `ratio_of_means`: mean_a / mean_b by the delta method on the log scale,
  log(mean_a / mean_b) ± t · se, se² = s_a²/(n_a·mean_a²) + s_b²/(n_b·mean_b²), Satterthwaite
  degrees of freedom; exponentiated, so the interval stays positive and is asymmetric.
* `paired_ratio`: pairs measured side by side (one repeat of a benchmark, every method once):
  the Student-t interval of the mean log ratio, exponentiated (a geometric-mean ratio).

Every function works elementwise over leading axes (one problem per leading index, seeds on the
last axis), so `coverage` can check thousands of synthetic problems at once. Given ``seeds``, each
gives the interval that groups of that many values with the same means and spreads would have
(how many seeds would decide a claim). The t quantile is scipy's.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import t as student_t

LEVEL = 0.95


def t_quantile(p: float, df) -> np.ndarray:
    """The ``p``-quantile of Student's t with ``df`` degrees of freedom (fractional, as Welch's is)."""
    return student_t.ppf(p, np.asarray(df, np.float64))


def _mean_var_n(group, seeds: int | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """Mean, sample variance and size of a group; ``seeds``: the size to take it as instead."""
    g = np.asarray(group, np.float64)
    var = g.var(axis=-1, ddof=1) if g.shape[-1] >= 2 else np.full(g.shape[:-1], np.nan)
    return g.mean(axis=-1), var, seeds or g.shape[-1]


def _t_interval(point, components, counts, level):
    """point ± t·se, se² = Σ components (one per group), Satterthwaite's df = se⁴ / Σ(c²/(n−1)).
    No spread at all gives the point itself (no seed varied); a group of one value, nan."""
    components = np.asarray(components, np.float64)
    se2 = components.sum(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        df = se2**2 / sum(c**2 / (n - 1) for c, n in zip(components, counts, strict=True))
    df = np.where(se2 > 0, df, 1.0)  # without spread any df gives a half-width of 0
    half = t_quantile((1 + level) / 2, np.maximum(np.nan_to_num(df, nan=1.0), 1.0)) * np.sqrt(se2)
    return point - half, point + half


def linear_combination(groups, weights, level: float = LEVEL, seeds: int | None = None):
    """(point, lo, hi) of Σ w_k·mean(groups[k]), the groups independent (Welch-Satterthwaite)."""
    moments = [_mean_var_n(g, seeds) for g in groups]
    point = sum(w * m for w, (m, _, _) in zip(weights, moments, strict=True))
    components = [w**2 * v / n for w, (_, v, n) in zip(weights, moments, strict=True)]
    lo, hi = _t_interval(point, components, [n for _, _, n in moments], level)
    return point, lo, hi


def mean_interval(values, level: float = LEVEL, seeds: int | None = None):
    """(mean, lo, hi): the Student-t interval of one group's mean."""
    return linear_combination([values], [1.0], level, seeds)


def ratio_of_means(a, b, level: float = LEVEL, seeds: int | None = None):
    """(ratio, lo, hi) of mean(a) / mean(b), a and b independent; nan unless both means are > 0
    (the log scale needs them positive)."""
    (ma, va, na), (mb, vb, nb) = _mean_var_n(a, seeds), _mean_var_n(b, seeds)
    with np.errstate(divide="ignore", invalid="ignore"):
        positive = (ma > 0) & (mb > 0)
        log_ratio = np.where(positive, np.log(np.where(positive, ma / mb, 1.0)), np.nan)
        components = [va / (na * ma**2), vb / (nb * mb**2)]
    lo, hi = _t_interval(log_ratio, components, [na, nb], level)
    return np.exp(log_ratio), np.exp(lo), np.exp(hi)


def paired_ratio(a, b, level: float = LEVEL, seeds: int | None = None):
    """(ratio, lo, hi) of the geometric mean of a_i / b_i over pairs i (all values > 0)."""
    point, lo, hi = mean_interval(np.log(np.asarray(a, np.float64) / np.asarray(b, np.float64)), level, seeds)
    return np.exp(point), np.exp(lo), np.exp(hi)


# ---- measured coverage ---------------------------------------------------------------------------

# Synthetic normal groups with a known answer: positive means (a ratio needs them), spreads of
# 10% and 25% of the mean, unequal as Welch's interval allows.
COVERAGE_A, COVERAGE_B = (10.0, 1.0), (8.0, 2.0)  # (mean, standard deviation)
COVERAGE_SEED = 2024


def _covered(interval, truth) -> float:
    """The fraction of problems whose interval, a (point, lo, hi) over problems, holds ``truth``."""
    _, lo, hi = interval
    return float(np.mean((lo <= truth) & (truth <= hi)))


def coverage(n_seeds: int, trials: int = 2000, seed: int = COVERAGE_SEED) -> dict[str, float]:
    """Fraction of ``trials`` synthetic problems whose 95% interval contains the true value, for a
    mean, a difference of two groups and a ratio of two groups of ``n_seeds`` values each."""
    rng = np.random.default_rng(seed)
    (mu_a, sd_a), (mu_b, sd_b) = COVERAGE_A, COVERAGE_B
    a = rng.normal(mu_a, sd_a, (trials, n_seeds))
    b = rng.normal(mu_b, sd_b, (trials, n_seeds))

    return {"mean": _covered(mean_interval(a), mu_a),
            "difference": _covered(linear_combination([a, b], [1.0, -1.0]), mu_a - mu_b),
            "ratio": _covered(ratio_of_means(a, b), mu_a / mu_b)}


# Bounded and cut-off groups shaped like the runs', where normal theory is strained. A success rate
# is the share of 300 fixed tasks solved, each seed's own success probability drawn (a beta) around
# its configuration's, near either end of [0, 1]. A count of steps to a target stops at the run's
# length (1 here): such a count is a lower bound, so CLAIMS.md makes only the one-sided claim.
BOUNDED_RATES = (0.03, 0.97, 0.93)  # a configuration near 0, one near 1, and one to difference it with
BOUNDED_SPREAD = 0.02  # the seed-to-seed standard deviation of a seed's success probability
BOUNDED_TASKS = 300
CUT_FAST, CUT_SLOW = (0.5, 0.15), (0.85, 0.15)  # true steps to the target over the run's length (mean, sd)


def bounded_coverage(n_seeds: int, trials: int = 2000, seed: int = COVERAGE_SEED) -> dict[str, float]:
    """Fraction of ``trials`` synthetic problems whose 95% interval holds the truth: the mean of
    success rates near 0 and near 1, and a difference of two near 1 (an interval clipped to the
    possible range loses no coverage, so clipping is not modelled); and for the difference
    slow − fast of step counts cut at the run's length, the fraction whose lower end is at or
    below the true difference (one-sided, 97.5% nominal)."""
    rng = np.random.default_rng(seed)

    def rates(p):
        k = p * (1 - p) / BOUNDED_SPREAD**2 - 1  # beta(p·k, (1 − p)·k) has mean p and that spread
        return rng.binomial(BOUNDED_TASKS, rng.beta(p * k, (1 - p) * k, (trials, n_seeds))) / BOUNDED_TASKS

    near_0, near_1, other = BOUNDED_RATES
    low, high, below = rates(near_0), rates(near_1), rates(other)
    fast, slow = (np.minimum(rng.normal(mu, sd, (trials, n_seeds)), 1.0) for mu, sd in (CUT_FAST, CUT_SLOW))
    _, lo, _ = linear_combination([slow, fast], [1.0, -1.0])
    return {"rate near 0": _covered(mean_interval(low), near_0),
            "rate near 1": _covered(mean_interval(high), near_1),
            "difference near 1": _covered(linear_combination([high, below], [1.0, -1.0]), near_1 - other),
            "cut counts": float(np.mean(lo <= CUT_SLOW[0] - CUT_FAST[0]))}
