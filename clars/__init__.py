"""CLARS: reproduction of "Path Planning in Sparse Reward Environments: A DQN Approach with
Adaptive Reward Shaping and Curriculum Learning" (Algorithms 2026, 19(1), 89)."""

import gymnasium

__version__ = "0.1.0"

# Registered here, not in clars.envs.gridpath, so `import clars` is enough for gymnasium.make.
if "clars/GridPath-v0" not in gymnasium.registry:
    gymnasium.register(id="clars/GridPath-v0", entry_point="clars.envs.gridpath:GridPathEnv")
