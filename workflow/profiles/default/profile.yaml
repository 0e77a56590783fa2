# Used by a plain `snakemake` run from the repository root: Snakemake loads
# workflow/profiles/default by itself (skip it with `--workflow-profile none`; then give --cores).
# It produces the pinned reference results in results/ and paper_figures/ with workflow/config.yaml
# as it is. It sets no config, so it changes nothing another profile sets.
cores: 2                 # the 2-core machine the reference run was made on; each job takes 1 core
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true   # a job killed mid-way is redone (training resumes from its checkpoint)
