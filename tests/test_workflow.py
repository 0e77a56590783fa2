"""Tests of the pipeline: the run registry and the clars train arguments, the tables' intervals,
the tables, claims, figures, provenance and verify on small synthetic results folders, and the
Snakemake DAG (dry runs only: the smoke profile's real run is in .ci/run). The claims' own
statistics and verdict rules are tested in tests/test_claims.py."""

import copy
import csv
import json
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path
from urllib.parse import quote

import numpy as np
import pytest
import torch
import yaml
from matplotlib.colors import to_hex

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow" / "scripts"))

import analysis  # noqa: E402
import claims  # noqa: E402
import figures  # noqa: E402
import pipeline  # noqa: E402
import provenance  # noqa: E402
import quoted  # noqa: E402
import stats  # noqa: E402
import tables  # noqa: E402
import verify  # noqa: E402
from analysis import Estimate, Results, mean_ci, moving_average  # noqa: E402
from runs import PAPER_ARS  # noqa: E402  (the synthetic results' ARS setting)

from clars.io import METRICS, metrics_lines, write_metrics  # noqa: E402

BASE = pipeline.read_yaml(REPO / "workflow" / "config.yaml")


def small_config(**changes) -> dict:
    cfg = copy.deepcopy(BASE)
    cfg.update(total_steps=800, eval_every=40, seeds=[0, 1, 2], bootstrap_samples=300, smoothing_window=10,
               **PAPER_ARS)
    cfg.update(changes)
    return cfg


# ---- synthetic results folder --------------------------------------------------------------------

# Per-method quality in [0, 1]: success rate, and how fast and how far the reward curve rises.
QUALITY = {"dqn": 0.3, "iddqn": 0.6, "eppe_dqn": 0.4, "count_dqn": 0.5, "clars_dqn": 0.9,
           "clars_dqn_no_ars": 0.35, "clars_dqn_no_per": 0.88, "ars_dqn": 0.8, "her_dqn": 0.7}


def quality(run_id: str) -> float:
    if run_id.startswith("iddqn_w"):
        return 0.6 - (float(run_id[7:]) - 0.1)  # IDDQN degrades as w grows
    if run_id.startswith("ars_dqn_w"):
        return 0.8  # ARS-DQN does not
    return QUALITY[run_id]


def episode_ends(rng, total_steps: int) -> np.ndarray:
    """Cumulative environment steps at the end of each episode, until the budget is spent: episodes
    of random length, so every seed ends after a different number of episodes, as real runs do."""
    lengths = rng.integers(2, 30, size=total_steps)  # more than enough episodes
    ends = np.cumsum(lengths)
    return ends[: np.searchsorted(ends, total_steps) + 1]


def make_results(root: Path, cfg: dict, noise: float = 0.01) -> Path:
    """A complete results folder (runs/, eval/, benchmarks/, config.yaml) for every run of ``cfg``,
    with per-seed noise small enough that the designed differences are clear."""
    root = Path(root)
    for run in pipeline.all_runs(cfg).values():
        q = quality(run.id)
        n_bytes = {"q": 1000, "target": 1000, **({"r_eta": 1000, "critic": 996} if run.has_ars else {})}
        for seed in cfg["seeds"]:
            rng = np.random.default_rng([seed, len(run.id)])
            folder = root / "runs" / run.id / f"seed{seed}"
            folder.mkdir(parents=True)
            steps = episode_ends(rng, cfg["total_steps"])
            n = len(steps)
            progress = steps / cfg["total_steps"]
            ret = -1.0 + 2.0 * q * np.minimum(1.0, 2 * progress) + noise * rng.standard_normal(n)
            # A curriculum run moves on to the next stage after a third and two thirds of its episodes.
            changes = [n // 3, 2 * n // 3] if run.has_curriculum else []
            stages = cfg["curriculum_stages"] if run.has_curriculum else [cfg["train_map"]]
            evaluated = 0
            records = []
            for e in range(n):
                stage = int(np.searchsorted(changes, e, side="right"))  # episode e + 1 ends after `stage` changes
                record = {"episode": e + 1, "env_steps": int(steps[e]), "stage": stage + 1,
                          "map": stages[stage], "return_ex": ret[e],
                          "return_total": ret[e] + 0.05, "length": 20, "success": bool(ret[e] > 0),
                          "epsilon": 0.1, "loss_q": 0.01, "wall": {"total": e * 0.1}}
                if run.has_ars:
                    record["w_r_in"] = 0.01 * (1 + 0.1 * rng.standard_normal())
                    record["w_r_spread"] = 0.004
                if steps[e] // cfg["eval_every"] > evaluated:
                    evaluated = steps[e] // cfg["eval_every"]
                    # flat over the second half, as the returns: CLAIMS.md decides final levels of flat curves
                    record["greedy_success_rate"] = round(float(q * min(1.0, 2 * progress[e])), 6)
                records.append(record)
            write_metrics(folder, records)
            wall = {"network": 2.0, "ars": 1.0 if run.has_ars else 0.0, "other": 5.0}
            wall["total"] = sum(wall.values()) * (1 + noise * rng.standard_normal())
            stage_changes = [{"episode": e, "env_steps": int(steps[e - 1]), "stage": k + 2, "map": stages[k + 1],
                              "success_rate": 0.8} for k, e in enumerate(changes)]
            summary = {"method": run.method, "seed": seed, "config": pipeline.training_config(cfg, run),
                       "episodes": n, "env_steps": int(steps[-1]), "gradient_steps": n, "wall": wall,
                       "seconds_per_100_episodes": 100 * wall["total"] / n,
                       "parameter_bytes": n_bytes, "versions": {"cpu": "test", "platform": "test",
                                                                "python": "3", "torch": "2", "threads": 1},
                       "stage_changes": stage_changes}
            (folder / "summary.json").write_text(json.dumps(summary))
            (folder / pipeline.TRAINED_AT).write_text(json.dumps({"code": ["clars", "maps"], "commit": "c0ffee",
                                                                  "uncommitted_changes": False}))
            write_benchmark(root / "benchmarks" / "train" / run.id / f"seed{seed}.tsv", 60.0)
            for layout in cfg["eval_layouts"]:
                sr = float(np.clip(q - (0.1 if layout != cfg["train_map"] else 0.0)
                                   + noise * rng.standard_normal(), 0, 1))
                out = root / "eval" / run.id / f"seed{seed}" / f"{layout}.json"
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_text(json.dumps({"success_rate": sr, "average_path_length": 20 + 80 * (1 - sr),
                                           "spl": 0.9 * sr, "n_tasks": 100, "map": layout, "tasks": []}))
                write_benchmark(root / "benchmarks" / "eval" / run.id / f"seed{seed}" / f"{layout}.tsv", 2.0)
    (root / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return root


def write_benchmark(path: Path, seconds: float):
    """A Snakemake benchmark file, the columns PROVENANCE.json reads."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"s\th:m:s\tmax_rss\tcpu_time\n{seconds}\t0:01:00\t250.5\t{seconds * 0.9}\n")


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    cfg = small_config(reference_methods=["her_dqn"])  # as the decisive run: HER beside the paper's methods
    return make_results(tmp_path_factory.mktemp("results"), cfg), cfg


# ---- the run registry and clars train's arguments --------------------------------------------------


def test_runs_are_trained_once_and_roles_share_them():
    runs = pipeline.all_runs(BASE)
    # 5 main + 2 ablations + 3 ARS-DQN + 3 IDDQN weights, minus 1 shared IDDQN, and the reference methods
    assert len(runs) == 12 + len(BASE["reference_methods"])
    assert pipeline.main_runs(BASE)["iddqn"].id == f"iddqn_w{BASE['iddqn_weight']:g}"
    assert pipeline.ablation_runs(BASE)["no_cl"].id == f"ars_dqn_w{BASE['ars_weight']:g}" in runs
    assert len(pipeline.all_runs(small_config(ars_weight=0.2))) == 13  # no longer in sensitivity_weights


def test_ars_dqn_is_clars_dqn_without_the_curriculum():
    run = pipeline.ars_dqn_run(0.3)
    assert pipeline.train_args(run) == "clars_dqn --no-cl" and run.sets == (("ars_weight", 0.3),)
    assert pipeline.train_args(pipeline.iddqn_run(0.5)) == "iddqn"


def test_a_runs_config_file_holds_the_keys_it_reads_and_loads_back_unchanged(tmp_path):
    from clars.config import load_config

    cfg = small_config(per_eps=2e-05, curriculum_stages=["blank", "fishbone"], ars_weight=0.2, iddqn_weight=0.4)
    for run, own, foreign in ((pipeline.ars_dqn_run(0.5), "per_eps", "iddqn_weight"),
                              (pipeline.Run("dqn", "dqn"), "gamma", "per_eps")):
        path = tmp_path / f"{run.id}.yaml"
        path.write_text(pipeline.run_config_text(cfg, run))
        written = yaml.safe_load(path.read_text())
        assert written == pipeline.training_config(cfg, run) and list(written) == [k for k in cfg if k in written]
        assert own in written and foreign not in written and "seeds" not in written  # not read: not written
        assert load_config(path) == {**load_config(), **written}  # what clars train trains on
    ars = yaml.safe_load(pipeline.run_config_text(cfg, pipeline.ars_dqn_run(0.5)))
    assert ars["ars_weight"] == 0.5 and ars["per_eps"] == 2e-05 and "curriculum_stages" not in ars  # no CL
    full = yaml.safe_load(pipeline.run_config_text(cfg, pipeline.Run("clars_dqn", "clars_dqn")))
    assert full["curriculum_stages"] == ["blank", "fishbone"]


def test_cli_lists_are_retyped():
    cfg = {"seeds": ["0", "1"], "eval_layouts": ["fishbone", "leaf"], "total_steps": 3}
    pipeline.retype_cli_lists(cfg)
    assert cfg == {"seeds": [0, 1], "eval_layouts": ["fishbone", "leaf"], "total_steps": 3}


# ---- statistics -----------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_mean_ci_is_the_t_interval_and_keeps_the_seeds(seed):
    values = np.random.default_rng(seed).normal(size=4)
    est = mean_ci(values, seeds=range(4))
    assert (est.mean, est.lo, est.hi) == pytest.approx(stats.mean_interval(values))  # the claims' interval
    assert est.lo < est.mean < est.hi and est.mean == pytest.approx(values.mean())
    assert est.values == tuple(values) and est.seeds == (0, 1, 2, 3) and est.n == 4


def test_mean_ci_of_equal_values_is_the_point_and_of_one_seed_has_no_interval():
    est = mean_ci([0.7, 0.7, 0.7])
    assert (est.lo, est.mean, est.hi) == pytest.approx((0.7, 0.7, 0.7))  # no seed varied: no width
    one = mean_ci([0.7])
    assert one.mean == 0.7 and np.isnan(one.lo) and np.isnan(one.hi)
    sr, apl, spl = tables.path_columns(80)
    assert tables.cell_text(one, sr) == "70.0"  # the mean alone


def test_an_interval_is_cut_to_the_values_the_quantity_can_take():
    sr, apl, spl = tables.path_columns(80)
    assert tables.cell_text(Estimate(0.949, 0.890, 1.008, (0.9, 0.95, 1.0)), sr) == "94.9 [89.0, 100.0]"
    assert tables.cell_text(Estimate(0.047, -0.024, 0.118, (0.0, 0.04, 0.1)), sr) == "4.7 [0.0, 11.8]"
    assert tables.cell_text(Estimate(77.2, 72.9, 81.5, (75.0, 77.0, 79.6)), apl) == "77.2 [72.9, 80.0]"
    assert tables.cell_text(Estimate(0.949, 0.890, 1.008, (0.9, 0.95, 1.0)), spl) == "0.949 [0.890, 1.000]"


def test_moving_average_is_trailing():
    assert moving_average(np.array([1.0, 2, 3, 4]), 2).tolist() == [1.0, 1.5, 2.5, 3.5]
    assert moving_average(np.array([[2.0, 4.0]]), 10).tolist() == [[2.0, 3.0]]


# ---- tables ---------------------------------------------------------------------------------------


def test_table_files_in_three_formats(tmp_path):
    col = tables.Column("sr", "SR (%)", ".1f", 100.0)
    table = tables.Table("table_x", "Table X. A_test & more.", [tables.Column("method", "Method"), col],
                         rows=[{"method": "clars_dqn", "sr": Estimate(0.9, 0.85, 0.95, (0.85, 0.9, 0.95), (0, 1, 2))},
                               {"method": "dqn", "sr": None}],
                         notes=["A note."], seeds=(0, 1, 2))
    paths = tables.write_table(table, tmp_path)
    assert [p.name for p in paths] == ["table_x.md", "table_x.csv", "table_x.tex"]
    md, tex = paths[0].read_text(), paths[2].read_text()
    assert "| clars_dqn | 90.0 [85.0, 95.0] |" in md and "A note." in md
    assert r"clars\_dqn & 90.0 [85.0, 95.0] \\" in tex and r"A\_test \& more." in tex
    rows = list(csv.DictReader(paths[1].open()))
    assert rows[0]["sr_mean"] == "0.9" and rows[0]["sr_lo"] == "0.85" and rows[0]["sr_seed2"] == "0.95"
    assert rows[1]["sr_mean"] == ""


def test_tables_from_a_results_folder(synthetic, tmp_path):
    root, cfg = synthetic
    paths = tables.write_tables(root, root / "config.yaml", tmp_path)
    assert sorted(p.name for p in paths) == sorted(f"{n}.{e}" for n in pipeline.TABLES for e in pipeline.TABLE_FORMATS)
    res = Results(root, cfg)
    t2 = tables.table2_training(res)
    assert [r["method"] for r in t2.rows] == ["DQN", "IDDQN", "EPPE-DQN", "Count-based DQN", "CLARS-DQN",
                                              "DQN + HER (not in the paper)"]
    clars_sr = t2.rows[4]["sr"]
    assert clars_sr.mean == pytest.approx(0.9, abs=0.02) and clars_sr.seeds == (0, 1, 2)
    t3 = tables.table3_unseen(res)
    assert len(t3.rows) == 6 * (1 + len(pipeline.unseen_layouts(cfg)))
    t6 = tables.table6_memory(res)
    ars = next(r for r in t6.rows if r["method"].startswith("ARS-DQN"))
    assert ars["overhead"] == pytest.approx(99.8)
    assert [(r["networks"], r["paper_mb"]) for r in t6.rows if r["method"].startswith("  of which")] == [
        ("r_eta", 9.61), ("critic", 9.60)]
    t4 = tables.table4_time(res)
    dqn, ars = t4.rows[0], t4.rows[4]
    assert dqn["overhead"] is None and ars["overhead"].mean == pytest.approx(
        100 * (ars["seconds"].mean / dqn["seconds"].mean - 1))
    # per environment step ARS-DQN's 8 s against DQN's 7 s show, whatever the runs' episode counts
    assert ars["seconds_per_10k_steps"].mean / dqn["seconds_per_10k_steps"].mean == pytest.approx(8 / 7, abs=0.03)


def test_table6_shows_r_etas_head_beside_the_papers_r_eta_network(synthetic, monkeypatch):
    root, cfg = synthetic
    head = {"q": 1000, "target": 1000, "r_head": 4, "critic": 996}  # ars_reward: q_features
    real = tables._parameter_bytes
    monkeypatch.setattr(tables, "_parameter_bytes",
                        lambda res, run_id: head if "r_eta" in real(res, run_id) else real(res, run_id))
    t6 = tables.table6_memory(Results(root, cfg))
    assert [(r["networks"], r["bytes"], r["paper_mb"]) for r in t6.rows if r["method"].startswith("  of which")] == [
        ("r_head", 4, 9.61), ("critic", 996, 9.60)]


def test_tables_name_the_missing_file(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    (root / "eval" / "dqn" / "seed1" / "leaf.json").unlink()
    with pytest.raises(analysis.ResultsError, match=r"eval/dqn/seed1/leaf.json: missing"):
        tables.write_tables(root, root / "config.yaml", tmp_path / "out")


# ---- claims ---------------------------------------------------------------------------------------


# The claims' statistics, verdict rules and their own synthetic results are tested in tests/test_claims.py;
# here they run on this file's results folder, the one the tables, figures and verify use: episodes of
# random length, and no benchmarks/bench.json, as in a results folder the pipeline has just written.

R, NR, INC, NT = claims.REPRODUCED, claims.NOT_REPRODUCED, claims.INCONCLUSIVE, claims.NOT_TESTED
TIMING_CLAIMS = ("T4-time", "T4-baselines", "T5-split", "T5-absolute")  # judged on clars bench only


def test_claims_on_designed_results(synthetic, tmp_path):
    root, cfg = synthetic
    built = claims.write_claims(root, root / "config.yaml", tmp_path / "C.md", tmp_path / "c.csv")
    by_claim, by_row = {c.id: c for c in built}, {r.id: r for r in claims.rows(built)}
    # CLARS-DQN (0.9) is far above the best baseline, IDDQN (0.6): +30 pp, in both environments.
    t2 = by_row["T2-SR"]
    assert t2.estimate.mean == pytest.approx(30, abs=3) and t2.verdict == R
    assert t2.paper_in_ci is False  # the paper's +2 pp is far below
    assert by_row["T3-SR"].verdict == R
    assert by_claim["F3-IDDQN"].verdict == R  # IDDQN degrades with w by construction
    assert by_row["F3-ARS-w0.1-w0.5"].verdict == R  # ARS-DQN does not
    assert by_claim["F4a-ARS-most"].verdict == R  # without ARS (0.35) is the worst ablation
    assert by_row["T6-total"].verdict == R and by_row["T6-total"].estimate.mean == pytest.approx(1.998)
    # No controlled benchmark in a pipeline's folder: the timing claims are not tested, and say why.
    assert {by_claim[i].verdict for i in TIMING_CLAIMS} == {NT}
    assert {by_claim[i].causes for i in TIMING_CLAIMS} == {"no controlled benchmark"}
    md = (tmp_path / "C.md").read_text()
    assert "## How a claim is judged" in md and "| T2-SR |" in md and "best baseline" in md.lower()
    assert "| [T4-time](#t4-time) |" in md and "no controlled benchmark |" in md
    lines = [line for line in csv.DictReader((tmp_path / "c.csv").open()) if line["row"] == "T2-SR"]
    assert [(line["claim"], line["reading"], line["verdict"]) for line in lines] == [("T2", "pp", R),
                                                                                      ("T2", "relative", R)]


def test_claims_against_the_paper_are_not_reproduced(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    for seed in cfg["seeds"]:  # make CLARS-DQN fail everywhere
        for path in (root / "eval" / "clars_dqn" / f"seed{seed}").glob("*.json"):
            data = json.loads(path.read_text())
            data.update(success_rate=0.05 + 0.01 * seed, average_path_length=98.0)
            path.write_text(json.dumps(data))
    built = claims.Claims(Results(root, cfg)).all()
    by_claim, by_row = {c.id: c for c in built}, {r.id: r for r in claims.rows(built)}
    assert by_row["T2-SR"].verdict == NR and by_row["T3-APL"].verdict == NR
    assert by_claim["T2"].verdict == NR and by_claim["T3"].verdict == NR
    assert claims.why(by_claim["T2"]) == "not reproduced by T2-SR, T2-APL"  # every verdict says why


def test_one_seed_is_always_inconclusive(tmp_path):
    cfg = small_config(seeds=[0])
    root = make_results(tmp_path / "r", cfg)
    built = claims.Claims(Results(root, cfg)).all()
    judged = [r for r in claims.rows(built) if r.kind not in ("exact", NT)]  # rows with an interval over seeds
    assert judged and {r.verdict for r in judged} == {INC}
    assert {r.cause for r in judged} == {"too few seeds"}  # the seed rule decides, before any other


# ---- verify ---------------------------------------------------------------------------------------


def test_verify_passes_then_finds_a_changed_table_and_a_foreign_run(tmp_path):
    cfg = small_config(seeds=[0, 1])
    root = make_results(tmp_path / "r", cfg)
    tables.write_tables(root, root / "config.yaml", root / "tables")
    claims.write_claims(root, root / "config.yaml", root / "CLAIMS.md", root / "tables" / "claims.csv")
    assert verify.verify(root, tmp_path / "v") == []

    table = root / "tables" / "table2_training.md"
    table.write_text(table.read_text().replace("CLARS-DQN", "CLARS"))
    summary = root / "runs" / "dqn" / "seed1" / "summary.json"
    data = json.loads(summary.read_text())
    data["config"]["total_steps"] = 7
    data["config"]["ars_learning_rate"] = 0.5  # a key DQN never reads (clars.algos.OWN_KEYS)
    summary.write_text(json.dumps(data))
    clars_summary = root / "runs" / "clars_dqn" / "seed0" / "summary.json"
    data = json.loads(clars_summary.read_text())
    data["config"]["ars_learning_rate"] = 0.5
    clars_summary.write_text(json.dumps(data))
    problems = verify.verify(root, tmp_path / "v")
    assert any("table2_training.md: differs" in p for p in problems)
    assert any("dqn/seed1/summary.json: trained with total_steps = 7" in p and "more keys" not in p for p in problems)
    assert any("clars_dqn/seed0/summary.json: trained with ars_learning_rate = 0.5" in p for p in problems)


def test_the_readmes_generated_blocks_are_those_of_the_pinned_results(tmp_path):
    """The README's numbers that come from results/ (verdict count, Tables 2-3, the configurations'
    table, the benchmark's sentence) are the generated ones; and a changed one is found."""
    readme = tmp_path / "README.md"
    readme.write_text((REPO / "README.md").read_text(encoding="utf-8"), encoding="utf-8")
    assert verify.readme_problems(readme, REPO / "results", fix=False) == []
    readme.write_text(readme.read_text(encoding="utf-8").replace("µs for DQN", "µs for IDDQN"), encoding="utf-8")
    assert verify.readme_problems(readme, REPO / "results", fix=False) == [
        f"{readme}: its bench block differs from {REPO / 'results'}; run verify.py with --fix-readme"]


def test_the_readmes_cost_is_that_of_the_runs_own_records(tmp_path):
    """The cost sentence adds up each run's summary.json training time and each evaluation's
    benchmark, and projects the paper profile from the steps' ratio."""
    cfg = yaml.safe_load((REPO / "results" / "config.yaml").read_text(encoding="utf-8"))
    cfg.update(seeds=[0, 1], total_steps=200000)
    (tmp_path / "config.yaml").write_text(yaml.safe_dump(cfg), encoding="utf-8")
    runs = list(pipeline.all_runs(cfg))
    for i, run in enumerate(runs):
        for seed in cfg["seeds"]:
            folder = tmp_path / "runs" / run / f"seed{seed}"
            folder.mkdir(parents=True)
            (folder / "summary.json").write_text(json.dumps({"wall": {"total": 1000.0 + 100 * i + seed}}))
            for layout in cfg["eval_layouts"]:
                bench = tmp_path / "benchmarks" / "eval" / run / f"seed{seed}" / f"{layout}.tsv"
                bench.parent.mkdir(parents=True, exist_ok=True)
                bench.write_text("s\th:m:s\n2.50\t0:00:02\n")
    n_runs, n_evals = 2 * len(runs), 2 * len(runs) * len(cfg["eval_layouts"])
    longest = 1000 + 100 * (len(runs) - 1) + 1
    text = verify.cost_block(tmp_path, cfg)
    assert f"{n_runs} training runs of 1000–{longest} s of one core" in text
    assert f"{n_evals} evaluations of {2.5 * n_evals:.0f} s in all" in text
    total = sum(1000.0 + 100 * i + seed for i in range(len(runs)) for seed in (0, 1)) + 2.5 * n_evals
    assert f"so {total / 2 / 3600:.1f} h of 2 cores" in text
    paper = pipeline.read_yaml(verify.PAPER_PROFILE)
    assert f"a run takes {paper['total_steps'] / 200000:g}× as long" in text
    assert f"make {len(runs) * len(paper['seeds'])} runs" in text
    (tmp_path / "runs" / runs[0] / "seed1" / "summary.json").write_text("{}")
    with pytest.raises(analysis.ResultsError, match=f"{runs[0]}/seed1/summary.json: no job time in it"):
        verify.cost_block(tmp_path, cfg)


def test_learning_md_quotes_its_records_per_seed_values(tmp_path):
    """Every "a / b / c" group in learning.md's prose is its sources' per-seed values; a changed digit,
    or the seeds in another order, is found."""
    bench = REPO / "results" / "benchmarks"
    assert quoted.learning_problems(bench / "learning.md") == []
    copy_ = tmp_path / "benchmarks"
    copy_.mkdir()
    (copy_ / "learning").symlink_to(bench / "learning")
    (copy_ / "peer.json").symlink_to(bench / "peer.json")
    text = (bench / "learning.md").read_text(encoding="utf-8")
    for right, wrong in [("0.987 / 0.947", "0.987 / 0.974"), ("80016 / 68000 / 80000", "80000 / 68000 / 80016"),
                         ("57% / 67%", "57% / 76%")]:
        assert right in text
        (copy_ / "learning.md").write_text(text.replace(right, wrong, 1), encoding="utf-8")
        problems = quoted.learning_problems(copy_ / "learning.md")
        assert len(problems) == 1 and f"'{wrong}' is no study record's" in problems[0], problems


def test_a_quoted_number_agrees_at_the_precision_it_shows():
    assert quoted.quotes(["0.917", "0.900"], [0.9166, 0.9003, 0.5])  # seeds 0 and 1 of three
    assert quoted.quotes(["0.900", "0.5"], [0.9166, 0.9003, 0.5])  # seeds 1 and 2
    assert not quoted.quotes(["0.92", "0.90"], [0.9166, 0.9053])
    assert quoted.quotes(["57%", "67%"], [0.57, 0.668]) and not quoted.quotes(["57%"], [0.58])
    assert not quoted.quotes(["1", "2", "3"], [1.0, 2.0])  # more seeds quoted than there are


# ---- figures (the curves need only metrics and summaries) ------------------------------------------


def main_panel(cfg):
    labels = dict(pipeline.LABELS, iddqn=f"IDDQN (w = {pipeline.weight_tag(cfg['iddqn_weight'])})")
    return [[(labels[m], run) for m, run in pipeline.compared_runs(cfg).items()]]


def weight_panels(cfg, methods):
    sens = pipeline.sensitivity_runs(cfg)
    return [[(f"w = {pipeline.weight_tag(w)}", run) for w, run in sens[m].items()] for m in methods]


def ablation_panels(cfg):
    abl, label = pipeline.ablation_runs(cfg), pipeline.ABLATION_LABELS
    return [[(label["full"], abl["full"]), (label[role], abl[role])] for role in ("no_ars", "no_per", "no_cl")]


# Each curve figure: the metric its curves show, and its panels' (legend label, run) pairs.
CURVE_FIGURES = {
    "fig2_rewards": ("return_ex", main_panel),
    "fig2_rewards_total": ("return_total", main_panel),
    "fig3_weight_sensitivity": ("return_ex", lambda cfg: weight_panels(cfg, ("ars_dqn", "iddqn"))),
    "fig4_ablation": ("return_ex", ablation_panels),
    "fig_greedy_success": ("greedy_success_rate", main_panel),
    "fig_w_r_in": ("w_r_in", lambda cfg: weight_panels(cfg, ("ars_dqn", "ars_dqn"))),  # signed, spread
}
STAGE_CHANGE = "curriculum: a seed's stage change"
REFERENCE_LINES = ("curriculum:", "step penalty")  # legend entries that are not runs


def seeds_span(res, run, key) -> tuple[float, float]:
    """The environment steps every seed of ``run`` has a ``key`` value for: a curve's x range."""
    spans = []
    for seed in res.seeds:
        columns = res.metrics(run.id, seed)
        steps = columns["env_steps"][~np.isnan(columns[key])]
        spans.append((steps[0], steps[-1]))
    return max(a for a, _ in spans), min(b for _, b in spans)


def curve_pieces(ax) -> dict[str, list]:
    """The lines drawn with data and without markers (the curves and their stage pieces), by colour."""
    pieces = {}
    for line in ax.get_lines():
        if str(line.get_label()).startswith("step penalty"):  # a reference level, not a curve
            continue
        if len(line.get_xdata()) and line.get_marker() in ("None", "", None):
            pieces.setdefault(to_hex(line.get_color()), []).append(line)
    return pieces


@pytest.mark.parametrize("name", CURVE_FIGURES)
def test_curve_figures(synthetic, name):
    root, cfg = synthetic
    res = Results(root, cfg)
    key, panels_of = CURVE_FIGURES[name]
    panels = panels_of(cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning would land in the committed figure logs
        fig = figures.DRAW[name](res)
    assert len(fig.axes) == len(panels)
    titles = " ".join([fig.get_suptitle(), *(ax.get_title() for ax in fig.axes)])
    assert f"over {len(cfg['seeds'])} seeds" in titles
    for ax, runs in zip(fig.axes, panels, strict=True):
        assert ax.get_xlabel().startswith("environment steps")
        handles, labels = ax.get_legend_handles_labels()
        colour = {label: to_hex(h.get_color()) for h, label in zip(handles, labels, strict=True)}
        assert [label for label in labels if not label.startswith(REFERENCE_LINES)] == [label for label, _ in runs]
        pieces = curve_pieces(ax)
        # a curve and a band per run (a curriculum run's band in pieces, one per map its seeds share)
        band_colours = {to_hex(band.get_facecolor()[0], keep_alpha=False) for band in ax.collections}
        assert len(pieces) == len(runs) and band_colours == {colour[label] for label, _ in runs}
        for label, run in runs:
            lines = sorted(pieces[colour[label]], key=lambda line: line.get_xdata()[0])
            x = np.concatenate([line.get_xdata() for line in lines])
            assert (x.min(), x.max()) == pytest.approx(seeds_span(res, run, key)), label
            styles = [line.get_linestyle() for line in lines]
            if not run.has_curriculum:
                assert styles == ["-"], label
                continue
            # dotted or dashed while some seed is on an easier map, solid at the end (every seed on the last)
            assert len(set(styles)) > 1 and set(styles) <= {":", "--", "-"} and styles[-1] == "-", label
            ticks = [line for line in ax.get_lines() if line.get_marker() == "|" and to_hex(line.get_color()) ==
                     colour[label]]
            n_changes = sum(len(res.summary(run.id, seed)["stage_changes"]) for seed in res.seeds)
            assert [len(t.get_xdata()) for t in ticks] == [n_changes], label
        assert (STAGE_CHANGE in labels) == any(run.has_curriculum for _, run in runs)
        # beside a curriculum's stages, the map the runs without one trained on: the last stage's key,
        # which has the same solid line (one key per line style, no two alike)
        mixed = {run.has_curriculum for _, run in runs} == {True, False}
        assert (f"curriculum: on {cfg['train_map']} (and every run without a curriculum)" in labels) == mixed
        keys = [line for line in ax.get_lines() if line.get_label().startswith("curriculum: ")]
        assert len({(line.get_linestyle(), line.get_linewidth(), line.get_marker()) for line in keys}) == len(keys)
    # the legends shown (one per panel, or one for the figure) name every run drawn, and only those
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend()] + fig.legends
    shown = {t.get_text() for legend in legends for t in legend.get_texts()}
    assert {label for label in shown if not label.startswith(REFERENCE_LINES)} == {
        label for runs in panels for label, _ in runs}
    figures.plt.close(fig)


def test_the_shaping_figure_and_table_s1_show_how_far_ars_re_ranks_moves(synthetic, tmp_path):
    root, cfg = synthetic
    res = Results(root, cfg)
    fig = figures.fig_w_r_in(res)
    spread = fig.axes[1]
    assert "re-ranks" in spread.get_title()
    level = [line for line in spread.get_lines() if str(line.get_label()).startswith("step penalty")]
    assert len(level) == 1 and set(level[0].get_ydata()) == {cfg["step_penalty"]}
    figures.plt.close(fig)
    rows = {r["run"]: r for r in tables.table_s1_weight_sensitivity(res).rows}
    assert rows["ars_dqn_w0.1"]["final_w_r_spread"].mean == pytest.approx(0.004)
    assert rows["iddqn_w0.1"]["final_w_r_spread"] is None
    # runs made before the spread was logged: the magnitude of w·r_in instead, and a blank column
    older = make_results(tmp_path / "older", cfg)
    for path in (older / "runs").glob("*/seed*/metrics.jsonl.gz"):
        write_metrics(path.parent, [{k: v for k, v in json.loads(line).items() if k != "w_r_spread"}
                                    for line in metrics_lines(path.parent)])
    res = Results(older, cfg)
    fig = figures.fig_w_r_in(res)
    assert "magnitude" in fig.axes[1].get_title()
    figures.plt.close(fig)
    assert tables.table_s1_weight_sensitivity(res).rows[0]["final_w_r_spread"] is None


def test_a_figure_of_one_seed_has_no_band_and_says_so(tmp_path):
    cfg = small_config(seeds=[0])
    res = Results(make_results(tmp_path / "r", cfg), cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = figures.DRAW["fig2_rewards"](res)
    ax = fig.axes[0]
    assert "1 seed: no band" in ax.get_title() and not ax.collections
    assert len(curve_pieces(ax)) == len(pipeline.compared_runs(cfg))
    figures.plt.close(fig)


def test_figures_are_byte_reproducible(synthetic, tmp_path):
    """No creation date or software version in the files: a rerun leaves git status clean."""
    root, cfg = synthetic
    first = figures.draw("fig2_rewards", Results(root, cfg), tmp_path / "a")
    second = figures.draw("fig2_rewards", Results(root, cfg), tmp_path / "b")
    assert [p.name for p in first] == ["fig2_rewards.png", "fig2_rewards.pdf"]
    for a, b in zip(first, second, strict=True):
        assert a.read_bytes() == b.read_bytes(), a.name
    assert b"CreationDate" not in first[1].read_bytes()


def test_curves_of_unequal_episode_counts_meet_on_a_step_grid():
    """Seeds that end after different numbers of episodes are compared at the same environment
    step: a value that grows with the steps is the same curve for both, however many episodes."""
    many = {"env_steps": np.arange(10.0, 101.0, 10.0)}  # 10 episodes
    few = {"env_steps": np.array([4.0, 50.0, 100.0, 100.0])}  # 4 episodes, the last two ending together
    many["v"] = many["env_steps"] / 100
    few["v"] = np.array([0.04, 0.5, 0.9, 1.0])
    curves = [figures.episode_curve(c, "v", window=1) for c in (many, few)]
    assert curves[1][0].tolist() == [4, 50, 100] and curves[1][1][-1] == 1.0  # the last episode at a step counts
    grid, values = figures.common_grid(curves, points=10)
    assert grid[0] == 10 and grid[-1] == 100  # the span both seeds cover
    np.testing.assert_allclose(values, np.stack([grid / 100, grid / 100]))
    # by episode number the two would disagree everywhere but the first episode
    assert not np.allclose(many["v"][:4], few["v"])


def test_a_moving_average_never_spans_two_curriculum_maps():
    columns = {"env_steps": np.arange(1.0, 7.0), "stage": np.array([1, 1, 1, 2, 2, 2.0]),
               "v": np.array([1.0, 1, 1, 0, 0, 0])}
    steps, values = figures.episode_curve(columns, "v", window=3)
    assert values.tolist() == [1, 1, 1, 0, 0, 0]  # the first episodes on the new map are not averaged with the old


def test_episode_curve_smooths_over_episodes_and_skips_episodes_without_the_value():
    columns = {"env_steps": np.array([1.0, 2, 3, 4, 5]), "v": np.array([1.0, np.nan, 3, 5, np.nan])}
    steps, values = figures.episode_curve(columns, "v", window=2)
    assert steps.tolist() == [1, 3, 4] and values.tolist() == [1.0, 2.0, 4.0]
    assert figures.episode_curve({**columns, "v": np.full(5, np.nan)}, "v", window=2)[0].tolist() == []


def test_fig_on_train_map_counts_a_curriculum_run_from_its_first_episode_on_the_training_map(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    res = Results(root, cfg)
    clars, dqn = pipeline.main_runs(cfg)["clars_dqn"], pipeline.main_runs(cfg)["dqn"]
    entries = [res.train_map_entry(clars, seed) for seed in res.seeds]
    assert entries == [next(c["env_steps"] for c in res.summary("clars_dqn", seed)["stage_changes"]
                            if c["map"] == cfg["train_map"]) for seed in res.seeds]
    assert [res.train_map_entry(dqn, seed) for seed in res.seeds] == [0.0] * len(res.seeds)

    def drawn(label):
        fig = figures.fig_on_train_map(Results(root, cfg))
        line = next(line for line in fig.axes[0].get_lines() if line.get_label() == label)
        figures.plt.close(fig)
        return line.get_xdata(), line.get_ydata()

    # CLARS-DQN's mean over the seeds from each one's entry, over the steps on fishbone every seed has
    x, y = drawn("CLARS-DQN")
    on_map = []
    for seed, entry in zip(res.seeds, entries, strict=True):
        columns = res.metrics("clars_dqn", seed)
        at = ~np.isnan(columns["greedy_success_rate"]) & (columns["env_steps"] >= entry)
        on_map.append((columns["env_steps"][at] - entry, columns["greedy_success_rate"][at]))
    assert (x[0], x[-1]) == pytest.approx((max(s[0] for s, _ in on_map), min(s[-1] for s, _ in on_map)))
    assert y == pytest.approx(np.mean([np.interp(x, s, v) for s, v in on_map], axis=0))
    assert (drawn("DQN")[0][0], drawn("DQN")[0][-1]) == pytest.approx(seeds_span(res, dqn, "greedy_success_rate"))
    # a seed that never reached the training map is left out, and the label says so
    path = root / "runs" / "clars_dqn" / "seed0" / "summary.json"
    summary = json.loads(path.read_text())
    summary["stage_changes"] = summary["stage_changes"][:-1]
    path.write_text(json.dumps(summary))
    x, y = drawn(f"CLARS-DQN (2 of 3 seeds reached {cfg['train_map']})")
    assert y == pytest.approx(np.mean([np.interp(x, s, v) for s, v in on_map[1:]], axis=0))


def test_a_run_without_greedy_evaluations_is_named(tmp_path):
    cfg = small_config(seeds=[0], eval_every=10**6)  # longer than the run: no evaluation
    root = make_results(tmp_path / "r", cfg)
    with pytest.raises(analysis.ResultsError, match=r"dqn/seed0/metrics.jsonl.gz: no episode has greedy_success_rate"):
        figures.fig_greedy_success(Results(root, cfg))


def test_the_curriculum_stage_of_each_seed_at_each_grid_step():
    changes = [np.array([100, 200]), np.array([150])]  # seed 1 never reaches stage 3
    grid = np.array([50, 100, 120, 160, 210, 300])
    # at step 100 the episode that ended there was still on stage 1
    assert figures.seed_stages(changes, grid).tolist() == [[0, 0, 1, 1, 2, 2], [0, 0, 0, 1, 1, 1]]
    assert figures.seed_stages([np.array([], int)], grid).tolist() == [[0] * 6]
    assert figures.segments(np.array([0, 0, 1, 1, 2])) == [(0, slice(0, 3)), (1, slice(2, 5)), (2, slice(4, 5))]


def test_a_curriculum_curve_is_drawn_by_stage(synthetic):
    root, cfg = synthetic
    res = Results(root, cfg)
    run = pipeline.main_runs(cfg)["clars_dqn"]
    fig, ax = figures.plt.subplots()
    figures.plot_runs(ax, res, [("CLARS-DQN", run, "red"), ("DQN", pipeline.main_runs(cfg)["dqn"], "blue")])
    drawn = [line for line in ax.get_lines() if line.get_color() == "red" and len(line.get_xdata())]
    styles = {line.get_linestyle() for line in drawn if line.get_marker() in ("None", "", None)}
    assert styles == {":", "--", "-"}  # blank, rectangular, fishbone: the synthetic run visits all three
    ticks = [line for line in drawn if line.get_marker() == "|"]
    n_changes = sum(len(res.summary(run.id, seed)["stage_changes"]) for seed in res.seeds)
    assert len(ticks) == 1 and len(ticks[0].get_xdata()) == n_changes  # one tick per seed and change
    blue = [line for line in ax.get_lines() if line.get_color() == "blue" and len(line.get_xdata())]
    assert [line.get_linestyle() for line in blue] == ["-"]  # no curriculum: one solid curve
    labels = ax.get_legend_handles_labels()[1]
    assert "curriculum: on blank" in labels and "curriculum: a seed's stage change" in labels
    # the seeds change maps at different steps: there each seed is drawn alone, thin, and no band spans it
    thin = [line for line in drawn if line.get_linewidth() < 1]
    assert thin and any(label.startswith("curriculum: one seed each") for label in labels)
    red_bands = [band for band in ax.collections if to_hex(band.get_facecolor()[0], keep_alpha=False) == "#ff0000"]
    for line in thin:
        x = line.get_xdata()
        inside = (x[1:-1] if len(x) > 2 else x[:0])  # its ends touch the neighbouring stretches
        for band in red_bands:
            xs = band.get_paths()[0].vertices[:, 0]
            assert not np.any((inside > xs.min()) & (inside < xs.max()))
    assert ax.get_xlabel().startswith("environment steps")
    figures.plt.close(fig)


def test_runs_from_before_the_step_clock_fail_with_one_line(tmp_path):
    cfg = small_config(seeds=[0])
    root = make_results(tmp_path / "r", cfg)
    run = root / "runs" / "dqn" / "seed0"
    write_metrics(run, [{k: v for k, v in json.loads(line).items() if k != "env_steps"} for line in metrics_lines(run)])
    with pytest.raises(analysis.ResultsError, match=r"dqn/seed0/metrics.jsonl.gz:1: no env_steps"):
        Results(root, cfg).metrics("dqn", 0)
    out = subprocess.run([sys.executable, "workflow/scripts/figures.py", "fig2_rewards", "--results", str(root),
                          "--config", str(root / "config.yaml"), "--out", str(tmp_path / "f")],
                         cwd=REPO, capture_output=True, text=True, timeout=120)
    assert out.returncode == 1
    assert out.stderr.strip().splitlines() == [f"error: {run / METRICS}:1: {analysis.OLD_RUN}"]


def test_early_return_is_a_fraction_of_the_environment_steps(synthetic):
    root, cfg = synthetic
    res = Results(root, cfg)
    columns = res.metrics("dqn", 0)
    early = columns["env_steps"] <= 0.25 * cfg["total_steps"]
    assert res.early_return(0.25)("dqn", 0) == pytest.approx(columns["return_ex"][early].mean())


def test_band_is_the_t_interval_at_every_step():
    curves = np.random.default_rng(0).normal(size=(3, 50))
    mean, lo, hi = figures.band(curves)
    assert mean.shape == lo.shape == hi.shape == (50,)
    assert np.all(lo < mean) and np.all(mean < hi)
    assert (mean[7], lo[7], hi[7]) == pytest.approx(stats.mean_interval(curves[:, 7]))


def test_preferred_moves_of_the_intrinsic_reward():
    grid = np.full((4, 2, 3), np.nan)  # (actions, rows, cols); nan: obstacles and the goal
    grid[:, 0, 0] = [0.1, 0.5, 0.2, 0.3]  # prefers down, by 0.4
    grid[:, 1, 2] = [0.2, 0.2, 0.2, 0.2]  # prefers nothing
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # "All-NaN slice" on the obstacles once landed in a committed log
        spread, rows, cols, action = figures.preferred_moves(grid)
    assert spread[0, 0] == pytest.approx(0.4) and spread[1, 2] == 0 and np.isnan(spread[0, 1])
    assert rows.tolist() == [0] and cols.tolist() == [0] and action.tolist() == [1]


def test_a_collision_is_drawn_on_the_edge_the_agent_ran_into():
    fig, ax = figures.plt.subplots()
    path = np.array([[3, 3], [3, 4]])
    figures.draw_path(ax, path, path[0], np.array([0, 0]), "red", 0.0, "collision", last_action=0)  # up
    lines = ax.get_lines()
    walked = next(line for line in lines if line.get_linestyle() == "-")
    assert walked.get_xdata().tolist() == [3, 4] and walked.get_ydata().tolist() == [3, 3]
    cross = next(line for line in lines if line.get_marker() == "X")
    assert (cross.get_xdata()[0], cross.get_ydata()[0]) == (4, 2.5)  # half a cell up from where it stopped
    figures.plt.close(fig)


def test_example_tasks_are_those_the_methods_differ_on_then_the_longest():
    tasks = np.array([[0, 0, 1, 1, 5], [0, 0, 2, 2, 9], [0, 0, 3, 3, 9], [0, 0, 4, 4, 1], [0, 0, 5, 5, 7]])
    agree = np.zeros((3, 5), bool)
    assert figures.example_tasks(tasks, agree, 3)[:, 4].tolist() == [9, 9, 7]  # no difference: the longest
    differ = agree.copy()
    differ[0, 3] = differ[1, 0] = differ[2, 0] = True  # task 3 solved by one method of 3, task 0 by two
    assert figures.example_tasks(tasks, differ, 3)[:, 4].tolist() == [5, 9, 1]  # both split ones, then the longest


# ---- provenance -----------------------------------------------------------------------------------


def test_provenance_names_each_runs_commit_and_a_rerun_writes_the_same_bytes(tmp_path):
    cfg = small_config(seeds=[0, 1])
    root = make_results(tmp_path / "r", cfg)
    stamped = root / "runs" / "dqn" / "seed1" / pipeline.TRAINED_AT
    stamped.write_text(json.dumps({"code": ["clars", "maps"], "commit": "beef", "uncommitted_changes": True}))
    first, second = tmp_path / "a.json", tmp_path / "b.json"
    provenance.main(["write", "--results", str(root), "--config", str(root / "config.yaml"), "--out", str(first)])
    provenance.main(["write", "--results", str(root), "--config", str(root / "config.yaml"), "--out", str(second)])
    assert first.read_bytes() == second.read_bytes()
    data = json.loads(first.read_text())
    runs = data["training"]["runs"]
    assert len(runs) == len(pipeline.all_runs(cfg)) * 2
    assert runs["dqn/seed1"]["commit"] == "beef" and runs["dqn/seed1"]["uncommitted_changes"] is True
    assert runs["dqn/seed0"]["commit"] == "c0ffee"  # the stamp, never the commit checked out now
    assert data["training"]["commits"] == {"c0ffee": len(runs) - 1, "beef": 1}
    assert set(data["derivation"]) >= {"commit", "uncommitted_changes", "packages"}
    assert data["wall_time_per_rule"]["train"]["jobs"] == len(runs)


def test_the_pinned_provenance_names_the_last_commit_of_the_report_code():
    """A commit that changes workflow/scripts/ without re-making results/PROVENANCE.json (`snakemake
    --forcerun provenance`, then commit it) leaves a fresh clone's pipeline writing another file."""
    derivation = json.loads((REPO / "results" / "PROVENANCE.json").read_text())["derivation"]
    last = provenance.code_version(derivation["code"], repo=REPO)["commit"]
    if last is None:
        pytest.skip("not a git checkout")
    assert derivation["commit"] == last and derivation["uncommitted_changes"] is False


def test_a_run_without_a_stamp_outside_git_has_an_unknown_commit(tmp_path):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "summary.json").write_text("{}")
    version = provenance.trained_at(run_dir)
    assert version["commit"] is None and version["source"].startswith("unknown")


def test_the_training_stamp_is_the_last_commit_of_the_training_code(tmp_path):
    stamp = provenance.stamp(tmp_path / "trained_at.json")
    assert json.loads((tmp_path / "trained_at.json").read_text()) == stamp
    expected = provenance.git("log", "-1", "--format=%H", "--", *provenance.TRAINING_CODE, repo=REPO)
    assert stamp["commit"] == (expected.strip() if expected else None)


# ---- Snakemake (dry runs) -------------------------------------------------------------------------


def snakemake(*args, timeout=180):
    cmd = [sys.executable, "-m", "snakemake", "--cores", "1", *args]
    return subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=timeout)


def job_counts(output: str) -> dict:
    counts, in_stats = {}, False
    for line in output.splitlines():
        words = line.split()
        if words[:2] == ["job", "count"]:
            in_stats = True
        elif in_stats and len(words) == 2 and words[1].isdigit():
            counts[words[0]] = int(words[1])
        elif in_stats and counts and not words:
            break
    return counts


def test_dry_run_of_the_default_dag(tmp_path):
    out = snakemake("-n", "-F", "--config", f"results_dir={tmp_path}/results", f"figures_dir={tmp_path}/fig")
    assert out.returncode == 0, out.stderr
    counts = job_counts(out.stdout + out.stderr)
    n_runs, n_seeds, n_references = len(pipeline.all_runs(BASE)), len(BASE["seeds"]), len(BASE["reference_methods"])
    # the no-CL ablation and main IDDQN are not trained twice: 12 of the paper's configurations
    assert counts["train"] == n_runs * n_seeds == (12 + n_references) * n_seeds
    assert counts["evaluate"] == n_runs * n_seeds * len(BASE["eval_layouts"])
    assert counts["record"] == (5 + n_references) * len(BASE["eval_layouts"])  # the paper's methods and references
    assert counts["figure"] == len(pipeline.FIGURES) and counts["tables"] == counts["claims"] == 1
    assert "fig_greedy_success" in pipeline.FIGURES and counts["provenance"] == 1


def test_the_learning_study_is_snakemake_jobs_one_per_setting_and_seed():
    import learning_study

    out = snakemake("-n", "-F", "-p", "study")
    assert out.returncode == 0, out.stderr
    text = out.stdout + out.stderr
    assert job_counts(text)["study_train"] == sum(len(s.seeds) for s in learning_study.SETTINGS)
    huber = learning_study.SETTING["blank_huber_100k"]
    line = next(ln for ln in text.splitlines() if "--out build/study/blank_huber_100k/seed1 " in ln)
    assert f"clars train {learning_study.train_args(huber, 1)} > build/study/blank_huber_100k/seed1.log" in line
    assert "--set td_loss=huber" in line and "--resume --threads 1" in line


def test_smoke_profile_trains_on_its_own_config(tmp_path):
    out = snakemake("-n", "-F", "-p", "--workflow-profile", "workflow/profiles/smoke")
    assert out.returncode == 0, out.stderr
    text = out.stdout + out.stderr
    smoke = pipeline.read_yaml(REPO / "workflow" / "profiles" / "smoke" / "smoke.yaml")
    assert job_counts(text)["train"] == len(pipeline.all_runs({**BASE, **smoke})) * len(smoke["seeds"])
    run_config = f"{smoke['results_dir']}/runs/ars_dqn_w0.5/config.yaml"
    line = next(ln for ln in text.splitlines() if f"clars train clars_dqn --no-cl --config {run_config}" in ln)
    assert f"--out {smoke['results_dir']}/runs/" in line and "--resume --threads 1" in line
    written = yaml.safe_load(pipeline.run_config_text({**BASE, **smoke}, pipeline.ars_dqn_run(0.5)))
    assert written["total_steps"] == smoke["total_steps"] and written["ars_weight"] == 0.5
    stamp = re.search(rf"provenance\.py stamp --out {re.escape(smoke['results_dir'])}/runs/ars_dqn_w0\.5/seed(\d+)/"
                      rf"{re.escape(pipeline.TRAINED_AT)}", line)  # the dry run lists the seeds in any order
    assert stamp and f"--seed {stamp[1]} " in line


def test_smoke_profile_exercises_checkpoints_evaluations_and_every_curriculum_stage():
    cfg = {**BASE, **pipeline.read_yaml(REPO / "workflow" / "profiles" / "smoke" / "smoke.yaml")}
    assert "episodes" not in cfg and cfg["total_steps"] <= 1000  # a toy budget
    for period in ("checkpoint_every", "eval_every"):
        assert cfg["total_steps"] // cfg[period] >= 2, period
    assert cfg["curriculum_threshold"] == 0  # advances at every stage evaluation ...
    last_change = (len(cfg["curriculum_stages"]) - 1) * cfg["curriculum_eval_every"]
    assert cfg["total_steps"] - last_change >= 100  # ... with room for episodes on the last stage
    assert cfg["learning_starts"] < cfg["total_steps"]


def test_snakemake_lint_finds_only_what_the_readme_explains():
    out = snakemake("--lint")
    found, where = set(), ""
    for line in (out.stdout + out.stderr).splitlines():
        if line.startswith("Lints for "):
            where = line.split("(")[0].removeprefix("Lints for ").strip()
        elif line.startswith("    * "):
            found.add((where, line.removeprefix("    * ").rstrip(":")))
    conda = "Specify a conda environment or container for each rule."
    assert {lint for _, lint in found} <= {conda, "No log directive defined"}, found
    assert {where for where, lint in found if lint != conda} == {"rule run_config"}


def test_a_changed_config_remakes_the_results_config_also_without_snakemakes_records(tmp_path):
    """A fresh clone has no record of the run that made results/config.yaml, so Snakemake's params
    trigger cannot see a --config change; the tables would be made with the old config."""
    results, figures = tmp_path / "results", tmp_path / "fig"
    overrides = {"results_dir": str(results), "figures_dir": str(figures)}
    results.mkdir()
    args = ["-n", str(results / "config.yaml"), "--config", *(f"{k}={v}" for k, v in overrides.items())]
    (results / "config.yaml").write_text(pipeline.config_text({**BASE, **overrides}))
    out = snakemake(*args)
    assert out.returncode == 0 and "Nothing to be done" in out.stdout + out.stderr, out.stderr
    (results / "config.yaml").write_text(pipeline.config_text({**BASE, **overrides, "seeds": [0]}))
    out = snakemake(*args)
    assert out.returncode == 0 and job_counts(out.stdout + out.stderr) == {"effective_config": 1, "total": 1}
    marker = REPO / ".snakemake" / "clars" / quote(str(results), safe="") / "config_changed"
    assert marker.is_file()  # what made the rule rerun; left by the dry run, which runs no rule to remove it
    marker.unlink()
    marker.parent.rmdir()


@pytest.mark.parametrize("setting, problem", [
    ("total_steps=0", "total_steps: 0 is less than the minimum of 1"),
    (f"seeds=[0,{2**32}]", f"seeds.1: {2**32} is greater than the maximum of {2**32 - 1}"),
    ("reference_methods=[sarsa]", "reference_methods: 'sarsa' is not a reference method (one of: her_dqn)"),
    ("eval_layouts=[fishbone,fishbon]", "layout 'fishbon': no map of that name with its task set in maps/"),
    ("eval_layouts=[maps/fishbone]", "layout 'maps/fishbone': no map of that name"),  # a name, not a path
    ("grid_size=20", "layout 'fishbone': maps/fishbone.map is 16x16, but grid_size is 20"),
    ("train_map=leaf", "curriculum_stages ends at 'fishbone' but train_map is 'leaf': a curriculum ends at the map"),
])
def test_a_config_the_workflow_cannot_run_stops_before_any_job_in_one_line(tmp_path, setting, problem):
    out = snakemake("--config", setting, f"results_dir={tmp_path}/results", f"figures_dir={tmp_path}/fig")
    assert out.returncode == 2, out.stderr
    errors = [line for line in out.stderr.splitlines() if "error" in line.lower()]
    assert len(errors) == 1 and "Traceback" not in out.stderr, out.stderr
    assert errors[0].startswith(f"snakemake: error: workflow/config.yaml + --config: {problem}"), errors
    assert not any(tmp_path.iterdir())


def test_a_layout_without_its_task_set_or_malformed_is_one_line(tmp_path, monkeypatch):
    from clars.envs.mapfile import write_map

    monkeypatch.chdir(tmp_path)  # the pipeline's maps/ is relative to the working directory
    write_map(tmp_path / "maps" / "mine.map", np.zeros((16, 16), dtype=bool))
    with pytest.raises(pipeline.ConfigError) as err:
        pipeline.check_config(copy.deepcopy({**BASE, "eval_layouts": ["mine"]}), "src")
    assert str(err.value) == ("src: layout 'mine': maps/mine.map has no task set beside it; "
                              "draw one with `clars check-map maps/mine.map --write-tasks 300`")
    (tmp_path / "maps" / "bad.map").write_text("type octile\nheight 2\nwidth 3\nmap\n...\n.x.\n")
    (tmp_path / "maps" / "bad.tasks.csv").write_text("")
    with pytest.raises(pipeline.ConfigError, match=r"^src: layout 'bad': maps/bad\.map:6: unknown character 'x'"):
        pipeline.check_config(copy.deepcopy({**BASE, "eval_layouts": ["bad"]}), "src")


@pytest.mark.slow
def test_a_reference_method_is_trained_and_recorded_but_never_judged(tmp_path):
    cfg = small_config(reference_methods=["her_dqn"])
    assert "her_dqn" in pipeline.all_runs(cfg) and "her_dqn" not in pipeline.main_runs(cfg)
    out = snakemake("-n", "-F", "--config", "reference_methods=[her_dqn]", f"results_dir={tmp_path}/results",
                    f"figures_dir={tmp_path}/fig")
    assert out.returncode == 0, out.stderr
    counts = job_counts(out.stdout + out.stderr)
    assert counts["train"] == (len(pipeline.all_runs({**BASE, "reference_methods": []})) + 1) * len(BASE["seeds"])
    assert counts["record"] == 6 * len(BASE["eval_layouts"])
    # CLAIMS.md judges the paper by its own methods: the same rows with HER's runs beside them or without;
    # HER appears only in the first lines' sentence of what the runs reached and as its configuration's row
    with_her, without = make_results(tmp_path / "with", cfg), make_results(tmp_path / "without", small_config())
    for root in (with_her, without):
        claims.write_claims(root, root / "config.yaml", root / "CLAIMS.md", root / "claims.csv")
    assert (with_her / "claims.csv").read_text() == (without / "claims.csv").read_text()
    lines, lines_without = ((root / "CLAIMS.md").read_text().splitlines() for root in (with_her, without))
    added, dropped = [li for li in lines if li not in lines_without], [li for li in lines_without if li not in lines]
    assert [li.startswith("What the runs reached:") for li in dropped] == [True]
    assert all(li.startswith("What the runs reached:") or " | her_dqn | " in li for li in added), added
    assert any("DQN + HER (not in the paper), a reference that judges no claim" in li for li in added)


# ---- the learning study's reading of a learned r_η -------------------------------------------------


def test_shaping_at_the_end_reads_a_per_action_preference_from_the_model(tmp_path):
    import learning_study
    from safetensors import safe_open

    from clars.algos import clars_dqn
    from clars.config import load_config
    from clars.envs.gridpath import TaskSampler
    from clars.envs.mapfile import load_map
    from clars.training.rundir import safetensors_bytes

    # the paper's r_η network: its output layer's bias sets one preference in every state
    cfg = load_config(overrides=["total_steps=96", "n_envs=4", "learning_starts=16", "batch_size=8",
                                 "final_eval_tasks=10", "eval_tasks=10", "checkpoint_every=1000", "train_map=blank",
                                 "ars_reward=network"])
    run = tmp_path / "ars"
    clars_dqn.train(cfg, 0, run, switches=clars_dqn.Switches(cl=False))
    model = run / "model.safetensors"
    with safe_open(str(model), framework="pt") as f:
        metadata, tensors = f.metadata(), {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118
    # r_η(s, ·) = tanh(5, -5, 0, 0) in every state: a saturated preference for "up" against "down"
    tensors["r_eta.head.2.weight"].zero_()
    tensors["r_eta.head.2.bias"].copy_(torch.tensor([5.0, -5.0, 0.0, 0.0]))
    model.write_bytes(safetensors_bytes(tensors, metadata))
    shaping = learning_study.shaping_at_the_end(run, "blank", n_states=200)
    assert shaping["r_eta_mean_per_action"] == [1.0, -1.0, 0.0, 0.0]
    assert shaping["r_eta_positive_per_action"] == [1.0, 0.0, 0.0, 0.0] and shaping["r_eta_saturated"] == 0.5
    # the other actions' w·|r_in| is w·|r_η(b) − Σ π_ε r_η| > 0, and at most 2w
    assert 0 < shaping["median_abs_w_r_in_other_actions"] <= 2 * cfg["ars_weight"]
    assert 0 <= shaping["share_where_w_r_in_exceeds_the_gap"] <= 1
    # r_η's best move is "up" in every state: a shortest-path move exactly where "up" is one
    agents, goals = TaskSampler(load_map("blank")[1]).sample(np.random.default_rng(0), 200)
    up_is_shortest = learning_study.shortest_path_moves(load_map("blank")[1], agents, goals)[:, 0].mean()
    assert shaping["r_eta_best_is_a_shortest_path_move"] == round(float(up_is_shortest), 3)
    assert 0 < shaping["shortest_path_moves_share"] < 1
    assert shaping["shortest_path_moves_share"] <= shaping["best_fixed_move_share"] >= shaping[
        "r_eta_best_is_a_shortest_path_move"]  # "up" everywhere is one fixed move: the best one does as well


def test_shortest_path_moves_are_the_moves_that_shorten_the_way_round_a_wall():
    import learning_study

    blocked = np.zeros((3, 3), bool)
    blocked[1, 1] = True  # the goal (0, 1) is reached from (2, 1) round either side of the wall
    moves = learning_study.shortest_path_moves(blocked, np.array([[2, 1], [0, 0], [1, 0]]), np.array([[0, 1]] * 3))
    #                         up     down   left   right
    assert moves.tolist() == [[False, False, True, True],  # (2, 1): up is the wall, both sides are as short
                              [False, False, False, True],  # (0, 0): right onto the goal
                              [True, False, False, False]]  # (1, 0): up, then right


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig_intrinsic_reward", "fig_trajectories"])
def test_a_figure_from_networks_has_the_same_bytes_whatever_the_cpus_float_kernels(tmp_path, name):
    """The pinned figures that run networks are re-derived on any CPU by a fresh clone's README
    command. oneDNN restricted to SSE4.1 changes a forward pass's last bits here, as another CPU's
    kernels do; the figure's bytes must not change."""
    made = {}
    for isa in ("DEFAULT", "SSE41"):
        out = tmp_path / isa
        env = {**os.environ, "ONEDNN_MAX_CPU_ISA": isa}
        subprocess.run([sys.executable, str(REPO / "workflow" / "scripts" / "figures.py"), name, "--results",
                        str(REPO / "results"), "--config", str(REPO / "results" / "config.yaml"), "--out", str(out)],
                       check=True, env=env, cwd=REPO, capture_output=True)
        made[isa] = {ext: (out / f"{name}.{ext}").read_bytes() for ext in ("png", "pdf")}
    assert made["SSE41"] == made["DEFAULT"]


def test_staged_says_whether_each_configurations_finished_seeds_have_flattened(tmp_path):
    import staged

    cfg = staged.wave_config([0, 1])
    total = cfg["total_steps"]
    steps = range(0, total + 1, total // 50)
    shapes = {"dqn": lambda x: 0.9, "iddqn_w0.1": lambda x: 0.5 + 0.5 * x / total,  # +0.1 over the last 20%
              "eppe_dqn": lambda x: 0.8 + 0.1 * ((x * 50 // total - 45.5) ** 2 < 10)}  # level late, but noisy
    for run_id, shape in shapes.items():
        for seed in (0, 1):
            write_metrics(tmp_path / "runs" / run_id / f"seed{seed}",
                          [{"episode": i, "env_steps": x, "greedy_success_rate": shape(x)}
                           for i, x in enumerate(steps)])
    lines = staged.curves_so_far(tmp_path, cfg, ["dqn/seed0", "dqn/seed1", "iddqn_w0.1/seed1", "eppe_dqn/seed0"])
    assert len(lines) == 3  # configurations with no finished seed are left out
    assert lines[0].startswith("dqn (seeds 0, 1): greedy SR moved ") and lines[0].endswith(", flat")
    assert lines[1].startswith("iddqn_w0.1 (seeds 1): greedy SR moved +0.100") and lines[1].endswith("still learning")
    assert lines[2].startswith("eppe_dqn (seeds 0): ") and "undecided (" in lines[2], lines[2]
    assert lines[2].endswith(" seeds like these would show it flat)")  # more seeds would; the rising curve's could not


def test_staged_lists_the_files_of_finished_runs_only(tmp_path, capsys):
    import staged

    cfg = staged.wave_config([0, 1])
    # The wave trains into results/, whose runs folder is a link into staging/ (as in the repository):
    # the files are listed where git tracks them.
    staging, results = tmp_path / "staging", tmp_path / "results"
    results.mkdir()
    (results / "runs").symlink_to("../staging/runs", target_is_directory=True)
    (results / "eval").symlink_to("../staging/eval", target_is_directory=True)
    for seed in (0, 1):  # dqn seed 0 finished and evaluated, seed 1 still training
        run = staging / "runs" / "dqn" / f"seed{seed}"
        run.mkdir(parents=True)
        (run / "metrics.jsonl.partial").write_text("{}\n")
    (staging / "runs" / "dqn" / "config.yaml").write_text("gamma: 0.95\n")
    (staging / "runs" / "dqn" / "seed0" / "summary.json").write_text("{}")
    for layout in cfg["eval_layouts"]:
        out = staging / "eval" / "dqn" / "seed0" / f"{layout}.json"
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text("{}")
    staged.main(["--files", "--seeds", "0", "1", "--staging", str(results)])
    files = capsys.readouterr().out.split()
    staging = staging.resolve()
    assert f"{staging}/runs/dqn/seed0" in files and f"{staging}/runs/dqn/config.yaml" in files
    assert not any("seed1" in f for f in files)
    staged.main(["--seeds", "0", "1", "--staging", str(results)])
    n_runs = len(pipeline.all_runs(cfg)) * 2
    assert capsys.readouterr().out.startswith(f"{results}: 1 of {n_runs} runs finished and evaluated")
