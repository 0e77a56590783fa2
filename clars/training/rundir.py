"""A run's folder: the metrics log as it goes, checkpoints to resume from, and the final model and
summary, written so that an interrupted run never leaves an output that looks complete."""

from __future__ import annotations

import contextlib
import json
import math
import sys
from pathlib import Path

import numpy as np
import safetensors.torch
import torch
from tqdm import tqdm

from clars.errors import ClarsError
from clars.io import METRICS, METRICS_PARTIAL, atomic_path, atomic_write, gzip_bytes, write_json
from clars.training.collect import Episode
from clars.training.setup import Stage, rng_state, set_rng_state
from clars.training.timing import Timers

SUMMARY, MODEL, CHECKPOINT = "summary.json", "model.safetensors", "checkpoint.pt"  # METRICS: clars.io
# Called as hook(run_dir, record) after each metrics line is logged: how `clars train --tensorboard`
# (clars.tools.tensorboard.live) sees a run's lines as they come, the method files unchanged. Empty
# unless a caller adds one; a hook only reads.
LOG_HOOKS: list = []


class TrainingError(ClarsError):
    """A run that cannot go on: a diverged loss, a corrupt checkpoint, an output it would overwrite."""


class Latest(dict):
    """The latest value of each loss, for the metrics log; None until the first update."""

    def state_dict(self) -> dict:
        return dict(self)

    def load_state_dict(self, state: dict):
        self.update(state)


def check_finite(value: float, name: str, episode: int, out: Path) -> float:
    if not math.isfinite(value):
        raise TrainingError(f"{out}: episode {episode}: {name} is {value}; training stopped")
    return value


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
        # Keys this run never reads (clars.algos.keys_not_read): a checkpoint may differ in them,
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
            set_rng_state(rng, state["rng"])  # last: restoring the collector resets its copies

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
        state.update(rng=rng_state(rng), metrics="".join(self.lines),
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
