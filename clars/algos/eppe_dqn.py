"""EPPE-DQN: DQN plus several hand-designed reward components whose weights, and the Q-network's
learning rate, adapt during training; the paper's reference [2] (section 4: "dynamically adjusts
the weights of multiple reward components and the learning rate during training to address reward
entanglement").

The paper's reference list and its Table 1 are not in our text, so neither [2]'s rule nor its
"recommended" hyperparameters are known to us. What follows is our reconstruction of that one
sentence, kept as close to IDDQN's terms as possible so that the two differ only by the adaptation:

    r = r_ex + Σ_k w_k · c_k(s, a, s'),    Σ_k w_k = W (``eppe_weight``), w_k ≥ 0

with three components, each in [−1, 1] per step (so the shaping is at most W in magnitude):

* ``progress``: d(s) − d(s'), d the Manhattan distance to the goal (IDDQN's term);
* ``safety``: −crowding(s'), the fraction of blocked or off-map neighbours of the new cell
  (IDDQN's term);
* ``smoothness``: −1 when the action differs from the previous one (a turn), else 0: path quality.

The weights start equal (W/3 each). Every ``eppe_adapt_every`` episodes, over the episodes since
the last adaptation:

* each weight is multiplied by exp(``eppe_adapt_rate`` · ρ_k), ρ_k the Pearson correlation between
  the episodes' sums of component k and their extrinsic returns (0 if either does not vary), then
  all are rescaled to sum to W: components that go with a high extrinsic return gain weight;
* the learning rate becomes ``learning_rate`` · (1 − 0.9 · success rate): full steps while the
  agent fails, down to 0.1× as it succeeds, so late updates refine instead of undo.

Config keys: ``eppe_weight`` (W), ``eppe_adapt_every``, ``eppe_adapt_rate``, ``learning_rate`` (the
base rate); everything else is DQN's (``clars.algos.dqn``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clars.algos import dqn
from clars.algos.iddqn import crowding, progress
from clars.training.shaping import RewardTerm

COMPONENTS = ("progress", "safety", "smoothness")
LR_FLOOR = 0.1  # the learning rate never drops below this fraction of ``learning_rate``


def components(episode, crowded: np.ndarray) -> np.ndarray:
    """(T, 3) float32: the three unweighted components of every step, in the order of COMPONENTS."""
    safety = -crowded[episode.next_agent[:, 0], episode.next_agent[:, 1]]
    turn = np.r_[False, episode.action[1:] != episode.action[:-1]]  # the first step has nothing to turn from
    return np.stack([progress(episode), safety, -turn.astype(np.float32)], axis=1)


def correlations(sums: np.ndarray, returns: np.ndarray) -> np.ndarray:
    """Pearson correlation of each column of ``sums`` (n, K) with ``returns`` (n,); 0 where either is
    constant, since a component that does not vary tells nothing about the return."""
    x = sums - sums.mean(axis=0)
    y = returns - returns.mean()
    scale = np.sqrt((x**2).sum(axis=0) * (y**2).sum())
    return np.divide(x.T @ y, scale, out=np.zeros(sums.shape[1]), where=scale > 1e-12)


class AdaptiveComponents(RewardTerm):
    """The shaping of EPPE-DQN: weighted components, re-weighted with the learning rate every
    ``eppe_adapt_every`` episodes."""

    name = "eppe_dqn"

    def __init__(self, stage, cfg: dict):
        self.total = float(cfg["eppe_weight"])
        self.every, self.rate = int(cfg["eppe_adapt_every"]), float(cfg["eppe_adapt_rate"])
        self.base_lr = self.lr = float(cfg["learning_rate"])
        self.crowding = crowding(stage.blocked)
        self.share = np.full(len(COMPONENTS), 1 / len(COMPONENTS))  # w_k / W, kept apart from W so W = 0 works
        # The episodes since the last adaptation: component sums, extrinsic returns, successes.
        self.sums = np.zeros((self.every, len(COMPONENTS)))
        self.returns = np.zeros(self.every)
        self.success = np.zeros(self.every, bool)
        self.filled = 0

    @property
    def weights(self) -> np.ndarray:
        return self.total * self.share

    def reward(self, episode) -> np.ndarray:
        return (components(episode, self.crowding) @ self.weights).astype(np.float32)

    def after_episode(self, episode, learner) -> dict:
        """Record the episode; adapt when the window is full, and give the Q-network's optimizer
        the learning rate. Logs the weights and learning rate the next episodes use."""
        i = self.filled
        self.sums[i] = components(episode, self.crowding).sum(axis=0)
        self.returns[i], self.success[i] = episode.reward.sum(), episode.success
        self.filled += 1
        if self.filled == self.every:
            self.adapt()
        learner.set_learning_rate(self.lr)
        record = {f"eppe_w_{name}": round(float(w), 6) for name, w in zip(COMPONENTS, self.weights, strict=True)}
        return record | {"eppe_lr": round(self.lr, 9)}

    def adapt(self):
        """Shift weight toward the components that correlate with the return; set the learning rate."""
        share = self.share * np.exp(self.rate * correlations(self.sums, self.returns))
        self.share = share / share.sum()
        self.lr = self.base_lr * (1 - (1 - LR_FLOOR) * float(self.success.mean()))
        self.filled = 0

    def parts(self) -> dict:
        return {"shaping": self}  # the weights, the window so far and the learning rate

    def state_dict(self) -> dict:
        return {"share": self.share.copy(), "sums": self.sums.copy(), "returns": self.returns.copy(),
                "success": self.success.copy(), "filled": self.filled, "lr": self.lr}

    def load_state_dict(self, state: dict):
        self.share = np.array(state["share"], np.float64)
        self.sums[:], self.returns[:], self.success[:] = state["sums"], state["returns"], state["success"]
        self.filled, self.lr = int(state["filled"]), float(state["lr"])
        # The optimizer's own checkpoint restores its learning rate; ours is only for the log.


def train(cfg: dict, seed: int, out: str | Path, resume: bool = False) -> dict:
    return dqn.train(cfg, seed, out, resume, shaping=AdaptiveComponents)
