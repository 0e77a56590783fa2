"""The intrinsic rewards ARS can shape with (config key ``ars_reward``), each a module mapping a
batch of label matrices to one value per action, r(s, ·) in [-1, 1]:

* ``network``: the paper's r_η, the shared CNN, tanh-bounded, its output layer starting at zero.
* ``q_features``: a linear head without bias on the Q-network's penultimate features, detached
  and centred by their running mean, then tanh. Centred features without a bias cannot express
  one value per action shared by every state, the collapse that r_η's CNN shows (learning.md).
* ``oracle``: not learned, the maximiser of equation (13) under exact advantages: +1 at Q's greedy
  action, -1 elsewhere (the best case of any r_η, a probe of what (13) can buy on this task).

Training code (clars.algos.clars_dqn) and the tools that read a finished run (clars.tools.evaluate, record,
the figures) build them from here, so a run's reward is the same function in both.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from clars.training.nets import GridCNN

KINDS = ("network", "q_features", "oracle")
STORED_AS = {"network": "r_eta", "q_features": "r_head"}  # name in model.safetensors; the oracle has no weights


class IntrinsicReward:
    """What ARS asks of every r besides r(s, ·): ``track`` sees each batch that (13) trains on,
    before its step; a no-op unless r keeps statistics of the states it is shown."""

    def track(self, labels: torch.Tensor) -> None:
        """Nothing to keep (the default); QFeatureReward moves its feature mean."""


class CNNReward(IntrinsicReward, GridCNN):
    """r_η: the shared CNN, tanh-bounded, its output layer starting at zero (no shaping at first)
    unless ``zero_output`` is off (PyTorch's default initialisation, as ExploRS's reward network)."""

    def __init__(self, size: int, zero_output: bool = True):
        super().__init__(size, size, 4, bound=True)
        if zero_output:
            torch.nn.init.zeros_(self.head[-1].weight)
            torch.nn.init.zeros_(self.head[-1].bias)


def cnn_reward(size: int, zero_output: bool = True) -> GridCNN:
    return CNNReward(size, zero_output=zero_output)


class QFeatureReward(IntrinsicReward, nn.Module):
    """r(s, ·) = tanh(W (φ(s) − μ)), φ the Q-network's penultimate features (no gradient to Q),
    μ their running mean over the batches (13) is trained on, W starting at zero."""

    def __init__(self, q_net: GridCNN, momentum: float = 0.01):
        super().__init__()
        self._q = (q_net,)  # a reference, not a submodule: Q's weights are not η's, nor saved with them
        hidden = q_net.head[0].out_features
        self.head = nn.Linear(hidden, 4, bias=False)
        torch.nn.init.zeros_(self.head.weight)
        self.register_buffer("mean", torch.zeros(hidden))
        self.momentum = momentum

    def features(self, labels: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return self._q[0].hidden(labels)

    def forward(self, labels: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.head(self.features(labels) - self.mean))

    def track(self, labels: torch.Tensor):
        """Move μ towards this batch's mean feature (before (13)'s step on the same batch)."""
        self.mean.lerp_(self.features(labels).mean(0), self.momentum)


class OracleReward(IntrinsicReward, nn.Module):
    """(13)'s maximiser: with exact advantages its ascent direction is positive only at Q's greedy action."""

    def __init__(self, q_net: GridCNN):
        super().__init__()
        self._q = (q_net,)  # a reference: nothing of the oracle's own is learned or saved

    def forward(self, labels: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            return 2.0 * F.one_hot(self._q[0](labels).argmax(1), 4).float() - 1.0


def intrinsic_reward(kind: str, size: int, q_net: GridCNN, zero_output: bool = True) -> nn.Module:
    """The config's ars_reward; ``zero_output`` (ars_reward_init: zero) starts r_η's output layer at zero."""
    if kind == "network":
        return cnn_reward(size, zero_output)
    if kind == "q_features":
        return QFeatureReward(q_net)
    return OracleReward(q_net)


def spread(r_values: torch.Tensor) -> torch.Tensor:
    """Per state, the standard deviation of r(s, ·) over the actions: 0 for a reward that prefers
    no action there, whatever its level (a shift of all of a state's actions changes nothing)."""
    return r_values.std(1, correction=0)
