# The paper's conclusions: how they move with the sodium profile and the SH weighting width,
# and the claims table (every headline number of the paper next to what the pipeline computed).


rule conclusions_variant:
    input:
        unpack(conclusion_variant_inputs),
    output:
        "results/studies/conclusions/{variant}.nc",
    wildcard_constraints:
        variant=_alternatives(CONCLUSION_VARIANTS) if CONCLUSION_VARIANTS else "(?!)",
    params:
        cfg=lambda wildcards: conclusions_stage.variant_slice(config, wildcards.variant),
    log:
        "logs/studies/conclusions_{variant}.log",
    benchmark:
        "benchmarks/studies/conclusions_{variant}.tsv"
    threads: 2
    resources:
        mem_mb=12000,
        runtime=60,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/conclusions_variant.py"


rule fig_conclusions_study:
    input:
        variants=expand("results/studies/conclusions/{v}.nc", v=CONCLUSION_VARIANTS),
        prediction=f"results/predictions/{config['ltao'].get('prediction')}.nc",
        ltao="results/predictions/ltao.nc",
        table="results/tables/tab_SignalVariances.nc",
    output:
        data="results/studies/conclusions.nc",
        figure=report(
            "results/figures/fig_conclusions_study.png",
            caption="../report/fig_conclusions_study.rst",
            category="Claims",
            labels={"figure": "fig_conclusions_study"},
        ),
    params:
        variants=CONCLUSION_VARIANTS,
        baseline={
            "sodium_profile": config["lgs"]["sodium_profile"],
            "weighting": config["shack_hartmann"].get(config["ltao"].get("shack_hartmann"), {}).get(
                "weighting"
            ),
        },
        profiles=config["conclusions_study"]["sodium_profiles"],
    log:
        "logs/studies/fig_conclusions_study.log",
    benchmark:
        "benchmarks/studies/fig_conclusions_study.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/fig_conclusions_study.py"


rule claims:
    input:
        unpack(claims_inputs),
    output:
        csv=report(
            "results/claims.csv",
            caption="../report/claims.rst",
            category="Claims",
            labels={"table": "claims"},
        ),
        nc="results/claims.nc",
    params:
        cfg=claims_slice(config, SRON_DESIGNS),
    log:
        "logs/claims.log",
    benchmark:
        "benchmarks/claims.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/claims.py"
