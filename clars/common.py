"""What every training loop shares: seeding, acting in the batched environment, episodes and their
n-step transitions, timers, the metrics log, checkpoints and the saved model.

The method files (``dqn.py``, ``clars_dqn.py``, ...) import these so that each of them shows only
its own idea.
"""

from __future__ import annotations

import contextlib
import json
import math
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import safetensors.torch
import torch
from tqdm import tqdm

from clars.env import Rewards, VecGridPath
from clars.errors import ClarsError
from clars.io import METRICS, METRICS_PARTIAL, atomic_path, atomic_write, gzip_bytes, write_json
from clars.learner import n_step_returns
from clars.mapfile import load_map, map_path
from clars.nets import build_labels

SUMMARY, MODEL, CHECKPOINT = "summary.json", "model.safetensors", "checkpoint.pt"  # METRICS: clars.io
# Called as hook(run_dir, record) after each metrics line is logged: how `clars train --tensorboard`
# (clars.tensorboard.live) sees a run's lines as they come, the method files unchanged. Empty
# unless a caller adds one; a hook only reads.
LOG_HOOKS: list = []


class TrainingError(ClarsError):
    """A run that cannot go on: a diverged loss, a corrupt checkpoint, an output it would overwrite."""


def seeded(seed: int) -> np.random.Generator:
    """One seed for everything: torch's generator (network initialisation) and numpy's (all the rest)."""
    torch.manual_seed(seed)
    return np.random.default_rng(seed)


def rewards_of(cfg: dict) -> Rewards:
    return Rewards(cfg["collision_penalty"], cfg["goal_reward"], cfg["step_penalty"])


class Timers:
    """Cumulative wall time by category; ``other`` is whatever the named categories do not cover."""

    def __init__(self, names=("network", "ars")):
        self.totals = dict.fromkeys(names, 0.0)
        self.start = time.perf_counter()
        self.offset = 0.0  # time of the run before a resume

    def __call__(self, name):
        return _Timer(self.totals, name)

    @contextlib.contextmanager
    def excluded(self):
        """Time spent inside is not training time (the progress evaluations)."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.offset -= time.perf_counter() - t0

    def snapshot(self) -> dict:
        total = self.offset + time.perf_counter() - self.start
        out = {k: round(v, 4) for k, v in self.totals.items()}
        out["other"] = round(total - sum(self.totals.values()), 4)
        out["total"] = round(total, 4)
        return out

    def state_dict(self):
        return {"totals": dict(self.totals), "elapsed": self.offset + time.perf_counter() - self.start}

    def load_state_dict(self, state):
        self.totals.update(state["totals"])
        self.offset, self.start = state["elapsed"], time.perf_counter()


class _Timer:
    __slots__ = ("totals", "name", "t0")

    def __init__(self, totals, name):
        self.totals, self.name = totals, name

    def __enter__(self):
        self.t0 = time.perf_counter()

    def __exit__(self, *exc):
        self.totals[self.name] += time.perf_counter() - self.t0


@dataclass
class Stage:
    """A training map: its name, obstacle grid and index among the run's maps (the replay's map_id)."""

    map_id: int
    name: str
    blocked: np.ndarray
    path: Path  # the .map file; its fixed tasks are <stem>.tasks.csv beside it


def load_stages(names, grid_size: int) -> list[Stage]:
    stages = []
    for i, name in enumerate(names):
        label, blocked = load_map(name)
        path = map_path(name)
        if blocked.shape != (grid_size, grid_size):
            raise ClarsError(f"{path}: map is {blocked.shape[0]}x{blocked.shape[1]}, config grid_size is {grid_size}")
        stages.append(Stage(i, label, blocked, path))
    return stages


def obstacle_stack(stages: list[Stage], device: torch.device | str = "cpu") -> torch.Tensor:
    """(M, H, W) int8 obstacle grids, indexed by a transition's map_id to rebuild its state."""
    return torch.from_numpy(np.stack([s.blocked for s in stages]).astype(np.int8)).to(device)


def training_device(cfg: dict) -> torch.device:
    """The config's ``device``: ``cpu``, ``cuda`` or ``auto`` (cuda when there is one)."""
    if cfg["device"] == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if cfg["device"] == "cuda" and not torch.cuda.is_available():
        raise ClarsError("device: cuda was asked for, but torch sees no CUDA device")
    return torch.device(cfg["device"])


@dataclass
class Episode:
    """One finished episode of one copy, as arrays over its T steps."""

    map_id: int
    goal: np.ndarray  # (2,)
    agent: np.ndarray  # (T, 2)
    action: np.ndarray  # (T,)
    reward: np.ndarray  # (T,) extrinsic
    next_agent: np.ndarray  # (T, 2)
    terminated: bool  # the last step ended the episode (collision or goal), not truncation
    success: bool
    extras: dict = field(default_factory=dict)  # per-step values a method computed while acting

    def __len__(self):
        return len(self.action)

    def transitions(self, reward: np.ndarray, gamma: float, n_step: int, summed: dict = (), **fields) -> dict:
        """The episode as a replay batch of n-step transitions with the given training reward.

        ``summed`` are per-step rewards that are summed over the n steps like ``reward`` (the
        intrinsic reward); ``fields`` are stored per step as they are. ``done`` marks a true end
        within the window, so a truncated episode still bootstraps; ``discount`` is γ^m."""
        reward, last, done, discount = n_step_returns(reward, self.terminated, n_step, gamma)
        n = len(self)
        batch = {
            "map_id": np.full(n, self.map_id, np.int8),
            "agent": self.agent,
            "goal": np.broadcast_to(self.goal, (n, 2)),
            "action": self.action.astype(np.int8),
            "reward": reward,
            "next_agent": self.next_agent[last],
            "done": done,
            "discount": discount,
        }
        for key, value in dict(summed).items():
            batch[key] = n_step_returns(value, self.terminated, n_step, gamma)[0]
        batch.update((key, np.asarray(value, np.float32)) for key, value in fields.items())
        return batch


def returns_to_go(rewards: np.ndarray, gamma: float) -> np.ndarray:
    """Discounted Monte-Carlo return from each step to the episode's end (the paper's G_ex)."""
    out = np.empty(len(rewards), np.float32)
    running = 0.0
    for t in range(len(rewards) - 1, -1, -1):
        running = rewards[t] + gamma * running
        out[t] = running
    return out


@dataclass(frozen=True)
class Extras:
    """What a method computes per step while acting, besides the action: ``compute(labels, q_values,
    actions, epsilon)`` gives a dict of one (n,) tensor per name in ``names``, from one call, so that
    values resting on the same network output need only one forward pass."""

    names: tuple[str, ...] = ()
    compute: Callable | None = None


class Collector:
    """Acts ε-greedily in all copies of a `VecGridPath` with one forward pass per step and hands
    back the episodes that finished, in copy order.

    ``extras`` (`Extras`: named values per copy, all from one call on the step's labels, Q-values,
    chosen actions and ε) are computed in the same step and kept per step in the episode
    (CLARS-DQN keeps its intrinsic reward and its spread this way). ``stages`` are the maps of the
    run; ``set_stage`` moves every copy to another one (the curriculum).
    """

    def __init__(self, stages: list[Stage], cfg: dict, rng: np.random.Generator, extras: Extras | None = None,
                 device: torch.device | str = "cpu"):
        self.stages, self.cfg, self.rng, self.device = stages, cfg, rng, device
        self.extras = extras or Extras()
        self.obstacles = obstacle_stack(stages, device)
        self.set_stage(0)

    def set_stage(self, index: int):
        """Start every copy afresh on stage ``index``: the copies' unfinished episodes belong to the old map."""
        n, horizon = self.cfg["n_envs"], self.cfg["max_steps"]
        self.stage = self.stages[index]
        self.env = VecGridPath(self.stage.blocked, n, self.rng, rewards_of(self.cfg), max_steps=horizon)
        self.env.reset()
        self.t = np.zeros(n, np.int64)
        self.traj = {
            "agent": np.zeros((n, horizon, 2), np.int16),
            "next_agent": np.zeros((n, horizon, 2), np.int16),
            "action": np.zeros((n, horizon), np.int64),
            "reward": np.zeros((n, horizon), np.float32),
            **{name: np.zeros((n, horizon), np.float32) for name in self.extras.names},
        }

    def step(self, q_net, epsilon: float, timers: Timers) -> list[Episode]:
        env, n = self.env, self.env.n
        map_ids = torch.full((n,), self.stage.map_id, dtype=torch.long, device=self.device)
        labels = build_labels(self.obstacles, map_ids, torch.from_numpy(env.agent).to(self.device),
                              torch.from_numpy(env.goal).to(self.device))
        with timers("network"), torch.inference_mode():
            q_values = q_net(labels)
            greedy = q_values.argmax(1).cpu().numpy()
        explore = self.rng.random(n) < epsilon
        actions = np.where(explore, self.rng.integers(4, size=n), greedy)
        extras = {}
        if self.extras.names:
            with timers("ars"), torch.inference_mode():
                chosen = torch.from_numpy(actions).to(self.device)
                extras = {k: v.cpu().numpy() for k, v in self.extras.compute(labels, q_values, chosen, epsilon).items()}
        step = env.step(actions)
        rows, t = np.arange(n), self.t
        self.traj["agent"][rows, t] = step.agent
        self.traj["next_agent"][rows, t] = step.next_agent
        self.traj["action"][rows, t] = actions
        self.traj["reward"][rows, t] = step.reward
        for k, v in extras.items():
            self.traj[k][rows, t] = v
        self.t += 1
        finished = []
        for i in np.flatnonzero(step.terminated | step.truncated):
            T = self.t[i]
            arrays = {k: v[i, :T].copy() for k, v in self.traj.items()}
            finished.append(Episode(
                map_id=self.stage.map_id, goal=step.goal[i].copy(), agent=arrays.pop("agent"),
                action=arrays.pop("action"), reward=arrays.pop("reward"), next_agent=arrays.pop("next_agent"),
                terminated=bool(step.terminated[i]), success=bool(step.success[i]), extras=arrays,
            ))
            self.t[i] = 0
        return finished

    def state_dict(self):
        return {"stage": self.stage.map_id, "env": self.env.state_dict(), "t": self.t.copy(),
                "traj": {k: v.copy() for k, v in self.traj.items()}}

    def load_state_dict(self, state):
        self.set_stage(int(state["stage"]))
        self.env.load_state_dict(state["env"])
        self.t[:] = state["t"]
        for k, v in state["traj"].items():
            self.traj[k][:] = v


class Latest(dict):
    """The latest value of each loss, for the metrics log; None until the first update."""

    def state_dict(self) -> dict:
        return dict(self)

    def load_state_dict(self, state: dict):
        self.update(state)


def batch_tensors(batch: dict, obstacles: torch.Tensor) -> dict:
    """A replay batch as tensors on the obstacles' device, with the label matrices of s and s'
    rebuilt from positions."""
    tensors = {key: torch.from_numpy(value).to(obstacles.device) for key, value in batch.items()}
    out = {
        "obs": build_labels(obstacles, tensors["map_id"], tensors["agent"], tensors["goal"]),
        "next_obs": build_labels(obstacles, tensors["map_id"], tensors["next_agent"], tensors["goal"]),
        "action": tensors["action"].long(),
        "done": tensors["done"].float(),
    }
    out.update((key, tensors[key]) for key, value in batch.items() if value.dtype == np.float32)
    return out


def check_finite(value: float, name: str, episode: int, out: Path) -> float:
    if not math.isfinite(value):
        raise TrainingError(f"{out}: episode {episode}: {name} is {value}; training stopped")
    return value


# ---- state for checkpoints: numpy arrays become tensors so torch.load(weights_only=True) reads them


def to_tensors(obj):
    if isinstance(obj, np.ndarray):
        return torch.from_numpy(np.ascontiguousarray(obj))
    if isinstance(obj, dict):
        return {k: to_tensors(v) for k, v in obj.items()}
    return obj


def to_numpy(obj):
    if isinstance(obj, torch.Tensor):
        return obj.cpu().numpy()
    if isinstance(obj, dict):
        return {k: to_numpy(v) for k, v in obj.items()}
    return obj


class RunDir:
    """The files of one training run: metrics written as the run goes, checkpoints, the final model
    and summary. The metrics file only gets its final name when the run finishes, and the summary,
    written last, marks a finished run, so an interrupted run never leaves an output that looks
    complete. A checkpoint carries the metrics lines written up to it, so resuming needs nothing
    else from the folder."""

    def __init__(self, out: str | Path, resume: bool, not_read: set[str]):
        self.out = Path(out)
        # Keys this run never reads (clars.methods.keys_not_read): a checkpoint may differ in them,
        # since they change nothing.
        self.ignored = set(not_read)
        self.partial = self.out / METRICS_PARTIAL
        if (self.out / SUMMARY).exists():
            raise TrainingError(f"{self.out}: already holds a finished run ({SUMMARY}); choose another --out")
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as err:  # --out, or a folder above it, is a file; or the place is not writable
            problem = "is a file, not a folder" if self.out.is_file() else f"cannot be made ({err.strerror})"
            raise TrainingError(f"{self.out}: {problem}; choose another --out") from None
        self.checkpoint = self.out / CHECKPOINT
        self.resume = resume and self.checkpoint.exists()
        self.lines: list[str] = []
        self.progress = None
        self._file = None

    def load_checkpoint(self, cfg: dict) -> dict:
        """The state saved by `save_checkpoint` for the same ``cfg`` (a checkpoint made under another
        config would silently mix two experiments, so it is refused)."""
        try:
            state = torch.load(self.checkpoint, weights_only=True, map_location="cpu")
            state["rng"] = json.loads(state["rng"])
            saved_cfg = json.loads(state.pop("config"))
            self.lines = state.pop("metrics").splitlines(keepends=True)
        except Exception as err:  # any unreadable or foreign file is the same user-facing problem
            raise TrainingError(f"{self.checkpoint}: not a readable clars checkpoint ({type(err).__name__})") from None
        compared = (cfg.keys() | saved_cfg.keys()) - self.ignored
        changed = sorted(k for k in compared if cfg.get(k) != saved_cfg.get(k))
        if changed:
            made = ", ".join(f"{k} = {saved_cfg.get(k)!r} (this run: {cfg.get(k)!r})" for k in changed)
            raise TrainingError(f"{self.checkpoint}: was made with {made}; delete it to start afresh")
        if len(self.lines) != state["clock"]["episode"]:
            raise TrainingError(f"{self.checkpoint}: holds {len(self.lines)} metrics lines "
                                f"for episode {state['clock']['episode']}")
        return state

    def restore(self, parts: dict, rng: np.random.Generator, cfg: dict):
        """Put the checkpoint's state back into ``parts`` (name → object with ``load_state_dict``)
        and the run's generator, when resuming; otherwise leave everything as it is."""
        if not self.resume:
            return
        with self.restoring():
            state = self.load_checkpoint(cfg)
            for name, part in parts.items():
                saved = state[name]
                is_torch = isinstance(part, torch.nn.Module | torch.optim.Optimizer)
                part.load_state_dict(saved if is_torch else to_numpy(saved))
            rng.bit_generator.state = state["rng"]  # last: restoring the collector resets its copies

    @contextlib.contextmanager
    def restoring(self):
        """Around putting a checkpoint's state back: a checkpoint of another method or config
        (a missing key, a wrong shape) is one clear error, not a traceback."""
        try:
            yield
        except (KeyError, ValueError, RuntimeError, TypeError) as err:
            if isinstance(err, ClarsError):
                raise
            raise TrainingError(f"{self.checkpoint}: does not fit this run's method and config "
                                f"({type(err).__name__}: {str(err).splitlines()[0][:120]})") from None

    def save_checkpoint(self, parts: dict, rng: np.random.Generator, cfg: dict):
        """Save every part's ``state_dict`` (the same ``parts`` that `restore` fills), the run's
        generator, the metrics so far and the config."""
        self._log_file().flush()
        state = to_tensors({name: part.state_dict() for name, part in parts.items()})
        state.update(rng=json.dumps(rng.bit_generator.state), metrics="".join(self.lines),
                     config=json.dumps(cfg, sort_keys=True))
        with atomic_path(self.checkpoint) as tmp:
            torch.save(state, tmp)

    def _log_file(self):
        if self._file is None:  # the lines so far (none, or a checkpoint's) start the file afresh
            atomic_write(self.partial, "".join(self.lines))
            self._file = open(self.partial, "a", encoding="utf-8")  # noqa: SIM115 - closed in finish()
        return self._file

    def log(self, record: dict):
        line = json.dumps(record, sort_keys=True) + "\n"
        self._log_file().write(line)
        self.lines.append(line)
        for hook in LOG_HOOKS:
            hook(self, record)

    def start_progress(self, total: int, initial: int, desc: str):
        self.progress = tqdm(total=total, initial=initial, desc=desc, unit="step", disable=not sys.stderr.isatty())

    def finish(self, nets: dict, summary: dict):
        """Write the model (weights only), the metrics compressed under their final name, then the summary."""
        self._log_file().close()
        if self.progress:
            self.progress.close()
        tensors = {f"{name}.{k}": v.detach().cpu().contiguous() for name, net in nets.items()
                   for k, v in net.state_dict().items()}
        metadata = {"method": summary["method"], "grid_size": str(summary["config"]["grid_size"]),
                    "networks": ",".join(nets)}
        atomic_write(self.out / MODEL, safetensors_bytes(tensors, metadata))
        atomic_write(self.out / METRICS, gzip_bytes(self.partial.read_text(encoding="utf-8")))
        self.partial.unlink()
        write_json(self.out / SUMMARY, summary)
        self.checkpoint.unlink(missing_ok=True)


def safetensors_bytes(tensors: dict, metadata: dict) -> bytes:
    """A safetensors file whose header keys are sorted: the library writes its metadata in a
    random (hash) order, so the same weights would not give the same bytes twice."""
    raw = safetensors.torch.save(tensors, metadata=metadata)
    size = int.from_bytes(raw[:8], "little")
    header = json.dumps(json.loads(raw[8 : 8 + size]), sort_keys=True, separators=(",", ":")).encode()
    header += b" " * (-len(header) % 8)  # the format pads the header to a multiple of 8 bytes
    return len(header).to_bytes(8, "little") + header + raw[8 + size :]


def versions() -> dict:
    import gymnasium

    return {"python": platform.python_version(), "torch": torch.__version__, "numpy": np.__version__,
            "gymnasium": gymnasium.__version__, "platform": platform.platform(), "cpu": cpu_model(),
            "threads": torch.get_num_threads()}


def cpu_model() -> str:
    with contextlib.suppress(OSError):  # no /proc on macOS or Windows
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def episode_record(clock, stage: Stage, ep: Episode, total_reward: np.ndarray, losses: dict, timers: Timers,
                   **extra) -> dict:
    """One metrics.jsonl line. Wall times live under "wall", the only key that differs between two
    runs with the same seed on the same machine."""
    return {
        "episode": clock.episode, "env_steps": clock.env_steps, "stage": stage.map_id + 1, "map": stage.name,
        "return_ex": round(float(ep.reward.sum()), 6), "return_total": round(float(total_reward.sum()), 6),
        "length": len(ep), "success": ep.success, "epsilon": round(clock.epsilon, 6),
        **{k: (None if v is None else round(float(v), 6)) for k, v in losses.items()},
        **extra,
        "wall": timers.snapshot(),
    }
