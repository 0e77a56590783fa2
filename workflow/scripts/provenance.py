"""``PROVENANCE.json``: what a results folder was produced with and how long each job took.

    python workflow/scripts/provenance.py --results results --config results/config.yaml --out results/PROVENANCE.json

Holds the git commit (and whether the code had uncommitted changes), the SHA-256 of the effective
config, the installed versions of the pinned packages, the machines and torch threads the runs
report in their summaries, and the wall time of every job from Snakemake's benchmark files. No
timestamps: the same inputs give the same file.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import importlib.metadata
import json
import os
import platform
import subprocess
from pathlib import Path

from pipeline import all_runs, read_yaml

from clars.io import write_json

PACKAGES = ("clars", "torch", "gymnasium", "numpy", "snakemake", "matplotlib", "rerun-sdk", "safetensors", "PyYAML",
            "jsonschema", "tqdm")


def git_state(repo=".", exclude=()) -> dict:
    """HEAD's commit, and whether tracked files outside ``exclude`` (the outputs) differ from it."""
    def git(*args):
        return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout

    try:
        commit = git("rev-parse", "HEAD").strip()
        changes = git("status", "--porcelain", "--untracked-files=no", "--", ".",
                      *(f":(exclude){path}" for path in exclude))
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "uncommitted_changes": None}
    return {"commit": commit, "uncommitted_changes": bool(changes.strip())}


def package_versions() -> dict:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def read_benchmark(path) -> dict:
    """Wall seconds, CPU seconds and peak memory of one job from its Snakemake benchmark TSV."""
    with open(path, encoding="utf-8") as f:
        row = next(csv.DictReader(f, delimiter="\t"))

    def number(key):
        try:
            return round(float(row[key]), 3)
        except (KeyError, TypeError, ValueError):
            return None  # "NA" where the platform cannot measure it

    return {"s": number("s"), "cpu_time": number("cpu_time"), "max_rss_mb": number("max_rss")}


def provenance(results_dir, config_path) -> dict:
    results, config_path = Path(results_dir), Path(config_path)
    config = read_yaml(config_path)
    runs, seeds = all_runs(config), config["seeds"]
    jobs, machines = {}, {}
    for run_id in runs:
        for seed in seeds:
            for key in [f"train/{run_id}/seed{seed}",
                        *(f"eval/{run_id}/seed{seed}/{layout}" for layout in config["eval_layouts"])]:
                jobs[key] = read_benchmark(results / "benchmarks" / f"{key}.tsv")
            summary = json.loads((results / "runs" / run_id / f"seed{seed}" / "summary.json").read_text())
            v = summary["versions"]
            machine = (f"{v['cpu']} | {v['platform']} | python {v['python']} | torch {v['torch']} | "
                       f"{v['threads']} thread(s)")
            machines[machine] = machines.get(machine, 0) + 1
    per_rule = {}
    for key, bench in jobs.items():
        name = {"train": "train", "eval": "evaluate"}[key.split("/")[0]]  # the Snakemake rule
        rule = per_rule.setdefault(name, {"jobs": 0, "total_s": 0.0, "max_s": 0.0})
        rule["jobs"] += 1
        rule["total_s"] = round(rule["total_s"] + (bench["s"] or 0.0), 3)
        rule["max_s"] = max(rule["max_s"], bench["s"] or 0.0)
    return {
        "git": git_state(exclude=(config["results_dir"], config["figures_dir"])),
        "config": {"file": str(config_path), "sha256": hashlib.sha256(config_path.read_bytes()).hexdigest()},
        "packages": package_versions(),
        "training_machines": machines,  # as the runs' summary.json report them: description -> runs
        "provenance_written_on": {"platform": platform.platform(), "cpus": os.cpu_count()},
        "wall_time_per_rule": per_rule,
        "wall_time_per_job": jobs,
    }


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", required=True)
    parser.add_argument("--config", required=True, help="the folder's effective config (<results>/config.yaml)")
    parser.add_argument("--out", required=True)
    args = parser.parse_args(argv)
    write_json(args.out, provenance(args.results, args.config))
    print(args.out)


if __name__ == "__main__":
    main()
