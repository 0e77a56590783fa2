"""The finished runs of a run trained in waves into a staging folder (workflow/profiles/decisive):
which are done, and the files to commit for them.

    python workflow/scripts/staged.py                         # how far the wave is, run by run
    python workflow/scripts/staged.py --curves                # and each configuration's late slope so far
    git add $(python workflow/scripts/staged.py --files)      # every finished run's files, none in progress
    python workflow/scripts/staged.py --land results --replace   # wave 1 landed: results/' runs replaced
    python workflow/scripts/staged.py --land results --seeds 3 4 # wave 2 landed beside them

A run counts as finished when its summary.json and its evaluation on every layout exist; its files
are its folder (less the checkpoint, which git ignores), its configuration's config.yaml, its
evaluations, logs and benchmark records.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np
from analysis import MOST_SEEDS, Results
from pipeline import all_runs, read_yaml

REPO = Path(__file__).resolve().parents[2]
PROFILE = REPO / "workflow" / "profiles" / "decisive" / "decisive.yaml"


def wave_config(seeds: list[int] | None = None) -> dict:
    """The config the staged run trains with: workflow/config.yaml under the decisive profile's
    overrides (while it exists), and ``seeds`` if given."""
    config = {**read_yaml(REPO / "workflow" / "config.yaml"), **(read_yaml(PROFILE) if PROFILE.exists() else {})}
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


# What results/ holds per run (or per method, remade from the runs): what a landing that replaces a
# budget's runs removes. Tables, figures, CLAIMS.md and the study (benchmarks/learning) are re-derived or kept.
PER_RUN = ("runs", "eval", "rollouts", "logs/train", "logs/eval", "logs/record", "benchmarks/train", "benchmarks/eval")


def landing_moves(staging: Path, results: Path, config: dict, replace: bool) -> list[tuple[Path, Path | None]]:
    """The (staged file, its place in results/) pairs that land a complete wave, each checked
    before anything moves; a target of None removes a staged run configuration identical to the one
    results/ holds. Raises ValueError, in one line, where the wave cannot land."""
    missing, moves = [], {}
    for run_id in all_runs(config):
        for seed in config["seeds"]:
            found = finished_files(staging, run_id, seed, config["eval_layouts"])
            if found is None:
                missing.append(f"{run_id}/seed{seed}")
            for path in found or []:
                if path.exists():
                    moves[path] = results / path.relative_to(staging)
    if missing:
        raise ValueError(f"{staging}: {len(missing)} runs of the wave not finished and evaluated: {', '.join(missing)}")
    if git(staging, "status", "--porcelain", "--", "."):
        raise ValueError(f"{staging}: uncommitted files; commit the finished runs first (git add, git commit)")
    removed = replaced_folders(results) if replace else []
    if removed and (left := git(results, "status", "--porcelain", "--ignored", "--", *removed)):
        raise ValueError(f"{results}: files git does not track where --replace removes the old runs "
                         f"(they would stay beside the new ones): {left.split()[-1]}")
    for path, target in moves.items():
        if not target.exists() or replace_removes(target, results, replace):
            continue
        if path.name != "config.yaml":
            raise ValueError(f"{target}: exists; a landing never overwrites a result (landed already? "
                             "a new budget's first wave replaces the old runs: --replace)")
        if path.read_bytes() != target.read_bytes():
            raise ValueError(f"{target}: differs from {path}; the waves of one run share each configuration "
                             "(a new budget's first wave replaces the old runs: --replace)")
        moves[path] = None
    return list(moves.items())


def replaced_folders(results: Path) -> list[str]:
    """The per-run folders of ``results`` that a landing with ``replace`` removes."""
    return [str(results / part) for part in PER_RUN if (results / part).exists()]


def replace_removes(path: Path, results: Path, replace: bool) -> bool:
    """Whether ``replace`` (a landing that replaces results/' runs) removes ``path`` first."""
    return replace and any(path.is_relative_to(results / part) for part in PER_RUN)


def git(where: Path, *args: str) -> str:
    """git's output, run in ``where`` (a folder of the checkout it acts on)."""
    return subprocess.run(["git", *args], cwd=where, check=True, capture_output=True, text=True).stdout


def land(staging: Path, results: Path, config: dict, replace: bool) -> int:
    """Move a complete wave's runs from ``staging`` into ``results`` with git (history follows them),
    and return how many; with ``replace``, results/' per-run folders (another budget's runs) are
    removed first. Checked whole before anything moves (landing_moves)."""
    staging, results = staging.resolve(), results.resolve()
    moves = landing_moves(staging, results, config, replace)
    if replace and (removed := replaced_folders(results)):
        git(results, "rm", "-r", "-q", "--", *removed)
    for path, target in moves:
        if target is None:
            git(staging, "rm", "-q", "--", str(path))
        else:
            target.parent.mkdir(parents=True, exist_ok=True)
            git(staging, "mv", str(path), str(target))
    for folder in sorted((p for p in staging.rglob("*") if p.is_dir()), reverse=True):  # deepest first
        if not any(folder.iterdir()):
            folder.rmdir()
    return len(all_runs(config)) * len(config["seeds"])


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
    parser.add_argument("--seeds", type=int, nargs="+", help="the wave's seeds (default: decisive.yaml's)")
    parser.add_argument("--staging", type=Path, help="the staging folder (default: decisive.yaml's results_dir)")
    parser.add_argument("--land", type=Path, metavar="RESULTS",
                        help="move the wave's runs, all finished and committed, into RESULTS with git")
    parser.add_argument("--replace", action="store_true",
                        help="with --land: remove RESULTS' runs, evaluations, rollouts, logs and job records first")
    args = parser.parse_args(argv)
    config = wave_config(args.seeds)
    staging = args.staging or Path(config["results_dir"])  # relative to the repository root, where it runs
    if args.land:
        try:
            n = land(staging, args.land, config, args.replace)
        except ValueError as err:
            print(f"staged.py: {err}", file=sys.stderr)
            return 2
        print(f"{n} runs moved from {staging} into {args.land} (seeds {', '.join(map(str, config['seeds']))}); next: "
              f"workflow/config.yaml's seeds (and, for the first wave, decisive.yaml's training values), then "
              f"`snakemake -n` (it must train nothing) and `snakemake --cores 2`")
        return 0
    done, files = [], []
    for run_id in all_runs(config):
        for seed in config["seeds"]:
            found = finished_files(staging, run_id, seed, config["eval_layouts"])
            if found is not None:
                done.append(f"{run_id}/seed{seed}")
                files += [str(p) for p in found if p.exists()]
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
