"""What RL users reach for (issue 25): the README's Stable-Baselines3 and gymnasium example, run as
written; TensorBoard curves of a run, live and from its metrics, read back with TensorBoard's
own reader; and the rliable report, re-derived byte for byte from the committed eval files."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from clars.io import METRICS, METRICS_PARTIAL, metrics_lines, write_metrics
from clars.tools.cli import main
from clars.training.rundir import RunDir

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
sys.path.insert(0, str(REPO / "workflow" / "scripts"))


# ---- Stable-Baselines3 and gymnasium: the README's example ------------------------------------------


def readme_section(title: str) -> str:
    """The text of README.md's ``## title`` section, up to the next ``## `` heading."""
    text = README.read_text(encoding="utf-8")
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end >= 0 else None]


def python_blocks(text: str) -> list[str]:
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.MULTILINE | re.DOTALL)


@pytest.mark.slow
def test_the_readmes_sb3_and_gymnasium_example_runs_without_a_warning(tmp_path):
    """The block as the README has it, in a fresh interpreter (every import made anew) with every
    warning an error: SB3's check_env, its DQN on the wrapped env and on make_vec_env, gym.make_vec."""
    pytest.importorskip("stable_baselines3")
    blocks = [b for b in python_blocks(readme_section("Using the pieces")) if "stable_baselines3" in b]
    assert len(blocks) == 1, "one SB3 example in Using the pieces"
    example = blocks[0]
    assert "check_env(" in example and "DQN(" in example and "gym.make_vec(" in example
    assert 'gym.make_vec("clars/GridPath-v0", num_envs=4, map="fishbone")' in example
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}  # one core, as every test here
    out = subprocess.run([sys.executable, "-W", "error", "-c", example], cwd=tmp_path, env=env,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stderr == "", out.stderr[-3000:]  # nothing printed past the warnings machinery either


def test_the_wrapper_is_what_the_readme_says():
    import gymnasium as gym
    import numpy as np

    import clars  # noqa: F401 - registers clars/GridPath-v0
    from clars.envs.gridpath import AGENT, GOAL, OBSTACLE, OneHotPlanes

    env = OneHotPlanes(gym.make("clars/GridPath-v0", map="fishbone"))
    planes, _ = env.reset(seed=0)
    labels = env.unwrapped._obs()
    assert planes.shape == (768,) and planes.dtype == np.uint8 and env.observation_space.contains(planes)
    for k, code in enumerate((OBSTACLE, AGENT, GOAL)):
        assert np.array_equal(planes.reshape(3, 16, 16)[k], labels == code)


# ---- TensorBoard -------------------------------------------------------------------------------------

# A tiny clars_dqn run without the curriculum (ARS: r_η's losses and spread), with gradient steps,
# evaluations and two checkpoints.
TINY = ["--set", "total_steps=480", "--set", "n_envs=4", "--set", "learning_starts=32", "--set", "batch_size=8",
        "--set", "final_eval_tasks=4", "--set", "eval_tasks=4", "--set", "eval_every=120",
        "--set", "checkpoint_every=160", "--set", "ars_update_every=2", "--set", "ars_window=64"]
EVERY = 40


def train(out: Path, *extra):
    main(["train", "clars_dqn", "--no-cl", "--seed", "3", "--out", str(out), *TINY, *extra])


def events(folder: Path) -> dict[str, list[tuple]]:
    """Every scalar in ``folder``'s event files, read by TensorBoard's own reader: tag → [(step, value, time)]."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    acc = EventAccumulator(str(folder), size_guidance={"scalars": 0})  # 0: keep every point
    acc.Reload()
    return {tag: [(e.step, e.value, e.wall_time) for e in acc.Scalars(tag)] for tag in acc.Tags()["scalars"]}


def without_wall(run: Path) -> list[dict]:
    return [{k: v for k, v in json.loads(line).items() if k != "wall"} for line in metrics_lines(run)]


class Killed(Exception):
    pass


@pytest.fixture(scope="module")
def tiny_runs(tmp_path_factory):
    """The same run trained with --tensorboard, without it, and with it but killed after its
    first checkpoint and resumed."""
    pytest.importorskip("tensorboard")
    root = tmp_path_factory.mktemp("tb")
    train(root / "on", "--tensorboard", "--tensorboard-every", str(EVERY))
    train(root / "off")
    original = RunDir.save_checkpoint

    def save_then_die(self, parts, rng, cfg):
        original(self, parts, rng, cfg)
        raise Killed

    RunDir.save_checkpoint = save_then_die
    try:
        with pytest.raises(Killed):
            train(root / "cut", "--tensorboard", "--tensorboard-every", str(EVERY))
    finally:
        RunDir.save_checkpoint = original
    (root / "cut" / METRICS_PARTIAL).unlink()  # as a kill leaves it: lines past the checkpoint
    train(root / "cut", "--tensorboard", "--tensorboard-every", str(EVERY), "--resume")
    return root


def test_the_flag_changes_nothing_in_training(tiny_runs):
    on, off = tiny_runs / "on", tiny_runs / "off"
    assert (on / "tensorboard").is_dir() and not (off / "tensorboard").exists()
    assert without_wall(on) == without_wall(off)
    assert (on / "model.safetensors").read_bytes() == (off / "model.safetensors").read_bytes()


def test_live_curves_hold_what_the_issue_asks_for(tiny_runs):
    run = tiny_runs / "on"
    curves = events(run / "tensorboard")
    for tag in ("rollout/ep_rew_mean", "rollout/success_rate", "rollout/exploration_rate", "eval/greedy_success_rate",
                "train/loss", "train/loss_eta", "train/loss_critic", "time/updates_per_s", "time/fps", "ars/w_r_in"):
        assert curves.get(tag), tag
    lines = [json.loads(line) for line in metrics_lines(run)]
    if any("r_spread" in line for line in lines):  # the metrics field is newer than this test
        assert curves["ars/r_spread"] and curves["ars/w_r_spread"]
    # one point per multiple of EVERY passed, at the first episode past it, and one at the end
    steps = [s for s, _, _ in curves["rollout/exploration_rate"]]
    marks = {}
    for line in lines:
        marks.setdefault(line["env_steps"] // EVERY, line["env_steps"])
    expected = sorted(v for k, v in marks.items() if k > 0)
    if expected[-1] != lines[-1]["env_steps"]:
        expected.append(lines[-1]["env_steps"])
    assert steps == expected
    # a point's values are those of the metrics lines up to it
    at = steps[len(steps) // 2]
    upto = lines[: next(i for i, line in enumerate(lines) if line["env_steps"] == at) + 1]  # written at the first
    mean = sum(line["return_ex"] for line in upto[-100:]) / len(upto[-100:])
    assert dict((s, v) for s, v, _ in curves["rollout/ep_rew_mean"])[at] == pytest.approx(mean, rel=1e-6)
    last = upto[-1]
    assert dict((s, v) for s, v, _ in curves["rollout/exploration_rate"])[at] == pytest.approx(last["epsilon"])
    assert dict((s, t) for s, _, t in curves["train/loss"])[at] == pytest.approx(last["wall"]["total"])
    evaluated = [(line["env_steps"], line["greedy_success_rate"]) for line in lines if "greedy_success_rate" in line]
    assert [s for s, _, _ in curves["eval/greedy_success_rate"]] == [s for s, _ in evaluated]
    assert [v for _, v, _ in curves["eval/greedy_success_rate"]] == pytest.approx([v for _, v in evaluated])
    # updates per second: the learner's schedule over the training time between two points
    (s0, _, t0), (s1, rate, t1) = curves["time/updates_per_s"][-2:]

    def done(steps):
        return max(0, (steps - 32) // 4 + 1)  # learning_starts 32, train_frequency 4 (the default)

    assert rate == pytest.approx((done(s1) - done(s0)) / (t1 - t0), rel=1e-5)


def test_the_pinned_style_conversion_writes_what_the_live_run_wrote(tiny_runs, tmp_path, capsys):
    """`clars tensorboard` from the finished run's metrics gives the live events exactly (each
    event's time is the run's training time, in its metrics), and a second conversion replaces the
    first rather than adding to it."""
    copy = tmp_path / "runs" / "clars_dqn" / "seed3"
    shutil.copytree(tiny_runs / "on", copy, ignore=shutil.ignore_patterns("tensorboard"))
    for _ in range(2):
        main(["tensorboard", str(tmp_path / "runs"), "--every", str(EVERY)])
    assert "wrote the TensorBoard curves of 1 runs" in capsys.readouterr().out
    assert len(list((copy / "tensorboard").iterdir())) == 1
    assert events(copy / "tensorboard") == events(tiny_runs / "on" / "tensorboard")


def test_a_resumed_run_shows_each_point_once(tiny_runs):
    """Killed after a checkpoint with metrics logged past it, then resumed: the curves are those of
    the uninterrupted run (step and value; the training times differ)."""
    cut, whole = events(tiny_runs / "cut" / "tensorboard"), events(tiny_runs / "on" / "tensorboard")
    assert without_wall(tiny_runs / "cut") == without_wall(tiny_runs / "on")
    timing = {tag for tag in whole if tag.startswith("time/")}
    assert set(cut) == set(whole)
    for tag in set(whole) - timing:
        assert [(s, v) for s, v, _ in cut[tag]] == [(s, v) for s, v, _ in whole[tag]], tag
    for tag in timing:
        assert [s for s, _, _ in cut[tag]] == [s for s, _, _ in whole[tag]], tag


def test_tensorboard_command_errors_are_one_line(tmp_path, capsys):
    def fails(argv, needle):
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and err.count("\n") == 1 and needle in err, err

    fails(["tensorboard", str(tmp_path / "nothing")], "not a folder")
    fails(["tensorboard", str(tmp_path)], f"no {METRICS}")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / METRICS).write_text('{"episode": 1}\n')  # not compressed
    fails(["tensorboard", str(tmp_path)], f"{METRICS}: not a readable metrics file")
    write_metrics(tmp_path / "run", [{"episode": 1}])
    fails(["tensorboard", str(tmp_path), "--every", "0"], "positive")
    fails(["tensorboard", str(tmp_path)], f"{METRICS}:1: not a clars metrics line")


def test_event_files_are_ignored_by_git():
    if shutil.which("git") is None or not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    # results/runs is a link into staging/: git sees the files where the link leads
    runs = (REPO / "results" / "runs").resolve().relative_to(REPO)
    path = f"{runs}/dqn/seed0/tensorboard/events.out.tfevents.1.host.1.0"
    out = subprocess.run(["git", "check-ignore", "-q", path], cwd=REPO)
    assert out.returncode == 0, f"{path} is not ignored"


# ---- rliable -----------------------------------------------------------------------------------------


@pytest.mark.slow
def test_the_rliable_report_is_the_committed_one_byte_for_byte(tmp_path):
    """Re-derived from the committed eval files, the table and the figure are the committed bytes:
    the bootstrap is seeded and every number rounded before it is written or drawn."""
    pytest.importorskip("rliable")
    import pipeline
    import rliable_report

    rliable_report.write_report(REPO / "results", REPO / "results" / "config.yaml", tmp_path / "t", tmp_path / "f")
    pinned = {**{f"{name}.{ext}": REPO / "results" / "tables" for name in pipeline.RLIABLE_TABLES
                 for ext in pipeline.TABLE_FORMATS},
              **{f"{name}.{ext}": REPO / "paper_figures" for name in pipeline.RLIABLE_FIGURES
                 for ext in pipeline.FIGURE_FORMATS}}
    for name, folder in pinned.items():
        new = (tmp_path / ("t" if folder.name == "tables" else "f") / name).read_bytes()
        assert new == (folder / name).read_bytes(), f"{folder / name} differs from its re-derivation"


def test_rliable_intervals_on_a_designed_case(monkeypatch):
    """rliable's IQM and mean of known scores, and intervals that hold the point and stay in [0, 1]."""
    pytest.importorskip("rliable")
    import numpy as np
    import rliable_report

    monkeypatch.setattr(rliable_report, "INTERVAL_REPS", 500)  # seconds, not the report's half minute
    monkeypatch.setattr(rliable_report, "PROFILE_REPS", 200)

    scores = {"a": np.array([[0.1, 0.2, 0.3, 0.4], [0.3, 0.4, 0.5, 0.6]]),  # 2 seeds x 4 layouts
              "b": np.array([[0.5, 0.5, 0.5, 0.5], [0.5, 0.5, 0.5, 0.5]])}
    first = rliable_report.aggregates(scores)
    assert first == rliable_report.aggregates(scores)  # seeded: the same every time
    # IQM: the middle four of the eight sorted scores (0.3, 0.3, 0.4, 0.4)
    assert first["a"]["iqm"].mean == pytest.approx(0.35) and first["a"]["mean"].mean == pytest.approx(0.35)
    assert first["b"]["iqm"].mean == first["b"]["iqm"].lo == first["b"]["iqm"].hi == 0.5  # nothing varies
    for estimate in (*first["a"].values(), *first["b"].values()):
        assert 0 <= estimate.lo <= estimate.mean <= estimate.hi <= 1
    taus = rliable_report.thresholds(10)
    assert taus.tolist() == pytest.approx([0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75, 0.85, 0.95])
    profile, bands = rliable_report.profiles(scores, taus)
    assert profile["a"].tolist() == [1.0, 0.875, 0.75, 0.5, 0.25, 0.125, 0.0, 0.0, 0.0, 0.0]
    assert np.all(bands["a"][0] <= profile["a"]) and np.all(profile["a"] <= bands["a"][1])


def test_a_stratified_bootstrap_over_a_few_seeds_covers_less_than_95_percent():
    """What the rliable captions say: rliable's stratified percentile bootstrap of a mean over a few
    seeds covers well under 95% of problems whose truth is known, less on one layout than over
    five, and comes near 95% only with many seeds (so the simulation measures coverage at all)."""
    import rliable_report

    three, five = rliable_report.bootstrap_coverage(3, 5), rliable_report.bootstrap_coverage(5, 5)
    three_on_one, five_on_one = rliable_report.bootstrap_coverage(3, 1), rliable_report.bootstrap_coverage(5, 1)
    assert three_on_one < three < 0.9 and five_on_one < five < 0.93
    assert three < five and three_on_one < five_on_one  # more seeds, nearer the nominal 95%
    assert five_on_one + 0.05 < rliable_report.bootstrap_coverage(40, 1) < 0.98
