"""Test-wide settings and fixtures."""

import pytest
import torch

from clars.config import load_config

# One thread per process, as training uses: on a loaded 2-core machine torch's default of one
# thread per core makes the tiny test runs many times slower.
torch.set_num_threads(1)


@pytest.fixture(scope="session")
def run(tmp_path_factory):
    """A tiny finished DQN run (a few seconds): real summary.json and model.safetensors. Tests copy
    it before changing anything in it."""
    from clars.algos.dqn import train

    cfg = load_config(overrides=["total_steps=64", "n_envs=4", "learning_starts=16", "batch_size=8",
                                 "train_frequency=4", "final_eval_tasks=10", "eval_tasks=10", "checkpoint_every=32"])
    out = tmp_path_factory.mktemp("runs") / "dqn"
    train(cfg, 0, out)
    return out
