"""Tests of clars.tools.record: the content of a rollout recording (read back with rerun's RrdReader, never
compared by hash: rerun files differ byte-wise between runs), and ``clars record`` / ``clars replay``."""

import shutil
from collections import defaultdict

import numpy as np
import pytest
import torch
from rerun.chunk import RrdReader
from safetensors.torch import save_file

import clars.tools.record
from clars.envs.gridpath import ACTION_NAMES, label_matrix
from clars.envs.layouts import DEFAULT_SIZE
from clars.envs.mapfile import MAPS_DIR, load_map, read_tasks, write_map
from clars.tools.cli import main
from clars.tools.evaluate import load_policy
from clars.tools.record import RecordingError, record
from clars.training.nets import GridCNN

WORLD = ("world/map", "world/start", "world/goal", "world/agent", "world/path", "world/action")


@pytest.fixture(scope="module")
def ars_run(run, tmp_path_factory):
    """The same run with an intrinsic-reward network added, as an ARS run's model file holds it."""
    folder = tmp_path_factory.mktemp("runs") / "ars"
    shutil.copytree(run, folder)
    q_net, _ = load_policy(run)
    torch.manual_seed(0)
    nets = {"q": q_net, "r_eta": GridCNN(DEFAULT_SIZE, DEFAULT_SIZE, 4, bound=True)}
    tensors = {f"{name}.{k}": v.contiguous() for name, net in nets.items() for k, v in net.state_dict().items()}
    save_file(tensors, str(folder / "model.safetensors"),
              metadata={"method": "clars_dqn", "grid_size": str(DEFAULT_SIZE), "networks": "q,r_eta"})
    return folder, nets


def read_back(path):
    """Per entity path (without the leading '/'): static flag, sorted `step` times, and rows."""
    entities = defaultdict(lambda: {"static": False, "steps": [], "rows": defaultdict(list)})
    for chunk in RrdReader(path).store().stream():
        entry = entities[chunk.entity_path.lstrip("/")]
        batch = chunk.to_record_batch()
        if chunk.is_static:
            entry["static"] = True
        elif "step" in batch.schema.names:
            entry["steps"] += batch.column("step").to_pylist()
        for name in batch.schema.names:
            if ":" in name:
                entry["rows"][name] += batch.column(name).to_pylist()
    for entry in entities.values():
        entry["steps"].sort()
    return entities


def state_values(net, blocked, start, goal):
    labels = torch.from_numpy(label_matrix(blocked, np.array(start), np.array(goal)))[None]
    with torch.no_grad():
        return net(labels)[0].numpy()


def test_recording_content(run, tmp_path):
    out = tmp_path / "rollouts" / "dqn.rrd"
    episodes = record(run, "fishbone", 2, 0, out)
    assert [tuple(ep["start"] + ep["goal"]) for ep in episodes] == \
        [tuple(t[:4]) for t in read_tasks(MAPS_DIR / "fishbone.tasks.csv")[:2].tolist()]
    assert sorted(p.name for p in out.parent.iterdir()) == ["dqn.rrd"]  # no temporary file left
    reader = RrdReader(out)
    assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    entities = read_back(out)
    q_net, _ = load_policy(run)
    _, blocked = load_map("fishbone")
    for k, ep in enumerate(episodes):
        root, T = f"episode_{k}", ep["length"]
        for name in ("world/map", "world/start", "world/goal"):
            assert entities[f"{root}/{name}"]["static"], name
        # the agent and its path: the start state, then one state per move
        for name in ("world/agent", "world/path"):
            assert entities[f"{root}/{name}"]["steps"] == list(range(T + 1)), name
        path = entities[f"{root}/world/path"]["rows"]["LineStrips2D:strips"]
        assert [len(strips[0]) for strips in path] == list(range(1, T + 2))
        agent = entities[f"{root}/world/agent"]["rows"]["Points2D:positions"]
        assert agent[0] == [[ep["start"][1] + 0.5, ep["start"][0] + 0.5]]  # x = col, y = row
        # one value per move: the action, its reward and Q(s_t, a) of every action
        for name in ("world/action", "reward", *(f"q/{a}" for a in ACTION_NAMES)):
            assert entities[f"{root}/{name}"]["steps"] == list(range(T)), name
        q0 = [entities[f"{root}/q/{a}"]["rows"]["Scalars:scalars"][0][0] for a in ACTION_NAMES]
        np.testing.assert_allclose(q0, state_values(q_net, blocked, ep["start"], ep["goal"]), rtol=1e-5, atol=1e-6)
        assert entities[f"{root}/log"]["steps"] == list(range(T + 1))
    assert not any("/r_in" in name for name in entities)  # plain DQN has no intrinsic reward


def test_ars_recording_has_intrinsic_rewards(ars_run, tmp_path):
    folder, nets = ars_run
    out = tmp_path / "ars.rrd"
    [ep] = record(folder, "fishbone", 1, 0, out)
    entities = read_back(out)
    for a in ACTION_NAMES:
        assert entities[f"episode_0/r_in/{a}"]["steps"] == list(range(ep["length"]))
    _, blocked = load_map("fishbone")
    r0 = [entities[f"episode_0/r_in/{a}"]["rows"]["Scalars:scalars"][0][0] for a in ACTION_NAMES]
    np.testing.assert_allclose(r0, state_values(nets["r_eta"], blocked, ep["start"], ep["goal"]), rtol=1e-5,
                               atol=1e-6)


def test_map_without_tasks_uses_seeded_random_tasks(run, tmp_path):
    blocked = np.zeros((DEFAULT_SIZE, DEFAULT_SIZE), bool)
    blocked[10, 2:18] = True
    write_map(tmp_path / "hall.map", blocked)
    a = record(run, tmp_path / "hall.map", 2, 5, tmp_path / "a.rrd")
    b = record(run, tmp_path / "hall.map", 2, 5, tmp_path / "b.rrd")
    assert a == b and len(a) == 2


def test_cli_record_and_errors(run, tmp_path, capsys):
    out = tmp_path / "x.rrd"
    main(["record", "--checkpoint", str(run), "--map", "blank", "--episodes", "1", "--out", str(out)])
    assert out.exists() and "clars replay" in capsys.readouterr().out
    for argv, needle in [(["--out", str(tmp_path / "x.txt")], "must end in .rrd"),
                         (["--out", str(tmp_path / "y.rrd"), "--episodes", "0"], "--episodes: 0 is not from 1 to")]:
        with pytest.raises(SystemExit) as exit_info:
            main(["record", "--checkpoint", str(run), "--map", "blank", *argv])
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and err.count("\n") == 1 and needle in err, err
    assert not (tmp_path / "y.rrd").exists()
    with pytest.raises(RecordingError, match="--episodes is 0, it must be at least 1"):  # the function's own check
        record(run, "blank", 0, 0, tmp_path / "y.rrd")


def test_replay(run, tmp_path, capsys, monkeypatch):
    good = tmp_path / "good.rrd"
    record(run, "blank", 1, 0, good)
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(good.read_bytes()[:200])
    for path, needle in [(bad, "not a readable rerun recording"), (tmp_path / "none.rrd", "no such recording")]:
        with pytest.raises(SystemExit) as exit_info:
            main(["replay", str(path)])
        err = capsys.readouterr().err
        assert exit_info.value.code == 2 and err.count("\n") == 1 and needle in err, err

    calls = []
    monkeypatch.setattr(clars.tools.record.subprocess, "call", lambda cmd: calls.append(cmd) or 0)
    monkeypatch.setattr(clars.tools.record, "has_display", lambda: False)
    main(["replay", str(good)])
    assert "rerun --web-viewer" in capsys.readouterr().out and not calls  # headless: says how, spawns nothing
    monkeypatch.setattr(clars.tools.record, "has_display", lambda: True)
    main(["replay", str(good)])
    assert len(calls) == 1 and calls[0][-1] == str(good) and "rerun" in " ".join(calls[0])
