# Names and paths shared by the rules. Run ids and roles come from workflow/scripts/pipeline.py.

import re
from urllib.parse import quote

R = config["results_dir"].rstrip("/")  # per-run outputs, tables, CLAIMS.md, logs, benchmarks
F = config["figures_dir"].rstrip("/")
SEEDS = config["seeds"]
LAYOUTS = config["eval_layouts"]
RUNS = pipeline.all_runs(config)  # run id -> pipeline.Run, every configuration once
MAIN = pipeline.main_runs(config)  # method -> Run of the paper's comparison (CLAIMS.md)
COMPARED = pipeline.compared_runs(config)  # MAIN, then the reference methods (Tables 2-3, Figure 2, rollouts)
ROLLOUT_SEED = SEEDS[0]

BASE_CONFIG = pipeline.read_yaml("workflow/config.yaml")  # its key order is results/config.yaml's


def config_changed():
    """The effective_config rule's input: none while the results' config.yaml holds this config;
    after a change, a marker touched now, so that the rule (and with it every table, figure and
    CLAIMS.md) reruns also where Snakemake has no record of the last run (a fresh clone), which its
    params trigger needs. Snakemake's own folder holds the marker; the rule removes it."""
    if not pipeline.config_file_stale(config, BASE_CONFIG, f"{R}/config.yaml"):
        return []
    marker = Path(".snakemake", "clars", quote(R, safe=""), "config_changed")  # one flat name per results folder
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.touch()
    return [str(marker)]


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


# ---- what the report rules read (workflow/rules/report.smk) ----------------------------------------

ALL_SUMMARIES = summaries(RUNS.values())
ALL_EVALS = evals(RUNS.values())
ALL_METRICS = metrics(RUNS.values())
ARS_SENSITIVITY = list(SENSITIVITY["ars_dqn"].values())
FIRST_SEED_MODELS = {run.id: run_files(run.id, ROLLOUT_SEED, "model.safetensors", "summary.json")
                     for run in RUNS.values()}

# A script's own code and the modules of workflow/scripts it imports (`imports`, besides analysis,
# the stats it imports, and pipeline, which every script uses) are inputs: editing one redoes its outputs.
def scripts(name, *imports):
    modules = dict.fromkeys((name, *imports, "analysis", "stats", "pipeline"))
    return [f"workflow/scripts/{module}.py" for module in modules]


# Written by `clars bench --out {R}/benchmarks`, outside the DAG: an input of the claims only where it
# exists, so a fresh results folder still builds (the time claims T4 and T5 are then "not tested", no
# controlled benchmark). Not settled: a newer benchmark re-derives CLAIMS.md.
BENCH_JSON = f"{R}/benchmarks/bench.json"


# `verify`'s re-derived files, for a look after a diff, and its log, outside the results folder.
_VERIFY_NAME = re.sub(r"[^A-Za-z0-9_.-]+", "_", R)
VERIFY_DIR, VERIFY_LOG = f"build/verify/{_VERIFY_NAME}", f"build/verify/logs/{_VERIFY_NAME}.log"


def curves(runs):
    """What a curve figure reads: metrics, and summaries (a curriculum run's stage changes)."""
    runs = list(runs)
    return [*metrics(runs), *summaries(runs)]


FIGURE_INPUTS = {
    "fig2_rewards": curves(COMPARED.values()),
    "fig2_rewards_total": curves(COMPARED.values()),
    "fig3_weight_sensitivity": curves(r for by_w in SENSITIVITY.values() for r in by_w.values()),
    "fig4_ablation": curves(ABLATION.values()),
    "fig_greedy_success": curves(COMPARED.values()),
    "fig_on_train_map": curves(COMPARED.values()),
    "fig_w_r_in": curves(ARS_SENSITIVITY),
    "fig_intrinsic_reward": [*(f for run in [ABLATION["full"], *ARS_SENSITIVITY] for f in FIRST_SEED_MODELS[run.id]),
                             pipeline.map_file(config["train_map"]), pipeline.tasks_file(config["train_map"])],
    "fig_trajectories": [
        *(f for run in MAIN.values() for f in FIRST_SEED_MODELS[run.id]),
        *(f for layout in pipeline.unseen_layouts(config) for f in (pipeline.map_file(layout), pipeline.tasks_file(layout))),
        *(f"{R}/eval/{run.id}/seed{ROLLOUT_SEED}/{layout}.json" for run in MAIN.values()  # where the methods differ
          for layout in pipeline.unseen_layouts(config)),
    ],
}


def results_folder(wc, input):
    """A report rule's results folder, where its input config lies (``{R}/config.yaml``)."""
    return os.path.dirname(input.config)
