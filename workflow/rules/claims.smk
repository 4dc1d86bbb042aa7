# The paper's conclusions: how they move with the sodium profile and the SH weighting width,
# and the claims table (every headline number of the paper next to what the pipeline computed).


rule conclusions:
    input:
        unpack(conclusions_inputs),
    output:
        "results/studies/conclusions.nc",
    params:
        variants=CONCLUSION_VARIANTS,
        overrides={v: o for v, o in variant_overrides(config).items() if v in CONCLUSION_VARIANTS},
        baseline={
            "sodium_profile": config["lgs"]["sodium_profile"],
            "weighting": config["shack_hartmann"].get(config["ltao"].get("shack_hartmann"), {}).get(
                "weighting"
            ),
        },
    log:
        "logs/studies/conclusions.log",
    benchmark:
        "benchmarks/studies/conclusions.tsv"
    threads: 1
    resources:
        mem_mb=2000,
        runtime=10,
    conda:
        "../envs/lgswfs.yaml"
    script:
        "../scripts/conclusions.py"


rule fig_conclusions_study:
    input:
        "results/studies/conclusions.nc",
    output:
        report(
            "results/figures/fig_conclusions_study.png",
            caption="../report/fig_conclusions_study.rst",
            category="Claims",
            labels={"figure": "fig_conclusions_study"},
        ),
    params:
        profiles={
            "baseline": config["lgs"]["sodium_profile"],
            **{
                v: VARIANTS[v]["lgs"]["sodium_profile"]
                for v in CONCLUSION_VARIANTS
                if VARIANTS[v]["lgs"]["sodium_profile"] != config["lgs"]["sodium_profile"]
            },
        },
    log:
        "logs/figures/fig_conclusions_study.log",
    benchmark:
        "benchmarks/figures/fig_conclusions_study.tsv"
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
