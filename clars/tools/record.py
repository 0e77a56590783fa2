"""Rerun recordings of greedy episodes: ``clars record`` writes them, ``clars replay`` opens them.

A recording (``.rrd``) holds, for each episode ``k``, under the entity ``episode_<k>``:

* ``world/map`` (static): the map as an image, one pixel per cell (obstacles dark, goal green),
  with ``world/start`` and ``world/goal`` marked; image pixel (x, y) is cell (row y, col x), so
  row 0 is at the top as everywhere in clars;
* on the ``step`` timeline, at step t = 0 … T (T the episode's length): ``world/agent`` (its cell
  before move t, the final cell at t = T) and ``world/path`` (the cells visited so far, growing
  step by step); for t < T also ``world/action`` (an arrow for the move taken) and ``log`` (a text
  line: action and reward; the outcome at t = T);
* for t < T: the scalar series ``q/<action>`` (Q(s_t, a) for up, down, left, right), ``reward``
  (the extrinsic reward of move t) and, for runs with a learned intrinsic reward (ARS-DQN,
  CLARS-DQN), ``r_in/<action>`` (r_η(s_t, a), before the weight w).

The default blueprint has one tab per episode: the map view with the path, and beside it the Q,
r_in and reward plots and the text log. Every episode restarts the ``step`` timeline at 0, so the
tabs share one time cursor.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import torch

from clars.envs.gridpath import ACTION_NAMES, AGENT, GOAL, MOVES, PALETTE, VecGridPath, render_rgb
from clars.envs.mapfile import read_tasks, tasks_path
from clars.errors import ClarsError
from clars.io import atomic_path
from clars.tools.evaluate import load_eval_map, load_intrinsic, load_policy, random_tasks
from clars.training.greedy import run_greedy
from clars.training.nets import labels_on_map
from clars.training.rundir import MODEL
from clars.training.setup import rewards_of

APPLICATION_ID = "clars"
# One colour per action, the same in the Q and r_in plots (matplotlib's tab10 blue, orange, green, red).
ACTION_COLORS = np.array([[31, 119, 180], [255, 127, 14], [44, 160, 44], [214, 39, 40]], dtype=np.uint8)


class RecordingError(ClarsError):
    """A recording that cannot be written or read."""


def episode_tasks(blocked: np.ndarray, map_file: Path, episodes: int, seed: int) -> np.ndarray:
    """The first ``episodes`` tasks of the map's own task set or, for a map without one,
    ``episodes`` random tasks drawn with ``seed``."""
    own = tasks_path(map_file)
    if own.exists():
        return read_tasks(own, blocked)[:episodes]
    return random_tasks(blocked, episodes, seed)


def _cell_xy(cells: np.ndarray) -> np.ndarray:
    """Cell centres (row, col) → 2D view coordinates (x = col + 0.5, y = row + 0.5)."""
    cells = np.asarray(cells, np.float32).reshape(-1, 2)
    return cells[:, ::-1] + 0.5


def _step_rewards(blocked, path: np.ndarray, goal, actions: np.ndarray, rewards) -> np.ndarray:
    """The extrinsic reward of each move, from the environment's own transition (every step of the
    episode is one copy of a `VecGridPath`, so nothing here re-implements the reward)."""
    env = VecGridPath(blocked, len(actions), rng=None, rewards=rewards, auto_reset=False)
    env.set_tasks(path[:-1], np.broadcast_to(goal, (len(actions), 2)))
    step = env.step(actions)
    assert np.array_equal(step.next_agent, path[1:]), "replayed moves differ from the greedy rollout"
    return step.reward


def _intrinsic(r_eta, blocked, path: np.ndarray, goal) -> np.ndarray:
    """r_η(s_t, ·) at every state the agent acted from, (T, 4)."""
    labels = labels_on_map(blocked, path[:-1], goal)
    with torch.inference_mode():
        return r_eta(labels).numpy()


def _outcome(success: bool, collided: bool, length: int) -> str:
    if success:
        return f"reached the goal in {length} steps"
    if collided:
        return f"collided after {length} steps"
    return f"timed out after {length} steps"


def blueprint(episodes: list[dict], size: tuple[int, int], has_r_in: bool):
    """One tab per episode: the map with the path (left), Q / r_in / reward plots and the log (right)."""
    import rerun.blueprint as rrb

    height, width = size
    tabs = []
    for k, ep in enumerate(episodes):
        root = f"/episode_{k}"
        plots = [rrb.TimeSeriesView(origin=f"{root}/q", name="Q(s, a)")]
        if has_r_in:
            plots.append(rrb.TimeSeriesView(origin=f"{root}/r_in", name="r_in(s, a)"))
        plots += [rrb.TimeSeriesView(origin=f"{root}/reward", name="reward"),
                  rrb.TextLogView(origin=f"{root}/log", name="steps")]
        tabs.append(rrb.Horizontal(
            rrb.Spatial2DView(origin=f"{root}/world", name="map",
                              visual_bounds=rrb.VisualBounds2D(x_range=[0, width], y_range=[0, height])),
            rrb.Vertical(*plots),
            column_shares=[3, 2],
            name=f"episode {k}: {'success' if ep['success'] else 'failure'}",
        ))
    return rrb.Blueprint(rrb.Tabs(*tabs, active_tab=0),
                         rrb.TimePanel(timeline="step", play_state="playing", fps=4, loop_mode="all"))


def _log_episode(rec, k: int, blocked, start, goal, path, q, r_in, actions, step_rewards, outcome: str):
    import rerun as rr

    root = f"episode_{k}"
    T = len(actions)
    labels = blocked.astype(np.int8)
    labels[goal[0], goal[1]] = GOAL
    rec.log(f"{root}/world/map", rr.Image(render_rgb(labels, cell=1)), static=True)
    rec.log(f"{root}/world/start", rr.Points2D(_cell_xy(start), radii=0.2, colors=[90, 90, 90], labels="start"),
            static=True)
    rec.log(f"{root}/world/goal", rr.Points2D(_cell_xy(goal), radii=0.35, colors=PALETTE[GOAL], labels="goal"),
            static=True)

    xy = _cell_xy(path)
    for t in range(T + 1):
        rec.set_time("step", sequence=t)
        rec.log(f"{root}/world/agent", rr.Points2D(xy[t], radii=0.35, colors=PALETTE[AGENT]))
        rec.log(f"{root}/world/path", rr.LineStrips2D([xy[: t + 1]], radii=0.08, colors=PALETTE[AGENT]))
        if t < T:
            a = int(actions[t])
            rec.log(f"{root}/world/action", rr.Arrows2D(origins=xy[t], vectors=0.8 * MOVES[a, ::-1],
                                                         colors=ACTION_COLORS[a], labels=ACTION_NAMES[a]))
            rec.log(f"{root}/log", rr.TextLog(f"step {t}: {ACTION_NAMES[a]}, reward {step_rewards[t]:+.3f}"))
        else:
            rec.log(f"{root}/log", rr.TextLog(outcome, level="INFO"))

    groups = [("q", q)] + ([("r_in", r_in)] if r_in is not None else [])
    for group, values in groups:
        for a, name in enumerate(ACTION_NAMES):
            _series(rec, f"{root}/{group}/{name}", values[:, a], ACTION_COLORS[a], name)
    _series(rec, f"{root}/reward", step_rewards, [100, 100, 100], "r_ex")


def _series(rec, entity: str, values: np.ndarray, color, name: str):
    """A scalar series over steps 0 … T-1, sent as one column instead of one log call per step."""
    import rerun as rr

    rec.log(entity, rr.SeriesLines(colors=color, names=name), static=True)
    rec.send_columns(entity, indexes=[rr.TimeColumn("step", sequence=np.arange(len(values)))],
                     columns=rr.Scalars.columns(scalars=np.asarray(values, np.float64)))


def record(checkpoint_dir, map, episodes: int, seed: int, out_path) -> list[dict]:  # noqa: A002
    """Write a rerun recording of ``episodes`` greedy episodes of a finished run on a map.

    The tasks are the first ``episodes`` of the map's own task set (or seeded random ones for a map
    without one). The file is written atomically; returns one dict per episode (start, goal,
    optimal_length, success, collided, length).
    """
    import rerun as rr

    out_path = Path(out_path)
    if out_path.suffix != ".rrd":
        raise RecordingError(f"{out_path}: a rerun recording must end in .rrd")
    if episodes < 1:
        raise RecordingError(f"{out_path}: --episodes is {episodes}, it must be at least 1")
    q_net, summary = load_policy(checkpoint_dir)
    r_eta = load_intrinsic(checkpoint_dir)
    cfg = summary["config"]
    name, blocked, map_file = load_eval_map(map, q_net.height, Path(checkpoint_dir) / MODEL)
    tasks = episode_tasks(blocked, map_file, episodes, seed)
    rewards = rewards_of(cfg)
    rollouts = run_greedy(q_net, blocked, tasks[:, 0:2], tasks[:, 2:4], int(cfg["max_steps"]), rewards,
                          keep_steps=True)

    results = []
    for k, (sr, sc, gr, gc, optimal) in enumerate(tasks.tolist()):
        results.append({"start": [sr, sc], "goal": [gr, gc], "optimal_length": optimal,
                        "success": bool(rollouts.success[k]), "collided": bool(rollouts.collided[k]),
                        "length": int(rollouts.length[k])})

    rec = rr.RecordingStream(APPLICATION_ID)
    rec.set_log_time_enabled(False)  # the step timeline is the only one that means something here
    with atomic_path(out_path) as tmp:
        rec.save(tmp, default_blueprint=blueprint(results, blocked.shape, r_eta is not None))
        try:
            rec.send_recording_name(f"{summary.get('method', 'run')} seed {summary.get('seed', '?')} on {name}")
            for k, ep in enumerate(results):
                path, q = rollouts.paths[k], rollouts.q_values[k]
                actions = q.argmax(1)
                goal = np.array(ep["goal"])
                _log_episode(rec, k, blocked, np.array(ep["start"]), goal, path, q,
                             _intrinsic(r_eta, blocked, path, goal) if r_eta is not None else None, actions,
                             _step_rewards(blocked, path, goal, actions, rewards),
                             _outcome(ep["success"], ep["collided"], ep["length"]))
            rec.flush()
        finally:
            rec.disconnect()  # closes the file and writes its footer before it gets its final name
    return results


def check_recording(path) -> None:
    """Raise RecordingError unless ``path`` is a readable rerun recording with a recording store."""
    from rerun.chunk import RrdReader

    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such recording")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # rerun warns about footer-less files before failing on them
            recordings = RrdReader(path).recordings()
    except Exception as err:  # rerun raises RuntimeError or ValueError for anything it cannot decode
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise RecordingError(f"{path}: not a readable rerun recording ({reason})") from None
    if not recordings:
        raise RecordingError(f"{path}: holds no recording (only blueprints)")


def has_display() -> bool:
    """Whether a native viewer window can open: always on macOS and Windows, on Linux only with an
    X11 or Wayland display (an SSH session or a cluster node usually has neither)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def viewer_command(path) -> list[str]:
    """The rerun-sdk's bundled viewer: the ``rerun`` executable beside this Python, else the same
    binary through ``python -m rerun_cli``."""
    exe = shutil.which("rerun", path=str(Path(sys.executable).parent))
    return [exe, str(path)] if exe else [sys.executable, "-m", "rerun_cli", str(path)]


def how_to_open(path) -> str:
    """Where else to look at a recording: a machine with a display, or a browser."""
    return (f"copy {path} to a machine with a display and run `rerun {path}` there (pip install rerun-sdk==0.41.0), "
            f"or run `rerun --web-viewer {path}` here and open the printed address in a browser "
            f"(over ssh, forward ports 9090 and 9876)")


def cli_record(args):
    results = record(args.checkpoint, args.map, args.episodes, args.seed, args.out)
    reached = sum(ep["success"] for ep in results)
    print(f"{args.out}: {len(results)} episodes, {reached} reached the goal; open it with `clars replay {args.out}`")


def cli_replay(args):
    check_recording(args.path)
    if not has_display():
        print(f"no display to open the rerun viewer on: {how_to_open(args.path)}")
        return
    status = subprocess.call(viewer_command(args.path))
    if status not in (0, 130):  # 130: the user closed it with Ctrl-C
        raise RecordingError(f"{args.path}: the rerun viewer exited with status {status}; {how_to_open(args.path)}")
