"""Tests of clars.tools.evaluate: loading a run folder, the evaluation JSON, and ``clars evaluate``."""

import json
import shutil

import numpy as np
import pytest
import torch
from safetensors.torch import save_file

from clars.envs.layouts import DEFAULT_SIZE
from clars.envs.mapfile import MAPS_DIR, load_map, read_tasks, tasks_path, write_map, write_tasks
from clars.envs.oracle import shortest_path_length
from clars.errors import ClarsError
from clars.tools.cli import main
from clars.tools.evaluate import evaluate, load_intrinsic, load_policy
from clars.training.nets import GridCNN

RESULT_KEYS = {"success_rate", "average_path_length", "spl", "n_tasks", "map", "checkpoint", "max_steps", "tasks"}
TASK_KEYS = {"start", "goal", "optimal_length", "success", "length", "collided"}


def copy_run(run, dest):
    shutil.copytree(run, dest)
    return dest


def write_model(folder, nets: dict, method="dqn"):
    """Replace a run's model with ``nets``, in the format `RunDir.finish` writes."""
    tensors = {f"{name}.{k}": v.contiguous() for name, net in nets.items() for k, v in net.state_dict().items()}
    save_file(tensors, str(folder / "model.safetensors"),
              metadata={"method": method, "grid_size": str(DEFAULT_SIZE), "networks": ",".join(nets)})


def always(action: int) -> GridCNN:
    """A Q-network whose greedy action is always ``action`` (0 up, 1 down, 2 left, 3 right)."""
    net = GridCNN(DEFAULT_SIZE, DEFAULT_SIZE, 4)
    with torch.no_grad():
        net.head[-1].weight.zero_()
        net.head[-1].bias.copy_(torch.eye(4)[action])
    return net


def small_tasks(tmp_path, layout="fishbone", n=12):
    path = tmp_path / f"{layout}-first{n}.tasks.csv"
    write_tasks(path, read_tasks(MAPS_DIR / f"{layout}.tasks.csv")[:n])
    return path


def test_round_trip_json(run, tmp_path):
    result = evaluate(run, "fishbone", tasks=small_tasks(tmp_path))
    assert RESULT_KEYS <= result.keys()
    json.dumps(result)  # plain Python types only
    assert result["map"] == "fishbone" and result["checkpoint"] == str(run)
    assert result["n_tasks"] == len(result["tasks"]) == 12
    assert result["max_steps"] == json.loads((run / "summary.json").read_text())["config"]["max_steps"]
    assert 0.0 <= result["spl"] <= result["success_rate"] <= 1.0
    tasks = result["tasks"]
    assert all(t.keys() == TASK_KEYS for t in tasks)
    expected = read_tasks(MAPS_DIR / "fishbone.tasks.csv")[:12]
    assert [t["start"] + t["goal"] + [t["optimal_length"]] for t in tasks] == expected.tolist()
    apl = np.mean([t["length"] if t["success"] else result["max_steps"] for t in tasks])
    assert result["average_path_length"] == pytest.approx(apl)
    assert result["success_rate"] == pytest.approx(np.mean([t["success"] for t in tasks]))


def test_scores_of_a_known_policy(run, tmp_path):
    """"Always right" on the blank map: straight-right tasks succeed in their optimal length, the
    others crash into the east wall; APL counts the crash as the run's max_steps."""
    assert DEFAULT_SIZE == 16  # the hand-computed lengths below are for a 16-wide map
    folder = copy_run(run, tmp_path / "right")
    write_model(folder, {"q": always(3)})
    summary = json.loads((folder / "summary.json").read_text())
    summary["config"]["max_steps"] = 30
    (folder / "summary.json").write_text(json.dumps(summary))
    tasks = tmp_path / "blank.tasks.csv"
    write_tasks(tasks, np.array([[5, 2, 5, 9, 7], [5, 2, 6, 9, 8], [0, 0, 0, 15, 15], [3, 3, 2, 3, 1]]))
    result = evaluate(folder, "blank", tasks=tasks)
    assert [t["success"] for t in result["tasks"]] == [True, False, True, False]
    assert [t["collided"] for t in result["tasks"]] == [False, True, False, True]
    assert [t["length"] for t in result["tasks"]] == [7, 14, 15, 13]  # the crash is a step of its own
    assert result["success_rate"] == 0.5
    assert result["average_path_length"] == pytest.approx((7 + 30 + 15 + 30) / 4)
    assert result["spl"] == pytest.approx(0.5)
    assert result["max_steps"] == 30


def test_random_tasks_are_seeded_and_use_the_oracle(run):
    a = evaluate(run, "chevron", n_tasks=6, seed=3)
    b = evaluate(run, "chevron", n_tasks=6, seed=3)
    c = evaluate(run, "chevron", n_tasks=6, seed=4)
    assert a["tasks"] == b["tasks"] and a["tasks"] != c["tasks"]
    assert a["n_tasks"] == 6 and a["task_file"] is None
    _, blocked = load_map("chevron")
    for t in a["tasks"]:
        assert t["optimal_length"] == shortest_path_length(blocked, t["start"], t["goal"]) > 0


def test_cli_on_a_map_path_uses_its_own_tasks(run, tmp_path, capsys):
    """Any MovingAI map of the trained size works; its tasks default to <name>.tasks.csv beside it."""
    map_path = tmp_path / "warehouse.map"
    shutil.copy(MAPS_DIR / "chevron.map", map_path)
    write_tasks(tasks_path(map_path), read_tasks(MAPS_DIR / "chevron.tasks.csv")[:8])
    out = tmp_path / "eval" / "warehouse.json"
    main(["evaluate", "--checkpoint", str(run), "--map", str(map_path), "--out", str(out)])
    result = json.loads(out.read_text())
    assert RESULT_KEYS <= result.keys()
    assert result["map"] == "warehouse" and result["n_tasks"] == 8
    assert result["task_file"] == str(tmp_path / "warehouse.tasks.csv")
    assert "warehouse: SR" in capsys.readouterr().out


def test_cli_random_tasks_on_a_new_map(run, tmp_path):
    blocked = np.zeros((DEFAULT_SIZE, DEFAULT_SIZE), bool)
    blocked[5:15, 10] = True  # a wall in the middle of an empty room
    write_map(tmp_path / "room.map", blocked)
    out = tmp_path / "room.json"
    main(["evaluate", "--checkpoint", str(run), "--map", str(tmp_path / "room.map"), "--n-tasks", "4",
          "--seed", "1", "--out", str(out)])
    result = json.loads(out.read_text())
    assert result["n_tasks"] == 4 and result["task_seed"] == 1


def expect_exit_2(argv, capsys, *needles):
    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in err, err
    return err


def test_cli_size_mismatch(run, tmp_path, capsys):
    write_map(tmp_path / "small.map", np.zeros((12, 12), bool))
    expect_exit_2(["evaluate", "--checkpoint", str(run), "--map", str(tmp_path / "small.map"), "--n-tasks", "3"],
                  capsys, "small.map", "12x12", f"{DEFAULT_SIZE}x{DEFAULT_SIZE}")


def test_cli_corrupt_model(run, tmp_path, capsys):
    folder = copy_run(run, tmp_path / "corrupt")
    model = folder / "model.safetensors"
    model.write_bytes(model.read_bytes()[:1000])
    out = tmp_path / "never.json"
    expect_exit_2(["evaluate", "--checkpoint", str(folder), "--map", "fishbone", "--out", str(out)],
                  capsys, str(model))
    assert not out.exists()


def test_cli_missing_task_file(run, tmp_path, capsys):
    write_map(tmp_path / "bare.map", np.zeros((DEFAULT_SIZE, DEFAULT_SIZE), bool))
    expect_exit_2(["evaluate", "--checkpoint", str(run), "--map", str(tmp_path / "bare.map")],
                  capsys, "bare.tasks.csv", "--n-tasks")


@pytest.mark.parametrize("damage, needle", [
    ("no_folder", "no such run folder"),
    ("no_model", "model.safetensors: no such file"),
    ("no_summary", "summary.json: no such file"),
    ("bad_json", "summary.json:1: not valid JSON"),
    ("garbage_model", "model.safetensors: not a readable safetensors model"),
    ("empty_model", "model.safetensors: not a readable safetensors model"),
    ("wrong_keys", "wrong keys for the q network"),
    ("wrong_shape", "has shape"),
    ("stray_tensor", "belongs to none of the networks"),
])
def test_load_policy_errors(run, tmp_path, damage, needle):
    folder = tmp_path / "run"
    if damage != "no_folder":
        copy_run(run, folder)
    model, summary = folder / "model.safetensors", folder / "summary.json"
    if damage == "no_model":
        model.unlink()
    elif damage == "no_summary":
        summary.unlink()
    elif damage == "bad_json":
        summary.write_text("{not json")
    elif damage == "garbage_model":
        model.write_bytes(b"\x80\x04 a pickle, not safetensors" * 10)
    elif damage == "empty_model":
        model.write_bytes(b"")
    elif damage == "wrong_keys":
        save_file({"q.features.0.weight": torch.zeros(16, 3, 3, 3)}, str(model),
                  metadata={"grid_size": str(DEFAULT_SIZE)})
    elif damage == "wrong_shape":
        write_model(folder, {"q": GridCNN(12, 12, 4)})  # metadata still says DEFAULT_SIZE
    elif damage == "stray_tensor":
        tensors = {f"q.{k}": v for k, v in always(0).state_dict().items()} | {"extra.w": torch.zeros(2)}
        save_file(tensors, str(model), metadata={"grid_size": str(DEFAULT_SIZE), "networks": "q"})
    with pytest.raises(ClarsError, match=needle) as err:
        load_policy(folder)
    assert "\n" not in str(err.value) and str(folder) in str(err.value)


def test_load_policy_and_intrinsic(run, tmp_path):
    q_net, summary = load_policy(run)
    assert summary["method"] == "dqn" and (q_net.height, q_net.width) == (DEFAULT_SIZE, DEFAULT_SIZE)
    assert load_intrinsic(run) is None

    folder = copy_run(run, tmp_path / "ars")
    r_eta = GridCNN(DEFAULT_SIZE, DEFAULT_SIZE, 4, bound=True)
    write_model(folder, {"q": q_net, "r_eta": r_eta}, method="clars_dqn")
    loaded = load_intrinsic(folder)
    assert loaded.bound
    labels = torch.randint(0, 2, (3, DEFAULT_SIZE, DEFAULT_SIZE), dtype=torch.int8)
    with torch.no_grad():
        assert torch.equal(loaded(labels), r_eta(labels))
        assert loaded(labels).abs().max() < 1
