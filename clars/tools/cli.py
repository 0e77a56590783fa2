"""The clars command: every step of the pipeline, runnable by hand.

A problem the user can fix (a bad map, config value, method or checkpoint) prints one line naming
the file and the problem and exits with status 2; nothing is half-written.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys

from clars import __version__, algos
from clars.algos import CLARS_PARTS, METHODS, REFERENCE_METHODS
from clars.config import schema_range
from clars.envs.layouts import N_TASKS, TASK_SEED
from clars.envs.mapfile import MAX_SIDE
from clars.errors import ClarsError
from clars.tools.tensorboard import EVERY

MAX_TASKS = 10_000  # the most tasks a command draws or plays: --write-tasks's shortest paths then take ~2 min


def cmd_maps(args):
    from clars.envs.layouts import cli_maps

    cli_maps(args)


def cmd_check_map(args):
    from clars.envs.layouts import cli_check_map

    cli_check_map(args)


def cmd_train(args):
    import torch

    from clars.config import load_config

    torch.set_num_threads(args.threads)
    cfg = load_config(args.config, args.set + ([f"device={args.device}"] if args.device else []))
    kwargs = {}
    switches_off = [name for name in CLARS_PARTS if getattr(args, f"no_{name}")]
    if args.method == "clars_dqn":
        from clars.algos.clars_dqn import Switches

        kwargs["switches"] = Switches(**{name: False for name in switches_off})
    elif switches_off:
        raise ClarsError(f"--no-{switches_off[0]}: only clars_dqn has the ARS, PER and CL switches")
    if cfg["total_steps"] < cfg["learning_starts"]:
        print(f"clars: warning: total_steps ({cfg['total_steps']}) is less than learning_starts "
              f"({cfg['learning_starts']}): the run ends before its first gradient step", file=sys.stderr)
    module = algos.module(args.method)
    with tensorboard_curves(args, cfg):
        summary = module.train(cfg, args.seed, args.out, resume=args.resume, **kwargs)
    final = summary["final_eval"]
    print(f"{summary['method']} seed {args.seed}: {summary['env_steps']} environment steps "
          f"({summary['episodes']} episodes) in {summary['wall']['total']:.1f} s; "
          f"greedy on {final['map']}: SR {final['success_rate']:.3f}, APL {final['average_path_length']:.1f}")


def tensorboard_curves(args, cfg):
    """With --tensorboard, the run's curves also go to TensorBoard as it logs them; without, nothing."""
    if not args.tensorboard:
        return contextlib.nullcontext()
    from clars.tools.tensorboard import live

    return live(args.out, cfg, args.tensorboard_every)


def cmd_tensorboard(args):
    from clars.tools.tensorboard import cli_tensorboard

    cli_tensorboard(args)


def cmd_evaluate(args):
    from clars.io import write_json
    from clars.tools.evaluate import evaluate

    result = evaluate(args.checkpoint, args.map, tasks=args.tasks, n_tasks=args.n_tasks, seed=args.seed)
    if args.out:
        write_json(args.out, result)
    print(f"{result['map']}: SR {result['success_rate']:.3f}, APL {result['average_path_length']:.2f}, "
          f"SPL {result['spl']:.3f} on {result['n_tasks']} tasks")


def cmd_record(args):
    from clars.tools.record import cli_record

    cli_record(args)


def cmd_replay(args):
    from clars.tools.record import cli_replay

    cli_replay(args)


def cmd_bench(args):
    from clars.tools.bench import cli_bench

    cli_bench(args)


def integer(least: float = 1, most: float = math.inf):
    """An option's type: an integer in [least, most], else argparse's one-line usage error."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not least <= value <= most:
            limit = f"at least {least}" if most == math.inf else f"from {least} to {most}"
            raise argparse.ArgumentTypeError(f"{value} is not {limit}")
        return value
    return parse


class OneLineParser(argparse.ArgumentParser):
    """Usage errors (an unknown method, a missing option) as one line, like every other error."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def parser() -> argparse.ArgumentParser:
    # The module docstring, plain text (no markup), is the top-level help: its title and its rule on errors.
    title, errors = __doc__.strip().split("\n\n")[:2]
    a_seed = integer(*schema_range("seed"))  # the config schema's range for a seed: what numpy and torch take
    top = OneLineParser(prog="clars", description=title, epilog=errors)
    top.add_argument("--version", action="version", version=f"clars {__version__}")
    sub = top.add_subparsers(dest="command", required=True)

    p = sub.add_parser("maps", help="regenerate maps/ (layouts and fixed task sets) and paper_figures/layouts.png")
    p.add_argument("--out", default=None, help="folder for the .map and .tasks.csv files (default: maps/)")
    p.add_argument("--size", type=int, default=None, help="grid side (default: the reproduction's)")
    p.set_defaults(func=cmd_maps)

    p = sub.add_parser(
        "check-map", help="validate a MovingAI .map file",
        description="Check a MovingAI .map file: its header, row count and widths, characters, at least one "
                    f"free cell, one connected free region, and the size limit ({MAX_SIDE}x{MAX_SIDE} cells). "
                    "Prints 'PATH: ok HxW, F free cells', or one line naming the file, the line and the problem "
                    "(exit status 2). --write-tasks draws the map's fixed task set, which training on it needs.")
    p.add_argument("path", help="the .map file")
    p.add_argument("--write-tasks", type=integer(1, MAX_TASKS), default=None, metavar="N",
                   help="also draw N random solvable tasks into the map's <name>.tasks.csv beside it, the fixed task "
                        f"set that training on the map and `clars evaluate` use ({N_TASKS} for the eight layouts)")
    p.add_argument("--seed", type=a_seed, default=TASK_SEED, help="seed for --write-tasks (default %(default)s)")
    p.set_defaults(func=cmd_check_map)

    p = sub.add_parser("train", help="train one method and write metrics, summary and model to --out")
    p.add_argument("method", choices=[*METHODS, *REFERENCE_METHODS],
                   help="one of the paper's methods, or a reference method: "
                        + ", ".join(f"{name}, {label}" for name, label in REFERENCE_METHODS.items()))
    p.add_argument("--seed", type=a_seed, required=True)
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument("--config", default=None, help="config file whose keys replace the defaults of workflow/config.yaml")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key")
    p.add_argument("--no-ars", action="store_true", help="clars_dqn without adaptive reward shaping")
    p.add_argument("--no-per", action="store_true", help="clars_dqn with uniform instead of prioritized replay")
    p.add_argument("--no-cl", action="store_true", help="clars_dqn without curriculum (= ARS-DQN)")
    p.add_argument("--resume", action="store_true", help="continue from --out's last checkpoint, if any")
    p.add_argument("--threads", type=integer(), default=1, help="torch threads (default 1: one core per run)")
    p.add_argument("--device", choices=("cpu", "cuda", "auto"), default=None, help="shortcut for --set device=...")
    p.add_argument("--tensorboard", action="store_true",
                   help="also write TensorBoard curves into --out/tensorboard/ as the run goes (needs the "
                        "tensorboard extra); the run itself is unchanged")
    p.add_argument("--tensorboard-every", type=int, default=EVERY, metavar="STEPS",
                   help="environment steps between TensorBoard points (default %(default)s)")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser(
        "tensorboard", help="TensorBoard curves of finished runs from their metrics (no retraining)",
        description="Write TensorBoard event files into RUN/tensorboard/ for every run folder under RUNS that "
                    "holds a metrics.jsonl.gz (e.g. results/runs, the pinned runs), the same curves as clars train "
                    "--tensorboard; then: tensorboard --logdir RUNS. Needs the tensorboard extra.")
    p.add_argument("runs", metavar="RUNS", help="a run folder, or a folder of run folders (searched recursively)")
    p.add_argument("--every", type=int, default=EVERY, metavar="STEPS",
                   help="environment steps between points (default %(default)s)")
    p.set_defaults(func=cmd_tensorboard)

    p = sub.add_parser("evaluate", help="greedy evaluation of a trained run on a map's tasks")
    p.add_argument("--checkpoint", required=True, help="run folder holding model.safetensors and summary.json")
    p.add_argument("--map", required=True, help="layout name or .map path")
    p.add_argument("--tasks", default=None, help="tasks CSV (default: the map's own .tasks.csv)")
    p.add_argument("--n-tasks", type=integer(1, MAX_TASKS), default=None, help="draw this many random tasks instead")
    p.add_argument("--seed", type=a_seed, default=0, help="seed for --n-tasks")
    p.add_argument("--out", default=None, help="write the result JSON here")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser(
        "record", help="record greedy episodes of a run on a map as a rerun .rrd file",
        description="Run a trained agent greedily on a map and write the episodes (path, Q-values, rewards) as "
                    "a rerun recording, to open with 'clars replay'.")
    p.add_argument("--checkpoint", required=True, help="run folder holding model.safetensors and summary.json")
    p.add_argument("--map", required=True, help="layout name or .map path, of the size the run was trained on")
    p.add_argument("--episodes", type=integer(1, MAX_TASKS), default=3,
                   help="episodes: the first N tasks of the map's .tasks.csv, or N random tasks for a map "
                        "without one (default %(default)s)")
    p.add_argument("--seed", type=a_seed, default=0,
                   help="seed for the random tasks of a map without a task set (default %(default)s)")
    p.add_argument("--out", required=True, help="the recording to write (ends in .rrd)")
    p.set_defaults(func=cmd_record)

    p = sub.add_parser(
        "replay", help="open a rollout recording (.rrd) in the rerun viewer",
        description="Open a recording made by 'clars record' (or by the pipeline, in results/rollouts/) in the "
                    "rerun viewer. Without a display it prints how to open it elsewhere or in a browser.")
    p.add_argument("path", help="the .rrd recording")
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser("bench", help="training cost of every method side by side; --peer: our DQN against SB3's")
    p.add_argument("--steps", type=integer(), default=None,
                   help="environment steps per run (default 10000; with --peer: the config's total_steps)")
    p.add_argument("--repeats", type=integer(), default=None,
                   help="repeats, each training every method with seed = repeat (default 3); with --peer: seeds 0..N-1")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key in every run")
    p.add_argument("--out", default=None,
                   help="folder for bench.json and bench.md (default: ./bench-out; results/benchmarks only when named)")
    p.add_argument("--peer", action="store_true",
                   help="our DQN against Stable-Baselines3 DQN on blank: greedy SR and time to SR 0.8 "
                        "(peer.json, peer.md; needs the bench extra)")
    p.add_argument("--quick", action="store_true", help="a tiny run to check the benchmark itself")
    p.set_defaults(func=cmd_bench)
    return top


def main(argv=None):
    args = parser().parse_args(argv)
    try:
        args.func(args)
    except ClarsError as err:
        print(f"clars: error: {err}", file=sys.stderr)
        sys.exit(2)
    except MemoryError as err:  # numpy's message says how much was asked for; the config says why
        from clars.config import DEFAULT_CONFIG

        source = getattr(args, "config", None) or DEFAULT_CONFIG
        print(f"clars: error: {source}: not enough memory for this config ({err}); buffer_size, n_envs and "
              "batch_size set how much a run holds", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        sys.exit(130)


if __name__ == "__main__":
    main()

