"""The methods: the registry (the paper's methods in the order of its tables, the reference
methods, each method's config keys), the one list the CLI, the benchmark and the pipeline read,
and one module per method (``clars.algos.<method>``, each with its ``train``). This file imports
nothing heavy: Snakemake loads it on every invocation."""

import importlib

from clars.envs.mapfile import map_path

METHODS = {"dqn": "DQN", "iddqn": "IDDQN", "eppe_dqn": "EPPE-DQN", "count_dqn": "Count-based DQN",
           "clars_dqn": "CLARS-DQN"}
BASELINES = ("dqn", "iddqn", "eppe_dqn", "count_dqn")
# Reference methods the paper does not have: `clars train` runs them, and the pipeline trains those
# its config's reference_methods names as reference rows of Tables 2-3 and Figure 2; CLAIMS.md and
# the benchmark read METHODS only.
REFERENCE_METHODS = {"her_dqn": "DQN + HER (not in the paper)"}
CLARS_PARTS = ("ars", "per", "cl")  # the parts of CLARS-DQN an ablation can switch off

# Keys only the workflow reads (its seeds, layouts, report settings): no run reads them, so changing
# one neither retrains a run nor stops a checkpoint from resuming.
PIPELINE_KEYS = ("seeds", "reference_methods", "sensitivity_weights", "eval_layouts", "rollout_episodes",
                 "bootstrap_samples", "smoothing_window", "results_dir", "figures_dir")

# The config keys that only one method reads (workflow/config.yaml's method sections), and those
# CLARS-DQN reads only while a part is on; every other training key is shared by every method. A run is
# stale only when a key it reads changes, so tuning ARS retrains neither DQN nor CLARS-DQN without
# ARS (tests/test_training.py checks that the other keys change nothing).
PART_KEYS = {
    "ars": ("ars_weight", "ars_learning_rate", "critic_learning_rate", "ars_update_every", "ars_window", "tau_min",
            "ars_reward", "ars_reward_init", "ars_after_exploration"),
    "per": ("per_alpha", "per_beta_start", "per_eps"),
    "cl": ("curriculum_stages", "curriculum_eval_every", "curriculum_eval_tasks", "curriculum_threshold",
           "curriculum_restart_exploration"),
}

# Keys added after runs that are still pinned were trained, with the value that reproduces what
# those runs did without them: a summary that lacks such a key was trained with that value.
ADDED_KEYS = {"ars_reward": "network", "ars_after_exploration": False, "curriculum_restart_exploration": False,
              "td_loss": "squared", "ars_reward_init": "zero"}
OWN_KEYS = {
    "iddqn": ("iddqn_weight",),
    "eppe_dqn": ("eppe_weight", "eppe_adapt_every", "eppe_adapt_rate"),
    "count_dqn": ("count_beta",),
    "clars_dqn": tuple(key for part in CLARS_PARTS for key in PART_KEYS[part]),
    "her_dqn": ("her_strategy", "her_k", "her_reward", "her_collisions"),
}


def module(method: str):
    """``clars.algos.<method>``, the module whose ``train`` runs ``method``."""
    return importlib.import_module(f"clars.algos.{method}")


def keys_not_read(method: str, off=()) -> set[str]:
    """The config keys a run of ``method`` with the CLARS parts ``off`` switched off never reads:
    the workflow's, the other methods' own keys and the switched-off parts'."""
    return {*PIPELINE_KEYS, *(key for other, keys in OWN_KEYS.items() if other != method for key in keys),
            *(key for part in off for key in PART_KEYS[part])}


def curriculum_mismatch(cfg: dict) -> str | None:
    """What is wrong, if the curriculum does not end at the training map (the map a run trains on
    last and is judged on); None when it does."""
    last, judged = cfg["curriculum_stages"][-1], cfg["train_map"]
    if map_path(last).resolve() == map_path(judged).resolve():
        return None
    return (f"curriculum_stages ends at {last!r} but train_map is {judged!r}: a curriculum ends at the map a run is "
            f"judged on (end curriculum_stages at {judged!r})")
