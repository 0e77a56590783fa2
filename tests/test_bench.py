"""`clars bench`: its sections agree with the runs' own summaries, its ratios are the right
arithmetic, the SB3 peer trains our network on an observation SB3 accepts and is evaluated like
ours, and a bare `clars bench` never writes the pinned results/benchmarks.

Timings are never asserted: a shared machine makes them noisy."""

import argparse
import json
import tempfile
import warnings

import gymnasium
import numpy as np
import pytest
import torch

from clars.config import REPO_ROOT, load_config
from clars.envs.gridpath import OneHotPlanes
from clars.envs.mapfile import load_map, map_path, read_tasks, tasks_path
from clars.errors import ClarsError
from clars.tools import bench
from clars.training.greedy import run_greedy
from clars.training.nets import GridCNN, labels_on_map
from clars.training.rewards import STORED_AS, intrinsic_reward

PINNED = [REPO_ROOT / "results" / "benchmarks" / name for name in ("bench.json", "bench.md", "peer.json", "peer.md")]


def quick_config(*overrides):
    return load_config(overrides=[*(f"{k}={v}" for k, v in bench.QUICK_OVERRIDES.items()), *overrides])


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """The benchmark at its --quick size, 2 repeats; the runs' folders are kept to compare against."""
    runs_dir = tmp_path_factory.mktemp("bench-runs")
    return bench.run_bench(quick_config(), bench.QUICK_STEPS, 2, bench.QUICK_UPDATES, runs_dir,
                           (bench.QUICK_INFERENCE_STATES, bench.QUICK_INFERENCE_ROUNDS)), runs_dir


def test_every_method_is_timed_once_per_repeat_with_the_repeats_seed(quick):
    result, _ = quick
    assert {"schema", "machine", "settings", "methods", "breakdown", "memory", "inference", "network"} <= set(result)
    assert list(result["methods"]) == list(bench.TIMED)  # the tables' order
    for row in result["methods"].values():
        assert [r["seed"] for r in row["runs"]] == [0, 1]


def test_method_times_are_the_runs_own_timers(quick):
    result, runs_dir = quick
    for method, row in result["methods"].items():
        for run in row["runs"]:
            summary = json.loads((runs_dir / f"{method}-s{run['seed']}" / "summary.json").read_text())
            for key in ("wall", "episodes", "env_steps", "gradient_steps", "parameters"):
                assert run[key] == summary[key], (method, key)
            assert run["env_steps"] >= bench.QUICK_STEPS and run["gradient_steps"] > 0
            per_100 = bench.per_unit(run, run["wall"]["total"], "per_100_episodes")
            assert per_100 == pytest.approx(summary["seconds_per_100_episodes"], abs=1e-3)
        per_1000 = [1000 * r["wall"]["total"] / r["env_steps"] for r in row["runs"]]
        assert row["seconds_per_1000_steps"]["median"] == pytest.approx(np.median(per_1000), abs=1e-3)
    assert result["methods"]["dqn"]["ratio_to_dqn_per_1000_steps"]["median"] == 1.0


def test_ratios_pair_the_runs_of_one_repeat():
    def run(total, episodes, steps):
        return {"wall": {"network": total / 2, "ars": 0.0, "other": total / 2, "total": total},
                "episodes": episodes, "env_steps": steps}

    runs = {"dqn": [run(2.0, 10, 100), run(4.0, 10, 200)], "ars_dqn": [run(3.0, 10, 100), run(4.0, 10, 100)]}
    section = bench.methods_section(runs)["ars_dqn"]
    # per 100 episodes: DQN 20, 40; ARS-DQN 30, 40 → ratios 1.5, 1.0
    assert section["seconds_per_100_episodes"] == {"median": 35.0, "min": 30.0, "max": 40.0, "n": 2}
    assert section["ratio_to_dqn_per_100_episodes"] == {"median": 1.25, "min": 1.0, "max": 1.5, "n": 2}
    # per 1000 steps: DQN 20, 20; ARS-DQN 30, 40 → ratios 1.5, 2.0
    assert section["ratio_to_dqn_per_1000_steps"] == {"median": 1.75, "min": 1.5, "max": 2.0, "n": 2}


def test_breakdown_splits_ars_dqns_total(quick):
    result, _ = quick
    parts = result["breakdown"]["parts"]
    assert list(parts) == ["network", "ars", "other", "total"]
    assert parts["ars"]["share"]["median"] > 0  # ARS-DQN does ARS work
    assert sum(parts[p]["share"]["median"] for p in ("network", "ars", "other")) == pytest.approx(1.0, abs=1e-3)
    runs = result["methods"]["ars_dqn"]["runs"]
    totals = [bench.per_unit(r, r["wall"]["total"], "per_1000_steps") for r in runs]
    assert parts["total"]["seconds_per_1000_steps"]["median"] == pytest.approx(np.median(totals), abs=1e-3)


def test_memory_in_mib(quick):
    result, _ = quick
    memory = result["memory"]
    cfg = quick_config()
    r_name = STORED_AS[cfg["ars_reward"]]  # the default r's name: r_eta (the paper's network) or r_head
    assert set(memory["dqn"]["networks"]) == {"q", "target"}
    assert set(memory["ars_dqn"]["networks"]) == {"q", "target", r_name, "critic"}
    for row in memory.values():
        assert row["bytes"] == 4 * row["parameters"]  # float32
        assert row["mib"] == pytest.approx(row["bytes"] / 2**20, abs=1e-4)
    # each network's size, counted here from the networks themselves: the paper's r_eta is a copy of Q
    # (a ratio of 2), q_features's head only 4 weights per feature (about 1.5, nearly all the critic's)
    size = cfg["grid_size"]
    q = GridCNN(size, size, 4)
    nets = {"q": q, "target": q, "critic": GridCNN(size, size, 1), r_name: intrinsic_reward(cfg["ars_reward"], size, q)}
    count = {name: sum(p.numel() for p in net.parameters()) for name, net in nets.items()}
    assert {name: row["parameters"] for name, row in memory["ars_dqn"]["networks"].items()} == count
    ratio = sum(count.values()) / (count["q"] + count["target"])
    assert memory["ars_dqn"]["ratio_to_dqn"] == pytest.approx(ratio, abs=1e-4)


def test_network_section(quick):
    result, _ = quick
    network = result["network"]
    variants = network["variants"]
    assert list(variants) == list(bench.VARIANTS)
    fp32 = variants["fp32"]["rates"]
    for row in variants.values():
        speedups = [r / f for r, f in zip(row["rates"], fp32, strict=True)]
        assert row["speedup_over_fp32"]["median"] == pytest.approx(np.median(speedups), abs=1e-3)
    assert variants["fp32"]["parameters"] == sum(p.numel() for p in GridCNN(16, 16, 4).parameters())
    assert variants["lean"]["parameters"] < variants["fp32"]["parameters"]
    assert list(network["scale"]) == ["12", "16", "32"]
    assert network["scale"]["16"]["cost_vs_base"]["median"] == 1.0


def test_inference_times_every_methods_greedy_step_paired_by_round(quick):
    result, _ = quick
    inference = result["inference"]
    assert list(inference["methods"]) == list(bench.TIMED)
    assert inference["states"] == bench.QUICK_INFERENCE_STATES
    dqn = inference["methods"]["dqn"]["rounds"]
    for row in inference["methods"].values():
        assert len(row["rounds"]) == bench.QUICK_INFERENCE_ROUNDS and min(row["rounds"]) > 0
        ratios = [r / d for r, d in zip(row["rounds"], dqn, strict=True)]
        assert row["ratio_to_dqn"]["median"] == pytest.approx(np.median(ratios), abs=1e-3)


def test_lean_cnn_quarters_the_fc_inputs():
    net = bench.lean_cnn(16, 16)
    assert net.head[0].in_features == GridCNN(16, 16, 4).head[0].in_features // 4
    assert net(torch.zeros(2, 16, 16, dtype=torch.int8)).shape == (2, 4)


def test_markdown_has_every_section_in_one_unit(quick):
    result, _ = quick
    md = bench.markdown(result)
    for heading in ("Table 4", "Table 5", "Table 6", "## Single-step inference", "## The shared CNN's update"):
        assert heading in md
    for label in bench.TIMED.values():
        assert f"| {label} |" in md
    assert "MiB" in md and " MB" not in md
    assert result["machine"]["cpu"] in md


def test_a_bare_clars_bench_writes_under_the_current_folder(quick, tmp_path, monkeypatch):
    result, _ = quick
    def pinned():
        return {p: p.stat().st_mtime_ns for p in PINNED if p.exists()}

    before = pinned()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(bench, "run_bench", lambda *args: result)
    bench.cli_bench(argparse.Namespace(quick=True, set=[], steps=None, repeats=None, out=None, peer=False))
    assert json.loads((tmp_path / bench.DEFAULT_OUT / "bench.json").read_text())["schema"] == result["schema"]
    assert (tmp_path / bench.DEFAULT_OUT / "bench.md").exists()
    assert pinned() == before


# ---- the peer check --------------------------------------------------------------------------


@pytest.fixture(scope="module")
def peer():
    pytest.importorskip("stable_baselines3")
    from clars.tools import peer

    return peer


@pytest.mark.parametrize("layout", ["blank", "fishbone"])
def test_one_hot_planes_pass_sb3s_check_env_without_warnings(peer, layout):
    from stable_baselines3.common.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(OneHotPlanes(gymnasium.make("clars/GridPath-v0", map=layout)))


def test_one_hot_planes_are_the_networks_input():
    env = OneHotPlanes(gymnasium.make("clars/GridPath-v0", map="fishbone"))
    planes, _ = env.reset(seed=3)
    labels = torch.from_numpy(env.unwrapped._obs())
    first_layer_input = labels[None, None] == GridCNN(16, 16, 4).codes  # what GridCNN.forward builds
    assert planes.dtype == np.uint8 and env.observation_space.contains(planes)
    assert torch.equal(torch.from_numpy(planes).view(first_layer_input.shape).bool(), first_layer_input)


def copy_into_sb3(net: GridCNN, model):
    """Our network's weights into SB3's Q-network (features extractor + Q head)."""
    q = model.q_net
    q.features_extractor.layers.load_state_dict(torch.nn.Sequential(*net.features, *net.head[:-1]).state_dict())
    q.q_net[0].load_state_dict(net.head[-1].state_dict())


def test_sb3_trains_our_network(peer):
    cfg = quick_config()
    model = peer.sb3_model(cfg, 0, "blank")
    net = GridCNN(16, 16, 4)
    assert sum(p.numel() for p in model.q_net.parameters()) == sum(p.numel() for p in net.parameters())
    copy_into_sb3(net, model)
    tasks = read_tasks(tasks_path(map_path("blank")))[:8]
    _, blocked = load_map("blank")
    env = peer.make_env(cfg, "blank")
    planes = np.stack([env.reset(options={"start": t[0:2], "goal": t[2:4]})[0] for t in tasks])
    labels = labels_on_map(blocked, tasks[:, 0:2], tasks[:, 2:4])
    with torch.no_grad():
        assert torch.allclose(model.q_net(torch.from_numpy(planes).float()), net(labels), atol=1e-6)


def test_sb3s_rollouts_through_the_env_match_run_greedy(peer):
    """The two evaluations of the peer check measure the same thing: our network, copied into
    SB3, succeeds on the same tasks in the same number of steps either way."""
    cfg = quick_config()
    model, net = peer.sb3_model(cfg, 0, "blank"), GridCNN(16, 16, 4)
    copy_into_sb3(net, model)
    tasks = read_tasks(tasks_path(map_path("blank")))[:30]
    _, blocked = load_map("blank")
    success, length = peer.EnvRollouts(cfg, "blank", tasks).run(peer.greedy(model))
    ours = run_greedy(net, blocked, tasks[:, 0:2], tasks[:, 2:4], cfg["max_steps"])
    assert np.array_equal(success, ours.success) and np.array_equal(length, ours.length)


def test_sb3_settings_are_ours(peer):
    cfg = load_config()
    settings = peer.sb3_settings(cfg)
    assert settings["gradient_steps"] * cfg["train_frequency"] == cfg["n_envs"] * settings["train_freq"][0]
    assert settings["target_update_interval"] == cfg["target_update_steps"] * cfg["train_frequency"]
    assert settings["n_steps"] == cfg["n_step"] and settings["batch_size"] == cfg["batch_size"]
    few_copies = peer.sb3_settings(dict(cfg, n_envs=4, train_frequency=8))
    assert few_copies["train_freq"] == (2, "step") and few_copies["gradient_steps"] == 1
    with pytest.raises(ClarsError, match="divide"):
        peer.sb3_settings(dict(cfg, n_envs=3, train_frequency=2))
    with pytest.raises(ClarsError, match="Double DQN"):
        peer.sb3_settings(dict(cfg, double_dqn=True))


def test_time_ratio_is_ours_over_sb3():
    reached = {"reached": {"seconds": 2.0}}
    assert bench.time_ratio(reached, {"reached": {"seconds": 8.0}}) == 0.25
    assert bench.time_ratio(reached, {"reached": None}) is None
    evaluations = [{"greedy_success_rate": 0.5, "seconds": 1}, {"greedy_success_rate": 0.8, "seconds": 2},
                   {"greedy_success_rate": 0.9, "seconds": 3}]
    assert bench.first_reaching(evaluations, 0.8)["seconds"] == 2
    assert bench.first_reaching(evaluations, 0.95) is None


def test_peer_check_end_to_end(peer, tmp_path, monkeypatch):
    steps = bench.QUICK_STEPS
    cfg = quick_config()
    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    result = bench.run_peer(cfg, steps, [0], tmp_path / "runs")
    assert not any(temp.iterdir()), "the peer check leaves nothing in the temp dir"
    assert result["settings"]["map"] == "blank" and result["settings"]["sb3_arguments"]["n_steps"] == cfg["n_step"]
    for key in ("ours", "sb3"):
        [run] = result[key]["runs"]
        assert run["env_steps"] >= steps and run["gradient_steps"] > 0
        marks = [e["env_steps"] // 32 for e in run["evaluations"]]  # eval_every is 32 in --quick
        assert marks and marks == sorted(set(marks))
        assert all(e["seconds"] <= run["seconds"] for e in run["evaluations"])
        assert 0.0 <= run["final_success_rate"] <= 1.0
    assert result["ours"]["runs"][0]["parameters"] == result["sb3"]["runs"][0]["parameters"]
    md = bench.peer_markdown(result)
    assert "Stable-Baselines3" in md and "What still differs" in md
