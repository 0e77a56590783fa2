"""``CLAIMS.md``: every claim of the paper, the sentence it rests on, what this results folder
measured for it with a 95% t interval (`stats`), and a verdict by rules fixed in advance.

    python workflow/scripts/claims.py --results results --config results/config.yaml \\
        --out results/CLAIMS.md --csv results/tables/claims.csv

A *claim* is one assertion of the paper, quoted. It is tested by one or more *rows*, each a single
statistic oriented so that the paper says where it lies (one row per baseline of "outperforms all
baselines", one per weight of "degrades at 0.3 or 0.5"); the claim's verdict combines its rows'.
The paper's numbers are in `paper.PAPER`, the one copy tables.py uses too; where each claim is made,
its short title and its sentence are data, `workflow/claims.yaml`; the statistic and rule of each
row are built here.
"""

from __future__ import annotations

import argparse
import csv
import functools
import io
import itertools
import json
import math
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import stats
import yaml
from analysis import FLAT_CHANGE, LATE_FRACTION, MOST_SEEDS, Estimate, Results, read_benchmark
from paper import PAPER
from pipeline import (
    ABLATION_LABELS,
    BASELINES,
    LABELS,
    Run,
    ablation_runs,
    all_runs,
    ars_dqn_main,
    main_runs,
    reference_runs,
    sensitivity_runs,
    unseen_layouts,
)
from pipeline import weight_tag as tag

from clars.algos import PART_KEYS
from clars.io import atomic_write

REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE, NOT_TESTED = "reproduced", "not reproduced", "inconclusive", "not tested"
VERDICTS = (REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE, NOT_TESTED)

MIN_SEEDS = 2  # with one seed a t interval does not exist: no verdict on noise we cannot see
EQUIVALENCE_MARGIN = 0.1  # δ of "similar" claims, in units of goal_reward (the return of one success)
# The claims about ARS itself: each says whether ARS was active in the runs it rests on (`ars_activity`).
ARS_CLAIMS = ("F3-ARS", "F3-robust", "S4.1-wR", "S4.1-rin", "F4a-ARS-most", "F4a-ARS-efficiency", "F4a-ARS-final")
EQUIVALENCE_LEVEL = 0.90  # two one-sided tests at 5% each: the 90% interval inside the margin
SOLVED_SR = 0.5  # greedy success rate on the training map that counts as "converged" and as the efficiency target
NEAR_OPTIMAL_SPL = 0.9  # "close to the global optimum": SPL 1 is every task solved along a shortest path
MAGNITUDE_FACTOR = 2.0  # a magnitude claim holds within a factor of 2 of the paper's number
COMPARABLE_PERCENT = 10.0  # "comparable" times: within ±10% of each other (the paper gives no margin)
EXACT_TOLERANCE = 0.05  # a deterministic ratio within 5% of the paper's
COVERAGE_SEEDS = (3, 5, 10)  # seed counts at which CLAIMS.md reports the intervals' measured coverage
INF = math.inf
UNIT = (0.0, 1.0)  # the values a success rate or an SPL can take


# ---- verdicts ------------------------------------------------------------------------------------


def verdict_direction(est: Estimate, n_seeds: int) -> str:
    """The statistic is > 0 when the paper is right."""
    if n_seeds < MIN_SEEDS or math.isnan(est.lo):
        return INCONCLUSIVE
    if est.lo > 0:
        return REPRODUCED
    if est.hi < 0:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def verdict_within(est: Estimate, low: float, high: float, n_seeds: int) -> str:
    """Band and equivalence claims (an open side is ±inf)."""
    if n_seeds < MIN_SEEDS or math.isnan(est.lo):
        return INCONCLUSIVE
    if low <= est.lo and est.hi <= high:
        return REPRODUCED
    if est.lo > high or est.hi < low:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def verdict_differs(est: Estimate, value: float, n_seeds: int) -> str:
    """"A differs from B": an interval that contains ``value`` does not show that they are equal."""
    if n_seeds < MIN_SEEDS or math.isnan(est.lo):
        return INCONCLUSIVE
    return REPRODUCED if est.lo > value or est.hi < value else INCONCLUSIVE


def verdict_exact(value: float, target: float, tolerance: float = EXACT_TOLERANCE) -> str:
    return REPRODUCED if abs(value / target - 1.0) <= tolerance else NOT_REPRODUCED


def rejection_level(row: Row) -> float:
    """How far the row's α can shrink (as a fraction of its own) with the row still "not
    reproduced": its p-value relative to its α, found by bisection (intervals widen as α shrinks)."""
    low, high = 0.0, 1.0  # not reproduced at high, and (taken as) not at low
    for _ in range(30):
        middle = (low + high) / 2
        low, high = (low, middle) if row.judge(middle) == NOT_REPRODUCED else (middle, high)
    return high


def family_wise(rows: list[Row]) -> None:
    """Holm's step-down rule over the rows of one claim, which is "not reproduced" when any row is:
    of its m tested rows, the one with the smallest p-value must hold at α/m, the next at α/(m − 1),
    and so on, each α the row's own (5% for a 95% interval); a row "not reproduced" at its own α that
    fails its Holm level becomes inconclusive. So a claim of many rows is not rejected more often
    than one of a single row. A claim is reproduced only when every row is, which needs no
    correction (an intersection-union test)."""
    tested = [r for r in rows if r.judge is not None]
    m = len(tested)
    rejected = sorted((rejection_level(r), i) for i, r in enumerate(tested) if r.verdict == NOT_REPRODUCED)
    holding = True
    for step, (p, i) in enumerate(rejected):
        holding = holding and p <= 1.0 / (m - step)
        if not holding:
            row = tested[i]
            row.verdict = INCONCLUSIVE
            row.reason = (f"family-wise: not reproduced at its own level, but not at Holm's level over the claim's "
                          f"{m} tested rows (α/{m - step}), where its interval no longer excludes the paper's claim")


def combine(verdicts: list[str]) -> str:
    """A claim's verdict from its rows'."""
    if not verdicts or all(v == NOT_TESTED for v in verdicts):
        return NOT_TESTED
    if NOT_REPRODUCED in verdicts:
        return NOT_REPRODUCED
    if all(v == REPRODUCED for v in verdicts):
        return REPRODUCED
    return INCONCLUSIVE


VERDICT_RULES = f"""\
Each row is one statistic, oriented so that the paper's claim says where it lies, with a 95%
interval [lo, hi] over seeds (see *Intervals*).

- **Direction** ("A is better than B"; the statistic is > 0 when the paper is right):
  *reproduced* if lo > 0; *not reproduced* if hi < 0; *inconclusive* otherwise.
- **Band** (a magnitude, or a bound such as "the majority" or "only 4%"): *reproduced* if the interval
  lies inside the band, *not reproduced* if it lies wholly outside, *inconclusive* otherwise.
  A magnitude's band is [x/{MAGNITUDE_FACTOR:g}, {MAGNITUDE_FACTOR:g}x] around the paper's number x.
- **Equivalence** ("A and B are similar"): two one-sided tests at 5% each, i.e. the
  {EQUIVALENCE_LEVEL:.0%} interval of the difference inside a band ±δ around 0, δ = {EQUIVALENCE_MARGIN} ×
  goal_reward (a tenth of one success's reward).
- **Differs** ("A and B differ"): *reproduced* if the interval excludes "no difference"; otherwise
  *inconclusive* (an interval that contains it does not show that they are equal).
- **Exact** (a deterministic quantity, no interval): *reproduced* if within {EXACT_TOLERANCE:.0%} of the
  paper's value, else *not reproduced*.
- **Not tested**: a hypothesis of the paper, a quantity that depends on the machine, or one this
  pipeline does not measure; the row says which, and shows what we measured, if anything.

A row is *inconclusive*, whatever its interval, when:

1. it has fewer than {MIN_SEEDS} seeds;
2. **curriculum incomplete**: it is about the training map of a curriculum run (CLARS-DQN or one
   of its curriculum ablations: its final model's SR, APL or SPL, its final return or stability,
   the steps until it solves the map), or about one of its stages, and some seed's curriculum never
   reached that map or stage: evaluating on fishbone a model that trained only on easier maps does
   not test the method;
3. **not converged**: it states that runs are similar, robust or stable, and one of the
   configurations it compares has not converged (below): two runs that never learned the task are
   trivially similar;
4. **target not reached**: it counts environment steps until a target and a run never reached it.
   Such a run counts as its whole length, a lower bound of its true count, so the bound can only
   favour the configuration claimed slower: *reproduced* needs every run of the configuration
   claimed faster to reach the target, *not reproduced* every run of the other one. Where runs of
   only one side were cut off, the row shows the measured difference as the one-sided bound it is
   ("≤ x steps" or "≥ x steps"), without an interval;
5. **still learning**: it compares configurations' end-of-training level (a final return, SR, APL
   or SPL on any layout) and one of them has not flattened: the change of its greedy SR on the
   training map across the last {LATE_FRACTION:.0%} of its run (a least-squares line through all
   seeds' progress evaluations there, each seed its own intercept) has a 95% interval not inside
   ±{FLAT_CHANGE:g} (`analysis.late_slope`, the criterion learning.md uses too). A level measured
   while a curve still moves is not the level the method converges to.

A row whose interval is too wide to decide it says which way its mean leans, and, like a row whose
readings disagree, how many seeds per configuration (benchmark repeats, for a benchmark row) would
decide it if the means and spreads stayed as measured: the fewest, up to {MOST_SEEDS}, at which the
interval of every reading would reach one verdict. It is a planning figure, not a result: the next
seeds' spread will differ. A row that rules 1-5 keep undecided says which way it leans as measured:
where its interval lies (which a flattened curve could still move), or that it is too wide and where
its mean lies. One that rule 5 keeps undecided also says how many seeds would show that curve flat
at its measured change and spread, the same planning figure; none can where the measured change
itself lies beyond ±{FLAT_CHANGE:g}: that curve needs a longer run.

Where the paper's unit is ambiguous ("improves the success rate by 12%": percentage points or
relative?) the row has both readings, each with "paper in CI"; the row is decided only if the
readings agree (a reading that is undefined, such as a relative gain over 0, is left out).

A **claim** is *reproduced* if every row is, *not reproduced* if any row is, *not tested* if every
row is, and *inconclusive* otherwise. The verdict concerns the claim's direction or form; where the
paper gives a number, "paper in CI" says whether our interval contains it.

**Several rows per claim (family-wise).** "Not reproduced if any row is" would reject a true claim
of m rows up to m times as often as one of a single row, so the rows of one claim that would be
*not reproduced* pass Holm's step-down rule: ordered by p-value (each row's α its own: 5%, or
10% for an equivalence row), the first must hold at α/m, the next at α/(m − 1), and so on, stopping
at the first that fails; m counts the claim's rows that test something (not gated, not exact, not
"not tested"). A row that fails becomes *inconclusive* ("family-wise"). *Reproduced* needs every
row at its own level, which already holds the claim to 5% (an intersection-union test).
"""


# ---- claims and their rows -------------------------------------------------------------------------


@dataclass(frozen=True)
class Reading:
    """One reading of a row's number, in one unit, with the paper's value in that unit."""

    name: str  # "" for the only reading; "pp", "relative", ... where there are two
    unit: str  # pp | % (a signed change) | share (of a whole, %) | return | ratio | steps | s | SPL
    estimate: Estimate
    paper: float | None = None
    bound: str = ""  # "≤" or "≥": the mean is a one-sided bound (counts cut off at a run's end), not an estimate

    @property
    def paper_in_ci(self) -> bool | None:
        if self.paper is None or math.isnan(self.estimate.lo) or self.bound:
            return None
        return self.estimate.lo <= self.paper <= self.estimate.hi


@dataclass
class Row:
    id: str
    statistic: str  # what we compute, in words
    kind: str  # direction | band | equivalence | differs | exact | not tested
    readings: list[Reading]
    verdict: str
    reason: str = ""  # why: "<cause>: <detail>" where inconclusive or not tested; where decided, what decided it
    # The row's verdict with every interval widened: α → factor·α (`family_wise`); None for a row
    # that tests nothing (gated, exact, not tested).
    judge: Callable[[float], str] | None = field(default=None, compare=False, repr=False)

    @property
    def estimate(self) -> Estimate:
        return self.readings[0].estimate

    @property
    def paper(self) -> float | None:
        return self.readings[0].paper

    @property
    def paper_in_ci(self) -> bool | None:
        return self.in_ci(self.readings[0])

    def in_ci(self, reading: Reading) -> bool | None:
        """Whether the paper's value lies in the interval; none for an exact row (its verdict is that
        comparison) or an untested one."""
        return None if self.kind in ("exact", NOT_TESTED) else reading.paper_in_ci

    @property
    def cause(self) -> str:
        return self.reason.split(":")[0]


@dataclass
class Claim:
    id: str
    part: str  # the part of the paper, a heading of CLAIMS.md
    source: str  # where in the paper
    title: str  # the claim in a few words
    quote: str  # the paper's sentence(s), verbatim
    rows: list[Row] = field(default_factory=list)
    note: str = ""  # how we read it, where that needs saying

    @property
    def verdict(self) -> str:
        return combine([r.verdict for r in self.rows])

    @property
    def causes(self) -> str:
        """Why the rows that decide nothing decide nothing, each cause once."""
        open_ = [r.cause for r in self.rows if r.verdict in (INCONCLUSIVE, NOT_TESTED) and r.reason]
        return "; ".join(dict.fromkeys(open_))


# The paper's side of every claim (where, in a few words, its sentence verbatim), as data.
PAPER_CLAIMS = Path(__file__).resolve().parents[1] / "claims.yaml"


@functools.cache
def paper_claims() -> dict[str, dict]:
    return yaml.safe_load(PAPER_CLAIMS.read_text(encoding="utf-8"))


def claim(id_: str, part: str, rows: list[Row], note: str = "") -> Claim:
    """Claim ``id_`` as workflow/claims.yaml quotes it, judged by ``rows`` (a heading ``part`` of CLAIMS.md)."""
    text = paper_claims()[id_]
    return Claim(id_, part, text["source"], text["title"], text["quote"], rows, note)


# The time units of the cost claims: the paper's (episodes, whose length depends on the policy) and
# the pipeline's clock (environment steps, the same work per step for every method).
BENCH_UNITS = {"per 1000 env steps": ("env_steps", 1000), "per 100 episodes": ("episodes", 100)}


def bench_seconds(run: dict, unit: str, part: str = "total") -> float:
    """Seconds of ``part`` of a ``clars bench`` run's wall time per ``unit``."""
    count, per = BENCH_UNITS[unit]
    return per * float(run["wall"][part]) / max(int(run[count]), 1)


def estimate(statistic: Callable, *args, transform: Callable = lambda x: x, level: float = stats.LEVEL,
             seeds: int | None = None, bounds: tuple[float, float] = (-INF, INF)) -> Estimate:
    """An Estimate of ``transform`` of ``statistic(*args, level=level, seeds=seeds)``, a (point, lo,
    hi) of workflow/scripts/stats.py; a decreasing transform swaps the ends; the interval is clipped
    to ``bounds``, the values the quantity can take (the truth lies inside, so no coverage is lost).
    It can be re-taken at another level (`Estimate.at`), as the family-wise rule does, and at
    another number of seeds (`Estimate.with_seeds`)."""
    point, a, b = (float(transform(float(x))) for x in statistic(*args, level=level, seeds=seeds))
    return Estimate(point, min(a, b), max(a, b), level=level,
                    retake=lambda other: estimate(statistic, *args, transform=transform, level=other, seeds=seeds,
                                                  bounds=bounds),
                    regrow=lambda n: estimate(statistic, *args, transform=transform, level=level, seeds=n,
                                              bounds=bounds)).clipped(*bounds)


NAN = Estimate(float("nan"), float("nan"), float("nan"))
# Said wherever CLAIMS.md shows a benchmark time, so that a reader comparing it with Tables 4-5 knows why they differ.
TABLES_TIMING = ("Tables 4 and 5 show another measure of the same times, the pipeline's own training jobs (sharing "
                 "the machine), so their numbers need not match these.")
BENCH_NOTE = ("Measured by `clars bench` (benchmarks/bench.json: every method once per repeat, side by side on one "
              "machine), paired by repeat; two readings, per 1000 env steps (the same work per step for every method) "
              "and per 100 episodes (the paper's unit, whose length depends on the policy). " + TABLES_TIMING)


# ---- the claims ------------------------------------------------------------------------------------


class Claims:
    """Builds the claims from a results folder."""

    def __init__(self, res: Results):
        self.res, self.cfg = res, res.config
        self.main = main_runs(self.cfg)
        self.ablation = ablation_runs(self.cfg)
        self.sensitivity = sensitivity_runs(self.cfg)
        self.train_map, self.unseen = self.cfg["train_map"], unseen_layouts(self.cfg)
        self.delta = EQUIVALENCE_MARGIN * float(self.cfg["goal_reward"])
        self.n_seeds = len(res.seeds)
        self._bench: dict | None = None

    # ---- what a run measured, per seed ----

    def values(self, run, value) -> np.ndarray:
        return self.res.per_seed(run.id, value)

    def sr(self, layouts):
        return self.res.eval_metric("success_rate", layouts)

    def apl(self, layouts):
        return self.res.eval_metric("average_path_length", layouts)

    def greedy_curve(self, run_id: str, seed: int) -> tuple[np.ndarray, np.ndarray]:
        """(env_steps, greedy success rate on the training map) at each evaluation in metrics.jsonl.gz."""
        columns = self.res.metrics(run_id, seed)
        at_evaluation = ~np.isnan(columns["greedy_success_rate"])
        return columns["env_steps"][at_evaluation], columns["greedy_success_rate"][at_evaluation]

    def has_greedy_curves(self, runs) -> bool:
        return all(len(self.greedy_curve(run.id, seed)[0]) for run in runs for seed in self.res.seeds)

    def run_length(self, run_id: str, seed: int) -> float:
        return float(self.res.summary(run_id, seed)["env_steps"])

    def stage_entries(self, run_id: str, seed: int) -> dict[int, float]:
        """Env steps at which each curriculum stage began (stage 1 at 0), from summary.json."""
        entries = {1: 0.0}
        for change in self.res.summary(run_id, seed).get("stage_changes", []):
            entries[int(change["stage"])] = float(change["env_steps"])
        return entries

    def reached_train_map(self, run, seed: int) -> bool:
        return self.res.train_map_entry(run, seed) is not None

    def converged(self, run, seed: int) -> bool:
        return self.res.eval(run.id, seed, self.train_map)["success_rate"] >= SOLVED_SR

    def steps_to(self, run_id: str, seed: int, target: float, start: float = 0.0) -> tuple[float, bool]:
        """(env steps from ``start`` until the greedy SR on the training map first reaches
        ``target``, reached); a run that never does counts as its remaining length (censored)."""
        steps, rates = self.greedy_curve(run_id, seed)
        hits = steps[(rates >= target) & (steps >= start)]
        if len(hits):
            return float(hits[0]) - start, True
        return self.run_length(run_id, seed) - start, False

    # ---- the controlled measurements: clars bench and Snakemake's job benchmarks ----

    @property
    def bench_path(self):  # written by `clars bench --out <results>/benchmarks`, not by the pipeline
        return self.res.root / "benchmarks" / "bench.json"

    def bench(self) -> dict:
        """bench.json's content, {} where there is none."""
        if self._bench is None:
            self._bench = json.loads(self.bench_path.read_text(encoding="utf-8")) if self.bench_path.exists() else {}
        return self._bench

    def bench_other_ars(self) -> dict[str, tuple]:
        """The ARS keys whose value the benchmark ran with differs from the runs' (benchmark's, runs'):
        a timing of another ARS says nothing of these runs' ARS-DQN."""
        timed = self.bench().get("settings", {}).get("config", {})
        return {k: (timed[k], self.res.config.get(k)) for k in PART_KEYS["ars"]
                if k in timed and timed[k] != self.res.config.get(k)}

    def bench_runs(self, method: str) -> dict[int, dict] | None:
        """The repeats of ``clars bench`` for ``method``, by seed (every method ran once per repeat,
        side by side); None without a benchmark of per-run wall times in this folder, and for a method
        with ARS where the benchmark timed another ARS than the runs'."""
        if method not in BASELINES and self.bench_other_ars():
            return None
        runs = self.bench().get("methods", {}).get(method, {}).get("runs")
        if not runs or not all({"wall", "env_steps", "episodes"} <= set(r) for r in runs):
            return None  # absent, or an older clars bench that kept no per-run wall times
        return {int(r["seed"]): r for r in runs}

    def bench_pairs(self, a: str, b: str, unit: str, part: str = "total") -> tuple[np.ndarray, np.ndarray] | None:
        """Seconds of ``part`` per ``unit`` (BENCH_UNITS) of the repeats both methods ran, paired by repeat."""
        runs_a, runs_b = self.bench_runs(a), self.bench_runs(b)
        if runs_a is None or runs_b is None:
            return None
        seeds = sorted(runs_a.keys() & runs_b.keys())
        return tuple(np.array([bench_seconds(runs[s], unit, part) for s in seeds]) for runs in (runs_a, runs_b))

    def peak_memory_mib(self, run_id: str, seed: int) -> float | None:
        """The training job's peak resident memory (Snakemake's benchmark file, max_rss in MiB)."""
        path = self.res.root / "benchmarks" / "train" / run_id / f"seed{seed}.tsv"
        return read_benchmark(path)["max_rss_mb"] if path.exists() else None

    # ---- estimates ----

    def difference(self, runs, value, weights=(1.0, -1.0), scale: float = 1.0, within=None) -> Estimate:
        """Σ w_k · mean over seeds of ``value`` for run k, Welch-Satterthwaite interval. ``within``:
        the range every value lies in (a rate's [0, 1]); the sum can only lie in the range it makes,
        so the interval is clipped to that."""
        groups = [self.values(run, value) for run in runs]
        if any(np.isnan(g).any() for g in groups):
            return NAN  # a final return of a curriculum run that never reached the training map
        bounds = (-INF, INF)
        if within is not None:
            low, high = within
            bounds = (scale * sum(w * (low if w > 0 else high) for w in weights),
                      scale * sum(w * (high if w > 0 else low) for w in weights))
        return estimate(stats.linear_combination, groups, weights, transform=lambda x: scale * x, bounds=bounds)

    def ratio(self, run_a, run_b, value, transform: Callable = lambda r: r) -> Estimate:
        a, b = self.values(run_a, value), self.values(run_b, value)
        return estimate(stats.ratio_of_means, a, b, transform=transform)

    # ---- rows ----

    def gates(self, *, outcome_of=(), final=(), converged=(), seeds=None) -> str:
        """The first reason a row cannot be decided (rules 1-5), or ''. ``outcome_of``: runs whose
        outcome on the training map the row measures; ``final``: runs whose end-of-training level it
        compares (their curves must have flattened); ``converged``: runs it calls similar or stable."""
        seeds = self.res.seeds if seeds is None else seeds
        if len(seeds) < MIN_SEEDS:
            return f"too few seeds: {len(seeds)} (at least {MIN_SEEDS})"
        for run in outcome_of:
            if run.has_curriculum:
                done = sum(self.reached_train_map(run, s) for s in seeds)
                if done < len(seeds):
                    return (f"curriculum incomplete: {self.label(run)} reached {self.train_map} in "
                            f"{done}/{len(seeds)} seeds")
        for run in converged:
            done = sum(self.converged(run, s) for s in seeds)
            if done < len(seeds):
                return (f"not converged: {self.label(run)} has greedy SR ≥ {SOLVED_SR:.0%} on {self.train_map} "
                        f"in {done}/{len(seeds)} seeds")
        for run in dict.fromkeys(final):
            slope = self.res.late_slope(run.id)
            if not slope.flattened:
                cause = "still learning" if slope.verdict == "still learning" else "not shown flat"
                more = slope.seeds_to_flatten(MOST_SEEDS)
                if more:
                    plan = f"at its measured change and spread {more} seeds would show it flat"
                elif abs(slope.change) >= FLAT_CHANGE:
                    plan = "its measured change itself lies beyond that, which more seeds cannot flatten"
                else:
                    plan = f"at its measured change and spread no number of seeds up to {MOST_SEEDS} would show it flat"
                return (f"{cause}: {self.label(run)}'s greedy SR on {self.train_map} moved "
                        f"{slope.change:+.3f} [{slope.lo:+.3f}, {slope.hi:+.3f}] over the last {slope.steps:,.0f} "
                        f"steps of its run, not inside ±{FLAT_CHANGE:g}; {plan}")
        return ""

    def label(self, run) -> str:
        """The configuration's name in the paper's words (a run id where it has none)."""
        for method, r in self.main.items():
            if r == run:
                return LABELS[method]
        for role in ("no_ars", "no_per"):
            if self.ablation[role] == run:
                return ABLATION_LABELS[role]
        if run.method == "clars_dqn" and not run.has_curriculum:
            return f"ARS-DQN w={tag(dict(run.sets)['ars_weight'])}"
        if run.method == "iddqn":
            return f"IDDQN w={tag(dict(run.sets)['iddqn_weight'])}"
        return LABELS.get(run.id, run.id)  # a reference method (not in the paper) by its own label

    def row(self, id_, statistic, kind, readings, gate="", bounds=(-INF, INF), no_difference=0.0,
            n_seeds=None) -> Row:
        """A row judged by ``kind`` (rules above), unless ``gate`` names why it cannot be. ``n_seeds``:
        the values per group where they are not the pipeline's seeds (benchmark repeats)."""
        n = self.n_seeds if n_seeds is None else n_seeds

        def verdicts_of(estimates, count: int) -> list[str]:
            verdicts = []
            for est in estimates:
                if math.isnan(est.lo):
                    continue
                if kind == "direction":
                    verdicts.append(verdict_direction(est, count))
                elif kind in ("band", "equivalence"):
                    verdicts.append(verdict_within(est, *bounds, count))
                elif kind == "differs":
                    verdicts.append(verdict_differs(est, no_difference, count))
            return verdicts

        def verdicts_at(factor: float) -> list[str]:  # each reading's verdict, its α times factor
            return verdicts_of([r.estimate.at(1.0 - factor * (1.0 - r.estimate.level)) for r in readings], n)

        def judge(factor: float) -> str:
            verdicts = verdicts_at(factor)
            return verdicts[0] if len(set(verdicts)) == 1 else INCONCLUSIVE

        def count_to_decide() -> str:
            """The fewest seeds (repeats) at which every reading, with its measured means and spreads,
            would reach one verdict."""
            what = "seeds per configuration" if n_seeds is None else "benchmark repeats"
            if any(r.estimate.regrow is None for r in readings):
                return ""
            for more in range(n + 1, MOST_SEEDS + 1):
                verdicts = verdicts_of([r.estimate.with_seeds(more) for r in readings], more)
                if len(set(verdicts)) == 1 and verdicts[0] != INCONCLUSIVE:
                    return f"; at the measured means and spreads {more} {what} would decide it"
            return f"; at the measured means and spreads no number of {what} up to {MOST_SEEDS} would decide it"

        verdicts = verdicts_at(1.0)
        if gate:
            return Row(id_, statistic, kind, readings, INCONCLUSIVE,
                       gate + self.leaning(kind, verdicts, readings, bounds, no_difference))
        if not verdicts:
            return Row(id_, statistic, kind, readings, INCONCLUSIVE,
                       "interval undefined: a ratio over a mean ≤ 0, or too few values")
        if len(set(verdicts)) > 1:
            return Row(id_, statistic, kind, readings, INCONCLUSIVE,
                       "readings disagree: " + " vs ".join(verdicts) + count_to_decide(), judge=judge)
        verdict = verdicts[0]
        if verdict != INCONCLUSIVE:
            reason = self.decided(kind, verdict, len(readings), no_difference)
            return Row(id_, statistic, kind, readings, verdict, reason, judge=judge)
        edge = {"direction": "0", "differs": f"{no_difference:g}"}.get(kind, "an edge of the band")
        return Row(id_, statistic, kind, readings, verdict,
                   f"interval too wide: it contains {edge}; "
                   f"{self.lean(kind, readings[0].estimate, bounds, no_difference)}{count_to_decide()}", judge=judge)

    @staticmethod
    def decided(kind, verdict: str, n_readings: int, no_difference: float) -> str:
        """Why a decided row is decided: where its interval lies (each reading's, where it has several)."""
        where = {("direction", REPRODUCED): "above 0", ("direction", NOT_REPRODUCED): "below 0",
                 ("differs", REPRODUCED): f"clear of {no_difference:g}", ("band", REPRODUCED): "inside the band",
                 ("band", NOT_REPRODUCED): "wholly outside the band", ("equivalence", REPRODUCED): "inside ±δ",
                 ("equivalence", NOT_REPRODUCED): "wholly outside ±δ"}[kind, verdict]
        whose = "each reading's interval" if n_readings > 1 else "the interval"
        return f"{whose} lies {where}"

    @classmethod
    def leaning(cls, kind, verdicts: list[str], readings, bounds, no_difference: float) -> str:
        """Which way a row that a gate keeps undecided leans, as measured ('' where its readings are
        undefined or one-sided bounds, whose intervals say nothing)."""
        if not verdicts or any(r.bound for r in readings):
            return ""
        if len(set(verdicts)) > 1:
            return "; as measured, its readings disagree"
        if verdicts[0] == INCONCLUSIVE:
            return (f"; as measured, the interval is too wide to decide and "
                    f"{cls.lean(kind, readings[0].estimate, bounds, no_difference)}")
        side = "the paper's way" if verdicts[0] == REPRODUCED else "against the paper"
        return f"; as measured, {cls.decided(kind, verdicts[0], len(readings), no_difference)}: {side}"

    @staticmethod
    def lean(kind, est: Estimate, bounds, no_difference: float) -> str:
        """Which way an undecided row's point estimate lies."""
        if kind == "direction":
            return "the mean favours the paper" if est.mean > 0 else "the mean goes against the paper"
        if kind == "differs":
            return f"the mean is {'above' if est.mean > no_difference else 'below'} {no_difference:g}"
        inside = bounds[0] <= est.mean <= bounds[1]
        return "the mean lies inside the band" if inside else "the mean lies outside the band"

    def equivalence_row(self, id_, statistic, run_a, run_b, value, gate) -> Row:
        """"A and B are similar", by two one-sided tests at 5% each: the 90% interval of mean(A) −
        mean(B) inside ±δ."""
        a, b = self.values(run_a, value), self.values(run_b, value)
        if np.isnan(a).any() or np.isnan(b).any():
            est = NAN
        else:
            est = estimate(stats.linear_combination, [a, b], [1.0, -1.0], level=EQUIVALENCE_LEVEL)
        return self.row(id_, f"{statistic}, 90% interval within ±δ = {self.delta:g} (two one-sided tests)",
                        "equivalence", [Reading("", "return", est)], gate, (-self.delta, self.delta))

    def not_tested(self, id_, statistic, reason, readings=()) -> Row:
        return Row(id_, statistic, NOT_TESTED, list(readings) or [Reading("", "", NAN)], NOT_TESTED, reason)

    def steps_row(self, id_, statistic, faster, slower, start_stage: int | None = None) -> Row:
        """"``faster`` reaches the target in fewer env steps than ``slower``": steps(slower) −
        steps(faster), rule 4 for runs that never reach it. ``start_stage``: count from the start
        of that curriculum stage (exits of earlier stages by the curriculum, the last by SOLVED_SR)."""
        if not self.has_greedy_curves([faster, slower]):
            return self.not_tested(id_, statistic, "no data: metrics.jsonl.gz has no greedy_success_rate evaluations")
        counts, reached = {}, {}
        for run in (slower, faster):
            per_seed = [self.stage_steps(run, s, start_stage) if start_stage else self.steps_to(run.id, s, SOLVED_SR)
                        for s in self.res.seeds]
            counts[run] = np.array([n for n, _ in per_seed], np.float64)
            reached[run] = [hit for _, hit in per_seed]
        gate = self.gates(outcome_of=() if start_stage else (faster, slower))
        for run in (faster, slower):
            entered = int(np.sum(~np.isnan(counts[run])))
            if not gate and entered < self.n_seeds:
                gate = (f"curriculum incomplete: {self.label(run)} reached stage {start_stage} "
                        f"({self.cfg['curriculum_stages'][start_stage - 1]}) in {entered}/{self.n_seeds} seeds")
        return self.target_row(id_, statistic, faster, slower, counts, reached, "steps", gate)

    def target_row(self, id_, statistic, faster, slower, counts, reached, unit, gate) -> Row:
        """"``faster`` gets to the target first": count(slower) − count(faster) over seeds (``counts``
        per run, one per seed, nan where a seed never started counting; ``reached`` per run and seed),
        rule 4 for runs that never got there."""
        complete = not any(np.isnan(c).any() for c in counts.values())
        est = estimate(stats.linear_combination, [counts[slower], counts[faster]], [1.0, -1.0]) if complete else NAN
        # A run that never got there counts as its length, less than its true count: with only the
        # faster side cut off the difference can only be smaller than measured (≤), with only the
        # slower side larger (≥); with both, neither.
        cut = {run: not all(reached[run]) for run in (faster, slower)}
        bound = {(True, False): "≤", (False, True): "≥"}.get((cut[faster], cut[slower]), "")
        row = self.row(id_, statistic, "direction", [Reading("", unit, est, bound=bound)], gate)
        if gate:
            return row
        def reached_in(run) -> str:
            return f"{self.label(run)} reached it in {sum(reached[run])}/{self.n_seeds} seeds"

        missed = "; ".join(reached_in(run) for run in (faster, slower) if cut[run])
        if not any(reached[faster]) and not any(reached[slower]):
            row.verdict, row.reason = INCONCLUSIVE, "target not reached: by no run of either configuration"
        elif row.verdict != INCONCLUSIVE:
            needed = faster if row.verdict == REPRODUCED else slower  # the side whose bound could overturn it
            if not all(reached[needed]):
                row.verdict, row.reason = INCONCLUSIVE, f"target not reached: {reached_in(needed)}"
            elif missed:  # the side cut off can only move the true difference further the same way
                row.reason += (f", counting the runs that never got there as their length ({missed}): their true "
                               "counts are longer, which moves the difference further the same way")
        elif missed:  # an interval around a bound says nothing: the bound's side is what is known
            row.reason = f"target not reached: {missed}"
        return row

    def stage_steps(self, run, seed: int, stage: int) -> tuple[float, bool]:
        """(env steps spent on curriculum ``stage`` until passing it, passed); nan if never entered.
        The last stage has no exit: it is passed when the greedy SR first reaches SOLVED_SR."""
        entries = self.stage_entries(run.id, seed)
        if stage not in entries:
            return float("nan"), False
        if stage + 1 in entries:
            return entries[stage + 1] - entries[stage], True
        if stage == len(self.cfg["curriculum_stages"]):
            return self.steps_to(run.id, seed, SOLVED_SR, start=entries[stage])
        return self.run_length(run.id, seed) - entries[stage], False

    # ---- §4.1: CLARS-DQN against the baselines ----

    def best_baseline(self, layouts) -> str:
        """The one rule for "the best-performing baseline": the highest mean success rate on the
        environment compared, chosen on the point estimate."""
        return max(BASELINES, key=lambda m: self.values(self.main[m], self.sr(layouts)).mean())

    def versus_best(self, tag_, layouts, where, paper) -> list[Row]:
        best = self.best_baseline(layouts)
        clars, other = self.main["clars_dqn"], self.main[best]
        gate = self.gates(outcome_of=[clars], final=[clars, other])
        sr_pp = self.difference([clars, other], self.sr(layouts), scale=100.0, within=UNIT)
        sr_rel = self.ratio(clars, other, self.sr(layouts), lambda r: 100.0 * (r - 1.0))
        apl = self.ratio(clars, other, self.apl(layouts), lambda r: 100.0 * (1.0 - r))
        return [
            self.row(f"{tag_}-SR", f"SR(CLARS-DQN) − SR({LABELS[best]}) on {where}, percentage points; relative: "
                     f"SR(CLARS-DQN) / SR({LABELS[best]}) − 1", "direction",
                     [Reading("pp", "pp", sr_pp, paper["sr"]), Reading("relative", "%", sr_rel, paper["sr"])], gate),
            self.row(f"{tag_}-APL", f"1 − APL(CLARS-DQN) / APL({LABELS[best]}) on {where}, % (APL is in steps: "
                     "its % can only be relative)", "direction", [Reading("", "%", apl, paper["apl"])], gate),
        ]

    def performance(self) -> list[Claim]:
        part = "§4.1 CLARS-DQN against the baselines (Tables 2-3, Figure 2)"
        final = self.res.final_return()
        clars = self.main["clars_dqn"]
        shaping = [m for m in BASELINES if m != "dqn"]
        claims = [
            claim("T2", part,
                  self.versus_best("T2", self.train_map, self.train_map, PAPER["improvement_training"])),
            claim("T3", part,
                  self.versus_best("T3", self.unseen, f"the mean of {len(self.unseen)} unseen layouts",
                                   PAPER["improvement_unseen"])),
            claim("S4.1-inference", part, self.inference()),
            claim("F2-shaping", part,
                  [self.row(f"F2-shaping-{m}", f"final return({LABELS[m]}) − final return(DQN)", "direction",
                            [Reading("", "return", self.difference([self.main[m], self.main["dqn"]], final))],
                            self.gates(final=[self.main[m], self.main["dqn"]])) for m in shaping]),
            claim("F2-shaping-efficiency", part,
                  [self.steps_row(f"F2-shaping-efficiency-{m}", f"env steps to greedy SR ≥ {SOLVED_SR:.0%} on "
                                  f"{self.train_map}, DQN − {LABELS[m]}", self.main[m], self.main["dqn"])
                   for m in shaping]),
            claim("F2-DQN-poor", part,
                  [self.not_tested("F2-DQN-poor", f"DQN's final greedy SR on {self.train_map}",
                                   "no level given: \"poorly\" names no success rate or return to test against; "
                                   "DQN against the shaping baselines is F2-shaping",
                                   [Reading("", "pp", self.difference([self.main["dqn"]], self.sr(self.train_map),
                                                                      weights=(1.0,), scale=100.0, within=UNIT))])]),
            claim("F2-EPPE", part,
                  [*(self.row(f"F2-EPPE-{m}", f"final return({LABELS[m]}) − final return(EPPE-DQN)", "direction",
                              [Reading("", "return", self.difference([self.main[m], self.main["eppe_dqn"]], final))],
                              self.gates(final=[self.main[m], self.main["eppe_dqn"]]))
                     for m in shaping if m != "eppe_dqn"),
                   self.row("F2-EPPE-dqn", f"final return(EPPE-DQN) − final return(DQN), in the band (0, δ], "
                            f"δ = {self.delta:g} (\"only marginally better\")", "band",
                            [Reading("", "return", self.difference([self.main["eppe_dqn"], self.main["dqn"]], final))],
                            self.gates(final=[self.main["eppe_dqn"], self.main["dqn"]],
                                       converged=[self.main["eppe_dqn"], self.main["dqn"]]), (0.0, self.delta))],
                  "\"The baselines\" here are the three reward-shaping ones: the sentence places EPPE-DQN above DQN."),
            claim("F2-final", part,
                  [self.row(f"F2-final-{m}", f"final return(CLARS-DQN) − final return({LABELS[m]})", "direction",
                            [Reading("", "return", self.difference([clars, self.main[m]], final))],
                            self.gates(outcome_of=[clars], final=[clars, self.main[m]])) for m in BASELINES]),
            claim("F2-efficiency", part,
                  [self.steps_row(f"F2-efficiency-{m}", f"env steps to greedy SR ≥ {SOLVED_SR:.0%} on "
                                  f"{self.train_map}, {LABELS[m]} − CLARS-DQN (curriculum stages included)",
                                  clars, self.main[m]) for m in BASELINES],
                  "The abstract (\"training efficiency\") and the conclusion (\"sample efficiency\") say the same."),
            claim("F2-optimum", part,
                  [self.row("F2-optimum", f"SPL of CLARS-DQN on {self.train_map}, in the band "
                            f"[{NEAR_OPTIMAL_SPL:g}, 1]", "band",
                            [Reading("", "SPL", self.difference([clars], self.res.eval_metric("spl", self.train_map),
                                                                weights=(1.0,), within=UNIT))],
                            self.gates(outcome_of=[clars], final=[clars]), (NEAR_OPTIMAL_SPL, 1.0))],
                  "SPL (success weighted by shortest/actual path length) is 1 when every task is solved along a "
                  f"shortest path; \"close\" is ours: SPL ≥ {NEAR_OPTIMAL_SPL:g}."),
            claim("A-path-quality", part,
                  [row for m in BASELINES for row in self.path_quality_rows(clars, self.main[m])],
                  "Path quality on the training map: APL (a failure counted as max_steps) and SPL."),
            claim("T3-magnitude", part,
                  self.magnitude_rows("T3-magnitude", self.unseen, PAPER["improvement_unseen"]),
                  f"T3 tests the direction; these rows the size, each within a factor {MAGNITUDE_FACTOR:g} of the "
                  "paper's number."),
        ]
        return claims

    def path_quality_rows(self, clars, other) -> list[Row]:
        gate = self.gates(outcome_of=[clars], final=[clars, other])
        label = LABELS[other.method]
        apl = self.ratio(clars, other, self.apl(self.train_map), lambda r: 100.0 * (1.0 - r))
        spl = self.difference([clars, other], self.res.eval_metric("spl", self.train_map), within=UNIT)
        return [self.row(f"A-path-APL-{other.method}", f"1 − APL(CLARS-DQN) / APL({label}) on {self.train_map}, %",
                         "direction", [Reading("", "%", apl)], gate),
                self.row(f"A-path-SPL-{other.method}", f"SPL(CLARS-DQN) − SPL({label}) on {self.train_map}",
                         "direction", [Reading("", "SPL", spl)], gate)]

    def magnitude_rows(self, tag_, layouts, paper) -> list[Row]:
        """The paper's improvement over the best baseline as a magnitude: each reading in the band
        [x / MAGNITUDE_FACTOR, x · MAGNITUDE_FACTOR] around the paper's x."""
        best = self.best_baseline(layouts)
        clars, other = self.main["clars_dqn"], self.main[best]
        gate = self.gates(outcome_of=[clars], final=[clars, other])
        band = lambda x: (x / MAGNITUDE_FACTOR, x * MAGNITUDE_FACTOR)  # noqa: E731
        sr_pp = self.difference([clars, other], self.sr(layouts), scale=100.0, within=UNIT)
        sr_rel = self.ratio(clars, other, self.sr(layouts), lambda r: 100.0 * (r - 1.0))
        apl = self.ratio(clars, other, self.apl(layouts), lambda r: 100.0 * (1.0 - r))
        return [self.row(f"{tag_}-SR", f"SR gain over {LABELS[best]}, pp or relative %, band "
                         f"[{band(paper['sr'])[0]:g}, {band(paper['sr'])[1]:g}]", "band",
                         [Reading("pp", "pp", sr_pp, paper["sr"]), Reading("relative", "%", sr_rel, paper["sr"])],
                         gate, band(paper["sr"])),
                self.row(f"{tag_}-APL", f"APL reduction against {LABELS[best]}, %, band [{band(paper['apl'])[0]:g}, "
                         f"{band(paper['apl'])[1]:g}]", "band", [Reading("", "%", apl, paper["apl"])], gate,
                         band(paper["apl"]))]

    def inference(self) -> list[Row]:
        """CLARS-DQN's time per greedy step over each baseline's (clars bench's inference section:
        every method's trained policy on the same states, paired by round)."""
        timed = self.bench().get("inference", {}).get("methods", {})
        rows = []
        for m in BASELINES:
            id_ = f"S4.1-inference-{m}"
            statistic = (f"time per greedy step, CLARS-DQN / {LABELS[m]} − 1, %, band "
                         f"[−{COMPARABLE_PERCENT:g}, {COMPARABLE_PERCENT:g}] (\"comparable\")")
            if "clars_dqn" not in timed or m not in timed:
                rows.append(self.not_tested(id_, statistic, self.no_bench("greedy-step times", instead="", ars=False)))
                continue
            clars, other = (np.array(timed[k]["rounds"], np.float64) for k in ("clars_dqn", m))
            est = estimate(stats.paired_ratio, clars, other, transform=lambda r: 100.0 * (r - 1.0))
            n = len(clars)
            rows.append(self.row(id_, statistic, "band", [Reading("", "%", est)], self.gates(seeds=list(range(n))),
                                 (-COMPARABLE_PERCENT, COMPARABLE_PERCENT), n_seeds=n))
        return rows

    # ---- §4.1: robustness to the weight w (Figure 3) ----

    def weight_sensitivity(self) -> list[Claim]:
        part = "§4.1 Robustness to the weight w (Figure 3)"
        ars, iddqn = self.sensitivity["ars_dqn"], self.sensitivity["iddqn"]
        weights = sorted(ars)
        w0, final = weights[0], self.res.final_return()
        return [
            claim("F3-IDDQN", part,
                  [self.row(f"F3-IDDQN-w{tag(w)}", f"IDDQN at w={tag(w0)} − at w={tag(w)}: final return, and "
                            f"greedy SR on {self.train_map} in percentage points (a significant drop: the 95% interval "
                            "above 0)", "direction",
                            [Reading("return", "return", self.difference([iddqn[w0], iddqn[w]], final)),
                             Reading("SR", "pp", self.difference([iddqn[w0], iddqn[w]], self.sr(self.train_map),
                                                                 scale=100.0, within=UNIT))],
                            self.gates(final=[iddqn[w0], iddqn[w]]))
                   for w in weights[1:]],
                  "\"Significantly degraded\" read as a drop whose 95% interval excludes 0, in the return the "
                  "paper's Figure 3 plots and in the success rate; both readings must agree."),
            claim("F3-ARS", part,
                  [self.equivalence_row(f"F3-ARS-w{tag(a)}-w{tag(b)}", f"final return(ARS-DQN, w={tag(b)}) − final "
                                        f"return(ARS-DQN, w={tag(a)})", ars[b], ars[a], final,
                                        self.gates(final=[ars[a], ars[b]], converged=[ars[a], ars[b]]))
                   for a, b in itertools.combinations(weights, 2)],
                  "\"After convergence\" is the final return (the last smoothing_window episodes), the level the "
                  "curve converged to; its maximum would add the noise's."),
            claim("F3-robust", part,
                  [self.row(f"F3-robust-w{tag(w)}", f"IDDQN's drop in final return from w={tag(w0)} to w={tag(w)} "
                            "minus ARS-DQN's", "direction",
                            [Reading("", "return", self.difference([iddqn[w0], iddqn[w], ars[w0], ars[w]], final,
                                                                   weights=(1.0, -1.0, -1.0, 1.0)))],
                            self.gates(final=[iddqn[w0], iddqn[w], ars[w0], ars[w]], converged=[ars[w0], ars[w]]))
                   for w in weights[1:]],
                  "ARS-DQN must have converged: a method that fails at every weight is trivially \"robust\"."),
            *self.intrinsic_scale(weights),
        ]

    def intrinsic_scale(self, weights) -> list[Claim]:
        part = "§4.1 Robustness to the weight w (Figure 3)"
        ars = self.sensitivity["ars_dqn"]
        w0, w_max = weights[0], weights[-1]
        abs_w_r_in = self.res.final_abs_w_r_in()
        product = self.ratio(ars[w_max], ars[w0], abs_w_r_in)
        r_in = self.ratio(ars[w_max], ars[w0], abs_w_r_in, lambda r: r * w0 / w_max)  # |r_in| = |w·r_in| / w
        return [
            claim("S4.1-wR", part,
                  [self.not_tested("S4.1-wR", f"final |w·r_in|(w={tag(w_max)}) / final |w·r_in|(w={tag(w0)}): 1 if "
                                   f"w·r_in is stable, {w_max / w0:g} if r_in does not adapt",
                                   "a hypothesis: the paper proposes it (\"We hypothesize\") and measures no value",
                                   [Reading("", "ratio", product)])]),
            claim("S4.1-rin", part,
                  [self.row("S4.1-rin", f"final |r_in|(w={tag(w_max)}) / final |r_in|(w={tag(w0)}), "
                            "|r_in| = |w·r_in| / w; differs from 1", "differs", [Reading("", "ratio", r_in)],
                            self.gates(), no_difference=1.0)]),
        ]

    # ---- §4.2: computational cost (Tables 4-6) ----

    def cost(self) -> list[Claim]:
        part = "§4.2 Computational cost (Tables 4-6)"
        overhead = PAPER["overhead_percent"]["ars_dqn"]
        band = (overhead / MAGNITUDE_FACTOR, overhead * MAGNITUDE_FACTOR)
        breakdown = PAPER["ars_breakdown"]
        return [
            claim("T4-time", part,
                  [self.time_ratio_row("T4-time", "dqn", f"training time, ARS-DQN / DQN − 1, %, band "
                                       f"[{band[0]:g}, {band[1]:g}]", "band", overhead, band)], BENCH_NOTE),
            claim("T4-baselines", part,
                  [self.time_ratio_row(f"T4-baselines-{m}", m, f"training time, ARS-DQN / {LABELS[m]} − 1, %",
                                       "direction") for m in BASELINES if m != "dqn"], BENCH_NOTE),
            claim("T4-overheads", part, [self.overhead_row(m) for m in BASELINES if m != "dqn"], BENCH_NOTE),
            claim("T4-offset", part, [self.time_to_target_row()],
                  "Training seconds until the greedy SR first reaches the target: its environment steps times the "
                  "run's own seconds per step (the pipeline's timers, on a shared machine), overhead included."),
            claim("T5-split", part,
                  [self.share_row("T5-ARS", "ars", "ARS-specific", breakdown["ars"][1]),
                   self.share_row("T5-DQN", "network", "DQN network", breakdown["network"][1], mapped=False),
                   self.share_row("T5-other", "other", "other", breakdown["other"][1], majority=True, mapped=False)],
                  "ARS-specific: r_η while acting, the meta-gradient and critic updates; DQN network: the Q-network's "
                  "forward passes and updates; other: environment, replay, batches, logging (the timers of `clars "
                  "bench`'s ARS-DQN runs, benchmarks/bench.json, one share per repeat). " + TABLES_TIMING),
            claim("T5-absolute", part,
                  [self.absolute_overhead()]),
            claim("T6-memory", part, self.parameter_memory(),
                  "The paper's DQN holds a Q-network and its target, 9.61 MB each; so r_η is one Q-network's size "
                  "and the critic 9.60 / 9.61 of it."),
            claim("T6-share", part,
                  [self.memory_share()],
                  "Total memory: the training job's peak resident memory (Snakemake's benchmark max_rss), Python and "
                  "torch included. \"Only 4%\" read as a bound, for the extra parameters and for all of them, not as a "
                  "magnitude within a factor 2 as other numbers are: \"only\" claims the share is small, and the "
                  "denominator is the machine's whole process (Python, torch, the replay buffer), so a band around 4% "
                  "would test the software stack, not the method."),
        ]

    def time_to_target_row(self) -> Row:
        """DQN's training seconds to greedy SR ≥ SOLVED_SR minus ARS-DQN's, each run's steps to it times
        its own seconds per environment step; rule 4 for runs that never reach it."""
        ars, dqn = ars_dqn_main(self.cfg), self.main["dqn"]
        statistic = (f"training seconds until greedy SR ≥ {SOLVED_SR:.0%} on {self.train_map}: DQN − ARS-DQN "
                     "(the per-step overhead included)")
        if not self.has_greedy_curves([ars, dqn]):
            return self.not_tested("T4-offset", statistic,
                                   "no data: metrics.jsonl.gz has no greedy_success_rate evaluations")
        seconds, reached = {}, {}
        for run in (ars, dqn):
            per_seed = [self.steps_to(run.id, s, SOLVED_SR) for s in self.res.seeds]
            per_step = [float(self.res.summary(run.id, s)["wall"]["total"]) / self.run_length(run.id, s)
                        for s in self.res.seeds]
            seconds[run] = np.array([n * t for (n, _), t in zip(per_seed, per_step, strict=True)])
            reached[run] = [hit for _, hit in per_seed]
        return self.target_row("T4-offset", statistic, ars, dqn, seconds, reached, "s", self.gates())

    def no_bench(self, what: str = "per-run wall times",
                 instead: str = "; the pipeline's own run times (Tables 4-5) come from jobs sharing the machine "
                                "and are not judged", ars: bool = True) -> str:
        """Why a benchmark row is not tested; ``ars``: the row times a method with ARS."""
        name = self.bench_path.relative_to(self.res.root).as_posix()
        if ars and (other := self.bench_other_ars()):
            problem = ("timed another ARS than these runs' (" + ", ".join(
                f"{k} {timed!r} against {runs!r}" for k, (timed, runs) in other.items())
                + "; `clars bench --out <results>/benchmarks` re-makes it with the runs' config)")
        elif self.bench_path.exists():
            problem = f"has no {what} of these methods (an older clars bench)"
        else:
            problem = "is missing (`clars bench --out <results>/benchmarks` writes it)"
        return f"no controlled benchmark: {name} {problem}{instead}"

    def time_ratio_row(self, id_, other, statistic, kind, paper=None, bounds=(-INF, INF)) -> Row:
        """ARS-DQN's training time over ``other``'s, per env step and per episode, paired by repeat."""
        readings = []
        for unit in BENCH_UNITS:
            pairs = self.bench_pairs("ars_dqn", other, unit)
            if pairs is None:
                return self.not_tested(id_, statistic, self.no_bench())
            est = estimate(stats.paired_ratio, *pairs, transform=lambda r: 100.0 * (r - 1.0))
            readings.append(Reading(unit, "%", est, paper))
        n = len(pairs[0])
        return self.row(id_, statistic, kind, readings, self.gates(seeds=list(range(n))), bounds, n_seeds=n)

    def overhead_row(self, method: str) -> Row:
        """A baseline's training time over DQN's (clars bench, paired by repeat), in the paper's band."""
        paper = PAPER["overhead_percent"][method]
        bounds = (paper / MAGNITUDE_FACTOR, paper * MAGNITUDE_FACTOR)
        statistic = f"training time, {LABELS[method]} / DQN − 1, %, band [{bounds[0]:g}, {bounds[1]:g}]"
        readings = []
        for unit in BENCH_UNITS:
            pairs = self.bench_pairs(method, "dqn", unit)
            if pairs is None:
                return self.not_tested(f"T4-overhead-{method}", statistic, self.no_bench(ars=False))
            est = estimate(stats.paired_ratio, *pairs, transform=lambda r: 100.0 * (r - 1.0))
            readings.append(Reading(unit, "%", est, paper))
        n = len(pairs[0])
        return self.row(f"T4-overhead-{method}", statistic, "band", readings, self.gates(seeds=list(range(n))), bounds,
                        n_seeds=n)

    def share_row(self, id_, part, label, paper, majority=False, mapped=True) -> Row:
        """``mapped=False``: the paper's category has no defined counterpart among our timers, so the
        share is shown, not judged."""
        bounds = (50.0, 100.0) if majority else (paper / MAGNITUDE_FACTOR, paper * MAGNITUDE_FACTOR)
        statistic = (f"share of ARS-DQN's training time spent on {label}, %, band [{bounds[0]:g}, {bounds[1]:g}]"
                     + (" (\"the majority\")" if majority else ""))
        runs = self.bench_runs("ars_dqn")
        if runs is None:
            return self.not_tested(id_, statistic, self.no_bench())
        shares = [100.0 * r["wall"][part] / r["wall"]["total"] for _, r in sorted(runs.items())]
        est = estimate(stats.mean_interval, np.array(shares))
        if not mapped:
            return self.not_tested(id_, statistic, "implementation-specific: the paper does not say which "
                                   "operations its \"DQN base components\" and \"other operations\" time, and our "
                                   "timers' network and other shares come out nearly swapped against its 4.9% and "
                                   "77.1%; the ARS share (T5-ARS) is the part both define alike",
                                   [Reading("", "share", est, paper)])
        return self.row(id_, statistic, "band", [Reading("", "share", est, paper)], self.gates(seeds=list(runs)),
                        bounds, n_seeds=len(runs))

    def absolute_overhead(self) -> Row:
        statistic = "ARS-DQN − DQN, seconds per 100 episodes (clars bench, paired by repeat)"
        pairs = self.bench_pairs("ars_dqn", "dqn", "per 100 episodes")
        if pairs is None:
            return self.not_tested("T5-absolute", statistic, self.no_bench())
        est = estimate(stats.mean_interval, pairs[0] - pairs[1])
        return self.not_tested("T5-absolute", statistic, "machine-specific: seconds depend on the hardware, the "
                               "map size and the episode lengths; the comparable form is the relative overhead "
                               "(T4-time)", [Reading("", "s", est, PAPER["absolute_overhead_seconds"])])

    def parameter_bytes(self, run) -> dict:
        return self.res.summary(run.id, self.res.seeds[0])["parameter_bytes"]

    # what r_η is, by config ars_reward, where it is not the paper's network (clars.training.rewards)
    R_ETA_FORMS = {"q_features": "a linear head on the Q-network's features", "oracle": "the exact maximiser of (13), "
                   "without parameters"}

    def parameter_memory(self) -> list[Row]:
        """Exact ratios of parameter bytes. r_η's two rows are judged only where r_η is a network of
        its own, as in the paper; with the head on the Q-network's features (ars_reward: q_features)
        they are shown as implementation-specific."""
        from clars.training.rewards import STORED_AS  # torch's import, only where the memory is judged

        ars, dqn = self.parameter_bytes(ars_dqn_main(self.cfg)), self.parameter_bytes(self.main["dqn"])
        kind = self.cfg["ars_reward"]
        r_bytes = ars.get(STORED_AS.get(kind), 0)  # the oracle r has no parameters
        mb = PAPER["memory_mb"]
        q_network = mb["dqn"] / 2  # the paper's DQN: a Q-network and its target
        rows = []
        for id_, statistic, value, paper, of_r_eta in (
                ("T6-total", "parameter bytes of ARS-DQN (Q, target, r_η, critic) / DQN (Q, target)",
                 sum(ars.values()) / sum(dqn.values()), mb["ars_dqn"] / mb["dqn"], True),
                ("T6-r_eta", "parameter bytes of r_η / the Q-network", r_bytes / ars["q"],
                 mb["r_eta"] / q_network, True),
                ("T6-critic", "parameter bytes of the critic / the Q-network", ars["critic"] / ars["q"],
                 mb["critic"] / q_network, False)):
            off = value / paper - 1.0
            readings = [Reading("", "ratio", Estimate(value, value, value), paper)]
            if of_r_eta and kind != "network":
                rows.append(self.not_tested(id_, statistic, (
                    f"implementation-specific: r_η is {self.R_ETA_FORMS[kind]} here (ars_reward: {kind}, {r_bytes:,} "
                    f"bytes), not a network of the Q-network's size as in the paper; {off:+.1%} from the paper's "
                    "value"), readings))
                continue
            rows.append(Row(id_, statistic, "exact", readings, verdict_exact(value, paper),
                            f"{off:+.1%} from the paper's value (within ±{EXACT_TOLERANCE:.0%} reproduces it)"))
        return rows

    def memory_share(self) -> Row:
        run, dqn = ars_dqn_main(self.cfg), self.main["dqn"]
        statistic = ("extra parameter bytes of ARS-DQN over DQN / peak memory of the ARS-DQN training job, %; "
                     "all: ARS-DQN's parameter bytes / the same; band [0, 4]")
        peaks = [self.peak_memory_mib(run.id, seed) for seed in self.res.seeds]
        if any(p is None for p in peaks):
            return self.not_tested("T6-share", statistic, "no data: the training jobs' benchmark files "
                                   f"(benchmarks/train/{run.id}/seed*.tsv) are missing or lack max_rss")
        ars_bytes, dqn_bytes = sum(self.parameter_bytes(run).values()), sum(self.parameter_bytes(dqn).values())
        peak_bytes = np.array(peaks) * 2**20
        extra = estimate(stats.mean_interval, 100.0 * (ars_bytes - dqn_bytes) / peak_bytes)
        whole = estimate(stats.mean_interval, 100.0 * ars_bytes / peak_bytes)
        bound = PAPER["memory_share_percent"]
        return self.row("T6-share", statistic, "band", [Reading("extra", "share", extra, bound),
                                                         Reading("all", "share", whole, bound)], self.gates(),
                        (0.0, bound))

    # ---- §4.3: ablations (Figure 4, Table 7) ----

    def ablations(self) -> list[Claim]:
        part = "§4.3 Ablations (Figure 4, Table 7)"
        full, no_ars, no_per, no_cl = (self.ablation[k] for k in ("full", "no_ars", "no_per", "no_cl"))
        final = self.res.final_return()
        stages = self.cfg["curriculum_stages"]

        role_of = {run: role for role, run in self.ablation.items()}
        name = lambda run: ABLATION_LABELS[role_of[run]]  # noqa: E731  (w/o CL, not ARS-DQN, in Table 7's words)

        def final_row(id_, better, worse):
            return self.row(id_, f"final return({name(better)}) − final return({name(worse)})",
                            "direction", [Reading("", "return", self.difference([better, worse], final))],
                            self.gates(outcome_of=[better, worse], final=[better, worse]))

        def unseen_rows(id_, ablated):
            gate = self.gates(outcome_of=[full, ablated], final=[full, ablated])
            sr = self.difference([full, ablated], self.sr(self.unseen), scale=100.0, within=UNIT)
            apl = self.ratio(full, ablated, self.apl(self.unseen), lambda r: 100.0 * (1.0 - r))
            return [self.row(f"{id_}-SR", f"unseen SR, CLARS-DQN − {name(ablated)}, percentage points",
                             "direction", [Reading("", "pp", sr)], gate),
                    self.row(f"{id_}-APL", f"unseen APL, 1 − CLARS-DQN / {name(ablated)}, %", "direction",
                             [Reading("", "%", apl)], gate)]

        def steps_to_solve(id_, ablated):
            return self.steps_row(id_, f"env steps to greedy SR ≥ {SOLVED_SR:.0%} on {self.train_map}, "
                                  f"{name(ablated)} − CLARS-DQN (curriculum stages included)", full, ablated)

        return [
            claim("F4a-ARS-most", part,
                  [final_row("F4a-ARS-most-per", no_per, no_ars), final_row("F4a-ARS-most-cl", no_cl, no_ars)],
                  "Removing ARS must cost more final return than removing PER or CL: the final return without ARS is "
                  "the lowest. The second sentence (after Table 7) is about final performance, not generalization."),
            claim("F4a-ARS-efficiency", part,
                  [steps_to_solve("F4a-ARS-efficiency", no_ars)]),
            claim("F4a-ARS-final", part, [final_row("F4a-ARS-final", full, no_ars)]),
            claim("F4b-PER-final", part,
                  [self.equivalence_row("F4b-PER-final", "final return, CLARS-DQN − w/o PER", full, no_per, final,
                                        self.gates(outcome_of=[full, no_per], final=[full, no_per],
                                                   converged=[full, no_per]))]),
            claim("F4b-PER-stages", part,
                  [self.steps_row(f"F4b-PER-stage{k}", f"env steps on stage {k} ({name}) until "
                                  + ("greedy SR ≥ " f"{SOLVED_SR:.0%} on it" if k == len(stages) else
                                     "the curriculum moves on") + ", w/o PER − CLARS-DQN", full, no_per, start_stage=k)
                   for k, name in enumerate(stages, 1)],
                  "Faster growth on a stage read as fewer environment steps on it until it is passed: by the "
                  "curriculum's own test on the first stages, by the efficiency target on the last one."),
            claim("F4c-CL", part,
                  [steps_to_solve("F4c-CL-efficiency", no_cl), final_row("F4c-CL-final", full, no_cl)],
                  "Efficiency counts every environment step, the curriculum's easier stages included, until the "
                  "training map is solved: the cost of the stages is part of CL's cost."),
            claim("T7-generalization", part, [*unseen_rows("T7-ARS", no_ars), *unseen_rows("T7-CL", no_cl)]),
            claim("T7-PER", part, unseen_rows("T7-PER", no_per),
                  "Tested: the direction of the generalization half; \"improves training efficiency\" is "
                  "F4b-PER-stages and A-PER."),
            claim("A-PER", "Abstract",
                  [steps_to_solve("A-PER-efficiency", no_per), self.stability_row(full, no_per)],
                  "Stability: the standard deviation of the greedy SR on the training map over the evaluations of "
                  "the second half of a run (lower is more stable)."),
        ]

    def stability_row(self, full, no_per) -> Row:
        statistic = (f"standard deviation of the greedy SR on {self.train_map} over the second half of training, "
                     "w/o PER − CLARS-DQN, percentage points")
        if not self.has_greedy_curves([full, no_per]):
            return self.not_tested("A-PER-stability", statistic,
                                   "no data: metrics.jsonl.gz has no greedy_success_rate evaluations")

        def wobble(run_id, seed):
            steps, rates = self.greedy_curve(run_id, seed)
            late = rates[steps >= self.run_length(run_id, seed) / 2]
            return 100.0 * float(np.std(late)) if len(late) >= 2 else float("nan")

        est = self.difference([no_per, full], wobble)
        return self.row("A-PER-stability", statistic, "direction", [Reading("", "pp", est)],
                        self.gates(outcome_of=[full, no_per], converged=[full, no_per]))

    def all(self) -> list[Claim]:
        claims_ = [*self.performance(), *self.weight_sensitivity(), *self.cost(), *self.ablations(),
                   *self.method_claims()]
        for claim in claims_:
            family_wise(claim.rows)
        active = self.ars_activity()
        for claim in claims_:
            if claim.id in ARS_CLAIMS:
                claim.note = f"{claim.note} {active}".strip()
        return claims_

    def method_claims(self) -> list[Claim]:
        """What the paper says of the method itself, which these runs cannot test: the entries of
        workflow/claims.yaml with what would be measured and why it is not (``not_tested``)."""
        part = "§1, §3 The method's own claims (not testable by these runs)"
        return [claim(id_, part, [self.not_tested(id_, text["statistic"], text["not_tested"])])
                for id_, text in paper_claims().items() if "not_tested" in text]

    def ars_activity(self) -> str:
        """Whether ARS did anything in the runs an ARS claim rests on: w times r_η's spread over the
        actions at the visited states (metrics.jsonl.gz's w_r_spread), late in each run, against λ3."""
        step_penalty = float(self.cfg["step_penalty"])
        runs = [self.ablation["full"], *self.sensitivity["ars_dqn"].values()]
        parts = []
        for run in dict.fromkeys(runs):
            spread = self.values(run, self.res.final_w_r_spread())
            if np.isnan(spread).any():
                return ("Was ARS active? These runs predate the r_η spread in metrics.jsonl.gz (w_r_spread), so "
                        "CLAIMS.md cannot say how far r_η re-ranked actions; learning.md's shaping table reads "
                        "their saved r_η instead.")
            parts.append(f"{self.label(run)} {spread.mean():.4f}")
        return (f"Was ARS active? w times r_η's spread over the actions at the visited states, mean of each run's "
                f"last {self.cfg['smoothing_window']} episodes, over seeds: {'; '.join(parts)}, against the step "
                f"penalty λ3 = {step_penalty:g}: below it, ARS re-ranks a state's actions by less than one step's "
                "cost.")


def rows(claims: list[Claim]) -> list[Row]:
    return [r for c in claims for r in c.rows]


# ---- CLAIMS.md and claims.csv ------------------------------------------------------------------------


def _number(x: float, unit: str) -> str:
    if x is None or math.isnan(x):
        return "n/a"
    if unit in ("pp", "%"):
        return f"{x:+.1f}"
    if unit == "share":
        return f"{x:.1f}"
    if unit == "steps":
        return f"{x:+,.0f}"
    if unit == "s":
        return f"{x:+.2f}"
    if unit in ("ratio", "SPL"):
        return f"{x:.3f}"
    return f"{x:+.3f}"


_SUFFIX = {"pp": " pp", "%": "%", "share": "%", "ratio": "×", "return": "", "steps": " steps", "s": " s", "SPL": "",
           "": ""}


def measured(reading: Reading) -> str:
    est, unit = reading.estimate, reading.unit
    name = f"{reading.name}: " if reading.name else ""
    if math.isnan(est.mean):
        return f"{name}n/a"
    if math.isnan(est.lo):
        return f"{name}{_number(est.mean, unit)}{_SUFFIX[unit]} [interval undefined]"
    if reading.bound:
        return f"{name}{reading.bound} {_number(est.mean, unit)}{_SUFFIX[unit]} (a bound, no interval)"
    if est.lo == est.hi:
        return f"{name}{_number(est.mean, unit)}{_SUFFIX[unit]}"
    return f"{name}{_number(est.mean, unit)}{_SUFFIX[unit]} [{_number(est.lo, unit)}, {_number(est.hi, unit)}]"


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def _yes_no(value: bool | None) -> str:
    return {None: "", True: "yes", False: "no"}[value]


def intervals_text() -> str:
    """The interval methods, with their coverage measured now on synthetic data (`stats.coverage`)."""
    measured_ = {n: stats.coverage(n) for n in COVERAGE_SEEDS}
    (mu_a, sd_a), (mu_b, sd_b) = stats.COVERAGE_A, stats.COVERAGE_B
    lines = [
        "Every interval is a 95% t interval over seeds (an equivalence row's is the 90% one of two one-sided tests): "
        "it widens with the few degrees of freedom that 3-10 seeds give, where a percentile bootstrap covers far "
        "less than 95% (`tests/test_claims.py` measures both):", "",
        "- a mean: Student-t, mean ± t(n−1) · s/√n;",
        "- a difference of configurations (independent runs): Welch's interval, with the Welch-Satterthwaite degrees "
        "of freedom; the same for any signed sum of configurations' means (F3-robust's difference of drops);",
        "- a ratio of means (a relative change: APL reduction, relative SR gain, r_in scale): the delta method on the "
        "log scale, log(ā/b̄) ± t · √(s_a²/(n_a ā²) + s_b²/(n_b b̄²)), Satterthwaite degrees of freedom, "
        "exponentiated (defined when both means are positive);",
        "- the controlled benchmark's repeats (every method once per repeat, side by side): paired, the Student-t "
        "interval of the mean log ratio per repeat, exponentiated.", "",
        f"Coverage measured on 2000 synthetic problems per cell (normal groups, N({mu_a:g}, {sd_a:g}²) and "
        f"N({mu_b:g}, {sd_b:g}²), seed {stats.COVERAGE_SEED}; sampling error ±1 point):", "",
        "| seeds per group | mean | difference | ratio |", "| ---: | ---: | ---: | ---: |",
    ]
    for n, cov in measured_.items():
        lines.append(f"| {n} | {cov['mean']:.1%} | {cov['difference']:.1%} | {cov['ratio']:.1%} |")
    bounded = {n: stats.bounded_coverage(n) for n in COVERAGE_SEEDS}
    ends = [cov[key] for cov in bounded.values() for key in ("rate near 0", "rate near 1")]
    near_0, near_1, other = stats.BOUNDED_RATES
    lines += [
        "", "Success rates and SPL lie in [0, 1], lengths and times are at least 0: where an interval reaches past "
        "what the quantity can be, it is clipped there, in the tables and in these rows (a difference of two rates "
        "to [−1, 1]; the truth lies inside, so clipping loses no coverage). "
        f"Near the ends of [0, 1] the per-seed values are skewed, so the same intervals were measured there too: "
        f"{stats.BOUNDED_TASKS} tasks per evaluation, each seed's success probability a beta with mean "
        f"{near_0:g} or {near_1:g} (and {other:g}, for a difference) and standard deviation {stats.BOUNDED_SPREAD:g}. "
        f"There the interval of a mean covers {min(ends):.0%}–{max(ends):.0%}, a few points under 95%: a row whose "
        "interval of one configuration's rate near 0 or 1 only just excludes a value is weaker evidence than it "
        "looks. Step counts to a target stop at the run's length, so CLAIMS.md makes only a one-sided claim from "
        "them (rule 4); the last column is how often the lower end of slow − fast lies at or below the true "
        f"difference (97.5% nominal), true counts normal with mean {stats.CUT_SLOW[0]:g} and {stats.CUT_FAST[0]:g} "
        f"of the run's length, sd {stats.CUT_SLOW[1]:g}, cut at 1.", "",
        "| seeds per group | mean near 0 | mean near 1 | difference near 1 | cut counts, lower end |",
        "| ---: | ---: | ---: | ---: | ---: |"]
    for n, cov in bounded.items():
        lines.append(f"| {n} | {cov['rate near 0']:.1%} | {cov['rate near 1']:.1%} | {cov['difference near 1']:.1%} "
                     f"| {cov['cut counts']:.1%} |")
    return "\n".join(lines) + "\n"


def runs_text(claims_: Claims) -> list[str]:
    """Per configuration: where its curriculum got, whether it converged, when it solved the map."""
    cfg, res, train_map = claims_.cfg, claims_.res, claims_.train_map
    lines = [f"| configuration | run | curriculum reached {train_map} | final greedy SR on {train_map} | converged "
             f"| env steps to greedy SR ≥ {SOLVED_SR:.0%} | greedy SR's change over the last {LATE_FRACTION:.0%} "
             "[95%] | curve |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for run in all_runs(cfg).values():
        reached = (f"{sum(claims_.reached_train_map(run, s) for s in res.seeds)}/{len(res.seeds)} seeds"
                   if run.has_curriculum else "(no curriculum)")
        sr = ", ".join(f"{res.eval(run.id, s, train_map)['success_rate']:.2f}" for s in res.seeds)
        converged = f"{sum(claims_.converged(run, s) for s in res.seeds)}/{len(res.seeds)} seeds"
        if claims_.has_greedy_curves([run]):
            steps = [claims_.steps_to(run.id, s, SOLVED_SR) for s in res.seeds]
            to_target = ", ".join(f"{n:,.0f}" if hit else f"> {n:,.0f}" for n, hit in steps)
        else:
            to_target = "n/a (no greedy evaluations)"
        slope = res.late_slope(run.id)
        lines.append(f"| {claims_.label(run)} | {run.id} | {reached} | {sr} | {converged} | {to_target} "
                     f"| {slope.change:+.3f} [{slope.lo:+.3f}, {slope.hi:+.3f}] | {slope.verdict} |")
    return lines


def why(claim: Claim) -> str:
    """The summary table's reason for a claim's verdict, whichever it is."""
    if claim.verdict == REPRODUCED:
        return "every row reproduced"
    if claim.verdict == NOT_REPRODUCED:
        return "not reproduced by " + ", ".join(r.id for r in claim.rows if r.verdict == NOT_REPRODUCED)
    return claim.causes


def judged_runs(cfg: dict) -> list[Run]:
    """The configurations the paper's claims are judged by: every one but the reference methods."""
    references = reference_runs(cfg)
    return [run for run in all_runs(cfg).values() if run.id not in references]


def evidence_limits(claims_: Claims) -> str:
    """The first lines' caveat: the budget's seeds, which curves flattened, whether ARS did anything."""
    res = claims_.res
    runs = judged_runs(claims_.cfg)
    verdicts = {run.id: res.late_slope(run.id).verdict for run in runs}
    moving = [run_id for run_id, verdict in verdicts.items() if verdict != "flat"]
    flat = f"{len(verdicts) - len(moving)} of {len(verdicts)} configurations have flattened by the end of their runs"
    flat += f" (rule 5; not: {', '.join(moving)})" if moving else " (rule 5)"
    return f"{len(res.seeds)} seeds per configuration; {flat}. {claims_.ars_activity()}"


def outcome(claims_: Claims) -> str:
    """The first lines' summary of what the runs reached: final greedy success on the training map
    without and with a curriculum (seed by seed), where the curriculum got, the unseen layouts, and
    each reference method (the paper lacks it, so it is said apart and judges nothing)."""
    res, train_map = claims_.res, claims_.train_map
    runs = judged_runs(claims_.cfg)

    def final(group):
        values = [res.eval(run.id, s, train_map)["success_rate"] for run in group for s in res.seeds]
        low, high = f"{min(values):.2f}", f"{max(values):.2f}"
        return low if low == high else f"{low}–{high}"

    def unseen_mean(run):
        return np.mean([res.eval(run.id, s, layout)["success_rate"] for s in res.seeds for layout in claims_.unseen])

    curriculum = [run for run in runs if run.has_curriculum]
    plain = [run for run in runs if not run.has_curriculum]
    n_tasks = res.eval(runs[0].id, res.seeds[0], train_map)["n_tasks"]
    parts = [f"on {train_map} ({n_tasks} fixed tasks) the configurations without a curriculum end at "
             f"{final(plain)} greedy success (seed by seed)" if plain else ""]
    if curriculum:
        reached = sum(claims_.reached_train_map(run, s) for run in curriculum for s in res.seeds)
        parts.append(f"those with it (CLARS-DQN and its ablations) at {final(curriculum)}, the curriculum having "
                     f"reached {train_map} on {reached} of {len(curriculum) * len(res.seeds)} runs")
    text = "; ".join(p for p in parts if p)
    if claims_.unseen:
        means = [unseen_mean(run) for run in runs]
        text += (f". On the {len(claims_.unseen)} unseen layouts each configuration's mean greedy success is "
                 f"{min(means):.0%}–{max(means):.0%}")
    main = claims_.main
    for method, run in reference_runs(claims_.cfg).items():
        text += (f". {LABELS[method]}, a reference that judges no claim, ends at {final([run])} on "
                 f"{train_map}, against {LABELS['dqn']}'s {final([main['dqn']])} and {LABELS['clars_dqn']}'s "
                 f"{final([main['clars_dqn']])}")
        if claims_.unseen:
            text += f"; on the unseen layouts its mean is {unseen_mean(run):.0%}"
    return f"What the runs reached: {text}."


def findings(claims: list[Claim]) -> list[str]:
    """The verdicts in a line each, for the first lines (and the README's first screen): each claim
    decided, a rejected one with the number that rejects it; the others counted by their first cause."""
    def decided(verdict: str, with_number: bool) -> str:
        said = []
        for c in (c for c in claims if c.verdict == verdict):
            text = f"{_md(c.title)} ([{c.id}](#{_anchor(c.id)}))"
            if with_number:
                row = next(r for r in c.rows if r.verdict == verdict)
                text += f": {_md(row.statistic)}, {_md('; '.join(map(measured, row.readings)))}"
            said.append(text)
        return "; ".join(said) or "none"

    def by_cause(verdict: str) -> str:
        causes = Counter(c.causes.split("; ")[0] for c in claims if c.verdict == verdict)
        return ", ".join(f"{cause} {n}" for cause, n in causes.most_common()) or "none"

    count = Counter(c.verdict for c in claims)
    return [f"- **{REPRODUCED}** ({count[REPRODUCED]}): {decided(REPRODUCED, False)}.",
            f"- **{NOT_REPRODUCED}** ({count[NOT_REPRODUCED]}): {decided(NOT_REPRODUCED, True)}.",
            f"- **{INCONCLUSIVE}** ({count[INCONCLUSIVE]}), by first cause: {by_cause(INCONCLUSIVE)}.",
            f"- **{NOT_TESTED}** ({count[NOT_TESTED]}), by reason: {by_cause(NOT_TESTED)}."]


def _anchor(heading: str) -> str:
    """GitHub's anchor of a Markdown heading: lower case, punctuation dropped, spaces as hyphens."""
    return "".join(ch for ch in heading.lower().replace(" ", "-") if ch.isalnum() or ch in "-_")


def claims_markdown(claims: list[Claim], claims_: Claims) -> str:
    res, cfg = claims_.res, claims_.cfg
    counts = {v: sum(c.verdict == v for c in claims) for v in VERDICTS}
    lines = [
        "# The paper's claims, checked", "",
        "Generated by `workflow/scripts/claims.py` from the per-run outputs in this folder; do not edit "
        "(`snakemake` rewrites it, `snakemake verify` checks it).", "",
        f"Seeds per configuration: {len(res.seeds)} ({', '.join(map(str, res.seeds))}); "
        f"{cfg['total_steps']:,} environment steps per run (total_steps).", "",
        f"What limits this evidence: {evidence_limits(claims_)}", "",
        outcome(claims_), "",
        f"**{len(claims)} claims, tested by {len(rows(claims))} rows: {counts[REPRODUCED]} reproduced, "
        f"{counts[NOT_REPRODUCED]} not reproduced, {counts[INCONCLUSIVE]} inconclusive, {counts[NOT_TESTED]} not "
        "tested** at this number of seeds. In a line each:", "", *findings(claims), "",
        "| claim | where | the paper says | rows | verdict | why |",
        "| --- | --- | --- | ---: | --- | --- |",
    ]
    for c in claims:
        lines.append(f"| [{c.id}](#{_anchor(c.id)}) | {c.source} | {_md(c.title)} | {len(c.rows)} | **{c.verdict}** "
                     f"| {_md(why(c))} |")
    lines += ["", "## How a claim is judged", "", VERDICT_RULES, "## Intervals", "", intervals_text(),
              "## Definitions", "",
              "- **Best baseline** (Tables 2 and 3 only): of DQN, IDDQN, EPPE-DQN and Count-based DQN, the one "
              "with the highest mean success rate on the environment compared (the training map, or the mean of the "
              "unseen ones), chosen on the point estimate. Claims about \"all baselines\" test each.",
              "- **SR**, **APL**, **SPL**: the greedy policy's success rate, average path length (a failure counted "
              f"as max_steps = {cfg['max_steps']}, as in the paper) and success weighted by shortest/actual path "
              "length, on each map's fixed task set (eval/).",
              f"- **Final return**: the mean extrinsic episode return (r_ex, comparable whatever a method shapes) over "
              f"the last {cfg['smoothing_window']} training episodes on {cfg['train_map']}; none (n/a) for a "
              f"curriculum run that never reached {cfg['train_map']}.",
              f"- **Converged**: a configuration whose final greedy SR on {cfg['train_map']} is at least "
              f"{SOLVED_SR:.0%} in every seed (ours: a run that solves most of its tasks has learned the task).",
              f"- **Env steps to greedy SR ≥ {SOLVED_SR:.0%}**: the first of the evaluations every eval_every = "
              f"{cfg['eval_every']:,} env steps (greedy, the first {cfg['eval_tasks']} fixed tasks of "
              f"{cfg['train_map']}; every method, CLARS-DQN on any stage) that reaches it; \"> n\" where none did.",
              f"- **Unseen**: the mean over {', '.join(claims_.unseen)}.",
              f"- **ARS-DQN** is CLARS-DQN without the curriculum; the cost claims use w = {tag(cfg['ars_weight'])}.",
              "- **Timing**: the time claims (T4, T5) use `benchmarks/bench.json` (`clars bench`: every method run "
              "once per repeat, side by side on one machine), not the pipeline's own run times, which come from jobs "
              "sharing the machine; Tables 4 and 5 show those run times, so their numbers need not match these "
              "claims'.", "",
              "Each configuration at a glance (per seed where a list):", "", *runs_text(claims_), ""]
    part = None
    for c in claims:
        if c.part != part:
            part = c.part
            lines += [f"## {part}", ""]
        lines += [f"### {c.id}", "", f"**{c.verdict}** — {c.title} ({c.source}).", "", f"> {c.quote}", ""]
        if c.note:
            lines += [c.note, ""]
        lines += ["| row | our statistic | paper | measured [95% CI] | verdict | paper in CI | why |",
                  "| --- | --- | ---: | ---: | --- | --- | --- |"]
        for r in c.rows:
            paper = "" if r.paper is None else f"{r.paper:.3f}" if r.readings[0].unit == "ratio" else f"{r.paper:g}"
            inside = "; ".join(f"{x.name}: {_yes_no(r.in_ci(x))}" if x.name else _yes_no(r.in_ci(x))
                               for x in r.readings if r.in_ci(x) is not None)
            lines.append(f"| {r.id} | {_md(r.statistic)} | {paper} | {_md('; '.join(map(measured, r.readings)))} | "
                         f"**{r.verdict}** | {inside} | {_md(r.reason)} |")
        lines.append("")
    return "\n".join(lines)


def claims_csv(claims: list[Claim]) -> str:
    """One line per reading of each row, under its claim."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["claim", "claim_verdict", "row", "statistic", "kind", "reading", "unit", "paper", "estimate",
                     "lo", "hi", "verdict", "reason", "paper_in_ci"])
    for c in claims:
        for r in c.rows:
            for x in r.readings:
                writer.writerow([c.id, c.verdict, r.id, r.statistic, r.kind, x.name, x.unit,
                                 "" if x.paper is None else format(x.paper, ".6g"),
                                 *(format(v, ".6g") for v in (x.estimate.mean, x.estimate.lo, x.estimate.hi)),
                                 r.verdict, r.reason, _yes_no(r.in_ci(x))])
    return buf.getvalue()


def write_claims(results_dir, config, out_md, out_csv) -> list[Claim]:
    res = Results(results_dir, config)
    builder = Claims(res)
    claims = builder.all()
    atomic_write(out_md, claims_markdown(claims, builder))
    atomic_write(out_csv, claims_csv(claims))
    return claims


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", required=True, help="results folder (runs/, eval/, benchmarks/)")
    parser.add_argument("--config", required=True, help="the folder's effective config (<results>/config.yaml)")
    parser.add_argument("--out", required=True, help="CLAIMS.md to write")
    parser.add_argument("--csv", required=True, help="the same as CSV")
    args = parser.parse_args(argv)
    for c in write_claims(args.results, args.config, args.out, args.csv):
        print(f"{c.id:20s} {c.verdict:15s} {c.causes}")


if __name__ == "__main__":
    main()
