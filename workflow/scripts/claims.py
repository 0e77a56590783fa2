"""``CLAIMS.md``: each quantitative claim of the paper, what this results folder measured for it,
its 95% bootstrap interval, and a verdict by a rule fixed in advance (`VERDICT_RULES`).

    python workflow/scripts/claims.py --results results --config results/config.yaml \\
        --out results/CLAIMS.md --csv results/tables/claims.csv
"""

from __future__ import annotations

import argparse
import csv
import io
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from analysis import Estimate, Results, bootstrap
from pipeline import (
    ABLATION_LABELS,
    BASELINES,
    LABELS,
    ablation_runs,
    ars_dqn_main,
    main_runs,
    sensitivity_runs,
    unseen_layouts,
)
from pipeline import weight_tag as tag

from clars.io import atomic_write

REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE = "reproduced", "not reproduced", "inconclusive"
MIN_SEEDS = 2  # with one seed an interval is a point: no verdict on noise we cannot see
EQUIVALENCE_MARGIN = 0.1  # δ of "similar" claims, in units of goal_reward (the return of one success)
EARLY_FRACTION = 0.25  # "early training": the first quarter of the episodes
RATIO_BAND = (0.5, 2.0)  # "about constant": within a factor of 2
EXACT_TOLERANCE = 0.05  # a deterministic ratio within 5% of the paper's

VERDICT_RULES = f"""\
Each claim is turned into one statistic, oriented so that the paper's claim says where it lies,
and computed from per-seed values with a 95% percentile bootstrap interval [lo, hi] (each group's
seeds resampled independently).

- **Direction** ("A is better than B"; the statistic is > 0 when the paper is right):
  *reproduced* if lo > 0; *not reproduced* if hi < 0 (the interval excludes 0 on the other side);
  *inconclusive* otherwise.
- **Equivalence** ("A and B are similar"; the statistic is a difference): *reproduced* if the whole
  interval lies within ±δ, δ = {EQUIVALENCE_MARGIN} × goal_reward (a tenth of one success's reward);
  *not reproduced* if it lies wholly outside (lo > δ or hi < −δ); *inconclusive* otherwise.
- **Band** ("about constant"; the statistic is a ratio): *reproduced* if the interval lies within
  [{RATIO_BAND[0]}, {RATIO_BAND[1]}]; *not reproduced* if it lies wholly outside; *inconclusive* otherwise.
- **Exact** (a deterministic quantity, no interval): *reproduced* if within {EXACT_TOLERANCE:.0%} of the
  paper's value, else *not reproduced*.
- A claim measured on fewer than {MIN_SEEDS} seeds is *inconclusive* whatever its interval.

The verdict concerns the claim's direction or form, not the paper's exact number: where the paper
gives one, the column "paper in CI" says whether our interval contains it.
"""


def verdict_direction(est: Estimate, n_seeds: int) -> str:
    if n_seeds < MIN_SEEDS or math.isnan(est.lo):
        return INCONCLUSIVE
    if est.lo > 0:
        return REPRODUCED
    if est.hi < 0:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def verdict_within(est: Estimate, low: float, high: float, n_seeds: int) -> str:
    """Equivalence (low = −δ, high = δ) and band claims."""
    if n_seeds < MIN_SEEDS or math.isnan(est.lo):
        return INCONCLUSIVE
    if low <= est.lo and est.hi <= high:
        return REPRODUCED
    if est.lo > high or est.hi < low:
        return NOT_REPRODUCED
    return INCONCLUSIVE


def verdict_exact(value: float, target: float, tolerance: float = EXACT_TOLERANCE) -> str:
    return REPRODUCED if abs(value / target - 1.0) <= tolerance else NOT_REPRODUCED


@dataclass
class Claim:
    id: str
    source: str  # where in the paper
    claim: str  # what the paper says
    statistic: str  # what we compute
    unit: str
    kind: str  # direction | equivalence | band | exact
    estimate: Estimate
    verdict: str
    paper: float | None = None

    @property
    def paper_in_ci(self) -> bool | None:
        if self.paper is None or self.kind == "exact" or math.isnan(self.estimate.lo):
            return None  # an exact claim's verdict already is the comparison with the paper
        return self.estimate.lo <= self.paper <= self.estimate.hi


def _format(x: float, unit: str) -> str:
    if x is None or math.isnan(x):
        return "n/a"
    return f"{x:+.1f}" if unit in ("pp", "%") else f"{x:.3f}" if unit == "ratio" else f"{x:+.3f}"


def measured(claim: Claim) -> str:
    est, unit = claim.estimate, claim.unit
    suffix = {"pp": " pp", "%": " %", "ratio": "×", "return": ""}[unit]
    if math.isnan(est.lo):  # a ratio over a resample with a zero mean
        return f"{_format(est.mean, unit)}{suffix} [interval undefined]"
    if est.lo == est.hi:
        return _format(est.mean, unit) + suffix
    return f"{_format(est.mean, unit)}{suffix} [{_format(est.lo, unit)}, {_format(est.hi, unit)}]"


class Claims:
    """Builds the claims from a results folder."""

    def __init__(self, res: Results):
        self.res, self.cfg = res, res.config
        self.n_boot = res.n_boot
        self.main = main_runs(self.cfg)
        self.ablation = ablation_runs(self.cfg)
        self.sensitivity = sensitivity_runs(self.cfg)
        self.train_map, self.unseen = self.cfg["train_map"], unseen_layouts(self.cfg)
        self.delta = EQUIVALENCE_MARGIN * float(self.cfg["goal_reward"])
        self.n_seeds = len(res.seeds)

    def values(self, run, value) -> np.ndarray:
        return self.res.per_seed(run.id, value)

    def stat(self, runs: list, value, statistic: Callable) -> Estimate:
        return bootstrap([self.values(run, value) for run in runs], statistic, self.n_boot)

    def best_baseline(self, layouts) -> str:
        """The baseline with the highest mean success rate on ``layouts`` (the paper's 'best-performing
        baseline'), chosen on the point estimate."""
        sr = self.res.eval_metric("success_rate", layouts)
        return max(BASELINES, key=lambda m: self.values(self.main[m], sr).mean())

    def direction(self, id_, source, claim, statistic, unit, est, paper=None) -> Claim:
        return Claim(id_, source, claim, statistic, unit, "direction", est, verdict_direction(est, self.n_seeds), paper)

    # ---- the claims, in the paper's order ----

    def performance(self) -> list[Claim]:
        out = []
        for env, layouts, source, paper_sr, paper_apl in (
                ("training environment", self.train_map, "Table 2, §4.1", 2.0, 7.4),
                ("unseen environments", self.unseen, "Table 3, §4.1, abstract", 12.0, 26.0)):
            best = self.best_baseline(layouts)
            pair = [self.main["clars_dqn"], self.main[best]]
            where = f"{self.train_map}" if isinstance(layouts, str) else f"mean of {len(layouts)} unseen layouts"
            sr = self.stat(pair, self.res.eval_metric("success_rate", layouts), lambda a, b: 100.0 * (a - b))
            apl = self.stat(pair, self.res.eval_metric("average_path_length", layouts),
                            lambda a, b: 100.0 * (1.0 - a / b))
            tag_ = "T2" if isinstance(layouts, str) else "T3"
            out.append(self.direction(
                f"{tag_}-SR", source, f"CLARS-DQN improves the success rate over the best baseline by "
                f"{paper_sr:g}% ({env})", f"SR(CLARS-DQN) − SR({LABELS[best]}), percentage points, {where}",
                "pp", sr, paper_sr))
            out.append(self.direction(
                f"{tag_}-APL", source, f"CLARS-DQN improves the average path length over the best baseline by "
                f"{paper_apl:g}% ({env})", f"relative APL reduction 1 − APL(CLARS-DQN)/APL({LABELS[best]}), %, "
                f"{where}", "%", apl, paper_apl))
        final = self.res.final_return()
        finals = {m: self.values(run, final).mean() for m, run in self.main.items() if m != "clars_dqn"}
        best_final = max(BASELINES, key=finals.get)
        out.append(self.direction(
            "F2-final", "Figure 2, §4.1", "CLARS-DQN outperforms all baselines in final performance",
            f"final return(CLARS-DQN) − final return({LABELS[best_final]}, the best baseline by final return)",
            "return", self.stat([self.main["clars_dqn"], self.main[best_final]], final, lambda a, b: a - b)))
        shaping = [self.main[m] for m in BASELINES if m != "dqn"]
        out.append(self.direction(
            "F2-shaping", "Figure 2, §4.1", "all reward-shaping baselines improve over vanilla DQN",
            "min over IDDQN, EPPE-DQN, Count-based DQN of final return − final return(DQN)", "return",
            self.stat([*shaping, self.main["dqn"]], final, lambda *m: np.minimum.reduce(m[:-1]) - m[-1])))
        return out

    def weight_sensitivity(self) -> list[Claim]:
        ars, iddqn = self.sensitivity["ars_dqn"], self.sensitivity["iddqn"]
        weights = sorted(ars)
        w0, final, out = weights[0], self.res.final_return(), []
        for w in weights[1:]:
            out.append(self.direction(
                f"F3-IDDQN-w{tag(w)}", "Figure 3, §4.1", f"IDDQN's performance degrades at w = {tag(w)}",
                f"final return(IDDQN, w={tag(w0)}) − final return(IDDQN, w={tag(w)})", "return",
                self.stat([iddqn[w0], iddqn[w]], final, lambda a, b: a - b)))
            est = self.stat([ars[w], ars[w0]], final, lambda a, b: a - b)
            out.append(Claim(
                f"F3-ARS-w{tag(w)}", "Figure 3, §4.1", f"ARS-DQN's final reward at w = {tag(w)} is similar to "
                f"w = {tag(w0)}", f"final return(ARS-DQN, w={tag(w)}) − final return(ARS-DQN, w={tag(w0)}); "
                f"δ = {self.delta:g}", "return", "equivalence", est,
                verdict_within(est, -self.delta, self.delta, self.n_seeds)))
            out.append(self.direction(
                f"F3-robust-w{tag(w)}", "Figure 3, §4.1", f"ARS-DQN is more robust to w than IDDQN (w = {tag(w)})",
                f"IDDQN's drop from w={tag(w0)} to w={tag(w)} minus ARS-DQN's drop (final return)", "return",
                self.stat([iddqn[w0], iddqn[w], ars[w0], ars[w]], final, lambda i0, i, a0, a: (i0 - i) - (a0 - a))))
        w_max = weights[-1]
        if w_max != w0:
            est = self.stat([ars[w_max], ars[w0]], self.res.final_abs_w_r_in(), lambda a, b: a / b)
            out.append(Claim(
                "S4.1-wR", "§4.1", "w·R_η stays approximately stable across w (r_η adapts inversely to w)",
                f"final |w·r_in|(w={tag(w_max)}) / final |w·r_in|(w={tag(w0)}) (a fixed r_η would give "
                f"{w_max / w0:g}); band {RATIO_BAND[0]:g}-{RATIO_BAND[1]:g}", "ratio", "band", est,
                verdict_within(est, *RATIO_BAND, self.n_seeds), 1.0))
        return out

    def ablations(self) -> list[Claim]:
        full, no_ars, no_per, no_cl = (self.ablation[k] for k in ("full", "no_ars", "no_per", "no_cl"))
        final = self.res.final_return()
        unseen_sr = self.res.eval_metric("success_rate", self.unseen)
        worst = lambda ars, per, cl: np.minimum(per, cl) - ars  # noqa: E731
        out = [
            self.direction("F4a-ARS", "Figure 4a, §4.3", "removing ARS hurts final performance most",
                           "min(final return w/o PER, w/o CL) − final return w/o ARS", "return",
                           self.stat([no_ars, no_per, no_cl], final, worst)),
            self.direction("T7-ARS", "Table 7, §4.3", "ARS plays the decisive role in generalization",
                           "min(unseen SR w/o PER, w/o CL) − unseen SR w/o ARS, percentage points", "pp",
                           self.stat([no_ars, no_per, no_cl], unseen_sr, lambda a, p, c: 100.0 * worst(a, p, c))),
            self.direction("F4b-PER-early", "Figure 4b, §4.3", "PER speeds up early training",
                           f"mean return over the first {EARLY_FRACTION:.0%} of episodes, CLARS-DQN − w/o PER",
                           "return", self.stat([full, no_per], self.res.early_return(EARLY_FRACTION),
                                               lambda a, b: a - b)),
        ]
        est = self.stat([full, no_per], final, lambda a, b: a - b)
        out.append(Claim("F4b-PER-final", "Figure 4b, §4.3", "PER has minimal effect on final performance",
                         f"final return, CLARS-DQN − w/o PER; δ = {self.delta:g}", "return", "equivalence", est,
                         verdict_within(est, -self.delta, self.delta, self.n_seeds)))
        out += [
            self.direction("F4c-CL-efficiency", "Figure 4c, §4.3", "CL improves training efficiency",
                           f"mean return over all training episodes on {self.train_map} (area under the curve), "
                           "CLARS-DQN − w/o CL", "return",
                           self.stat([full, no_cl], self.res.mean_return(), lambda a, b: a - b)),
            self.direction("F4c-CL-final", "Figure 4c, §4.3", "CL improves final performance",
                           "final return, CLARS-DQN − w/o CL", "return", self.stat([full, no_cl], final,
                                                                                    lambda a, b: a - b)),
            self.direction("T7-CL", "Table 7, §4.3", "CL improves generalization",
                           "unseen SR, CLARS-DQN − w/o CL, percentage points", "pp",
                           self.stat([full, no_cl], unseen_sr, lambda a, b: 100.0 * (a - b))),
        ]
        return out

    def cost(self) -> list[Claim]:
        ars, dqn = ars_dqn_main(self.cfg), self.main["dqn"]
        out = [self.direction(
            "T4-time", "Table 4, §4.2.1", "ARS-DQN costs about 25% more training time per episode than DQN",
            "100 × (s per 100 episodes of ARS-DQN / DQN − 1), %", "%",
            self.stat([ars, dqn], self.res.seconds_per_100, lambda a, b: 100.0 * (a / b - 1.0)), 25.0)]
        seed = self.res.seeds[0]
        ratio = (sum(self.res.summary(ars.id, seed)["parameter_bytes"].values())
                 / sum(self.res.summary(dqn.id, seed)["parameter_bytes"].values()))
        out.append(Claim("T6-memory", "Table 6, §4.2.2", "ARS-DQN doubles the parameter memory of DQN",
                         "parameter bytes of ARS-DQN (Q, target, r_η, critic) / DQN (Q, target)", "ratio", "exact",
                         Estimate(ratio, ratio, ratio), verdict_exact(ratio, 2.0), 2.0))
        return out

    def all(self) -> list[Claim]:
        return [*self.performance(), *self.weight_sensitivity(), *self.ablations(), *self.cost()]


def stages_reached(res: Results) -> str:
    """Which curriculum stage each curriculum run ended on, from the runs' summaries."""
    parts = []
    for key, run in ablation_runs(res.config).items():
        if "--no-cl" in run.flags:
            continue
        ends = [res.summary(run.id, seed).get("stage_changes", []) for seed in res.seeds]
        last = [changes[-1]["map"] if changes else res.config["curriculum_stages"][0] for changes in ends]
        parts.append(f"{ABLATION_LABELS[key]}: {', '.join(last)}")
    return "; ".join(parts)


def _md(text: str) -> str:
    return text.replace("|", "\\|")


def claims_markdown(claims: list[Claim], res: Results) -> str:
    cfg = res.config
    counts = {v: sum(c.verdict == v for c in claims) for v in (REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE)}
    lines = [
        "# The paper's claims, checked", "",
        "Generated by `workflow/scripts/claims.py` from the per-run outputs in this folder; do not edit "
        "(`snakemake` rewrites it, `snakemake verify` checks it).", "",
        f"Seeds per configuration: {len(res.seeds)} ({', '.join(map(str, res.seeds))}); "
        f"{cfg['episodes']} training episodes per run; 95% percentile bootstrap intervals over seeds, "
        f"{res.n_boot} resamples, fixed seed.", "",
        f"**{counts[REPRODUCED]} reproduced, {counts[NOT_REPRODUCED]} not reproduced, "
        f"{counts[INCONCLUSIVE]} inconclusive** at this number of seeds.", "",
        "## Verdict rules", "", VERDICT_RULES,
        "## Definitions", "",
        "- **Best baseline**: of DQN, IDDQN, EPPE-DQN and Count-based DQN, the one with the highest mean "
        "success rate (SR) on the environment compared (training or unseen), chosen once on the point estimate.",
        "- **SR improvement**: the difference in success rate in percentage points (the paper reports SR in %).",
        "- **APL improvement**: the relative reduction of the average path length, 1 − APL(CLARS-DQN) / "
        "APL(best baseline), in %; APL counts a failed task as max_steps, as the paper does.",
        f"- **Final return**: the mean extrinsic episode return (r_ex, the environment's reward alone, comparable "
        f"across methods whatever they shape) over the last {cfg['smoothing_window']} training episodes on "
        f"{cfg['train_map']}; a curriculum run that never reached {cfg['train_map']} has none (nan), and a claim "
        "resting on it is inconclusive: returns on an easier map are not comparable.",
        "- **Curriculum stages reached** by CLARS-DQN and its ablations, per seed: " + stages_reached(res) + ".",
        f"- **Unseen**: the mean over {', '.join(unseen_layouts(cfg))}; training environment: {cfg['train_map']}.",
        f"- **ARS-DQN** is CLARS-DQN without the curriculum; the cost claims use w = {tag(cfg['ars_weight'])}.",
        "", "## Claims", "",
        "| id | source | the paper says | our statistic | paper | measured [95% CI] | verdict | paper in CI |",
        "| --- | --- | --- | --- | ---: | ---: | --- | --- |",
    ]
    for c in claims:
        paper = "" if c.paper is None else f"{c.paper:g}"
        inside = {None: "", True: "yes", False: "no"}[c.paper_in_ci]
        lines.append(f"| {c.id} | {c.source} | {_md(c.claim)} | {_md(c.statistic)} | {paper} | "
                     f"{measured(c)} | **{c.verdict}** | {inside} |")
    return "\n".join(lines) + "\n"


def claims_csv(claims: list[Claim]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["id", "source", "claim", "statistic", "unit", "kind", "paper", "estimate", "lo", "hi",
                     "verdict", "paper_in_ci"])
    for c in claims:
        writer.writerow([c.id, c.source, c.claim, c.statistic, c.unit, c.kind, "" if c.paper is None else c.paper,
                         *(format(x, ".6g") for x in (c.estimate.mean, c.estimate.lo, c.estimate.hi)), c.verdict,
                         {None: "", True: "yes", False: "no"}[c.paper_in_ci]])
    return buf.getvalue()


def write_claims(results_dir, config, out_md, out_csv) -> list[Claim]:
    res = Results(results_dir, config)
    claims = Claims(res).all()
    atomic_write(out_md, claims_markdown(claims, res))
    atomic_write(out_csv, claims_csv(claims))
    return claims


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", required=True, help="results folder (runs/, eval/)")
    parser.add_argument("--config", required=True, help="the folder's effective config (<results>/config.yaml)")
    parser.add_argument("--out", required=True, help="CLAIMS.md to write")
    parser.add_argument("--csv", required=True, help="the same as CSV")
    args = parser.parse_args(argv)
    for c in write_claims(args.results, args.config, args.out, args.csv):
        print(f"{c.id:22s} {measured(c):32s} {c.verdict}")


if __name__ == "__main__":
    main()
