"""The learning study behind the shared learner's settings: each candidate trained side by side
(same seeds, same budget) on the training layouts only (blank, rectangular, fishbone) or on empty
5×5 and 8×8 rooms made for cheap probes, never on the five unseen layouts; greedy success rate against
environment steps and against wall seconds.

    snakemake --cores 2 study                                   # every missing run, into build/study/
    snakemake --cores 2 build/study/SETTING/seed0/summary.json  # one run
    python workflow/scripts/learning_study.py report            # results/benchmarks/learning.*

Training is the Snakemake rules of workflow/rules/study.smk: one `clars train` job per setting and
seed (`train_args`), one torch thread each, resumable; the report reads only the runs' own files
(summary.json, metrics.jsonl.gz). Wall seconds are the runs' training timers, on
whatever else the machine was doing: compare them within one study, not across machines.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pipeline import Run, training_config

from clars.algos import ADDED_KEYS
from clars.io import atomic_write, metrics_lines

# Snakemake imports this file on every invocation (workflow/rules/study.smk reads SETTINGS and
# train_args), so what only the report needs (analysis and its scipy, the config's schema
# validation) is imported where the report uses it.

RUNS = Path("build/study")
OUT = Path("results/benchmarks")
TOY = RUNS / "maps" / "toy_blank5.map"  # a 5×5 empty room: seconds per run, for probes
ROOM = RUNS / "maps" / "room_blank8.map"  # an 8×8 empty room: a minute or two per run
# Each setting names every key in which it differs from workflow/config.yaml as it is now (the
# study ran while the defaults moved; `collect` refuses a run whose config is not what its
# setting gives today). The toy runs: a 5x5 map needs a short horizon and small batches.
TOY_CONFIG = ("grid_size=5", "max_steps=20", "n_envs=8", "learning_starts=100", "batch_size=32",
              "train_frequency=1", "learning_rate=0.002", "exploration_fraction=0.3", "total_steps=4000",
              "final_eval_tasks=100", "eval_tasks=100", "eval_every=500", "checkpoint_every=100000",
              f"train_map={TOY}", f"curriculum_stages=[{TOY}]")
# The room runs: the learner as it stood before the replay-ratio question, on an 8x8 room.
ROOM_CONFIG = ("grid_size=8", "max_steps=40", "total_steps=16000", "train_frequency=2", "exploration_fraction=0.3",
               "final_eval_tasks=300", "eval_every=1000", "checkpoint_every=100000", f"train_map={ROOM}",
               f"curriculum_stages=[{ROOM}]")
# The defaults the study ran under, before the decisive run made its values workflow/config.yaml's
# (issue 21): every setting starts from them, so a setting means today what it meant when it ran.
BEFORE_DECISIVE = ("total_steps=200000", "ars_reward=network", "ars_after_exploration=false",
                   "ars_learning_rate=0.00001")
# α_η before item 10 of learning.md lowered it: the ARS runs made before then.
OLD_ETA = "ars_learning_rate=0.0001"
# Half-length 16x16 runs for CLARS-DQN's parts: ε still reaches its floor at 40000 steps (PER's β
# anneals over the shorter run).
HALF_16 = ("total_steps=100000", "exploration_fraction=0.4", "train_map=blank")
# ARS as the decisive run sets it (learning.md item 15): a linear head on Q's features, from ε's floor.
FINAL_ARS = ("ars_reward=q_features", "ars_after_exploration=true", "ars_learning_rate=0.0001")
# `clars bench --peer --steps 100000`'s run of our DQN.
PEER_100K = ("train_map=blank", "total_steps=100000", "checkpoint_every=100000")
# The first 16x16 runs: the learner before the replay-ratio question.
FIRST_16 = ("total_steps=60000", "train_frequency=2", "exploration_fraction=0.3", "checkpoint_every=10000",
            "eval_every=2000")


@dataclass(frozen=True)
class Setting:
    name: str
    question: str  # which choice this run is evidence for
    method: str
    sets: tuple[str, ...] = ()
    off: tuple[str, ...] = ()  # the parts of CLARS-DQN switched off
    seeds: tuple[int, ...] = (0, 1, 2)

    @property
    def overrides(self) -> tuple[str, ...]:
        """Every key this setting's runs set, over workflow/config.yaml as it is now."""
        return (*BEFORE_DECISIVE, *self.sets)

    @property
    def run(self) -> Run:
        """The setting as the pipeline describes a configuration (its `--no-PART` flags, the keys it reads)."""
        return Run(self.name, self.method, frozenset(self.off))


SETTINGS = [
    Setting("toy_n1", "n-step targets", "dqn", (*TOY_CONFIG, "n_step=1")),
    Setting("toy_n3", "n-step targets", "dqn", (*TOY_CONFIG, "n_step=3")),
    # γ: toy_n1 is the same learner at the default γ = 0.95.
    Setting("toy_gamma0.99", "the discount", "dqn", (*TOY_CONFIG, "n_step=1", "gamma=0.99")),
    Setting("room_base", "learning speed", "dqn", ROOM_CONFIG),
    Setting("room_lr1e-3", "learning speed", "dqn", (*ROOM_CONFIG, "learning_rate=0.001")),
    Setting("room_freq1", "learning speed", "dqn", (*ROOM_CONFIG, "train_frequency=1")),
    Setting("room_batch128", "learning speed", "dqn", (*ROOM_CONFIG, "batch_size=128")),
    Setting("room_freq4", "learning speed", "dqn", (*ROOM_CONFIG, "train_frequency=4", "total_steps=32000")),
    Setting("room_freq4_16k", "learning speed", "dqn", (*ROOM_CONFIG, "train_frequency=4")),
    Setting("room_batch32", "learning speed", "dqn", (*ROOM_CONFIG, "batch_size=32", "total_steps=32000")),
    Setting("room_freq8", "learning speed", "dqn", (*ROOM_CONFIG, "train_frequency=8", "total_steps=64000")),
    Setting("room_ars_per", "CLARS-DQN's parts", "clars_dqn", (*ROOM_CONFIG, OLD_ETA), ("cl",)),
    Setting("room_per", "CLARS-DQN's parts", "clars_dqn", ROOM_CONFIG, ("cl", "ars")),
    Setting("room_ars", "CLARS-DQN's parts", "clars_dqn", (*ROOM_CONFIG, OLD_ETA), ("cl", "per")),
    Setting("room_double", "learning speed", "dqn", (*ROOM_CONFIG, "double_dqn=true")),
    Setting("room_target250", "learning speed", "dqn", (*ROOM_CONFIG, "target_update_steps=250")),
    Setting("blank_first", "the learner at 60000 steps (probe)", "dqn", (*FIRST_16, "train_map=blank"), seeds=(0,)),
    Setting("fishbone_first", "the learner at 60000 steps (probe)", "dqn", FIRST_16, seeds=(0,)),
    Setting("blank_default", "the default learner on blank", "dqn", ("train_map=blank",)),
    Setting("blank_ars", "CLARS-DQN's parts on 16x16 blank", "clars_dqn", ("train_map=blank", OLD_ETA),
            ("cl", "per"),
            seeds=(0,)),
    Setting("blank_per", "CLARS-DQN's parts on 16x16 blank", "clars_dqn", ("train_map=blank",), ("cl", "ars"),
            seeds=(0,)),
    Setting("blank_per_100k", "ARS on 16x16 blank", "clars_dqn", HALF_16, ("cl", "ars")),
    Setting("blank_ars_per_100k", "ARS on 16x16 blank", "clars_dqn", (*HALF_16, OLD_ETA), ("cl",)),
    # ARS's machinery running (r_η and V learn) but its reward weighted 0: separates the shaping's
    # effect from the code path's.
    Setting("blank_ars_w0_per_100k", "ARS on 16x16 blank", "clars_dqn", (*HALF_16, OLD_ETA, "ars_weight=0"),
            ("cl",), seeds=(0, 1)),
    # α_η, the step size of (13): at 1e-4 r_η ends at ±1 per action in every state (learning.md item 10).
    Setting("blank_ars_per_eta1e-5_100k", "ARS on 16x16 blank", "clars_dqn", (*HALF_16, "ars_learning_rate=0.00001"),
            ("cl",)),
    Setting("blank_ars_per_eta1e-6_100k", "ARS on 16x16 blank", "clars_dqn", (*HALF_16, "ars_learning_rate=0.000001"),
            ("cl",)),
    # Does the curriculum catch up when its last stage gets as many steps as the baselines' whole run?
    # The default config at twice its budget (ε and PER's β stretch with it, as in the paper profile).
    Setting("fishbone_clars_400k", "a longer budget for the curriculum (probe)", "clars_dqn", ("total_steps=400000",),
            seeds=(0, 1)),
    # The same budget for the baselines: does CLARS-DQN's 400000-step result beat theirs?
    Setting("fishbone_dqn_400k", "a longer budget for the curriculum (probe)", "dqn", ("total_steps=400000",),
            seeds=(0, 1)),
    Setting("fishbone_iddqn_400k", "a longer budget for the curriculum (probe)", "iddqn", ("total_steps=400000",),
            seeds=(0, 1)),
    # ExploRS's reward network starts at PyTorch's default initialisation, not at zero, and learns
    # faster than its policy: at α_η = 1e-4, does (13) then learn a reward of the state (r_η's best
    # move a shortest-path move more often than the best fixed move) instead of saturating per action?
    # (Its kept runs were trained when this candidate was a patch of the code, not yet the key
    # ars_reward_init: their records name it as the variant "eta_default_init".)
    Setting("blank_ars_per_eta_init_eta1e-4_100k", "ARS on 16x16 blank", "clars_dqn",
            (*HALF_16, OLD_ETA, "ars_reward_init=default"), ("cl",)),
    # The peer check's gap (peer.md): our DQN with SB3's Huber loss, in the peer check's own run
    # (`clars bench --peer --steps 100000`, whose runs of our DQN with the squared loss are peer.json's;
    # blank_100k checks on one seed that this setting is that run).
    Setting("blank_100k", "the peer gap", "dqn", PEER_100K, seeds=(0,)),
    # (Its kept runs were trained when td_loss was a patch of the code: their records say "huber".)
    Setting("blank_huber_100k", "the peer gap", "dqn", (*PEER_100K, "td_loss=huber")),
    # (13)'s best case: its maximiser under exact advantages (+1 at Q's greedy action, -1 elsewhere)
    # in r_η's place, centred as r_η is, at two small weights, beside PER alone (blank_per_100k).
    Setting("blank_oracle_w0.02_per_100k", "ARS given its fair chance", "clars_dqn",
            (*HALF_16, "ars_reward=oracle", "ars_weight=0.02"), ("cl",)),
    Setting("blank_oracle_w0.005_per_100k", "ARS given its fair chance", "clars_dqn",
            (*HALF_16, "ars_reward=oracle", "ars_weight=0.005"), ("cl",)),
    # A learnable (13) set up to learn a reward of the state: a linear head on Q's detached, centred
    # features (no per-action constant possible), switched on once ε is at its floor (V learns from
    # the start), at the α_η that saturated the CNN's r_η.
    Setting("blank_qfeat_late_eta1e-4_per_100k", "ARS given its fair chance", "clars_dqn",
            (*HALF_16, "ars_reward=q_features", "ars_after_exploration=true", OLD_ETA), ("cl",)),
    # The curriculum enters its last map with ε at its floor: does restarting ε on each new map help?
    # Beside fishbone_clars_400k (the same seeds, at the decisive run's budget).
    Setting("fishbone_clars_restart_eps_400k", "exploration at a stage change", "clars_dqn",
            ("total_steps=400000", "curriculum_restart_exploration=true"), seeds=(0, 1)),
    # The budget rule's probe (issue 21): CLARS-DQN with the learner of item 15 at 400000 steps.
    Setting("fishbone_clars_final_400k", "the decisive run's budget (probe)", "clars_dqn",
            ("total_steps=400000", *FINAL_ARS), seeds=(0, 1)),
    # Still learning at 400000 steps (item 17), so the rule's next probe: the same learner at 500000.
    Setting("fishbone_clars_final_500k", "the decisive run's budget (probe)", "clars_dqn",
            ("total_steps=500000", *FINAL_ARS), seeds=(0, 1)),
]
SETTING = {s.name: s for s in SETTINGS}
PROBE_MAPS = [str(p) for m in (TOY, ROOM) for p in (m, m.with_suffix(".tasks.csv"))]


def run_dir(setting: Setting, seed: int) -> Path:
    return RUNS / setting.name / f"seed{seed}"


def write_probe_maps():
    from clars.envs.layouts import make_tasks
    from clars.envs.mapfile import write_map, write_tasks

    for path, side, n_tasks in ((TOY, 5, 100), (ROOM, 8, 300)):
        if not path.exists():
            blocked = np.zeros((side, side), bool)
            path.parent.mkdir(parents=True, exist_ok=True)
            write_tasks(path.with_suffix(".tasks.csv"), make_tasks(blocked, n_tasks, np.random.default_rng(0)))
            write_map(path, blocked)


def train_args(setting: Setting, seed: int) -> str:
    """``clars train``'s arguments for one run of ``setting`` (study.smk's rule study_train)."""
    return shlex.join([setting.method, *setting.run.flags, "--seed", str(seed), "--out", str(run_dir(setting, seed)),
                       "--resume", "--threads", "1", *[arg for s in setting.overrides for arg in ("--set", s)]])


# ---- report: each finished run is kept as one small JSON file under results/benchmarks/learning/
# (its settings, summary figures and progress curve), and the report is drawn from those files.


def shaping_at_the_end(run: Path, map_name: str, n_states: int = 2000) -> dict:
    """What a finished ARS run's r_η does on ``n_states`` random states of its map: the mean and the
    share of positive values per action (0 or 1 for an action whose sign is the same in every
    state), the share saturated (|r_η| > 0.9), w·r_in at the actions ε-greedy does not prefer
    against the Q-network's action gap (largest minus second largest Q), and how often r_η's and
    Q's highest action is a shortest-path move, against two yardsticks: a random move (the share
    of moves that are) and the best fixed move (one action in every state, as a per-action r_η)."""
    import torch

    from clars.algos.clars_dqn import behaviour_centred
    from clars.envs.gridpath import TaskSampler
    from clars.envs.mapfile import load_map
    from clars.tools.evaluate import load_intrinsic, load_policy
    from clars.training.nets import labels_on_map

    q_net, summary = load_policy(run)
    r_eta = load_intrinsic(run)
    cfg = summary["config"]
    _, blocked = load_map(map_name)
    agents, goals = TaskSampler(blocked).sample(np.random.default_rng(0), n_states)
    labels = labels_on_map(blocked, agents, goals)
    with torch.no_grad():
        q_values, r_values = q_net(labels), r_eta(labels)
        r_in = torch.stack([behaviour_centred(r_values, q_values, torch.full((n_states,), a), cfg["epsilon_end"])
                            for a in range(r_values.shape[1])], 1)
    top2 = q_values.topk(2, dim=1).values
    gap = (top2[:, 0] - top2[:, 1]).numpy()
    others = np.ones(r_in.shape, bool)
    others[np.arange(n_states), q_values.argmax(1).numpy()] = False
    w_r_in = np.abs(cfg["ars_weight"] * r_in.numpy())
    optimal = shortest_path_moves(blocked, agents, goals)
    rows = np.arange(n_states)
    return {"map": map_name, "states": n_states,
            "r_eta_mean_per_action": [round(float(v), 3) for v in r_values.mean(0)],
            "r_eta_positive_per_action": [round(float(v), 3) for v in (r_values > 0).float().mean(0)],
            "r_eta_saturated": round(float((r_values.abs() > 0.9).float().mean()), 3),
            "median_abs_w_r_in_other_actions": round(float(np.median(w_r_in[others])), 4),
            "median_q_gap": round(float(np.median(gap)), 4),
            "share_where_w_r_in_exceeds_the_gap": round(float(np.mean(np.where(others, w_r_in, 0).max(1) > gap)), 3),
            "r_eta_best_is_a_shortest_path_move": round(float(optimal[rows, r_values.argmax(1).numpy()].mean()), 3),
            "q_best_is_a_shortest_path_move": round(float(optimal[rows, q_values.argmax(1).numpy()].mean()), 3),
            "shortest_path_moves_share": round(float(optimal.mean()), 3),
            "best_fixed_move_share": round(float(optimal.mean(0).max()), 3)}


def shortest_path_moves(blocked: np.ndarray, agents: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """(states, 4) bool: which of the moves (up, down, left, right) shortens the way to the goal."""
    from clars.envs.gridpath import MOVES, Rewards, _transition  # the environment's own move
    from clars.envs.oracle import distance_field

    fields = {goal: distance_field(blocked, goal) for goal in set(map(tuple, goals))}
    dist = np.stack([fields[tuple(goal)] for goal in goals])  # (states, H, W): moves to each state's goal
    rows = np.arange(len(agents))
    here = dist[rows, agents[:, 0], agents[:, 1]]
    optimal = np.zeros((len(agents), len(MOVES)), bool)
    for a in range(len(MOVES)):  # a collision leaves the agent where it was: no shorter
        moved = _transition(blocked, agents, goals, np.full(len(agents), a), Rewards())[0]
        optimal[:, a] = dist[rows, moved[:, 0], moved[:, 1]] == here - 1
    return optimal


def collect(out: Path):
    for setting in SETTINGS:
        for seed in setting.seeds:
            run = run_dir(setting, seed)
            if not (run / "summary.json").exists():
                continue
            summary = json.loads((run / "summary.json").read_text())
            from clars.config import load_config

            expected = load_config(overrides=list(setting.overrides))
            read = set(training_config(expected, setting.run)) - {"device"}  # the device changes no result
            changed = sorted(k for k in read if summary["config"].get(k, ADDED_KEYS.get(k)) != expected[k])
            if changed:
                sys.exit(f"{run}: trained with {changed[0]} = {summary['config'].get(changed[0])!r}, "
                         f"setting {setting.name} gives {expected[changed[0]]!r} now; retrain it or fix the setting")
            points = [(r["env_steps"], r["wall"]["total"], r["greedy_success_rate"])
                      for r in map(json.loads, metrics_lines(run)) if "greedy_success_rate" in r]
            record = {"setting": setting.name, "question": setting.question, "method": setting.method,
                      "flags": list(setting.run.flags), "sets": list(setting.sets), "seed": seed,
                      **{k: summary[k] for k in ("env_steps", "episodes", "gradient_steps", "wall", "final_eval")},
                      **{k: summary["config"][k] for k in ("train_frequency", "learning_starts", "batch_size")},
                      **({"stage_changes": summary["stage_changes"]} if "stage_changes" in summary else {}),
                      "curve": {"env_steps": [p[0] for p in points], "train_seconds": [p[1] for p in points],
                                "greedy_success_rate": [p[2] for p in points]}}
            if {"r_eta", "r_head"} & set(summary["parameters"]):
                record["shaping"] = shaping_at_the_end(run, summary["config"]["train_map"])
            path = out / "learning" / setting.name / f"seed{seed}.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            atomic_write(path, json.dumps(record, indent=1, sort_keys=True) + "\n")


def kept(out: Path) -> dict[str, list[dict]]:
    """The kept runs by setting, in SETTINGS order."""
    runs = {}
    for setting in SETTINGS:
        files = sorted((out / "learning" / setting.name).glob("seed*.json"))
        if files:
            runs[setting.name] = [json.loads(f.read_text()) for f in files]
    return runs


LEVEL = 0.9  # the greedy success rate a run is timed to


def first_at(run: dict, level: float = LEVEL) -> tuple[float, float, float]:
    """(environment steps, updates in batch-64 units, training seconds) at the first progress
    evaluation at or above ``level``; nan where the run never got there. Updates are counted in
    batch-64 units, i.e. scaled by batch size / 64: roughly their cost (measured here: 0.5x for a
    batch of 32, 1.65x for 128)."""
    curve = run["curve"]
    for steps, seconds, rate in zip(curve["env_steps"], curve["train_seconds"], curve["greedy_success_rate"],
                                    strict=True):
        if rate >= level:
            updates = max(0, (steps - run["learning_starts"]) // run["train_frequency"] + 1)
            return steps, updates * run["batch_size"] / 64, seconds
    return (float("nan"),) * 3


def report_table(runs: dict[str, list[dict]]) -> list[str]:
    rows = ["| setting | question | method | seed | map | env steps | gradient steps | train s "
            f"| greedy SR (fixed tasks) | best progress SR | to SR {LEVEL}: steps | updates (batch-64 units) | s |",
            "| --- | --- | --- | ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for name, group in runs.items():
        for run in group:
            final, curve = run["final_eval"], run["curve"]["greedy_success_rate"]
            method = " ".join([run["method"], *run["flags"], *([f"[{run['variant']}]"] if "variant" in run else [])])
            rows.append(f"| {name} | {run['question']} | {method} | {run['seed']} | {final['map']} "
                        f"| {run['env_steps']} "
                        f"| {run['gradient_steps']} | {run['wall']['total']:.0f} "
                        f"| {final['success_rate']:.3f} (of {final['n_tasks']}) "
                        f"| {max(curve, default=float('nan')):.2f} "
                        "| {:.0f} | {:.0f} | {:.0f} |".format(*first_at(run)))
    return rows


def convergence_table(runs: dict[str, list[dict]]) -> list[str]:
    """Per setting of two seeds or more on a 16×16 map: the convergence criterion (analysis.late_slope)."""
    from analysis import FLAT_CHANGE, LATE_FRACTION, late_slope

    rows = [f"| setting | seeds | env steps | greedy SR's change over the last {LATE_FRACTION:.0%} [95% interval] "
            f"| evaluations | verdict (flat: inside ±{FLAT_CHANGE}) |", "| --- | ---: | ---: | ---: | ---: | --- |"]
    for name, group in runs.items():
        if len(group) < 2 or group[0]["final_eval"]["map"] not in ("blank", "rectangular", "fishbone"):
            continue
        total = group[0]["env_steps"]
        slope = late_slope([(r["curve"]["env_steps"], r["curve"]["greedy_success_rate"]) for r in group], total)
        rows.append(f"| {name} | {len(group)} | {total} | {slope.change:+.3f} [{slope.lo:+.3f}, {slope.hi:+.3f}] "
                    f"| {slope.n_evaluations} | {slope.verdict} |")
    return rows


def shaping_table(runs: dict[str, list[dict]]) -> list[str]:
    """r_η at the end of each ARS run (`shaping_at_the_end`)."""
    rows = ["| setting | seed | map | mean r_η per action (up, down, left, right) | share > 0 per action "
            "| share saturated | median w·\\|r_in\\| at the other actions | median Q gap "
            "| states where it exceeds the gap | r_η's best move is a shortest-path move | Q's is "
            "| a random move is | the best fixed move is |",
            "| --- | ---: | --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |"]
    for name, group in runs.items():
        for run in group:
            if "shaping" in run:
                sh = run["shaping"]
                rows.append(f"| {name} | {run['seed']} | {Path(sh['map']).stem} "
                            f"| {', '.join(f'{v:+.2f}' for v in sh['r_eta_mean_per_action'])} "
                            f"| {', '.join(f'{v:.2f}' for v in sh['r_eta_positive_per_action'])} "
                            f"| {sh['r_eta_saturated']:.2f} | {sh['median_abs_w_r_in_other_actions']:.4f} "
                            f"| {sh['median_q_gap']:.4f} | {sh['share_where_w_r_in_exceeds_the_gap']:.2f} "
                            f"| {sh['r_eta_best_is_a_shortest_path_move']:.2f} "
                            f"| {sh['q_best_is_a_shortest_path_move']:.2f} | {sh['shortest_path_moves_share']:.2f} "
                            f"| {sh['best_fixed_move_share']:.2f} |")
    return rows


MAP_TITLES = {"toy_blank5": "a 5×5 empty room (probe map)", "room_blank8": "an 8×8 empty room (probe map)",
              "blank": "blank (16×16)", "fishbone": "fishbone (16×16)"}


def figure(runs: dict[str, list[dict]], path: Path):
    """Per map, greedy success against environment steps (top) and training seconds (bottom):
    each setting's mean over its seeds (bold) and each seed (thin)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def panel_of(group):  # per map, the ARS questions apart from the rest: few enough curves to tell apart
        return group[0]["final_eval"]["map"], "ARS" in group[0]["question"].split()  # not "CLARS-DQN's parts"

    order = lambda m: list(MAP_TITLES).index(m) if m in MAP_TITLES else len(MAP_TITLES)  # noqa: E731
    maps = sorted({panel_of(group) for group in runs.values()}, key=lambda panel: (order(panel[0]), panel[1]))
    fig, axes = plt.subplots(2, len(maps), figsize=(5.5 * len(maps), 8.5), squeeze=False)
    drawn = [0] * len(maps)  # settings drawn per panel so far: colours repeat across panels, not within one
    curriculum = [False] * len(maps)  # whether a panel has a run whose curriculum is on
    settings = {s.name: s for s in SETTINGS}  # `runs` is `kept`'s: by setting name
    for name, group in runs.items():
        col = maps.index(panel_of(group))
        by_curriculum = settings[name].run.has_curriculum
        curriculum[col] |= by_curriculum
        k = drawn[col]
        color = plt.get_cmap("tab20")((2 * k) % 20 + (k // 10) % 2)  # ten dark hues, then their light shades
        drawn[col] += 1
        for row, x_key in ((0, "env_steps"), (1, "train_seconds")):
            ax = axes[row, col]
            curves = [(np.array(r["curve"][x_key], float), np.array(r["curve"]["greedy_success_rate"])) for r in group]
            for x, y in curves:
                ax.plot(x, y, color=color, alpha=0.3, lw=0.8)
            # the mean only where every seed has data
            grid = np.linspace(max(x[0] for x, _ in curves), min(x[-1] for x, _ in curves), 60)
            mean = np.mean([np.interp(grid, x, y) for x, y in curves], axis=0)
            ax.plot(grid, mean, color=color, lw=2, label=f"{name} ({len(group)} seed{'s' * (len(group) > 1)}"
                    + ("; curriculum: its stages first)" if by_curriculum else ")"))
    for col, (name, ars) in enumerate(maps):
        title = f"trained and evaluated on {MAP_TITLES.get(name, name)}" + ("; the ARS questions" if ars else "")
        if curriculum[col]:  # its curve is on this map from the first step, its training is not
            title = (f"evaluated on {MAP_TITLES.get(name, name)}; trained on it\n"
                     "(curriculum runs, as marked: on their stages first)")
        axes[0, col].set_title(title, fontsize=10)
        axes[0, col].set_xlabel("environment steps (all copies)")
        axes[0, col].xaxis.set_major_formatter(lambda v, _: f"{v / 1000:g}k" if v else "0")  # no run-together labels
        axes[1, col].set_xlabel("training wall seconds (one core of a shared 2-core machine)")
        for row in (0, 1):
            axes[row, col].set_ylabel("greedy success rate\n(fixed tasks of the map)")
            axes[row, col].set_ylim(-0.02, 1.02)
            axes[row, col].grid(alpha=0.3)
        # one legend per column, under it and off the curves: both rows draw the same settings
        axes[1, col].legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    fig.suptitle("Learning study: greedy success rate during training "
                 "(bold: mean over seeds, thin: each seed; DQN unless the setting says otherwise, see learning.md)")
    fig.tight_layout()
    for suffix, extra in ((".png", {"dpi": 110, "metadata": {"Software": None}}),
                          (".pdf", {"metadata": {"CreationDate": None}})):
        fig.savefig(path.with_suffix(suffix), bbox_inches="tight", **extra)  # the legends below the panels too
    plt.close(fig)


def report(out: Path):
    collect(out)
    runs = kept(out)
    figure(runs, out / "learning.png")
    notes = out / "learning.md"
    text = notes.read_text() if notes.exists() else ""
    begin, end = "<!-- runs:begin (written by learning_study.py report) -->", "<!-- runs:end -->"
    table = "\n".join([begin, *report_table(runs), "", "r_η at the end of each ARS run, on 2000 random states of its "
                        "map (`shaping_at_the_end`):", "", *shaping_table(runs), "",
                        "Has each setting's curve flattened (the convergence criterion, `analysis.late_slope`: its "
                        "progress evaluations over the last 20% of the run):", "", *convergence_table(runs), end])
    if begin in text:
        text = text[: text.index(begin)] + table + text[text.index(end) + len(end):]
    else:
        text += "\n" + table + "\n"
    atomic_write(notes, text)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("maps", help="write the probe maps the toy and room settings train on (build/study/maps/)")
    r = sub.add_parser("report", help="keep the finished runs' figures; write learning.md's table, learning.png/pdf")
    r.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args(argv)
    if args.command == "maps":
        write_probe_maps()
    else:
        report(args.out)


if __name__ == "__main__":
    main()
