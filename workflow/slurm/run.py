"""Run the pipeline on a SLURM cluster: first check what would otherwise fail only once jobs are
submitted (the executor plugin, the controller, the partitions and accounts the slurm profile
names), one line each, exit 2; then hand over to Snakemake with workflow/profiles/slurm.

    SBATCH_ACCOUNT=myaccount SBATCH_PARTITION=mypartition \\
        .venv/bin/python workflow/slurm/run.py --workflow-profile workflow/profiles/paper

Every argument goes on to snakemake. Run it with the project's environment's python: the plugin
must be installed there (`pip install -e '.[slurm]'`).
"""

from __future__ import annotations

import getpass
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
PROFILE = REPO / "workflow" / "profiles" / "slurm" / "profile.yaml"
PLUGIN = "snakemake_executor_plugin_slurm"
MAX_STATUS_INTERVAL = 180  # seconds: the plugin's longest wait between two status queries
TIMEOUT = 30  # seconds; an unreachable controller makes scontrol retry for a while, never forever


def run(*cmd: str) -> subprocess.CompletedProcess:
    """A SLURM command's result; one that does not answer in time reads as a failure."""
    try:
        return subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        return subprocess.CompletedProcess(cmd, 124, "", f"no answer within {TIMEOUT} s")


def first_line(proc: subprocess.CompletedProcess) -> str:
    lines = (proc.stderr or proc.stdout).strip().splitlines()
    return lines[0].strip() if lines else f"exit status {proc.returncode}"


def named(profile: dict, key: str) -> dict[str, str]:
    """The values of resource ``key`` in the profile (default-resources and each rule's
    set-resources), with environment variables expanded as Snakemake expands them: value -> where."""
    places = [("default-resources", profile.get("default-resources") or {})]
    places += [(f"set-resources: {rule}", res) for rule, res in (profile.get("set-resources") or {}).items()]
    return {os.path.expandvars(str(res[key])): where for where, res in places if key in res}


def problem(profile: dict, *, has_plugin: bool, has_slurm: bool, run=run, user: str | None = None) -> str | None:
    """The first reason the profile cannot submit here, as one line; None if there is none."""
    if not has_plugin:
        return (f"the executor plugin ({PLUGIN.replace('_', '-')}) is not installed in {sys.prefix}: "
                "pip install -e '.[slurm]'")
    values = {key: named(profile, key) for key in ("slurm_account", "slurm_partition")}
    for key, found in values.items():
        for value, where in found.items():
            unset = re.search(r"\$\{?(\w+)", value)
            if unset:
                return (f"{unset[1]} is not set: {PROFILE.relative_to(REPO)} ({where}) takes the "
                        f"{key.removeprefix('slurm_')} from it")
    if not has_slurm:
        return "no SLURM commands (sbatch, scontrol) on PATH: run this where you submit jobs (a login node)"
    ping = run("scontrol", "ping")
    if ping.returncode != 0 or " is UP" not in ping.stdout:
        return f"the SLURM controller does not answer: scontrol ping: {first_line(ping)}"
    listed = run("sinfo", "-h", "-o", "%R")
    partitions = sorted(set(listed.stdout.split()))
    for partition, where in values["slurm_partition"].items():
        if partition not in partitions:
            return f"unknown partition {partition!r} ({where}); this cluster has: {', '.join(partitions) or 'none'}"
    if profile.get("slurm-status-command") == "squeue":
        age = re.search(r"^MinJobAge\s*=\s*(\d+)", run("scontrol", "show", "config").stdout, re.MULTILINE)
        if age and int(age[1]) <= MAX_STATUS_INTERVAL:
            return (f"MinJobAge is {age[1]} s here: a finished job leaves squeue before the plugin's next status "
                    f"check (up to {MAX_STATUS_INTERVAL} s apart); set slurm-status-command: sacct in "
                    f"{PROFILE.relative_to(REPO)}")
    user = user or getpass.getuser()
    # Without accounting (sacctmgr fails or knows no associations) the account is not checked here.
    assoc = run("sacctmgr", "-n", "-P", "show", "associations", f"user={user}", "format=account")
    accounts = sorted(set(assoc.stdout.split())) if assoc.returncode == 0 else []
    for account, where in values["slurm_account"].items():
        if accounts and account.lower() not in accounts:
            return (f"account {account!r} ({where}) is not one of {user}'s: {', '.join(accounts)} "
                    f"(sacctmgr show associations user={user})")
    return None


def main(argv: list[str]) -> int:
    profile = yaml.safe_load(PROFILE.read_text(encoding="utf-8"))
    found = problem(profile, has_plugin=importlib.util.find_spec(PLUGIN) is not None,
                    has_slurm=all(shutil.which(cmd) for cmd in ("sbatch", "scontrol", "sinfo")))
    if found:
        print(f"run.py: {found}", file=sys.stderr)
        return 2
    os.chdir(REPO)
    os.execv(sys.executable, [sys.executable, "-m", "snakemake", "--profile", str(PROFILE.parent), *argv])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
