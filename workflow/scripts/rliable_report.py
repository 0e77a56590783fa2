"""rliable's aggregates of the main comparison, beside Table 3: the interquartile mean (IQM) and the
mean of the greedy success rates with their stratified-bootstrap intervals (Table 3 (rliable)),
and performance profiles (figure), on the unseen layouts and on the training map.

    python workflow/scripts/rliable_report.py --results results --config results/config.yaml \
        --tables results/tables --figures paper_figures

Made with the rliable library (Agarwal et al., "Deep Reinforcement Learning at the Edge of the
Statistical Precipice", NeurIPS 2021), which needs the ``rliable`` extra (``pip install -e
'.[rliable]'``). A score is one run's greedy success rate on one layout's 300 fixed tasks (its
eval JSON), so a method has seeds × layouts scores. The intervals are rliable's stratified
percentile bootstrap: each layout's seeds resampled with replacement. At a handful of seeds that
covers less than its nominal 95% (`bootstrap_coverage` measures how much less, and the captions say
it), which is why CLAIMS.md's verdicts stay on the Student-t intervals of Tables 2 and 3; these are
shown because RL users read them.

The outputs are committed, so they are written to be the same bytes on any machine: numpy's
global generator is seeded before each bootstrap (rliable 1.2.0 draws its resamples from it and
ignores a ``random_state``), every number is rounded (`DIGITS`) before it is written or drawn, and
the figure files carry no date or software version (`figures.save`).
"""

from __future__ import annotations

import argparse
import csv
import importlib.metadata
import io
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
from analysis import Estimate, Results
from figures import COLORS, plt, save
from pipeline import LABELS, RLIABLE_FIGURES, RLIABLE_TABLES, main_runs, unseen_layouts
from tables import Column, Table, to_latex, to_markdown

from clars.io import atomic_write

SEED = 0  # numpy's global seed before every bootstrap
INTERVAL_REPS = 10000  # get_interval_estimates: rliable's default 50000 takes 5x the time (~2 min of one core)
PROFILE_REPS = 2000  # rliable's default for create_performance_profile
DIGITS = 4  # decimals of every number written or drawn (success rates as fractions)
TABLE, FIGURE = RLIABLE_TABLES[0], RLIABLE_FIGURES[0]


def score_groups(res: Results) -> dict[str, dict]:
    """``{group: {"layouts": [...], "title": str, "scores": {method: (seeds, layouts) array}}}`` for the
    unseen layouts and the training map."""
    cfg = res.config
    groups = {"unseen": unseen_layouts(cfg), cfg["train_map"]: [cfg["train_map"]]}
    out = {}
    for name, layouts in groups.items():
        scores = {method: np.array([[res.eval(run.id, seed, layout)["success_rate"] for layout in layouts]
                                    for seed in res.seeds], np.float64)
                  for method, run in main_runs(cfg).items()}
        out[name] = {"layouts": layouts, "scores": scores}
    return out


def seeded(call, *args, **kwargs):
    """An rliable call with numpy's global generator seeded first: the same resamples every time."""
    np.random.seed(SEED)
    return call(*args, **kwargs)


def aggregates(scores: dict[str, np.ndarray]) -> dict[str, dict[str, Estimate]]:
    """Per method, IQM and mean with their 95% stratified-bootstrap intervals (rliable), rounded."""
    from rliable import library, metrics

    def both(x):
        return np.array([metrics.aggregate_iqm(x), metrics.aggregate_mean(x)])

    points, intervals = seeded(library.get_interval_estimates, scores, both, reps=INTERVAL_REPS)
    out = {}
    for method in scores:
        (iqm, mean), ((iqm_lo, mean_lo), (iqm_hi, mean_hi)) = points[method], intervals[method]
        out[method] = {"iqm": Estimate(*(round(float(v), DIGITS) for v in (iqm, iqm_lo, iqm_hi))),
                       "mean": Estimate(*(round(float(v), DIGITS) for v in (mean, mean_lo, mean_hi)))}
    return out


def thresholds(n_tasks: int) -> np.ndarray:
    """τ halfway between the success rates a run can have on ``n_tasks`` tasks (k / n_tasks): the
    profile, a step function of τ, changes only at those rates, and no score equals a threshold
    (an equality would hang on the last bit of a division)."""
    return (np.arange(n_tasks) + 0.5) / n_tasks


def profiles(scores: dict[str, np.ndarray], taus: np.ndarray):
    """rliable's performance profiles (the fraction of a method's scores above τ) with their 95%
    stratified-bootstrap bands, rounded: ``({method: (T,)}, {method: (2, T)})``."""
    from rliable import library

    def above(x, tau_list):  # rliable's score distribution, vectorised over τ
        return np.mean(np.asarray(x).reshape(-1)[None, :] > np.asarray(tau_list)[:, None], axis=1)

    profile, bands = seeded(library.create_performance_profile, scores, taus, custom_profile_func=above,
                            reps=PROFILE_REPS)
    return ({m: np.round(v, DIGITS) for m, v in profile.items()}, {m: np.round(v, DIGITS) for m, v in bands.items()})


def n_tasks_of(res: Results, layouts) -> int:
    counts = {res.eval(run.id, seed, layout)["n_tasks"] for run in main_runs(res.config).values()
              for seed in res.seeds for layout in layouts}
    if len(counts) != 1:
        raise ValueError(f"the eval files of {', '.join(layouts)} have different numbers of tasks: {sorted(counts)}")
    return counts.pop()


def bootstrap_coverage(n_seeds: int, n_layouts: int, problems: int = 1000, reps: int = 400) -> float:
    """How often the stratified percentile bootstrap's 95% interval (each layout's seeds resampled, as
    rliable's StratifiedBootstrap does) of a mean over ``n_seeds`` x ``n_layouts`` scores holds the
    true mean, over synthetic problems whose truth is known (layouts differ by 1, seeds by 0.3)."""
    rng = np.random.default_rng(SEED)
    layout_means = rng.normal(0.0, 1.0, (problems, 1, n_layouts))
    scores = layout_means + rng.normal(0.0, 0.3, (problems, n_seeds, n_layouts))
    picks = rng.integers(n_seeds, size=(problems, reps, n_seeds, n_layouts))
    resampled = np.take_along_axis(np.broadcast_to(scores[:, None], picks.shape), picks, axis=2).mean(axis=(2, 3))
    lo, hi = np.percentile(resampled, [2.5, 97.5], axis=1)
    truth = layout_means.mean(axis=(1, 2))
    return float(np.mean((lo <= truth) & (truth <= hi)))


# ---- the table ---------------------------------------------------------------------------------


def caption_notes(res: Results, groups: dict) -> list[str]:
    n = len(res.seeds)
    unseen = groups["unseen"]["layouts"]
    cut = math.floor(0.25 * n * len(unseen))
    version = importlib.metadata.version("rliable")
    return [
        f"Computed with rliable {version} (Agarwal et al. 2021). A score is one run's greedy success rate on one "
        f"layout's fixed tasks; a method has {n} seeds x {len(unseen)} unseen layouts ({', '.join(unseen)}) = "
        f"{n * len(unseen)} scores, and {n} on {res.config['train_map']}. IQM: rliable's interquartile mean "
        f"(25% trimmed mean of all the scores: of {n * len(unseen)} the middle {n * len(unseen) - 2 * cut}; of {n} "
        f"it trims {math.floor(0.25 * n)} at each end, so on {res.config['train_map']} it is the mean). "
        f"[lo, hi]: rliable's 95% stratified percentile bootstrap (each layout's seeds resampled, "
        f"{INTERVAL_REPS} resamples, numpy seed {SEED}).",
        f"CLAIMS.md's verdicts do not use these intervals: they stay on the Student-t intervals of Tables 2 and 3, "
        f"which keep their 95% at {n} seeds (tests/test_claims.py), while this bootstrap over {n} seeds covers less "
        f"(about {bootstrap_coverage(n, len(unseen)):.0%} for a mean over {len(unseen)} layouts and "
        f"{bootstrap_coverage(n, 1):.0%} on one, in rliable_report.bootstrap_coverage's simulation of problems "
        "whose truth is known).",
    ]


def build_table(res: Results, groups: dict) -> Table:
    sr = {"fmt": ".1f", "scale": 100.0}
    table = Table(TABLE, "Table 3 (rliable). IQM and mean greedy success rate, unseen layouts and training map.",
                  [Column("group", "Layouts"), Column("method", "Method"), Column("scores", "Scores"),
                   Column("iqm", "IQM SR (%)", **sr), Column("mean", "mean SR (%)", **sr)],
                  notes=caption_notes(res, groups))
    for name, group in groups.items():
        label = f"unseen ({len(group['layouts'])})" if name == "unseen" else name
        estimates = aggregates(group["scores"])
        for method, scores in group["scores"].items():
            table.rows.append({"group": label, "method": LABELS[method],
                               "scores": f"{scores.shape[0]} seeds x {scores.shape[1]}", **estimates[method]})
    return table


def to_csv(table: Table) -> str:
    """One row per group and method: the point estimates and interval bounds as fractions."""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(["layouts", "method", "scores", "iqm", "iqm_lo", "iqm_hi", "mean", "mean_lo", "mean_hi"])
    for row in table.rows:
        writer.writerow([row["group"], row["method"], row["scores"],
                         *(f"{getattr(row[key], part):.{DIGITS}f}" for key in ("iqm", "mean")
                           for part in ("mean", "lo", "hi"))])
    return buf.getvalue()


def write_table(table: Table, out_dir) -> list[Path]:
    paths = []
    for ext, text in (("md", to_markdown(table)), ("csv", to_csv(table)), ("tex", to_latex(table))):
        path = Path(out_dir) / f"{table.name}.{ext}"
        atomic_write(path, text)
        paths.append(path)
    return paths


# ---- the figure --------------------------------------------------------------------------------


def build_figure(res: Results, groups: dict):
    cfg, n = res.config, len(res.seeds)
    fig, axes = plt.subplots(1, len(groups), figsize=(11, 4.6), layout="constrained")
    for ax, (name, group), letter in zip(axes, groups.items(), "ab", strict=True):
        layouts = group["layouts"]
        n_tasks = n_tasks_of(res, layouts)
        taus = thresholds(n_tasks)
        profile, bands = profiles(group["scores"], taus)
        solved = max(round(float(s.max()) * n_tasks) for s in group["scores"].values())  # the best score's tasks
        top = Fraction(solved, n_tasks)
        xmax = min(Fraction(1), Fraction(math.ceil((top + Fraction(1, 50)) * 20), 20))  # past it, on a 5% grid
        # Every score is k / n_tasks, so the fraction above τ is the same for all τ in [k, k + 1) / n_tasks:
        # the value at the threshold between them, (k + 0.5) / n_tasks.
        edges = 100 * np.arange(n_tasks + 1) / n_tasks
        for method in group["scores"]:
            ax.stairs(profile[method], edges, color=COLORS[method], lw=1.5, label=LABELS[method], baseline=None)
            ax.stairs(bands[method][1], edges, baseline=bands[method][0], fill=True, color=COLORS[method], alpha=0.15,
                      lw=0)
        ax.set_xlim(0, float(100 * xmax))
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel(f"success-rate threshold τ (% of the {n_tasks} fixed tasks of a layout)")
        ax.grid(alpha=0.3)
        count = n * len(layouts)
        if name == "unseen":
            where = (f"({letter}) the {len(layouts)} unseen layouts: {n} seeds × {len(layouts)} layouts = {count} "
                     f"scores per method\n{', '.join(layouts)}")
        else:
            where = f"({letter}) the training map {name}: {n} seeds = {count} scores per method"
        if xmax < 1.0:
            where += f"\n(x axis cut at {float(100 * xmax):.0f}%: no score above {float(100 * top):.1f}%)"
        ax.set_title(where, fontsize=8.5)
    axes[0].set_ylabel("fraction of a method's scores above τ\n(score: one seed's greedy success rate on one layout)")
    axes[-1].legend(fontsize=7.5, loc="lower left")
    stages = ", then ".join(cfg["curriculum_stages"])
    fig.suptitle(
        f"Performance profiles (rliable) of the main comparison, greedy policy: each method trained "
        f"{cfg['total_steps']} environment steps on {cfg['train_map']}, {n} seeds\n({LABELS['clars_dqn']}: on {stages} "
        f"within the same steps). Bands: rliable's 95% stratified bootstrap ({PROFILE_REPS} resamples), which at {n} "
        "seeds\ncovers less than 95%: CLAIMS.md's verdicts use the t intervals of Tables 2 and 3 instead.", fontsize=9)
    return fig


def write_report(results_dir, config, tables_dir, figures_dir) -> list[Path]:
    res = Results(results_dir, config)
    groups = score_groups(res)
    paths = write_table(build_table(res, groups), tables_dir)
    return paths + save(build_figure(res, groups), figures_dir, FIGURE)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", required=True, help="results folder (eval/)")
    parser.add_argument("--config", required=True, help="the folder's effective config (<results>/config.yaml)")
    parser.add_argument("--tables", required=True, help=f"folder for {TABLE}.md, .csv and .tex")
    parser.add_argument("--figures", required=True, help=f"folder for {FIGURE}.png and .pdf")
    args = parser.parse_args(argv)
    for path in write_report(args.results, args.config, args.tables, args.figures):
        print(path)


if __name__ == "__main__":
    main()
