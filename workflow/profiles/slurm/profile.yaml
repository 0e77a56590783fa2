# A global profile for a SLURM cluster, combined with a workflow profile that says what to run.
# Start it through the pre-flight wrapper, which checks this profile's partition and account
# against the cluster before anything is submitted (README, "Running on a cluster"):
#
#     SBATCH_ACCOUNT=myaccount SBATCH_PARTITION=mypartition \
#         .venv/bin/python workflow/slurm/run.py --workflow-profile workflow/profiles/paper
#
# The account and partition come from the environment, under the names sbatch itself reads
# (Snakemake expands $VARIABLES in resource values). The workflow profile's keys win over these
# (Snakemake merges them per key), so `cores:` there only caps the local jobs.
executor: slurm
jobs: 130                        # the paper profile's 130 training jobs can all wait in the queue at once
latency-wait: 60                 # shared file systems show a job's outputs late
retries: 1                       # a cancelled, preempted or timed-out training job resumes from its checkpoint
# Job status from squeue, not the plugin's default sacct: with this plugin version sacct reports a
# job cancelled by hand as "CANCELLED by <uid>", which the plugin does not read as failed, so
# Snakemake waited forever instead of retrying (workflow/slurm/local-cluster.sh resume, on a
# local SLURM with accounting). squeue says CANCELLED; it needs MinJobAge (`scontrol show config`;
# 300 s unless the site changed it) above the plugin's longest wait between checks, 180 s.
slurm-status-command: squeue
default-resources:
  slurm_account: "$SBATCH_ACCOUNT"
  slurm_partition: "$SBATCH_PARTITION"
  cpus_per_task: 1               # every rule is one process with one torch thread (`threads: 1`)
  # evaluate and record: at most 21 s and 700 MB per job through the local SLURM (the smoke DAG's
  # sacct, `workflow/slurm/local-cluster.sh smoke`), Snakemake's own start included; an
  # evaluation is the same 300 fixed tasks and network at every scale.
  runtime: 10                    # minutes
  mem_mb: 2000                   # the whole job: Snakemake's job-side process and the rule's command
set-resources:
  train:
    # The default profile's 600000-step runs took 2043-4475 s on one core (65 runs, summary.json's
    # wall.total), at most 463 MB RSS (results/benchmarks/train/*/*.tsv); the paper's runs are 1.67x
    # the steps with the same replay buffer: ~0.9-2.1 h and the same memory. 240 min leaves room for
    # slower cores; a job stopped at the limit resumes from its checkpoint in its retry. Memory: the
    # default 2000 MB.
    runtime: 240
  # The report rules read every run's metrics: 0.11 s of CPU and 1.5 MB of arrays for a 200000-step
  # run's metrics (measured), so at most ~70 s and ~1 GB for the paper's 130 runs of 5x those
  # steps, on top of the smoke's at most 21 s and 650 MB.
  tables: {runtime: 30, mem_mb: 4000}
  claims: {runtime: 30, mem_mb: 4000}
  figure: {runtime: 30, mem_mb: 4000}
  provenance: {runtime: 30, mem_mb: 4000}
# On a GPU partition, train there (the paper profile's `device: auto` then picks the GPU) with, in
# set-resources -> train (the plugin refuses --gres inside slurm_extra; `gres` is its resource):
#
#     slurm_partition: "$CLARS_GPU_PARTITION"
#     gres: "gpu:1"
#     mem_mb: 6000               # a CUDA torch process holds ~2-3 GB of host memory before any work
