# Validation studies of the SH noise model (App. A and §2.2).


rule lgs_centroiding:
    input:
        spots=lambda wildcards: sh_output("spots", config["studies"]["lgs_centroiding"]),
        calibration=lambda wildcards: sh_output("calibration", config["studies"]["lgs_centroiding"]),
    output:
        "results/studies/lgs_centroiding.nc",
    params:
        cfg=lambda wildcards: study_slice(config, "lgs_centroiding"),
    log:
        "logs/studies/lgs_centroiding.log",
    benchmark:
        "benchmarks/studies/lgs_centroiding.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/lgs_centroiding.py"


rule sh_open_loop:
    input:
        spots=lambda wildcards: sh_output("spots", config["studies"]["open_loop"]),
        calibration=lambda wildcards: sh_output("calibration", config["studies"]["open_loop"]),
    output:
        "results/studies/sh_open_loop.nc",
    params:
        cfg=lambda wildcards: study_slice(config, "open_loop"),
    log:
        "logs/studies/sh_open_loop.log",
    benchmark:
        "benchmarks/studies/sh_open_loop.tsv"
    threads: 1
    resources:
        mem_mb=6000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/sh_open_loop.py"


rule fig_LGS_Centroiding:
    input:
        "results/studies/lgs_centroiding.nc",
    output:
        report(
            "results/figures/fig_LGS_Centroiding.png",
            caption="../report/fig_LGS_Centroiding.rst",
            category="Appendix A",
            labels={"figure": "fig_LGS_Centroiding"},
        ),
    log:
        "logs/figures/fig_LGS_Centroiding.log",
    benchmark:
        "benchmarks/figures/fig_LGS_Centroiding.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/plot_study.py"


rule fig_SH_OL_16m:
    input:
        "results/studies/sh_open_loop.nc",
    output:
        report(
            "results/figures/fig_SH_OL_16m.png",
            caption="../report/fig_SH_OL_16m.rst",
            category="Shack-Hartmann",
            labels={"figure": "fig_SH_OL_16m"},
        ),
    log:
        "logs/figures/fig_SH_OL_16m.log",
    benchmark:
        "benchmarks/figures/fig_SH_OL_16m.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/plot_study.py"


rule single_spot:
    output:
        "results/studies/{single_spot}.nc",
    params:
        cfg=lambda wildcards: study_slice(config, "single_spot"),
    log:
        "logs/studies/{single_spot}.log",
    benchmark:
        "benchmarks/studies/{single_spot}.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/single_spot.py"


rule plot_single_spot:
    input:
        "results/studies/{single_spot}.nc",
    output:
        report(
            "results/figures/{single_spot}.png",
            caption="../report/single_spot.rst",
            category="Appendix A",
            labels={"figure": "{single_spot}"},
        ),
    log:
        "logs/figures/{single_spot}.log",
    benchmark:
        "benchmarks/figures/{single_spot}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/plot_single_spot.py"
