# Paper-scale experiments (longer training, ten seeds), into build/paper/ so that the pinned
# results in results/ stay as they are:
#
#     snakemake --workflow-profile workflow/profiles/paper                                   # one machine
#     .venv/bin/python workflow/slurm/run.py --workflow-profile workflow/profiles/paper     # a SLURM cluster
#
# 12 configurations x 10 seeds = 120 training jobs of one core each, 1000000 environment steps each
# (5x the default). Not measured at this scale: expect about five times a default run's train time
# on the same machine (the default's PROVENANCE.json, wall_time_per_rule.train), about 1.5 hours
# per run on one core at one gradient step (~17 ms) per 4 environment steps.
cores: 16
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
configfile: paper.yaml   # beside this file; layered over workflow/config.yaml

# On a SLURM cluster, run it through workflow/slurm/run.py, which adds workflow/profiles/slurm
# (README, "Running on a cluster").
