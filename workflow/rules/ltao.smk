# LTAO: several LGS around the pupil, combined by GLS; their maps and tab_SignalVariances.


rule asterism:
    output:
        "results/asterism/{family}_{design}.nc",
    wildcard_constraints:
        family="sh|pwfs",
        design=_alternatives(ASTERISM_DESIGNS),
    params:
        cfg=asterism_slice,
    log:
        "logs/asterism/{family}_{design}.log",
    benchmark:
        "benchmarks/asterism/{family}_{design}.tsv"
    threads: 2
    resources:
        mem_mb=8000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/asterism.py"


rule fig_GLS:
    input:
        sh=f"results/asterism/sh_{LTAO['shack_hartmann']}.nc",
        pw=f"results/asterism/pwfs_{LTAO['pyramid']}.nc",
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
        nc="results/tables/tab_SignalVariances.nc",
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


rule prediction:
    input:
        unpack(prediction_inputs),
    output:
        data="results/predictions/{prediction}.nc",
        figure=report(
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
        "logs/predictions/{prediction}.log",
    benchmark:
        "benchmarks/predictions/{prediction}.tsv"
    threads: 2
    resources:
        mem_mb=8000,
        runtime=20,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/prediction.py"


rule fig_CL_LTAO:
    input:
        unpack(ltao_inputs),
    output:
        data="results/predictions/ltao.nc",
        figure=report(
            "results/figures/fig_CL_LTAO.png",
            caption="../report/fig_CL_LTAO.rst",
            category="LTAO",
            labels={"figure": "fig_CL_LTAO"},
        ),
    params:
        cfg=lambda wildcards: ltao_slice(config),
    log:
        "logs/predictions/ltao.log",
    benchmark:
        "benchmarks/predictions/ltao.tsv"
    threads: 2
    resources:
        mem_mb=10000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_CL_LTAO.py"
