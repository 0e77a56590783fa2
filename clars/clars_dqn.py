"""CLARS-DQN (the paper's Algorithm 1): DQN + adaptive reward shaping (ARS) + prioritized replay
(PER) + a curriculum (CL). Each part is a switch, for the paper's ablations:

* ``ars=False`` (``--no-ars``): no intrinsic reward; the Q-target uses r_ex alone.
* ``per=False`` (``--no-per``): uniform replay instead of prioritized replay.
* ``cl=False`` (``--no-cl``): train on ``train_map`` (fishbone) from the start, like the baselines.
  This is the ARS-DQN of the paper's weight-sensitivity study (section 4.1).

ARS (sections 3.1-3.2), following ExploRS (Devidze, Kamalaruban & Singla, NeurIPS 2022):

* An intrinsic-reward network r_η(s, ·) (the shared CNN, tanh-bounded, one value per action) is
  evaluated while acting; the replay stores (s, a, r_in, r_ex, s', G_ex), with G_ex the Monte-Carlo
  extrinsic return-to-go of the stored episode.
* The Q-network learns from r_ex + w·r_in (equation (3)) with loss (15), PER-weighted.
* Every N_r episodes (``ars_every_episodes``), N_R steps (``ars_steps``) with Q and V fixed ascend
  the meta-gradient of equation (13),
  E[π_τ(a|s) · (G_ex(s, a) − V(s)) · ∇_η (r_η(s, a) − Σ_b π_τ(b|s) r_η(s, b))],
  with π_τ = softmax(Q(s, ·)/τ) and τ = max(ε, ``tau_min``) (section 3.1: "we set τ = ε"), then
  train the critic V(s) with smooth L1 towards G_ex (equation (16)). These updates sample the
  buffer uniformly: the expectation in (13) is over the visited state-action distribution, which
  PER's priorities would distort.
* ``recompute_intrinsic`` (a named deviation, off by default) recomputes r_in with the current η at
  update time instead of using the stored value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
import torch.nn.functional as F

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
    returns_to_go,
    rewards_of,
    seeded,
    to_numpy,
    training_device,
)
from clars.curriculum import Curriculum, greedy_success_rate
from clars.dqn import adam, gradient_step, td_loss
from clars.nets import GridCNN
from clars.replay import PrioritizedReplayBuffer, ReplayBuffer
from clars.summary import final_summary


@dataclass(frozen=True)
class Switches:
    ars: bool = True
    per: bool = True
    cl: bool = True

    @property
    def name(self) -> str:
        off = [part for part in ("ars", "per", "cl") if not getattr(self, part)]
        return "clars_dqn" + "".join(f"_no_{part}" for part in off)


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


def intrinsic_reward_network(size: int) -> GridCNN:
    """r_η: the shared CNN, tanh-bounded, with its output layer starting at zero.

    The gradient of (13) with respect to r_η(s, ·) sums to zero over the actions, so it only moves
    the intrinsic rewards of a state relative to each other. A zero start therefore keeps r_in
    centred instead of leaving a random constant per step, which would pay the agent for staying
    alive (a positive constant larger than λ3 makes reaching the goal a loss)."""
    net = GridCNN(size, size, 4, bound=True)
    torch.nn.init.zeros_(net.head[-1].weight)
    torch.nn.init.zeros_(net.head[-1].bias)
    return net


def train(cfg: dict, seed: int, out: str | Path, resume: bool = False, switches: Switches = Switches()) -> dict:
    rng = seeded(seed)
    stages = load_stages(cfg["curriculum_stages"] if switches.cl else [cfg["train_map"]], cfg["grid_size"])
    device = training_device(cfg)
    obstacles = obstacle_stack(stages, device)
    size, w = cfg["grid_size"], cfg["ars_weight"]

    q_net = GridCNN(size, size, 4).to(device)
    target_net = GridCNN(size, size, 4).to(device)
    target_net.load_state_dict(q_net.state_dict())
    optimizer = adam(q_net.parameters(), cfg["learning_rate"])
    nets = {"q": q_net, "target": target_net}
    if switches.ars:
        r_eta = intrinsic_reward_network(size).to(device)
        critic = GridCNN(size, size, 1).to(device)
        eta_optimizer = adam(r_eta.parameters(), cfg["ars_learning_rate"])
        critic_optimizer = adam(critic.parameters(), cfg["critic_learning_rate"])
        nets.update(r_eta=r_eta, critic=critic)
    extra_fields = ("r_in", "g_ex") if switches.ars else ()
    if switches.per:
        buffer = PrioritizedReplayBuffer(cfg["buffer_size"], rng, cfg["per_alpha"], cfg["per_eps"], extra_fields)
    else:
        buffer = ReplayBuffer(cfg["buffer_size"], rng, extra_fields)
    uniform_sample = buffer.sample_uniform if switches.per else buffer.sample

    rewards = rewards_of(cfg)
    evaluate = greedy_success_rate(q_net, cfg["curriculum_eval_tasks"], cfg["max_steps"], rewards, rng)
    curriculum = Curriculum(stages, cfg["curriculum_eval_every"], cfg["curriculum_threshold"], evaluate)
    acting_nets = {"r_in": r_eta} if switches.ars else {}
    collector = Collector(curriculum.stage, cfg, rng, acting_nets, device)
    timers = Timers()
    run = RunDir(out, resume)
    episode = grad_steps = 0
    losses = {"loss_q": None, "loss_eta": None, "loss_critic": None}
    if run.resume:
        with run.restoring():
            state = run.load_checkpoint(cfg)
            for name, net in nets.items():
                net.load_state_dict(state[name])
            optimizer.load_state_dict(state["optimizer"])
            if switches.ars:
                eta_optimizer.load_state_dict(state["eta_optimizer"])
                critic_optimizer.load_state_dict(state["critic_optimizer"])
            buffer.load_state_dict(to_numpy(state["buffer"]))
            curriculum.load_state_dict(state["curriculum"])
            collector = Collector(curriculum.stage, cfg, rng, acting_nets, device)
            collector.load_state_dict(to_numpy(state["collector"]))
            timers.load_state_dict(state["timers"])
            rng.bit_generator.state = state["rng"]
            episode, grad_steps, losses = state["episode"], state["grad_steps"], state["losses"]
    run.start_progress(cfg["episodes"], episode, switches.name)

    while episode < cfg["episodes"]:
        epsilon = linear_epsilon(cfg, episode)
        checkpoint_due = False
        for ep in collector.step(q_net, epsilon, timers):
            if episode == cfg["episodes"]:
                break  # copies that finish in the same step as the last counted episode are dropped
            stage = curriculum.stage
            fields = {"r_in": ep.extras["r_in"], "g_ex": returns_to_go(ep.reward, cfg["gamma"])} if switches.ars else {}
            buffer.add(ep.transitions(ep.reward, **fields))
            episode += 1

            # Algorithm 1, lines 13-16: the Q-network on r_ex + w·r_in, PER-weighted.
            if episode % cfg["update_every_episodes"] == 0 and len(buffer) >= cfg["learning_starts"]:
                beta = cfg["per_beta_start"] + (1.0 - cfg["per_beta_start"]) * episode / cfg["episodes"]
                for _ in range(cfg["gradient_steps"]):
                    if switches.per:
                        index, sample, weights = buffer.sample(cfg["batch_size"], beta)
                        weights = torch.from_numpy(weights).to(device)
                    else:
                        index, sample = buffer.sample(cfg["batch_size"])
                        weights = None
                    batch = batch_tensors(sample, obstacles)
                    if switches.ars:
                        if cfg["recompute_intrinsic"]:
                            with timers("ars"), torch.no_grad():
                                batch["r_in"] = r_eta(batch["obs"]).gather(1, batch["action"][:, None]).squeeze(1)
                        batch["reward"] = batch["reward"] + w * batch["r_in"]
                    with timers("network"):
                        loss, td = td_loss(q_net, target_net, batch, cfg["gamma"], weights)
                        gradient_step(optimizer, loss, cfg["max_grad_norm"])
                        grad_steps += 1
                        if grad_steps % cfg["target_update_steps"] == 0:
                            target_net.load_state_dict(q_net.state_dict())
                    if switches.per:
                        buffer.update_priorities(index, td.cpu().numpy())
                losses["loss_q"] = check_finite(loss.item(), "loss_q", episode, run.out)

            # Algorithm 1, lines 19-23: η by the meta-gradient (13), then the critic by (16).
            if switches.ars and episode % cfg["ars_every_episodes"] == 0 and len(buffer) >= cfg["learning_starts"]:
                tau = max(epsilon, cfg["tau_min"])
                for _ in range(cfg["ars_steps"]):
                    _, sample = uniform_sample(cfg["batch_size"])
                    batch = batch_tensors(sample, obstacles)
                    with timers("ars"):
                        value = critic(batch["obs"]).squeeze(1)  # one forward serves (13) and (16)
                        loss_eta = meta_gradient_loss(r_eta, q_net, value, batch, tau)
                        gradient_step(eta_optimizer, loss_eta, cfg["max_grad_norm"])
                        loss_v = critic_loss(value, batch)
                        gradient_step(critic_optimizer, loss_v, cfg["max_grad_norm"])
                losses["loss_eta"] = check_finite(loss_eta.item(), "loss_eta", episode, run.out)
                losses["loss_critic"] = check_finite(loss_v.item(), "loss_critic", episode, run.out)

            shaped = ep.reward + w * ep.extras["r_in"] if switches.ars else ep.reward
            extra = {"w_r_in": round(float(w * ep.extras["r_in"].mean()), 6)} if switches.ars else {}
            # Algorithm 1, lines 6-12: evaluate, and move to the next map when the threshold is met.
            if switches.cl:
                success_rate = curriculum.after_episode(episode)
                if success_rate is not None:
                    extra["curriculum_success_rate"] = success_rate
            run.log(episode_record(episode, stage, ep, shaped, epsilon, losses, timers, **extra))
            run.progress.update()
            checkpoint_due |= episode % cfg["checkpoint_every"] == 0
            if curriculum.stage is not stage:  # the other copies' unfinished episodes belong to the old map
                collector = Collector(curriculum.stage, cfg, rng, acting_nets, device)
                break

        if checkpoint_due and episode < cfg["episodes"]:
            state = {name: net.state_dict() for name, net in nets.items()}
            state.update(optimizer=optimizer.state_dict(), buffer=buffer.state_dict(),
                         collector=collector.state_dict(), curriculum=curriculum.state_dict(),
                         timers=timers.state_dict(), episode=episode, grad_steps=grad_steps, losses=losses)
            if switches.ars:
                state.update(eta_optimizer=eta_optimizer.state_dict(), critic_optimizer=critic_optimizer.state_dict())
            run.save_checkpoint(state, rng, cfg)

    [train_map] = load_stages([cfg["train_map"]], size)  # judged on fishbone, like the baselines
    summary = final_summary(switches.name, cfg, seed, q_net, train_map, timers, nets=nets,
                            episodes=episode, grad_steps=grad_steps, stage_changes=curriculum.changes,
                            switches={"ars": switches.ars, "per": switches.per, "cl": switches.cl})
    run.finish({k: v for k, v in nets.items() if k in ("q", "r_eta")}, summary)
    return summary
