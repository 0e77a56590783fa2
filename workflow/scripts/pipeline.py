"""What the pipeline runs: the training configurations, their ids, their roles in the paper's
tables and figures, and what each run's `clars train` reads (its method, switches and config file).

The Snakefile (which trains every configuration once) and the table, figure and claim scripts
(which look runs up by their role) both import this module, so they cannot disagree about which
run is which. It imports no torch: Snakemake loads it on every invocation.
"""

from __future__ import annotations

import json
import os
import re
import shlex
from dataclasses import dataclass
from pathlib import Path

import yaml

from clars.algos import (  # noqa: F401  (BASELINES: for the scripts)
    BASELINES,
    CLARS_PARTS,
    METHODS,
    REFERENCE_METHODS,
    curriculum_mismatch,
    keys_not_read,
)
from clars.config import ConfigError, validate
from clars.envs.layouts import N_TASKS
from clars.envs.mapfile import read_map
from clars.errors import ClarsError
from clars.io import METRICS  # noqa: F401  (the train rule's output name)

# The methods' names in the tables: the paper's, in the order of its tables, then the reference
# methods (clars.algos).
LABELS = {**METHODS, **REFERENCE_METHODS}
ABLATION_LABELS = {"full": "CLARS-DQN", "no_ars": "CLARS-DQN w/o ARS", "no_per": "CLARS-DQN w/o PER",
                   "no_cl": "CLARS-DQN w/o CL"}

TABLES = ("table2_training", "table3_unseen", "table4_time", "table5_ars_breakdown", "table6_memory",
          "table7_ablation", "table_s1_weight_sensitivity")
TABLE_FORMATS = ("md", "csv", "tex")
FIGURES = ("fig2_rewards", "fig2_rewards_total", "fig3_weight_sensitivity", "fig4_ablation",
           "fig_greedy_success", "fig_on_train_map", "fig_w_r_in", "fig_intrinsic_reward", "fig_trajectories")
FIGURE_FORMATS = ("png", "pdf")
# rliable's aggregates beside Table 3 (workflow/scripts/rliable_report.py, its own extra): written by
# the `rliable` target (`snakemake --cores 1 rliable`), which the default target does not include.
RLIABLE_TABLES = ("table3_rliable",)
RLIABLE_FIGURES = ("fig_rliable_profiles",)

# Written into each run folder by the train rule before training starts: the commit of the code
# the run was trained with (workflow/scripts/provenance.py stamp), read by PROVENANCE.json.
TRAINED_AT = "trained_at.json"


@dataclass(frozen=True)
class Run:
    """One training configuration: ``clars train <method> [--no-PART ...]`` on the config with
    ``sets`` over it. ``off`` names the parts of CLARS-DQN (clars.algos.CLARS_PARTS) an ablation
    switches off."""

    id: str
    method: str
    off: frozenset[str] = frozenset()
    sets: tuple[tuple[str, object], ...] = ()

    def __post_init__(self):
        if not self.off <= set(CLARS_PARTS) or (self.off and self.method != "clars_dqn"):
            raise ValueError(f"run {self.id}: only clars_dqn has parts to switch off ({', '.join(CLARS_PARTS)})")

    @property
    def flags(self) -> tuple[str, ...]:
        return tuple(f"--no-{part}" for part in CLARS_PARTS if part in self.off)

    @property
    def has_ars(self) -> bool:
        return self.method == "clars_dqn" and "ars" not in self.off

    @property
    def has_curriculum(self) -> bool:
        """Trains on the curriculum's maps before the training map (CLARS-DQN and its ablations but no-CL)."""
        return self.method == "clars_dqn" and "cl" not in self.off


def weight_tag(w) -> str:
    """The weight as it appears in a run id: 0.1 → "0.1", 1 → "1"."""
    return f"{w:g}"


def iddqn_run(w) -> Run:
    return Run(f"iddqn_w{weight_tag(w)}", "iddqn", sets=(("iddqn_weight", w),))


def ars_dqn_run(w) -> Run:
    """ARS-DQN of the weight study: CLARS-DQN without the curriculum (PER kept), at weight w."""
    return Run(f"ars_dqn_w{weight_tag(w)}", "clars_dqn", frozenset({"cl"}), (("ars_weight", w),))


def main_runs(config: dict) -> dict[str, Run]:
    """The paper's comparison (Tables 2-3, Figure 2), by method in the order of clars.algos.METHODS:
    each method's run under its own name, IDDQN's at ``iddqn_weight`` (it is also the weight study's)."""
    return {m: iddqn_run(config["iddqn_weight"]) if m == "iddqn" else Run(m, m) for m in METHODS}


def reference_runs(config: dict) -> dict[str, Run]:
    """The methods the paper lacks that the config's ``reference_methods`` names, by method."""
    unknown = [m for m in config["reference_methods"] if m not in REFERENCE_METHODS]
    if unknown:
        raise ValueError(f"reference_methods: {unknown[0]!r} is not a reference method "
                         f"(one of: {', '.join(REFERENCE_METHODS)})")
    return {m: Run(m, m) for m in config["reference_methods"]}


def compared_runs(config: dict) -> dict[str, Run]:
    """The rows of Tables 2-3 and the curves of Figure 2: the paper's comparison, then the reference methods."""
    return {**main_runs(config), **reference_runs(config)}


def ablation_runs(config: dict) -> dict[str, Run]:
    """Table 7 and Figure 4. Without the curriculum CLARS-DQN is ARS-DQN, so the no-CL ablation is
    the weight study's run at ``ars_weight`` (trained once)."""
    return {"full": Run("clars_dqn", "clars_dqn"),
            "no_ars": Run("clars_dqn_no_ars", "clars_dqn", frozenset({"ars"})),
            "no_per": Run("clars_dqn_no_per", "clars_dqn", frozenset({"per"})),
            "no_cl": ars_dqn_run(config["ars_weight"])}


def sensitivity_runs(config: dict) -> dict[str, dict[float, Run]]:
    """Figure 3: ARS-DQN and IDDQN at every weight of ``sensitivity_weights``."""
    weights = config["sensitivity_weights"]
    return {"ars_dqn": {w: ars_dqn_run(w) for w in weights}, "iddqn": {w: iddqn_run(w) for w in weights}}


def ars_dqn_main(config: dict) -> Run:
    """The ARS-DQN of the cost analysis (Tables 4-6): the one at the default ``ars_weight``."""
    return ars_dqn_run(config["ars_weight"])


def all_runs(config: dict) -> dict[str, Run]:
    """Every configuration to train, by id, each once although several roles may share it."""
    runs: dict[str, Run] = {}
    groups = [*compared_runs(config).values(), *ablation_runs(config).values(),
              *(run for by_w in sensitivity_runs(config).values() for run in by_w.values())]
    for run in groups:
        if runs.setdefault(run.id, run) != run:  # two different configurations under one id: a bug here
            raise ValueError(f"run id {run.id} names both {runs[run.id]} and {run}")
    return runs


def unseen_layouts(config: dict) -> list[str]:
    """The evaluation layouts that no method trained on."""
    seen = {config["train_map"], *config["curriculum_stages"]}
    return [layout for layout in config["eval_layouts"] if layout not in seen]


# ---- config plumbing ---------------------------------------------------------------------------


def config_sources(workflow) -> str:
    """Where Snakemake's config came from, for an error to name, in the order each layers over the
    last: the workflow's config file, those of --configfile (or a profile), then --config."""
    given = [Path(f).absolute() for f in workflow.config_settings.configfiles]
    own = [f for f in workflow.configfiles if Path(f).absolute() not in given]
    files = [os.path.relpath(f) if Path(f).absolute().is_relative_to(Path.cwd()) else str(f) for f in [*own, *given]]
    return " + ".join(files + (["--config"] if workflow.config_settings.config else []))


def check_config(config: dict, source: str) -> None:
    """Raise ConfigError (one line naming ``source``) for a config the workflow cannot run, before
    any job: the schema's rules, then what a schema cannot say (each layout a map with its task set
    in maps/, each reference method one that exists)."""
    retype_cli_lists(config)
    validate(config, source)
    for layout in dict.fromkeys([*config["eval_layouts"], config["train_map"], *config["curriculum_stages"]]):
        named = re.fullmatch(r"\w+", layout, re.ASCII)
        if named and Path(map_file(layout)).is_file() and not Path(tasks_file(layout)).is_file():
            raise ConfigError(f"{source}: layout {layout!r}: {map_file(layout)} has no task set beside it; draw one "
                              f"with `clars check-map {map_file(layout)} --write-tasks {N_TASKS}`")
        if not (named and all(Path(f).is_file() for f in (map_file(layout), tasks_file(layout)))):  # the rules' inputs
            raise ConfigError(f"{source}: layout {layout!r}: no map of that name with its task set in maps/ (the "
                              "pipeline takes layout names from there; a .map path works for clars train and clars "
                              "evaluate by hand)")
        try:
            height, width = read_map(map_file(layout)).shape
        except ClarsError as err:  # a malformed map: its file, line and problem
            raise ConfigError(f"{source}: layout {layout!r}: {err}") from None
        if (height, width) != (config["grid_size"], config["grid_size"]):  # every run trains and is judged at one size
            raise ConfigError(f"{source}: layout {layout!r}: {map_file(layout)} is {height}x{width}, but grid_size is "
                              f"{config['grid_size']} (`clars maps --size {config['grid_size']}` redraws the layouts)")
    if problem := curriculum_mismatch(config):  # every workflow trains CLARS-DQN with its curriculum
        raise ConfigError(f"{source}: {problem}")
    try:
        all_runs(config)
    except ValueError as err:
        raise ConfigError(f"{source}: {err}") from None


def read_yaml(path) -> dict:
    return yaml.safe_load(Path(path).read_text(encoding="utf-8"))


def retype_cli_lists(config: dict) -> None:
    """Snakemake parses ``--config seeds=[0,1]`` (and a profile's ``config:``) with YAML's base
    loader, which keeps every list element a string; read those elements as YAML so the schema
    sees numbers. Elements of lists from config files are already typed and pass unchanged."""
    for key, value in config.items():
        if isinstance(value, list):
            config[key] = [yaml.safe_load(v) if isinstance(v, str) else v for v in value]


def training_config(config: dict, run: Run) -> dict:
    """The config keys that determine a run's training (not those it never reads:
    clars.algos.keys_not_read), with the run's own overrides."""
    ignored = keys_not_read(run.method, run.off)
    cfg = {k: v for k, v in config.items() if k not in ignored}
    cfg.update(run.sets)
    return cfg


def run_config_text(config: dict, run: Run) -> str:
    """The file `clars train --config` reads for ``run``: the keys its training reads, as
    Snakemake's config gives them, in the config's order (the rest are the package defaults)."""
    return yaml.safe_dump(training_config(config, run), sort_keys=False, allow_unicode=True, width=10**6)


def train_args(run: Run) -> str:
    """``<method> [--no-PART ...]`` for ``clars train``; the values come from the run's config file."""
    return shlex.join([run.method, *run.flags])


def map_file(name: str, maps_dir: str = "maps") -> str:
    """The file a layout name stands for (as `clars.envs.mapfile.load_map` resolves it); a path stays."""
    return name if "/" in name or name.endswith(".map") else f"{maps_dir}/{name}.map"


def tasks_file(name: str, maps_dir: str = "maps") -> str:
    return map_file(name, maps_dir).removesuffix(".map") + ".tasks.csv"


def training_inputs(run: Run, config: dict) -> list[str]:
    """The map files a run trains on, and the task set of its final evaluation."""
    names = [config["train_map"]]
    if run.has_curriculum:
        names = [*config["curriculum_stages"], config["train_map"]]
    files = [map_file(name) for name in dict.fromkeys(names)]
    return [*files, tasks_file(config["train_map"])]


def config_json(config: dict, order: dict | None = None) -> str:
    """The config as JSON, keys in ``order``'s order (the base file's) and any others after."""
    keys = [*(k for k in (order or {}) if k in config), *(k for k in config if k not in (order or {}))]
    return json.dumps({k: config[k] for k in keys})


CONFIG_HEADER = ("# The config this results folder was produced with (workflow/config.yaml after profile and\n"
                 "# command-line overrides). Written by workflow/scripts/write_config.py; do not edit.\n")


def config_text(config: dict) -> str:
    """The text of a results folder's config.yaml (the effective_config rule's output)."""
    return CONFIG_HEADER + yaml.safe_dump(config, sort_keys=False, default_flow_style=None, width=100)


def config_file_stale(config: dict, order: dict, path) -> bool:
    """Whether ``path`` (a results folder's config.yaml) exists and holds another config than this
    one, as the effective_config rule would write it (through its JSON parameter)."""
    path = Path(path)
    return path.is_file() and path.read_text(encoding="utf-8") != config_text(json.loads(config_json(config, order)))
