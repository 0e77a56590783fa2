"""IDDQN: DQN plus a hand-designed heuristic reward, the paper's reference [13] (section 4).

The paper describes [13] only as "a heuristic-driven reward term that ensures alignment between the
reward function and the model's optimization objectives", and its introduction says such terms
use "distances to the goal or obstacles" and reward "moving toward the target or avoiding
obstacles". Its reference list is not in our text, so the rule below is our reconstruction of
that description, not [13]'s exact formula:

    r_h(s, s') = 0.5 · (d(s) − d(s')) − 0.5 · crowding(s'),    r = r_ex + w · r_h

* d is the Manhattan distance from the agent's cell to the goal: a hand-made heuristic that does
  not know the walls. Along an aisle that leads away from the goal it pays for the wrong moves,
  which is why a larger w misleads the agent in dense layouts (the paper's Figure 3 finds IDDQN
  degraded at w = 0.3 and 0.5).
* crowding(s') is the fraction of the four neighbours of the agent's new cell that are obstacles
  or off the map: the closer to a rack, the larger the penalty.
* r_h lies in [−1, 0.5], so the per-step shaping is at most w in magnitude, like ARS's w · r_in.
  A collision leaves the agent in place, so its step gets no progress term.

Config keys: ``iddqn_weight`` (w); everything else is DQN's (``clars.algos.dqn``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clars.algos import dqn
from clars.training.shaping import RewardTerm


def manhattan(cells: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """|Δrow| + |Δcol| from each cell of ``cells`` (T, 2) to ``goal`` (2,)."""
    return np.abs(cells.astype(np.int32) - goal.astype(np.int32)).sum(axis=1)


def crowding(blocked: np.ndarray) -> np.ndarray:
    """(H, W) float32: the fraction of each cell's four neighbours that are obstacles or off the map."""
    walled = np.pad(np.asarray(blocked, bool), 1, constant_values=True)  # the map's edge counts as a wall
    neighbours = walled[:-2, 1:-1], walled[2:, 1:-1], walled[1:-1, :-2], walled[1:-1, 2:]  # up, down, left, right
    return (np.sum(neighbours, axis=0) / 4).astype(np.float32)


def progress(episode) -> np.ndarray:
    """d(s) − d(s') per step: +1 a step closer to the goal, −1 a step away, 0 for a collision."""
    return (manhattan(episode.agent, episode.goal) - manhattan(episode.next_agent, episode.goal)).astype(np.float32)


class Heuristic(RewardTerm):
    """The shaping of IDDQN: ``iddqn_weight`` × r_h on every stored transition (a fixed rule:
    nothing to adapt or checkpoint; the shaping used is in each log line, return_total − return_ex)."""

    name = "iddqn"

    def __init__(self, stage, cfg: dict):
        self.weight = float(cfg["iddqn_weight"])
        self.crowding = crowding(stage.blocked)

    def reward(self, episode) -> np.ndarray:
        near = self.crowding[episode.next_agent[:, 0], episode.next_agent[:, 1]]
        r_h = 0.5 * progress(episode) - 0.5 * near
        return (self.weight * r_h).astype(np.float32)


def train(cfg: dict, seed: int, out: str | Path, resume: bool = False) -> dict:
    return dqn.train(cfg, seed, out, resume, shaping=Heuristic)
