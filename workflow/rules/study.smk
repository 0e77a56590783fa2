# The learning study behind the shared learner's settings (results/benchmarks/learning.md): each
# setting of workflow/scripts/learning_study.py and seed is one `clars train` job into build/study/.
# Not part of the default target:
#
#     snakemake --cores 2 study                                   # every missing run
#     snakemake --cores 2 build/study/<setting>/seed<k>/summary.json
#     python workflow/scripts/learning_study.py report            # keep them: learning.md, learning.png
import learning_study as study  # noqa: E402


rule study_maps:
    """The empty 5x5 and 8x8 rooms of the cheap probes (never one of the eight layouts)."""
    output:
        study.PROBE_MAPS,
    log:
        f"{study.RUNS}/logs/maps.log",
    shell:
        "python workflow/scripts/learning_study.py maps > {log} 2>&1"


rule study_train:
    input:
        rules.study_maps.output,
    output:
        f"{study.RUNS}/{{setting}}/seed{{seed}}/summary.json",
    wildcard_constraints:
        setting="|".join(map(re.escape, study.SETTING)),
    params:
        args=lambda wc: study.train_args(study.SETTING[wc.setting], int(wc.seed)),
    log:
        f"{study.RUNS}/{{setting}}/seed{{seed}}.log",
    threads: 1
    shell:
        "clars train {params.args} > {log} 2>&1"


rule study:
    """Every run of every setting (a setting's own seeds)."""
    input:
        [f"{study.RUNS}/{s.name}/seed{seed}/summary.json" for s in study.SETTINGS for seed in s.seeds],
    localrule: True
