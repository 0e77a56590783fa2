"""The paper's Figures 2-4 and six of ours, from a results folder, each as PNG and PDF.

    python workflow/scripts/figures.py fig2_rewards --results results --config results/config.yaml --out paper_figures

Every curve is drawn against environment steps (summed over the ``n_envs`` copies of the map),
the clock training runs on: the seeds of one configuration end after different numbers of
episodes, so the same episode number falls at different moments of their training. A seed's
curve is its per-episode value smoothed by a trailing moving average of ``smoothing_window``
episodes, placed at each episode's end (``env_steps``) and interpolated linearly onto a grid of
environment steps that every seed covers; the figure shows the mean over seeds with a band of
its 95% Student-t interval at every step (`stats.mean_interval`, as in the tables and CLAIMS.md;
with one seed, no band). Reward curves show r_ex, the environment's reward alone, so that methods
shaping their reward differently are compared on the same scale (``fig2_rewards_total`` shows the
reward each method trained on).

Each figure is built by its own function, which returns the matplotlib Figure (`DRAW`); `draw`
saves it, so that the tests can look at the Figure itself.

A curriculum run trains on easier maps before the training map. Its curve is dotted or dashed while
its seeds train on an earlier stage's map and solid on the last one; a seed's moving average starts
afresh at each of its stage changes, and while its seeds train on different maps the figure draws
each seed thinly instead of a mean across maps. A tick on the x-axis marks each stage change of
each seed. ``fig_on_train_map`` instead counts a curriculum run's steps from its first episode on
the training map, so that its seeds are aligned there.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import stats  # noqa: E402
from analysis import Results, ResultsError, moving_average  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.ticker import EngFormatter  # noqa: E402
from pipeline import (  # noqa: E402
    ABLATION_LABELS,
    FIGURES,
    LABELS,
    ablation_runs,
    compared_runs,
    main_runs,
    sensitivity_runs,
    tasks_file,
    unseen_layouts,
    weight_tag,
)

from clars.envs.gridpath import MOVES  # noqa: E402
from clars.io import atomic_path, metrics_path  # noqa: E402

CURVE_POINTS = 400  # grid points per curve: enough for the eye
N_TRAJECTORIES = 3  # example tasks per panel of fig_trajectories
COLORS = dict(zip(LABELS, plt.get_cmap("tab10").colors, strict=False))  # one colour per method, in every figure
# Line styles of a curriculum run's curve while some seed is still on stage 1, 2, ... (the last stage is solid).
STAGE_DASHES = [":", "--", "-."]
MAP_COLORS = ListedColormap(["white", "0.62"])  # a map as a background: free cells white, obstacles grey
# Saved without the creation date and software version, so the same data gives the same file.
METADATA = {"png": {"Software": None}, "pdf": {"CreationDate": None, "Producer": None, "Creator": None}}


def save(fig, out_dir, name: str) -> list[Path]:
    """``<name>.png`` and ``<name>.pdf`` in ``out_dir``, each written atomically."""
    paths = []
    for ext in ("png", "pdf"):
        path = Path(out_dir) / f"{name}.{ext}"
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=ext, dpi=150, bbox_inches="tight", metadata=METADATA[ext])
        paths.append(path)
    plt.close(fig)
    return paths


# ---- curves against environment steps ------------------------------------------------------------


def episode_curve(columns: dict, key: str, window: int, transform=None) -> tuple[np.ndarray, np.ndarray]:
    """One seed's ``(env_steps, value)``: ``key`` of every episode that has it, smoothed by a trailing
    mean over ``window`` of those episodes, at the step the episode ended. The mean starts afresh
    at a curriculum stage change, so that no point averages two maps. Copies that finish in the
    same step share it; the curve keeps the last of them, the mean as it stood after that step."""
    steps, values = columns["env_steps"], columns[key]
    stage = columns.get("stage", np.ones_like(steps))  # without a stage column: one map
    has = ~np.isnan(values)
    steps, values, stage = steps[has], values[has], stage[has]
    if not len(steps):
        return steps, values
    if transform is not None:
        values = transform(values)
    starts = [0, *np.flatnonzero(stage[1:] != stage[:-1]) + 1, len(values)]
    values = np.concatenate([moving_average(values[a:b], window) for a, b in zip(starts[:-1], starts[1:], strict=True)])
    last_at_step = np.append(steps[1:] != steps[:-1], True)
    return steps[last_at_step], values[last_at_step]


def common_grid(curves: list, points: int = CURVE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """``(grid, values)``: ``points`` environment steps from the latest first point of the seeds'
    curves to the earliest last one (the span every seed covers), and each curve linearly
    interpolated there, (n_seeds, points)."""
    start, end = max(x[0] for x, _ in curves), min(x[-1] for x, _ in curves)
    if end < start:
        raise ValueError(f"the seeds' curves do not overlap: one starts at {start} steps, another ends at {end}")
    grid = np.linspace(start, end, points) if end > start else np.array([float(start)])
    return grid, np.stack([np.interp(grid, x, y) for x, y in curves])


def band(curves: np.ndarray):
    """``(mean, lo, hi)`` of (n_seeds, T) curves: the mean over seeds and, at every point, its 95%
    Student-t interval (nan with one seed)."""
    return stats.mean_interval(curves.T)  # stats wants the seeds on the last axis


def seed_curves(res: Results, run_id: str, key: str, window: int, transform=None):
    """``common_grid`` of the run's seeds' `episode_curve`; a seed without a single value is an error."""
    curves = []
    for seed in res.seeds:
        curve = episode_curve(res.metrics(run_id, seed), key, window, transform)
        if not len(curve[0]):
            raise ResultsError(f"{metrics_path(res.run_dir(run_id, seed))}: no episode has {key}")
        curves.append(curve)
    return run_grid(res, run_id, curves)


def run_grid(res: Results, run_id: str, curves: list):
    """`common_grid` of one run's seed curves; seeds that do not overlap are a ResultsError naming the run."""
    try:
        return common_grid(curves)
    except ValueError as err:
        raise ResultsError(f"{res.root}/runs/{run_id}: {err}") from None


def clipped_band(curves: np.ndarray, bounds: tuple[float, float] | None):
    """`band`, its interval cut to ``bounds``, the values the quantity can take (None: no cut)."""
    mean, lo, hi = band(curves)
    if bounds is not None:
        lo, hi = np.clip(lo, *bounds), np.clip(hi, *bounds)
    return mean, lo, hi


def plot_band(ax, grid, curves, color, label, bounds):
    """The mean of (seeds, points) ``curves`` as one line, with its `clipped_band` (none with one seed)."""
    mean, lo, hi = clipped_band(curves, bounds)
    if len(curves) > 1:
        ax.fill_between(grid, lo, hi, color=color, alpha=0.2, lw=0)
    ax.plot(grid, mean, color=color, lw=1.4, label=label)


def stage_changes(res: Results, run_id: str) -> list[np.ndarray]:
    """Per seed, the environment steps at which it moved to its next curriculum stage (summary.json)."""
    return [np.array([change["env_steps"] for change in res.summary(run_id, seed).get("stage_changes", [])])
            for seed in res.seeds]


def seed_stages(changes: list[np.ndarray], grid: np.ndarray) -> np.ndarray:
    """(seeds, grid points): the curriculum stage (0-based) each seed trains on at each grid step. A
    seed is on stage k after its k-th change: the episode that ended at the change step was still on
    the old map."""
    return np.array([np.searchsorted(np.sort(c), grid, side="left") for c in changes])


def segments(labels: np.ndarray) -> list[tuple[int, slice]]:
    """The maximal runs of equal ``labels`` as ``(label, slice)``; each slice reaches one point into
    the next run, so that the drawn pieces of a curve join."""
    edges = np.flatnonzero(labels[1:] != labels[:-1]) + 1
    starts, stops = [0, *edges], [*edges, len(labels)]
    return [(int(labels[a]), slice(a, min(b + 1, len(labels)))) for a, b in zip(starts, stops, strict=True)]


def stage_style(stage: int, n_stages: int):
    return "-" if stage == n_stages - 1 else STAGE_DASHES[stage % len(STAGE_DASHES)]


def stage_key(name: str, with_plain: bool = False) -> str:
    """The legend key of a curriculum stage's line style; ``with_plain``: the last stage's solid
    line is also that of every run without a curriculum, so one key says both."""
    return f"curriculum: on {name}" + (" (and every run without a curriculum)" if with_plain else "")


def plot_runs(ax, res: Results, runs: list, key: str = "return_ex", transform=None, window: int | None = None,
              bounds: tuple[float, float] | None = None):
    """One mean curve with its band per ``(label, run, color)``, against environment steps; a
    curriculum run's curve by stage, and its seeds' stage changes as ticks (module docstring).
    ``window``: episodes of the moving average (``smoothing_window`` unless given); ``bounds``: the
    values the quantity can take, to which a band is cut."""
    window = int(res.config["smoothing_window"]) if window is None else window
    stages = res.config["curriculum_stages"]
    any_curriculum = any_plain = any_mixed = False
    for label, run, color in runs:
        grid, curves = seed_curves(res, run.id, key, window, transform)
        if not run.has_curriculum:
            any_plain = True
            plot_band(ax, grid, curves, color, label, bounds)
        else:
            mean, lo, hi = clipped_band(curves, bounds)
            any_curriculum = True
            changes = stage_changes(res, run.id)
            on = seed_stages(changes, grid)  # (seeds, points): the stage each seed trains on
            same = np.all(on == on[0], axis=0)
            for stage, part in segments(np.where(same, on[0], -1)):
                if stage >= 0:  # every seed on one map: their mean and its band
                    if len(curves) > 1:
                        ax.fill_between(grid[part], lo[part], hi[part], color=color, alpha=0.2, lw=0)
                    ax.plot(grid[part], mean[part], color=color, lw=1.4, ls=stage_style(stage, len(stages)))
                    continue
                any_mixed = True  # seeds on different maps: each seed alone, no mean across maps
                for curve, seed_on in zip(curves, on, strict=True):
                    for own, piece in segments(seed_on[part]):
                        at = np.arange(len(grid))[part][piece]
                        ax.plot(grid[at], curve[at], color=color, lw=0.7, alpha=0.7, ls=stage_style(own, len(stages)))
            ax.plot([], [], color=color, lw=1.4, label=label)  # its legend entry: the colour
            ticks = np.concatenate(changes)
            ax.plot(ticks, np.zeros_like(ticks), ls="none", marker="|", ms=12, mew=1.5, color=color,
                    transform=ax.get_xaxis_transform(), clip_on=False)
    # Legend entries for the maps, the line styles and the ticks, in grey: they hold for every colour.
    if any_curriculum:
        for stage, name in enumerate(stages):
            label = stage_key(name, with_plain=any_plain and stage == len(stages) - 1)
            ax.plot([], [], color="0.35", lw=1.4, ls=stage_style(stage, len(stages)), label=label)
        if any_mixed:
            ax.plot([], [], color="0.35", lw=0.7, alpha=0.7, label="curriculum: one seed each, while seeds are on "
                                                                    "different maps (no mean across maps)")
        ax.plot([], [], ls="none", marker="|", ms=10, mew=1.5, color="0.35", label="curriculum: a seed's stage change")
    ax.set_xlabel(f"environment steps (sum over the {res.config['n_envs']} copies)")
    ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    ax.grid(alpha=0.3)


def _ylabel(res: Results, key: str = "return_ex") -> str:
    what = {"return_ex": "episode return r_ex", "return_total": "episode return r_ex + shaping"}[key]
    return f"{what}\n(moving average, {res.config['smoothing_window']} episodes)"


def _subtitle(res: Results) -> str:
    n = len(res.seeds)
    return f"mean and 95% t band over {n} seeds" if n > 1 else "1 seed: no band, an interval needs 2"


def main_curves(config: dict) -> list:
    """``plot_runs``' (label, run, colour) for the main comparison and the reference methods, IDDQN's
    label with its weight."""
    labels = dict(LABELS, iddqn=f"IDDQN (w = {weight_tag(config['iddqn_weight'])})")
    return [(labels[m], run, COLORS[m]) for m, run in compared_runs(config).items()]


def return_bounds(res: Results, key: str = "return_ex"):
    """The values an episode's extrinsic return can take: from a collision after max_steps − 1 step
    penalties to the goal reward (None for a shaped return, whose shaping has no fixed range)."""
    cfg = res.config
    if key != "return_ex":
        return None
    return (-(cfg["collision_penalty"] + cfg["step_penalty"] * (cfg["max_steps"] - 1)), cfg["goal_reward"])


def fig2(res: Results, key: str = "return_ex"):
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    plot_runs(ax, res, main_curves(res.config), key, bounds=return_bounds(res, key))
    ax.set_ylabel(_ylabel(res, key))
    reward = {"return_ex": "extrinsic reward", "return_total": "reward with each method's shaping"}[key]
    references = [LABELS[m] for m in res.config["reference_methods"]]
    shown = ", the baselines and " + ", ".join(references) if references else " and the baselines"
    ax.set_title(f"Figure 2. Training {reward}, CLARS-DQN{shown} ({_subtitle(res)})", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def fig3(res: Results):
    sens = sensitivity_runs(res.config)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    cmap = plt.get_cmap("viridis")
    for ax, (method, title) in zip(axes, (("ars_dqn", "(a) ARS-DQN"), ("iddqn", "(b) IDDQN")), strict=True):
        by_w = sens[method]
        colors = [cmap(i / max(len(by_w) - 1, 1) * 0.85) for i in range(len(by_w))]
        plot_runs(ax, res, [(f"w = {weight_tag(w)}", run, c) for (w, run), c in zip(by_w.items(), colors, strict=True)],
                  bounds=return_bounds(res))
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel(_ylabel(res))
    fig.suptitle(f"Figure 3. Training reward on {res.config['train_map']} under different weights w of the shaping "
                 f"term ({_subtitle(res)})", fontsize=9)
    return fig


def fig4(res: Results):
    abl = ablation_runs(res.config)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharey=True)
    ablations = (("no_ars", "a", "tab:olive"), ("no_per", "b", "tab:cyan"), ("no_cl", "c", "tab:brown"))
    for ax, (role, letter, color) in zip(axes, ablations, strict=True):
        plot_runs(ax, res, [(ABLATION_LABELS["full"], abl["full"], COLORS["clars_dqn"]),
                            (ABLATION_LABELS[role], abl[role], color)], bounds=return_bounds(res))
        ax.set_title(f"({letter}) without {role.removeprefix('no_').upper()}", fontsize=9)
    axes[0].set_ylabel(_ylabel(res))
    legend = {}  # one legend for the three panels: each label once, the runs before the line styles' keys
    for ax in axes:
        handles, labels = ax.get_legend_handles_labels()
        legend.update(zip(labels, handles, strict=True))
    last_stage = res.config["curriculum_stages"][-1]
    if stage_key(last_stage, with_plain=True) in legend:  # panel (c)'s key holds the others' too
        legend.pop(stage_key(last_stage), None)
    labels = sorted(legend, key=lambda label: label.startswith("curriculum: "))
    fig.legend([legend[label] for label in labels], labels, fontsize=7, loc="upper center",
               bbox_to_anchor=(0.5, 0.0), ncol=4)
    fig.suptitle(f"Figure 4. Ablations: CLARS-DQN without ARS, PER or CL ({_subtitle(res)})", fontsize=9)
    return fig


def fig_greedy_success(res: Results):
    """The greedy policy's success rate on the training map during training, for every method of the
    main comparison (CLARS-DQN too is measured on the training map, whichever map it trains on)."""
    cfg = res.config
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    plot_runs(ax, res, main_curves(cfg), "greedy_success_rate", window=1, bounds=(0.0, 1.0))
    ax.set_ylim(-0.02, 1.02)
    ax.set_ylabel(f"greedy success rate on {cfg['train_map']}\n(its first {cfg['eval_tasks']} fixed tasks)")
    ax.set_title(f"Greedy success rate on {cfg['train_map']} during training, measured every "
                 f"{cfg['eval_every']} environment steps ({_subtitle(res)})", fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def fig_on_train_map(res: Results):
    """The greedy success rate on the training map against the steps each run has trained on that map:
    a curriculum run counted from its first episode there, so its seeds are aligned on one map and
    the curve says what the easier maps gave it a head start of, against what they cost (Figure 2's
    steps). A seed that never reached the training map is left out, and its label says so."""
    cfg = res.config
    train_map, n = cfg["train_map"], len(res.seeds)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for label, run, color in main_curves(cfg):
        curves = []
        for seed in res.seeds:
            entry = res.train_map_entry(run, seed)
            if entry is not None:
                steps, rate = episode_curve(res.metrics(run.id, seed), "greedy_success_rate", window=1)
                on = steps >= entry
                if on.any():  # an entry after the last evaluation leaves nothing to draw on the map
                    curves.append((steps[on] - entry, rate[on]))
        if len(curves) < n:
            label += f" ({len(curves)} of {n} seeds reached {train_map})"
        if not curves:
            ax.plot([], [], color=color, lw=1.4, label=label)
            continue
        plot_band(ax, *run_grid(res, run.id, curves), color, label, bounds=(0.0, 1.0))
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(f"environment steps on {train_map} (sum over the {cfg['n_envs']} copies), a curriculum run's "
                  f"counted from its first episode there")
    ax.xaxis.set_major_formatter(EngFormatter(sep=""))
    ax.grid(alpha=0.3)
    ax.set_ylabel(f"greedy success rate on {train_map}\n(its first {cfg['eval_tasks']} fixed tasks)")
    ax.set_title(f"Greedy success rate on {train_map} against the steps trained on {train_map}\n(a curriculum's "
                 f"steps on its easier maps left out, which Figure 2 counts; {_subtitle(res)}, cut to [0, 1])",
                 fontsize=9)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    return fig


def fig_w_r_in(res: Results):
    """The scale of the learned shaping term w·r_in over training, at each w (the paper's claim:
    r_η adapts so that w·R_η stays about the same whatever w): its signed episode mean, and how far
    it re-ranks a state's moves (w times r's spread over them, against the step penalty) where the
    runs log that, else the mean's magnitude."""
    by_w = sensitivity_runs(res.config)["ars_dqn"]
    cmap = plt.get_cmap("viridis")
    runs = [(f"w = {weight_tag(w)}", run, cmap(i / max(len(by_w) - 1, 1) * 0.85))
            for i, (w, run) in enumerate(by_w.items())]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")  # keeps (b)'s label off (a)
    window = res.config["smoothing_window"]
    plot_runs(axes[0], res, runs, "w_r_in")
    axes[0].set_ylabel(f"episode mean of w·r_in\n(moving average, {window} episodes)")
    axes[0].set_title("(a) signed", fontsize=9)
    if all(res.logged(run.id, "w_r_spread") for _, run, _ in runs):
        plot_runs(axes[1], res, runs, "w_r_spread", bounds=(0.0, np.inf))
        step_penalty = res.config["step_penalty"]
        axes[1].axhline(step_penalty, color="0.4", ls="--", lw=0.9, label=f"step penalty λ3 = {step_penalty:g}")
        axes[1].set_ylabel(f"w · std of r over the 4 moves,\nmean over the episode's states\n"
                           f"(moving average, {window} episodes)")  # three lines: two overran the axes' height
        axes[1].set_title("(b) how far the shaping re-ranks a state's moves (band cut off at 0)", fontsize=9)
    else:  # runs made before r's spread was logged
        plot_runs(axes[1], res, runs, "w_r_in", transform=np.abs)
        axes[1].set_title("(b) magnitude (band cut off at 0)", fontsize=9)
        axes[1].set_ylabel(f"|episode mean of w·r_in|\n(moving average, {window} episodes)")
    axes[1].set_ylim(bottom=0)  # a magnitude is never negative: the t band below 0 is cut off
    for ax in axes:
        ax.legend(fontsize=7)
    fig.suptitle(f"Shaping term w·r_in of ARS-DQN over training on {res.config['train_map']} ({_subtitle(res)})",
                 fontsize=9)
    return fig


# ---- maps --------------------------------------------------------------------------------------------


def _layout(name: str):
    from clars.envs.mapfile import load_map, read_tasks

    _, blocked = load_map(name)
    return blocked, read_tasks(tasks_file(name), blocked)


def intrinsic_grid(r_eta, blocked: np.ndarray, goal) -> np.ndarray:
    """r_η(s, a) for every free cell s ≠ goal as the agent's position, the goal fixed: (4, H, W),
    nan on obstacles and the goal."""
    import torch

    from clars.training.nets import labels_on_map

    free = np.argwhere(~blocked)
    free = free[~np.all(free == np.asarray(goal), axis=1)]
    labels = labels_on_map(blocked, free, goal)
    with torch.inference_mode():
        values = r_eta(labels).numpy()
    grid = np.full((4, *blocked.shape), np.nan)
    grid[:, free[:, 0], free[:, 1]] = values.T
    return grid


def preferred_moves(grid: np.ndarray):
    """From `intrinsic_grid`'s (4, H, W): the spread max − min over the actions at every cell (nan
    where there is no value), and the cells ``(rows, cols)`` with a spread above zero with the
    action of the largest value there."""
    cells = ~np.isnan(grid).any(axis=0)
    values = grid[:, cells]  # (4, n cells): only where there are values, so no all-nan slices
    spread = np.full(grid.shape[1:], np.nan)
    spread[cells] = values.max(axis=0) - values.min(axis=0)
    rows, cols = np.nonzero(cells)
    prefers = spread[rows, cols] > 0  # four equal values prefer nothing: no arrow
    return spread, rows[prefers], cols[prefers], values.argmax(axis=0)[prefers]


def fig_intrinsic_reward(res: Results):
    """What the learned intrinsic reward prefers where: for each ARS run (first seed), with the goal
    fixed and the agent at every free cell, an arrow for the move of the largest w·r_η(s, a) over
    the spread max − min of w·r_η(s, ·) there, i.e. how strongly it prefers that move."""
    from clars.tools.evaluate import load_intrinsic

    cfg, seed = res.config, res.seeds[0]
    rows = [(f"CLARS-DQN (w = {weight_tag(cfg['ars_weight'])})", ablation_runs(cfg)["full"], cfg["ars_weight"])]
    rows += [(f"ARS-DQN (w = {weight_tag(w)})", run, w) for w, run in sensitivity_runs(cfg)["ars_dqn"].items()]
    blocked, tasks = _layout(cfg["train_map"])
    goal = tasks[0, 2:4]
    fig, axes = plt.subplots(1, len(rows), figsize=(3.4 * len(rows), 4.4), squeeze=False)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.62")  # obstacles (and the goal) grey, as in the other maps
    # rounded: CPU models' float kernels differ in the last bits of r_η, and the PDF keeps them
    shown = [preferred_moves(np.round(w * intrinsic_grid(load_intrinsic(res.run_dir(run.id, seed)), blocked, goal), 5))
             for _, run, w in rows]
    top = max(float(np.nanmax(spread)) for spread, *_ in shown) or 1e-5  # one colour scale for every panel
    for (label, _, _), ax, (spread, rr, cc, action) in zip(rows, axes[0], shown, strict=True):
        same_everywhere = len(set(action.tolist())) <= 1  # a preference per action, not a reward of the state
        image = ax.imshow(spread, cmap=cmap, vmin=0, vmax=top)
        move = MOVES[action]
        # angles="xy": (u, v) are (column, row) steps in data coordinates, and rows grow downwards here
        ax.quiver(cc, rr, move[:, 1], move[:, 0], angles="xy", scale_units="xy", scale=1 / 0.7, pivot="middle",
                  width=0.012, headwidth=3.5, headlength=3.5, headaxislength=3, color="white", edgecolor="k",
                  linewidth=0.5)
        ax.plot(goal[1], goal[0], marker="*", color="gold", ms=13, mec="k")
        ax.set_title(label + ("\n(the same move everywhere)" if same_everywhere else ""), fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(image, ax=axes[0].tolist(), orientation="horizontal", shrink=0.5, pad=0.05,
                 label="max − min over the moves of w·r_η (one scale for every panel)")
    fig.suptitle(f"Learned intrinsic reward on {cfg['train_map']} (seed {seed}, trained {cfg['total_steps']:,} "
                 f"environment steps), goal ★ fixed, the agent at every free cell\narrow: the move w·r_η rewards "
                 "most; colour: by how much more than the move it rewards least; grey: obstacles",
                 fontsize=9, y=1.02)
    return fig


def evaluated_tasks(res: Results, runs: list, seed: int, layout: str) -> tuple[np.ndarray, np.ndarray]:
    """The tasks the runs were evaluated on in ``layout`` (start, goal, optimal length: one row each)
    and each run's greedy outcome on them, (runs, tasks), from the eval files."""
    evaluated = [res.eval(run.id, seed, layout)["tasks"] for run in runs]
    tasks = np.array([[*t["start"], *t["goal"], t["optimal_length"]] for t in evaluated[0]])
    return tasks, np.array([[t["success"] for t in each] for each in evaluated])


def example_tasks(tasks: np.ndarray, successes: np.ndarray, n: int = N_TRAJECTORIES) -> np.ndarray:
    """``n`` tasks on which the methods differ, in file order: ``successes`` (methods, tasks) are their
    greedy outcomes (the eval files'); first the tasks some but not all methods solve, the most
    evenly split first, then the longest optimal paths (the first of equals)."""
    solved = successes.sum(axis=0)
    split = np.minimum(solved, len(successes) - solved)  # 0 where every method agrees
    order = np.lexsort((np.arange(len(tasks)), -tasks[:, 4], -split))[:n]
    return tasks[np.sort(order)]


def draw_path(ax, path: np.ndarray, start, goal, color, offset: float, outcome: str, last_action: int | None):
    """One greedy episode over a map: ○ start, ★ goal, the visited cells joined by a line above
    them, and how a failed episode ended: × on the edge of the cell it tried to leave for an
    obstacle or off the map (a collision leaves the agent in place), □ where it ran out of steps.
    ``offset`` (in cells) keeps the paths of different tasks apart where they share cells."""
    ax.plot(start[1] + offset, start[0] + offset, "o", ms=7, mfc="white", mec=color, mew=1.8, zorder=3)
    ax.plot(goal[1], goal[0], "*", ms=12, color=color, mec="k", mew=0.6, zorder=3)
    ax.plot(path[:, 1] + offset, path[:, 0] + offset, "-", marker=".", ms=4, lw=1.8, color=color, zorder=4)
    end = path[-1] + offset
    if outcome == "collision":
        end = end + 0.5 * MOVES[last_action]
        ax.plot(end[1], end[0], "X", ms=8, color=color, mec="k", mew=0.6, zorder=5, clip_on=False)
    elif outcome == "timeout":
        ax.plot(end[1], end[0], "s", ms=7, mfc="none", mec=color, mew=1.8, zorder=5)


def fig_trajectories(res: Results):
    """Greedy paths of each main method (first seed) on each unseen layout, on its longest tasks."""
    from clars.tools.evaluate import load_policy
    from clars.training.greedy import run_greedy
    from clars.training.setup import rewards_of

    main, unseen, seed = main_runs(res.config), unseen_layouts(res.config), res.seeds[0]
    layouts = {layout: _layout(layout) for layout in unseen}
    fig, axes = plt.subplots(len(main), len(unseen), figsize=(2.7 * len(unseen), 2.9 * len(main)), squeeze=False,
                             layout="constrained")
    task_colors = plt.get_cmap("Set1").colors
    offsets = (np.arange(N_TRAJECTORIES) - (N_TRAJECTORIES - 1) / 2) * 0.2
    shown = {layout: example_tasks(*evaluated_tasks(res, list(main.values()), seed, layout)) for layout in unseen}
    for row, (method, run) in enumerate(main.items()):
        q_net, summary = load_policy(res.run_dir(run.id, seed))
        cfg = summary["config"]
        for col, (layout, (blocked, _)) in enumerate(layouts.items()):
            tasks = shown[layout]
            out = run_greedy(q_net, blocked, tasks[:, 0:2], tasks[:, 2:4], int(cfg["max_steps"]), rewards_of(cfg),
                             keep_steps=True)
            ax = axes[row, col]
            ax.imshow(blocked, cmap=MAP_COLORS, vmin=0, vmax=1, interpolation="nearest")
            for k, path in enumerate(out.paths):
                outcome = "success" if out.success[k] else "collision" if out.collided[k] else "timeout"
                last_action = int(out.q_values[k][-1].argmax()) if len(out.q_values[k]) else None
                draw_path(ax, path, tasks[k, 0:2], tasks[k, 2:4], task_colors[k % len(task_colors)], offsets[k],
                          outcome, last_action)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_xlabel(f"{int(out.success.sum())} of {len(tasks)} reached the goal", fontsize=9)
            if row == 0:
                ax.set_title(layout, fontsize=10)
            if col == 0:
                ax.set_ylabel(LABELS[method], fontsize=10)
    fig.suptitle(f"Greedy paths on the unseen layouts (seed {seed}, trained on {res.config['train_map']}): per "
                 f"layout the {N_TRAJECTORIES} tasks on which the methods' outcomes differ most (then the longest), "
                 "one colour each\n○ start, ★ goal, line: the cells visited; × a collision (on the edge the agent "
                 "ran into), □ out of steps; grey: obstacles", fontsize=10)
    return fig


DRAW = {  # figure name: the function that builds its Figure from a Results
    "fig2_rewards": fig2,
    "fig2_rewards_total": lambda res: fig2(res, "return_total"),
    "fig3_weight_sensitivity": fig3,
    "fig4_ablation": fig4,
    "fig_greedy_success": fig_greedy_success,
    "fig_on_train_map": fig_on_train_map,
    "fig_w_r_in": fig_w_r_in,
    "fig_intrinsic_reward": fig_intrinsic_reward,
    "fig_trajectories": fig_trajectories,
}
assert tuple(DRAW) == FIGURES, "pipeline.FIGURES (the Snakefile's list) and this module disagree"


def draw(name: str, res: Results, out_dir) -> list[Path]:
    """Builds figure ``name`` and saves it as ``<name>.png`` and ``<name>.pdf`` in ``out_dir``."""
    return save(DRAW[name](res), out_dir, name)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("figure", choices=FIGURES)
    parser.add_argument("--results", required=True, help="results folder (runs/, eval/)")
    parser.add_argument("--config", required=True, help="the folder's effective config (<results>/config.yaml)")
    parser.add_argument("--out", required=True, help="folder for the figure files")
    args = parser.parse_args(argv)
    for path in draw(args.figure, Results(args.results, args.config), args.out):
        print(path)


if __name__ == "__main__":
    main()
