"""Acting: ε-greedy steps in every copy of the batched environment with one forward pass, the
episodes they finish, their n-step transitions, and replay batches as tensors."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch

from clars.envs.gridpath import VecGridPath
from clars.training.learner import n_step_returns
from clars.training.nets import build_labels
from clars.training.setup import Stage, obstacle_stack, rewards_of
from clars.training.timing import Timers


@dataclass
class Episode:
    """One finished episode of one copy, as arrays over its T steps."""

    map_id: int
    goal: np.ndarray  # (2,)
    agent: np.ndarray  # (T, 2)
    action: np.ndarray  # (T,)
    reward: np.ndarray  # (T,) extrinsic
    next_agent: np.ndarray  # (T, 2)
    terminated: bool  # the last step ended the episode (collision or goal), not truncation
    success: bool
    extras: dict = field(default_factory=dict)  # per-step values a method computed while acting

    def __len__(self):
        return len(self.action)

    def transitions(self, reward: np.ndarray, gamma: float, n_step: int, summed: dict = (), **fields) -> dict:
        """The episode as a replay batch of n-step transitions with the given training reward.

        ``summed`` are per-step rewards that are summed over the n steps like ``reward`` (the
        intrinsic reward); ``fields`` are stored per step as they are. ``done`` marks a true end
        within the window, so a truncated episode still bootstraps; ``discount`` is γ^m."""
        reward, last, done, discount = n_step_returns(reward, self.terminated, n_step, gamma)
        n = len(self)
        batch = {
            "map_id": np.full(n, self.map_id, np.int8),
            "agent": self.agent,
            "goal": np.broadcast_to(self.goal, (n, 2)),
            "action": self.action.astype(np.int8),
            "reward": reward,
            "next_agent": self.next_agent[last],
            "done": done,
            "discount": discount,
        }
        for key, value in dict(summed).items():
            batch[key] = n_step_returns(value, self.terminated, n_step, gamma)[0]
        batch.update((key, np.asarray(value, np.float32)) for key, value in fields.items())
        return batch


def returns_to_go(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """Discounted Monte-Carlo return from each step to the episode's end (the paper's G_ex)."""
    out = np.empty(len(rewards), np.float32)
    running = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        out[t] = running
    return out


@dataclass(frozen=True)
class Extras:
    """What a method computes per step while acting, besides the action: ``compute(labels, q_values,
    actions, epsilon)`` gives a dict of one (n,) tensor per name in ``names``, from one call, so that
    values resting on the same network output need only one forward pass."""

    names: tuple[str, ...] = ()
    compute: Callable | None = None


class Collector:
    """Acts ε-greedily in all copies of a `VecGridPath` with one forward pass per step and hands
    back the episodes that finished, in copy order.

    ``extras`` (`Extras`: named values per copy, all from one call on the step's labels, Q-values,
    chosen actions and ε) are computed in the same step and kept per step in the episode
    (CLARS-DQN keeps its intrinsic reward and its spread this way). ``stages`` are the maps of the
    run; ``set_stage`` moves every copy to another one (the curriculum).
    """

    def __init__(self, stages: list[Stage], cfg: dict, rng: np.random.Generator, extras: Extras | None = None,
                 device: torch.device | str = "cpu"):
        self.stages, self.cfg, self.rng, self.device = stages, cfg, rng, device
        self.extras = extras or Extras()
        self.obstacles = obstacle_stack(stages, device)
        self.set_stage(0)

    def set_stage(self, index: int):
        """Start every copy afresh on stage ``index``: the copies' unfinished episodes belong to the old map."""
        n, horizon = self.cfg["n_envs"], self.cfg["max_steps"]
        self.stage = self.stages[index]
        self.env = VecGridPath(self.stage.blocked, n, self.rng, rewards_of(self.cfg), max_steps=horizon)
        self.env.reset()
        self.t = np.zeros(n, np.int64)
        self.traj = {
            "agent": np.zeros((n, horizon, 2), np.int16),
            "next_agent": np.zeros((n, horizon, 2), np.int16),
            "action": np.zeros((n, horizon), np.int64),
            "reward": np.zeros((n, horizon), np.float32),
            **{name: np.zeros((n, horizon), np.float32) for name in self.extras.names},
        }

    def step(self, q_net, epsilon: float, timers: Timers) -> list[Episode]:
        env, n = self.env, self.env.n
        map_ids = torch.full((n,), self.stage.map_id, dtype=torch.long, device=self.device)
        labels = build_labels(self.obstacles, map_ids, torch.from_numpy(env.agent).to(self.device),
                              torch.from_numpy(env.goal).to(self.device))
        with timers("network"), torch.inference_mode():
            q_values = q_net(labels)
            greedy = q_values.argmax(1).cpu().numpy()
        explore = self.rng.random(n) < epsilon
        actions = np.where(explore, self.rng.integers(4, size=n), greedy)
        extras = {}
        if self.extras.names:
            with timers("ars"), torch.inference_mode():
                chosen = torch.from_numpy(actions).to(self.device)
                extras = {k: v.cpu().numpy() for k, v in self.extras.compute(labels, q_values, chosen, epsilon).items()}
        step = env.step(actions)
        rows, t = np.arange(n), self.t
        self.traj["agent"][rows, t] = step.agent
        self.traj["next_agent"][rows, t] = step.next_agent
        self.traj["action"][rows, t] = actions
        self.traj["reward"][rows, t] = step.reward
        for k, v in extras.items():
            self.traj[k][rows, t] = v
        self.t += 1
        finished = []
        for i in np.flatnonzero(step.terminated | step.truncated):
            T = self.t[i]
            arrays = {k: v[i, :T].copy() for k, v in self.traj.items()}
            finished.append(Episode(
                map_id=self.stage.map_id, goal=step.goal[i].copy(), agent=arrays.pop("agent"),
                action=arrays.pop("action"), reward=arrays.pop("reward"), next_agent=arrays.pop("next_agent"),
                terminated=bool(step.terminated[i]), success=bool(step.success[i]), extras=arrays,
            ))
            self.t[i] = 0
        return finished

    def state_dict(self):
        return {"stage": self.stage.map_id, "env": self.env.state_dict(), "t": self.t.copy(),
                "traj": {k: v.copy() for k, v in self.traj.items()}}

    def load_state_dict(self, state):
        self.set_stage(int(state["stage"]))
        self.env.load_state_dict(state["env"])
        self.t[:] = state["t"]
        for k, v in state["traj"].items():
            self.traj[k][:] = v


def batch_tensors(batch: dict, obstacles: torch.Tensor) -> dict:
    """A replay batch as tensors on the obstacles' device, with the label matrices of s and s'
    rebuilt from positions."""
    tensors = {key: torch.from_numpy(value).to(obstacles.device) for key, value in batch.items()}
    out = {
        "obs": build_labels(obstacles, tensors["map_id"], tensors["agent"], tensors["goal"]),
        "next_obs": build_labels(obstacles, tensors["map_id"], tensors["next_agent"], tensors["goal"]),
        "action": tensors["action"].long(),
        "done": tensors["done"].float(),
    }
    out.update((key, tensors[key]) for key, value in batch.items() if value.dtype == np.float32)
    return out
