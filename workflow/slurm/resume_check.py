"""Through a real SLURM: a training job cancelled with scancel once it has written a checkpoint is
resubmitted by Snakemake (the slurm profile's `retries`), resumes from the checkpoint and ends
with the same metrics and model as the same run trained uninterrupted. Also checks that the
cancelled job left none of the rule's finished-run outputs behind.

    python workflow/slurm/resume_check.py --results build/slurm-resume --account clars --partition local

Run by `workflow/slurm/local-cluster.sh resume` (and `smoke`) on the local cluster. Exit 0 only if
every check holds; 2 with one line naming the first that does not.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from clars.io import METRICS, metrics_lines

REPO = Path(__file__).resolve().parents[2]
RUN = "clars_dqn"  # the full method: curriculum, intrinsic reward, prioritized replay all restored
SEED = 0
# Long enough (a minute or two on a busy 2-core machine) to cancel between two checkpoints.
TRAINING = ["total_steps=2400", "checkpoint_every=800"]
FINISHED = (METRICS, "summary.json", "model.safetensors")  # what only a finished run has


class Failed(Exception):
    pass


def wait(what: str, seconds: float, ready):
    deadline = time.monotonic() + seconds
    while not (value := ready()):
        if time.monotonic() > deadline:
            raise Failed(f"{what}: not within {seconds:.0f} s")
        time.sleep(1)
    return value


def snakemake(results: Path, *extra: str, slurm: bool) -> subprocess.Popen:
    """One training job of the smoke profile with TRAINING's budget, into ``results``."""
    config = [f"results_dir={results}", f"figures_dir={results}/figures", *TRAINING]
    target = f"{results}/runs/{RUN}/seed{SEED}/summary.json"
    args = ["--workflow-profile", "workflow/profiles/smoke", "--config", *config, *extra, "--", target]
    cmd = [sys.executable, "workflow/slurm/run.py", *args] if slurm else [sys.executable, "-m", "snakemake",
                                                                        "--cores", "1", *args]
    log = open(results.with_suffix(".log"), "w")  # noqa: SIM115 - the child holds it
    return subprocess.Popen(cmd, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)


def slurm_jobs(start: str, account: str) -> list[list[str]]:
    out = subprocess.run(["sacct", "-n", "-X", "-P", "-S", start, "-E", "now", "-A", account,
                          "-o", "JobID,State,Comment"], capture_output=True, text=True, timeout=30).stdout
    return [line.split("|") for line in out.splitlines() if f"rule_train_wildcards_{RUN}_{SEED}" in line]


def running_train_job() -> str | None:
    out = subprocess.run(["squeue", "-h", "-t", "RUNNING", "-o", "%i|%k"], capture_output=True, text=True,
                         timeout=30).stdout
    ids = [line.split("|")[0] for line in out.splitlines() if f"rule_train_wildcards_{RUN}_{SEED}" in line]
    return ids[0] if ids else None


def lines_without_wall(run_dir: Path) -> list[dict]:
    """Each metrics line of a finished run less its wall-clock times, the one field two equal runs differ in."""
    records = [json.loads(line) for line in metrics_lines(run_dir)]
    for record in records:
        record.pop("wall", None)
    return records


def check(root: Path, account: str, partition: str) -> str:
    shutil.rmtree(root, ignore_errors=True)
    root.mkdir(parents=True)
    cut, whole = root / "cancelled", root / "uninterrupted"
    run_dir = cut / "runs" / RUN / f"seed{SEED}"
    os.environ.update(SBATCH_ACCOUNT=account, SBATCH_PARTITION=partition)
    start = time.strftime("%Y-%m-%dT%H:%M:%S")
    procs = {"uninterrupted (local executor)": snakemake(whole, slurm=False),
             "cancelled (SLURM)": snakemake(cut, "--slurm-init-seconds-before-status-checks", "5", slurm=True)}
    try:
        wait("a checkpoint of the SLURM training job", 900, (run_dir / "checkpoint.pt").exists)
        job = wait("the SLURM training job in squeue", 60, running_train_job)
        subprocess.run(["scancel", job], check=True, timeout=30)
        wait(f"job {job} CANCELLED in sacct", 120,
             lambda: any(j[0] == job and j[1].startswith("CANCELLED") for j in slurm_jobs(start, account)))
        left = [name for name in FINISHED if (run_dir / name).exists()]
        if left:
            raise Failed(f"the cancelled job {job} left {', '.join(left)} in {run_dir}")
        wait("Snakemake resubmitting the cancelled job", 300, lambda: len(slurm_jobs(start, account)) > 1)
        for what, proc in procs.items():
            if proc.wait(timeout=900) != 0:
                raise Failed(f"the {what} run failed (see {root}/*.log)")
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.terminate()
    states = [j[1].split()[0] for j in slurm_jobs(start, account)]
    if states != ["CANCELLED", "COMPLETED"]:
        raise Failed(f"sacct shows the training job's attempts as {states}, not CANCELLED then COMPLETED")
    a, b = run_dir, whole / "runs" / RUN / f"seed{SEED}"
    if lines_without_wall(a) != lines_without_wall(b):
        raise Failed(f"the resumed run's metrics differ from the uninterrupted run's ({a} vs {b})")
    same_model = (a / "model.safetensors").read_bytes() == (b / "model.safetensors").read_bytes()
    if not same_model:
        raise Failed(f"the resumed run's model differs from the uninterrupted run's ({a} vs {b})")
    n = len(metrics_lines(a))
    return (f"job {job} cancelled after its first checkpoint, resubmitted and COMPLETED; its {n} metrics lines "
            "equal the uninterrupted run's (less wall times) and model.safetensors is byte-equal")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--results", type=Path, required=True, help="a scratch folder, emptied first")
    p.add_argument("--account", required=True)
    p.add_argument("--partition", required=True)
    args = p.parse_args(argv)
    try:
        print(f"resume_check.py: {check(args.results.resolve(), args.account, args.partition)}")
    except (Failed, subprocess.TimeoutExpired, subprocess.CalledProcessError) as err:
        print(f"resume_check.py: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
