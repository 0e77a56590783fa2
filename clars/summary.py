"""The end of a run: greedy evaluation on the training map's fixed tasks and ``summary.json``."""

from __future__ import annotations

from clars.common import Stage, Timers, rewards_of, versions
from clars.evaluate import run_greedy, scores
from clars.mapfile import read_tasks, tasks_path
from clars.nets import parameter_bytes


def final_summary(method: str, cfg: dict, seed: int, q_net, stage: Stage, timers: Timers, nets: dict,
                  episodes: int, grad_steps: int, **extra) -> dict:
    """Everything a table needs from a run besides its per-episode metrics.

    ``nets`` are the networks the method keeps during training (for DQN the Q and target networks),
    counted for the paper's Table 6.
    """
    wall = timers.snapshot()  # training time only: the evaluation below is not part of it
    tasks = read_tasks(tasks_path(stage.path))[: cfg["final_eval_tasks"]]
    rollouts = run_greedy(q_net, stage.blocked, tasks[:, 0:2], tasks[:, 2:4], cfg["max_steps"], rewards_of(cfg))
    return {
        "method": method,
        "seed": seed,
        "config": cfg,
        "versions": versions(),
        "episodes": episodes,
        "gradient_steps": grad_steps,
        "wall": wall,
        "seconds_per_100_episodes": round(100 * wall["total"] / max(episodes, 1), 4),
        "parameters": {name: sum(p.numel() for p in net.parameters()) for name, net in nets.items()},
        "parameter_bytes": {name: parameter_bytes(net) for name, net in nets.items()},
        "final_eval": {"map": stage.name, **scores(rollouts, tasks[:, 4], cfg["max_steps"])},
        **extra,
    }
