"""The three-stage curriculum of section 3.3 (Algorithm 1, lines 6-12).

Training starts on the first stage's map; every ``eval_every`` environment steps the greedy policy is
evaluated on ``curriculum_eval_tasks`` random tasks of the current map, and a success rate of at least
``threshold`` moves training on to the next map. The last stage is kept to the end.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from clars.envs.gridpath import TaskSampler
from clars.training.greedy import run_greedy
from clars.training.setup import Stage, rewards_of


class Curriculum:
    def __init__(self, stages: list[Stage], eval_every: int, threshold: float,
                 evaluate: Callable[[Stage], float]):
        self.stages, self.eval_every, self.threshold = stages, eval_every, threshold
        self.evaluate = evaluate
        self.index = 0
        self.changes: list[dict] = []  # {"episode", "stage", "map", "success_rate"} per advance

    @property
    def stage(self) -> Stage:
        return self.stages[self.index]

    def after_episode(self, clock) -> dict:
        """Evaluate when due (every ``eval_every`` environment steps, at the first episode end past
        each multiple) and advance when the threshold is met; returns the success rate measured for
        the log ({} when no evaluation was due). ``self.stage`` is the map to train on next."""
        if self.index == len(self.stages) - 1 or not clock.passed("curriculum", self.eval_every):
            return {}
        success_rate = self.evaluate(self.stage)
        if success_rate >= self.threshold:
            self.index += 1
            self.changes.append({"episode": clock.episode, "env_steps": clock.env_steps, "stage": self.index + 1,
                                 "map": self.stage.name, "success_rate": success_rate})
        return {"curriculum_success_rate": success_rate}

    def state_dict(self) -> dict:
        return {"index": self.index, "changes": list(self.changes)}

    def load_state_dict(self, state: dict):
        self.index, self.changes = int(state["index"]), list(state["changes"])


def greedy_success_rate(q_net, cfg: dict, rng: np.random.Generator):
    """The evaluator of Algorithm 1, line 7: greedy success rate on ``curriculum_eval_tasks`` random tasks."""

    def evaluate(stage: Stage) -> float:
        starts, goals = TaskSampler(stage.blocked).sample(rng, cfg["curriculum_eval_tasks"])
        rollouts = run_greedy(q_net, stage.blocked, starts, goals, cfg["max_steps"], rewards_of(cfg))
        return float(rollouts.success.mean())

    return evaluate
