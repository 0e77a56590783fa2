"""TensorBoard curves of training runs, from their metrics lines.

Two ways in, one writer (`Curves`), so they write the same scalars:

* live: ``clars train ... --tensorboard`` (`live`) sees every metrics line as the run logs it;
* afterwards: ``clars tensorboard RUNS_DIR`` (`write_runs`) reads every finished run's
  metrics (``metrics.jsonl.gz``) under ``RUNS_DIR``, e.g. the pinned ``results/runs``, without retraining.

Either way the event files go to ``<run folder>/tensorboard/``, which is clars's own: it is
emptied and written anew each time (so a resumed run or a second conversion never shows a curve
twice), and git ignores event files. ``tensorboard --logdir RUNS_DIR`` then shows every run,
named by its folder (``dqn/seed0/tensorboard``).

The step axis is the environment step, the clock training runs on (as in the pipeline's figures
and CleanRL's ``global_step``). Every ``every`` environment steps (at the first episode that ends
past each multiple) one point per tag, with Stable-Baselines3's names where it has the quantity:

* ``rollout/ep_rew_mean``, ``rollout/ep_len_mean``, ``rollout/success_rate``: mean extrinsic
  return r_ex, length and goal rate of the last 100 episodes (SB3's ``stats_window_size``);
  ``rollout/ep_rew_total_mean``: the same for the reward the method trained on (r_ex + shaping);
* ``rollout/exploration_rate``: ε; ``curriculum/stage``: the curriculum stage (1 = first map);
* ``train/loss``: the latest TD loss (``loss_q``); ``train/loss_eta``, ``train/loss_critic``
  and any other ``loss_*`` of the run (ARS's η and critic losses);
* ``time/fps``: environment steps per second of training since the previous point, and
  ``time/updates_per_s``: gradient steps per second, both on the run's training clock
  (``wall.total``, which leaves the greedy evaluations out); the gradient steps are the learner's
  schedule (`clars.training.learner.Clock.updates_due`: one per ``train_frequency`` environment steps from
  ``learning_starts`` on), since a metrics line does not count them;
* ``ars/w_r_in``, ``ars/r_spread``, ``ars/w_r_spread``: for ARS runs, the last 100 episodes'
  means of the shaping term and of r_η's spread over the actions (alone and times w), where the
  metrics lines have them.

Besides, at every greedy evaluation: ``eval/greedy_success_rate`` (and
``eval/curriculum_success_rate``), at the step it was measured.

An event's wall time is the run's training time in seconds (``wall.total``), so TensorBoard's
*Relative* axis is the training time and the live and the later files hold the same events; its
*Wall* axis is not a date.

Needs the ``tensorboard`` extra (``pip install 'clars[tensorboard]'``).
"""

from __future__ import annotations

import contextlib
import json
import shutil
from collections import deque
from pathlib import Path

from clars.errors import ClarsError
from clars.io import METRICS, METRICS_TEXT, metrics_lines, metrics_path

FOLDER = "tensorboard"  # in a run folder: clars's event files, rewritten whole on each write
EVERY = 1000  # environment steps between points: 200 points for a default run of 200000 steps
WINDOW = 100  # episodes in the rollout means, as Stable-Baselines3's stats_window_size
MEANS = {"return_ex": "rollout/ep_rew_mean", "return_total": "rollout/ep_rew_total_mean",
         "length": "rollout/ep_len_mean", "success": "rollout/success_rate", "w_r_in": "ars/w_r_in",
         "r_spread": "ars/r_spread", "w_r_spread": "ars/w_r_spread"}
EVALS = {"greedy_success_rate": "eval/greedy_success_rate",
         "curriculum_success_rate": "eval/curriculum_success_rate"}


def writer_class():
    """torch's SummaryWriter (as Stable-Baselines3 and CleanRL use), or a one-line error without the extra."""
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # torch raises it when the tensorboard package is missing
        raise ClarsError("TensorBoard output needs the tensorboard package: pip install 'clars[tensorboard]'") from None
    return SummaryWriter


def check_every(every: int) -> int:
    if every < 1:
        raise ClarsError(f"TensorBoard: the spacing of points must be a positive number of env steps, not {every}")
    return int(every)


class Curves:
    """Turns a run's metrics lines, fed in order (`add`), into TensorBoard scalars in ``folder``.

    ``cfg`` is the run's config; only ``learning_starts`` and ``train_frequency`` are read (for
    ``time/updates_per_s``, left out without them)."""

    def __init__(self, folder: str | Path, cfg: dict | None = None, every: int = EVERY):
        self.folder, self.cfg, self.every = Path(folder), cfg or {}, check_every(every)
        writer = writer_class()
        if self.folder.is_dir():
            shutil.rmtree(self.folder)  # our own folder: a previous write's events would show twice
        self.writer = writer(str(self.folder))
        self.recent = {key: deque(maxlen=WINDOW) for key in MEANS}
        self.mark = 0  # multiples of `every` passed so far
        self.last = None  # the latest record
        self.pending = False  # records since the last point
        self.previous = None  # (env_steps, training seconds) at the last point

    def add(self, record: dict):
        """One metrics line (a dict, as `clars.training.rundir.episode_record` makes it; not changed)."""
        for key, window in self.recent.items():
            if record.get(key) is not None:
                window.append(float(record[key]))
        steps, seconds = int(record["env_steps"]), float(record["wall"]["total"])
        for key, tag in EVALS.items():
            if record.get(key) is not None:
                self.writer.add_scalar(tag, float(record[key]), steps, walltime=seconds)
        self.last, self.pending = record, True
        if steps // self.every > self.mark:
            self.mark = steps // self.every
            self.point()

    def point(self):
        """The points of every tag at the latest record."""
        record = self.last
        steps, seconds = int(record["env_steps"]), float(record["wall"]["total"])

        def scalar(tag, value):
            self.writer.add_scalar(tag, value, steps, walltime=seconds)

        for key, tag in MEANS.items():
            if self.recent[key]:
                scalar(tag, sum(self.recent[key]) / len(self.recent[key]))
        scalar("rollout/exploration_rate", float(record["epsilon"]))
        if record.get("stage") is not None:
            scalar("curriculum/stage", float(record["stage"]))
        for key in sorted(k for k in record if k.startswith("loss_") and record[k] is not None):
            scalar("train/loss" if key == "loss_q" else f"train/{key}", float(record[key]))
        if self.previous is not None and seconds > self.previous[1]:
            elapsed = seconds - self.previous[1]
            scalar("time/fps", (steps - self.previous[0]) / elapsed)
            if {"learning_starts", "train_frequency"} <= self.cfg.keys():
                updates = self.updates(steps) - self.updates(self.previous[0])
                scalar("time/updates_per_s", updates / elapsed)
        self.previous = (steps, seconds)
        self.pending = False

    def updates(self, env_steps: int) -> int:
        """Gradient steps done by ``env_steps`` environment steps, by the learner's schedule."""
        from clars.training.learner import Clock

        clock = Clock(self.cfg)
        clock.env_steps = env_steps
        return clock.updates_due  # owed from zero: all that the schedule has made by then

    def close(self):
        """A last point at the last record (the run's end) unless its step has one, then the files are complete."""
        if self.pending and (self.previous is None or int(self.last["env_steps"]) != self.previous[0]):
            self.point()
        self.writer.close()


@contextlib.contextmanager
def live(out: str | Path, cfg: dict, every: int = EVERY):
    """Within the block, every metrics line a run logs into ``out`` also goes to TensorBoard
    (`clars.training.rundir.LOG_HOOKS`). A resumed run first writes the lines its checkpoint kept, so its
    files are those of an uninterrupted run. Reads the records only: the run is unchanged."""
    from clars.training.rundir import LOG_HOOKS

    writer_class(), check_every(every)  # a missing extra or a bad spacing fails before training, not after
    state = {}

    def hook(run, record):
        if Path(run.out).resolve() != Path(out).resolve():
            return  # another run (none in `clars train`, which trains one)
        if "curves" not in state:
            state["curves"] = Curves(Path(out) / FOLDER, cfg, every)
            for line in run.lines[:-1]:  # a resumed run's lines so far; the last is this record's
                state["curves"].add(json.loads(line))
        state["curves"].add(record)

    LOG_HOOKS.append(hook)
    try:
        yield
    finally:
        LOG_HOOKS.remove(hook)
        if "curves" in state:
            state["curves"].close()


def write_run(run_dir: str | Path, every: int = EVERY) -> Path:
    """``<run_dir>/tensorboard/`` from a finished run's metrics (its summary.json's config
    for the update rate, where there is one)."""
    run_dir = Path(run_dir)
    summary = run_dir / "summary.json"
    cfg = json.loads(summary.read_text(encoding="utf-8")).get("config", {}) if summary.exists() else {}
    path, lines = metrics_path(run_dir), metrics_lines(run_dir)  # an unreadable file fails before any writing
    curves = Curves(run_dir / FOLDER, cfg, every)
    for number, line in enumerate(lines, 1):
        try:
            curves.add(json.loads(line))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
            curves.writer.close()
            raise ClarsError(f"{path}:{number}: not a clars metrics line ({type(err).__name__}: {err})") from None
    curves.close()
    return run_dir / FOLDER


def write_runs(runs_dir: str | Path, every: int = EVERY) -> list[Path]:
    """`write_run` for every run folder under ``runs_dir`` (each folder holding a finished run's metrics)."""
    runs_dir = Path(runs_dir)
    if not runs_dir.is_dir():
        raise ClarsError(f"{runs_dir}: not a folder")
    found = sorted({p.parent for name in (METRICS, METRICS_TEXT) for p in runs_dir.rglob(name)})
    if not found:
        raise ClarsError(f"{runs_dir}: no {METRICS} under it (a finished run folder has one)")
    return [write_run(run_dir, every) for run_dir in found]


def cli_tensorboard(args):
    written = write_runs(args.runs, args.every)
    print(f"wrote the TensorBoard curves of {len(written)} runs into their {FOLDER}/ folders; "
          f"to see them: tensorboard --logdir {args.runs}")
