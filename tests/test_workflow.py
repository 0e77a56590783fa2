"""Tests of the pipeline: the run registry and the clars train arguments, the bootstrap intervals,
the verdict rules, the tables, claims and verify on small synthetic results folders, and the
Snakemake DAG (dry runs only: the smoke profile's real run is in .ci/run)."""

import copy
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow" / "scripts"))

import analysis  # noqa: E402
import claims  # noqa: E402
import figures  # noqa: E402
import pipeline  # noqa: E402
import tables  # noqa: E402
import verify  # noqa: E402
from analysis import Estimate, Results, bootstrap, mean_ci, moving_average  # noqa: E402

BASE = pipeline.read_yaml(REPO / "workflow" / "config.yaml")


def small_config(**changes) -> dict:
    cfg = copy.deepcopy(BASE)
    cfg.update(episodes=40, seeds=[0, 1, 2], bootstrap_samples=300, smoothing_window=10)
    cfg.update(changes)
    return cfg


# ---- synthetic results folder --------------------------------------------------------------------

# Per-method quality in [0, 1]: success rate, and how fast and how far the reward curve rises.
QUALITY = {"dqn": 0.3, "iddqn": 0.6, "eppe_dqn": 0.4, "count_dqn": 0.5, "clars_dqn": 0.9,
           "clars_dqn_no_ars": 0.35, "clars_dqn_no_per": 0.88, "ars_dqn": 0.8}


def quality(run_id: str) -> float:
    if run_id.startswith("iddqn_w"):
        return 0.6 - (float(run_id[7:]) - 0.1)  # IDDQN degrades as w grows
    if run_id.startswith("ars_dqn_w"):
        return 0.8  # ARS-DQN does not
    return QUALITY[run_id]


def make_results(root: Path, cfg: dict, noise: float = 0.01) -> Path:
    """A complete results folder (runs/, eval/, config.yaml) for every run of ``cfg``, with
    per-seed noise small enough that the designed differences are clear."""
    root = Path(root)
    for run in pipeline.all_runs(cfg).values():
        q = quality(run.id)
        n_bytes = {"q": 1000, "target": 1000, **({"r_eta": 1000, "critic": 996} if run.has_ars else {})}
        for seed in cfg["seeds"]:
            rng = np.random.default_rng([seed, len(run.id)])
            folder = root / "runs" / run.id / f"seed{seed}"
            folder.mkdir(parents=True)
            n = cfg["episodes"]
            progress = np.arange(1, n + 1) / n
            ret = -1.0 + 2.0 * q * np.minimum(1.0, 2 * progress) + noise * rng.standard_normal(n)
            with open(folder / "metrics.jsonl", "w") as f:
                for e in range(n):
                    record = {"episode": e + 1, "stage": 1, "map": cfg["train_map"], "return_ex": ret[e],
                              "return_total": ret[e] + 0.05, "length": 20, "success": bool(ret[e] > 0),
                              "epsilon": 0.1, "loss_q": 0.01, "wall": {"total": e * 0.1}}
                    if run.has_ars:
                        record["w_r_in"] = 0.01 * (1 + 0.1 * rng.standard_normal())
                    f.write(json.dumps(record) + "\n")
            wall = {"network": 2.0, "ars": 1.0 if run.has_ars else 0.0, "other": 5.0}
            wall["total"] = sum(wall.values()) * (1 + noise * rng.standard_normal())
            summary = {"method": run.method, "seed": seed, "config": pipeline.training_config(cfg, run),
                       "episodes": n, "wall": wall, "seconds_per_100_episodes": 100 * wall["total"] / n,
                       "parameter_bytes": n_bytes, "versions": {"cpu": "test", "platform": "test",
                                                                "python": "3", "torch": "2", "threads": 1},
                       "stage_changes": [{"episode": n // 3, "stage": 2, "map": "rectangular", "success_rate": 0.8}]
                       if run.method == "clars_dqn" and "--no-cl" not in run.flags else []}
            (folder / "summary.json").write_text(json.dumps(summary))
            for layout in cfg["eval_layouts"]:
                sr = float(np.clip(q - (0.1 if layout != cfg["train_map"] else 0.0)
                                   + noise * rng.standard_normal(), 0, 1))
                out = root / "eval" / run.id / f"seed{seed}" / f"{layout}.json"
                out.parent.mkdir(parents=True, exist_ok=True)
                out.write_text(json.dumps({"success_rate": sr, "average_path_length": 20 + 80 * (1 - sr),
                                           "spl": 0.9 * sr, "n_tasks": 100, "map": layout, "tasks": []}))
    (root / "config.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False))
    return root


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    cfg = small_config()
    return make_results(tmp_path_factory.mktemp("results"), cfg), cfg


# ---- the run registry and clars train's arguments --------------------------------------------------


def test_runs_are_trained_once_and_roles_share_them():
    runs = pipeline.all_runs(BASE)
    assert len(runs) == 12  # 5 main + 2 ablations + 3 ARS-DQN + 3 IDDQN weights, minus 1 shared IDDQN
    assert pipeline.main_runs(BASE)["iddqn"].id == f"iddqn_w{BASE['iddqn_weight']:g}"
    assert pipeline.ablation_runs(BASE)["no_cl"].id == f"ars_dqn_w{BASE['ars_weight']:g}" in runs
    assert len(pipeline.all_runs(small_config(ars_weight=0.2))) == 13  # no longer in sensitivity_weights


def test_ars_dqn_is_clars_dqn_without_the_curriculum():
    run = pipeline.ars_dqn_run(0.3)
    assert pipeline.train_args(run, {}) == "clars_dqn --no-cl --set ars_weight=0.3"
    assert pipeline.train_args(pipeline.iddqn_run(0.5), {}) == "iddqn --set iddqn_weight=0.5"


def test_train_args_pass_every_changed_training_key_and_the_run_wins():
    cfg = small_config(per_eps=2e-05, curriculum_stages=["blank", "fishbone"], ars_weight=0.2)
    changed = pipeline.overrides(cfg, BASE)
    assert "seeds" not in changed and "bootstrap_samples" not in changed  # pipeline keys never reach training
    args = pipeline.train_args(pipeline.ars_dqn_run(0.5), changed)
    assert "--set per_eps=2.0e-05" in args and "--set 'curriculum_stages=[blank, fishbone]'" in args
    assert args.count("ars_weight") == 1 and "ars_weight=0.5" in args


def test_yaml_values_read_back_as_clars_config_parses_them():
    from clars.config import parse_overrides

    for value in (1e-05, 0.1, 3, True, ["blank", "fishbone"], [0, 1]):
        text = pipeline.yaml_value(value)
        assert parse_overrides([f"per_eps={text}"], {"per_eps": None})["per_eps"] == value


def test_cli_lists_are_retyped():
    cfg = {"seeds": ["0", "1"], "eval_layouts": ["fishbone", "leaf"], "episodes": 3}
    pipeline.retype_cli_lists(cfg)
    assert cfg == {"seeds": [0, 1], "eval_layouts": ["fishbone", "leaf"], "episodes": 3}


# ---- statistics -----------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_bootstrap_interval_contains_the_mean(seed):
    values = np.random.default_rng(seed).normal(size=4)
    est = mean_ci(values, seeds=range(4), n_boot=500)
    assert est.lo <= est.mean <= est.hi
    assert est.mean == pytest.approx(values.mean())
    assert est.values == tuple(values) and est.n == 4


def test_bootstrap_is_deterministic_and_degenerate_for_equal_values():
    values = [0.2, 0.5, 0.9]
    assert bootstrap([values]) == bootstrap([values])
    est = bootstrap([[0.7, 0.7, 0.7]])
    assert est.lo == est.mean == est.hi == pytest.approx(0.7)


def test_bootstrap_of_two_groups_and_undefined_ratios():
    a, b = [1.0, 1.1, 0.9], [0.5, 0.6, 0.4]
    diff = bootstrap([a, b], lambda x, y: x - y)
    assert diff.mean == pytest.approx(0.5) and 0.3 < diff.lo < diff.mean < diff.hi < 0.7
    assert np.isnan(bootstrap([a, [0.0, 0.0]], lambda x, y: x / y).lo)


def test_moving_average_is_trailing():
    assert moving_average(np.array([1.0, 2, 3, 4]), 2).tolist() == [1.0, 1.5, 2.5, 3.5]
    assert moving_average(np.array([[2.0, 4.0]]), 10).tolist() == [[2.0, 3.0]]


# ---- verdict rules --------------------------------------------------------------------------------

R, NR, INC = claims.REPRODUCED, claims.NOT_REPRODUCED, claims.INCONCLUSIVE


@pytest.mark.parametrize(("lo", "hi", "n", "verdict"), [
    (0.1, 0.5, 3, R),  # excludes 0 in the paper's direction
    (-0.5, -0.1, 3, NR),  # excludes 0 in the other direction
    (-0.1, 0.5, 3, INC),  # contains 0
    (0.0, 0.5, 3, INC),  # touches 0: not excluded
    (0.1, 0.5, 1, INC),  # one seed: no verdict
    (float("nan"), float("nan"), 3, INC),  # undefined interval
])
def test_verdict_direction(lo, hi, n, verdict):
    assert claims.verdict_direction(Estimate((lo + hi) / 2, lo, hi), n) == verdict


@pytest.mark.parametrize(("lo", "hi", "verdict"), [
    (-0.05, 0.05, R), (0.15, 0.3, NR), (-0.4, -0.2, NR), (-0.05, 0.2, INC), (-0.3, 0.3, INC)])
def test_verdict_equivalence(lo, hi, verdict):
    assert claims.verdict_within(Estimate((lo + hi) / 2, lo, hi), -0.1, 0.1, 3) == verdict


def test_verdict_exact():
    assert claims.verdict_exact(1.99, 2.0) == R
    assert claims.verdict_exact(1.5, 2.0) == NR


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
    assert [r["method"] for r in t2.rows] == ["DQN", "IDDQN", "EPPE-DQN", "Count-based DQN", "CLARS-DQN"]
    clars_sr = t2.rows[-1]["sr"]
    assert clars_sr.mean == pytest.approx(0.9, abs=0.02) and clars_sr.seeds == (0, 1, 2)
    t3 = tables.table3_unseen(res)
    assert len(t3.rows) == 5 * (1 + len(pipeline.unseen_layouts(cfg)))
    t6 = tables.table6_memory(res)
    ars = next(r for r in t6.rows if r["method"].startswith("ARS-DQN"))
    assert ars["overhead"] == pytest.approx(99.8)
    t4 = tables.table4_time(res)
    assert t4.rows[0]["overhead"] is None and t4.rows[4]["overhead"].mean == pytest.approx(100 / 7, abs=2)


def test_tables_name_the_missing_file(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    (root / "eval" / "dqn" / "seed1" / "leaf.json").unlink()
    with pytest.raises(analysis.ResultsError, match=r"eval/dqn/seed1/leaf.json: missing"):
        tables.write_tables(root, root / "config.yaml", tmp_path / "out")


# ---- claims ---------------------------------------------------------------------------------------


def test_claims_on_designed_results(synthetic, tmp_path):
    root, cfg = synthetic
    found = {c.id: c for c in claims.write_claims(root, root / "config.yaml", tmp_path / "C.md", tmp_path / "c.csv")}
    # CLARS-DQN (0.9) is far above the best baseline, IDDQN (0.6): +30 pp, in both environments.
    assert found["T2-SR"].estimate.mean == pytest.approx(30, abs=3) and found["T2-SR"].verdict == R
    assert found["T3-SR"].verdict == R and found["T2-SR"].paper_in_ci is False
    assert found["F3-IDDQN-w0.5"].verdict == R  # IDDQN degrades with w by construction
    assert found["F3-ARS-w0.5"].verdict == R  # ARS-DQN does not
    assert found["F4a-ARS"].verdict == R  # without ARS (0.35) is the worst ablation
    assert found["F4b-PER-final"].verdict in (R, INC)
    assert found["T6-memory"].verdict == R and found["T6-memory"].estimate.mean == pytest.approx(1.998)
    md = (tmp_path / "C.md").read_text()
    assert "## Verdict rules" in md and "| T2-SR |" in md and "best baseline" in md.lower()
    assert len(list(csv.DictReader((tmp_path / "c.csv").open()))) == len(found)


def test_claims_against_the_paper_are_not_reproduced(tmp_path):
    cfg = small_config()
    root = make_results(tmp_path / "r", cfg)
    for seed in cfg["seeds"]:  # make CLARS-DQN fail everywhere
        for path in (root / "eval" / "clars_dqn" / f"seed{seed}").glob("*.json"):
            data = json.loads(path.read_text())
            data.update(success_rate=0.05 + 0.01 * seed, average_path_length=98.0)
            path.write_text(json.dumps(data))
    found = {c.id: c for c in claims.Claims(Results(root, cfg)).all()}
    assert found["T2-SR"].verdict == NR and found["T3-APL"].verdict == NR


def test_one_seed_is_always_inconclusive(tmp_path):
    cfg = small_config(seeds=[0])
    root = make_results(tmp_path / "r", cfg)
    found = claims.Claims(Results(root, cfg)).all()
    assert {c.verdict for c in found if c.kind != "exact"} == {INC}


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
    data["config"]["episodes"] = 7
    summary.write_text(json.dumps(data))
    problems = verify.verify(root, tmp_path / "v")
    assert any("table2_training.md: differs" in p for p in problems)
    assert any("dqn/seed1/summary.json: trained with episodes = 7" in p for p in problems)


# ---- figures (the reward curves need only metrics) ------------------------------------------------


@pytest.mark.parametrize("name", ["fig2_rewards", "fig3_weight_sensitivity", "fig4_ablation", "fig_w_r_in"])
def test_curve_figures(synthetic, tmp_path, name):
    root, cfg = synthetic
    paths = figures.DRAW[name](Results(root, cfg), tmp_path)
    assert [p.name for p in paths] == [f"{name}.png", f"{name}.pdf"]
    assert all(p.stat().st_size > 1000 for p in paths)


def test_band_brackets_the_mean():
    curves = np.random.default_rng(0).normal(size=(3, 50))
    x, mean, lo, hi = figures.band(curves, 200, points=20)
    assert len(x) == 20 and x[0] == 1 and x[-1] == 50
    assert np.all(lo <= mean + 1e-12) and np.all(mean <= hi + 1e-12)


def test_example_tasks_are_the_longest():
    tasks = np.array([[0, 0, 1, 1, 5], [0, 0, 2, 2, 9], [0, 0, 3, 3, 9], [0, 0, 4, 4, 1], [0, 0, 5, 5, 7]])
    assert figures.example_tasks(tasks, 3)[:, 4].tolist() == [9, 9, 7]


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
    n_runs, n_seeds = len(pipeline.all_runs(BASE)), len(BASE["seeds"])
    assert counts["train"] == n_runs * n_seeds == 36  # the no-CL ablation and main IDDQN are not trained twice
    assert counts["evaluate"] == n_runs * n_seeds * len(BASE["eval_layouts"])
    assert counts["record"] == 5 * len(BASE["eval_layouts"])
    assert counts["figure"] == len(pipeline.FIGURES) and counts["tables"] == counts["claims"] == 1


def test_smoke_profile_trains_on_its_own_config(tmp_path):
    out = snakemake("-n", "-F", "-p", "--workflow-profile", "workflow/profiles/smoke")
    assert out.returncode == 0, out.stderr
    text = out.stdout + out.stderr
    smoke = pipeline.read_yaml(REPO / "workflow" / "profiles" / "smoke" / "smoke.yaml")
    assert job_counts(text)["train"] == len(pipeline.all_runs({**BASE, **smoke})) * len(smoke["seeds"])
    line = next(ln for ln in text.splitlines() if "clars train clars_dqn --no-cl" in ln and "ars_weight=0.5" in ln)
    assert f"--set episodes={smoke['episodes']}" in line and f"--out {smoke['results_dir']}/runs/" in line
    assert "--resume --threads 1" in line


def test_a_config_failing_the_schema_stops_before_any_job(tmp_path):
    out = snakemake("--config", "episodes=0", f"results_dir={tmp_path}/results", f"figures_dir={tmp_path}/fig")
    assert out.returncode != 0
    assert "episodes" in out.stderr and "less than the minimum of 1" in out.stderr
    assert not any(tmp_path.iterdir())
