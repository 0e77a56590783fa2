"""The task: the gymnasium grid world (`gridpath`), its eight warehouse layouts (`layouts`),
MovingAI map files (`mapfile`) and the BFS oracle (`oracle`). Imports nothing of training."""

from clars.envs.gridpath import GridPathEnv, OneHotPlanes, Rewards, TaskSampler, VecGridPath

__all__ = ["GridPathEnv", "OneHotPlanes", "Rewards", "TaskSampler", "VecGridPath"]
