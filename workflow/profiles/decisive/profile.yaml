# The decisive pinned run while it trains: the next default config (decisive.yaml) into staging/,
# so that results/ keeps a complete, consistent pinned result until a wave of runs is complete.
# Two waves, each trained and evaluated by the `trained` target (no report):
#
#     snakemake --workflow-profile workflow/profiles/decisive trained                         # wave 1: seeds 0-2
#     snakemake --workflow-profile workflow/profiles/decisive trained --config 'seeds=[3,4]'  # wave 2: seeds 3-4
#
# When every run of a wave is trained and evaluated (`snakemake -n` of the line above has no job left):
#   1. `python workflow/scripts/staged.py --land results --replace` (wave 1: the 200000-step runs' folders
#      in results/ are removed, then every staged run moves to the same place under results/, with git),
#      `python workflow/scripts/staged.py --land results --seeds 3 4` (wave 2: beside wave 1's); it
#      refuses, moving nothing, while a run is unfinished or uncommitted, or where it would overwrite;
#   2. workflow/config.yaml takes decisive.yaml's training values, reference_methods and the seeds
#      trained so far ([0, 1, 2], then [0, 1, 2, 3, 4]);
#   3. `snakemake --cores 2` makes the rollouts, tables, figures, CLAIMS.md and PROVENANCE.json from
#      results/ (it must train nothing: check with `snakemake -n` first).
# Finished runs are committed as they come (`python workflow/scripts/staged.py` says how far the
# wave is, with `--curves` whether each configuration's finished seeds have flattened;
# `git add $(python workflow/scripts/staged.py --files)` stages every finished run's files and none
# in progress); a killed job resumes from its checkpoint (git ignores checkpoints).
cores: 2                 # each training job takes 1 core and owns it for ~40-60 minutes here
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
# Only a missing or older output retrains: an edit to a rule's code or params on main while the
# waves train (which Snakemake's default triggers would take for a stale run) leaves the staged
# runs alone; what they train with is frozen by tests/test_frozen.py instead.
rerun-triggers: mtime
configfile: decisive.yaml   # beside this file; layered over workflow/config.yaml
