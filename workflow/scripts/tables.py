"""The paper's Tables 2-7 (and a weight-sensitivity table) from a results folder, each written as
Markdown, CSV and LaTeX.

    python workflow/scripts/tables.py --results results --config results/config.yaml --out results/tables

Every cell is a mean over seeds with its 95% Student-t interval (`analysis`, `stats`: the intervals
CLAIMS.md judges with); the Markdown and LaTeX show ``mean [lo, hi]``, the CSV has the mean, the
interval and the value of each seed.
"""

from __future__ import annotations

import argparse
import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import stats
from analysis import Estimate, Results
from paper import PAPER
from pipeline import (
    ABLATION_LABELS,
    BASELINES,
    LABELS,
    ablation_runs,
    ars_dqn_main,
    compared_runs,
    main_runs,
    sensitivity_runs,
    unseen_layouts,
    weight_tag,
)

from clars.io import atomic_write

MIB = 2**20  # the one memory unit of the project's tables and benchmark
CI_NOTE = ("Mean over seeds {seeds} with its 95% t interval [lo, hi] (Student-t, n-1 degrees of freedom; "
           "with one seed, the mean alone), cut to the values the quantity can take (a rate or SPL within "
           "[0, 1], a length or time at least 0; the truth lies inside, so the cut keeps the coverage).")
# (ASCII only: the notes are LaTeX captions too.)
# Tables 4 and 5 time the pipeline's own runs; CLAIMS.md times the same methods with `clars bench`.
# Both are kept (the tables need no benchmark), and each says which it shows.
PIPELINE_TIMING = ("Measure: the pipeline's own training jobs (summary.json wall: the training loop without its greedy "
                   "evaluations), one thread per run, with other jobs sharing the machine named in PROVENANCE.json. "
                   "CLAIMS.md judges the paper's {claims} on a different measure, the controlled `clars bench` "
                   "(benchmarks/bench.json: every method trained side by side, once per repeat), so its numbers for "
                   "the same quantity need not match these; between methods, the benchmark's are the fair comparison.")

# The paper's Table 5 by part, with its total: ARS-DQN's time per 100 episodes (Table 4), all of it.
PAPER_BREAKDOWN = {**PAPER["ars_breakdown"], "total": (PAPER["seconds_per_100_episodes"]["ars_dqn"], 100.0)}


@dataclass(frozen=True)
class Column:
    key: str
    header: str
    fmt: str = ""  # format spec of a number, e.g. ".1f"
    scale: float = 1.0  # shown value = stored value × scale (a success rate as a percentage)
    bounds: tuple = (None, None)  # the values it can take (stored units): an interval is clipped to them

    def within(self, value):
        """An estimate's interval clipped to ``bounds`` (`Estimate.clipped`)."""
        if not isinstance(value, Estimate) or self.bounds == (None, None):
            return value
        low = -math.inf if self.bounds[0] is None else self.bounds[0]
        high = math.inf if self.bounds[1] is None else self.bounds[1]
        return value.clipped(low, high)


@dataclass
class Table:
    """A table as its three files show it: one dict per row, cell values by column key."""

    name: str  # file stem
    title: str
    columns: list[Column]
    rows: list[dict] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    seeds: tuple[int, ...] = ()


# ---- formatting ------------------------------------------------------------------------------------


def _number(x, column: Column) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "n/a"
    if isinstance(x, float | int) and not isinstance(x, bool):
        return format(x * column.scale if column.scale != 1.0 else x, column.fmt)
    return str(x)


def cell_text(value, column: Column) -> str:
    """A cell as the Markdown and LaTeX show it."""
    value = column.within(value)
    if isinstance(value, Estimate):
        if value.n == 1 or math.isnan(value.lo):
            return _number(value.mean, column)
        return f"{_number(value.mean, column)} [{_number(value.lo, column)}, {_number(value.hi, column)}]"
    return "" if value is None else _number(value, column)


def _raw(x) -> str:
    """A number in the CSV: unscaled, 6 significant digits (stable text for `verify`)."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return ""
    if isinstance(x, float):
        return format(x, ".6g")
    return str(x)


def to_markdown(table: Table) -> str:
    lines = [f"**{table.title}**", "", "| " + " | ".join(c.header for c in table.columns) + " |",
             "|" + "|".join(" --- " if i == 0 else " ---: " for i, _ in enumerate(table.columns)) + "|"]
    for row in table.rows:
        lines.append("| " + " | ".join(cell_text(row.get(c.key), c) for c in table.columns) + " |")
    if table.notes:
        lines += ["", *table.notes]
    return "\n".join(lines) + "\n"


def to_csv(table: Table) -> str:
    """One column per plain value; an estimate becomes <key>_mean, _lo, _hi and _seed<k> columns."""
    estimates = {c.key for c in table.columns if any(isinstance(r.get(c.key), Estimate) for r in table.rows)}
    header = []
    for c in table.columns:
        if c.key in estimates:
            header += [f"{c.key}_mean", f"{c.key}_lo", f"{c.key}_hi", *(f"{c.key}_seed{s}" for s in table.seeds)]
        else:
            header.append(c.key)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for row in table.rows:
        out = []
        for c in table.columns:
            value = c.within(row.get(c.key))
            if c.key not in estimates:
                out.append(_raw(value.mean if isinstance(value, Estimate) else value))
            elif isinstance(value, Estimate):
                per_seed = dict(zip(value.seeds, value.values, strict=True))
                out += [_raw(value.mean), _raw(value.lo), _raw(value.hi), *(_raw(per_seed.get(s)) for s in table.seeds)]
            else:
                out += [_raw(value), "", "", *("" for _ in table.seeds)]
        writer.writerow(out)
    return buf.getvalue()


_TEX_ESCAPES = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
                "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}


def tex_escape(text: str) -> str:
    return "".join(_TEX_ESCAPES.get(ch, ch) for ch in text)


def to_latex(table: Table) -> str:
    """A booktabs ``table`` environment (needs ``\\usepackage{booktabs}``)."""
    spec = "l" + "r" * (len(table.columns) - 1)
    lines = ["\\begin{table}[t]", "\\centering",
             f"\\caption{{{tex_escape(table.title)} {tex_escape(' '.join(table.notes))}}}",
             f"\\label{{tab:{table.name}}}", f"\\begin{{tabular}}{{{spec}}}", "\\toprule",
             " & ".join(tex_escape(c.header) for c in table.columns) + " \\\\", "\\midrule"]
    for row in table.rows:
        lines.append(" & ".join(tex_escape(cell_text(row.get(c.key), c)) for c in table.columns) + " \\\\")
    lines += ["\\bottomrule", "\\end{tabular}", "\\end{table}"]
    return "\n".join(lines) + "\n"


def write_table(table: Table, out_dir) -> list[Path]:
    """``<name>.md``, ``.csv`` and ``.tex`` in ``out_dir``, each written atomically."""
    out_dir = Path(out_dir)
    paths = []
    for ext, render in (("md", to_markdown), ("csv", to_csv), ("tex", to_latex)):
        path = out_dir / f"{table.name}.{ext}"
        atomic_write(path, render(table))
        paths.append(path)
    return paths


# ---- the tables ------------------------------------------------------------------------------------

def path_columns(max_steps: int, prefix: str = "", where: str = "") -> list[Column]:
    """SR, APL and SPL columns (a failure's path counts as max_steps, so APL lies in [0, max_steps])."""
    suffix = f" {where}" if where else ""
    return [Column(prefix + "sr", f"SR (%){suffix}", ".1f", 100.0, (0.0, 1.0)),
            Column(prefix + "apl", f"APL (steps){suffix}", ".1f", bounds=(0.0, float(max_steps))),
            Column(prefix + "spl", f"SPL{suffix}", ".3f", bounds=(0.0, 1.0))]
METRICS = (("sr", "success_rate"), ("apl", "average_path_length"), ("spl", "spl"))


def _table(res: Results, name: str, title: str, columns: list[Column], notes: list[str] = ()) -> Table:
    ci = CI_NOTE.format(seeds=", ".join(map(str, res.seeds)))
    return Table(name, title, columns, notes=[ci, *notes], seeds=tuple(res.seeds))


def _scores(res: Results, run_id: str, layouts, prefix: str = "") -> dict:
    return {prefix + key: res.estimate(run_id, res.eval_metric(field_, layouts)) for key, field_ in METRICS}


def table2_training(res: Results) -> Table:
    train_map = res.config["train_map"]
    t = _table(res, "table2_training", f"Table 2. Performance on the training environment ({train_map}).",
               [Column("method", "Method"), Column("run", "Run"), *path_columns(res.config["max_steps"])],
               ["SR: success rate; APL: average path length, a failure counted as max_steps "
                f"({res.config['max_steps']}); SPL: success weighted by optimal/actual path length. "
                f"Greedy policy on the fixed task set maps/{train_map}.tasks.csv."])
    for method, run in compared_runs(res.config).items():
        t.rows.append({"method": LABELS[method], "run": run.id, **_scores(res, run.id, train_map)})
    return t


def table3_unseen(res: Results) -> Table:
    unseen = unseen_layouts(res.config)
    t = _table(res, "table3_unseen", "Table 3. Performance on the unseen environments.",
               [Column("layout", "Layout"), Column("method", "Method"), *path_columns(res.config["max_steps"])],
               [f"'mean' averages each seed's scores over the {len(unseen)} unseen layouts ({', '.join(unseen)}) "
                "before the interval over seeds is taken. Metrics as in Table 2."])
    for group in ["mean", *unseen]:
        layouts = unseen if group == "mean" else [group]
        for method, run in compared_runs(res.config).items():
            t.rows.append({"layout": group, "method": LABELS[method], **_scores(res, run.id, layouts)})
    return t


def _cost_runs(res: Results) -> dict:
    """The methods of the paper's cost analysis: the baselines and ARS-DQN (and CLARS-DQN, ours)."""
    main = main_runs(res.config)
    return {**{m: main[m] for m in BASELINES}, "ars_dqn": ars_dqn_main(res.config),
            "clars_dqn": main["clars_dqn"]}


def _label(method: str, res: Results) -> str:
    return f"ARS-DQN (w={weight_tag(res.config['ars_weight'])})" if method == "ars_dqn" else LABELS[method]


def overhead(res: Results, run_id: str, reference_id: str, value) -> Estimate:
    """100 × (mean of run / mean of reference − 1), the two runs' seeds independent (`stats.ratio_of_means`)."""
    ratio, lo, hi = stats.ratio_of_means(res.per_seed(run_id, value), res.per_seed(reference_id, value))
    return Estimate(*(100.0 * (float(r) - 1.0) for r in (ratio, lo, hi)))


def table4_time(res: Results) -> Table:
    t = _table(res, "table4_time", "Table 4. Training time per 100 episodes.",
               [Column("method", "Method"), Column("run", "Run"),
                Column("seconds", "s / 100 episodes", ".2f", bounds=(0.0, None)),
                Column("overhead", "overhead vs DQN (%)", ".1f", bounds=(-100.0, None)),
                Column("paper_seconds", "paper s", ".2f"),
                Column("paper_overhead", "paper overhead (%)", ".1f"),
                Column("seconds_per_10k_steps", "s / 10k env steps", ".2f", bounds=(0.0, None))],
               [PIPELINE_TIMING.format(claims="time claims (T4-time, T4-baselines)"),
                "Every run lasts the same number of environment steps, but episodes end early at a collision, "
                "so a method's episodes are not as long as another's: the last column is the time per "
                "10000 environment steps (all copies of the map together), the cost of a fixed budget.",
                "The overhead's interval is that of a ratio of two means (delta method on the log scale, "
                "Welch-Satterthwaite degrees of freedom), as in CLAIMS.md."])
    runs = _cost_runs(res)
    for method, run in runs.items():
        t.rows.append({
            "method": _label(method, res), "run": run.id, "seconds": res.estimate(run.id, res.seconds_per_100),
            "seconds_per_10k_steps": res.estimate(run.id, res.seconds_per_10k_steps),
            "overhead": None if method == "dqn" else overhead(res, run.id, runs["dqn"].id, res.seconds_per_100),
            "paper_seconds": PAPER["seconds_per_100_episodes"].get(method),
            "paper_overhead": PAPER["overhead_percent"].get(method)})
    return t


def table5_ars_breakdown(res: Results) -> Table:
    run = ars_dqn_main(res.config)
    t = _table(res, "table5_ars_breakdown", f"Table 5. ARS-DQN ({run.id}) training time per 100 episodes, by part.",
               [Column("part", "Part"), Column("seconds", "s / 100 episodes", ".2f", bounds=(0.0, None)),
                Column("share", "% of total", ".1f", bounds=(0.0, 100.0)), Column("paper_seconds", "paper s", ".2f"),
                Column("paper_share", "paper %", ".1f")],
               ["ARS-specific: r_eta's forward passes while acting, the meta-gradient and critic updates "
                "(summary wall.ars); DQN network: the Q-network's forward passes while acting and its gradient "
                "steps (wall.network); other: everything else (environment steps, replay sampling, building "
                "batches, curriculum evaluations).", PIPELINE_TIMING.format(claims="time-split claim (T5-split)")])
    names = {"ars": "ARS-specific", "network": "DQN network", "other": "other", "total": "total"}
    for part, label in names.items():
        share = lambda run_id, seed, part=part: (  # noqa: E731
            100.0 * res.summary(run_id, seed)["wall"][part] / res.summary(run_id, seed)["wall"]["total"])
        paper_s, paper_share = PAPER_BREAKDOWN[part]
        t.rows.append({"part": label, "seconds": res.estimate(run.id, res.per_100(part)),
                       "share": res.estimate(run.id, share), "paper_seconds": paper_s, "paper_share": paper_share})
    return t


def _parameter_bytes(res: Results, run_id: str) -> dict:
    """The run's parameter_bytes, the same for every seed (the networks do not depend on it)."""
    first = res.summary(run_id, res.seeds[0])["parameter_bytes"]
    for seed in res.seeds[1:]:
        if res.summary(run_id, seed)["parameter_bytes"] != first:
            raise ValueError(f"{res.run_dir(run_id, seed)}/summary.json: parameter_bytes differ between seeds")
    return first


def table6_memory(res: Results) -> Table:
    from clars.training.rewards import STORED_AS  # torch's import, for this table only

    t = _table(res, "table6_memory", "Table 6. Memory of the network parameters.",
               [Column("method", "Method"), Column("networks", "Networks"), Column("bytes", "bytes", "d"),
                Column("mb", "MiB", ".2f"), Column("overhead", "overhead vs DQN (%)", ".1f"),
                Column("paper_mb", "paper (its \"MB\")", ".2f")],
               [f"summary.json parameter_bytes, float32; MiB = {MIB} bytes. The same for every seed. "
                "The paper's figures are in its own unit, MB, which it does not define."])
    runs = _cost_runs(res)
    dqn_bytes = sum(_parameter_bytes(res, runs["dqn"].id).values())
    for method, run in runs.items():
        parts = _parameter_bytes(res, run.id)
        total = sum(parts.values())
        t.rows.append({"method": _label(method, res), "networks": " + ".join(parts), "bytes": total,
                       "mb": total / MIB, "overhead": 100.0 * (total / dqn_bytes - 1.0),
                       "paper_mb": PAPER["memory_mb"].get(method)})
        if method == "ars_dqn":  # r_η beside the paper's r_η network, whichever form it has (STORED_AS)
            for part, paper_part in (*((name, "r_eta") for name in STORED_AS.values()), ("critic", "critic")):
                if part in parts:
                    t.rows.append({"method": f"  of which {part}", "networks": part, "bytes": parts[part],
                                   "mb": parts[part] / MIB, "paper_mb": PAPER["memory_mb"][paper_part]})
    return t


def table7_ablation(res: Results) -> Table:
    train_map, unseen = res.config["train_map"], unseen_layouts(res.config)
    cols = [Column("model", "Model"), Column("run", "Run")]
    for prefix, where in (("train_", train_map), ("unseen_", "unseen")):
        cols += path_columns(res.config["max_steps"], prefix, where)
    t = _table(res, "table7_ablation", "Table 7. Ablations of CLARS-DQN.", cols,
               [f"Training environment: {train_map}; unseen: mean over {', '.join(unseen)}. Without CL, "
                f"CLARS-DQN is ARS-DQN at w = {weight_tag(res.config['ars_weight'])}."])
    for role, run in ablation_runs(res.config).items():
        t.rows.append({"model": ABLATION_LABELS[role], "run": run.id, **_scores(res, run.id, train_map, "train_"),
                       **_scores(res, run.id, unseen, "unseen_")})
    return t


def table_s1_weight_sensitivity(res: Results) -> Table:
    window, train_map, unseen = res.config["smoothing_window"], res.config["train_map"], unseen_layouts(res.config)
    t = _table(res, "table_s1_weight_sensitivity", "Table S1. Weight sensitivity of ARS-DQN and IDDQN (Figure 3).",
               [Column("method", "Method"), Column("w", "w", "g"), Column("run", "Run"),
                Column("final_return_ex", "final return (r_ex)", ".3f"),
                Column("final_return_total", "final return (total)", ".3f"),
                Column("train_sr", f"SR {train_map} (%)", ".1f", 100.0, (0.0, 1.0)),
                Column("unseen_sr", "SR unseen (%)", ".1f", 100.0, (0.0, 1.0)),
                Column("final_w_r_in", "final |w r_in|", ".4f", bounds=(0.0, None)),
                Column("final_w_r_spread", "final w r spread", ".4f", bounds=(0.0, None))],
               [f"Final return: mean episode return over the last {window} training episodes; r_ex is the "
                "environment's reward alone (comparable across methods), total adds the shaping term the "
                "method trained on. |w r_in|: absolute episode mean of w times the learned intrinsic "
                "reward, over the same episodes (ARS-DQN only). w r spread: w times the standard deviation of "
                "r over the four moves, averaged over each episode's states, over the same episodes: how far "
                f"the shaping re-ranks a state's moves, beside the step penalty {res.config['step_penalty']:g} "
                "(ARS-DQN runs that log it; blank for runs made before it was logged)."])
    for method, by_w in sensitivity_runs(res.config).items():
        for w, run in by_w.items():
            t.rows.append({
                "method": "ARS-DQN" if method == "ars_dqn" else "IDDQN", "w": w, "run": run.id,
                "final_return_ex": res.estimate(run.id, res.final_return("return_ex")),
                "final_return_total": res.estimate(run.id, res.final_return("return_total")),
                "train_sr": res.estimate(run.id, res.eval_metric("success_rate", train_map)),
                "unseen_sr": res.estimate(run.id, res.eval_metric("success_rate", unseen)),
                "final_w_r_in": res.estimate(run.id, res.final_abs_w_r_in()) if run.has_ars else None,
                "final_w_r_spread": res.estimate(run.id, res.final_w_r_spread())
                if run.has_ars and res.logged(run.id, "w_r_spread") else None})
    return t


BUILDERS = (table2_training, table3_unseen, table4_time, table5_ars_breakdown, table6_memory, table7_ablation,
            table_s1_weight_sensitivity)


def build_tables(res: Results) -> list[Table]:
    return [build(res) for build in BUILDERS]


def write_tables(results_dir, config, out_dir) -> list[Path]:
    res = Results(results_dir, config)
    return [path for table in build_tables(res) for path in write_table(table, out_dir)]


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--results", required=True, help="results folder (runs/, eval/)")
    parser.add_argument("--config", required=True, help="the folder's effective config (<results>/config.yaml)")
    parser.add_argument("--out", required=True, help="folder for the table files")
    args = parser.parse_args(argv)
    for path in write_tables(args.results, args.config, args.out):
        print(path)


if __name__ == "__main__":
    main()
