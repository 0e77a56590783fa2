"""``PROVENANCE.json``: which code a results folder was produced with, and how long each job took.

    python workflow/scripts/provenance.py stamp --out results/runs/dqn/seed0/trained_at.json   # the train rule
    python workflow/scripts/provenance.py write --results results --config results/config.yaml \
        --out results/PROVENANCE.json

A commit here is the code's version: the latest commit that changed the code in question, and
whether the working tree differs from it there. Training code is ``clars/`` and ``maps/`` (the
config a run trained with is in its summary.json); derivation code, which turns the per-run files
into tables, figures and CLAIMS.md, is ``workflow/scripts/`` and ``workflow/claims.yaml``. The
train rule stamps each run folder with its training code's version just before training starts
(``trained_at.json``);
PROVENANCE.json copies those stamps, and adds the derivation code's version, the SHA-256 of the
effective config, the installed versions of the pinned packages, the machines the runs report in
their summaries, and the wall time of every job from Snakemake's benchmark files.

Nothing in it depends on when or where it is written (no timestamps, no HEAD, no host), so a
rerun that retrains nothing and changes no code writes the same bytes.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.metadata
import json
import subprocess
from pathlib import Path

from analysis import read_benchmark
from pipeline import TRAINED_AT, all_runs, read_yaml

from clars.io import write_json

TRAINING_CODE = ("clars", "maps")
DERIVATION_CODE = ("workflow/scripts", "workflow/claims.yaml")  # claims.yaml: the sentences CLAIMS.md quotes
PACKAGES = ("clars", "torch", "gymnasium", "numpy", "snakemake", "matplotlib", "rerun-sdk", "safetensors", "PyYAML",
            "jsonschema", "tqdm")


def git(*args, repo=".") -> str | None:
    """A git command's output, or None where there is no git or no repository. Read-only: without
    optional locks, ``git status`` leaves the index alone (other jobs may be using the repository)."""
    try:
        return subprocess.run(["git", "--no-optional-locks", "-C", str(repo), *args], capture_output=True, text=True,
                              check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None


def code_version(paths, repo=".", at: str = "HEAD") -> dict:
    """The latest commit up to ``at`` that changed ``paths``, and whether the working tree differs
    from it there, untracked files included (a new module is a change of the code); for another
    commit than HEAD that is not known (None)."""
    commit = git("log", "-1", "--format=%H", at, "--", *paths, repo=repo)
    if not commit:
        return {"commit": None, "uncommitted_changes": None}
    changes = git("status", "--porcelain", "--", *paths, repo=repo) if at == "HEAD" else None
    return {"commit": commit.strip(), "uncommitted_changes": None if changes is None else bool(changes.strip())}


def stamp(out) -> dict:
    """The training code's version now, written to ``out`` (a run folder's trained_at.json)."""
    version = {"code": list(TRAINING_CODE), **code_version(TRAINING_CODE)}
    write_json(out, version)
    return version


def trained_at(run_dir: Path) -> dict:
    """A run's training code version (commit, uncommitted_changes) and where it comes from: its
    stamp; for a run trained before the stamps existed, the training code's version at the commit
    that added its summary.json (results are committed with the code that made them), if that file
    is committed unchanged; otherwise unknown."""
    path = run_dir / TRAINED_AT
    if path.exists():
        version, source = json.loads(path.read_text(encoding="utf-8")), TRAINED_AT
    else:
        added = git("log", "-1", "--format=%H", "--", "summary.json", repo=run_dir)
        if added and git("status", "--porcelain", "--", "summary.json", repo=run_dir) == "":
            version, source = code_version(TRAINING_CODE, at=added.strip()), "the commit that added summary.json"
        else:
            version, source = {}, f"unknown: no {TRAINED_AT}, and summary.json is not committed"
    return {"commit": version.get("commit"), "uncommitted_changes": version.get("uncommitted_changes"),
            "source": source}


def package_versions() -> dict:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def provenance(results_dir, config_path) -> dict:
    results, config_path = Path(results_dir), Path(config_path)
    config = read_yaml(config_path)
    runs, seeds = all_runs(config), config["seeds"]
    jobs, machines, trained = {}, {}, {}
    for run_id in runs:
        for seed in seeds:
            for key in [f"train/{run_id}/seed{seed}",
                        *(f"eval/{run_id}/seed{seed}/{layout}" for layout in config["eval_layouts"])]:
                jobs[key] = read_benchmark(results / "benchmarks" / f"{key}.tsv")
            run_dir = results / "runs" / run_id / f"seed{seed}"
            trained[f"{run_id}/seed{seed}"] = trained_at(run_dir)
            v = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))["versions"]
            machine = (f"{v['cpu']} | {v['platform']} | python {v['python']} | torch {v['torch']} | "
                       f"{v['threads']} thread(s)")
            machines[machine] = machines.get(machine, 0) + 1
    commits = {}
    for version in trained.values():
        commit = version["commit"] or "unknown"
        commits[commit] = commits.get(commit, 0) + 1
    per_rule = {}
    for key, bench in jobs.items():
        name = {"train": "train", "eval": "evaluate"}[key.split("/")[0]]  # the Snakemake rule
        rule = per_rule.setdefault(name, {"jobs": 0, "total_s": 0.0, "max_s": 0.0})
        rule["jobs"] += 1
        rule["total_s"] = round(rule["total_s"] + (bench["s"] or 0.0), 3)
        rule["max_s"] = max(rule["max_s"], bench["s"] or 0.0)
    return {
        "training": {
            "code": list(TRAINING_CODE),
            "commits": commits,  # commit -> number of runs trained with its code
            "runs": trained,  # run/seed -> the version of the training code it was trained with
            "machines": machines,  # as the runs' summary.json report them: description -> runs
        },
        "derivation": {  # the code that turned the per-run files into tables, figures and CLAIMS.md
            "code": list(DERIVATION_CODE), **code_version(DERIVATION_CODE), "packages": package_versions()},
        "config": {"file": config_path.as_posix(), "sha256": hashlib.sha256(config_path.read_bytes()).hexdigest()},
        "wall_time_per_rule": per_rule,
        "wall_time_per_job": jobs,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    stamp_parser = commands.add_parser("stamp", help="write the training code's version (before a run trains)")
    stamp_parser.add_argument("--out", required=True)
    write_parser = commands.add_parser("write", help="write PROVENANCE.json of a results folder")
    write_parser.add_argument("--results", required=True)
    write_parser.add_argument("--config", required=True, help="the folder's effective config (<results>/config.yaml)")
    write_parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    if args.command == "stamp":
        stamp(args.out)
    else:
        write_json(args.out, provenance(args.results, args.config))
        print(args.out)


if __name__ == "__main__":
    main()
