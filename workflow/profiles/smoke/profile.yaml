# The whole pipeline at toy size, in a few minutes on 2 cores, into build/smoke/ so that it never
# touches the pinned results:
#
#     snakemake --workflow-profile workflow/profiles/smoke     # or --profile workflow/profiles/smoke
#
# The overrides are a config file, not a `config:` list: a `--config key=value` given on the
# command line replaces a profile's whole `config:` list, which would silently send a smoke run
# into results/; a --config on top of this profile's configfile only changes its own key.
cores: 2
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
configfile: smoke.yaml   # beside this file; layered over workflow/config.yaml
