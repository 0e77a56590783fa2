"""What a run is set up from: one seed for every generator (and their states as checkpoints keep
them), the rewards, the maps it trains on (the curriculum's stages) and the device."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from clars.envs.gridpath import Rewards
from clars.envs.layouts import N_TASKS
from clars.envs.mapfile import load_map, map_path, read_tasks, tasks_path
from clars.errors import ClarsError


def seeded(seed: int) -> np.random.Generator:
    """One seed for everything: torch's generator (network initialisation) and numpy's (all the rest)."""
    torch.manual_seed(seed)
    return np.random.default_rng(seed)


def rng_state(rng: np.random.Generator) -> str:
    """A generator's state as JSON text, the one form a checkpoint keeps one in (the run's, a
    replay buffer's): ``torch.load(weights_only=True)`` reads strings. PCG64, numpy's default, has
    a state of plain integers; a generator whose state holds arrays (MT19937) cannot be kept."""
    try:
        return json.dumps(rng.bit_generator.state)
    except TypeError:
        raise TypeError(f"rng: a {rng.bit_generator.state['bit_generator']} state cannot be written as JSON "
                        "(use numpy's default, PCG64)") from None


def set_rng_state(rng: np.random.Generator, text: str) -> None:
    """Put a `rng_state` back into ``rng``, which must be of the same kind."""
    state = json.loads(text)
    kind = rng.bit_generator.state["bit_generator"]
    if state.get("bit_generator") != kind:
        raise ValueError(f"rng_state: saved from a {state.get('bit_generator')} generator, this one is {kind}")
    rng.bit_generator.state = state


def rewards_of(cfg: dict) -> Rewards:
    return Rewards(cfg["collision_penalty"], cfg["goal_reward"], cfg["step_penalty"])


@dataclass
class Stage:
    """A training map: its name, obstacle grid and index among the run's maps (the replay's map_id)."""

    map_id: int
    name: str
    blocked: np.ndarray
    path: Path  # the .map file; its fixed tasks are <stem>.tasks.csv beside it


def load_stages(names, grid_size: int) -> list[Stage]:
    stages = []
    for i, name in enumerate(names):
        label, blocked = load_map(name)
        path = map_path(name)
        if blocked.shape != (grid_size, grid_size):
            raise ClarsError(f"{path}: map is {blocked.shape[0]}x{blocked.shape[1]}, config grid_size is {grid_size}")
        stages.append(Stage(i, label, blocked, path))
    return stages


def load_train_map(cfg: dict) -> Stage:
    """The map a run is judged on, with its fixed task set checked now rather than at the first
    evaluation: a map without one would otherwise fail only after the whole run had trained."""
    [stage] = load_stages([cfg["train_map"]], cfg["grid_size"])
    tasks = tasks_path(stage.path)
    if not tasks.exists():
        raise ClarsError(f"{tasks}: no such file: the training map's fixed evaluation tasks; "
                         f"draw a set with `clars check-map {stage.path} --write-tasks {N_TASKS}`")
    read_tasks(tasks, stage.blocked)
    return stage


def obstacle_stack(stages: list[Stage], device: torch.device | str = "cpu") -> torch.Tensor:
    """(M, H, W) int8 obstacle grids, indexed by a transition's map_id to rebuild its state."""
    return torch.from_numpy(np.stack([s.blocked for s in stages]).astype(np.int8)).to(device)


def training_device(cfg: dict) -> torch.device:
    """The config's ``device``: ``cpu``, ``cuda`` or ``auto`` (cuda when there is one)."""
    if cfg["device"] == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if cfg["device"] == "cuda" and not torch.cuda.is_available():
        raise ClarsError("device: cuda was asked for, but torch sees no CUDA device")
    return torch.device(cfg["device"])
