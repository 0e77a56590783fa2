"""CLARS-DQN (the paper's Algorithm 1): DQN + adaptive reward shaping (ARS) + prioritized replay
(PER) + a curriculum (CL). Each part can be switched off for the paper's ablations, and is built
before the loop as a real part or a neutral one, so the loop below has no branches:

* ``ars=False`` (``--no-ars``): no intrinsic reward; the Q-target uses r_ex alone.
* ``per=False`` (``--no-per``): uniform replay instead of prioritized replay.
* ``cl=False`` (``--no-cl``): train on ``train_map`` (fishbone) from the start, like the baselines.
  This is the ARS-DQN of the paper's weight-sensitivity study (section 4.1).

ARS (sections 3.1-3.2), following ExploRS (Devidze, Kamalaruban & Singla, NeurIPS 2022):

* An intrinsic-reward network r_η(s, ·) (the shared CNN, tanh-bounded, one value per action) is
  evaluated while acting; the replay stores (s, a, r_in, r_ex, s', G_ex), with G_ex the Monte-Carlo
  extrinsic return-to-go of the stored episode. Every episode's log line carries r_spread, the
  standard deviation of r_η(s, ·) over the actions averaged over the episode's states, and
  w_r_spread, w times it: how much ARS can re-rank actions, to read against λ3.
* The Q-network learns from r_ex + w·r_in (equation (3)) with loss (15), PER-weighted, on the same
  n-step targets as every method (`clars.training.learner`).
* Every ``ars_update_every`` Q gradient steps, one step with Q and V fixed ascends the
  meta-gradient of equation (13),
  E[π_τ(a|s) · (G_ex(s, a) − V(s)) · ∇_η (r_η(s, a) − Σ_b π_τ(b|s) r_η(s, b))],
  with π_τ = softmax(Q(s, ·)/τ) and τ = max(ε, ``tau_min``) (section 3.1: "we set τ = ε"), then
  the critic V(s) takes one step of smooth L1 towards G_ex (equation (16)). Both sample the
  ``ars_window`` most recent transitions: (13) is an expectation under the current policy and V
  must be that policy's value, as in ExploRS's on-policy updates; old policies' returns in a large
  buffer would bias the advantage G_ex − V.

A named deviation (``ours``), because without it ARS turns into a survival bonus: (13) only moves
the intrinsic rewards of a state relative to each other, and since exploratory actions (mostly
collisions) have a negative advantage, it keeps raising r_η at the greedy action until tanh
saturates; at w·r_η ≈ +0.1 per step, wandering to the time limit beats the goal. The reward stored
is therefore r_in(s, a) = r_η(s, a) − Σ_b π_ε(b|s) r_η(s, b), centred under the ε-greedy behaviour
policy π_ε that chose a: its mean over the actions taken is zero in every state, so ARS can
re-rank actions but cannot pay the agent for living, and along the greedy path it is at most
w·1.5ε (0.0075 at w = 0.1, ε = 0.05, below λ3 = 0.01).

What (13) learns here (results/benchmarks/learning.md, item 10): its objective is linear in r_η,
and r_η's output layer starts at zero on features that barely differ between states, so it first
learns one value per action, the same in every state, and Adam's steps (which do not shrink with the
gradient) drive those to tanh's bounds, where the gradient to the rest of the network vanishes. At
α_η = 1e-4 that happened within 100000 steps on two of three seeds (and on one of two at w = 0),
and at w = 0.1 the ±0.2 it then adds to the other actions' rewards (several times Q's action
gaps) held those two seeds' greedy success on blank at 0.85 and 0.52. The
default α_η is therefore small enough that r_η stays far from its bounds over a run; it then also
stays small, so ARS changes little: a state-dependent r_η is what (13) is meant to give, and did
not here. Starting r_η's output layer at PyTorch's default initialisation (ExploRS's start) does not
change that: at α_η = 1e-4 two of three seeds collapsed to one value per action the same way, only
sooner (learning.md, item 13).

Options the learning study measured (learning.md, items 15 and 16; each a config key, ``ours``):

* ``ars_reward``: what r is (`clars.training.rewards`): ``network`` (the paper's r_η, the default),
  ``q_features`` (a linear head without bias on the Q-network's detached penultimate features,
  centred by their running mean: it cannot express one value per action shared by all states),
  or ``oracle`` ((13)'s maximiser, +1 at Q's greedy action and −1 elsewhere, nothing learned: the
  best case any r_η could reach, to measure what (13) can buy here at all).
* ``ars_after_exploration``: the shaping and (13)'s steps start only once ε first reaches its
  floor (ExploRS switches its learned reward on late); the critic V learns from the start, so
  (13)'s first advantages come from a fitted V.
* ``curriculum_restart_exploration``: on each new curriculum map ε starts its schedule over.

What they showed on blank (3 seeds, item 15): the oracle learns no faster than PER alone (at a
larger weight slower), so nothing (13) can learn speeds up this task; ``q_features`` with the late
start learns a reward of the state (its best move a shortest-path move in 82-86% of states) and
learns as PER alone does. It is the decisive run's r (with ``ars_after_exploration`` and α_η =
1e-4); the default stays ``network`` until the pinned runs are retrained. Restarting ε at a stage
change did not help (item 16).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from clars.algos import CLARS_PARTS, curriculum_mismatch, keys_not_read
from clars.errors import ClarsError
from clars.training.collect import Collector, Extras, batch_tensors, returns_to_go
from clars.training.curriculum import Curriculum, greedy_success_rate
from clars.training.learner import Clock, QLearner, adam, gradient_step
from clars.training.nets import GridCNN
from clars.training.replay import PrioritizedReplayBuffer, UniformReplay
from clars.training.rewards import STORED_AS, intrinsic_reward, spread
from clars.training.rundir import Latest, RunDir, check_finite, episode_record
from clars.training.setup import load_stages, load_train_map, seeded, training_device
from clars.training.shaping import RewardTerm
from clars.training.summary import final_summary, progress_eval
from clars.training.timing import Timers


@dataclass(frozen=True)
class Switches:
    ars: bool = True
    per: bool = True
    cl: bool = True

    @property
    def off(self) -> tuple[str, ...]:
        return tuple(part for part in CLARS_PARTS if not getattr(self, part))

    @property
    def name(self) -> str:
        return "clars_dqn" + "".join(f"_no_{part}" for part in self.off)


def meta_gradient_loss(r_eta, q_net, value: torch.Tensor, batch: dict, tau: float):
    """The negative of equation (13)'s objective: minimising it ascends the meta-gradient in η.

    ``value`` is the critic's V(s) on the batch; it enters detached, so Q and V stay fixed."""
    with torch.no_grad():
        policy = F.softmax(q_net(batch["obs"]) / tau, dim=1)  # π_τ(·|s)
    advantage = batch["g_ex"] - value.detach()  # G_ex(s, a) − V(s)
    r_in = r_eta(batch["obs"])  # r_η(s, ·)
    action = batch["action"][:, None]
    centred = r_in.gather(1, action).squeeze(1) - (policy * r_in).sum(1)  # r_η(s,a) − E_π[r_η(s,b)]
    return -(policy.gather(1, action).squeeze(1) * advantage * centred).mean()


def critic_loss(value: torch.Tensor, batch: dict):
    """Equation (16): smooth L1 between V(s) and the extrinsic return-to-go."""
    return F.smooth_l1_loss(value, batch["g_ex"])


def behaviour_centred(r_values: torch.Tensor, q_values: torch.Tensor, actions: torch.Tensor, epsilon: float):
    """r_η(s, a) − Σ_b π_ε(b|s) r_η(s, b), with π_ε the ε-greedy policy of ``q_values``."""
    n_actions = r_values.shape[1]
    policy = F.one_hot(q_values.argmax(1), n_actions) * (1.0 - epsilon) + epsilon / n_actions
    taken = r_values.gather(1, actions[:, None]).squeeze(1)
    return taken - (policy * r_values).sum(1)


class ARS(RewardTerm):
    """Adaptive reward shaping: the intrinsic reward r (``ars_reward``: clars.training.rewards), its critic
    V, their optimizers and updates, through the hooks every reward term has (`RewardTerm`): r_in
    is computed while acting and stored beside r_ex, added when a batch is sampled (equation (3)),
    and η and V learn after the Q-network's steps. With ``ars_after_exploration`` the shaping and
    (13)'s steps wait until ε first reaches its floor (ExploRS switches its learned reward on late);
    V learns from the start."""

    fields = ("r_in", "g_ex")  # stored per transition

    def __init__(self, cfg: dict, device, q_net, clock: Clock):
        size = cfg["grid_size"]
        self.cfg, self.weight, self.clock = cfg, cfg["ars_weight"], clock
        self.learned = cfg["ars_reward"] != "oracle"
        zero_output = cfg["ars_reward_init"] == "zero"
        self.r_eta = intrinsic_reward(cfg["ars_reward"], size, q_net, zero_output).to(device)
        if self.learned:
            self.critic = GridCNN(size, size, 1).to(device)
            self.eta_optimizer = adam(self.r_eta.parameters(), cfg["ars_learning_rate"])
            self.critic_optimizer = adam(self.critic.parameters(), cfg["critic_learning_rate"])
        self.starts_at = cfg["exploration_fraction"] * cfg["total_steps"] if cfg["ars_after_exploration"] else 0
        self.acting = Extras(("r_in", "r_spread"), self._while_acting)

    @property
    def on(self) -> bool:
        return self.clock.env_steps >= self.starts_at

    def _while_acting(self, labels, q_values, actions, epsilon) -> dict:
        """The stored r_in (zero before ARS is on) and r's spread over the actions, from one forward of r."""
        r_values = self.r_eta(labels)
        r_in = behaviour_centred(r_values, q_values, actions, epsilon)
        return {"r_in": r_in if self.on else torch.zeros_like(r_in), "r_spread": spread(r_values)}

    def stored(self, ep) -> dict:
        """What an episode adds to its transitions: r_in, summed over n steps like r_ex, and G_ex."""
        return {"summed": {"r_in": ep.extras["r_in"]}, "g_ex": returns_to_go(ep.reward, self.cfg["gamma"])}

    def logged(self, ep, reward) -> np.ndarray:
        """r_ex + w·r_in per step: what the Q-target trains on (the stored reward is r_ex)."""
        return ep.reward + self.weight * ep.extras["r_in"]

    def shape(self, batch: dict):
        """Equation (3): the Q-target's reward is r_ex + w·r_in."""
        batch["reward"] = batch["reward"] + self.weight * batch["r_in"]

    def after_update(self, buffer, obstacles, q_net, clock: Clock, timers: Timers, losses: dict, out: Path):
        """One step of (13) on η, then one of (16) on V, on recent transitions (the oracle learns nothing)."""
        if not self.learned or clock.grad_steps % self.cfg["ars_update_every"] != 0:
            return
        batch = batch_tensors(buffer.sample_recent(self.cfg["batch_size"], self.cfg["ars_window"])[1], obstacles)
        tau = max(clock.epsilon, self.cfg["tau_min"])
        with timers("ars"):
            value = self.critic(batch["obs"]).squeeze(1)  # one forward serves (13) and (16)
            if self.on:
                self.r_eta.track(batch["obs"])  # q_features moves its feature mean; the others keep nothing
                loss_eta = meta_gradient_loss(self.r_eta, q_net, value, batch, tau)
                gradient_step(self.eta_optimizer, loss_eta, self.cfg["max_grad_norm"])
                losses["loss_eta"] = check_finite(loss_eta.item(), "loss_eta", clock.episode, out)
            loss_v = critic_loss(value, batch)
            gradient_step(self.critic_optimizer, loss_v, self.cfg["max_grad_norm"])
        losses["loss_critic"] = check_finite(loss_v.item(), "loss_critic", clock.episode, out)

    def after_episode(self, ep, learner) -> dict:
        """w·r_in's mean over the episode (zero by the centring, up to ε's share) and r's spread
        over the actions at the episode's states (r_spread, and w times it: the shaping's size,
        to read against the step penalty λ3)."""
        r_spread = float(ep.extras["r_spread"].mean())
        return {"w_r_in": round(float(self.weight * ep.extras["r_in"].mean()), 6),
                "r_spread": round(r_spread, 6), "w_r_spread": round(self.weight * r_spread * self.on, 6)}

    def nets(self) -> dict:
        """The networks ARS trains (the oracle has no weights of its own)."""
        return {**self.model(), "critic": self.critic} if self.learned else {}

    def model(self) -> dict:
        """The learned r, which a finished run's model keeps for the figures and replays (V is not needed)."""
        return {STORED_AS[self.cfg["ars_reward"]]: self.r_eta} if self.learned else {}

    def parts(self) -> dict:
        if not self.learned:
            return {}
        return {**self.nets(), "eta_optimizer": self.eta_optimizer, "critic_optimizer": self.critic_optimizer}


def train(cfg: dict, seed: int, out: str | Path, resume: bool = False, switches: Switches = Switches()) -> dict:
    rng = seeded(seed)
    size = cfg["grid_size"]
    stages = load_stages(cfg["curriculum_stages"] if switches.cl else [cfg["train_map"]], size)
    train_map = load_train_map(cfg)  # judged on fishbone, like the baselines
    if switches.cl and (problem := curriculum_mismatch(cfg)):
        raise ClarsError(problem)
    device = training_device(cfg)

    learner = QLearner(cfg, device)
    clock, timers, losses = Clock(cfg), Timers(), Latest(loss_q=None, loss_eta=None, loss_critic=None)
    ars = ARS(cfg, device, learner.q_net, clock) if switches.ars else RewardTerm()  # no-ARS: r_ex alone
    fields = ("discount", *ars.fields)
    if switches.per:
        buffer = PrioritizedReplayBuffer(cfg["buffer_size"], rng.spawn(1)[0], cfg["per_alpha"], cfg["per_eps"], fields)
    else:
        buffer = UniformReplay(cfg["buffer_size"], rng.spawn(1)[0], fields)
    evaluate = greedy_success_rate(learner.q_net, cfg, rng)
    curriculum = Curriculum(stages, cfg["curriculum_eval_every"], cfg["curriculum_threshold"], evaluate)
    collector = Collector(stages, cfg, rng, ars.acting, device)
    run = RunDir(out, resume, keys_not_read("clars_dqn", switches.off))
    parts = {**learner.parts(), **ars.parts(), "buffer": buffer, "curriculum": curriculum, "collector": collector,
             "clock": clock, "timers": timers, "losses": losses}
    run.restore(parts, rng, cfg)
    run.start_progress(cfg["total_steps"], clock.env_steps, switches.name)

    while not clock.done:
        finished = collector.step(learner.q_net, clock.epsilon, timers)
        clock.env_steps += cfg["n_envs"]
        run.progress.update(cfg["n_envs"])
        for ep in finished:
            reward = ep.reward + ars.reward(ep)  # r_ex: w·r_in joins it when a batch is sampled (ars.shape)
            buffer.add(ep.transitions(reward, cfg["gamma"], cfg["n_step"], **ars.stored(ep)))
            clock.episode += 1
            # Algorithm 1, lines 6-12: evaluate, and move to the next map when the threshold is met.
            extra = ars.after_episode(ep, learner) | curriculum.after_episode(clock)
            extra |= progress_eval(learner.q_net, train_map, cfg, clock, timers)
            run.log(episode_record(clock, stages[ep.map_id], ep, ars.logged(ep, reward), losses, timers, **extra))
        if curriculum.stage is not collector.stage:
            collector.set_stage(curriculum.index)
            if cfg["curriculum_restart_exploration"]:  # explore the new map from ε = epsilon_start again
                clock.restart_exploration()

        # Algorithm 1, lines 13-16 and 19-23: Q on r_ex + w·r_in, PER-weighted; then η and V.
        beta = cfg["per_beta_start"] + (1.0 - cfg["per_beta_start"]) * clock.progress
        for _ in range(clock.updates_due if len(buffer) else 0):
            index, sample, weights = buffer.sample(cfg["batch_size"], beta)
            batch = batch_tensors(sample, collector.obstacles)
            weights = None if weights is None else torch.from_numpy(weights).to(device)
            ars.shape(batch)
            with timers("network"):
                loss, td = learner.update(batch, weights)
                clock.grad_steps += 1
                if clock.grad_steps % cfg["target_update_steps"] == 0:
                    learner.copy_target()
            buffer.update_priorities(index, td.cpu().numpy())
            losses["loss_q"] = check_finite(loss.item(), "loss_q", clock.episode, run.out)
            ars.after_update(buffer, collector.obstacles, learner.q_net, clock, timers, losses, run.out)

        if clock.passed("checkpoint", cfg["checkpoint_every"]) and not clock.done:
            run.save_checkpoint(parts, rng, cfg)

    summary = final_summary(switches.name, cfg, seed, learner.q_net, train_map, timers,
                            nets={"q": learner.q_net, "target": learner.target_net, **ars.nets()}, clock=clock,
                            stage_changes=curriculum.changes,
                            switches={part: getattr(switches, part) for part in CLARS_PARTS})
    run.finish({"q": learner.q_net, **ars.model()}, summary)
    return summary
