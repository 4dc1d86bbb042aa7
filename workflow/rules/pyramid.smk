# Pyramid with the guide star: interaction matrix and sensitivities; the sensitivity figures.


rule pwfs_sensitivity:
    input:
        unpack(pwfs_sensitivity_inputs),
    output:
        "results/{vdir}sensitivity/pwfs_{pwfs}_{source}.nc",
    params:
        cfg=lambda wildcards: pyramid_slice(cfg_of(wildcards), wildcards.pwfs),
    log:
        "logs/{vdir}pwfs_sensitivity/{pwfs}_{source}.log",
    benchmark:
        "benchmarks/{vdir}pwfs_sensitivity/{pwfs}_{source}.tsv"
    priority: pwfs_priority
    threads: pwfs_threads
    resources:
        mem_mb=8000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/pwfs_sensitivity.py"


rule sensitivity_ratios:
    input:
        sh=expand("results/sensitivity/sh_{d}_lgs.nc", d=SRON_DESIGNS),
        pw=expand("results/sensitivity/pwfs_{d}_lgs.nc", d=SRON_DESIGNS),
    output:
        "results/sensitivity/ratios.nc",
    params:
        labels=SRON_DESIGNS,
    log:
        "logs/sensitivity/ratios.log",
    benchmark:
        "benchmarks/sensitivity/ratios.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/sensitivity_ratios.py"


rule fig_SH_sRON:
    input:
        sh=expand("results/sensitivity/sh_{d}_lgs.nc", d=SRON_DESIGNS),
        pw=expand("results/sensitivity/pwfs_{d}_lgs.nc", d=SRON_DESIGNS),
    output:
        report(
            "results/figures/fig_SH_sRON.png",
            caption="../report/fig_SH_sRON.rst",
            category="Sensitivity",
            labels={"figure": "fig_SH_sRON"},
        ),
    params:
        labels=SRON_DESIGNS,
    log:
        "logs/figures/fig_SH_sRON.log",
    benchmark:
        "benchmarks/figures/fig_SH_sRON.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_SH_sRON.py"


rule fig_SH_HARMONI:
    input:
        unpack(harmoni_inputs),
    output:
        report(
            "results/figures/fig_SH_HARMONI.png",
            caption="../report/fig_SH_HARMONI.rst",
            category="Sensitivity",
            labels={"figure": "fig_SH_HARMONI"},
        ),
    log:
        "logs/figures/fig_SH_HARMONI.log",
    benchmark:
        "benchmarks/figures/fig_SH_HARMONI.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_SH_HARMONI.py"


rule pwfs_lgs_convergence:
    output:
        "results/studies/pwfs_lgs_model_convergence.nc",
    params:
        cfg=lambda wildcards: {
            **config["studies"]["pwfs_lgs_convergence"],
            "wavelength_sensing_m": config["wavelength_sensing_m"],
            "target_lambda_over_pixel": lgs_size_over_pixel(),
        },
    log:
        "logs/studies/pwfs_lgs_convergence.log",
    benchmark:
        "benchmarks/studies/pwfs_lgs_convergence.tsv"
    threads: 1
    resources:
        mem_mb=6000,
        runtime=60,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/pwfs_lgs_convergence.py"


rule fig_pwfs_lgs_model_convergence:
    input:
        study="results/studies/pwfs_lgs_model_convergence.nc",
        **({"direct": "results/studies/pwfs_source_size.nc"} if PWFS_SOURCE_SIZE else {}),
    output:
        report(
            "results/figures/fig_pwfs_lgs_model_convergence.png",
            caption="../report/fig_pwfs_lgs_model_convergence.rst",
            category="Pyramid",
            labels={"figure": "fig_pwfs_lgs_model_convergence"},
        ),
    log:
        "logs/figures/fig_pwfs_lgs_model_convergence.log",
    benchmark:
        "benchmarks/figures/fig_pwfs_lgs_model_convergence.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_pwfs_lgs_model_convergence.py"


rule pwfs_source_size:
    input:
        unpack(source_size_inputs),
    output:
        "results/studies/pwfs_source_size.nc",
    params:
        cfg=lambda wildcards: source_size_slice(PWFS_SOURCE_SIZE),
        transfer=lambda wildcards: source_size_slice(PWFS_SOURCE_TRANSFER)
        if PWFS_SOURCE_TRANSFER
        else None,
    log:
        "logs/studies/pwfs_source_size.log",
    benchmark:
        "benchmarks/studies/pwfs_source_size.tsv"
    priority: PRIORITY_HEAVY
    threads: 2
    resources:
        mem_mb=8000,
        runtime=60,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/pwfs_source_size.py"


rule fig_pwfs_source_size:
    input:
        "results/studies/pwfs_source_size.nc",
    output:
        report(
            "results/figures/fig_pwfs_source_size.png",
            caption="../report/fig_pwfs_source_size.rst",
            category="Pyramid",
            labels={"figure": "fig_pwfs_source_size"},
        ),
    log:
        "logs/figures/fig_pwfs_source_size.log",
    benchmark:
        "benchmarks/figures/fig_pwfs_source_size.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=5,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_pwfs_source_size.py"
