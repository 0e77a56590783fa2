"""``clars bench``: what the real training loops cost, every method side by side in one process
(the paper's section 4.2), and with ``--peer`` our DQN against Stable-Baselines3's (`run_peer`).

Repeat r trains every method with seed r through its own ``train``, one method after the other,
so that slow phases of a shared machine hit all methods alike; each figure is the median over
the repeats with its min–max. Times are the runs' own timers (``wall`` of summary.json: the
training loop, without its greedy evaluations), per 100 episodes (the paper's Table 4) and per
1000 environment steps: a collision ends an episode, so episode lengths differ between methods
and over a run, and the step is the fair unit. The sections of bench.json and bench.md:

* ``methods``: time per 100 episodes and per 1000 steps, and the ratios to DQN (Table 4).
* ``breakdown``: ARS-DQN's time by the loop's timers, ARS / Q-network / other (Table 5).
* ``memory``: parameters and MiB of each network a method trains (Table 6).
* ``inference``: seconds per greedy step of each method's trained policy, one state at a time
  (the paper's section 4.1, "single-step inference time"), every state timed for every method.
* ``network``: Q updates per second of the shared CNN in fp32, bf16 autocast, channels-last and
  a leaner CNN, and at grid sizes 12, 16 and 32. These call the real `QLearner.update` on
  pre-built batches, because the variants are no options of the training loop: on identical
  batches only the update's own cost differs. torch.compile is not among them: its warm-up took
  ~45 s here for no faster update.

The paper's own figures are not repeated here: the pipeline's tables set them beside ours.
"""

from __future__ import annotations

import contextlib
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn

from clars import algos
from clars.algos import BASELINES, METHODS, clars_dqn, dqn
from clars.config import load_config, validate
from clars.envs import layouts
from clars.envs.gridpath import TaskSampler
from clars.envs.mapfile import map_path, read_tasks, tasks_path
from clars.errors import ClarsError
from clars.io import atomic_write, metrics_lines, write_json
from clars.tools.evaluate import load_policy
from clars.training.collect import batch_tensors
from clars.training.learner import QLearner
from clars.training.nets import GridCNN, build_labels
from clars.training.setup import training_device
from clars.training.timing import cpu_model

# Where a bare `clars bench` writes: never the pinned results/benchmarks, which only the pipeline
# or an explicit --out writes.
DEFAULT_OUT = "bench-out"
# 10000 steps per run: with learning from step 1000 (the default), 90% of a run trains.
DEFAULT_STEPS, DEFAULT_REPEATS, DEFAULT_UPDATES = 10_000, 3, 200
# --quick: a tiny configuration, to check the benchmark itself within seconds.
QUICK_STEPS, QUICK_REPEATS, QUICK_UPDATES = 96, 1, 4
# Greedy steps timed per method and round, and rounds: one step is ~0.5 ms, so the section takes
# ~20 s, and its ratios pair many rounds.
INFERENCE_STATES, INFERENCE_ROUNDS = 200, 30
QUICK_INFERENCE_STATES, QUICK_INFERENCE_ROUNDS = 20, 2
QUICK_OVERRIDES = {"n_envs": 4, "batch_size": 8, "buffer_size": 2000, "learning_starts": 16, "train_frequency": 4,
                   "final_eval_tasks": 4, "eval_tasks": 4, "curriculum_eval_tasks": 4, "eval_every": 32}

# The timed runs, in the paper's table order: its methods, and ARS-DQN (CLARS-DQN without the
# curriculum, section 4.1), the method of its Tables 4-6.
TIMED = {**{m: METHODS[m] for m in BASELINES}, "ars_dqn": "ARS-DQN", "clars_dqn": METHODS["clars_dqn"]}
PARTS = ("network", "ars", "other", "total")  # the loop's timers (clars.training.timing.Timers)
UNITS = {"per_100_episodes": ("episodes", 100), "per_1000_steps": ("env_steps", 1000)}
MIB = 2**20
SCALE_SIZES = (12, 16, 32)
VARIANTS = {
    "fp32": "float32, as the training loop",
    "bf16": "bfloat16 autocast around the update",
    "channels_last": "channels-last memory format of the convolutions",
    "lean": "a third 3×3 convolution, stride 2 (32→32), before the FC layer",
}
PEER_MAP = "blank"  # the curriculum's first map: the one an agent must learn before any other
TARGET_PEER_RATIO = 0.5  # issue 8: ours reaches the threshold in at most half of SB3's time


def log(message: str):
    print(message, file=sys.stderr, flush=True)


def spread(values) -> dict:
    """Median, min and max of the values that exist (None: a run that never reached a threshold), and how many."""
    values = [v for v in values if v is not None]
    if not values:
        return {"median": None, "min": None, "max": None, "n": 0}
    return {"median": round(statistics.median(values), 4), "min": round(min(values), 4),
            "max": round(max(values), 4), "n": len(values)}


def per_unit(run: dict, seconds: float, unit: str) -> float:
    """``seconds`` of ``run`` per 100 episodes or per 1000 environment steps."""
    count, per = UNITS[unit]
    return per * seconds / max(run[count], 1)


# ---------------------------------------------------------------------------------------------
# The timed runs


def train_method(method: str, cfg: dict, seed: int, out: Path) -> dict:
    """Train ``method`` through its own ``train`` function; returns its summary."""
    if method == "ars_dqn":
        return clars_dqn.train(cfg, seed, out, switches=clars_dqn.Switches(cl=False))
    return algos.module(method).train(cfg, seed, out)


def timed_run(method: str, cfg: dict, seed: int, out: Path) -> dict:
    """One run and what its summary says about its cost."""
    cpu0, wall0 = time.process_time(), time.perf_counter()
    summary = train_method(method, cfg, seed, out)
    cpu_share = (time.process_time() - cpu0) / (time.perf_counter() - wall0)
    keys = ("episodes", "env_steps", "gradient_steps", "wall", "parameters", "parameter_bytes")
    return {"method": method, "seed": seed, **{k: summary[k] for k in keys}, "cpu_share": round(cpu_share, 3)}


def bench_config(cfg: dict, steps: int) -> dict:
    """``cfg`` for a timed run of ``steps`` environment steps. Checkpoints are off (I/O for
    resuming, not a method's cost) and so are the progress evaluations (off the timers anyway)."""
    return validate(dict(cfg, total_steps=steps, checkpoint_every=steps, eval_every=steps,
                         final_eval_tasks=min(cfg["final_eval_tasks"], 20)), "clars bench")


def methods_section(runs: dict[str, list[dict]]) -> dict:
    """Per method: seconds per unit, and the ratio to DQN per unit, each ratio pairing the two runs of one repeat."""
    section = {}
    for method, method_runs in runs.items():
        row = {"label": TIMED[method]}
        for unit in UNITS:
            row[f"seconds_{unit}"] = spread(per_unit(r, r["wall"]["total"], unit) for r in method_runs)
            row[f"ratio_to_dqn_{unit}"] = spread(
                per_unit(r, r["wall"]["total"], unit) / per_unit(d, d["wall"]["total"], unit)
                for r, d in zip(method_runs, runs["dqn"], strict=True))
        row["network_share"] = spread(r["wall"]["network"] / r["wall"]["total"] for r in method_runs)
        row["runs"] = method_runs
        section[method] = row
    return section


def breakdown_section(ars_runs: list[dict]) -> dict:
    """ARS-DQN's time by the loop's timers: ``ars`` = r_η while acting and its η and critic
    updates, ``network`` = the Q-network's acting forward passes and updates, ``other`` = the rest."""
    parts = {}
    for part in PARTS:
        parts[part] = {f"seconds_{unit}": spread(per_unit(r, r["wall"][part], unit) for r in ars_runs)
                       for unit in UNITS}
        parts[part]["share"] = spread(r["wall"][part] / r["wall"]["total"] for r in ars_runs)
    return {"method": "ars_dqn", "parts": parts}


def memory_section(runs: dict[str, list[dict]]) -> dict:
    """Parameters and bytes of each network a method keeps while training (one run's summary:
    they do not depend on the seed)."""
    def total(run):
        return sum(run["parameter_bytes"].values())

    dqn_bytes = total(runs["dqn"][0])
    section = {}
    for method, method_runs in runs.items():
        run = method_runs[0]
        section[method] = {
            "label": TIMED[method],
            "networks": {name: {"parameters": run["parameters"][name], "bytes": run["parameter_bytes"][name],
                                "mib": round(run["parameter_bytes"][name] / MIB, 4)} for name in run["parameters"]},
            "parameters": sum(run["parameters"].values()),
            "bytes": total(run),
            "mib": round(total(run) / MIB, 4),
            "ratio_to_dqn": round(total(run) / dqn_bytes, 4),
        }
    return section


# ---------------------------------------------------------------------------------------------
# The network's update on pre-built batches


def lean_cnn(height: int, width: int) -> GridCNN:
    """GridCNN with a third 3×3 stride-2 convolution before the FC layer, which then gets a
    quarter of the inputs (512 instead of 2048 on a 16×16 map)."""
    net = GridCNN(height, width, 4)
    channels = net.features[2].out_channels
    net.features = nn.Sequential(*net.features[:-1], nn.Conv2d(channels, channels, 3, stride=2, padding=1),
                                 nn.ReLU(), nn.Flatten())
    with torch.no_grad():
        n_features = net.features(torch.zeros(1, net.codes.shape[1], height, width)).shape[1]
    net.head[0] = nn.Linear(n_features, net.head[0].out_features)
    return net


def variant_learner(variant: str, cfg: dict, device) -> QLearner:
    """The shared learner with the CNN of ``variant`` (fp32 and bf16 use the default network)."""
    size = cfg["grid_size"]
    networks = {"lean": lambda: lean_cnn(size, size),
                "channels_last": lambda: GridCNN(size, size, 4).to(memory_format=torch.channels_last)}
    return QLearner(cfg, device, network=networks.get(variant))


def prebuilt_batches(cfg: dict, device, count: int = 4) -> list[dict]:
    """Training batches as the loop builds them (`batch_tensors`), from random states of fishbone
    at the config's grid size: the CNN's cost does not depend on the cells' content."""
    size, n = cfg["grid_size"], cfg["batch_size"]
    blocked = layouts.LAYOUTS["fishbone"](size)
    obstacles = torch.from_numpy(blocked.astype(np.int8)[None]).to(device)
    sampler, rng = TaskSampler(blocked), np.random.default_rng(0)
    batches = []
    for _ in range(count):
        agent, goal = sampler.sample(rng, n)
        next_agent, _ = sampler.sample(rng, n)
        batch = {"map_id": np.zeros(n, np.int8), "agent": agent, "goal": goal, "next_agent": next_agent,
                 "action": rng.integers(4, size=n).astype(np.int8), "reward": rng.standard_normal(n).astype(np.float32),
                 "done": rng.random(n) < 0.1, "discount": np.full(n, cfg["gamma"] ** cfg["n_step"], np.float32)}
        batches.append(batch_tensors(batch, obstacles))
    return batches


def updates_per_second(learner: QLearner, batches: list[dict], variant: str, updates: int) -> float:
    device = next(learner.q_net.parameters()).device
    precision = (torch.autocast(device.type, dtype=torch.bfloat16) if variant == "bf16"
                 else contextlib.nullcontext())
    with precision:
        for batch in batches[:2]:  # the first updates allocate the optimizer's state
            learner.update(batch)
        t0 = time.perf_counter()
        for i in range(updates):
            learner.update(batches[i % len(batches)])
        if device.type == "cuda":
            torch.cuda.synchronize()  # the clock stops when the queued kernels have run
    return updates / (time.perf_counter() - t0)


def network_section(cfg: dict, updates: int, repeats: int) -> dict:
    """Q updates per second of each variant (at the config's grid size) and of fp32 at each grid
    size, every case once per repeat in turn; ratios pair the cases of one repeat."""
    device = training_device(cfg)
    base = cfg["grid_size"]
    cases = [(v, base) for v in VARIANTS] + [("fp32", s) for s in sorted(set(SCALE_SIZES) - {base})]
    prepared = {}
    for variant, size in cases:
        size_cfg = dict(cfg, grid_size=size)
        prepared[variant, size] = (variant_learner(variant, size_cfg, device), prebuilt_batches(size_cfg, device))
    rates = {case: [] for case in cases}
    for _ in range(repeats):
        for case, (learner, batches) in prepared.items():
            rates[case].append(updates_per_second(learner, batches, case[0], updates))
    fp32 = rates["fp32", base]

    def parameters(case):
        return sum(p.numel() for p in prepared[case][0].q_net.parameters())

    variants = {v: {"description": VARIANTS[v], "parameters": parameters((v, base)),
                    "updates_per_second": spread(rates[v, base]),
                    "speedup_over_fp32": spread(r / f for r, f in zip(rates[v, base], fp32, strict=True)),
                    "rates": [round(r, 3) for r in rates[v, base]]} for v in VARIANTS}
    scale = {str(s): {"parameters": parameters(("fp32", s)), "updates_per_second": spread(rates["fp32", s]),
                      "cost_vs_base": spread(f / r for r, f in zip(rates["fp32", s], fp32, strict=True)),
                      "rates": [round(r, 3) for r in rates["fp32", s]]} for s in sorted({*SCALE_SIZES, base})}
    return {"grid_size": base, "batch_size": cfg["batch_size"], "updates": updates, "device": str(device),
            "variants": variants, "scale": scale}


# ---------------------------------------------------------------------------------------------
# Single-step inference: the greedy step of a trained policy


def greedy_step(q_net, obstacles, map_id, agent, goal) -> int:
    """One greedy step as an agent acts: the state's label matrix, the Q-network's forward pass,
    the argmax, and the action back on the host."""
    return int(q_net(build_labels(obstacles, map_id, agent, goal)).argmax())


def inference_section(cfg: dict, runs_dir: Path, n_states: int, rounds: int) -> dict:
    """Seconds per greedy step of each timed method's policy (its seed-0 run of this benchmark), on
    ``n_states`` random states of the training map per round. Every state is timed for every method
    in turn, the first method rotating, so a slow moment of a shared machine hits all alike; a
    round's figure is the median over its states (an interrupt does not move it), and the ratio to
    DQN pairs the rounds. Every method acts with its Q-network alone: ARS, PER and the curriculum
    shape training only."""
    device = training_device(cfg)
    blocked = layouts.LAYOUTS[cfg["train_map"]](cfg["grid_size"])
    obstacles = torch.from_numpy(blocked.astype(np.int8)[None]).to(device)
    map_id = torch.zeros(1, dtype=torch.long, device=device)
    sampler, rng = TaskSampler(blocked), np.random.default_rng(0)
    policies = {m: load_policy(runs_dir / f"{m}-s0")[0].to(device) for m in TIMED}
    methods = list(policies)
    seconds = {m: [] for m in methods}
    with torch.inference_mode():
        for _ in range(rounds):
            agents, goals = sampler.sample(rng, n_states)
            steps = {m: [] for m in methods}
            for i, (agent, goal) in enumerate(zip(agents, goals, strict=True)):
                agent, goal = torch.from_numpy(agent[None]).to(device), torch.from_numpy(goal[None]).to(device)
                for m in methods[i % len(methods):] + methods[:i % len(methods)]:
                    t0 = time.perf_counter()
                    greedy_step(policies[m], obstacles, map_id, agent, goal)
                    steps[m].append(time.perf_counter() - t0)
            for m in methods:
                seconds[m].append(statistics.median(steps[m]))
    micro = {m: [1e6 * x for x in values] for m, values in seconds.items()}
    return {"map": cfg["train_map"], "states": n_states, "rounds": rounds, "device": str(device),
            "methods": {m: {"label": TIMED[m], "microseconds_per_step": spread(micro[m]),
                            "ratio_to_dqn": spread(a / b for a, b in zip(micro[m], micro["dqn"], strict=True)),
                            "rounds": [round(x, 3) for x in micro[m]]} for m in methods}}


# ---------------------------------------------------------------------------------------------
# The benchmark


def machine(runs: list[dict], load_start) -> dict:
    return {"cpu": cpu_model(), "cores": os.cpu_count(), "torch": torch.__version__, "numpy": np.__version__,
            "python": sys.version.split()[0], "threads": 1,
            "load_average_start": [round(x, 2) for x in load_start],
            "load_average_end": [round(x, 2) for x in os.getloadavg()],
            "cpu_share": spread(r["cpu_share"] for r in runs)}


def run_bench(cfg: dict, steps: int, repeats: int, updates: int, runs_dir: Path,
              inference: tuple[int, int] = (INFERENCE_STATES, INFERENCE_ROUNDS)) -> dict:
    """Every timed run (their folders go to ``runs_dir``) and the network section; returns bench.json's content."""
    started, load_start = time.perf_counter(), os.getloadavg()
    cfg = bench_config(cfg, steps)
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # one core per run, as `clars train`
    try:
        runs = {m: [] for m in TIMED}
        for seed in range(repeats):
            log(f"repeat {seed + 1}/{repeats}")
            for method in TIMED:
                run = timed_run(method, cfg, seed, runs_dir / f"{method}-s{seed}")
                runs[method].append(run)
                total = run["wall"]["total"]
                log(f"  {method:<10} seed {seed}: {per_unit(run, total, 'per_1000_steps'):7.2f} s / 1000 steps, "
                    f"{per_unit(run, total, 'per_100_episodes'):7.2f} s / 100 episodes")
        log("greedy steps")
        greedy = inference_section(cfg, runs_dir, *inference)
        log("network updates")
        network = network_section(cfg, updates, repeats)
    finally:
        torch.set_num_threads(threads)
    return {
        "schema": "clars-bench/3",
        "machine": machine([r for rs in runs.values() for r in rs], load_start),
        "settings": {"steps": steps, "repeats": repeats, "seeds": list(range(repeats)), "map": cfg["train_map"],
                     "learning_starts": cfg["learning_starts"], "config": cfg},
        "methods": methods_section(runs),
        "breakdown": breakdown_section(runs["ars_dqn"]),
        "memory": memory_section(runs),
        "inference": greedy,
        "network": network,
        "bench_seconds": round(time.perf_counter() - started, 1),
    }


# ---------------------------------------------------------------------------------------------
# The peer check: our DQN and Stable-Baselines3's on the blank map


def first_reaching(evaluations: list[dict], threshold: float) -> dict | None:
    """The first evaluation with greedy SR ≥ ``threshold``, or None."""
    return next((e for e in evaluations if e["greedy_success_rate"] >= threshold), None)


def train_ours(cfg: dict, seed: int, out: Path) -> dict:
    """Our DQN, evaluated by its own loop: the progress evaluations of its metrics (off its timers)
    and the final evaluation of its summary, both through `clars.training.greedy.run_greedy`."""
    summary = dqn.train(cfg, seed, out)
    lines = [json.loads(line) for line in metrics_lines(out)]
    return {"env_steps": summary["env_steps"], "gradient_steps": summary["gradient_steps"],
            "seconds": summary["wall"]["total"], "final_success_rate": summary["final_eval"]["success_rate"],
            "evaluations": [{"env_steps": r["env_steps"], "greedy_success_rate": r["greedy_success_rate"],
                             "seconds": r["wall"]["total"]} for r in lines if "greedy_success_rate" in r],
            "parameters": summary["parameters"]["q"]}


def time_ratio(ours: dict, sb3: dict) -> float | None:
    """Our seconds to the threshold over SB3's, in one seed's pair of runs; None unless both got there."""
    if ours["reached"] is None or sb3["reached"] is None:
        return None
    return ours["reached"]["seconds"] / sb3["reached"]["seconds"]


def peer_section(label: str, runs: list[dict]) -> dict:
    final = [r["final_success_rate"] for r in runs]
    return {"label": label, "final_success_rate": {"mean": round(float(np.mean(final)), 4), **spread(final)},
            "seconds": spread(r["seconds"] for r in runs),
            "seconds_to_threshold": spread(r["reached"] and r["reached"]["seconds"] for r in runs),
            "env_steps_to_threshold": spread(r["reached"] and r["reached"]["env_steps"] for r in runs),
            "runs": runs}


def run_peer(cfg: dict, steps: int, seeds: list[int], runs_dir: Path) -> dict:
    """Our DQN, then SB3's, on every seed, on the blank map for ``steps`` environment steps;
    returns peer.json's content."""
    try:
        import stable_baselines3

        from clars.tools import peer
    except ImportError:
        raise ClarsError("--peer needs stable-baselines3: pip install 'clars[bench]'") from None

    cfg = validate(dict(cfg, train_map=PEER_MAP, total_steps=steps, checkpoint_every=steps),  # SB3 saves no checkpoints
                   "clars bench --peer")
    threshold = cfg["curriculum_threshold"]  # the paper's "learned a map": greedy SR 0.8
    tasks = read_tasks(tasks_path(map_path(PEER_MAP)))
    runs = {"ours": [], "sb3": []}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        for seed in seeds:
            runs["ours"].append({"seed": seed, **train_ours(cfg, seed, runs_dir / f"ours-s{seed}")})
            runs["sb3"].append({"seed": seed, **peer.train_sb3(cfg, seed, PEER_MAP, tasks[:cfg["eval_tasks"]],
                                                               tasks[:cfg["final_eval_tasks"]])})
            for name, name_runs in runs.items():
                run = name_runs[-1]
                run["reached"] = first_reaching(run["evaluations"], threshold)
                reached = run["reached"]
                log(f"  {name:<4} seed {seed}: SR {run['final_success_rate']:.3f} after {run['seconds']:.1f} s, "
                    + (f"SR ≥ {threshold} at {reached['seconds']:.1f} s" if reached else "threshold not reached"))
    finally:
        torch.set_num_threads(threads)
    ratio = spread(time_ratio(o, s) for o, s in zip(runs["ours"], runs["sb3"], strict=True))
    return {
        "schema": "clars-peer/1",
        "settings": {"map": PEER_MAP, "steps": steps, "seeds": seeds, "threshold": threshold,
                     "eval_every": cfg["eval_every"], "eval_tasks": cfg["eval_tasks"],
                     "final_eval_tasks": cfg["final_eval_tasks"], "n_envs": cfg["n_envs"],
                     "sb3_version": stable_baselines3.__version__, "sb3_arguments": peer.sb3_settings(cfg),
                     "differences": list(peer.DIFFERENCES), "config": cfg},
        "ours": peer_section("clars DQN", runs["ours"]),
        "sb3": peer_section(f"SB3 DQN {stable_baselines3.__version__}", runs["sb3"]),
        "time_ratio": ratio,
        "target_time_ratio": TARGET_PEER_RATIO,
    }


# ---------------------------------------------------------------------------------------------
# Reports


def fmt(s: dict, digits: int = 2, of: int | None = None) -> str:
    """A spread as "median (min–max)", with how many runs it has when some had no value."""
    if s["median"] is None:
        return "–"
    text = f"{s['median']:.{digits}f} ({s['min']:.{digits}f}–{s['max']:.{digits}f})"
    return text if of is None or s["n"] == of else f"{text} [{s['n']} of {of}]"


def markdown(result: dict) -> str:
    m, s = result["machine"], result["settings"]
    lines = [
        "# CLARS training cost (paper section 4.2)",
        "",
        f"CPU: {m['cpu']} ({m['cores']} cores); torch {m['torch']}, {m['threads']} thread; numpy {m['numpy']}, "
        f"Python {m['python']}. Load average before / after: {', '.join(map(str, m['load_average_start']))} / "
        f"{', '.join(map(str, m['load_average_end']))}; the runs got {fmt(m['cpu_share'])} of a core.",
        "",
        f"Each run: {s['steps']} environment steps on {s['map']} (CLARS-DQN: its curriculum), the config in "
        f"bench.json (learning starts at step {s['learning_starts']}); {s['repeats']} repeat(s), seeds {s['seeds']}, "
        "every method once per repeat. Median (min–max) over the repeats, from each run's own timers "
        f"(greedy evaluations excluded). The benchmark took {result['bench_seconds']:.0f} s.",
        "",
        "## Training time (paper Table 4)",
        "",
        "| Method | s / 100 episodes | ratio to DQN | s / 1000 steps | ratio to DQN | Q-network share |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for row in result["methods"].values():
        lines.append(f"| {row['label']} | {fmt(row['seconds_per_100_episodes'])} "
                     f"| {fmt(row['ratio_to_dqn_per_100_episodes'], 3)} | {fmt(row['seconds_per_1000_steps'])} "
                     f"| {fmt(row['ratio_to_dqn_per_1000_steps'], 3)} | {fmt(row['network_share'], 3)} |")
    lines += [
        "",
        "Q-network share: the loop's `network` timer (acting forward passes and Q updates) over its total.",
        "",
        "## ARS-DQN time by part (paper Table 5)",
        "",
        "| Part | s / 100 episodes | s / 1000 steps | share |",
        "| --- | --- | --- | --- |",
    ]
    names = {"network": "Q-network", "ars": "ARS-specific", "other": "other", "total": "total"}
    for part, row in result["breakdown"]["parts"].items():
        lines.append(f"| {names[part]} | {fmt(row['seconds_per_100_episodes'])} | {fmt(row['seconds_per_1000_steps'])} "
                     f"| {fmt(row['share'], 3)} |")
    lines += [
        "",
        "ARS-specific: r_η while acting, and the η and critic updates; Q-network: its acting forward passes "
        "and updates; other: environment, replay, batch building, bookkeeping and logging.",
        "",
        "## Parameter memory (paper Table 6)",
        "",
        "| Method | networks: parameters (MiB) | parameters | MiB | ratio to DQN |",
        "| --- | --- | --- | --- | --- |",
    ]
    for row in result["memory"].values():
        nets = ", ".join(f"{k} {v['parameters']:,} ({v['mib']:.2f})" for k, v in row["networks"].items())
        lines.append(f"| {row['label']} | {nets} | {row['parameters']:,} | {row['mib']:.2f} "
                     f"| {row['ratio_to_dqn']:.3f} |")
    g = result["inference"]
    lines += [
        "",
        "MiB = 2^20 bytes of float32 parameters of every network a method keeps while training "
        "(optimizer state and replay buffer not counted).",
        "",
        "## Single-step inference (paper section 4.1)",
        "",
        f"One greedy step of each method's trained policy (its seed-0 run above), one state at a time: the state's "
        f"label matrix, the Q-network and the argmax, on {g['device']}. {g['rounds']} rounds of {g['states']} random "
        f"states of {g['map']}, each state timed for every method in turn; per round the median over its states, "
        "then median (min–max) over the rounds; ratios pair the rounds. Every method acts with its Q-network alone "
        "(ARS, PER and the curriculum shape training only).",
        "",
        "| Method | µs / greedy step | ratio to DQN |",
        "| --- | --- | --- |",
    ]
    for row in g["methods"].values():
        lines.append(f"| {row['label']} | {fmt(row['microseconds_per_step'], 1)} | {fmt(row['ratio_to_dqn'], 3)} |")
    n = result["network"]
    lines += [
        "",
        "## The shared CNN's update",
        "",
        f"`QLearner.update` (forward, target forward, backward, clipping, fused Adam) on pre-built batches of "
        f"{n['batch_size']}, {n['updates']} updates per case and repeat, the cases in turn, on {n['device']}.",
        "",
        f"| Variant ({n['grid_size']}×{n['grid_size']}) | parameters | updates / s | speed-up over fp32 |",
        "| --- | --- | --- | --- |",
    ]
    for name, row in n["variants"].items():
        lines.append(f"| {name}: {row['description']} | {row['parameters']:,} | {fmt(row['updates_per_second'], 1)} "
                     f"| {fmt(row['speedup_over_fp32'], 3)} |")
    lines += ["", "| Grid (fp32) | parameters | updates / s | cost of an update vs "
              f"{n['grid_size']}×{n['grid_size']} |", "| --- | --- | --- | --- |"]
    for size, row in n["scale"].items():
        lines.append(f"| {size}×{size} | {row['parameters']:,} | {fmt(row['updates_per_second'], 1)} "
                     f"| {fmt(row['cost_vs_base'], 3)} |")
    return "\n".join(lines) + "\n"


def peer_markdown(result: dict) -> str:
    s, seeds = result["settings"], len(result["settings"]["seeds"])
    lines = [
        "# Peer check: clars DQN against Stable-Baselines3 DQN",
        "",
        f"Both train our GridCNN on {s['map']} for {s['steps']} environment steps with {s['n_envs']} copies, seeds "
        f"{s['seeds']}, one after the other in one process, one torch thread. Final greedy SR on the first "
        f"{s['final_eval_tasks']} fixed tasks of maps/{s['map']}.tasks.csv; time to greedy SR ≥ {s['threshold']} on "
        f"the first {s['eval_tasks']} of them, evaluated every {s['eval_every']} environment steps, the evaluations "
        "not counted. Median (min–max) over seeds; [k of n] where only k seeds reached the threshold.",
        "",
        "| Implementation | final greedy SR: mean, median (min–max) | training s | s to threshold "
        "| env steps to threshold |",
        "| --- | --- | --- | --- | --- |",
    ]
    for key in ("ours", "sb3"):
        row = result[key]
        lines.append(f"| {row['label']} | {row['final_success_rate']['mean']:.3f}, {fmt(row['final_success_rate'], 3)} "
                     f"| {fmt(row['seconds'], 1)} | {fmt(row['seconds_to_threshold'], 1, seeds)} "
                     f"| {fmt(row['env_steps_to_threshold'], 0, seeds)} |")
    ratio = result["time_ratio"]
    met = ratio["n"] == seeds and ratio["max"] <= result["target_time_ratio"]  # every seed, both reached it
    lines += [
        "",
        f"Time to threshold, ours / SB3, per seed: {fmt(ratio, 3, seeds)}; target ≤ {result['target_time_ratio']} "
        f"on every seed: {'met' if met else 'not met'}.",
        "",
        f"SB3 {s['sb3_version']}: `DQN(\"MlpPolicy\", {s['n_envs']} copies of "
        "OneHotPlanes(gymnasium.make(\"clars/GridPath-v0\")), "
        "policy_kwargs={features_extractor_class: GridCNNExtractor, net_arch: []}, "
        + ", ".join(f"{k}={v}" for k, v in s["sb3_arguments"].items()) + ")`. What still differs:",
        "",
        *(f"- {d}" for d in s["differences"]),
    ]
    return "\n".join(lines) + "\n"


def cli_bench(args):
    """Entry of ``clars bench``: run, print the Markdown, write bench.json and bench.md (with
    ``--peer``: peer.json and peer.md) to ``--out`` (default ./bench-out)."""
    cfg = load_config(overrides=[*(f"{k}={v}" for k, v in QUICK_OVERRIDES.items() if args.quick), *args.set])
    steps, repeats = args.steps, args.repeats or (QUICK_REPEATS if args.quick else DEFAULT_REPEATS)
    out = Path(args.out or DEFAULT_OUT)
    with tempfile.TemporaryDirectory(prefix="clars-bench-") as runs_dir:
        if args.peer:
            result = run_peer(cfg, steps or (QUICK_STEPS if args.quick else cfg["total_steps"]), list(range(repeats)),
                              Path(runs_dir))
            name, report = "peer", peer_markdown(result)
        else:
            result = run_bench(cfg, steps or (QUICK_STEPS if args.quick else DEFAULT_STEPS), repeats,
                               QUICK_UPDATES if args.quick else DEFAULT_UPDATES, Path(runs_dir),
                               (QUICK_INFERENCE_STATES, QUICK_INFERENCE_ROUNDS) if args.quick
                               else (INFERENCE_STATES, INFERENCE_ROUNDS))
            name, report = "bench", markdown(result)
    write_json(out / f"{name}.json", result)
    atomic_write(out / f"{name}.md", report)
    print(report)
    log(f"wrote {out / (name + '.json')} and {out / (name + '.md')}")
