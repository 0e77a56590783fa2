"""The finished runs of a wave of seeds that the report does not read yet (workflow/config.yaml's
``seeds`` names the seeds it reads): which are done, and the files to commit for them. A wave trains
into the results folder beside the pinned seeds (`snakemake --cores 2 trained --config 'seeds=[3,4]'`)
and joins the report when complete, by adding its seeds to ``seeds``; nothing moves.

    python workflow/scripts/staged.py --seeds 3 4                   # how far the wave is, run by run
    python workflow/scripts/staged.py --seeds 3 4 --curves          # and each configuration's late slope so far
    git add $(python workflow/scripts/staged.py --seeds 3 4 --files)  # every finished run's files, none in progress

A run counts as finished when its summary.json and its evaluation on every layout exist; its files
are its folder (less the checkpoint, which git ignores), its configuration's config.yaml, its
evaluations, logs and benchmark records.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import numpy as np
from analysis import MOST_SEEDS, Results
from pipeline import all_runs, read_yaml

REPO = Path(__file__).resolve().parents[2]


def wave_config(seeds: list[int] | None = None) -> dict:
    """The config a wave trains with: workflow/config.yaml, with ``seeds`` if given."""
    config = read_yaml(REPO / "workflow" / "config.yaml")
    if seeds is not None:
        config["seeds"] = seeds
    return config


def finished_files(staging: Path, run_id: str, seed: int, layouts: list[str]) -> list[Path] | None:
    """The files of a finished run, or None while it is in progress (or not started)."""
    run = staging / "runs" / run_id / f"seed{seed}"
    evals = [staging / "eval" / run_id / f"seed{seed}" / f"{layout}.json" for layout in layouts]
    if not (run / "summary.json").exists() or not all(e.exists() for e in evals):
        return None
    logs, benchmarks = staging / "logs", staging / "benchmarks"
    return [staging / "runs" / run_id / "config.yaml", run, *evals,
            logs / "train" / run_id / f"seed{seed}.log", logs / "eval" / run_id / f"seed{seed}",
            benchmarks / "train" / run_id / f"seed{seed}.tsv", benchmarks / "eval" / run_id / f"seed{seed}"]


def curves_so_far(staging: Path, config: dict, done: list[str]) -> list[str]:
    """Per configuration, over its finished seeds: has its curve flattened (the criterion CLAIMS.md
    gates on, `analysis.late_slope`), and w·r_η's spread over the actions where it shapes."""
    lines = []
    for run_id in all_runs(config):
        seeds = [seed for seed in config["seeds"] if f"{run_id}/seed{seed}" in done]
        if not seeds:
            continue
        res = Results(staging, {**config, "seeds": seeds})
        slope = res.late_slope(run_id)
        line = (f"{run_id} (seeds {', '.join(map(str, seeds))}): greedy SR moved {slope.change:+.3f} "
                f"[{slope.lo:+.3f}, {slope.hi:+.3f}] over the last {slope.steps:,.0f} steps, {slope.verdict}")
        if not slope.flattened and (more := slope.seeds_to_flatten(MOST_SEEDS)):
            line += f" ({more} seeds like these would show it flat)"
        if res.logged(run_id, "w_r_spread"):
            spread = [res.final_w_r_spread()(run_id, seed) for seed in seeds]
            if np.nanmax(spread) > 0:
                line += f"; w·r_η spread {' / '.join(f'{v:.3f}' for v in spread)} (λ3 = {config['step_penalty']:g})"
        lines.append(line)
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--files", action="store_true", help="print the finished runs' files (for git add)")
    parser.add_argument("--curves", action="store_true",
                        help="also each configuration's late slope (and ARS's spread) over its finished seeds")
    parser.add_argument("--seeds", type=int, nargs="+", help="the wave's seeds (default: workflow/config.yaml's)")
    parser.add_argument("--staging", type=Path, help="the folder the wave trains into (default: results_dir)")
    args = parser.parse_args(argv)
    config = wave_config(args.seeds)
    staging = args.staging or Path(config["results_dir"])  # relative to the repository root, where it runs
    done, files = [], []
    for run_id in all_runs(config):
        for seed in config["seeds"]:
            found = finished_files(staging, run_id, seed, config["eval_layouts"])
            if found is not None:
                done.append(f"{run_id}/seed{seed}")
                # where git tracks each file: results/' per-run folders are links into staging/
                files += [os.path.realpath(p) for p in found if p.exists()]
    if args.files:
        print("\n".join(dict.fromkeys(files)))
        return
    total = len(all_runs(config)) * len(config["seeds"])
    print(f"{staging}: {len(done)} of {total} runs finished and evaluated "
          f"(seeds {', '.join(map(str, config['seeds']))}){': ' if done else ''}{', '.join(done)}")
    if args.curves:
        print("\n".join(curves_so_far(staging, config, done)))


if __name__ == "__main__":
    sys.exit(main())
