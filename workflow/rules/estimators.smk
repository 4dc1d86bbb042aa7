# Beyond the paper: each sensor with the LGS at its best linear estimator (matched filter for
# the SH, noise-weighted least squares for the pyramid) and at the Cramér-Rao bound of its
# pixels, per estimators system (baseline configuration only).


rule estimators:
    input:
        unpack(estimators_inputs),
    output:
        "results/estimators/{system}.nc",
    wildcard_constraints:
        system=_alternatives(ESTIMATOR_SYSTEMS) if ESTIMATOR_SYSTEMS else "(?!)",
    params:
        cfg=lambda wildcards: estimators_slice(config, wildcards.system),
    log:
        "logs/estimators/{system}.log",
    benchmark:
        "benchmarks/estimators/{system}.tsv"
    priority: estimators_priority
    threads: 2
    resources:
        mem_mb=6000,
        runtime=30,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/estimators.py"


rule fig_estimators:
    input:
        unpack(fig_estimators_inputs),
    output:
        report(
            "results/figures/fig_estimators_{system}.png",
            caption="../report/fig_estimators.rst",
            category="Beyond the paper",
            labels={"figure": "fig_estimators_{system}"},
        ),
    wildcard_constraints:
        system=_alternatives(ESTIMATOR_SYSTEMS) if ESTIMATOR_SYSTEMS else "(?!)",
    params:
        shade=tuple(config["predictions"]["lgs_return_magnitudes"]),
    log:
        "logs/figures/fig_estimators_{system}.log",
    benchmark:
        "benchmarks/figures/fig_estimators_{system}.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_estimators.py"


rule estimators_loop_run:
    input:
        unpack(estimators_loop_inputs),
    output:
        "results/estimators/{system}/loop/{magnitude}.nc",
    wildcard_constraints:
        system=_alternatives(ESTIMATOR_LOOPS) if ESTIMATOR_LOOPS else "(?!)",
    params:
        cfg=lambda wildcards: estimators_loop_slice(config, wildcards.system),
        case="sh_lgs",
    log:
        "logs/estimators/{system}/loop/{magnitude}.log",
    benchmark:
        "benchmarks/estimators/{system}/loop/{magnitude}.tsv"
    threads: 1
    resources:
        mem_mb=cl_mem_mb,
        runtime=60,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/closed_loop_run.py"


rule estimators_loop:
    input:
        unpack(estimators_loop_inputs),
        runs=lambda wildcards: expand(
            "results/estimators/{system}/loop/m{magnitude}.nc",
            system=wildcards.system,
            magnitude=[
                f"{m:g}" for m in config["estimators"]["systems"][wildcards.system]["loop"]["magnitudes"]
            ],
        ),
        noiseless="results/estimators/{system}/loop/noiseless.nc",
        fit_alias=lambda wildcards: fit_alias_path(
            config["estimators"]["systems"][wildcards.system]["fit_alias_from"]
        ),
    output:
        "results/estimators/{system}/loop.nc",
    wildcard_constraints:
        system=_alternatives(ESTIMATOR_LOOPS) if ESTIMATOR_LOOPS else "(?!)",
    params:
        cfg=lambda wildcards: estimators_loop_slice(config, wildcards.system),
        case="sh_lgs",
    log:
        "logs/estimators/{system}/loop_summary.log",
    benchmark:
        "benchmarks/estimators/{system}/loop_summary.tsv"
    threads: 1
    resources:
        mem_mb=4000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/closed_loop_summary.py"
