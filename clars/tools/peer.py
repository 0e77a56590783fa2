"""Stable-Baselines3 DQN set up as our peer, for ``clars bench --peer`` (`clars.tools.bench.run_peer`).

SB3 trains our network: `GridCNNExtractor` is our GridCNN's layers as SB3's features extractor, and
with ``net_arch=[]`` SB3's Q head is GridCNN's last layer. It sees the `OneHotPlanes` observation of
``gymnasium.make("clars/GridPath-v0")``, takes the settings it shares with ours (`sb3_settings`),
and is evaluated greedily on fixed tasks through the same env (`EnvRollouts`), its evaluations
kept off its clock (`GreedyEvaluations`), as our loop keeps its own off its timers.

Needs the ``bench`` extra (``pip install 'clars[bench]'``: stable-baselines3).
"""

from __future__ import annotations

import time

import gymnasium
import numpy as np
import torch
from stable_baselines3 import DQN
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.vec_env import DummyVecEnv
from torch import nn

from clars.envs.gridpath import CHANNEL_CODES, OneHotPlanes
from clars.errors import ClarsError
from clars.training.nets import GridCNN
from clars.training.setup import training_device

# What still differs between the two, because SB3 has no option for it.
DIFFERENCES = (
    "loss: SB3 minimises the Huber loss of the TD error, ours its square (loss (15))",
    "exploration: SB3 draws one ε-coin per step for all copies together, ours one per copy",
    "warm-up: SB3 acts uniformly at random before learning_starts, ours ε-greedily from the start",
    "target copy: SB3 counts target_update_interval in environment steps, rounded down to whole steps "
    "of all copies; ours counts target_update_steps in gradient steps",
)


class GridCNNExtractor(BaseFeaturesExtractor):
    """Our GridCNN up to its hidden layer, on `OneHotPlanes` observations. With ``net_arch=[]``
    SB3's Q head is one Linear(hidden → 4), GridCNN's last layer: SB3's Q-network is our network,
    with the same layers, initialisation and parameter count."""

    def __init__(self, observation_space, height: int, width: int):
        net = GridCNN(height, width, 4)
        super().__init__(observation_space, features_dim=net.head[-1].in_features)
        self.planes_shape = (len(CHANNEL_CODES), height, width)
        self.layers = nn.Sequential(*net.features, *net.head[:-1])

    def forward(self, planes: torch.Tensor) -> torch.Tensor:
        return self.layers(planes.view(-1, *self.planes_shape))


def make_env(cfg: dict, map_name: str) -> gymnasium.Env:
    """``clars/GridPath-v0`` on ``map_name`` with the config's rewards and horizon, as SB3 sees it."""
    return OneHotPlanes(gymnasium.make("clars/GridPath-v0", map=map_name, max_steps=cfg["max_steps"],
                                       collision_penalty=cfg["collision_penalty"], goal_reward=cfg["goal_reward"],
                                       step_penalty=cfg["step_penalty"]))


def sb3_settings(cfg: dict) -> dict:
    """SB3 DQN's arguments for the settings it shares with ours, its schedules in environment steps.

    SB3 steps all ``n_envs`` copies at once and trains after every ``train_freq`` such steps, so one
    gradient step per ``train_frequency`` environment steps needs one of the two to divide the other."""
    n_envs, every = cfg["n_envs"], cfg["train_frequency"]
    if n_envs % every == 0:
        train_freq, gradient_steps = 1, n_envs // every
    elif every % n_envs == 0:
        train_freq, gradient_steps = every // n_envs, 1
    else:
        raise ClarsError(f"peer check: n_envs ({n_envs}) and train_frequency ({every}) must divide one another")
    if cfg["double_dqn"]:
        raise ClarsError("peer check: SB3's DQN has no Double DQN target; run it with double_dqn=false")
    return {
        "learning_rate": cfg["learning_rate"], "buffer_size": cfg["buffer_size"],
        "learning_starts": cfg["learning_starts"], "batch_size": cfg["batch_size"], "gamma": cfg["gamma"],
        "tau": 1.0,  # hard target copies, as ours
        "train_freq": (train_freq, "step"), "gradient_steps": gradient_steps, "n_steps": cfg["n_step"],
        "target_update_interval": cfg["target_update_steps"] * cfg["train_frequency"],
        "exploration_fraction": cfg["exploration_fraction"], "exploration_initial_eps": cfg["epsilon_start"],
        "exploration_final_eps": cfg["epsilon_end"], "max_grad_norm": cfg["max_grad_norm"],
    }


def sb3_model(cfg: dict, seed: int, map_name: str) -> DQN:
    """SB3's DQN on ``n_envs`` copies of the map, with our network and our settings."""
    envs = DummyVecEnv([lambda: make_env(cfg, map_name)] * cfg["n_envs"])
    policy = {"features_extractor_class": GridCNNExtractor, "net_arch": [],
              "features_extractor_kwargs": {"height": cfg["grid_size"], "width": cfg["grid_size"]}}
    model = DQN("MlpPolicy", envs, policy_kwargs=policy, seed=seed, device=str(training_device(cfg)), verbose=0,
                **sb3_settings(cfg))
    # SB3's default logger makes an empty SB3-<time> folder in the temp dir on every learn(), even at verbose 0.
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def greedy(model: DQN):
    """SB3's greedy policy as a function of a batch of observations."""
    return lambda planes: model.predict(planes, deterministic=True)[0]


class EnvRollouts:
    """Greedy episodes on fixed tasks through the gymnasium env: one env per task, all stepped
    together so that the policy acts on one batch per step."""

    def __init__(self, cfg: dict, map_name: str, tasks: np.ndarray):
        self.tasks = tasks
        self.envs = [make_env(cfg, map_name) for _ in tasks]

    def run(self, act) -> tuple[np.ndarray, np.ndarray]:
        """Per task: success, and steps taken. ``act`` maps observations (k, 3·L·W) to k actions."""
        obs = np.stack([env.reset(options={"start": task[0:2], "goal": task[2:4]})[0]
                        for env, task in zip(self.envs, self.tasks, strict=True)])
        n = len(self.tasks)
        active, success, length = np.ones(n, bool), np.zeros(n, bool), np.zeros(n, np.int64)
        while active.any():
            live = np.flatnonzero(active)
            for i, action in zip(live, act(obs[live]), strict=True):
                obs[i], _, terminated, truncated, info = self.envs[i].step(int(action))
                length[i] += 1
                if terminated or truncated:
                    active[i], success[i] = False, info["success"]
        return success, length


class GreedyEvaluations(BaseCallback):
    """SB3's training clock, with the greedy success rate on ``rollouts`` every ``every``
    environment steps (at the first step of all copies past each multiple, as ours at the first
    episode end past it); the evaluations' time is taken off the clock."""

    def __init__(self, rollouts: EnvRollouts, every: int):
        super().__init__()
        self.rollouts, self.every = rollouts, every
        self.evaluations: list[dict] = []  # {"env_steps", "greedy_success_rate", "seconds"}, as ours' metrics
        self.started = self.excluded = self.seconds = 0.0

    def _on_training_start(self):
        self.started = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps // self.every > len(self.evaluations):
            t0 = time.perf_counter()
            success, _ = self.rollouts.run(greedy(self.model))
            self.evaluations.append({"env_steps": int(self.num_timesteps), "greedy_success_rate": float(success.mean()),
                                     "seconds": round(t0 - self.started - self.excluded, 4)})
            self.excluded += time.perf_counter() - t0
        return True

    def _on_training_end(self):
        self.seconds = time.perf_counter() - self.started - self.excluded


def train_sb3(cfg: dict, seed: int, map_name: str, eval_tasks: np.ndarray, final_tasks: np.ndarray) -> dict:
    """One SB3 run of ``total_steps`` environment steps: its clock, evaluations and final greedy SR."""
    model = sb3_model(cfg, seed, map_name)
    clock = GreedyEvaluations(EnvRollouts(cfg, map_name, eval_tasks), cfg["eval_every"])
    model.learn(total_timesteps=cfg["total_steps"], callback=clock)
    success, _ = EnvRollouts(cfg, map_name, final_tasks).run(greedy(model))
    return {"env_steps": int(model.num_timesteps), "gradient_steps": int(model._n_updates),
            "seconds": round(clock.seconds, 4), "final_success_rate": float(success.mean()),
            "evaluations": clock.evaluations, "parameters": sum(p.numel() for p in model.q_net.parameters())}
