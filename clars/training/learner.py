"""The learner every method shares (section 4: "the same network architecture and
hyperparameters"): the run's clock, n-step transitions and the Q-network's update.

The clock of a run is the environment step, as CleanRL's ``global_step``: ε, the start of
learning, the replay ratio (one gradient step per ``train_frequency`` environment steps) and the
target-network refresh are all counted in steps, never in episodes. Counting in episodes fails
here because a collision ends an episode: early episodes last two or three steps, so a schedule
in episodes would spend most of its exploration and updates on a nearly empty buffer.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from clars.training.nets import GridCNN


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


class Clock:
    """Environment steps, gradient steps and episodes of a run, and the schedules read off them.
    A run lasts ``total_steps`` environment steps."""

    def __init__(self, cfg: dict):
        self.cfg = cfg
        self.env_steps = self.grad_steps = self.episode = 0
        self.explore_from = 0  # the environment step at which the ε schedule (last) started
        self.marks: dict[str, int] = {}  # periodic event → multiples of its period passed so far

    @property
    def epsilon(self) -> float:
        """ε falls linearly from ``epsilon_start`` to ``epsilon_end`` over the first
        ``exploration_fraction`` of the run's environment steps (counted from ``explore_from``),
        then stays."""
        cfg = self.cfg
        progress = min(1.0, (self.env_steps - self.explore_from) / (cfg["exploration_fraction"] * cfg["total_steps"]))
        return cfg["epsilon_start"] + progress * (cfg["epsilon_end"] - cfg["epsilon_start"])

    def restart_exploration(self):
        """Start the ε schedule over from this step (the curriculum's option on a new map)."""
        self.explore_from = self.env_steps

    @property
    def progress(self) -> float:
        return min(1.0, self.env_steps / self.cfg["total_steps"])

    @property
    def updates_due(self) -> int:
        """Gradient steps owed: one per ``train_frequency`` environment steps from ``learning_starts`` on."""
        learned_from = self.env_steps - self.cfg["learning_starts"]
        if learned_from < 0:
            return 0
        return learned_from // self.cfg["train_frequency"] + 1 - self.grad_steps

    def passed(self, event: str, period: int) -> bool:
        """True once each time the environment steps pass a multiple of ``period`` (an evaluation,
        a checkpoint): at most once per call, however many multiples the last step crossed."""
        multiple = self.env_steps // period
        if multiple <= self.marks.get(event, 0):
            return False
        self.marks[event] = multiple
        return True

    @property
    def done(self) -> bool:
        return self.env_steps >= self.cfg["total_steps"]

    def state_dict(self) -> dict:
        return {"env_steps": self.env_steps, "grad_steps": self.grad_steps, "episode": self.episode,
                "explore_from": self.explore_from, "marks": dict(self.marks)}

    def load_state_dict(self, state: dict):
        self.env_steps, self.grad_steps, self.episode, self.explore_from = (
            int(state[k]) for k in ("env_steps", "grad_steps", "episode", "explore_from"))
        self.marks = {k: int(v) for k, v in state["marks"].items()}


def n_step_returns(reward: np.ndarray, terminated: bool, n: int, gamma: float):
    """n-step targets of one episode: for each step t, R_t = Σ_{k<m} γ^k r_{t+k}, the index of the
    state to bootstrap from (t + m − 1's successor), whether the episode truly ended within the
    window, and the bootstrap factor γ^m, where m = min(n, T − t). A truncated episode still
    bootstraps from its last state."""
    T = len(reward)
    t = np.arange(T)
    m = np.minimum(n, T - t)
    summed = np.zeros(T, np.float64)
    for k in range(n):
        inside = k < m
        summed[inside] += gamma**k * reward[t[inside] + k]
    last = t + m - 1
    done = terminated & (last == T - 1)
    return summed.astype(np.float32), last, done, (gamma**m).astype(np.float32)


# Loss (15)'s penalty on each TD error, by the config's td_loss.
TD_PENALTIES = {
    "squared": lambda td: td.pow(2),  # paper eq. (15)
    "huber": lambda td: F.smooth_l1_loss(td, torch.zeros_like(td), reduction="none"),  # ref: SB3's DQN, δ = 1
}


def td_loss(q_net, target_net, batch: dict, double: bool, weights=None, penalty=TD_PENALTIES["squared"]):
    """Loss (15) on n-step targets, ``penalty(R + γ^m Q_target(s', a') − Q(s, a))`` (the square
    unless told) with a' = argmax Q_target(s', ·), or argmax Q(s', ·) for Double DQN; ``weights``
    are prioritized replay's importance weights. Returns (loss, TD errors)."""
    q = q_net(batch["obs"]).gather(1, batch["action"][:, None]).squeeze(1)
    with torch.no_grad():
        next_values = target_net(batch["next_obs"])
        if double:
            best = q_net(batch["next_obs"]).argmax(1, keepdim=True)
            next_q = next_values.gather(1, best).squeeze(1)
        else:
            next_q = next_values.max(1).values
        target = batch["reward"] + batch["discount"] * (1.0 - batch["done"]) * next_q
    td = target - q
    penalties = penalty(td) if weights is None else weights * penalty(td)
    return penalties.mean(), td.detach()


class QLearner:
    """The Q-network, its target copy and its optimizer: ``update`` is one gradient step of loss
    (15), ``copy_target`` the hard copy the loops make every ``target_update_steps`` gradient steps.
    ``network`` builds each of the two networks (the shared CNN unless given: `clars bench` times
    other variants through it)."""

    def __init__(self, cfg: dict, device, network=None):
        size = cfg["grid_size"]
        network = network or (lambda: GridCNN(size, size, 4))
        self.cfg = cfg
        self.q_net = network().to(device)
        self.target_net = network().to(device)
        self.target_net.load_state_dict(self.q_net.state_dict())
        self.optimizer = adam(self.q_net.parameters(), cfg["learning_rate"])
        self.penalty = TD_PENALTIES[cfg["td_loss"]]

    def update(self, batch: dict, weights=None) -> tuple[float, torch.Tensor]:
        """One gradient step of loss (15) on ``batch``; returns (loss, TD errors)."""
        loss, td = td_loss(self.q_net, self.target_net, batch, self.cfg["double_dqn"], weights, self.penalty)
        gradient_step(self.optimizer, loss, self.cfg["max_grad_norm"])
        return loss, td

    def copy_target(self):
        """θ⁻ ← θ: the hard target copy."""
        self.target_net.load_state_dict(self.q_net.state_dict())

    def set_learning_rate(self, lr: float):
        for group in self.optimizer.param_groups:
            group["lr"] = lr

    def parts(self) -> dict:
        """The stateful pieces a checkpoint keeps."""
        return {"q": self.q_net, "target": self.target_net, "optimizer": self.optimizer}
