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
jobs: 120                        # the paper profile's 120 training jobs can all wait in the queue at once
latency-wait: 60                 # shared file systems show a job's outputs late
retries: 1                       # a cancelled, preempted or timed-out training job resumes from its checkpoint
default-resources:
  slurm_account: "$SBATCH_ACCOUNT"
  slurm_partition: "$SBATCH_PARTITION"
  cpus_per_task: 1               # every rule is one process, one torch thread (`threads: 1` in workflow/rules)
  runtime: 30                    # minutes
  mem_mb: 2000
# Per rule, from what each cost when measured (see the closing lines of each entry).
set-resources:
  train:
    # The default profile's 200000-step runs took 1060-1265 s of CPU on one core, at most 400 MB
    # RSS (results/benchmarks/train/*/*.tsv); the paper's runs are 5x the steps with the same
    # replay buffer: ~1.5-1.8 h and the same memory. 240 min leaves 2.3x for slower cores.
    runtime: 240
    mem_mb: 2000
  evaluate:
    runtime: 15
    mem_mb: 2000
  record:
    runtime: 15
    mem_mb: 2000
  tables:
    runtime: 60
    mem_mb: 8000
  claims:
    runtime: 60
    mem_mb: 8000
  figure:
    runtime: 60
    mem_mb: 8000
  provenance:
    runtime: 30
    mem_mb: 2000
# On a GPU partition, train there (the paper profile's `device: auto` then picks the GPU) by adding
# to set-resources -> train (the plugin refuses --gres inside slurm_extra; `gres` is its resource):
#
#     slurm_partition: "$CLARS_GPU_PARTITION"
#     gres: "gpu:1"
#     mem_mb: 6000               # a CUDA torch process holds ~2-3 GB of host memory before any work
