"""The end of a run: greedy evaluation on the training map's fixed tasks and ``summary.json``."""

from __future__ import annotations

from clars.envs.mapfile import read_tasks, tasks_path
from clars.training.greedy import run_greedy, scores
from clars.training.nets import parameter_bytes
from clars.training.setup import Stage, rewards_of
from clars.training.timing import Timers, versions


def greedy_on_fixed_tasks(q_net, stage: Stage, cfg: dict, n_tasks: int):
    """The greedy policy on the first ``n_tasks`` of the map's fixed task set: (tasks, rollouts)."""
    tasks = read_tasks(tasks_path(stage.path))[:n_tasks]
    return tasks, run_greedy(q_net, stage.blocked, tasks[:, 0:2], tasks[:, 2:4], cfg["max_steps"], rewards_of(cfg))


def progress_eval(q_net, stage: Stage, cfg: dict, clock, timers: Timers) -> dict:
    """Every ``eval_every`` environment steps (at the first episode end past each multiple), the
    greedy success rate on the training map's first ``eval_tasks`` fixed tasks, for the learning
    curves; not counted as training time."""
    if not clock.passed("eval", cfg["eval_every"]):
        return {}
    with timers.excluded():
        _, rollouts = greedy_on_fixed_tasks(q_net, stage, cfg, cfg["eval_tasks"])
    return {"greedy_success_rate": round(float(rollouts.success.mean()), 6)}


def final_summary(method: str, cfg: dict, seed: int, q_net, stage: Stage, timers: Timers, nets: dict,
                  clock, **extra) -> dict:
    """Everything a table needs from a run besides its per-episode metrics.

    ``nets`` are the networks the method keeps during training (for DQN the Q and target networks),
    counted for the paper's Table 6.
    """
    wall = timers.snapshot()  # training time only: the evaluation below is not part of it
    tasks, rollouts = greedy_on_fixed_tasks(q_net, stage, cfg, cfg["final_eval_tasks"])
    return {
        "method": method,
        "seed": seed,
        "config": cfg,
        "versions": versions(),
        "episodes": clock.episode,
        "env_steps": clock.env_steps,
        "gradient_steps": clock.grad_steps,
        "wall": wall,
        "seconds_per_100_episodes": round(100 * wall["total"] / max(clock.episode, 1), 4),
        "parameters": {name: sum(p.numel() for p in net.parameters()) for name, net in nets.items()},
        "parameter_bytes": {name: parameter_bytes(net) for name, net in nets.items()},
        "final_eval": {"map": stage.name, **scores(rollouts, tasks[:, 4], cfg["max_steps"])},
        **extra,
    }
