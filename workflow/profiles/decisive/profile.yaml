# The decisive pinned run while it trains: the next default config (decisive.yaml) into staging/,
# so that results/ keeps a complete, consistent pinned result until a wave of runs is complete.
# Two waves, each trained and evaluated by the `trained` target (no report):
#
#     snakemake --workflow-profile workflow/profiles/decisive trained                         # wave 1: seeds 0-2
#     snakemake --workflow-profile workflow/profiles/decisive trained --config 'seeds=[3,4]'  # wave 2: seeds 3-4
#
# When every run of a wave is trained and evaluated, its staging/ folders move into results/,
# workflow/config.yaml takes decisive.yaml's values, and `snakemake --cores 2` re-derives the report
# from results/ (README, "Reproducing the pinned run"). Finished runs are committed as they come;
# a killed job resumes from its checkpoint (git ignores checkpoints).
cores: 2                 # each training job takes 1 core and owns it for ~40-60 minutes here
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
# Only a missing or older output retrains: an edit to a rule's code or params on main while the
# waves train (which Snakemake's default triggers would take for a stale run) leaves the staged
# runs alone; what they train with is frozen by tests/test_frozen.py instead.
rerun-triggers: mtime
configfile: decisive.yaml   # beside this file; layered over workflow/config.yaml
