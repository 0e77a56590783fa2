"""Check a results folder: re-derive its tables and CLAIMS.md from its per-run outputs (runs/,
eval/) into a scratch folder and compare them byte for byte with the ones it holds; also check
that every run was trained with the folder's config, and optionally that the README's generated
blocks and learning.md's quoted per-seed numbers are those of their sources. Exit status 1 on any
difference.

    python workflow/scripts/verify.py --results results --tmp build/verify/results
    python workflow/scripts/verify.py --results results --tmp build/verify/results --readme README.md \
        --learning results/benchmarks/learning.md
"""

from __future__ import annotations

import argparse
import difflib
import itertools
import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
from analysis import Results, ResultsError
from claims import write_claims
from pipeline import all_runs, keys_not_read, read_yaml, training_config
from quoted import learning_problems
from tables import write_tables

from clars.algos import ADDED_KEYS, BASELINES

MAX_DIFF_LINES = 40  # of each differing file's diff


def compare(derived: Path, pinned: Path) -> list[str]:
    """Differences between every file under ``derived`` and the same path under ``pinned``."""
    problems = []
    for new in sorted(p for p in derived.rglob("*") if p.is_file()):
        rel = new.relative_to(derived)
        old = pinned / rel
        if not old.exists():
            problems.append(f"{old}: missing (re-derived in {new})")
        elif old.read_bytes() != new.read_bytes():
            diff = list(difflib.unified_diff(old.read_text(errors="replace").splitlines(),
                                             new.read_text(errors="replace").splitlines(),
                                             str(old), str(new), lineterm="", n=1))
            more = [f"... {len(diff) - MAX_DIFF_LINES} more diff lines"] if len(diff) > MAX_DIFF_LINES else []
            problems.append(f"{old}: differs from its re-derivation\n" + "\n".join(diff[:MAX_DIFF_LINES] + more))
    return problems


def check_run_configs(res: Results) -> list[str]:
    """Each run's summary.json must hold the training config the folder's config gives that run."""
    problems = []
    for run in all_runs(res.config).values():
        expected = training_config(res.config, run)
        for seed in res.seeds:
            trained = {**ADDED_KEYS, **res.summary(run.id, seed)["config"]}  # a key added later: its old value
            got = {k: v for k, v in trained.items() if k not in keys_not_read(run.method, run.off)}
            wrong = sorted(k for k in expected.keys() | got.keys() if expected.get(k) != got.get(k))
            if wrong:
                k = wrong[0]
                problems.append(f"{res.run_dir(run.id, seed)}/summary.json: trained with {k} = {got.get(k)!r}, "
                                f"the folder's config gives {expected.get(k)!r}"
                                + (f" (and {len(wrong) - 1} more keys)" if len(wrong) > 1 else ""))
    return problems


README_TABLES = ("table2_training", "table3_unseen")


def bench_block(bench: dict) -> str:
    """The pinned `clars bench` (bench.json) in the README's words: each number as bench.md has it."""
    methods, network, greedy = bench["methods"], bench["network"], bench["inference"]["methods"]

    def ratio(method, unit="per_1000_steps"):
        return methods[method][f"ratio_to_dqn_{unit}"]["median"]

    shaping = [ratio(m) for m in BASELINES if m != "dqn"]
    variants = {v: row["speedup_over_fp32"]["median"] for v, row in network["variants"].items()}
    rate = network["variants"]["fp32"]["updates_per_second"]["median"]
    greedy_us = greedy["dqn"]["microseconds_per_step"]["median"]
    ars_share = bench["breakdown"]["parts"]["ars"]["share"]["median"]
    return (f"On {bench['machine']['cpu']} ({bench['settings']['steps']} steps a run, {bench['settings']['repeats']} "
            f"repeats, medians): per 1000 environment steps the three shaping baselines cost {min(shaping):.2f}–"
            f"{max(shaping):.2f}× DQN, ARS-DQN {ratio('ars_dqn'):.2f}× and CLARS-DQN {ratio('clars_dqn'):.2f}×; "
            f"ARS's own work (r_η while acting, the η and critic updates) is {ars_share:.0%} of ARS-DQN's time. "
            f"Per 100 episodes CLARS-DQN costs {ratio('clars_dqn', 'per_100_episodes'):.1f}× DQN. One update of the "
            f"CNN on a batch of {network['batch_size']} takes {1000 / rate:.0f} ms on one core ({rate:.0f} updates/s), "
            f"{methods['dqn']['network_share']['median']:.0%} of DQN's training time with its acting passes; bf16 "
            f"autocast makes it {variants['bf16']:.2f}× as fast, channels-last {variants['channels_last']:.2f}×, a "
            f"leaner CNN {variants['lean']:.2f}×. A greedy step takes {greedy_us:.0f} µs for DQN; CLARS-DQN's, "
            f"{greedy['clars_dqn']['ratio_to_dqn']['median']:.2f}× that.")


def peer_block(peer: dict) -> str:
    """The pinned peer check (peer.json) in the README's words."""
    s, ours, sb3, ratio = peer["settings"], peer["ours"], peer["sb3"], peer["time_ratio"]

    def span(x):
        return f"{x['min']:.3f}–{x['max']:.3f}"

    return (f"Pinned in [`results/benchmarks/peer.md`](results/benchmarks/peer.md) ({s['steps']} steps on {s['map']}, "
            f"seeds {', '.join(map(str, s['seeds']))}): final greedy success {span(sb3['final_success_rate'])} for "
            f"SB3 and {span(ours['final_success_rate'])} for ours; ours takes {ratio['min']:.2f}–{ratio['max']:.2f}× "
            f"SB3's time to reach {s['threshold']} ({ratio['n']} of {len(s['seeds'])} seeds reached it in both).")


PAPER_PROFILE = Path(__file__).parents[1] / "profiles" / "paper" / "paper.yaml"
CLUSTER_CORES = (16, 64, 128)  # one 16-core node, two 32-core nodes, four


def cost_block(results: Path, cfg: dict) -> str:
    """What the pinned default run cost, from its jobs' own records (each run's training time in
    summary.json, a resumed run's parts summed; each evaluation's Snakemake benchmark), and what the
    paper profile would cost at the same speed. ``cfg``: the folder's config.yaml."""
    def seconds(path: Path, parse) -> float:
        try:
            return float(parse(path.read_text(encoding="utf-8")))
        except (OSError, ValueError, KeyError, IndexError) as err:
            raise ResultsError(f"{path}: no job time in it ({type(err).__name__}: {err})") from None

    runs, seeds = list(all_runs(cfg)), cfg["seeds"]
    train = np.array([seconds(results / "runs" / run / f"seed{seed}" / "summary.json",
                              lambda text: json.loads(text)["wall"]["total"]) for run in runs for seed in seeds])
    evals = np.array([seconds(results / "benchmarks" / "eval" / run / f"seed{seed}" / f"{layout}.tsv",
                              lambda text: text.splitlines()[1].split("\t")[0])  # Snakemake's benchmark: "s" first
                      for run in runs for seed in seeds for layout in cfg["eval_layouts"]])
    paper = read_yaml(PAPER_PROFILE)
    factor = paper["total_steps"] / cfg["total_steps"]
    paper_runs = len(runs) * len(paper["seeds"])
    median = factor * np.median(train) / 3600
    waves = "; ".join(f"~{math.ceil(paper_runs / cores) * median:.0f} h on {cores} cores" for cores in CLUSTER_CORES)
    return (f"What the pinned default run cost, from its jobs' own records: {len(train)} training runs of "
            f"{train.min():.0f}–{train.max():.0f} s of one core (median {np.median(train):.0f} s; `summary.json`'s "
            f"training time, a resumed run's parts summed) and {len(evals)} evaluations of {evals.sum():.0f} s in all, "
            f"so {(train.sum() + evals.sum()) / 2 / 3600:.1f} h of 2 cores, two jobs at a time. These are the times of "
            f"jobs run over several sessions, some beside other work, not one wall clock. At the `paper` profile's "
            f"{paper['total_steps']} steps a run takes {factor:.3g}× as long: its {len(paper['seeds'])} seeds make "
            f"{paper_runs} runs of {factor * train.min() / 3600:.1f}–{factor * train.max() / 3600:.1f} h of one core, "
            f"~{factor * train.mean() * paper_runs / 3600:.0f} core-hours, and its training takes as many waves of "
            f"the median run as the cores need turns: {waves}.")


def readme_blocks(results: Path) -> dict[str, str]:
    """What the README shows between its markers, by block name, as generated from ``results``:
    CLAIMS.md's count of verdicts and its verdicts in a line each (on the first screen), the pinned
    Tables 2 and 3, CLAIMS.md's table of each configuration at a glance (where its curriculum got,
    its per-seed final success, whether its curve flattened and by how much it still moved), and the
    pinned benchmark's and peer check's numbers, and what the pinned run's jobs cost."""
    claims_md = (results / "CLAIMS.md").read_text().splitlines()
    counts = next(i for i, line in enumerate(claims_md) if line.startswith("**"))
    findings = [line.replace("](#", "](results/CLAIMS.md#")
                for line in itertools.takewhile(lambda line: line.startswith("- "), claims_md[counts + 2:])]
    reached = next(line for line in claims_md if line.startswith("What the runs reached:"))
    tables = "\n\n".join((results / "tables" / f"{name}.md").read_text().strip() for name in README_TABLES)
    start = next(i for i, line in enumerate(claims_md) if line.startswith("| configuration | run |"))
    end = next((i for i in range(start, len(claims_md)) if not claims_md[i].startswith("|")), len(claims_md))
    bench, peer = (json.loads((results / "benchmarks" / f"{name}.json").read_text(encoding="utf-8"))
                   for name in ("bench", "peer"))
    cfg = read_yaml(results / "config.yaml")
    budget = (f"**The verdict at the pinned budget** ({len(all_runs(cfg))} configurations × {len(cfg['seeds'])} "
              f"seeds × {cfg['total_steps']} environment steps; what limits it: [Results](#results)):")
    verdict = "\n".join([budget, claims_md[counts], "", *findings, "", "Claim by claim, each row with its interval: "
                                                                       "[`results/CLAIMS.md`](results/CLAIMS.md)."])
    return {"verdict": verdict, "tables": tables, "cost": cost_block(results, cfg),
            "runs": "\n".join(claims_md[start:end]), "reached": reached, "bench": bench_block(bench),
            "peer": peer_block(peer)}


def markers(name: str) -> tuple[str, str]:
    return f"<!-- {name}:begin (written by verify.py --fix-readme) -->", f"<!-- {name}:end -->"


def readme_problems(readme: Path, results: Path, fix: bool) -> list[str]:
    """The README's copies of the verdict count and of Tables 2 and 3 must be the generated ones
    (``fix`` rewrites them)."""
    text, problems = readme.read_text(), []
    for name, block in readme_blocks(results).items():
        begin, end = markers(name)
        if begin not in text or end not in text:
            problems.append(f"{readme}: no {begin} ... {end} block")
            continue
        head, rest = text.split(begin, 1)
        shown, tail = rest.split(end, 1)
        if shown.strip() == block:
            continue
        if fix:
            text = f"{head}{begin}\n{block}\n{end}{tail}"
        else:
            problems.append(f"{readme}: its {name} block differs from {results}; run verify.py with --fix-readme")
    if fix:
        readme.write_text(text)
    return problems


def verify(results_dir, tmp_dir) -> list[str]:
    """All differences found (empty: the folder is consistent)."""
    results, tmp = Path(results_dir), Path(tmp_dir)
    config = results / "config.yaml"
    if not config.exists():
        return [f"{config}: missing (the pipeline writes it; is {results} a results folder?)"]
    if tmp.exists():
        shutil.rmtree(tmp)  # our own scratch folder: a previous verify's files must not be compared
    try:
        res = Results(results, read_yaml(config))
        problems = check_run_configs(res)
        write_tables(results, config, tmp / "tables")
        write_claims(results, config, tmp / "CLAIMS.md", tmp / "tables" / "claims.csv")
    except ResultsError as err:
        return [str(err)]
    return problems + compare(tmp, results)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", required=True, help="results folder to check")
    parser.add_argument("--tmp", required=True, help="scratch folder for the re-derived files (emptied first)")
    parser.add_argument("--readme", default=None, help="also check this README's generated blocks (readme_blocks: "
                        "the verdict count, what the runs reached, Tables 2 and 3, the configurations' table, "
                        "the benchmark, the peer check and the pinned run's cost)")
    parser.add_argument("--fix-readme", action="store_true", help="rewrite that copy from the pinned tables")
    parser.add_argument("--learning", type=Path, help="also check the per-seed numbers this learning.md quotes "
                        "against the study's records and peer.json beside it (quoted.py)")
    args = parser.parse_args(argv)
    problems = verify(args.results, args.tmp)
    if args.readme:
        problems += readme_problems(Path(args.readme), Path(args.results), args.fix_readme)
    if args.learning:
        problems += learning_problems(args.learning)
    for problem in problems:
        print(problem)
    if problems:
        print(f"verify: {len(problems)} difference(s) in {args.results}; re-derived files are in {args.tmp}")
        sys.exit(1)
    n = sum(1 for p in Path(args.tmp).rglob("*") if p.is_file())
    print(f"verify: {args.results} is consistent: {n} tables and claims files re-derived identically")


if __name__ == "__main__":
    main()
