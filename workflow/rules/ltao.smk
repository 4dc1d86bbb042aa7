# LTAO: several LGS around the pupil, combined by GLS; their maps and tab_SignalVariances; the
# model curves of the single sensors (predictions) and of the LTAO systems. These stages, like
# the SH and pyramid ones, also run for each variant (results/variants/<name>/).


rule asterism:
    input:
        unpack(lambda wildcards: asterism_inputs_of(wildcards.vdir, wildcards.family, wildcards.design)),
    output:
        "results/{vdir}asterism/{family}_{design}.nc",
    wildcard_constraints:
        family="sh|pwfs",
        design=_alternatives(ASTERISM_DESIGNS),
    params:
        cfg=asterism_slice,
    log:
        "logs/{vdir}asterism/{family}_{design}.log",
    benchmark:
        "benchmarks/{vdir}asterism/{family}_{design}.tsv"
    threads: 2
    resources:
        mem_mb=8000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/asterism.py"


rule signal_variances:
    input:
        sh=lambda wildcards: asterism_path(wildcards.vdir, "sh", LTAO["shack_hartmann"]),
        pw=lambda wildcards: asterism_path(wildcards.vdir, "pwfs", LTAO["pyramid"]),
    output:
        "results/{vdir}tables/tab_SignalVariances.nc",
    log:
        "logs/{vdir}asterism/tab_SignalVariances.log",
    benchmark:
        "benchmarks/{vdir}asterism/tab_SignalVariances.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/signal_variances.py"


rule fig_GLS:
    input:
        sh=asterism_path("", "sh", LTAO["shack_hartmann"]) if None not in LTAO.values() else [],
        pw=asterism_path("", "pwfs", LTAO["pyramid"]) if None not in LTAO.values() else [],
        table="results/tables/tab_SignalVariances.nc",
    output:
        sh=report(
            "results/figures/fig_GLSCentroidingVarianceSH.png",
            caption="../report/fig_GLSCentroidingVarianceSH.rst",
            category="LTAO",
            labels={"figure": "fig_GLSCentroidingVarianceSH"},
        ),
        pw=report(
            "results/figures/fig_GLSCentroidingVariancePWFS.png",
            caption="../report/fig_GLSCentroidingVariancePWFS.rst",
            category="LTAO",
            labels={"figure": "fig_GLSCentroidingVariancePWFS"},
        ),
        table=report(
            "results/tables/tab_SignalVariances.csv",
            caption="../report/tab_SignalVariances.rst",
            category="LTAO",
            labels={"table": "tab_SignalVariances"},
        ),
    log:
        "logs/figures/fig_GLS.log",
    benchmark:
        "benchmarks/figures/fig_GLS.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_GLS.py"


rule noise_sums:
    input:
        unpack(lambda wildcards: noise_sums_inputs_of(wildcards.vdir, wildcards.case, wildcards.design)),
    output:
        "results/{vdir}predictions/noise_sums/{case}_{design}.nc",
    wildcard_constraints:
        case=_alternatives(CL_CASES),
        design=_alternatives(sorted(set(SH_DESIGNS) | set(PWFS_DESIGNS))),
    params:
        cfg=lambda wildcards: noise_sums_slice(cfg_of(wildcards), wildcards.case, wildcards.design),
    log:
        "logs/{vdir}predictions/noise_sums/{case}_{design}.log",
    benchmark:
        "benchmarks/{vdir}predictions/noise_sums/{case}_{design}.tsv"
    priority: design_priority
    threads: 1
    resources:
        mem_mb=5000,
        runtime=20,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/noise_sums.py"


rule prediction:
    input:
        unpack(prediction_inputs),
    output:
        "results/{vdir}predictions/{prediction}.nc",
    wildcard_constraints:
        prediction=_alternatives(PREDICTIONS) if PREDICTIONS else "(?!)",
    params:
        cfg=lambda wildcards: prediction_slice(cfg_of(wildcards), wildcards.prediction),
    log:
        "logs/{vdir}predictions/{prediction}.log",
    benchmark:
        "benchmarks/{vdir}predictions/{prediction}.tsv"
    priority: prediction_priority
    threads: 1
    resources:
        mem_mb=2000,
        runtime=20,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/prediction.py"


rule prediction_noise_model:
    input:
        unpack(prediction_noise_model_inputs),
    output:
        "results/{vdir}predictions/noise_model/{case}_{design}.nc",
    wildcard_constraints:
        case=_alternatives(CL_CASES),
        design=_alternatives(sorted({d for _, d in NOISE_MODEL_DESIGNS})) if NOISE_MODEL_DESIGNS else "(?!)",
    params:
        cfg=lambda wildcards: sensor_noise_model_slice(
            cfg_of(wildcards), wildcards.case, wildcards.design
        ),
    log:
        "logs/{vdir}predictions/noise_model/{case}_{design}.log",
    benchmark:
        "benchmarks/{vdir}predictions/noise_model/{case}_{design}.tsv"
    priority: design_priority
    threads: prediction_noise_model_threads
    resources:
        mem_mb=prediction_noise_model_mem_mb,
        runtime=60,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/prediction_noise_model.py"


rule fig_CL_prediction:
    input:
        prediction="results/predictions/{prediction}.nc",
        pwfs_lgs=lambda wildcards: pwfs_sensitivity_path(
            "", config["predictions"]["systems"][wildcards.prediction]["pyramid"]
        ),
    output:
        report(
            "results/figures/fig_CL_{prediction}.png",
            caption="../report/fig_CL_prediction.rst",
            category="Predictions",
            labels={"figure": "fig_CL_{prediction}"},
        ),
    wildcard_constraints:
        prediction=_alternatives(PREDICTIONS) if PREDICTIONS else "(?!)",
    params:
        cfg=lambda wildcards: prediction_slice(config, wildcards.prediction),
    log:
        "logs/figures/fig_CL_{prediction}.log",
    benchmark:
        "benchmarks/figures/fig_CL_{prediction}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_CL_prediction.py"


rule ltao_pyramid:
    input:
        unpack(lambda wildcards: ltao_pyramid_inputs_of(wildcards.vdir)),
    output:
        "results/{vdir}predictions/ltao_pyramid.nc",
    params:
        cfg=lambda wildcards: asterism_slice_of(cfg_of(wildcards), "pwfs", config["ltao"]["pyramid"]),
    log:
        "logs/{vdir}predictions/ltao_pyramid.log",
    benchmark:
        "benchmarks/{vdir}predictions/ltao_pyramid.tsv"
    threads: 1
    resources:
        mem_mb=8000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/ltao_pyramid.py"


rule ltao:
    input:
        unpack(ltao_inputs),
    output:
        "results/{vdir}predictions/ltao.nc",
    params:
        cfg=lambda wildcards: ltao_slice(cfg_of(wildcards)),
    log:
        "logs/{vdir}predictions/ltao.log",
    benchmark:
        "benchmarks/{vdir}predictions/ltao.tsv"
    threads: 1
    resources:
        mem_mb=10000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/ltao.py"


rule fig_CL_LTAO:
    input:
        "results/predictions/ltao.nc",
    output:
        report(
            "results/figures/fig_CL_LTAO.png",
            caption="../report/fig_CL_LTAO.rst",
            category="LTAO",
            labels={"figure": "fig_CL_LTAO"},
        ),
    params:
        shade=lambda wildcards: tuple(ltao_slice(config)["lgs_return_magnitudes"]),
    log:
        "logs/figures/fig_CL_LTAO.log",
    benchmark:
        "benchmarks/figures/fig_CL_LTAO.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_CL_LTAO.py"
