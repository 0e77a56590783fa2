"""Greedy evaluation on fixed tasks: success rate (SR), average path length (APL) and SPL.

APL counts a failed task as the maximum episode length, as the paper's section 4 does. SPL is
success weighted by the BFS-optimal length over the agent's path length (Anderson et al., 2018).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from clars.env import Rewards, VecGridPath
from clars.nets import build_labels


@dataclass
class Rollouts:
    """Greedy episodes on a task set: per task success and length, and optionally every step."""

    success: np.ndarray  # (n,) bool
    length: np.ndarray  # (n,) steps taken (until goal, collision or max_steps)
    collided: np.ndarray  # (n,) bool
    paths: list | None = None  # per task: (length + 1, 2) cells visited, start included
    q_values: list | None = None  # per task: (length, 4) Q(s, ·) at each step


def run_greedy(q_net, blocked, starts, goals, max_steps: int, rewards: Rewards = Rewards(),
               keep_steps: bool = False) -> Rollouts:
    """Run the greedy policy of ``q_net`` on every (start, goal) task at once."""
    starts, goals = np.asarray(starts, np.int16), np.asarray(goals, np.int16)
    n = len(starts)
    env = VecGridPath(blocked, n, rng=None, rewards=rewards, max_steps=max_steps, auto_reset=False)
    env.set_tasks(starts, goals)
    obstacles = torch.from_numpy(np.asarray(blocked, np.int8)[None])
    zeros = torch.zeros(n, dtype=torch.long)
    success, collided = np.zeros(n, bool), np.zeros(n, bool)
    length = np.zeros(n, np.int64)
    paths = [[s.copy()] for s in starts] if keep_steps else None
    q_values = [[] for _ in range(n)] if keep_steps else None
    for _ in range(max_steps):
        active = env.active.copy()
        if not active.any():
            break
        labels = build_labels(obstacles, zeros, torch.from_numpy(env.agent), torch.from_numpy(env.goal))
        with torch.inference_mode():
            q = q_net(labels).numpy()
        step = env.step(q.argmax(1))
        length += active
        success |= active & step.success
        collided |= active & step.terminated & ~step.success
        if keep_steps:
            for i in np.flatnonzero(active):
                paths[i].append(step.next_agent[i].copy())
                q_values[i].append(q[i].copy())
    if keep_steps:
        paths = [np.array(p) for p in paths]
        q_values = [np.array(q).reshape(-1, 4) for q in q_values]
    return Rollouts(success, length, collided, paths, q_values)


def scores(rollouts: Rollouts, optimal_length, max_steps: int) -> dict:
    """SR, APL (failures count as ``max_steps``) and SPL of a set of greedy rollouts."""
    success = rollouts.success
    path = np.where(success, rollouts.length, max_steps)
    optimal = np.asarray(optimal_length, np.float64)
    spl = np.where(success, optimal / np.maximum(optimal, rollouts.length), 0.0)
    return {
        "success_rate": float(success.mean()),
        "average_path_length": float(path.mean()),
        "spl": float(spl.mean()),
        "n_tasks": int(len(success)),
    }
