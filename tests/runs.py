"""Helpers shared by the tests: a run's metrics without its wall times, a run killed right after
its first checkpoint, and the ARS setting the synthetic results are designed for."""

import json

import pytest

from clars.io import metrics_lines
from clars.training.rundir import RunDir

# The setting the synthetic results of test_claims and test_workflow were designed for, the paper's:
# r_η a network of its own (their r_eta bytes, Table 6's memory claims judged), shaping from the first
# step, no reference method. Tests of the other settings ask for them.
PAPER_ARS = {"ars_reward": "network", "ars_after_exploration": False, "ars_learning_rate": 1e-5,
             "reference_methods": []}


def metrics_without_wall(run):
    return [{k: v for k, v in json.loads(line).items() if k != "wall"} for line in metrics_lines(run)]


class Interrupt(Exception):
    pass


def killed_after_first_checkpoint(train, cfg, out, monkeypatch, seed: int = 0):
    """Run ``train`` until it has written its first checkpoint, then stop it as a kill would."""
    original = RunDir.save_checkpoint

    def save_then_die(self, parts, rng, cfg):
        original(self, parts, rng, cfg)
        raise Interrupt

    with monkeypatch.context() as patch:
        patch.setattr("clars.training.rundir.RunDir.save_checkpoint", save_then_die)
        with pytest.raises(Interrupt):
            train(cfg, seed, out)
