"""The greedy policy on fixed tasks, every task at once, and its scores: success rate (SR),
average path length (APL; a failed task counts as the maximum episode length, as the paper's
section 4 does) and SPL (success weighted by the BFS-optimal length over the path length,
Anderson et al., 2018). Training's progress evaluations and `clars evaluate` both use it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from clars.envs.gridpath import Rewards, VecGridPath
from clars.training.nets import build_labels


@dataclass
class Rollouts:
    """Greedy episodes on a task set: per task success and length, and optionally every step."""

    success: np.ndarray  # (n,) bool
    length: np.ndarray  # (n,) steps taken (until goal, collision or max_steps)
    collided: np.ndarray  # (n,) bool
    paths: list | None = None  # per task: (length + 1, 2) cells visited, start included
    q_values: list | None = None  # per task: (length, 4) Q(s, ·) at each step


def run_greedy(q_net, blocked, starts, goals, max_steps: int, rewards: Rewards = Rewards(),  # noqa: B008 - immutable
               keep_steps: bool = False) -> Rollouts:
    """Run the greedy policy of ``q_net`` on every (start, goal) task at once."""
    starts, goals = np.asarray(starts, np.int16), np.asarray(goals, np.int16)
    n = len(starts)
    env = VecGridPath(blocked, n, rng=None, rewards=rewards, max_steps=max_steps, auto_reset=False)
    env.set_tasks(starts, goals)
    device = next(q_net.parameters()).device
    obstacles = torch.from_numpy(np.asarray(blocked, np.int8)[None]).to(device)
    success, collided = np.zeros(n, bool), np.zeros(n, bool)
    length = np.zeros(n, np.int64)
    paths = [[s.copy()] for s in starts] if keep_steps else None
    q_values = [[] for _ in range(n)] if keep_steps else None
    q = np.zeros((n, 4), np.float32)
    for _ in range(max_steps):
        active = env.active.copy()
        if not active.any():
            break
        live = np.flatnonzero(active)  # finished tasks wait; only the others need the network
        agent, goal = torch.from_numpy(env.agent[live]).to(device), torch.from_numpy(env.goal[live]).to(device)
        labels = build_labels(obstacles, torch.zeros(len(live), dtype=torch.long, device=device), agent, goal)
        with torch.inference_mode():
            q[live] = q_net(labels).cpu().numpy()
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
