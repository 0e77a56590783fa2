"""The paper's Figures 2-4 and three of ours, from a results folder, each as PNG and PDF.

    python workflow/scripts/figures.py fig2_rewards --results results --config results/config.yaml --out paper_figures

Reward curves are per-episode returns smoothed by a trailing moving average of
``smoothing_window`` episodes, then the mean over seeds with a 95% bootstrap band (`analysis`).
They show r_ex, the environment's reward alone, so that methods shaping their reward differently
are compared on the same scale (``fig2_rewards_total`` shows the reward each method trained on).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, never a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from analysis import BOOTSTRAP_SEED, Results, moving_average  # noqa: E402
from pipeline import (  # noqa: E402
    ABLATION_LABELS,
    BASELINES,
    FIGURES,
    LABELS,
    ablation_runs,
    main_runs,
    sensitivity_runs,
    tasks_file,
    unseen_layouts,
    weight_tag,
)

from clars.env import MOVES  # noqa: E402
from clars.io import atomic_path  # noqa: E402

CURVE_POINTS = 400  # points per curve: enough for the eye, and the bands stay cheap to bootstrap
N_TRAJECTORIES = 3  # example tasks per panel of fig_trajectories
COLORS = dict(zip([*BASELINES, "clars_dqn"], plt.get_cmap("tab10").colors, strict=False))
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


def band(curves: np.ndarray, n_boot: int, points: int = CURVE_POINTS):
    """``(x, mean, lo, hi)`` of (n_seeds, T) curves at up to ``points`` episodes (1-based x), the band
    a 95% bootstrap interval of the mean over seeds at each episode."""
    n, length = curves.shape
    cols = np.unique(np.linspace(0, length - 1, min(points, length)).round().astype(int))
    sub = curves[:, cols]
    idx = np.random.default_rng(BOOTSTRAP_SEED).integers(n, size=(n_boot, n))
    means = sub[idx].mean(axis=1)  # (n_boot, points)
    lo, hi = np.percentile(means, [2.5, 97.5], axis=0)
    return cols + 1, sub.mean(axis=0), lo, hi


def seed_curves(res: Results, run_id: str, key: str, transform=None) -> np.ndarray:
    """(n_seeds, T) smoothed per-episode ``key`` of a run, T the shortest run's episode count."""
    columns = [res.metrics(run_id, seed)[key] for seed in res.seeds]
    length = min(len(c) for c in columns)
    curves = np.stack([c[:length] for c in columns])
    if transform is not None:
        curves = transform(curves)
    return moving_average(np.nan_to_num(curves), int(res.config["smoothing_window"]))


def plot_runs(ax, res: Results, runs: list, key: str = "return_ex", transform=None, stage_changes=()):
    """One mean curve with its band per ``(label, run, color)``; for the runs in ``stage_changes``
    a dotted line at each seed's curriculum stage change."""
    for label, run, color in runs:
        x, mean, lo, hi = band(seed_curves(res, run.id, key, transform), res.n_boot)
        ax.plot(x, mean, color=color, lw=1.4, label=label)
        ax.fill_between(x, lo, hi, color=color, alpha=0.2, lw=0)
        if run.id in stage_changes:
            episodes = [c["episode"] for seed in res.seeds for c in res.summary(run.id, seed).get("stage_changes", [])]
            for i, episode in enumerate(episodes):
                ax.axvline(episode, color=color, ls=":", lw=0.9, alpha=0.7,
                           label=f"{label} stage change (per seed)" if i == 0 else None)
    ax.set_xlabel("training episode")
    ax.grid(alpha=0.3)


def _ylabel(res: Results, key: str = "return_ex") -> str:
    what = {"return_ex": "episode return r_ex", "return_total": "episode return r_ex + shaping"}[key]
    return f"{what}\n(moving average, {res.config['smoothing_window']} episodes)"


def _subtitle(res: Results) -> str:
    return f"mean and 95% bootstrap band over {len(res.seeds)} seeds"


def fig2(res: Results, out_dir, key: str = "return_ex", name: str = "fig2_rewards"):
    main = main_runs(res.config)
    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    plot_runs(ax, res, [(LABELS[m], run, COLORS[m]) for m, run in main.items()], key,
              stage_changes={main["clars_dqn"].id})
    ax.set_ylabel(_ylabel(res, key))
    ax.set_title(f"Figure 2. Training reward of CLARS-DQN and the baselines ({_subtitle(res)})", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    return save(fig, out_dir, name)


def fig3(res: Results, out_dir):
    sens = sensitivity_runs(res.config)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    cmap = plt.get_cmap("viridis")
    for ax, (method, title) in zip(axes, (("ars_dqn", "(a) ARS-DQN"), ("iddqn", "(b) IDDQN")), strict=True):
        by_w = sens[method]
        colors = [cmap(i / max(len(by_w) - 1, 1) * 0.85) for i in range(len(by_w))]
        plot_runs(ax, res, [(f"w = {weight_tag(w)}", run, c) for (w, run), c in zip(by_w.items(), colors, strict=True)])
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel(_ylabel(res))
    fig.suptitle(f"Figure 3. Reward under different weights w of the shaping term ({_subtitle(res)})", fontsize=9)
    return save(fig, out_dir, "fig3_weight_sensitivity")


def fig4(res: Results, out_dir):
    abl = ablation_runs(res.config)
    fig, axes = plt.subplots(1, 3, figsize=(14, 4), sharey=True)
    for ax, (role, letter) in zip(axes, (("no_ars", "a"), ("no_per", "b"), ("no_cl", "c")), strict=True):
        plot_runs(ax, res, [(ABLATION_LABELS["full"], abl["full"], COLORS["clars_dqn"]),
                            (ABLATION_LABELS[role], abl[role], "0.35")], stage_changes={abl["full"].id})
        ax.set_title(f"({letter}) without {role.removeprefix('no_').upper()}", fontsize=9)
        ax.legend(fontsize=7, loc="lower right")
    axes[0].set_ylabel(_ylabel(res))
    fig.suptitle(f"Figure 4. Ablations: CLARS-DQN without ARS, PER or CL ({_subtitle(res)})", fontsize=9)
    return save(fig, out_dir, "fig4_ablation")


def fig_w_r_in(res: Results, out_dir):
    """The scale of the learned shaping term w·r_in over training, at each w (the paper's claim:
    r_η adapts so that w·R_η stays about the same whatever w)."""
    by_w = sensitivity_runs(res.config)["ars_dqn"]
    cmap = plt.get_cmap("viridis")
    runs = [(f"w = {weight_tag(w)}", run, cmap(i / max(len(by_w) - 1, 1) * 0.85))
            for i, (w, run) in enumerate(by_w.items())]
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    plot_runs(axes[0], res, runs, "w_r_in")
    axes[0].set_ylabel("episode mean of w·r_in (moving average)")
    axes[0].set_title("(a) signed", fontsize=9)
    plot_runs(axes[1], res, runs, "w_r_in", transform=np.abs)
    axes[1].set_ylabel("|episode mean of w·r_in| (moving average)")
    axes[1].set_title("(b) magnitude", fontsize=9)
    for ax in axes:
        ax.legend(fontsize=7)
    fig.suptitle(f"Shaping term w·r_in of ARS-DQN over training ({_subtitle(res)})", fontsize=9)
    return save(fig, out_dir, "fig_w_r_in")


def _layout(name: str):
    from clars.mapfile import load_map, read_tasks

    _, blocked = load_map(name)
    return blocked, read_tasks(tasks_file(name), blocked)


def intrinsic_grid(r_eta, blocked: np.ndarray, goal) -> np.ndarray:
    """r_η(s, a) for every free cell s ≠ goal as the agent's position, the goal fixed: (4, H, W),
    nan on obstacles and the goal."""
    import torch

    from clars.nets import build_labels

    free = np.argwhere(~blocked)
    free = free[~np.all(free == np.asarray(goal), axis=1)]
    n = len(free)
    labels = build_labels(torch.from_numpy(blocked.astype(np.int8))[None], torch.zeros(n, dtype=torch.long),
                          torch.from_numpy(free), torch.from_numpy(np.tile(np.asarray(goal), (n, 1))))
    with torch.inference_mode():
        values = r_eta(labels).numpy()
    grid = np.full((4, *blocked.shape), np.nan)
    grid[:, free[:, 0], free[:, 1]] = values.T
    return grid


def fig_intrinsic_reward(res: Results, out_dir):
    """w·r_η(s, a) of the learned intrinsic reward over the training map, one row per ARS run
    (first seed), one panel per action, and the action r_η prefers as arrows."""
    from clars.evaluate import load_intrinsic

    cfg, seed = res.config, res.seeds[0]
    rows = [(f"CLARS-DQN (w = {weight_tag(cfg['ars_weight'])})", ablation_runs(cfg)["full"], cfg["ars_weight"])]
    rows += [(f"ARS-DQN (w = {weight_tag(w)})", run, w) for w, run in sensitivity_runs(cfg)["ars_dqn"].items()]
    blocked, tasks = _layout(cfg["train_map"])
    goal = tasks[0, 2:4]
    names = ("up", "down", "left", "right")
    fig, axes = plt.subplots(len(rows), 5, figsize=(13, 2.7 * len(rows)), squeeze=False)
    cmap = plt.get_cmap("RdBu_r").with_extremes(bad="0.15")
    for (label, run, w), row in zip(rows, axes, strict=True):
        grid = w * intrinsic_grid(load_intrinsic(res.run_dir(run.id, seed)), blocked, goal)
        scale = float(np.nanmax(np.abs(grid))) or 1.0
        for a, ax in enumerate(row[:4]):
            image = ax.imshow(grid[a], cmap=cmap, vmin=-scale, vmax=scale)
            ax.set_title(f"{label}: w·r_in, {names[a]}" if a == 0 else f"w·r_in, {names[a]}", fontsize=8)
        best = np.nanmax(grid, axis=0)
        row[4].imshow(best, cmap=cmap, vmin=-scale, vmax=scale)
        free = ~np.isnan(best)
        action = np.where(free, np.nanargmax(np.where(np.isnan(grid), -np.inf, grid), axis=0), 0)
        rr, cc = np.nonzero(free)
        move = MOVES[action[rr, cc]]
        # angles="uv": (u, v) is a direction on screen, so up (row − 1) is v = +1 although rows grow downwards
        row[4].quiver(cc, rr, move[:, 1], -move[:, 0], angles="uv", pivot="middle", scale_units="xy", scale=1.4,
                      width=0.006, headwidth=4, color="k")
        row[4].set_title("max over actions, and its action", fontsize=8)
        for ax in row:
            ax.plot(goal[1], goal[0], marker="*", color="gold", ms=11, mec="k")
            ax.set_xticks([])
            ax.set_yticks([])
        fig.colorbar(image, ax=row.tolist(), shrink=0.8)
    fig.suptitle(f"Learned intrinsic reward on {cfg['train_map']} (seed {seed}), goal ★ fixed, the agent at "
                 "every free cell; dark: obstacles", fontsize=9)
    return save(fig, out_dir, "fig_intrinsic_reward")


def example_tasks(tasks: np.ndarray, n: int = N_TRAJECTORIES) -> np.ndarray:
    """The ``n`` tasks with the longest optimal paths (the first of equals), in file order."""
    order = np.argsort(-tasks[:, 4], kind="stable")[:n]
    return tasks[np.sort(order)]


def fig_trajectories(res: Results, out_dir):
    """Greedy paths of each main method (first seed) on each unseen layout, on its longest tasks."""
    from clars.common import rewards_of
    from clars.evaluate import load_policy, run_greedy

    main, unseen, seed = main_runs(res.config), unseen_layouts(res.config), res.seeds[0]
    fig, axes = plt.subplots(len(main), len(unseen), figsize=(2.6 * len(unseen), 2.7 * len(main)), squeeze=False)
    task_colors = plt.get_cmap("Set1").colors
    for col, layout in enumerate(unseen):
        blocked, tasks = _layout(layout)
        tasks = example_tasks(tasks)
        for row, (method, run) in enumerate(main.items()):
            q_net, summary = load_policy(res.run_dir(run.id, seed))
            cfg = summary["config"]
            out = run_greedy(q_net, blocked, tasks[:, 0:2], tasks[:, 2:4], int(cfg["max_steps"]), rewards_of(cfg),
                             keep_steps=True)
            ax = axes[row, col]
            ax.imshow(blocked, cmap="Greys", vmin=0, vmax=1.4)
            for k, path in enumerate(out.paths):
                color = task_colors[k % len(task_colors)]
                ax.plot(path[:, 1], path[:, 0], color=color, lw=1.5, alpha=0.9)
                ax.plot(tasks[k, 1], tasks[k, 0], "o", color=color, ms=5, mec="k", mew=0.5)
                ax.plot(tasks[k, 3], tasks[k, 2], "*", color=color, ms=9, mec="k", mew=0.5)
                if not out.success[k]:
                    ax.plot(path[-1, 1], path[-1, 0], "x", color="k", ms=7, mew=2)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.text(0.02, 0.98, f"{int(out.success.sum())}/{len(tasks)}", transform=ax.transAxes, va="top",
                    fontsize=8, bbox={"fc": "white", "alpha": 0.8, "lw": 0})
            if row == 0:
                ax.set_title(layout, fontsize=9)
            if col == 0:
                ax.set_ylabel(LABELS[method], fontsize=9)
    fig.suptitle(f"Greedy paths on the unseen layouts (seed {seed}; each layout's {N_TRAJECTORIES} longest "
                 "tasks): ● start, ★ goal, × where a failed episode ended", fontsize=9)
    return save(fig, out_dir, "fig_trajectories")


DRAW = {
    "fig2_rewards": fig2,
    "fig2_rewards_total": lambda res, out: fig2(res, out, "return_total", "fig2_rewards_total"),
    "fig3_weight_sensitivity": fig3,
    "fig4_ablation": fig4,
    "fig_w_r_in": fig_w_r_in,
    "fig_intrinsic_reward": fig_intrinsic_reward,
    "fig_trajectories": fig_trajectories,
}
assert tuple(DRAW) == FIGURES, "pipeline.FIGURES (the Snakefile's list) and this module disagree"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("figure", choices=FIGURES)
    parser.add_argument("--results", required=True, help="results folder (runs/, eval/)")
    parser.add_argument("--config", required=True, help="the folder's effective config (<results>/config.yaml)")
    parser.add_argument("--out", required=True, help="folder for the figure files")
    args = parser.parse_args(argv)
    for path in DRAW[args.figure](Results(args.results, args.config), args.out):
        print(path)


if __name__ == "__main__":
    main()
