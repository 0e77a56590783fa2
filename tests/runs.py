"""Helpers for the tests that train: a run's metrics without its wall times, and a run killed
right after its first checkpoint."""

import json

import pytest

from clars.io import metrics_lines
from clars.training.rundir import RunDir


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
