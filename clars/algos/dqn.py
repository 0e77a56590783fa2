"""DQN (Mnih et al., 2015) for grid path planning: the paper's baseline, and the file every other
method changes.

The agent acts ε-greedily in ``n_envs`` copies of the training map (``train_map``, fishbone, as
for every baseline in section 4); each finished episode goes into a uniform replay buffer as n-step
transitions; from ``learning_starts`` environment steps on, the Q-network takes one gradient step
of loss (15), ``(R + γ^n max_a' Q(s', a'; θ⁻) − Q(s, a; θ))²``, every ``train_frequency``
environment steps, with the target network θ⁻ copied from θ every ``target_update_steps``
gradient steps (`clars.training.learner`).

The reward-shaping baselines (IDDQN, Count-based DQN, EPPE-DQN) are this loop with a ``shaping``,
a `clars.training.shaping.RewardTerm` (the protocol every method's reward term follows, ARS's
too) that adds their term to the reward of each stored transition; DQN with hindsight experience
replay (``her_dqn``) is this loop with a ``relabelling`` object that stores more transitions made
from each finished episode.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from clars.algos import keys_not_read
from clars.training.collect import Collector, batch_tensors
from clars.training.learner import Clock, QLearner
from clars.training.replay import ReplayBuffer
from clars.training.rundir import Latest, RunDir, check_finite, episode_record
from clars.training.setup import load_train_map, seeded, training_device
from clars.training.shaping import RewardTerm
from clars.training.summary import final_summary, progress_eval
from clars.training.timing import Timers


class NoRelabelling:
    """Plain DQN stores each finished episode's own transitions and nothing more. The interface of
    a relabelling (`clars.algos.her_dqn`): ``transitions(episode)`` gives the replay batches to store
    besides the episode's own, drawing any randomness from the run's generator (which checkpoints
    keep)."""

    def __init__(self, stage, cfg: dict, rng: np.random.Generator):
        """A relabelling sees the training map, the config and the run's generator; plain DQN needs none."""

    def transitions(self, episode) -> list[dict]:
        return []


def train(cfg: dict, seed: int, out: str | Path, resume: bool = False, shaping: type = None,
          relabelling: type = None) -> dict:
    rng = seeded(seed)
    stages = [load_train_map(cfg)]
    shaping = (shaping or RewardTerm)(stages[0], cfg)
    relabelling = (relabelling or NoRelabelling)(stages[0], cfg, rng)
    device = training_device(cfg)

    learner = QLearner(cfg, device)
    buffer = ReplayBuffer(cfg["buffer_size"], rng.spawn(1)[0], ("discount", *shaping.fields))
    collector = Collector(stages, cfg, rng, shaping.acting, device)
    clock, timers, losses = Clock(cfg), Timers(), Latest(loss_q=None)
    run = RunDir(out, resume, keys_not_read(shaping.name))
    parts = {**learner.parts(), **shaping.parts(), "buffer": buffer, "collector": collector,
             "clock": clock, "timers": timers, "losses": losses}
    run.restore(parts, rng, cfg)
    run.start_progress(cfg["total_steps"], clock.env_steps, shaping.name)

    while not clock.done:
        finished = collector.step(learner.q_net, clock.epsilon, timers)
        clock.env_steps += cfg["n_envs"]
        run.progress.update(cfg["n_envs"])
        for ep in finished:
            reward = ep.reward + shaping.reward(ep)
            buffer.add(ep.transitions(reward, cfg["gamma"], cfg["n_step"], **shaping.stored(ep)))
            for more in relabelling.transitions(ep):
                buffer.add(more)
            clock.episode += 1
            extra = shaping.after_episode(ep, learner) | progress_eval(learner.q_net, stages[0], cfg, clock, timers)
            run.log(episode_record(clock, stages[0], ep, shaping.logged(ep, reward), losses, timers, **extra))

        for _ in range(clock.updates_due if len(buffer) else 0):
            batch = batch_tensors(buffer.sample(cfg["batch_size"])[1], collector.obstacles)
            shaping.shape(batch)
            with timers("network"):
                loss, _ = learner.update(batch)
                clock.grad_steps += 1
                if clock.grad_steps % cfg["target_update_steps"] == 0:
                    learner.copy_target()
            losses["loss_q"] = check_finite(loss.item(), "loss_q", clock.episode, run.out)
            shaping.after_update(buffer, collector.obstacles, learner.q_net, clock, timers, losses, run.out)

        if clock.passed("checkpoint", cfg["checkpoint_every"]) and not clock.done:
            run.save_checkpoint(parts, rng, cfg)

    summary = final_summary(shaping.name, cfg, seed, learner.q_net, stages[0], timers,
                            nets={"q": learner.q_net, "target": learner.target_net, **shaping.nets()}, clock=clock)
    run.finish({"q": learner.q_net, **shaping.model()}, summary)
    return summary
