"""The one CNN of the paper's section 3.4, used for the Q-network, the intrinsic reward and the critic.

The input is the label matrix (EMPTY/OBSTACLE/AGENT/GOAL codes); the network turns it into one
0/1 channel per non-empty code itself, so every caller hands it the paper's state as is.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from clars.envs.gridpath import AGENT, CHANNEL_CODES, GOAL


class GridCNN(nn.Module):
    """conv3×3(3→16) → conv3×3 stride 2 (16→32) → FC 256 → ``n_out``.

    The stride halves the map before the fully connected layer, which holds most of the weights:
    a 16×16 map gives 2048 features instead of 8192 (four times fewer weights and FLOPs there),
    while the first convolution still sees every cell at full resolution.
    ``bound=True`` squashes the outputs into (-1, 1) with tanh (the bounded intrinsic reward).
    """

    def __init__(self, height: int, width: int, n_out: int, hidden: int = 256, bound: bool = False):
        super().__init__()
        self.height, self.width, self.bound = height, width, bound
        self.register_buffer("codes", torch.tensor(CHANNEL_CODES, dtype=torch.int8).view(1, -1, 1, 1), persistent=False)
        self.features = nn.Sequential(
            nn.Conv2d(len(CHANNEL_CODES), 16, 3, padding=1),
            nn.ReLU(),
            nn.Conv2d(16, 32, 3, stride=2, padding=1),
            nn.ReLU(),
            nn.Flatten(),
        )
        n_features = 32 * ((height + 1) // 2) * ((width + 1) // 2)
        self.head = nn.Sequential(nn.Linear(n_features, hidden), nn.ReLU(), nn.Linear(hidden, n_out))

    def hidden(self, labels: torch.Tensor) -> torch.Tensor:
        """``labels``: (B, H, W) integer label matrices → (B, hidden), the last layer's input."""
        x = (labels.unsqueeze(1) == self.codes).float()
        return self.head[:-1](self.features(x))

    def forward(self, labels: torch.Tensor) -> torch.Tensor:
        """``labels``: (B, H, W) integer label matrices → (B, n_out)."""
        out = self.head[-1](self.hidden(labels))
        return torch.tanh(out) if self.bound else out


def build_labels(obstacles: torch.Tensor, map_id: torch.Tensor, agent: torch.Tensor, goal: torch.Tensor):
    """Label matrices for a batch of compact states, in one vectorized operation.

    ``obstacles``: (M, H, W) int8 obstacle grids of the M maps a run uses (the curriculum's stages);
    ``map_id``: (B,) index into them; ``agent``, ``goal``: (B, 2) cells. Returns (B, H, W) int8.
    """
    labels = obstacles[map_id.long()]  # advanced indexing copies: the obstacle grids stay untouched
    rows = torch.arange(len(map_id))
    labels[rows, goal[:, 0].long(), goal[:, 1].long()] = GOAL
    labels[rows, agent[:, 0].long(), agent[:, 1].long()] = AGENT
    return labels


def labels_on_map(blocked: np.ndarray, agent: np.ndarray, goal: np.ndarray) -> torch.Tensor:
    """Label matrices (B, H, W) for states on one map, from NumPy: ``blocked`` (H, W), ``agent``
    (B, 2) cells and ``goal`` (B, 2) or one (2,) cell for all."""
    agent = torch.tensor(np.asarray(agent))  # copies: the caller's arrays may be read-only views
    goal = torch.tensor(np.asarray(goal)).expand(agent.shape)
    return build_labels(torch.tensor(np.asarray(blocked, np.int8)[None]), torch.zeros(len(agent), dtype=torch.long),
                        agent, goal)


def parameter_bytes(module: nn.Module) -> int:
    """Bytes held by a module's parameters (the paper's Table 6 measure)."""
    return sum(p.numel() * p.element_size() for p in module.parameters())
