"""``clars bench``: the paper's section 4.2 measured here, every configuration side by side in one
process on one machine.

Every method trains the same fixed amount (``--episodes`` episodes on fishbone, the default
config, one torch thread); repeat ``r`` trains every method with seed ``r``, one method after the
other, so slow phases of a shared machine hit all methods alike. Each figure is the median over the
repeats with the min–max spread. The sections of ``bench.json`` / ``bench.md``:

* ``methods``: wall time per 100 episodes of DQN, IDDQN, EPPE-DQN, Count-based DQN, ARS-DQN and
  CLARS-DQN and its ratio to DQN (paper Table 4), and the *network limit*: the time the same
  number of Q updates, ARS updates and acting forward passes take alone on pre-built tensors,
  i.e. the run with every cost but the networks' removed.
* ``breakdown``: ARS-DQN's time split by the training loop's own timers into ARS-specific work,
  DQN network work and everything else (paper Table 5).
* ``memory``: parameters and their bytes per network and per method (paper Table 6).
* ``sb3``: Stable-Baselines3 DQN with the same network, batch, buffer, schedule and episodes
  (optional ``bench`` extra; skipped with a note when not installed).
* ``scale``: DQN and CLARS-DQN at grid sizes 12, the default (16) and 32, with 1 and 2 torch threads.
* ``targets``: the project's speed targets, measured value, met or missed.

What is timed: the training phase, from the first Q update to the end of the run, whose cost per
episode is set by the N_Q gradient steps every episode gets. The episodes before it only fill the
buffer and cost a fraction of a second; counting them would make the time per 100 episodes depend
on how many of them a short run has. The benchmark starts learning once the buffer holds one batch
(``learning_starts = batch_size`` instead of the config's 500, which an untrained, crashing policy
may take 250+ episodes to collect), so every seed reaches the training phase within a short run:
this moves where the window opens, not what an episode in it costs. The figures come from the
``wall`` timers every run writes to ``metrics.jsonl``, so the final greedy evaluation (outside the
training loop) is not counted.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from clars import layouts, mapfile
from clars.common import METRICS, cpu_model, training_device
from clars.config import load_config, validate
from clars.io import atomic_write, write_json
from clars.nets import GridCNN

# (label, module, clars_dqn switches or None, trains the ARS networks)
METHODS = {
    "dqn": ("DQN", "clars.dqn", None, False),
    "iddqn": ("IDDQN", "clars.iddqn", None, False),
    "eppe_dqn": ("EPPE-DQN", "clars.eppe_dqn", None, False),
    "count_dqn": ("Count-based DQN", "clars.count_dqn", None, False),
    "ars_dqn": ("ARS-DQN", "clars.clars_dqn", {"cl": False}, True),
    "clars_dqn": ("CLARS-DQN", "clars.clars_dqn", {}, True),
}
SCALE_METHODS = ("dqn", "clars_dqn")
BASE_SIZE = layouts.DEFAULT_SIZE  # the maps in maps/, the config's grid_size
SCALE_SIZES = (12, BASE_SIZE, 32)
SCALE_THREADS = (1, 2)

# Paper section 4.2 (Tables 4-6), for reference in the report.
PAPER_SECONDS = {"dqn": 8.83, "ars_dqn": 11.04}
PAPER_RATIO = {"dqn": 1.0, "iddqn": 1.015, "eppe_dqn": 1.038, "count_dqn": 1.065, "ars_dqn": 11.04 / 8.83}
PAPER_BREAKDOWN = {"ars": (1.99, 0.180), "network": (0.54, 0.049), "other": (8.51, 0.771)}
PAPER_MEMORY_MB = {"dqn": 19.22, "ars_dqn": 38.43}

# Targets of the project (reported, never asserted).
TARGET_ARS_RATIO = 1.10
TARGET_LIMIT_MULTIPLE = 1.2
TARGET_SB3_SPEEDUP = 2.0

# Defaults sized for <= ~8 minutes on an idle 2-core machine; --quick only checks the benchmark itself.
DEFAULT_EPISODES, DEFAULT_REPEATS = 72, 3
QUICK_EPISODES, QUICK_REPEATS = 24, 1
# Two changes to the default config, neither of which changes the cost of a training episode:
# learning starts once the buffer holds one batch (the default 500 transitions take 150 to 250+
# untrained episodes, which a short run may never get past), and the final evaluation after
# training (never timed) uses few tasks.
BENCH_OVERRIDES = {"final_eval_tasks": 20}  # and learning_starts = batch_size (bench_config)
# --quick: small batches and few updates, so every section has numbers within seconds.
QUICK_OVERRIDES = {"final_eval_tasks": 4, "batch_size": 16, "gradient_steps": 1,
                   "curriculum_eval_tasks": 4, "target_update_steps": 4}
# Two torch threads more than this many times slower per Q update than one: the cores are busy
# with other work, and runs with two threads would only measure the contention (for minutes).
CONTENDED = 2.0


def log(message: str):
    print(message, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------------------------
# One timed run of a clars method


def train_method(method: str, cfg: dict, seed: int, out: Path) -> dict:
    _, module, switches, _ = METHODS[method]
    train = importlib.import_module(module).train
    if switches is None:
        return train(cfg, seed, out)
    from clars.clars_dqn import Switches

    return train(cfg, seed, out, switches=Switches(**switches))


def schedule(records: list[dict], cfg: dict) -> dict:
    """Which episodes of a run updated the Q-network and ran ARS, from the episode lengths.

    Both happen after an episode is stored, once the buffer holds ``learning_starts`` transitions,
    on every ``update_every_episodes``-th (``ars_every_episodes``-th) episode: the loops' own rule."""
    episode = np.array([r["episode"] for r in records])
    stored = np.minimum(np.cumsum([r["length"] for r in records]), cfg["buffer_size"])
    ready = stored >= cfg["learning_starts"]
    q_update = ready & (episode % cfg["update_every_episodes"] == 0)
    ars_update = ready & (episode % cfg["ars_every_episodes"] == 0)
    return {"q_update": q_update, "ars_update": ars_update}


def measure_run(method: str, cfg: dict, seed: int, out: Path) -> dict:
    """Train once and read back the timed window (first Q update to the end) and its work counts."""
    cpu0, wall0 = time.process_time(), time.perf_counter()
    summary = train_method(method, cfg, seed, out)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    records = [json.loads(line) for line in (out / METRICS).read_text().splitlines()]
    plan = schedule(records, cfg)
    # The window opens at the first episode with a Q update; before it the buffer only fills.
    # A run too short to train at all (--quick) is timed whole.
    start = int(np.argmax(plan["q_update"])) if plan["q_update"].any() else 0
    base = records[start - 1]["wall"] if start else dict.fromkeys(("network", "ars", "other", "total"), 0.0)
    end = records[-1]["wall"]
    window = records[start:]
    n = len(window)
    per_100 = {k: round(100 * (end[k] - base[k]) / n, 4) for k in ("network", "ars", "other", "total")}
    env_steps = sum(r["length"] for r in window)
    expected = cfg["gradient_steps"] * int(plan["q_update"].sum())
    if expected != summary["gradient_steps"]:
        log(f"  note: {method} seed {seed}: {summary['gradient_steps']} gradient steps, the schedule says {expected}")
    ars_steps = cfg["ars_steps"] * int(plan["ars_update"].sum()) if METHODS[method][3] else 0
    return {
        "seed": seed,
        "episodes": len(records),
        "window_start_episode": start + 1,
        "window_episodes": n,
        "seconds_per_100_episodes": per_100["total"],
        "wall_per_100_episodes": per_100,
        "counts": {
            "gradient_steps": summary["gradient_steps"],
            "ars_steps": ars_steps,
            "env_steps": env_steps,
            # One batched forward per step of all n_envs copies, estimated from the episode lengths.
            "acting_forwards": math.ceil(env_steps / cfg["n_envs"]),
        },
        "process_cpu_seconds": round(cpu, 3),
        "process_wall_seconds": round(wall, 3),
        "parameters": summary["parameters"],
        "parameter_bytes": summary["parameter_bytes"],
    }


# ---------------------------------------------------------------------------------------------
# The network limit: the same network work alone, on pre-built tensors


def network_limit(method: str, cfg: dict, counts: dict, seed: int = 0) -> float:
    """Seconds that ``counts`` Q updates (forward, backward, clipping, Adam, target forward and
    copies), ARS updates and acting forward passes take with nothing else in the loop.

    The batches are random label matrices built before the clock starts, so the figure is what
    the run would cost if acting, replay and bookkeeping were free."""
    from clars.clars_dqn import critic_loss, intrinsic_reward_network, meta_gradient_loss
    from clars.dqn import adam, gradient_step, td_loss

    size, batch_size, n_envs = cfg["grid_size"], cfg["batch_size"], cfg["n_envs"]
    device = training_device(cfg)
    gen = torch.Generator().manual_seed(seed)

    def labels(n):
        return torch.randint(0, 4, (n, size, size), generator=gen, dtype=torch.int8).to(device)

    def batch():
        return {"obs": labels(batch_size), "next_obs": labels(batch_size),
                "action": torch.randint(0, 4, (batch_size,), generator=gen).to(device),
                "reward": torch.randn(batch_size, generator=gen).to(device),
                "done": torch.zeros(batch_size, device=device),
                "g_ex": torch.randn(batch_size, generator=gen).to(device)}

    batches = [batch() for _ in range(4)]
    acting = [labels(n_envs) for _ in range(4)]
    switches = METHODS[method][2]
    per = switches is not None and switches.get("per", True)  # PER's importance weights in the loss
    weights = torch.rand(batch_size, generator=gen).to(device) if per else None
    q_net, target_net = GridCNN(size, size, 4).to(device), GridCNN(size, size, 4).to(device)
    target_net.load_state_dict(q_net.state_dict())
    optimizer = adam(q_net.parameters(), cfg["learning_rate"])
    ars = METHODS[method][3]
    if ars:
        r_eta, critic = intrinsic_reward_network(size).to(device), GridCNN(size, size, 1).to(device)
        eta_optimizer = adam(r_eta.parameters(), cfg["ars_learning_rate"])
        critic_optimizer = adam(critic.parameters(), cfg["critic_learning_rate"])
    copies = torch.arange(n_envs, device=device)

    t0 = time.perf_counter()
    for i in range(counts["gradient_steps"]):
        loss, _ = td_loss(q_net, target_net, batches[i % 4], cfg["gamma"], weights)
        gradient_step(optimizer, loss, cfg["max_grad_norm"])
        if (i + 1) % cfg["target_update_steps"] == 0:
            target_net.load_state_dict(q_net.state_dict())
    for i in range(counts["ars_steps"]):
        b = batches[i % 4]
        value = critic(b["obs"]).squeeze(1)
        gradient_step(eta_optimizer, meta_gradient_loss(r_eta, q_net, value, b, 0.1), cfg["max_grad_norm"])
        gradient_step(critic_optimizer, critic_loss(value, b), cfg["max_grad_norm"])
    with torch.inference_mode():
        for i in range(counts["acting_forwards"]):
            greedy = q_net(acting[i % 4]).argmax(1)
            if ars:
                r_eta(acting[i % 4])[copies, greedy]
    if device.type == "cuda":
        torch.cuda.synchronize()  # the clock stops when the queued kernels have run
    return time.perf_counter() - t0


# ---------------------------------------------------------------------------------------------
# The peer: Stable-Baselines3 DQN with the same network and schedule


def sb3_run(cfg: dict, seed: int, episodes: int, dqn_run: dict) -> dict:
    """Train SB3 DQN for ``episodes`` episodes and time the same window as a clars run.

    Raises ImportError when stable-baselines3 (the ``bench`` extra) is not installed."""
    import gymnasium
    import stable_baselines3
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
    from torch import nn

    class GridFeatures(BaseFeaturesExtractor):
        """clars' GridCNN up to its hidden layer; SB3's Q head (net_arch=[]) is then our last layer."""

        def __init__(self, observation_space):
            height, width = observation_space.shape
            net = GridCNN(height, width, 4)
            super().__init__(observation_space, features_dim=net.head[0].out_features)
            self.register_buffer("codes", net.codes.float(), persistent=False)
            self.body = nn.Sequential(*net.features, *net.head[:-1])

        def forward(self, obs):
            return self.body((obs.unsqueeze(1) == self.codes).float())  # SB3 hands over float labels

    class EpisodeClock(BaseCallback):
        """Records the time and step count at the end of each episode; stops after ``episodes``."""

        def __init__(self):
            super().__init__()
            self.times, self.steps = [], []

        def _on_step(self):
            for done in self.locals["dones"]:
                if done:
                    self.times.append(time.perf_counter())
                    self.steps.append(self.num_timesteps)
            return len(self.times) < episodes

    env = gymnasium.make("clars/GridPath-v0", map=cfg["train_map"], max_steps=cfg["max_steps"],
                         collision_penalty=cfg["collision_penalty"], goal_reward=cfg["goal_reward"],
                         step_penalty=cfg["step_penalty"])
    # SB3 schedules ε and the target copy in env steps, clars in episodes and gradient steps: the
    # clars DQN run of the same seed says how many steps those are.
    steps_per_episode = max(dqn_run["counts"]["env_steps"] / dqn_run["window_episodes"], 1.0)
    total = 100 * max(episodes, 1) * cfg["max_steps"]  # an upper bound; the callback stops first
    decay_steps = cfg["epsilon_fraction"] * episodes * steps_per_episode
    model = stable_baselines3.DQN(
        "MlpPolicy", env, learning_rate=cfg["learning_rate"], buffer_size=cfg["buffer_size"],
        learning_starts=cfg["learning_starts"], batch_size=cfg["batch_size"], tau=1.0, gamma=cfg["gamma"],
        train_freq=(cfg["update_every_episodes"], "episode"), gradient_steps=cfg["gradient_steps"],
        target_update_interval=max(1, round(cfg["target_update_steps"] / cfg["gradient_steps"] * steps_per_episode)),
        exploration_fraction=decay_steps / total, exploration_initial_eps=cfg["epsilon_start"],
        exploration_final_eps=cfg["epsilon_end"], max_grad_norm=cfg["max_grad_norm"],
        policy_kwargs={"features_extractor_class": GridFeatures, "net_arch": [], "normalize_images": False},
        seed=seed, device=str(training_device(cfg)), verbose=0)
    clock = EpisodeClock()
    cpu0, wall0 = time.process_time(), time.perf_counter()
    model.learn(total_timesteps=total, callback=clock)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    env.close()
    # SB3 trains after an episode once more than learning_starts steps are stored; the window
    # opens at that episode's end, as the clars window opens with its first Q update.
    start = next((i for i, s in enumerate(clock.steps) if s > cfg["learning_starts"]), None)
    n = 0 if start is None else len(clock.times) - 1 - start
    if n <= 0:  # a run too short to have a training phase: time all of it
        start, n = None, len(clock.times)
    t_start = wall0 if start is None else clock.times[start]
    return {
        "seed": seed,
        "episodes": len(clock.times),
        "window_episodes": n,
        "seconds_per_100_episodes": round(100 * (clock.times[-1] - t_start) / n, 4),
        "env_steps": clock.steps[-1] if clock.steps else 0,
        "gradient_steps": int(model._n_updates),
        "process_cpu_seconds": round(cpu, 3),
        "process_wall_seconds": round(wall, 3),
        "parameters": sum(p.numel() for p in model.q_net.parameters()),
    }


# ---------------------------------------------------------------------------------------------
# Maps of other sizes for the scale section


def write_scale_maps(folder: Path, size: int, n_tasks: int):
    """The training layouts at ``size`` with their fixed task sets (a run's final evaluation reads
    ``<map>.tasks.csv`` beside its ``.map``), in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    for i, name in enumerate(layouts.TRAINING):
        blocked = layouts.LAYOUTS[name](size)
        mapfile.write_map(folder / f"{name}.map", blocked)
        mapfile.write_tasks(folder / f"{name}.tasks.csv",
                            layouts.make_tasks(blocked, n_tasks, np.random.default_rng([layouts.TASK_SEED, i])))


def scale_config(cfg: dict, size: int, folder: Path) -> dict:
    """``cfg`` on ``size``×``size`` maps from ``folder``; the horizon stays 5 × the side, as the config's."""
    cfg = dict(cfg, grid_size=size, max_steps=5 * size, train_map=str(folder / f"{cfg['train_map']}.map"),
               curriculum_stages=[str(folder / f"{name}.map") for name in cfg["curriculum_stages"]])
    return validate(cfg, f"clars bench (grid size {size})")


# ---------------------------------------------------------------------------------------------
# Aggregation


def spread(values) -> dict:
    values = [v for v in values if v is not None]
    if not values:
        return {"median": None, "min": None, "max": None}
    return {"median": round(statistics.median(values), 4), "min": round(min(values), 4), "max": round(max(values), 4)}


def methods_section(runs: dict) -> dict:
    """Per method: median time per 100 episodes, the ratio to DQN (median of the per-repeat ratios,
    each pairing the two methods of one repeat) and the network limit (measured right after each
    run, so a run and its limit see the same machine)."""
    dqn = runs["dqn"]
    section = {}
    for method, method_runs in runs.items():
        seconds = spread([r["seconds_per_100_episodes"] for r in method_runs])
        ratio = spread([r["seconds_per_100_episodes"] / d["seconds_per_100_episodes"]
                        for r, d in zip(method_runs, dqn, strict=True)])
        limit = spread([r["limit"]["seconds_per_100_episodes"] for r in method_runs])
        multiple = spread([r["limit"]["wall_over_limit"] for r in method_runs])
        section[method] = {
            "label": METHODS[method][0],
            "seconds_per_100_episodes": seconds["median"],
            "spread": [seconds["min"], seconds["max"]],
            "ratio_to_dqn": ratio["median"],
            "ratio_spread": [ratio["min"], ratio["max"]],
            "limit_seconds_per_100_episodes": limit["median"],
            "limit_spread": [limit["min"], limit["max"]],
            "wall_over_limit": multiple["median"],
            "wall_over_limit_spread": [multiple["min"], multiple["max"]],
            "paper_seconds_per_100_episodes": PAPER_SECONDS.get(method),
            "paper_ratio_to_dqn": round(PAPER_RATIO[method], 4) if method in PAPER_RATIO else None,
            "runs": method_runs,
        }
    return section


def breakdown_section(ars_runs: list[dict]) -> dict:
    parts = {}
    for part in ("ars", "network", "other", "total"):
        s = spread([r["wall_per_100_episodes"][part] for r in ars_runs])
        share = spread([r["wall_per_100_episodes"][part] / r["wall_per_100_episodes"]["total"] for r in ars_runs])
        parts[part] = {"seconds_per_100_episodes": s["median"], "spread": [s["min"], s["max"]],
                       "share": share["median"]}
    return {"method": "ars_dqn", "parts": parts,
            "paper": {k: {"seconds_per_100_episodes": s, "share": f} for k, (s, f) in PAPER_BREAKDOWN.items()},
            "note": "ars = r_eta while acting + the meta-gradient and critic updates; network = the Q-network's "
                    "updates; other = acting, environment, replay, tensor building, logging."}


def memory_section(runs: dict) -> dict:
    section = {}
    dqn_bytes = sum(runs["dqn"][0]["parameter_bytes"].values())
    for method, method_runs in runs.items():
        run = method_runs[0]
        total = sum(run["parameter_bytes"].values())
        section[method] = {
            "label": METHODS[method][0],
            "networks": {name: {"parameters": run["parameters"][name], "bytes": run["parameter_bytes"][name]}
                         for name in run["parameters"]},
            "total_parameters": sum(run["parameters"].values()),
            "total_bytes": total,
            "total_mb": round(total / 1e6, 3),
            "ratio_to_dqn": round(total / dqn_bytes, 4),
            "paper_mb": PAPER_MEMORY_MB.get(method),
        }
    return section


def sb3_section(sb3_runs: list[dict] | None, dqn_runs: list[dict], note: str) -> dict:
    if sb3_runs is None:
        return {"available": False, "note": note}
    import stable_baselines3

    seconds = spread([r["seconds_per_100_episodes"] for r in sb3_runs])
    speedup = spread([s["seconds_per_100_episodes"] / d["seconds_per_100_episodes"]
                      for s, d in zip(sb3_runs, dqn_runs, strict=True)])
    return {
        "available": True,
        "version": stable_baselines3.__version__,
        "seconds_per_100_episodes": seconds["median"],
        "spread": [seconds["min"], seconds["max"]],
        "clars_dqn_seconds_per_100_episodes": spread([r["seconds_per_100_episodes"] for r in dqn_runs])["median"],
        "ratio_clars_to_sb3": round(1 / speedup["median"], 4),
        "speedup": speedup["median"],
        "speedup_spread": [speedup["min"], speedup["max"]],
        "note": note,
        "runs": sb3_runs,
    }


def scale_section(scale_runs: dict, probe: dict, skipped: list[int]) -> dict:
    """``scale_runs[(size, threads)][method]`` → runs; each figure also as a multiple of the default size, 1 thread.

    ``probe``: seconds of one Q update per thread count, measured before the thread runs; the thread
    counts in ``skipped`` were too slow (busy cores) to be worth training with."""
    base = {m: spread([r["seconds_per_100_episodes"] for r in scale_runs[(BASE_SIZE, 1)][m]])["median"]
            for m in SCALE_METHODS}
    rows = []
    for (size, threads), by_method in sorted(scale_runs.items()):
        row = {"grid_size": size, "threads": threads}
        for method, method_runs in by_method.items():
            s = spread([r["seconds_per_100_episodes"] for r in method_runs])
            row[method] = {"seconds_per_100_episodes": s["median"], "spread": [s["min"], s["max"]],
                           "relative_to_base": round(s["median"] / base[method], 4) if base[method] else None,
                           "parameter_bytes": sum(method_runs[0]["parameter_bytes"].values())}
        rows.append(row)
    note = "" if not skipped else (
        f"{' and '.join(map(str, skipped))} threads skipped: one Q update took "
        f"{', '.join(f'{1000 * probe[n]:.0f} ms' for n in skipped)} against {1000 * probe[1]:.0f} ms with 1 thread "
        f"(more than {CONTENDED:g}x slower), so other processes hold the cores; rerun on an idle machine.")
    return {"base": {"grid_size": BASE_SIZE, "threads": 1}, "rows": rows,
            "q_update_seconds_by_threads": {str(n): v for n, v in probe.items()}, "skipped_threads": skipped,
            "note": note}


def targets_section(result: dict) -> list[dict]:
    methods = result["methods"]
    targets = [{"target": f"ARS-DQN / DQN time per 100 episodes <= {TARGET_ARS_RATIO:.2f}",
                "measured": methods["ars_dqn"]["ratio_to_dqn"],
                "met": methods["ars_dqn"]["ratio_to_dqn"] <= TARGET_ARS_RATIO}]
    for method in ("dqn", "clars_dqn"):
        multiple = methods[method]["wall_over_limit"]
        targets.append({"target": f"{METHODS[method][0]} wall <= {TARGET_LIMIT_MULTIPLE} x network limit",
                        "measured": multiple, "outside_network_share": round(max(0.0, 1 - 1 / multiple), 4),
                        "met": multiple <= TARGET_LIMIT_MULTIPLE})
    sb3 = result["sb3"]
    targets.append({"target": f"clars DQN >= {TARGET_SB3_SPEEDUP:g}x faster than SB3 DQN",
                    "measured": sb3.get("speedup"),
                    "met": None if not sb3["available"] else sb3["speedup"] >= TARGET_SB3_SPEEDUP})
    return targets


# ---------------------------------------------------------------------------------------------
# Report


def _fmt(value, digits=2):
    return "–" if value is None else f"{value:.{digits}f}"


def _range(pair, digits=2):
    return "–" if pair[0] is None else f"{pair[0]:.{digits}f}–{pair[1]:.{digits}f}"


def markdown(result: dict) -> str:
    m, s = result["machine"], result["settings"]
    lines = [
        "# CLARS training-speed benchmark (paper section 4.2)",
        "",
        f"CPU: {m['cpu']} ({m['cores']} cores); torch {m['torch']}, {m['threads']} thread(s) unless stated; "
        f"numpy {m['numpy']}, Python {m['python']}. Load average before/after: "
        f"{', '.join(f'{x:.2f}' for x in m['load_average_start'])} / "
        f"{', '.join(f'{x:.2f}' for x in m['load_average_end'])}; the runs got "
        f"{100 * m['cpu_share']:.0f}% of a core (median process CPU time / wall time).",
        "",
        f"Each run: {s['episodes']} episodes on {s['map']} with the default config"
        f"{' (quick: ' + ', '.join(f'{k}={v}' for k, v in s['config_overrides'].items()) + ')' if s['quick'] else ''}; "
        f"{s['repeats']} repeat(s) with seeds {s['seeds']}, every method once per repeat. Figures are the median "
        f"(min–max) over the repeats; times count the episodes from the first Q update to the end "
        f"(the first ~{s['median_window_start']} episodes only fill the buffer). "
        f"The whole benchmark took {result['bench_seconds']:.0f} s.",
        "",
        "## Time per 100 episodes (paper Table 4)",
        "",
        "| Method | s / 100 episodes | ratio to DQN | paper s | paper ratio | network limit s | wall / limit |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for row in (result["methods"][m] for m in METHODS):  # the paper's order (the JSON's keys are sorted)
        lines.append(
            f"| {row['label']} | {_fmt(row['seconds_per_100_episodes'])} ({_range(row['spread'])}) "
            f"| {_fmt(row['ratio_to_dqn'], 3)} ({_range(row['ratio_spread'], 3)}) "
            f"| {_fmt(row['paper_seconds_per_100_episodes'])} | {_fmt(row['paper_ratio_to_dqn'], 3)} "
            f"| {_fmt(row['limit_seconds_per_100_episodes'])} ({_range(row['limit_spread'])}) "
            f"| {_fmt(row['wall_over_limit'], 3)} ({_range(row['wall_over_limit_spread'], 3)}) |")
    lines += [
        "",
        "The network limit is the time the run's own number of Q updates (forward, backward, clipping, Adam, "
        "target forward), ARS updates and batched acting forward passes take alone, on pre-built random label "
        "tensors, measured right after each run (same machine load); wall / limit (median of the per-run "
        "ratios) is how far the training loop is from it.",
        "",
        "## ARS-DQN time breakdown (paper Table 5)",
        "",
        "| Part | s / 100 episodes | share | paper s | paper share |",
        "| --- | --- | --- | --- | --- |",
    ]
    b = result["breakdown"]
    names = {"ars": "ARS-specific", "network": "DQN network", "other": "other", "total": "total"}
    for part in ("ars", "network", "other", "total"):
        row = b["parts"][part]
        paper = b["paper"].get(part, {"seconds_per_100_episodes": 11.04, "share": 1.0})
        lines.append(f"| {names[part]} | {_fmt(row['seconds_per_100_episodes'])} ({_range(row['spread'])}) "
                     f"| {100 * row['share']:.1f}% | {paper['seconds_per_100_episodes']:.2f} "
                     f"| {100 * paper['share']:.1f}% |")
    lines += ["", b["note"], "", "## Parameter memory (paper Table 6)", "",
              "| Method | networks (parameters each) | parameters | MB | ratio to DQN | paper MB |",
              "| --- | --- | --- | --- | --- | --- |"]
    for row in (result["memory"][m] for m in METHODS):
        nets = ", ".join(f"{k} {v['parameters']:,}" for k, v in row["networks"].items())
        lines.append(f"| {row['label']} | {nets} | {row['total_parameters']:,} | {row['total_mb']:.2f} "
                     f"| {row['ratio_to_dqn']:.2f} | {_fmt(row['paper_mb'])} |")
    lines += ["", "MB = 10^6 bytes of float32 parameters of every network the method holds while training "
              "(optimizer state and replay buffer not counted).", "", "## Peer: Stable-Baselines3 DQN", ""]
    sb3 = result["sb3"]
    if sb3["available"]:
        lines += [
            "| Implementation | s / 100 episodes | clars speed-up |",
            "| --- | --- | --- |",
            f"| clars DQN | {_fmt(sb3['clars_dqn_seconds_per_100_episodes'])} | |",
            f"| SB3 DQN {sb3['version']} | {_fmt(sb3['seconds_per_100_episodes'])} ({_range(sb3['spread'])}) "
            f"| {_fmt(sb3['speedup'])}× ({_range(sb3['speedup_spread'])}) |",
            "",
        ]
    lines += [sb3["note"], "", "## Scale", "",
              "| Grid | threads | DQN s / 100 ep | × base | CLARS-DQN s / 100 ep | × base |",
              "| --- | --- | --- | --- | --- | --- |"]
    for row in result["scale"]["rows"]:
        d, c = row["dqn"], row["clars_dqn"]
        lines.append(f"| {row['grid_size']}×{row['grid_size']} | {row['threads']} "
                     f"| {_fmt(d['seconds_per_100_episodes'])} ({_range(d['spread'])}) | {_fmt(d['relative_to_base'])} "
                     f"| {_fmt(c['seconds_per_100_episodes'])} ({_range(c['spread'])}) "
                     f"| {_fmt(c['relative_to_base'])} |")
    for n in result["scale"]["skipped_threads"]:
        lines.append(f"| {BASE_SIZE}×{BASE_SIZE} | {n} | skipped: cores busy | | skipped | |")
    probe = ", ".join(f"{n} thread(s) {1000 * v:.1f} ms"
                      for n, v in result["scale"]["q_update_seconds_by_threads"].items())
    lines += ["", f"Base: {BASE_SIZE}×{BASE_SIZE}, 1 thread (the runs of the first table); the other rows have "
              f"{len(result['settings']['scale_seeds'])} repeat(s) (seeds {result['settings']['scale_seeds']}). "
              "Other sizes use the "
              "layouts generated at that size and a horizon of 5 × the side. One Q update on a pre-built "
              f"{BASE_SIZE}×{BASE_SIZE} batch: {probe}. {result['scale']['note']}".rstrip(), "", "## Targets", "",
              "| Target | measured | result |", "| --- | --- | --- |"]
    for t in result["targets"]:
        verdict = "not measured" if t["met"] is None else ("met" if t["met"] else "missed")
        share = t.get("outside_network_share")
        extra = "" if share is None else f" ({100 * share:.0f}% outside the networks)"
        lines.append(f"| {t['target']} | {_fmt(t['measured'], 3)}{extra} | {verdict} |")
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------------------------------------
# The benchmark


def bench_config(episodes: int, quick: bool) -> tuple[dict, dict]:
    """The default config with the benchmark's overrides; returns (config, overrides as applied)."""
    cfg = load_config()
    overrides = dict(BENCH_OVERRIDES, **(QUICK_OVERRIDES if quick else {}), episodes=episodes)
    overrides["learning_starts"] = overrides.get("batch_size", cfg["batch_size"])
    return validate(dict(cfg, **overrides), "clars bench"), overrides


def thread_probe(cfg: dict, threads: int, updates: int = 6) -> float:
    """Median seconds of one Q update with ``threads`` torch threads (pre-built batch)."""
    from clars.dqn import adam, gradient_step, td_loss

    torch.set_num_threads(threads)
    try:
        size, b = cfg["grid_size"], cfg["batch_size"]
        q_net, target_net = GridCNN(size, size, 4), GridCNN(size, size, 4)
        optimizer = adam(q_net.parameters(), cfg["learning_rate"])
        batch = {"obs": torch.randint(0, 4, (b, size, size), dtype=torch.int8),
                 "next_obs": torch.randint(0, 4, (b, size, size), dtype=torch.int8),
                 "action": torch.randint(0, 4, (b,)), "reward": torch.zeros(b), "done": torch.zeros(b)}
        times = []
        for _ in range(updates + 2):
            t0 = time.perf_counter()
            gradient_step(optimizer, td_loss(q_net, target_net, batch, cfg["gamma"])[0], cfg["max_grad_norm"])
            times.append(time.perf_counter() - t0)
        return statistics.median(times[2:])
    finally:
        torch.set_num_threads(1)


def run_bench(episodes: int, repeats: int, quick: bool = False, workdir: Path | None = None) -> dict:
    """Every run of the benchmark, in one process; returns the content of bench.json."""
    started = time.perf_counter()
    load_start = os.getloadavg()
    cfg, overrides = bench_config(episodes, quick)
    threads = torch.get_num_threads()
    seeds = list(range(repeats))
    scale_seeds = seeds[:max(1, repeats - 1)]  # one repeat fewer: the 32×32 runs cost ~3.5× a default-size run
    try:
        import stable_baselines3  # noqa: F401

        sb3_note = ("SB3 steps one environment and acts with one forward pass per step; clars steps "
                    f"{cfg['n_envs']} copies with one batched forward. Same CNN (SB3 features extractor + "
                    "net_arch=[]), batch, buffer, learning rate, learning start, gradient steps per episode; "
                    "SB3's loss is Huber where clars uses the squared TD error (same cost), and its ε decay and "
                    "target copy are in env steps, set from the clars DQN run of the same seed.")
    except ImportError:
        sb3_note = "skipped: stable-baselines3 is not installed (pip install 'clars[bench]')"
    sb3_available = sb3_note.startswith("SB3")

    with tempfile.TemporaryDirectory(prefix="clars-bench-", dir=workdir) as tmp:
        tmp = Path(tmp)
        counter = iter(range(10**6))

        def run(method, run_cfg, seed, n_threads=1, limit=False):
            torch.set_num_threads(n_threads)
            try:
                result = measure_run(method, run_cfg, seed, tmp / f"run{next(counter)}-{method}-s{seed}")
                if limit:  # right after the run, so that both see the same load on the machine
                    seconds = network_limit(method, run_cfg, result["counts"])
                    per_100 = 100 * seconds / result["window_episodes"]
                    result["limit"] = {"seconds": round(seconds, 4), "seconds_per_100_episodes": round(per_100, 4),
                                       "wall_over_limit": round(result["seconds_per_100_episodes"] / per_100, 4)}
            finally:
                torch.set_num_threads(1)
            log(f"  {method:<10} grid {run_cfg['grid_size']:>2}, {n_threads} thread(s), seed {seed}: "
                f"{result['seconds_per_100_episodes']:7.2f} s / 100 episodes ({result['window_episodes']} timed)"
                + (f", {result['limit']['wall_over_limit']:.2f}x its network limit" if limit else ""))
            return result

        torch.set_num_threads(1)
        try:
            runs = {m: [] for m in METHODS}
            sb3_runs = [] if sb3_available else None
            for seed in seeds:
                log(f"repeat {seed + 1}/{repeats}: methods")
                for method in METHODS:
                    runs[method].append(run(method, cfg, seed, limit=True))
                if sb3_available:
                    sb3_runs.append(sb3_run(cfg, seed, episodes, runs["dqn"][-1]))
                    log(f"  {'sb3_dqn':<10} grid {cfg['grid_size']:>2}, 1 thread(s), seed {seed}: "
                        f"{sb3_runs[-1]['seconds_per_100_episodes']:7.2f} s / 100 episodes")

            configs = {}
            for size in SCALE_SIZES:
                if size != BASE_SIZE:
                    folder = tmp / f"maps{size}"
                    write_scale_maps(folder, size, cfg["final_eval_tasks"])
                    configs[size, 1] = scale_config(cfg, size, folder)
            probe = {n: round(thread_probe(cfg, n), 5) for n in SCALE_THREADS}
            skipped = [n for n in SCALE_THREADS if probe[n] > CONTENDED * probe[1]]
            configs.update({(BASE_SIZE, n): cfg for n in SCALE_THREADS if n != 1 and n not in skipped})
            scale_runs = {(BASE_SIZE, 1): {m: runs[m] for m in SCALE_METHODS}}
            for seed in scale_seeds:
                log(f"repeat {seed + 1}/{len(scale_seeds)}: scale")
                for (size, n_threads), run_cfg in configs.items():
                    by_method = scale_runs.setdefault((size, n_threads), {m: [] for m in SCALE_METHODS})
                    for method in SCALE_METHODS:
                        by_method[method].append(run(method, run_cfg, seed, n_threads))
        finally:
            torch.set_num_threads(threads)

    all_runs = [r for rs in runs.values() for r in rs]
    result = {
        "schema": "clars-bench/1",
        "machine": {
            "cpu": cpu_model(), "cores": os.cpu_count(), "torch": torch.__version__, "numpy": np.__version__,
            "python": sys.version.split()[0], "platform": sys.platform, "threads": 1, "device": cfg["device"],
            "load_average_start": [round(x, 2) for x in load_start],
            "load_average_end": [round(x, 2) for x in os.getloadavg()],
            "cpu_share": round(statistics.median(r["process_cpu_seconds"] / r["process_wall_seconds"]
                                                 for r in all_runs), 3),
        },
        "settings": {
            "episodes": episodes, "repeats": repeats, "seeds": seeds, "scale_seeds": scale_seeds, "quick": quick,
            "map": cfg["train_map"],
            "config_overrides": overrides,
            "median_window_start": int(statistics.median(r["window_start_episode"] for r in all_runs)),
            "timed_window": "episodes from the first Q update to the end of the run, from metrics.jsonl wall timers",
        },
        "methods": methods_section(runs),
        "breakdown": breakdown_section(runs["ars_dqn"]),
        "memory": memory_section(runs),
        "sb3": sb3_section(sb3_runs, runs["dqn"], sb3_note),
        "scale": scale_section(scale_runs, probe, skipped),
    }
    result["targets"] = targets_section(result)
    result["bench_seconds"] = round(time.perf_counter() - started, 1)
    return result


def cli_bench(args):
    """Entry of ``clars bench``: run, print the Markdown table, write bench.json and bench.md."""
    episodes = args.episodes or (QUICK_EPISODES if args.quick else DEFAULT_EPISODES)
    repeats = args.repeats or (QUICK_REPEATS if args.quick else DEFAULT_REPEATS)
    result = run_bench(episodes, repeats, quick=args.quick)
    out = Path(args.out)
    write_json(out / "bench.json", result)
    report = markdown(result)
    atomic_write(out / "bench.md", report)
    print(report)
    log(f"wrote {out / 'bench.json'} and {out / 'bench.md'}")


if __name__ == "__main__":
    from clars.cli import main

    main(["bench", *sys.argv[1:]])
