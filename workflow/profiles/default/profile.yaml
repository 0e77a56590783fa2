# The reference run: the pinned results in results/ and paper_figures/, with workflow/config.yaml
# as it is:
#
#     snakemake --workflow-profile workflow/profiles/default     # = snakemake --cores 2, plus the below
#
# Snakemake loads a default profile by itself only from profiles/default beside the Snakefile, and
# ours is at the top level, so name this one (plain `snakemake --cores 2` runs the same pipeline).
# It sets no config.
cores: 2                 # the 2-core machine the reference run was made on; each job takes 1 core
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true   # a job killed mid-way is redone (training resumes from its checkpoint)
