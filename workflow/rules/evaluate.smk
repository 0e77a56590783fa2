# Greedy evaluation of every trained model on every evaluation layout (its fixed task set in
# maps/), and rerun recordings of the compared methods (the paper's and the reference methods).


rule evaluate:
    input:
        settled(run_files("{run_id}", "{seed}", "model.safetensors", "summary.json")),
        map=ancient("maps/{layout}.map"),
        tasks=ancient("maps/{layout}.tasks.csv"),
    output:
        f"{R}/eval/{{run_id}}/seed{{seed}}/{{layout}}.json",
    params:
        run=lambda wc: run_dir(wc.run_id, wc.seed),
    log:
        f"{R}/logs/eval/{{run_id}}/seed{{seed}}/{{layout}}.log",
    benchmark:
        f"{R}/benchmarks/eval/{{run_id}}/seed{{seed}}/{{layout}}.tsv"
    threads: 1
    # Before any training job that is ready too: a finished run is then complete (and committable)
    # within seconds, not after the next runs' hour.
    priority: 1
    shell:
        "clars evaluate --checkpoint {params.run} --map {wildcards.layout} --out {output} > {log} 2>&1"


rule record:
    input:
        lambda wc: settled(run_files(COMPARED[wc.method].id, ROLLOUT_SEED, "model.safetensors", "summary.json")),
        map=ancient("maps/{layout}.map"),
    output:
        f"{R}/rollouts/{{method}}/{{layout}}.rrd",
    params:
        run=lambda wc: run_dir(COMPARED[wc.method].id, ROLLOUT_SEED),
        episodes=config["rollout_episodes"],
    log:
        f"{R}/logs/record/{{method}}/{{layout}}.log",
    threads: 1
    shell:
        "clars record --checkpoint {params.run} --map {wildcards.layout} --episodes {params.episodes}"
        " --seed 0 --out {output} > {log} 2>&1"
