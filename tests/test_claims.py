"""Tests of CLAIMS.md: the t intervals (their coverage, against the percentile bootstrap's), the
verdict rules, and the claims on small synthetic results folders in the env-step format."""

import copy
import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow" / "scripts"))

import analysis  # noqa: E402
import claims  # noqa: E402
import pipeline  # noqa: E402
import stats  # noqa: E402
from analysis import Estimate, Results  # noqa: E402
from runs import PAPER_ARS  # noqa: E402  (the synthetic results' ARS setting)

from clars.io import METRICS, metrics_lines, write_metrics  # noqa: E402

R, NR, INC, NT = claims.REPRODUCED, claims.NOT_REPRODUCED, claims.INCONCLUSIVE, claims.NOT_TESTED
BASE = pipeline.read_yaml(REPO / "workflow" / "config.yaml")


def small_config(**changes) -> dict:
    cfg = copy.deepcopy(BASE)
    cfg.update(total_steps=4000, eval_every=200, seeds=[0, 1, 2], smoothing_window=10, **PAPER_ARS)
    cfg.update(changes)
    return cfg


# ---- intervals ------------------------------------------------------------------------------------


@pytest.mark.parametrize("n_seeds", [3, 5])
def test_t_intervals_keep_their_level(n_seeds):
    coverage = stats.coverage(n_seeds, trials=2000)
    assert min(coverage.values()) >= 0.93, coverage


@pytest.mark.parametrize("n_seeds", [3, 5])
def test_near_the_ends_of_a_rate_and_on_cut_counts_the_intervals_keep_near_their_level(n_seeds):
    """Skewed rates near 0 and 1 cost a mean's interval a few points (CLAIMS.md says so); a count
    cut at the run's length keeps the one-sided claim rule 4 makes from it at its 97.5%."""
    coverage = stats.bounded_coverage(n_seeds)
    assert 0.90 <= min(coverage["rate near 0"], coverage["rate near 1"]) < 0.95, coverage
    assert coverage["difference near 1"] >= 0.93 and coverage["cut counts"] >= 0.97, coverage


def percentile_bootstrap_difference(a, b, rng, n_boot=1000):
    """The percentile bootstrap of mean(a) − mean(b) that CLAIMS.md used before (each group's seeds
    resampled independently), for many problems at once: a, b of shape (problems, seeds)."""
    def resampled_means(g):
        picks = rng.integers(g.shape[1], size=(g.shape[0], n_boot, g.shape[1]))
        return np.take_along_axis(g[:, None, :], picks, axis=2).mean(axis=2)
    diffs = resampled_means(a) - resampled_means(b)
    return np.percentile(diffs, 2.5, axis=1), np.percentile(diffs, 97.5, axis=1)


def test_the_percentile_bootstrap_under_covers_at_3_seeds():
    rng = np.random.default_rng(1)
    (mu_a, sd_a), (mu_b, sd_b) = stats.COVERAGE_A, stats.COVERAGE_B
    a, b = rng.normal(mu_a, sd_a, (1000, 3)), rng.normal(mu_b, sd_b, (1000, 3))
    lo, hi = percentile_bootstrap_difference(a, b, rng)
    assert np.mean((lo <= mu_a - mu_b) & (mu_a - mu_b <= hi)) < 0.85  # the issue measured 76%
    _, lo, hi = stats.linear_combination([a, b], [1.0, -1.0])  # Welch on the same problems
    assert np.mean((lo <= mu_a - mu_b) & (mu_a - mu_b <= hi)) >= 0.93


def test_an_interval_is_clipped_to_what_the_quantity_can_be():
    rates = np.array([0.95, 1.0, 0.99])  # a success rate near 1: its t interval reaches past 1
    assert stats.mean_interval(rates)[2] > 1.0
    est = claims.estimate(stats.mean_interval, rates, bounds=claims.UNIT)
    assert est.hi == 1.0 and est.lo == pytest.approx(stats.mean_interval(rates)[1])
    assert est.at(0.99).hi == 1.0 and est.with_seeds(4).hi == 1.0  # re-taken, it stays inside


def test_interval_edge_cases():
    assert stats.mean_interval([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0)  # no seed varied: the point
    assert all(np.isnan(stats.mean_interval([1.0])[1:]))  # one seed: no interval
    assert np.isnan(stats.ratio_of_means([1.0, 2.0], [0.0, 0.0])[1])  # a ratio over a zero mean
    point, lo, hi = stats.linear_combination([[1.0, 2.0, 3.0], [1.0, 1.0, 1.0]], [1.0, -1.0])
    assert point == 1.0 and hi - point == pytest.approx(4.3027 * 1 / np.sqrt(3), abs=1e-3)  # df = 2
    ratio, lo, hi = stats.paired_ratio([2.0, 2.2, 1.8], [1.0, 1.1, 0.9])
    assert (ratio, lo, hi) == pytest.approx((2.0, 2.0, 2.0))  # the same ratio in every pair


# ---- verdict rules ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("lo", "hi", "n", "verdict"), [
    (0.1, 0.5, 3, R), (-0.5, -0.1, 3, NR), (-0.1, 0.5, 3, INC), (0.0, 0.5, 3, INC), (0.1, 0.5, 1, INC),
    (float("nan"), float("nan"), 3, INC)])
def test_verdict_direction(lo, hi, n, verdict):
    assert claims.verdict_direction(Estimate((lo + hi) / 2, lo, hi), n) == verdict


@pytest.mark.parametrize(("lo", "hi", "verdict"), [
    (-0.05, 0.05, R), (0.15, 0.3, NR), (-0.4, -0.2, NR), (-0.05, 0.2, INC), (-0.3, 0.3, INC)])
def test_verdict_within(lo, hi, verdict):
    assert claims.verdict_within(Estimate((lo + hi) / 2, lo, hi), -0.1, 0.1, 3) == verdict


def test_verdict_differs_and_exact_and_combine():
    assert claims.verdict_differs(Estimate(2.0, 1.5, 2.5), 1.0, 3) == R
    assert claims.verdict_differs(Estimate(1.0, 0.5, 1.5), 1.0, 3) == INC  # never "not reproduced"
    assert claims.verdict_exact(1.99, 2.0) == R and claims.verdict_exact(1.5, 2.0) == NR
    assert claims.combine([R, R]) == R and claims.combine([R, NR, INC]) == NR and claims.combine([R, INC]) == INC
    assert claims.combine([NT, NT]) == NT and claims.combine([R, NT]) == INC


# ---- synthetic results folder (env-step format) --------------------------------------------------

# Per-configuration quality in [0, 1]: the final greedy success rate, and how fast the curves rise.
QUALITY = {"dqn": 0.3, "iddqn": 0.6, "eppe_dqn": 0.4, "count_dqn": 0.5, "clars_dqn": 0.9,
           "clars_dqn_no_ars": 0.35, "clars_dqn_no_per": 0.88, "her_dqn": 0.95}
EPISODE_STEPS = 20  # env steps per synthetic episode
STAGE_ENDS = {"clars_dqn": (0.10, 0.20), "clars_dqn_no_per": (0.15, 0.30), "clars_dqn_no_ars": (0.3, 0.6)}


def quality(run_id: str) -> float:
    if run_id.startswith("iddqn_w"):
        return 0.6 - (float(run_id[7:]) - 0.1)  # IDDQN degrades as w grows
    if run_id.startswith("ars_dqn_w"):
        return 0.8  # ARS-DQN does not
    return QUALITY[run_id]


def make_results(root: Path, cfg: dict, curriculum_done: bool = True, noise: float = 0.01) -> Path:
    """A results folder (runs/, eval/, benchmarks/, config.yaml) for every run of ``cfg``: metrics
    with env_steps and greedy evaluations, summaries with stage changes in env steps."""
    root, total = Path(root), cfg["total_steps"]
    for run in pipeline.all_runs(cfg).values():
        q = quality(run.id)
        curriculum = run.method == "clars_dqn" and "--no-cl" not in run.flags
        r_eta = {"network": {"r_eta": 1000}, "q_features": {"r_head": 4}}[cfg["ars_reward"]]  # r_η's own parameters
        n_bytes = {"q": 1000, "target": 1000, **({**r_eta, "critic": 996} if run.has_ars else {})}
        for seed in cfg["seeds"]:
            rng = np.random.default_rng([seed, len(run.id)])
            folder = root / "runs" / run.id / f"seed{seed}"
            folder.mkdir(parents=True)
            ends = [int(f * total) for f in STAGE_ENDS[run.id]] if curriculum else []
            if curriculum and not curriculum_done:
                ends = []  # stuck on the first stage
            changes = [{"episode": end // EPISODE_STEPS, "env_steps": end, "stage": k + 2,
                        "map": cfg["curriculum_stages"][k + 1], "success_rate": 0.8} for k, end in enumerate(ends)]
            solved = curriculum_done or not curriculum
            records = []
            for e in range(total // EPISODE_STEPS):
                steps = (e + 1) * EPISODE_STEPS
                stage = 1 + sum(steps > end for end in ends)
                progress = min(1.0, 2 * steps / total)
                record = {"env_steps": steps, "episode": e + 1, "stage": stage,
                          "map": cfg["curriculum_stages"][stage - 1] if curriculum else cfg["train_map"],
                          "return_ex": -1 + 2 * q * progress + noise * rng.standard_normal(), "length": 20,
                          "success": False, "wall": {"total": e * 0.1}}
                if run.has_ars:
                    record["w_r_in"] = 0.01 * (1 + 0.1 * rng.standard_normal())
                    record["w_r_spread"] = 0.003
                if steps % cfg["eval_every"] == 0:
                    rate = q * progress if solved else 0.05
                    # little noise: the curves are flat over their last fifth, as CLAIMS.md's gate asks
                    record["greedy_success_rate"] = float(np.clip(rate + 0.005 * rng.standard_normal(), 0, 1))
                records.append(record)
            write_metrics(folder, records)
            wall = {"network": 2.0, "ars": 1.0 if run.has_ars else 0.0, "other": 5.0}
            wall["total"] = sum(wall.values())
            summary = {"method": run.method, "seed": seed, "config": pipeline.training_config(cfg, run),
                       "env_steps": total, "episodes": total // EPISODE_STEPS, "wall": wall,
                       "seconds_per_100_episodes": 100 * wall["total"] / (total // EPISODE_STEPS),
                       "parameter_bytes": n_bytes, "stage_changes": changes}
            (folder / "summary.json").write_text(json.dumps(summary))
            for layout in cfg["eval_layouts"]:
                sr = q if solved else 0.05
                sr = float(np.clip(sr - (0.1 if layout != cfg["train_map"] else 0.0) + noise * rng.standard_normal(),
                                   0, 1))
                out = root / "eval" / run.id / f"seed{seed}" / f"{layout}.json"
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_text(json.dumps({"success_rate": sr, "average_path_length": 20 + 60 * (1 - sr),
                                           "spl": 0.95 * sr, "n_tasks": 100, "map": layout, "tasks": []}))
            tsv = root / "benchmarks" / "train" / run.id / f"seed{seed}.tsv"
            tsv.parent.mkdir(parents=True, exist_ok=True)
            tsv.write_text("s\tmax_rss\n100\t0.2\n")  # 0.2 MiB: 4000 bytes of parameters are 1.9% of it
    write_bench(root)
    (root / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return root


def write_bench(root: Path, ars_over_dqn: float = 1.25, greedy_step_over_dqn: float = 1.01) -> None:
    """A clars bench result (per-run wall times): three repeats, every method once per repeat, the
    repeats on a machine whose speed varies a little; ARS-DQN's episodes as long as DQN's. Its
    greedy steps: ten rounds, CLARS-DQN's step ``greedy_step_over_dqn`` times every baseline's."""
    seconds = {"dqn": 5.0, "iddqn": 5.05, "eppe_dqn": 5.2, "count_dqn": 5.3, "ars_dqn": 5.0 * ars_over_dqn,
               "clars_dqn": 6.5}
    methods = {}
    for method, s in seconds.items():
        runs = []
        for seed, load in zip([0, 1, 2], [1.0, 1.03, 0.98], strict=True):
            total = s * load
            ars = 0.18 * total if method in ("ars_dqn", "clars_dqn") else 0.0
            runs.append({"method": method, "seed": seed, "episodes": 100, "env_steps": 2000,
                         "wall": {"ars": ars, "network": 0.05 * total, "other": 0.95 * total - ars, "total": total}})
        methods[method] = {"runs": runs}
    loads = 1.0 + 0.02 * np.sin(np.arange(10))
    greedy = {m: {"rounds": list(300.0 * loads * (greedy_step_over_dqn if m == "clars_dqn" else 1.0))}
              for m in seconds}
    path = root / "benchmarks" / "bench.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"schema": "clars-bench/3", "methods": methods, "inference": {"methods": greedy}}))


def found(root: Path, cfg: dict) -> tuple[dict, dict]:
    """(claims by id, rows by id)."""
    built = claims.Claims(Results(root, cfg)).all()
    return {c.id: c for c in built}, {r.id: r for r in claims.rows(built)}


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    cfg = small_config()
    return make_results(tmp_path_factory.mktemp("results"), cfg), cfg


# ---- claims ---------------------------------------------------------------------------------------


def test_r_etas_memory_is_judged_only_where_it_is_a_network_of_its_own(tmp_path):
    """With r_η a head on the Q-network's features (q_features), the paper's "r_η as large as the
    Q-network" cannot be tested here: T6's rows that count r_η say so, and the critic's is judged."""
    cfg = small_config(ars_reward="q_features")
    _, by_row = found(make_results(tmp_path, cfg), cfg)
    for id_ in ("T6-total", "T6-r_eta"):
        assert by_row[id_].verdict == NT and by_row[id_].cause == "implementation-specific", by_row[id_]
    assert by_row["T6-r_eta"].estimate.mean == pytest.approx(4 / 1000)
    assert "linear head on the Q-network's features" in by_row["T6-total"].reason
    assert by_row["T6-critic"].verdict == R


def test_claims_on_designed_results(synthetic):
    root, cfg = synthetic
    by_claim, by_row = found(root, cfg)
    # CLARS-DQN (0.9) is far above the best baseline, IDDQN (0.6): +30 pp, or +50% relative.
    t2 = by_row["T2-SR"]
    assert t2.verdict == R and [x.name for x in t2.readings] == ["pp", "relative"]
    assert t2.readings[0].estimate.mean == pytest.approx(30, abs=3)
    assert t2.readings[1].estimate.mean == pytest.approx(50, abs=5)
    assert by_claim["T2"].verdict == R and by_claim["T3"].verdict == R
    assert by_claim["F3-IDDQN"].verdict == R  # IDDQN degrades with w by construction
    assert by_claim["F3-ARS"].verdict == R and len(by_claim["F3-ARS"].rows) == 3  # every pair of weights
    assert by_claim["F4a-ARS-most"].verdict == R  # without ARS (0.35) is the worst ablation
    assert by_claim["F2-final"].verdict == R and len(by_claim["F2-final"].rows) == 4
    assert by_claim["F2-efficiency"].verdict == R  # CLARS-DQN solves fishbone first
    assert by_claim["F4c-CL"].verdict == R
    # PER: faster through each stage by construction; the last stage starts later without PER.
    assert [by_row[f"F4b-PER-stage{k}"].verdict for k in (1, 2)] == [R, R]
    assert by_row["T6-total"].verdict == R and by_row["T6-total"].estimate.mean == pytest.approx(3996 / 2000)
    assert by_row["T6-share"].verdict == R and [x.name for x in by_row["T6-share"].readings] == ["extra", "all"]
    assert by_row["T4-time"].verdict == R and by_row["T4-time"].estimate.mean == pytest.approx(25.0)
    assert [x.name for x in by_row["T4-time"].readings] == ["per 1000 env steps", "per 100 episodes"]
    assert by_claim["T4-baselines"].verdict == R
    assert by_row["T5-ARS"].verdict == R and by_claim["T5-split"].verdict == INC  # two of its three rows untested
    assert by_row["T5-DQN"].verdict == NT and by_row["T5-other"].cause == "implementation-specific"
    # CLARS-DQN's greedy step 1% above every baseline's, within the ±10% of "comparable"
    assert by_claim["S4.1-inference"].verdict == R and len(by_claim["S4.1-inference"].rows) == 4
    assert by_row["S4.1-inference-dqn"].estimate.mean == pytest.approx(1.0)
    # never judged: a hypothesis, a machine-specific number
    assert {by_claim[i].verdict for i in ("S4.1-wR", "T5-absolute")} == {NT}
    assert all(c.quote and c.rows for c in by_claim.values())
    # every row says why, decided ones too: where the interval lies, or how far an exact value is from the paper's
    assert all(r.reason for r in by_row.values())
    assert t2.reason == "each reading's interval lies above 0"
    assert by_row["T6-total"].reason.startswith("-0.1% from the paper's value")


def test_the_first_lines_say_what_the_runs_reached(synthetic):
    root, cfg = synthetic
    built = claims.Claims(Results(root, cfg))
    res, runs = built.res, pipeline.all_runs(cfg).values()
    plain = [res.eval(r.id, s, "fishbone")["success_rate"] for r in runs if not r.has_curriculum for s in res.seeds]
    text = claims.outcome(built)
    assert text.startswith("What the runs reached: on fishbone")
    assert f"without a curriculum end at {min(plain):.2f}–{max(plain):.2f} greedy success" in text
    assert "reached fishbone on 9 of 9 runs" in text and "5 unseen layouts" in text


def test_the_first_lines_give_each_verdict_in_a_line():
    def row(verdict, reason):
        reading = claims.Reading("", "steps", Estimate(-5.0, -8.0, -2.0))
        return claims.Row(f"x-{verdict}", "a − b", "direction", [reading], verdict, reason)

    built = [claims.Claim("A1", "p", "§1", "a holds", "q", [row(R, "the interval lies above 0")]),
             claims.Claim("B1", "p", "§2", "b holds", "q", [row(R, "above"), row(NR, "the interval lies below 0")]),
             claims.Claim("C1", "p", "§3", "c holds", "q", [row(INC, "still learning: C"), row(NT, "a hypothesis")]),
             claims.Claim("C2", "p", "§3", "c2 holds", "q", [row(INC, "still learning: C2")]),
             claims.Claim("D1", "p", "§4", "d holds", "q", [row(NT, "a hypothesis")])]
    reading = built[1].rows[1].readings[0]
    assert claims.findings(built) == [
        "- **reproduced** (1): a holds ([A1](#a1)).",
        f"- **not reproduced** (1): b holds ([B1](#b1)): a − b, {claims.measured(reading)}.",  # the rejecting row
        "- **inconclusive** (2), by first cause: still learning 2.",
        "- **not tested** (1), by reason: a hypothesis 1."]


def test_a_reference_method_is_said_apart_and_judges_nothing(tmp_path):
    cfg = small_config(reference_methods=["her_dqn"])
    root = make_results(tmp_path / "r", cfg)
    built = claims.Claims(Results(root, cfg))
    res = built.res

    def span(run_id):
        values = [res.eval(run_id, s, "fishbone")["success_rate"] for s in res.seeds]
        return f"{min(values):.2f}–{max(values):.2f}"

    text = claims.outcome(built)
    # HER (0.95, the best) is not among the paper's configurations, whose best without a curriculum is 0.8
    plain = [res.eval(r.id, s, "fishbone")["success_rate"] for r in claims.judged_runs(cfg) if not r.has_curriculum
             for s in res.seeds]
    assert max(plain) < 0.85 and f"without a curriculum end at {min(plain):.2f}–{max(plain):.2f}" in text
    assert (f"DQN + HER (not in the paper), a reference that judges no claim, ends at {span('her_dqn')} on fishbone, "
            f"against DQN's {span('dqn')} and CLARS-DQN's {span('clars_dqn')}; on the unseen layouts its mean is "
            in text)
    assert "of 12 configurations" in claims.evidence_limits(built)
    for seed in res.seeds:  # every seed the same: one value, not "0.95–0.95"
        path = root / "eval" / "her_dqn" / f"seed{seed}" / "fishbone.json"
        path.write_text(json.dumps({**json.loads(path.read_text()), "success_rate": 0.95}))
    assert "a reference that judges no claim, ends at 0.95 on fishbone," in claims.outcome(
        claims.Claims(Results(root, cfg)))
    # and the claims are those of the same results without it
    assert found(root, cfg)[1].keys() == found(make_results(tmp_path / "p", small_config()), small_config())[1].keys()


def test_every_claim_quoted_in_claims_yaml_is_judged_and_no_other(synthetic):
    root, cfg = synthetic
    by_claim, _ = found(root, cfg)
    assert list(by_claim) == list(claims.paper_claims())  # CLAIMS.md's order is the file's
    for id_, text in claims.paper_claims().items():
        built = by_claim[id_]
        assert (built.source, built.title, built.quote) == (text["source"], text["title"], text["quote"])


def test_an_unfinished_curriculum_decides_nothing_about_the_final_model(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg, curriculum_done=False)
    by_claim, by_row = found(root, cfg)
    for id_ in ("T2-SR", "T2-APL", "T3-SR", "F2-final-iddqn", "F2-optimum", "T7-ARS-SR", "F4a-ARS-final",
                "F2-efficiency-iddqn", "F4c-CL-efficiency", "F4b-PER-stage2", "A-PER-stability"):
        assert by_row[id_].verdict == INC and by_row[id_].cause == "curriculum incomplete", id_
    assert "0/3 seeds" in by_row["T2-SR"].reason
    assert by_claim["T2"].verdict == INC and by_claim["T2"].causes == "curriculum incomplete"
    # The first stage was reached: its row counts the steps there, and neither configuration passed it.
    assert by_row["F4b-PER-stage1"].reason == "target not reached: by no run of either configuration"
    # Claims without a curriculum run are decided as before.
    assert by_claim["F3-IDDQN"].verdict == R and by_claim["T6-memory"].verdict == R


def test_equivalence_needs_converged_runs(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    for seed in cfg["seeds"]:  # ARS-DQN w=0.5 fails on fishbone in one seed
        path = root / "eval" / "ars_dqn_w0.5" / f"seed{seed}" / "fishbone.json"
        data = json.loads(path.read_text())
        data["success_rate"] = 0.1 if seed == 0 else data["success_rate"]
        path.write_text(json.dumps(data))
    _, by_row = found(root, cfg)
    row = by_row["F3-ARS-w0.1-w0.5"]
    assert row.verdict == INC and row.reason.startswith("not converged: ARS-DQN w=0.5") and "2/3 seeds" in row.reason
    assert by_row["F3-ARS-w0.1-w0.3"].verdict == R
    assert by_row["F3-robust-w0.5"].cause == "not converged"


def test_a_run_that_never_reaches_the_target_counts_as_its_length(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    for seed in cfg["seeds"]:  # ARS-DQN w=0.1 (CLARS-DQN w/o CL) never solves fishbone
        run = root / "runs" / "ars_dqn_w0.1" / f"seed{seed}"
        lines = [json.loads(line) for line in metrics_lines(run)]
        for record in lines:
            if "greedy_success_rate" in record:
                record["greedy_success_rate"] = 0.1
        write_metrics(run, lines)
    claims_ = claims.Claims(Results(root, cfg))
    assert claims_.steps_to("ars_dqn_w0.1", 0, claims.SOLVED_SR) == (cfg["total_steps"], False)
    _, by_row = found(root, cfg)
    # a lower bound for the slower configuration can only understate CLARS-DQN's lead: decided
    assert by_row["F4c-CL-efficiency"].verdict == R
    assert by_row["F4c-CL-efficiency"].reason.startswith("the interval lies above 0, counting the runs that never got "
                                                         "there as their length (ARS-DQN w=0.1 reached it in 0/3")
    # and the difference is shown as the bound it is, not as an interval
    reading = by_row["F4c-CL-efficiency"].readings[0]
    assert reading.bound == "≥" and claims.measured(reading).startswith("≥ ") and "[" not in claims.measured(reading)
    # a bound on the side claimed faster could overturn the row: undecided, in the same words
    run = root / "runs" / "clars_dqn" / "seed0"
    write_metrics(run, [{**record, "greedy_success_rate": 0.1} if "greedy_success_rate" in record else record
                        for record in map(json.loads, metrics_lines(run))])
    _, by_row = found(root, cfg)
    assert by_row["F2-efficiency-iddqn"].reason == "target not reached: CLARS-DQN reached it in 2/3 seeds"


def test_a_benchmark_of_another_ars_judges_no_ars_dqn_time(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    bench = root / "benchmarks" / "bench.json"
    data = json.loads(bench.read_text())
    data["settings"] = {"config": {**cfg, "ars_reward": "q_features", "ars_learning_rate": 1e-4}}
    bench.write_text(json.dumps(data))
    _, by_row = found(root, cfg)
    for id_ in ("T4-time", "T5-ARS"):  # ARS-DQN's time: of another ARS than the runs'
        assert by_row[id_].verdict == NT, id_
        assert "another ARS" in by_row[id_].reason and "ars_reward 'q_features' against 'network'" in by_row[id_].reason
    # The baselines' overheads and the greedy step read no r: judged as with the runs' own ARS.
    assert by_row["T4-overhead-iddqn"].verdict != NT and by_row["S4.1-inference-dqn"].verdict != NT
    data["settings"] = {"config": cfg}
    bench.write_text(json.dumps(data))
    _, by_row = found(root, cfg)
    assert by_row["T4-time"].verdict != NT and by_row["T5-ARS"].verdict != NT


def test_cost_claims_without_a_controlled_benchmark_are_not_tested(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    (root / "benchmarks" / "bench.json").unlink()
    by_claim, by_row = found(root, cfg)
    assert by_claim["T4-time"].verdict == NT and "bench.json" in by_row["T4-time"].reason
    assert by_claim["S4.1-inference"].verdict == NT and "bench.json" in by_row["S4.1-inference-dqn"].reason
    write_bench(root, ars_over_dqn=1.9, greedy_step_over_dqn=1.3)  # 90%: outside [12.5%, 50%]; 30%: not comparable
    by_claim, by_row = found(root, cfg)
    assert by_row["T4-time"].verdict == NR and by_claim["S4.1-inference"].verdict == NR
    bench = root / "benchmarks" / "bench.json"
    data = json.loads(bench.read_text())
    for run in data["methods"]["ars_dqn"]["runs"]:  # ARS-DQN's episodes twice as long: per episode +280%
        run["episodes"] = 50
    bench.write_text(json.dumps(data))
    _, by_row = found(root, cfg)
    assert by_row["T4-baselines-iddqn"].verdict == R  # slower than IDDQN in both units
    assert by_row["T4-time"].verdict == NR  # 90% and 280%: both outside the band
    write_bench(root)
    data = json.loads(bench.read_text())
    for run in data["methods"]["ars_dqn"]["runs"]:  # ARS-DQN's episodes half as long: per episode −37.5%
        run["episodes"] = 200
    bench.write_text(json.dumps(data))
    _, by_row = found(root, cfg)
    # each reading decided, the other way: no number of repeats brings them to one verdict
    assert by_row["T4-baselines-iddqn"].reason == ("readings disagree: reproduced vs not reproduced; at the measured "
                                                   "means and spreads no number of benchmark repeats up to "
                                                   f"{claims.MOST_SEEDS} would decide it")
    bench.write_text(json.dumps({"schema": "clars-bench/1", "methods": {"dqn": {"runs": [{"seed": 0}]}}}))
    by_claim, _ = found(root, cfg)  # an older benchmark without per-run wall times
    assert {by_claim[i].verdict for i in ("T4-time", "T4-baselines", "T5-split", "T5-absolute",
                                          "S4.1-inference")} == {NT}


def test_one_seed_is_always_inconclusive(tmp_path):
    cfg = small_config(seeds=[0])
    root = make_results(tmp_path / "r", cfg)
    built = claims.Claims(Results(root, cfg)).all()
    pipeline_rows = [r for r in claims.rows(built) if r.kind not in ("exact", NT)
                     and not r.id.startswith(("T4", "T5", "S4.1-inference"))]  # the benchmark's own repeats
    assert {r.verdict for r in pipeline_rows} == {INC}


def test_files_are_deterministic_and_complete(synthetic, tmp_path):
    root, cfg = synthetic
    first = claims.write_claims(root, root / "config.yaml", tmp_path / "a.md", tmp_path / "a.csv")
    claims.write_claims(root, root / "config.yaml", tmp_path / "b.md", tmp_path / "b.csv")
    assert (tmp_path / "a.md").read_bytes() == (tmp_path / "b.md").read_bytes()
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    md = (tmp_path / "a.md").read_text()
    assert f"**{len(first)} claims, tested by {len(claims.rows(first))} rows" in md
    assert "## Intervals" in md and "| 3 |" in md and "Welch" in md
    for c in first:
        assert f"### {c.id}" in md and f"> {c.quote}" in md
    lines = list(csv.DictReader((tmp_path / "a.csv").open()))
    assert len(lines) == sum(len(r.readings) for r in claims.rows(first))
    assert {line["claim"] for line in lines} == {c.id for c in first}


def test_claims_do_not_read_the_episode_budget(synthetic, tmp_path):
    root, cfg = synthetic
    assert "episodes" not in cfg  # the env-step config; a stale key would fail loudly here
    claims.write_claims(root, root / "config.yaml", tmp_path / "c.md", tmp_path / "c.csv")
    assert f"{cfg['total_steps']:,} environment steps per run" in (tmp_path / "c.md").read_text()


def test_late_slope_is_the_change_across_the_last_fifth_with_each_seed_its_own_level():
    steps = np.arange(0, 100001, 4000)
    rising = [(steps, 0.1 * k + 0.5 * steps / 100000) for k in range(3)]  # +0.1 per 20000 steps, any level
    slope = analysis.late_slope(rising, 100000)
    assert slope.change == pytest.approx(0.1) and slope.lo == pytest.approx(0.1) and slope.verdict == "still learning"
    rng = np.random.default_rng(0)
    flat = [(steps, 0.9 + 0.01 * rng.standard_normal(len(steps))) for _ in range(5)]
    assert analysis.late_slope(flat, 100000).verdict == "flat"
    assert np.isnan(analysis.late_slope([(steps[:20], steps[:20] * 0.0)], 100000).change)  # no late evaluations


def test_a_configuration_still_learning_decides_no_final_level(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    _, flat = found(root, cfg)
    for seed in cfg["seeds"]:  # CLARS-DQN's greedy SR still climbs steeply over its last fifth
        run = root / "runs" / "clars_dqn" / f"seed{seed}"
        lines = [json.loads(line) for line in metrics_lines(run)]
        for record in lines:
            if "greedy_success_rate" in record and record["env_steps"] > 0.8 * cfg["total_steps"]:
                record["greedy_success_rate"] -= 2.0 * (cfg["total_steps"] - record["env_steps"]) / cfg["total_steps"]
        write_metrics(run, lines)
    _, by_row = found(root, cfg)
    for row in ("T2-SR", "F2-final-dqn", "F2-optimum", "T3-SR"):
        assert by_row[row].verdict == INC and by_row[row].reason.startswith("still learning: CLARS-DQN"), row
        assert "; its measured change itself lies beyond that, which more seeds cannot flatten" in by_row[row].reason
    assert by_row["F3-IDDQN-w0.3"].verdict == R  # rows about other configurations are still decided
    # The gated rows still say which way they lean: where the same intervals lie with the curves flat.
    assert flat["T2-SR"].verdict == R and flat["F2-final-dqn"].verdict == R
    for row in ("T2-SR", "F2-final-dqn"):
        assert by_row[row].reason.endswith(f"; as measured, {flat[row].reason}: the paper's way"), row


def with_moments(group, n: int) -> np.ndarray:
    """n values with the group's mean and sample standard deviation."""
    z = np.linspace(-1.0, 1.0, n)
    return group.mean() + group.std(ddof=1) * z / z.std(ddof=1)


def test_an_interval_at_more_seeds_is_that_of_groups_with_the_same_means_and_spreads():
    a, b = np.array([0.0, 0.1, 0.2]), np.array([0.05, 0.15, 0.0])
    for n in (3, 5, 12):
        grown = [with_moments(a, n), with_moments(b, n)]
        assert np.allclose(stats.linear_combination([a, b], [1.0, -1.0], seeds=n),
                           stats.linear_combination(grown, [1.0, -1.0]))
        assert np.allclose(stats.ratio_of_means(a + 1, b + 1, seeds=n), stats.ratio_of_means(*[g + 1 for g in grown]))
    wide, narrow = (claims.estimate(stats.mean_interval, a).with_seeds(n) for n in (4, 40))
    assert wide.lo < narrow.lo < narrow.mean < narrow.hi < wide.hi and narrow.mean == pytest.approx(a.mean())


def seeds_said(reason: str) -> int | None:
    """The seed count an undecided row's reason names (None: no number would)."""
    said = reason.split("at the measured means and spreads ")[1]
    return None if said.startswith("no number") else int(said.split()[0])


def test_a_curve_not_shown_flat_says_how_many_seeds_would_show_it_flat():
    steps = np.arange(0, 100001, 4000)
    rng = np.random.default_rng(5)
    noisy = [(steps, 0.8 + 0.03 * rng.standard_normal(len(steps))) for _ in range(3)]  # flat, 5 noisy points each
    slope = analysis.late_slope(noisy, 100000)
    assert slope.verdict == "undecided" and abs(slope.change) < analysis.FLAT_CHANGE
    # The projection is the fit of more seeds like these: each seed twice gives the half-width it projects for 6
    twice = analysis.late_slope(noisy * 2, 100000)
    assert twice.change == pytest.approx(slope.change)
    assert slope.half_width_at(6) == pytest.approx((twice.hi - twice.lo) / 2, rel=0.03)
    more = slope.seeds_to_flatten(claims.MOST_SEEDS)
    assert abs(slope.change) + slope.half_width_at(more) <= analysis.FLAT_CHANGE
    assert abs(slope.change) + slope.half_width_at(more - 1) > analysis.FLAT_CHANGE and more == 7
    rising = [(steps, 0.5 * steps / 100000 + 0.06 * rng.standard_normal(len(steps))) for _ in range(3)]
    assert analysis.late_slope(rising, 100000).seeds_to_flatten(claims.MOST_SEEDS) is None  # a longer run's work


def test_an_undecided_row_says_how_many_seeds_would_decide_it(synthetic):
    root, cfg = synthetic
    claims_ = claims.Claims(Results(root, cfg))
    delta = claims_.delta
    a, b = np.array([0.0, 0.1, 0.2]), np.array([0.05, 0.15, 0.0])  # difference ≈ 0.03, spread ~0.1 per seed

    def interval(n, level=stats.LEVEL):
        return stats.linear_combination([with_moments(a, n), with_moments(b, n)], [1.0, -1.0], level)

    direction = claims_.row("x", "a − b", "direction", [claims.Reading("", "return", claims.estimate(
        stats.linear_combination, [a, b], [1.0, -1.0]))])
    assert direction.verdict == INC and direction.reason.startswith("interval too wide")
    n = seeds_said(direction.reason)  # the first count whose 95% interval excludes 0
    assert interval(n)[1] > 0 >= interval(n - 1)[1]
    # "similar": the 90% interval of the difference inside ±δ at n seeds, not at n − 1
    for gap, verdict in ((0.0, R), (2 * delta, NR)):  # a difference outside ±δ is decided too, the other way
        est = claims.estimate(stats.linear_combination, [a, b - gap], [1.0, -1.0], level=claims.EQUIVALENCE_LEVEL)
        row = claims_.row("x", "a − b", "equivalence", [claims.Reading("", "return", est)], "", (-delta, delta))
        n = seeds_said(row.reason)
        assert claims.verdict_within(est.with_seeds(n), -delta, delta, n) == verdict
        assert claims.verdict_within(est.with_seeds(n - 1), -delta, delta, n - 1) == INC
    # a mean on the edge itself: no number of seeds decides it
    even = claims.estimate(stats.linear_combination, [a, a], [1.0, -1.0])
    row = claims_.row("x", "a − a", "direction", [claims.Reading("", "return", even)])
    assert seeds_said(row.reason) is None and f"up to {claims.MOST_SEEDS}" in row.reason


def test_every_ars_claim_says_whether_ars_was_active(synthetic, tmp_path):
    root, cfg = synthetic
    by_claim, _ = found(root, cfg)
    for claim in claims.ARS_CLAIMS:
        assert "CLARS-DQN 0.0030" in by_claim[claim].note and "λ3 = 0.01" in by_claim[claim].note, claim
    assert "Was ARS active" not in by_claim["T2"].note
    older = make_results(tmp_path / "r", cfg)  # runs that did not log the spread
    for path in (older / "runs").glob(f"*/seed*/{METRICS}"):
        write_metrics(path.parent, [{k: v for k, v in json.loads(line).items() if k != "w_r_spread"}
                                    for line in metrics_lines(path.parent)])
    by_claim, _ = found(older, cfg)
    assert "predate the r_η spread" in by_claim["F3-ARS"].note


def test_holm_holds_a_claim_of_many_rows_to_the_level_of_one(tmp_path):
    """Three seeds each; "direction" rows whose statistic is below 0 (against the paper). A weak row
    (95% interval below 0, its α/3 interval not) alone in a claim stays not reproduced; beside two
    undecided rows it fails Holm's first step (α/3); after a strong row it needs only α/2, and holds."""
    cfg = small_config()
    claims_ = claims.Claims(Results(make_results(tmp_path / "r", cfg), cfg))

    def row(values):
        est = claims.estimate(stats.mean_interval, np.asarray(values, float))
        return claims_.row("r", "statistic", "direction", [claims.Reading("", "return", est)])

    strong, weak, undecided = [-1.05, -1.0, -0.95], [-1.25, -1.0, -0.75], [-1.0, 0.0, 1.0]
    assert row(weak).verdict == NR and row(weak).judge(1 / 3) != NR and row(weak).judge(1 / 2) == NR
    for rows, after in [([weak], [NR]), ([weak, undecided, undecided], [INC, INC, INC]),
                        ([weak, strong, undecided], [NR, NR, INC])]:
        built = [row(values) for values in rows]
        claims.family_wise(built)
        assert [r.verdict for r in built] == after
        assert claims.combine([r.verdict for r in built]) == (NR if NR in after else INC)
    failed = [row(weak), row(undecided), row(undecided)]
    claims.family_wise(failed)
    assert failed[0].reason.startswith("family-wise: ") and "3 tested rows (α/3)" in failed[0].reason
