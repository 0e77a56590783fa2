# From per-run outputs to the paper's tables, figures and claims, plus provenance and `verify`.
# The scripts are plain command-line programs (python workflow/scripts/<name>.py --help) whose
# work is done by importable functions, tested in tests/test_workflow.py.

import glob

rule effective_config:
    """The config this pipeline ran with, after profile and command-line overrides: what the
    tables, figures and claims read, and what `verify` re-derives them with."""
    input:
        config_changed(),
    output:
        f"{R}/config.yaml",
    params:
        config=pipeline.config_json(config, order=BASE_CONFIG),
    log:
        f"{R}/logs/effective_config.log",
    shell:
        "python workflow/scripts/write_config.py --json {params.config:q} --out {output} > {log} 2>&1 && rm -f {input}"


rule tables:
    input:
        scripts("tables", "paper"),
        config=f"{R}/config.yaml",
        runs=settled(ALL_SUMMARIES + ALL_EVALS + ALL_METRICS),
    output:
        # the Markdown of each table in `snakemake --report`, captioned (workflow/report/)
        [report(f, caption="../report/table.rst", category="Tables", labels={"table": Path(f).stem})
         if f.endswith(".md") else f for f in TABLE_FILES],
    params:
        results=results_folder,
        out=lambda wc, output: os.path.dirname(output[0]),
    log:
        f"{R}/logs/tables.log",
    shell:
        "python workflow/scripts/tables.py --results {params.results} --config {input.config} --out {params.out}"
        " > {log} 2>&1"


rule claims:
    input:
        scripts("claims", "paper"),
        paper_claims="workflow/claims.yaml",  # the paper's sentence of each claim
        config=f"{R}/config.yaml",
        runs=settled(ALL_SUMMARIES + ALL_EVALS + ALL_METRICS),
        benchmarks=settled(TRAIN_BENCHMARKS),  # peak memory of the training jobs (T6-share)
        bench=lambda wc: [BENCH_JSON] if os.path.exists(BENCH_JSON) else [],  # the timing claims (T4, T5)
    output:
        claims=report(f"{R}/CLAIMS.md", caption="../report/claims.rst", category="Claims"),
        csv=f"{R}/tables/claims.csv",
    params:
        results=results_folder,
    log:
        f"{R}/logs/claims.log",
    shell:
        "python workflow/scripts/claims.py --results {params.results} --config {input.config}"
        " --out {output.claims} --csv {output.csv} > {log} 2>&1"


rule figure:
    input:
        scripts("figures"),
        config=f"{R}/config.yaml",
        runs=lambda wc: settled(FIGURE_INPUTS[wc.figure]),
    output:
        png=report(f"{F}/{{figure}}.png", caption="../report/figure.rst", category="Figures",
                   labels={"figure": "{figure}"}),
        pdf=f"{F}/{{figure}}.pdf",
    params:
        results=results_folder,
        out=lambda wc, output: os.path.dirname(output.png),
    log:
        f"{R}/logs/figures/{{figure}}.log",
    shell:
        "python workflow/scripts/figures.py {wildcards.figure} --results {params.results} --config {input.config}"
        " --out {params.out} > {log} 2>&1"


rule provenance:
    """Where the pinned numbers come from: the commit of the code each run was trained with (its
    trained_at.json) and of the code that derived the tables and figures, config hash, versions,
    machines, and the wall time of every job (from the benchmark files). The derivation code
    (provenance.DERIVATION_CODE: every script and claims.yaml) is an input: a changed file changes
    the commit it names, so PROVENANCE.json is re-made with it."""
    input:
        sorted(glob.glob("workflow/scripts/*.py")),
        "workflow/claims.yaml",
        config=f"{R}/config.yaml",
        summaries=settled(ALL_SUMMARIES),
        trained_at=settled(f for run in RUNS.values() for seed in SEEDS
                           for f in run_files(run.id, seed, pipeline.TRAINED_AT)),
        benchmarks=settled(TRAIN_BENCHMARKS + EVAL_BENCHMARKS),
    output:
        f"{R}/PROVENANCE.json",
    params:
        results=results_folder,
    log:
        f"{R}/logs/provenance.log",
    shell:
        "python workflow/scripts/provenance.py write --results {params.results} --config {input.config}"
        " --out {output} > {log} 2>&1"


rule verify:
    """Re-derive the tables and CLAIMS.md from the per-run outputs into build/verify/ and compare
    them with the ones in the results folder; fails on any difference. Reads the files directly
    (no inputs), so it never trains or evaluates anything."""
    params:
        results=R,
        tmp=VERIFY_DIR,
        # the README shows the pinned tables, and learning.md quotes the study's records beside them
        readme="--readme README.md --learning results/benchmarks/learning.md" if R == "results" else "",
    log:
        VERIFY_LOG,
    shell:
        "python workflow/scripts/verify.py --results {params.results} --tmp {params.tmp} {params.readme}"
        " 2>&1 | tee {log}"


# rliable's aggregates beside Table 3 (workflow/scripts/rliable_report.py): IQM and mean greedy success
# with stratified-bootstrap intervals, and performance profiles, on the unseen layouts and the training
# map. Not part of the default target: rliable and what it pulls in (arch, pandas, statsmodels,
# seaborn) are the `rliable` extra, not the default install. `snakemake --cores 1 rliable` writes them.
RLIABLE_FILES = [*(f"{R}/tables/{name}.{ext}" for name in pipeline.RLIABLE_TABLES for ext in pipeline.TABLE_FORMATS),
                 *(f"{F}/{name}.{ext}" for name in pipeline.RLIABLE_FIGURES for ext in pipeline.FIGURE_FORMATS)]


rule rliable_report:
    input:
        scripts("rliable_report", "tables", "figures", "paper"),
        config=f"{R}/config.yaml",
        evals=settled(evals(MAIN.values(), [config["train_map"], *pipeline.unseen_layouts(config)])),
    output:
        RLIABLE_FILES,
    params:
        results=results_folder,
        tables=lambda wc, output: os.path.dirname(output[0]),
        figures=lambda wc, output: os.path.dirname(output[-1]),
    log:
        f"{R}/logs/rliable_report.log",
    shell:
        "python workflow/scripts/rliable_report.py --results {params.results} --config {input.config}"
        " --tables {params.tables} --figures {params.figures} > {log} 2>&1"


rule rliable:
    """The rliable outputs (needs the rliable extra: pip install -e '.[rliable]')."""
    input:
        RLIABLE_FILES,
