"""The one protocol by which a method changes DQN's reward: `RewardTerm`, whose hooks the training
loops call at fixed points, each a no-op here. Plain DQN is a `RewardTerm` as it is; IDDQN,
Count-based DQN and EPPE-DQN override `reward` (a term stored with every step) and
`after_episode`; CLARS-DQN's ARS overrides the hooks of a learned reward (acting, storing, the
sampled batch, its own updates)."""

from __future__ import annotations

import numpy as np

from clars.training.collect import Extras


class RewardTerm:
    """What a method adds to the extrinsic reward, and when.

    * ``acting``: values computed per step while acting (`Extras`), kept in the episode.
    * ``fields``: the per-transition values the replay stores besides DQN's own.
    * ``reward(episode)``: the term added to r_ex of every stored step.
    * ``stored(episode)``: the other values an episode's transitions carry (`Episode.transitions`'s
      ``summed`` and per-step fields).
    * ``after_episode(episode, learner)``: learn from a finished episode (and adapt the learner,
      as EPPE-DQN its learning rate); returns values for the episode's log line.
    * ``logged(episode, reward)``: the per-step reward the Q-target trains on, as the log's
      ``return_total`` sums it (the stored reward, unless a term is added when a batch is sampled).
    * ``shape(batch)``: the reward a sampled batch trains on, changed in place.
    * ``after_update(...)``: after each gradient step of the Q-network.
    * ``parts()``: what a checkpoint keeps; ``nets()``: the networks the term trains (a run's
      summary counts their parameters); ``model()``: those of them a finished run's model keeps.
    """

    name = "dqn"  # the method: its summary, and the config keys its runs read (clars.algos.keys_not_read)
    fields: tuple[str, ...] = ()
    acting = Extras()

    def __init__(self, stage=None, cfg: dict | None = None):
        """A term may read the training map and the config; the plain reward needs neither."""

    def reward(self, episode) -> np.ndarray:
        return np.zeros(len(episode), np.float32)

    def stored(self, episode) -> dict:
        return {}

    def after_episode(self, episode, learner) -> dict:
        return {}

    def logged(self, episode, reward: np.ndarray) -> np.ndarray:
        return reward

    def shape(self, batch: dict):
        """The stored reward as it is."""

    def after_update(self, buffer, obstacles, q_net, clock, timers, losses: dict, out):
        """Nothing to learn."""

    def parts(self) -> dict:
        return {}

    def nets(self) -> dict:
        return {}

    def model(self) -> dict:
        return {}
