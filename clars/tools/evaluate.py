"""``clars evaluate``: a finished run's greedy policy on fixed tasks, scored by success rate (SR),
average path length (APL) and SPL (`clars.training.greedy`, which training's progress
evaluations use too).

`evaluate` loads a finished run folder (`load_policy`; weights only, from ``model.safetensors``),
a map of the size the run was trained on, and a task set (the map's own ``.tasks.csv``, a given
CSV, or seeded random tasks), and runs the greedy policy on every task.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch
from safetensors import safe_open

from clars.envs.gridpath import TaskSampler
from clars.envs.mapfile import MAPS_DIR, load_map, map_path, read_tasks, tasks_path
from clars.envs.oracle import shortest_path_length
from clars.errors import ClarsError
from clars.training.greedy import run_greedy, scores
from clars.training.nets import GridCNN
from clars.training.rewards import QFeatureReward
from clars.training.rundir import MODEL, SUMMARY
from clars.training.setup import rewards_of

# ---- loading a finished run ---------------------------------------------------------------------


class CheckpointError(ClarsError):
    """A run folder whose model or summary cannot be used; the message names the file."""


def _run_file(checkpoint_dir, name: str) -> Path:
    folder = Path(checkpoint_dir)
    if not folder.is_dir():
        problem = "is not a folder" if folder.exists() else "no such run folder"
        raise CheckpointError(f"{folder}: {problem} (expected a finished training run)")
    path = folder / name
    if not path.is_file():
        raise CheckpointError(f"{path}: no such file (is {folder} a finished training run?)")
    return path


# What evaluation reads from a run's config: the network's grid, the episode limit, the rewards.
_CONFIG_KEYS = ("grid_size", "max_steps", "collision_penalty", "goal_reward", "step_penalty")


def read_summary(checkpoint_dir) -> dict:
    """The run's ``summary.json``, checked for the keys evaluation needs."""
    path = _run_file(checkpoint_dir, SUMMARY)
    try:
        summary = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as err:
        raise CheckpointError(f"{path}:{err.lineno}: not valid JSON ({err.msg})") from None
    except (OSError, UnicodeDecodeError) as err:
        raise CheckpointError(f"{path}: cannot read ({err})") from None
    config = summary.get("config") if isinstance(summary, dict) else None
    missing = [k for k in _CONFIG_KEYS if not isinstance(config, dict) or k not in config]
    if missing:
        raise CheckpointError(f"{path}: config lacks {', '.join(missing)} (not a clars run summary)")
    return summary



def _read_model(checkpoint_dir) -> tuple[Path, dict, dict]:
    """``(path, tensors, metadata)`` of the run's ``model.safetensors``.

    safetensors holds tensors and a string header only, so reading a file never runs code from it.
    """
    path = _run_file(checkpoint_dir, MODEL)
    try:
        with safe_open(str(path), framework="pt", device="cpu") as f:
            metadata = f.metadata() or {}
            tensors = {key: f.get_tensor(key) for key in f.keys()}  # noqa: SIM118 - safe_open has no __iter__
    except Exception as err:  # a truncated, corrupt or foreign file is one user-facing problem
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise CheckpointError(f"{path}: not a readable safetensors model ({reason})") from None
    return path, tensors, metadata


def _grid_size(path: Path, metadata: dict) -> int:
    value = metadata.get("grid_size", "")
    if not value.isdigit() or int(value) < 1:
        raise CheckpointError(f"{path}: metadata grid_size is {value or 'missing'!r}, expected a positive integer")
    return int(value)


def _network(path: Path, tensors: dict, prefix: str, size: int, bound: bool) -> GridCNN:
    """The GridCNN stored under ``<prefix>.`` keys, with every key and shape checked first so a
    wrong file gets one clear line instead of torch's multi-line error."""
    net = GridCNN(size, size, 4, bound=bound)
    expected = net.state_dict()
    stored = {k[len(prefix) + 1:]: v for k, v in tensors.items() if k.startswith(prefix + ".")}
    missing = sorted(expected.keys() - stored.keys())
    unexpected = sorted(stored.keys() - expected.keys())
    if missing or unexpected:
        parts = [f"missing {', '.join(prefix + '.' + k for k in missing[:3])}" if missing else "",
                 f"unexpected {', '.join(prefix + '.' + k for k in unexpected[:3])}" if unexpected else ""]
        raise CheckpointError(f"{path}: wrong keys for the {prefix} network: {'; '.join(p for p in parts if p)}")
    for key, value in expected.items():
        if stored[key].shape != value.shape:
            raise CheckpointError(f"{path}: {prefix}.{key} has shape {tuple(stored[key].shape)}, a {size}x{size} "
                                  f"GridCNN needs {tuple(value.shape)}")
    net.load_state_dict(stored)
    net.eval()
    net.requires_grad_(False)
    return net


def _networks(path: Path, tensors: dict, metadata: dict) -> list[str]:
    """The networks the file says it holds; every tensor must belong to one of them."""
    names = [n for n in metadata.get("networks", "q").split(",") if n]
    if "q" not in names:
        raise CheckpointError(f"{path}: holds no Q-network (metadata networks is {metadata.get('networks')!r})")
    stray = sorted(k for k in tensors if k.split(".", 1)[0] not in names)
    if stray:
        raise CheckpointError(f"{path}: tensor {stray[0]} belongs to none of the networks {', '.join(names)}")
    return names


def load_policy(checkpoint_dir) -> tuple[GridCNN, dict]:
    """The greedy policy's Q-network of a finished run folder, and the run's summary."""
    summary = read_summary(checkpoint_dir)
    path, tensors, metadata = _read_model(checkpoint_dir)
    _networks(path, tensors, metadata)
    return _network(path, tensors, "q", _grid_size(path, metadata), bound=False), summary


def load_intrinsic(checkpoint_dir) -> torch.nn.Module | None:
    """The run's learned intrinsic reward (labels → one value per action in [-1, 1]: the r_η
    network, or the linear head on the Q-network's features of ``ars_reward: q_features``), or
    None when the run learned none (every method but ARS-DQN and CLARS-DQN with ARS on, and ARS's
    oracle)."""
    path, tensors, metadata = _read_model(checkpoint_dir)
    names = _networks(path, tensors, metadata)
    size = _grid_size(path, metadata)
    if "r_eta" in names:
        return _network(path, tensors, "r_eta", size, bound=True)
    if "r_head" in names:
        head = QFeatureReward(_network(path, tensors, "q", size, bound=False))
        stored = {k.removeprefix("r_head."): v for k, v in tensors.items() if k.startswith("r_head.")}
        if stored.keys() != head.state_dict().keys():
            raise CheckpointError(f"{path}: the r_head tensors are {', '.join(sorted(stored))}, "
                                  f"expected {', '.join(sorted(head.state_dict()))}")
        head.load_state_dict(stored)
        return head
    return None


# ---- the map and the tasks to evaluate on -------------------------------------------------------


def _shown(path) -> str:
    """A path for the result JSON: relative to the repository for its own maps, so pinned results
    do not depend on where the repository was checked out; otherwise as the user gave it."""
    path = Path(path)
    try:
        return str(path.resolve().relative_to(MAPS_DIR.parent))
    except ValueError:
        return str(path)


def load_eval_map(name_or_path, grid_size: int, model_path) -> tuple[str, np.ndarray, Path]:
    """``(name, blocked, path)`` of the map, which must have the size the network was trained on."""
    name, blocked = load_map(name_or_path)
    path = map_path(name_or_path)
    if blocked.shape != (grid_size, grid_size):
        raise ClarsError(f"{path}: map is {blocked.shape[0]}x{blocked.shape[1]}, but {model_path} was trained on "
                         f"{grid_size}x{grid_size} maps")
    return name, blocked, path


def random_tasks(blocked: np.ndarray, n: int, seed: int) -> np.ndarray:
    """``n`` uniform random tasks (as `TaskSampler` draws them in training) with their BFS lengths,
    as an (n, 5) array like a task file's."""
    starts, goals = TaskSampler(blocked).sample(np.random.default_rng(seed), n)
    optimal = [shortest_path_length(blocked, s, g) for s, g in zip(starts, goals, strict=True)]
    return np.column_stack([starts, goals, optimal]).astype(np.int64)


def select_tasks(blocked: np.ndarray, map_file: Path, tasks=None, n_tasks: int | None = None,
                 seed: int = 0) -> tuple[np.ndarray, str | None]:
    """The (N, 5) tasks to evaluate on and the task file they came from (None for random tasks):
    ``tasks`` (a CSV), else ``n_tasks`` random ones, else the map's own task file."""
    if tasks is not None and n_tasks is not None:
        raise ClarsError(f"{tasks}: give either a task file or a number of random tasks (--n-tasks), not both")
    if n_tasks is not None:
        if n_tasks < 1:
            raise ClarsError(f"{map_file}: --n-tasks is {n_tasks}, it must be at least 1")
        return random_tasks(blocked, n_tasks, seed), None
    path = Path(tasks) if tasks is not None else tasks_path(map_file)
    if tasks is None and not path.exists():
        raise ClarsError(f"{path}: no task set beside the map; pass --tasks FILE or --n-tasks N")
    return read_tasks(path, blocked), str(path)


def evaluate(checkpoint, map, tasks=None, n_tasks: int | None = None, seed: int = 0) -> dict:  # noqa: A002
    """Greedy evaluation of a finished run on a map's tasks: the JSON of ``clars evaluate``.

    ``map`` is a layout name or a MovingAI ``.map`` path; the tasks are ``tasks`` (a CSV), else
    ``n_tasks`` random tasks drawn with ``seed``, else the map's own ``.tasks.csv``. The episode
    limit and rewards are the run's own (its summary's config).
    """
    q_net, summary = load_policy(checkpoint)
    cfg = summary["config"]
    name, blocked, map_file = load_eval_map(map, q_net.height, Path(checkpoint) / MODEL)
    task_array, task_path = select_tasks(blocked, map_file, tasks, n_tasks, seed)
    max_steps = int(cfg["max_steps"])
    rollouts = run_greedy(q_net, blocked, task_array[:, 0:2], task_array[:, 2:4], max_steps, rewards_of(cfg))
    per_task = [
        {"start": [sr, sc], "goal": [gr, gc], "optimal_length": optimal, "success": success, "length": length,
         "collided": collided}
        for (sr, sc, gr, gc, optimal), success, length, collided in zip(
            task_array.tolist(), rollouts.success.tolist(), rollouts.length.tolist(), rollouts.collided.tolist(),
            strict=True)
    ]
    return {
        **scores(rollouts, task_array[:, 4], max_steps),
        "map": name,
        "map_file": _shown(map_file),
        "task_file": task_path and _shown(task_path),
        "task_seed": None if task_path else seed,
        "checkpoint": str(checkpoint),
        "method": summary.get("method"),
        "max_steps": max_steps,
        "tasks": per_task,
    }
