"""DQN (Mnih et al., 2015) for grid path planning: the paper's baseline, and the file every other
method changes.

Algorithm 1 of the paper without its ARS and curriculum lines: the agent acts ε-greedily, each
finished episode is stored in a uniform replay buffer, and every N_π episodes
(``update_every_episodes``) the Q-network takes N_Q (``gradient_steps``) gradient steps on loss
(15), ``(r + γ max_a' Q(s', a'; θ⁻) − Q(s, a; θ))²``, with a target network θ⁻ copied from θ every
``target_update_steps`` steps. Training is on one map (``train_map``, fishbone), as for every
baseline in section 4.

The reward-shaping baselines (IDDQN, Count-based DQN, EPPE-DQN) are this loop with a ``shaping``
object that adds their term to the reward of each stored transition.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from clars.common import (
    Collector,
    RunDir,
    Timers,
    batch_tensors,
    check_finite,
    episode_record,
    linear_epsilon,
    load_stages,
    obstacle_stack,
    seeded,
    to_numpy,
    training_device,
)
from clars.nets import GridCNN
from clars.replay import ReplayBuffer
from clars.summary import final_summary


def td_loss(q_net, target_net, batch: dict, gamma: float, weights=None):
    """Loss (15); ``weights`` are prioritized replay's importance weights. Returns (loss, TD errors)."""
    q = q_net(batch["obs"]).gather(1, batch["action"][:, None]).squeeze(1)
    with torch.no_grad():
        next_q = target_net(batch["next_obs"]).max(1).values
        target = batch["reward"] + gamma * (1.0 - batch["done"]) * next_q
    td = target - q
    squared = td.pow(2) if weights is None else weights * td.pow(2)
    return squared.mean(), td.detach()


def adam(parameters, lr: float) -> torch.optim.Adam:
    """The optimizer of every network here. The fused kernel updates all parameters in one pass:
    a quarter of the per-tensor loop's time, and the same result up to rounding."""
    return torch.optim.Adam(parameters, lr=lr, fused=True)


def gradient_step(optimizer, loss, max_grad_norm: float):
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    for group in optimizer.param_groups:
        torch.nn.utils.clip_grad_norm_(group["params"], max_grad_norm)
    optimizer.step()


class NoShaping:
    """Plain DQN trains on the extrinsic reward alone."""

    name = "dqn"

    def __init__(self, stage, cfg: dict):
        """Shapings see the training map and the config; plain DQN needs neither."""

    def reward(self, episode) -> np.ndarray:
        return np.zeros(len(episode), np.float32)

    def after_episode(self, episode, optimizer) -> dict:
        return {}

    def state_dict(self) -> dict:
        return {}

    def load_state_dict(self, state: dict):
        """Nothing to restore: plain DQN has no shaping state."""


def train(cfg: dict, seed: int, out: str | Path, resume: bool = False, shaping: type = None) -> dict:
    rng = seeded(seed)
    [stage] = load_stages([cfg["train_map"]], cfg["grid_size"])
    shaping = (shaping or NoShaping)(stage, cfg)
    device = training_device(cfg)
    obstacles = obstacle_stack([stage], device)

    q_net = GridCNN(cfg["grid_size"], cfg["grid_size"], 4).to(device)
    target_net = GridCNN(cfg["grid_size"], cfg["grid_size"], 4).to(device)
    target_net.load_state_dict(q_net.state_dict())
    optimizer = adam(q_net.parameters(), cfg["learning_rate"])
    buffer = ReplayBuffer(cfg["buffer_size"], rng)
    collector = Collector(stage, cfg, rng, device=device)
    timers = Timers()
    run = RunDir(out, resume)
    episode = grad_steps = 0
    loss_q = None
    if run.resume:
        with run.restoring():
            state = run.load_checkpoint(cfg)
            q_net.load_state_dict(state["q"])
            target_net.load_state_dict(state["target"])
            optimizer.load_state_dict(state["optimizer"])
            buffer.load_state_dict(to_numpy(state["buffer"]))
            collector.load_state_dict(to_numpy(state["collector"]))
            shaping.load_state_dict(to_numpy(state["shaping"]))
            timers.load_state_dict(state["timers"])
            rng.bit_generator.state = state["rng"]
            episode, grad_steps, loss_q = state["episode"], state["grad_steps"], state["loss_q"]
    run.start_progress(cfg["episodes"], episode, shaping.name)

    while episode < cfg["episodes"]:
        epsilon = linear_epsilon(cfg, episode)
        checkpoint_due = False
        for ep in collector.step(q_net, epsilon, timers):
            if episode == cfg["episodes"]:
                break  # copies that finish in the same step as the last counted episode are dropped
            reward = ep.reward + shaping.reward(ep)
            buffer.add(ep.transitions(reward))
            episode += 1

            if episode % cfg["update_every_episodes"] == 0 and len(buffer) >= cfg["learning_starts"]:
                for _ in range(cfg["gradient_steps"]):
                    _, sample = buffer.sample(cfg["batch_size"])
                    batch = batch_tensors(sample, obstacles)
                    with timers("network"):
                        loss, _ = td_loss(q_net, target_net, batch, cfg["gamma"])
                        gradient_step(optimizer, loss, cfg["max_grad_norm"])
                        grad_steps += 1
                        if grad_steps % cfg["target_update_steps"] == 0:
                            target_net.load_state_dict(q_net.state_dict())
                loss_q = check_finite(loss.item(), "loss_q", episode, run.out)

            extra = shaping.after_episode(ep, optimizer)
            run.log(episode_record(episode, stage, ep, reward, epsilon, {"loss_q": loss_q}, timers, **extra))
            run.progress.update()
            checkpoint_due |= episode % cfg["checkpoint_every"] == 0

        if checkpoint_due and episode < cfg["episodes"]:
            run.save_checkpoint({
                "q": q_net.state_dict(), "target": target_net.state_dict(), "optimizer": optimizer.state_dict(),
                "buffer": buffer.state_dict(), "collector": collector.state_dict(),
                "shaping": shaping.state_dict(), "timers": timers.state_dict(),
                "episode": episode, "grad_steps": grad_steps, "loss_q": loss_q,
            }, rng, cfg)

    summary = final_summary(shaping.name, cfg, seed, q_net, stage, timers,
                            nets={"q": q_net, "target": target_net}, episodes=episode, grad_steps=grad_steps)
    run.finish({"q": q_net}, summary)
    return summary
