# Paper-scale experiments (longer training, ten seeds), into build/paper/ so that the pinned
# results in results/ stay as they are:
#
#     snakemake --workflow-profile workflow/profiles/paper                                   # one machine
#     .venv/bin/python workflow/slurm/run.py --workflow-profile workflow/profiles/paper     # a SLURM cluster
#
# 13 configurations (DQN + HER among them, as a reference) x 10 seeds = 130 training jobs of one
# core each, 1000000 environment steps each (1.67x the default's 600000). Not measured at this
# scale: expect about 1.67 times a default run's training time on the same machine (2043-4475 s
# of one core here, summary.json's wall.total over the 65 pinned runs), so 0.9-2.1 hours per run.
cores: 16
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
configfile: paper.yaml   # beside this file; layered over workflow/config.yaml

# On a SLURM cluster, run it through workflow/slurm/run.py, which adds workflow/profiles/slurm
# (README, "Running on a cluster").
