"""DQN with Hindsight Experience Replay (HER; Andrychowicz et al., 2017): a reference method, not
one of the paper's.

The task is goal-conditioned already (the goal is a channel of the state the network sees), and
HER uses that: an episode that missed its goal still shows how to reach every cell the agent did
reach. So each finished episode goes into the replay as in DQN, and again with other goals
(Algorithm 1 of Andrychowicz et al.): for each step t, ``her_k`` goals g', each the cell the agent
reached at a step t' drawn uniformly from t, ..., T−1 of the same episode (the "future" strategy;
``her_strategy: episode`` draws t' from the whole episode), and the transition
(s_t‖g', a_t, r', s_{t+1}‖g') is stored beside the real one.

* r' and the end of a relabelled transition are the environment's for g': `clars.envs.gridpath._transition`
  moves the agent from the same cell with the same action towards g' (−λ1 and the end on a
  collision, +λ2 and the end on reaching g', −λ3 otherwise). With n-step targets the window stops
  where the environment would stop it for g' (``her_reward: environment``); ``reward_only`` keeps
  the real episode's window and end, as Stable-Baselines3's HerReplayBuffer does.
* A draw of the agent's own cell at t is dropped, not drawn again: the agent never stands on its
  goal in this environment (an episode ends there, and a task's start is never its goal), and the
  label matrix would show no goal. So a step keeps k goals or fewer.
* A collision can only be an episode's last step, and the agent stays where it was, so the cell of
  a collision is not a goal for the steps before it (the move before reached it already), and
  "future" offers the collision no goal but its own cell. ``her_collisions: keep`` stores it once,
  with its real goal; ``relabel`` gives it k goals drawn from the cells the episode reached before.

Goals are drawn from the run's generator, which checkpoints keep, so a resumed run draws the same.
The relabelled transitions take the extrinsic reward alone: HER here is plain DQN's relabelling,
with no shaping term to recompute for another goal.

Everything else is DQN's (`clars.algos.dqn`): the same learner, network, replay buffer and
hyperparameters, and the same gradient steps per environment step. An environment step is stored
up to 1 + k times, so the buffer (``buffer_size``, as for every method) spans about 1/(1 + k) of
DQN's environment steps.

Config keys: ``her_strategy``, ``her_k``, ``her_reward``, ``her_collisions``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clars.algos import dqn
from clars.envs.gridpath import Rewards, _transition
from clars.training.collect import Episode
from clars.training.setup import rewards_of
from clars.training.shaping import RewardTerm


class Unshaped(RewardTerm):
    """HER trains on the extrinsic reward alone, as DQN does; the name marks the run (its summary,
    and the config keys it reads: `clars.algos.OWN_KEYS`)."""

    name = "her_dqn"


def draw_goals(episode: Episode, collided: np.ndarray, strategy: str, k: int, relabel_collisions: bool,
               rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The relabelled transitions of one episode: (steps, goals), the step t of each and its goal g'."""
    T = len(episode)
    reached = T - int(collided[-1])  # next_agent[:reached] are the cells that moves reached
    t = np.arange(T)
    low = t.copy() if strategy == "future" else np.zeros(T, np.int64)
    high = np.full(T, reached)  # t' is drawn from low ≤ t' < high
    if collided[-1]:  # relabel: the cells the episode reached before it; keep: none
        low[-1] = 0 if relabel_collisions else reached
    steps = np.repeat(t[low < high], k)
    later = rng.integers(low[steps], high[steps])
    goals = episode.next_agent[later]
    kept = np.any(goals != episode.agent[steps], axis=1)  # never a goal under the agent
    return steps[kept], goals[kept]


def relabelled(episode: Episode, steps: np.ndarray, goals: np.ndarray, blocked: np.ndarray, rewards: Rewards,
               gamma: float, n_step: int, goal_ends: bool = True) -> dict:
    """The n-step transitions of ``episode`` from ``steps``, each with its row of ``goals`` in place of
    the episode's goal, as a replay batch like `Episode.transitions`. Each step's reward and end are
    what the environment (`clars.envs.gridpath._transition`) gives for the new goal; the window stops at the
    first end (``goal_ends``) or, as the real episode's, only at its own end."""
    T, n = len(episode), len(steps)
    window = steps[:, None] + np.arange(n_step)  # (n, n_step): the steps of each transition's window
    inside = window < T
    at = np.minimum(window, T - 1)
    _, reward, ended, _, _ = _transition(blocked, episode.agent[at].reshape(-1, 2), np.repeat(goals, n_step, axis=0),
                                         episode.action[at].reshape(-1), rewards)
    reward, ended = reward.reshape(n, n_step), ended.reshape(n, n_step) & inside
    if goal_ends:
        counted = inside & (np.cumsum(ended, axis=1) - ended == 0)  # up to the first end, that step included
        done = ended.any(axis=1)
    else:
        counted = inside
        done = episode.terminated & (steps + counted.sum(axis=1) == T)
    summed = np.zeros(n, np.float64)  # summed as clars.training.learner.n_step_returns sums, to the same bits
    for j in range(n_step):
        summed += np.where(counted[:, j], gamma**j * reward[:, j], 0)
    m = counted.sum(axis=1)
    return {
        "map_id": np.full(n, episode.map_id, np.int8),
        "agent": episode.agent[steps],
        "goal": goals,
        "action": episode.action[steps].astype(np.int8),
        "reward": summed.astype(np.float32),
        "next_agent": episode.next_agent[steps + m - 1],
        "done": done,
        "discount": (gamma**m).astype(np.float32),
    }


class Hindsight:
    """HER's relabelling (the interface of `clars.algos.dqn.NoRelabelling`): up to ``her_k`` more
    transitions per step of each finished episode, each towards a cell the episode reached."""

    def __init__(self, stage, cfg: dict, rng: np.random.Generator):
        self.blocked = np.asarray(stage.blocked, bool)
        self.rewards, self.rng = rewards_of(cfg), rng
        self.strategy, self.k = cfg["her_strategy"], int(cfg["her_k"])
        self.relabel_collisions = cfg["her_collisions"] == "relabel"
        self.goal_ends = cfg["her_reward"] == "environment"
        self.gamma, self.n_step = cfg["gamma"], cfg["n_step"]

    def transitions(self, episode: Episode) -> list[dict]:
        collided = _transition(self.blocked, episode.agent, episode.goal, episode.action, self.rewards)[4]
        steps, goals = draw_goals(episode, collided, self.strategy, self.k, self.relabel_collisions, self.rng)
        if len(steps) == 0:
            return []
        return [relabelled(episode, steps, goals, self.blocked, self.rewards, self.gamma, self.n_step,
                           self.goal_ends)]


def train(cfg: dict, seed: int, out: str | Path, resume: bool = False) -> dict:
    return dqn.train(cfg, seed, out, resume, shaping=Unshaped, relabelling=Hindsight)
