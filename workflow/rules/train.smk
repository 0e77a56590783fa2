# Training: one config file per configuration, then one job per (configuration, seed). An
# interrupted job resumes from the run folder's checkpoint.pt, which is not a declared output, so
# Snakemake leaves it in place. Before training starts, the job stamps the run folder with the
# version of the code it trains with (trained_at.json, for PROVENANCE.json).


rule run_config:
    output:
        f"{R}/runs/{{run_id}}/config.yaml",
    params:
        # Recorded by Snakemake: a changed key that the run reads rewrites the file and so retrains
        # the run, while a key it never reads (seeds, another method's: clars.algos.keys_not_read) does not.
        text=lambda wc: pipeline.run_config_text(config, RUNS[wc.run_id]),
    localrule: True
    run:
        from clars.io import atomic_write

        atomic_write(output[0], params.text)


rule train:
    input:
        maps=lambda wc: settled(pipeline.training_inputs(RUNS[wc.run_id], config)),
        config=lambda wc: settled([f"{R}/runs/{wc.run_id}/config.yaml"]),
    output:
        metrics=f"{R}/runs/{{run_id}}/seed{{seed}}/{pipeline.METRICS}",
        summary=f"{R}/runs/{{run_id}}/seed{{seed}}/summary.json",
        model=f"{R}/runs/{{run_id}}/seed{{seed}}/model.safetensors",
        trained_at=f"{R}/runs/{{run_id}}/seed{{seed}}/{pipeline.TRAINED_AT}",
    params:
        out=lambda wc: run_dir(wc.run_id, wc.seed),
        args=lambda wc: pipeline.train_args(RUNS[wc.run_id]),
    log:
        f"{R}/logs/train/{{run_id}}/seed{{seed}}.log",
    benchmark:
        f"{R}/benchmarks/train/{{run_id}}/seed{{seed}}.tsv"
    threads: 1
    shell:
        "(python workflow/scripts/provenance.py stamp --out {output.trained_at}"
        " && clars train {params.args} --config {input.config} --seed {wildcards.seed} --out {params.out}"
        " --resume --threads {threads}) > {log} 2>&1"
