"""`clars bench --quick`: the benchmark runs end to end and writes the documented structure.

Timings are never asserted (DESIGN.md): a shared machine makes them noisy; only the shape of
bench.json and bench.md is checked."""

import json
import subprocess
import sys

import pytest

from clars import bench
from clars.cli import main

RUN_KEYS = {"seed", "episodes", "window_start_episode", "window_episodes", "seconds_per_100_episodes",
            "wall_per_100_episodes", "counts", "process_cpu_seconds", "process_wall_seconds", "parameters",
            "parameter_bytes"}


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    main(["bench", "--quick", "--out", str(out)])
    return json.loads((out / "bench.json").read_text()), (out / "bench.md").read_text()


def test_sections(quick):
    result, _ = quick
    assert {"schema", "machine", "settings", "methods", "breakdown", "memory", "sb3", "scale", "targets",
            "bench_seconds"} <= set(result)
    assert result["settings"]["quick"] is True
    assert {"cpu", "cores", "torch", "threads", "load_average_start", "cpu_share"} <= set(result["machine"])


def test_methods(quick):
    result, _ = quick
    methods = result["methods"]
    assert set(methods) == set(bench.METHODS)
    for row in methods.values():
        for key in ("seconds_per_100_episodes", "ratio_to_dqn", "limit_seconds_per_100_episodes", "wall_over_limit"):
            assert isinstance(row[key], float) and row[key] > 0, key
        assert len(row["spread"]) == 2 and row["spread"][0] <= row["seconds_per_100_episodes"] <= row["spread"][1]
        [run] = row["runs"]
        assert RUN_KEYS <= set(run)
        assert set(run["wall_per_100_episodes"]) == {"network", "ars", "other", "total"}
        assert set(run["counts"]) == {"gradient_steps", "ars_steps", "env_steps", "acting_forwards"}
        assert run["counts"]["gradient_steps"] > 0  # quick still trains, so the window is a training phase
        assert set(run["limit"]) == {"seconds", "seconds_per_100_episodes", "wall_over_limit"}
    assert methods["dqn"]["ratio_to_dqn"] == 1.0
    assert methods["dqn"]["runs"][0]["counts"]["ars_steps"] == 0
    assert methods["ars_dqn"]["runs"][0]["counts"]["ars_steps"] > 0


def test_breakdown_memory(quick):
    result, _ = quick
    parts = result["breakdown"]["parts"]
    assert set(parts) == {"ars", "network", "other", "total"}
    assert sum(parts[k]["share"] for k in ("ars", "network", "other")) == pytest.approx(1.0, abs=0.01)
    memory = result["memory"]
    assert set(memory["dqn"]["networks"]) == {"q", "target"}
    assert set(memory["ars_dqn"]["networks"]) == {"q", "target", "r_eta", "critic"}
    assert memory["dqn"]["total_bytes"] == 4 * memory["dqn"]["total_parameters"]  # float32
    assert memory["ars_dqn"]["ratio_to_dqn"] == pytest.approx(2.0, abs=0.01)


def test_sb3_scale_targets(quick):
    result, _ = quick
    sb3 = result["sb3"]
    if sb3["available"]:
        assert sb3["seconds_per_100_episodes"] > 0 and sb3["speedup"] > 0 and len(sb3["runs"]) == 1
    else:
        assert "not installed" in sb3["note"]
    scale = result["scale"]
    done = {(row["grid_size"], row["threads"]) for row in scale["rows"]}
    assert {(size, 1) for size in bench.SCALE_SIZES} <= done
    assert all((bench.BASE_SIZE, n) in done or n in scale["skipped_threads"] for n in bench.SCALE_THREADS)
    for row in scale["rows"]:
        assert row["dqn"]["seconds_per_100_episodes"] > 0 and row["clars_dqn"]["seconds_per_100_episodes"] > 0
    assert len(result["targets"]) == 4
    assert all({"target", "measured", "met"} <= set(t) for t in result["targets"])


def test_markdown(quick):
    result, md = quick
    for heading in ("Table 4", "Table 5", "Table 6", "Stable-Baselines3", "## Scale", "## Targets"):
        assert heading in md
    assert result["machine"]["cpu"] in md and result["machine"]["torch"] in md
    assert md.count("| met |") + md.count("| missed |") + md.count("| not measured |") == 4


def test_without_sb3(quick):
    """The SB3 section degrades to a note when the optional extra is missing."""
    result, _ = quick
    result = dict(result, sb3=bench.sb3_section(None, [], "skipped: stable-baselines3 is not installed"))
    result["targets"] = bench.targets_section(result)
    assert result["targets"][-1]["met"] is None
    assert "skipped: stable-baselines3" in bench.markdown(result)


def test_module_entry():
    done = subprocess.run([sys.executable, "-m", "clars.bench", "--help"], capture_output=True, text=True, check=True)
    assert "--quick" in done.stdout
