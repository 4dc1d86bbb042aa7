# Shack-Hartmann with the guide star: spots -> calibration -> sensitivity (one design per wildcard).


rule sh_spots:
    output:
        "results/{vdir}spots/sh_{sh}_{source}.nc",
    params:
        cfg=lambda wildcards: shack_hartmann_slice(cfg_of(wildcards), wildcards.sh),
    log:
        "logs/{vdir}sh_spots/{sh}_{source}.log",
    benchmark:
        "benchmarks/{vdir}sh_spots/{sh}_{source}.tsv"
    priority: sh_priority
    threads: 1
    resources:
        mem_mb=sh_mem_mb,
        runtime=20,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/sh_spots.py"


rule sh_calibration:
    input:
        spots=lambda wildcards: sh_spots_path(wildcards.vdir, wildcards.sh, wildcards.source),
        modes=lambda wildcards: modes_of_sh(wildcards.vdir, wildcards.sh),
    output:
        "results/{vdir}calibration/sh_{sh}_{source}.nc",
    params:
        cfg=lambda wildcards: shack_hartmann_slice(cfg_of(wildcards), wildcards.sh),
    log:
        "logs/{vdir}sh_calibration/{sh}_{source}.log",
    benchmark:
        "benchmarks/{vdir}sh_calibration/{sh}_{source}.tsv"
    priority: sh_priority
    threads: 1
    resources:
        mem_mb=sh_mem_mb,
        runtime=60,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/sh_calibration.py"


rule sh_sensitivity:
    input:
        spots=lambda wildcards: sh_spots_path(wildcards.vdir, wildcards.sh, wildcards.source),
        calibration=lambda wildcards: sh_calibration_path(
            wildcards.vdir, wildcards.sh, wildcards.source
        ),
    output:
        "results/{vdir}sensitivity/sh_{sh}_{source}.nc",
    log:
        "logs/{vdir}sh_sensitivity/{sh}_{source}.log",
    benchmark:
        "benchmarks/{vdir}sh_sensitivity/{sh}_{source}.tsv"
    priority: sh_priority
    threads: 1
    resources:
        mem_mb=sh_mem_mb,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/sh_sensitivity.py"


rule plot_sh_spots:
    input:
        "results/spots/sh_{sh}_lgs.nc",
    output:
        report(
            "results/figures/sh_spots_{sh}.png",
            caption="../report/sh_spots.rst",
            category="Shack-Hartmann",
            labels={"design": "{sh}", "figure": "spots"},
        ),
    log:
        "logs/plot_sh_spots/{sh}.log",
    benchmark:
        "benchmarks/plot_sh_spots/{sh}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/plot_sh_spots.py"


rule plot_sh_sensitivity:
    input:
        expand("results/sensitivity/sh_{sh}_lgs.nc", sh=SH_SENSITIVITY_DESIGNS),
    output:
        report(
            "results/figures/sh_sensitivity.png",
            caption="../report/sh_sensitivity.rst",
            category="Shack-Hartmann",
            labels={"design": "all", "figure": "sensitivity"},
        ),
    params:
        labels=SH_SENSITIVITY_DESIGNS,
    log:
        "logs/plot_sh_sensitivity.log",
    benchmark:
        "benchmarks/plot_sh_sensitivity.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/plot_sh_sensitivity.py"
