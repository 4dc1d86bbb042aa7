"""Rule `closed_loop_summary`: E2E runs of a case against the noise model; δ measured."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import closed_loop

with logged(snakemake.log[0], "closed_loop_summary", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    # the case: the rule's wildcard, or its params (the estimators' matched-filter loops)
    case = snakemake.params.get("case") or snakemake.wildcards.case
    sensors = {
        k: open_dataset(snakemake.input[k])
        for k in ("calibration", "sensitivity")
        if k in snakemake.input.keys()
    }
    ds = closed_loop.summary(
        case,
        cfg,
        [open_dataset(p) for p in snakemake.input.runs],
        open_dataset(snakemake.input.noiseless),
        open_dataset(snakemake.input.fit_alias),
        sensors,
        open_dataset(snakemake.input.noise_model)
        if "noise_model" in snakemake.input.keys()
        else None,
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="closed_loop",
        config_slice={**cfg, "case": case},
        model=f"{closed_loop.MODEL}; noise model: least squares D+ on the controlled modes",
        title=f"E2E vs model, {snakemake.wildcards.system} {case}",
    )
