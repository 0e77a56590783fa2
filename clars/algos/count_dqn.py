"""Count-based DQN: DQN plus an exploration bonus that shrinks with a state's visit count, the
paper's reference [10] (section 4: "Less frequently visited (i.e., more novel) states yield higher
rewards").

The paper's reference list is not in our text. We use the classic count bonus β / √N(s) of
MBIE-EB (Strehl & Littman, 2008), the form that count-based deep RL (Bellemare et al., 2016;
Tang et al., 2017) approximates with pseudo-counts or hashes. Our states are few enough to count
exactly, so no approximation is needed:

    r = r_ex + β / √N(s')

* The state is the paper's label matrix; on the fixed training map it is determined by
  (agent cell, goal cell), so N is an exact (H·W) × (H·W) table of visit counts.
* Every state an episode passes through is a visit, its start included; N(s') counts the visit the
  step makes, so the bonus is at most β and the first visit earns exactly β. A collision leaves the
  agent in place and counts as one more visit of that state.
* The shaping sees each finished episode once, before it is stored, and counts its visits in step
  order, so the bonus of a step is what an online counter would have paid.

Config keys: ``count_beta`` (β); everything else is DQN's (``clars.algos.dqn``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clars.algos import dqn
from clars.training.shaping import RewardTerm


def running_occurrence(keys: np.ndarray) -> np.ndarray:
    """For each position t, how many of keys[0..t] equal keys[t] (1 for a first occurrence).

    Vectorized: a stable sort groups equal keys in their original order, so the rank of a position
    within its group is its occurrence number."""
    order = np.argsort(keys, kind="stable")
    ranked = keys[order]
    starts = np.flatnonzero(np.r_[True, ranked[1:] != ranked[:-1]])  # first position of each group
    group_start = np.repeat(starts, np.diff(np.r_[starts, len(keys)]))
    out = np.empty(len(keys), np.int64)
    out[order] = np.arange(len(keys)) - group_start + 1
    return out


class CountBonus(RewardTerm):
    """The shaping of Count-based DQN: β / √N(s') from an exact table of (agent, goal) visit counts."""

    name = "count_dqn"

    def __init__(self, stage, cfg: dict):
        self.beta = float(cfg["count_beta"])
        self.width = stage.blocked.shape[1]
        cells = stage.blocked.size
        self.counts = np.zeros((cells, cells), np.int32)  # [agent cell, goal cell]; 16×16 maps: 256 kB

    def reward(self, episode) -> np.ndarray:
        w = self.width
        path = np.concatenate([episode.agent[:1], episode.next_agent]).astype(np.int64)  # s_0, s_1, ..., s_T
        agent = path[:, 0] * w + path[:, 1]
        goal = int(episode.goal[0]) * w + int(episode.goal[1])  # fixed over the episode
        visits = self.counts[agent, goal] + running_occurrence(agent)  # N after each visit, in step order
        np.add.at(self.counts, (agent, goal), 1)
        return (self.beta / np.sqrt(visits[1:])).astype(np.float32)  # the bonus of step t is for s_{t+1}

    def after_episode(self, episode, learner) -> dict:
        return {"count_states_seen": int(np.count_nonzero(self.counts))}

    def parts(self) -> dict:
        return {"shaping": self}  # the visit counts

    def state_dict(self) -> dict:
        return {"counts": self.counts.copy()}

    def load_state_dict(self, state: dict):
        self.counts[:] = state["counts"]


def train(cfg: dict, seed: int, out: str | Path, resume: bool = False) -> dict:
    return dqn.train(cfg, seed, out, resume, shaping=CountBonus)
