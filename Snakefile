"""CLARS-DQN reproduction pipeline: train every configuration of the paper's experiments, evaluate
each model on the training and the unseen layouts, record rollouts, and derive the paper's tables,
figures and a verdict on each of its claims.

    snakemake --cores 2                                    # the pinned run (= workflow/profiles/default)
    snakemake -n                                           # what is left to do
    snakemake --workflow-profile workflow/profiles/smoke   # a few minutes, into build/smoke/
    snakemake --cores 1 verify                             # re-derive tables and claims, diff them
    snakemake --cores 2 study                              # the learning study's runs (learning.md)

The data flow and the layout of results/ are in README.md; the rules are in workflow/rules/.
"""

import os
import sys
from pathlib import Path

from snakemake.utils import min_version

min_version("9.0")

# The rules call `clars` and `python`: take them from the environment Snakemake itself runs in, so
# `.venv/bin/snakemake` works without activating the virtual environment first.
os.environ["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])


envvars:
    "PATH",  # the rules' commands are found on it (and a remote executor passes it on)

sys.path.insert(0, str(Path(workflow.basedir) / "workflow" / "scripts"))
import pipeline  # noqa: E402  (workflow/scripts/pipeline.py: run ids, roles, clars train arguments)


configfile: "workflow/config.yaml"


report: "workflow/report/workflow.rst"  # `snakemake --report report.html`: the tables, figures and CLAIMS.md, captioned


try:  # a config the workflow cannot run stops here, in one line
    pipeline.check_config(config, pipeline.config_sources(workflow))
except pipeline.ConfigError as err:
    print(f"snakemake: error: {err}", file=sys.stderr)
    sys.exit(2)


include: "workflow/rules/common.smk"


wildcard_constraints:
    run_id="|".join(map(re.escape, RUNS)),
    seed=r"\d+",
    layout=r"[A-Za-z0-9_]+",
    method="|".join(COMPARED),
    figure="|".join(pipeline.FIGURES),


include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/report.smk"
include: "workflow/rules/study.smk"


rule all:
    default_target: True
    input:
        ALL_OUTPUTS,


rule trained:
    """Every configuration trained and evaluated on every layout, without the report: the target
    of a wave of seeds trained beside the pinned ones (`--config 'seeds=[3,4]'`)."""
    input:
        ALL_SUMMARIES,
        ALL_EVALS,
