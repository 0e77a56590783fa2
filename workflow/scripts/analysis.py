"""Reading a results folder, and the statistics every table, figure and claim uses.

Each number of the paper's tables becomes one value per seed (a run's own measurement); we report
the mean over seeds with its 95% Student-t interval (`stats.mean_interval`), the interval method
CLAIMS.md uses: at 3 seeds a percentile bootstrap covers far less than 95%, a t interval does not.
With one seed there is no interval (nan), only the mean.

Training is counted in environment steps: each metrics line (metrics.jsonl.gz, one per episode) has the run's
cumulative ``env_steps`` at the episode's end, and the runs of one configuration end after
different numbers of episodes.
"""

from __future__ import annotations

import csv
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import stats
from pipeline import read_yaml

from clars.io import metrics_lines, metrics_path

OLD_RUN = "no env_steps: a run from before training was counted in environment steps; retrain it"


class ResultsError(ValueError):
    """A results folder that lacks a file the tables need, or holds one that is malformed."""


def _one_line(kind, err, traceback):
    """A ResultsError that reaches the top of a script (tables, figures, claims) is a problem of the
    results folder, not of the code: print its one-line message, not a traceback (exit status 1)."""
    if issubclass(kind, ResultsError):
        print(f"error: {err}", file=sys.stderr)
    else:
        sys.__excepthook__(kind, err, traceback)


sys.excepthook = _one_line


@dataclass(frozen=True)
class Estimate:
    """A mean over seeds, its interval at ``level``, and the per-seed values it came from.
    ``retake`` gives the same estimate's interval at another level (`at`): CLAIMS.md's family-wise
    rule widens a row's interval when its claim has several rows. ``regrow`` gives the interval it
    would have at another number of seeds with the same means and spreads (`with_seeds`): an
    undecided row says how many seeds would decide it."""

    mean: float
    lo: float
    hi: float
    values: tuple[float, ...] = ()
    seeds: tuple[int, ...] = ()
    level: float = stats.LEVEL
    retake: Callable[[float], Estimate] | None = field(default=None, compare=False, repr=False)
    regrow: Callable[[int], Estimate] | None = field(default=None, compare=False, repr=False)

    @property
    def n(self) -> int:
        return len(self.values)

    def at(self, level: float) -> Estimate:
        """This estimate with its interval at ``level`` (itself, for a value without an interval)."""
        return self if self.retake is None or level == self.level else self.retake(level)

    def clipped(self, low: float, high: float) -> Estimate:
        """Its interval cut to [low, high], the values the quantity can take: the truth lies inside,
        so clipping drops only impossible values and keeps the interval's coverage."""
        return replace(self, lo=min(max(self.lo, low), high), hi=max(min(self.hi, high), low))

    def with_seeds(self, n: int) -> Estimate | None:
        """This estimate as ``n`` seeds with the same means and spreads would give it (None if unknown)."""
        return None if self.regrow is None else self.regrow(n)


def mean_ci(values, seeds=(), level: float = stats.LEVEL) -> Estimate:
    """Mean over seeds and its Student-t interval (95% unless ``level``), keeping the per-seed values."""
    mean, lo, hi = stats.mean_interval(values, level)
    return Estimate(float(mean), float(lo), float(hi), tuple(float(v) for v in values), tuple(seeds), level,
                    lambda other: mean_ci(values, seeds, other))


# ---- the convergence criterion: whether a configuration's learning curve has flattened -----------
# Defined here once; learning.md (the study's probes) and CLAIMS.md (its "still learning" gate) read it.
LATE_FRACTION = 0.2  # the last fifth of a run's environment steps
# How far the fitted greedy success rate may move across that last fifth. Not 0.02 per 100000
# steps: one progress evaluation (100 tasks) has a binomial error of ~0.03-0.05, which leaves a
# 5-seed interval of a 400000-step run's late change about ±0.03 wide for a truly flat curve.
FLAT_CHANGE = 0.04
# A planning count (how many seeds would decide a row, or show a curve flat) looks this far.
MOST_SEEDS = 100


@dataclass(frozen=True)
class Slope:
    """How much a configuration's greedy success rate moved over the last ``LATE_FRACTION`` of its
    run (the fitted slope times that stretch), with its 95% interval."""

    change: float
    lo: float
    hi: float
    n_evaluations: int
    steps: float  # the stretch of environment steps it is measured over
    n_seeds: int

    @property
    def flattened(self) -> bool:
        """The interval lies inside ±FLAT_CHANGE: the curve neither rose nor fell by more than that."""
        return bool(-FLAT_CHANGE <= self.lo and self.hi <= FLAT_CHANGE)

    def seeds_to_flatten(self, most: int) -> int | None:
        """The fewest seeds, more than this fit's and at most ``most``, at which this change with its
        measured spread would have an interval inside ±FLAT_CHANGE, each new seed bringing as many
        evaluations as each has now (the slope's variance falls as 1/seeds): a planning figure, as
        CLAIMS.md's other seed counts are. None where no number would: more seeds narrow the
        interval but do not move the change, so one beyond ±FLAT_CHANGE needs a longer run."""
        if not abs(self.change) < FLAT_CHANGE:
            return None
        return next((k for k in range(self.n_seeds + 1, most + 1)
                     if abs(self.change) + self.half_width_at(k) <= FLAT_CHANGE), None)

    def half_width_at(self, seeds: int) -> float:
        """The 95% half-width this fit would have with ``seeds`` seeds like its own."""
        per_seed = self.n_evaluations / self.n_seeds
        se = (self.hi - self.lo) / 2 / float(stats.t_quantile(0.975, self.n_evaluations - self.n_seeds - 1))
        return float(stats.t_quantile(0.975, per_seed * seeds - seeds - 1)) * se * math.sqrt(self.n_seeds / seeds)

    @property
    def verdict(self) -> str:
        if self.flattened:
            return "flat"
        return "still learning" if self.lo > 0 else "falling" if self.hi < 0 else "undecided"


def late_slope(curves, total_steps: int) -> Slope:
    """Least squares over every seed's progress evaluations (``curves``: (env_steps, greedy success
    rate) per seed) in the run's last ``LATE_FRACTION``: one slope, each seed its own intercept, its
    t interval from the residuals; reported as the change across that stretch. nan with fewer than
    three evaluations per seed there."""
    columns, ys, n_seeds, stretch = [], [], len(curves), LATE_FRACTION * total_steps
    for k, (steps, rate) in enumerate(curves):
        x, y = np.asarray(steps, np.float64), np.asarray(rate, np.float64)
        late = x > (1 - LATE_FRACTION) * total_steps
        if late.sum() < 3:
            return Slope(float("nan"), float("nan"), float("nan"), 0, stretch, n_seeds)
        own = np.zeros((late.sum(), n_seeds))
        own[:, k] = 1.0
        columns.append(np.column_stack([x[late] / stretch, own]))  # slope = change across the stretch
        ys.append(y[late])
    design, y = np.vstack(columns), np.concatenate(ys)
    coef, *_ = np.linalg.lstsq(design, y, rcond=None)
    df = len(y) - design.shape[1]
    residual = y - design @ coef
    cov = residual @ residual / df * np.linalg.inv(design.T @ design)
    half = float(stats.t_quantile(0.975, df)) * float(np.sqrt(cov[0, 0]))
    return Slope(float(coef[0]), float(coef[0] - half), float(coef[0] + half), len(y), stretch, n_seeds)


def moving_average(x: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over the last ``window`` values (fewer at the start), along the last axis."""
    x = np.asarray(x, np.float64)
    csum = np.cumsum(x, axis=-1)
    out = csum.copy()
    out[..., window:] = csum[..., window:] - csum[..., :-window]
    count = np.minimum(np.arange(1, x.shape[-1] + 1), window)
    return out / count


# ---- the results folder ---------------------------------------------------------------------------


def read_benchmark(path) -> dict:
    """Wall seconds, CPU seconds and peak memory (MiB) of one job from its Snakemake benchmark TSV."""
    with open(path, encoding="utf-8") as f:
        row = next(csv.DictReader(f, delimiter="\t"))

    def number(key):
        try:
            return round(float(row[key]), 3)
        except (KeyError, TypeError, ValueError):
            return None  # "NA" where the platform cannot measure it

    return {"s": number("s"), "cpu_time": number("cpu_time"), "max_rss_mb": number("max_rss")}


class Results:
    """The per-run outputs of one results folder (runs/, eval/), read once each.

    ``config`` is the folder's effective config (``<results>/config.yaml``): which seeds, layouts
    and weights exist.
    """

    METRIC_KEYS = ("episode", "env_steps", "stage", "return_ex", "return_total", "length", "success", "w_r_in",
                   "w_r_spread", "greedy_success_rate", "curriculum_success_rate")  # the last two only at evaluations

    def __init__(self, root, config: dict | str | Path):
        self.root = Path(root)
        self.config = config if isinstance(config, dict) else read_yaml(config)
        self.seeds = list(self.config["seeds"])
        self._cache: dict = {}

    def _json(self, path: Path) -> dict:
        if path not in self._cache:
            try:
                self._cache[path] = json.loads(path.read_text(encoding="utf-8"))
            except FileNotFoundError:
                raise ResultsError(f"{path}: missing (run the pipeline, or check the results folder)") from None
            except json.JSONDecodeError as err:
                raise ResultsError(f"{path}:{err.lineno}: not valid JSON ({err.msg})") from None
        return self._cache[path]

    def run_dir(self, run_id: str, seed: int) -> Path:
        return self.root / "runs" / run_id / f"seed{seed}"

    def summary(self, run_id: str, seed: int) -> dict:
        path = self.run_dir(run_id, seed) / "summary.json"
        summary = self._json(path)
        if "env_steps" not in summary:
            raise ResultsError(f"{path}: {OLD_RUN}")
        return summary

    def train_map_entry(self, run, seed: int) -> float | None:
        """The environment step at which ``run``'s seed began training on the training map: 0 without a
        curriculum, the curriculum's change to that map otherwise (summary.json), None if it never did."""
        train_map, stages = self.config["train_map"], self.config["curriculum_stages"]
        if not run.has_curriculum or stages[0] == train_map:
            return 0.0
        changes = self.summary(run.id, seed).get("stage_changes", [])
        return next((float(c["env_steps"]) for c in changes if c["map"] == train_map), None)

    def eval(self, run_id: str, seed: int, layout: str) -> dict:
        return self._json(self.root / "eval" / run_id / f"seed{seed}" / f"{layout}.json")

    def metrics(self, run_id: str, seed: int) -> dict[str, np.ndarray]:
        """The per-episode columns of a run's metrics as arrays (nan where a line lacks the key: w_r_in
        outside ARS runs, the success rates between evaluations)."""
        path = metrics_path(self.run_dir(run_id, seed))
        if path not in self._cache:
            columns = {k: [] for k in self.METRIC_KEYS}
            maps = []
            try:
                lines = metrics_lines(path.parent)
            except FileNotFoundError:
                raise ResultsError(f"{path}: missing (run the pipeline, or check the results folder)") from None
            except ValueError as err:  # clars.io: not a readable metrics file
                raise ResultsError(str(err)) from None
            for number, line in enumerate(lines, 1):
                try:
                    record = json.loads(line)
                except json.JSONDecodeError as err:
                    raise ResultsError(f"{path}:{number}: not valid JSON ({err.msg})") from None
                if "env_steps" not in record:
                    raise ResultsError(f"{path}:{number}: {OLD_RUN}")
                for key, column in columns.items():
                    value = record.get(key)
                    column.append(np.nan if value is None else value)
                maps.append(record.get("map"))
            self._cache[path] = {k: np.asarray(v, np.float64) for k, v in columns.items()}
            self._cache[path]["map"] = np.asarray(maps, dtype=object)
        return self._cache[path]

    # ---- per-seed values ----

    def per_seed(self, run_id: str, value) -> np.ndarray:
        """``value(run_id, seed)`` for every seed, as an array in seed order."""
        return np.array([value(run_id, seed) for seed in self.seeds], np.float64)

    def estimate(self, run_id: str, value) -> Estimate:
        return mean_ci(self.per_seed(run_id, value), self.seeds)

    def eval_metric(self, key: str, layouts):
        """Per-seed value: ``key`` of the eval JSON, averaged over ``layouts`` (one layout or several)."""
        layouts = [layouts] if isinstance(layouts, str) else list(layouts)
        return lambda run_id, seed: float(np.mean([self.eval(run_id, seed, layout)[key] for layout in layouts]))

    def final_return(self, key: str = "return_ex"):
        """Per-seed value: mean ``key`` over the last ``smoothing_window`` training episodes on the
        training map (fishbone). A curriculum run that never reached it has no such episodes: nan,
        which makes any claim resting on it inconclusive, because returns on an easier map are not
        comparable with returns on fishbone."""
        window = int(self.config["smoothing_window"])
        train_map = self.config["train_map"]

        def value(run_id, seed):
            columns = self.metrics(run_id, seed)
            on_map = columns[key][columns["map"] == train_map]
            return float(np.mean(on_map[-window:])) if len(on_map) else float("nan")

        return value

    def early_return(self, fraction: float, key: str = "return_ex"):
        """Per-seed value: mean ``key`` over the episodes that ended within the first ``fraction`` of
        the run's ``total_steps`` environment steps (at least the first episode). In environment
        steps, not episodes: runs of one configuration end after different numbers of episodes."""
        budget = fraction * float(self.config["total_steps"])

        def value(run_id, seed):
            columns = self.metrics(run_id, seed)
            early = columns[key][: max(1, int(np.sum(columns["env_steps"] <= budget)))]
            return float(np.mean(early))
        return value

    def mean_return(self, key: str = "return_ex"):
        """Per-seed value: mean ``key`` over all training episodes on the training map (the area under
        its curve); nan for a curriculum run that never reached it, as in `final_return`."""
        train_map = self.config["train_map"]

        def value(run_id, seed):
            columns = self.metrics(run_id, seed)
            on_map = columns[key][columns["map"] == train_map]
            return float(np.mean(on_map)) if len(on_map) else float("nan")

        return value

    def late_slope(self, run_id: str) -> Slope:
        """The configuration's `late_slope` over its seeds: has its curve on the training map flattened?"""
        curves = []
        for seed in self.seeds:
            columns = self.metrics(run_id, seed)
            evaluated = ~np.isnan(columns["greedy_success_rate"])
            curves.append((columns["env_steps"][evaluated], columns["greedy_success_rate"][evaluated]))
        return late_slope(curves, int(self.config["total_steps"]))

    def final_w_r_spread(self):
        """Per-seed value: mean w·(r_η's spread over the actions) over the last ``smoothing_window``
        episodes; nan for a run that did not log it (ARS runs made before it was logged)."""
        window = int(self.config["smoothing_window"])

        def value(run_id, seed):
            late = self.metrics(run_id, seed)["w_r_spread"][-window:]
            return float("nan") if np.isnan(late).any() else float(np.mean(late))

        return value

    def logged(self, run_id: str, key: str) -> bool:
        """Whether every seed's metrics have ``key`` (a field newer than some pinned runs: w_r_spread)."""
        return all((~np.isnan(self.metrics(run_id, seed)[key])).any() for seed in self.seeds)

    def final_abs_w_r_in(self):
        """Per-seed value: mean |w·r_in| (episode means) over the last ``smoothing_window`` episodes."""
        window = int(self.config["smoothing_window"])
        return lambda run_id, seed: float(np.nanmean(np.abs(self.metrics(run_id, seed)["w_r_in"][-window:])))

    def per_100(self, part: str):
        """Per-seed value: seconds of ``wall[part]`` per 100 training episodes."""
        def value(run_id, seed):
            s = self.summary(run_id, seed)
            return 100.0 * float(s["wall"][part]) / max(int(s["episodes"]), 1)
        return value

    def seconds_per_100(self, run_id: str, seed: int) -> float:
        return float(self.summary(run_id, seed)["seconds_per_100_episodes"])

    def seconds_per_10k_steps(self, run_id: str, seed: int) -> float:
        """Training wall time per 10000 environment steps (all copies of the map together)."""
        s = self.summary(run_id, seed)
        return 1e4 * float(s["wall"]["total"]) / max(int(s["env_steps"]), 1)
