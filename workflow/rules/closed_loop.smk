# End-to-end closed loops (8 m, 16 m): one job per system, case and magnitude (on every screen); fig_CL.


rule closed_loop_run:
    input:
        unpack(cl_sensor_inputs),
    output:
        "results/closed_loop/{system}/{case}/{magnitude}.nc",
    params:
        cfg=lambda wildcards: closed_loop_run_slice(config, wildcards.system, wildcards.case),
    log:
        "logs/closed_loop/{system}/{case}/{magnitude}.log",
    benchmark:
        "benchmarks/closed_loop/{system}/{case}/{magnitude}.tsv"
    priority: loop_priority
    threads: cl_threads
    resources:
        mem_mb=cl_mem_mb,
        runtime=60,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/closed_loop_run.py"


rule fit_alias:
    input:
        unpack(lambda wildcards: cl_inputs(wildcards.system, "pwfs_ngs")),
    output:
        "results/closed_loop/{system}/fit_alias.nc",
    params:
        cfg=lambda wildcards: closed_loop_slice(config, wildcards.system),
    log:
        "logs/closed_loop/{system}/fit_alias.log",
    benchmark:
        "benchmarks/closed_loop/{system}/fit_alias.tsv"
    threads: 1
    resources:
        mem_mb=cl_mem_mb,
        runtime=120,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fit_alias.py"


rule fitting_error:
    input:
        modes=lambda wildcards: cl_inputs(wildcards.system, "pwfs_ngs")["modes"],
    output:
        "results/closed_loop/{system}/fitting.nc",
    params:
        cfg=lambda wildcards: closed_loop_slice(config, wildcards.system),
    log:
        "logs/closed_loop/{system}/fitting.log",
    benchmark:
        "benchmarks/closed_loop/{system}/fitting.tsv"
    threads: 1
    resources:
        mem_mb=cl_mem_mb,
        runtime=20,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fitting_error.py"


rule closed_loop_noise_model:
    input:
        unpack(cl_sensor_inputs),
    output:
        "results/closed_loop/{system}/{case}/noise_model.nc",
    params:
        cfg=lambda wildcards: noise_model_slice(config, wildcards.system, wildcards.case),
    log:
        "logs/closed_loop/{system}/{case}_noise_model.log",
    benchmark:
        "benchmarks/closed_loop/{system}/{case}_noise_model.tsv"
    priority: loop_priority
    threads: noise_model_threads
    resources:
        mem_mb=cl_mem_mb,
        runtime=60,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/noise_model.py"


rule closed_loop_summary:
    input:
        unpack(cl_sensor_inputs),
        runs=lambda wildcards: expand(
            "results/closed_loop/{system}/{case}/{magnitude}.nc",
            system=wildcards.system,
            case=wildcards.case,
            magnitude=cl_magnitudes(wildcards.system, wildcards.case),
        ),
        noiseless="results/closed_loop/{system}/{case}/noiseless.nc",
        fit_alias="results/closed_loop/{system}/fit_alias.nc",
        noise_model="results/closed_loop/{system}/{case}/noise_model.nc",
    output:
        "results/closed_loop/{system}/{case}.nc",
    params:
        cfg=lambda wildcards: closed_loop_slice(config, wildcards.system),
    log:
        "logs/closed_loop/{system}/{case}_summary.log",
    benchmark:
        "benchmarks/closed_loop/{system}/{case}_summary.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/closed_loop_summary.py"


rule noise_propagation:
    input:
        expand("results/closed_loop/{system}/{case}.nc", system=CL_SYSTEMS, case=CL_CASES),
    output:
        "results/closed_loop/noise_propagation.nc",
    params:
        systems=CL_SYSTEMS,
        cases=CL_CASES,
    log:
        "logs/closed_loop/noise_propagation.log",
    benchmark:
        "benchmarks/closed_loop/noise_propagation.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/noise_propagation.py"


rule fig_CL:
    input:
        expand("results/closed_loop/{system}/{case}.nc", system=CL_SYSTEMS, case=CL_CASES),
    output:
        figure=report(
            "results/figures/fig_CL.png",
            caption="../report/fig_CL.rst",
            category="Closed loop",
            labels={"figure": "fig_CL"},
        ),
        validation=report(
            "results/figures/fig_CL_noise_validation.png",
            caption="../report/fig_CL_noise_validation.rst",
            category="Closed loop",
            labels={"figure": "fig_CL_noise_validation"},
        ),
    params:
        systems=CL_SYSTEMS,
        cases=CL_CASES,
    log:
        "logs/figures/fig_CL.log",
    benchmark:
        "benchmarks/figures/fig_CL.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_CL.py"


rule loop_noise:
    input:
        unpack(cl_sensor_inputs),
    output:
        "results/studies/loop_noise/{system}/{case}.nc",
    params:
        cfg=lambda wildcards: loop_noise_slice(config, wildcards.system, wildcards.case),
    log:
        "logs/studies/loop_noise/{system}/{case}.log",
    benchmark:
        "benchmarks/studies/loop_noise/{system}/{case}.tsv"
    threads: cl_threads
    resources:
        mem_mb=cl_mem_mb,
        runtime=120,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/loop_noise.py"


rule loop_noise_table:
    input:
        cases=loop_noise_outputs(),
        models=loop_noise_models(),
    output:
        "results/studies/loop_noise.nc",
    log:
        "logs/studies/loop_noise_table.log",
    benchmark:
        "benchmarks/studies/loop_noise_table.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/loop_noise_table.py"


rule fig_loop_noise:
    input:
        table="results/studies/loop_noise.nc",
        cases=loop_noise_outputs(),
    output:
        figure=report(
            "results/figures/fig_loop_noise.png",
            caption="../report/fig_loop_noise.rst",
            category="Closed loop",
            labels={"figure": "fig_loop_noise"},
        ),
    log:
        "logs/figures/fig_loop_noise.log",
    benchmark:
        "benchmarks/figures/fig_loop_noise.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_loop_noise.py"


# E2E loops on a prediction's own telescope (the 40 m): opt-in, `snakemake prediction_loops`
rule prediction_loop_screen:
    input:
        unpack(prediction_loop_inputs),
    output:
        "results/predictions/loops/{prediction}/{case}/screen{screen}.nc",
    wildcard_constraints:
        prediction=_alternatives(LOOP_PREDICTIONS) if LOOP_PREDICTIONS else "(?!)",
        case=_alternatives(LOOP_PREDICTION_CASES),
        screen=r"[1-9]\d*",
    params:
        cfg=lambda wildcards: prediction_loops_slice(
            config, wildcards.prediction, wildcards.case
        ),
    log:
        "logs/predictions/loops/{prediction}/{case}/screen{screen}.log",
    benchmark:
        "benchmarks/predictions/loops/{prediction}/{case}/screen{screen}.tsv"
    threads: 1
    resources:
        mem_mb=prediction_loop_mem_mb,
        runtime=120,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/prediction_loop_screen.py"


rule prediction_loops_summary:
    input:
        runs=prediction_loop_runs,
        prediction="results/predictions/{prediction}.nc",
    output:
        "results/predictions/loops/{prediction}_{case}.nc",
    wildcard_constraints:
        prediction=_alternatives(LOOP_PREDICTIONS) if LOOP_PREDICTIONS else "(?!)",
        case=_alternatives(LOOP_PREDICTION_CASES),
    params:
        cfg=lambda wildcards: prediction_loops_slice(
            config, wildcards.prediction, wildcards.case
        ),
        threshold=config["predictions"]["limiting_fractions"][0],
    log:
        "logs/predictions/loops/{prediction}_{case}.log",
    benchmark:
        "benchmarks/predictions/loops/{prediction}_{case}.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/prediction_loops_summary.py"


rule fig_CL_prediction_loops:
    input:
        summaries=lambda wildcards: expand(
            "results/predictions/loops/{prediction}_{case}.nc",
            prediction=wildcards.prediction,
            case=LOOP_PREDICTION_CASES,
        ),
        prediction="results/predictions/{prediction}.nc",
    output:
        report(
            "results/figures/fig_CL_{prediction}_loops.png",
            caption="../report/fig_CL_prediction_loops.rst",
            category="Predictions",
            labels={"figure": "fig_CL_{prediction}_loops"},
        ),
    wildcard_constraints:
        prediction=_alternatives(LOOP_PREDICTIONS) if LOOP_PREDICTIONS else "(?!)",
    log:
        "logs/figures/fig_CL_{prediction}_loops.log",
    benchmark:
        "benchmarks/figures/fig_CL_{prediction}_loops.tsv"
    threads: 1
    resources:
        mem_mb=1000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_CL_prediction_loops.py"


rule prediction_loops:
    input:
        prediction_loops_outputs(),
    default_target: False
