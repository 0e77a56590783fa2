# Names and paths shared by the rules. Run ids and roles come from workflow/scripts/pipeline.py.

import re

from snakemake.exceptions import WorkflowError

R = config["results_dir"].rstrip("/")  # per-run outputs, tables, CLAIMS.md, logs, benchmarks
F = config["figures_dir"].rstrip("/")
SEEDS = config["seeds"]
LAYOUTS = config["eval_layouts"]
try:
    RUNS = pipeline.all_runs(config)  # run id -> pipeline.Run, every configuration once
except ValueError as err:  # an unknown reference method
    raise WorkflowError(str(err)) from None
MAIN = pipeline.main_runs(config)  # method -> Run of the paper's comparison (CLAIMS.md)
COMPARED = pipeline.compared_runs(config)  # MAIN, then the reference methods (Tables 2-3, Figure 2, rollouts)
ROLLOUT_SEED = SEEDS[0]

for _layout in [*LAYOUTS, config["train_map"], *config["curriculum_stages"]]:
    if not re.fullmatch(r"[A-Za-z0-9_]+", _layout):
        raise WorkflowError(f"config: layout {_layout!r}: the pipeline takes layout names from maps/ "
                            "(a .map path works for clars train and clars evaluate by hand)")

BASE_CONFIG = pipeline.read_yaml("workflow/config.yaml")  # its key order is results/config.yaml's


def settled(files):
    """Inputs whose modification time is ignored (Snakemake's ancient): a fresh clone checks files
    out in any order, and committed runs must not look stale because a map was written later.
    A job whose inputs are rebuilt in the same invocation still reruns."""
    return [ancient(f) for f in files]


def run_dir(run_id, seed):
    return f"{R}/runs/{run_id}/seed{seed}"


def run_files(run_id, seed, *names):
    return [f"{run_dir(run_id, seed)}/{name}" for name in names]


def summaries(runs):
    return [f for run in runs for seed in SEEDS for f in run_files(run.id, seed, "summary.json")]


def metrics(runs):
    return [f for run in runs for seed in SEEDS for f in run_files(run.id, seed, pipeline.METRICS)]


def evals(runs, layouts=LAYOUTS):
    return [f"{R}/eval/{run.id}/seed{seed}/{layout}.json" for run in runs for seed in SEEDS for layout in layouts]


ABLATION = pipeline.ablation_runs(config)
SENSITIVITY = pipeline.sensitivity_runs(config)

TABLE_FILES = [f"{R}/tables/{name}.{ext}" for name in pipeline.TABLES for ext in pipeline.TABLE_FORMATS]
FIGURE_FILES = [f"{F}/{name}.{ext}" for name in pipeline.FIGURES for ext in pipeline.FIGURE_FORMATS]
ROLLOUT_FILES = [f"{R}/rollouts/{method}/{layout}.rrd" for method in COMPARED for layout in LAYOUTS]
TRAIN_BENCHMARKS = [f"{R}/benchmarks/train/{run_id}/seed{seed}.tsv" for run_id in RUNS for seed in SEEDS]
EVAL_BENCHMARKS = [f"{R}/benchmarks/eval/{run_id}/seed{seed}/{layout}.tsv"
                   for run_id in RUNS for seed in SEEDS for layout in LAYOUTS]
ALL_OUTPUTS = [f"{R}/config.yaml", *TABLE_FILES, f"{R}/CLAIMS.md", f"{R}/tables/claims.csv", *FIGURE_FILES,
               *ROLLOUT_FILES, f"{R}/PROVENANCE.json"]
