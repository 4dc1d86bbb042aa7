# Stage `modes`: pupil, DM geometry and the tip/tilt/focus + KL basis of each telescope.


rule modes:
    output:
        "results/{vdir}modes/{telescope}.nc",
    params:
        cfg=lambda wildcards: telescope_slice(cfg_of(wildcards), wildcards.telescope),
    log:
        "logs/{vdir}modes/{telescope}.log",
    benchmark:
        "benchmarks/{vdir}modes/{telescope}.tsv"
    priority: PRIORITY_HEAVY
    threads: 1
    resources:
        mem_mb=modes_mem_mb,
        runtime=modes_runtime_min,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/modes.py"


rule plot_modes:
    input:
        "results/modes/{telescope}.nc",
    output:
        report(
            "results/figures/modes_{telescope}.png",
            caption="../report/modes.rst",
            category="Modal basis",
            labels={"telescope": "{telescope}"},
        ),
    log:
        "logs/plot_modes/{telescope}.log",
    benchmark:
        "benchmarks/plot_modes/{telescope}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/plot_modes.py"
