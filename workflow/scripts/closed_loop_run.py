"""Rule `closed_loop_run`: one end-to-end loop of a case at one magnitude (or noiseless)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import closed_loop

with logged(snakemake.log[0], "closed_loop_run", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    # the case: the rule's wildcard, or its params (the estimators' matched-filter loops)
    case = snakemake.params.get("case") or snakemake.wildcards.case
    label = snakemake.wildcards.magnitude
    magnitude = None if label == "noiseless" else float(label[1:])
    inputs = {k: open_dataset(v) for k, v in snakemake.input.items() if k != "modes"}
    ds = closed_loop.run(
        case,
        magnitude,
        cfg,
        open_dataset(snakemake.input.modes),
        inputs,
        threads=snakemake.threads,
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="closed_loop",
        config_slice={**cfg, "case": case, "magnitude": label},
        model=closed_loop.MODEL,
        title=f"E2E loop {snakemake.wildcards.system} {case} {label}",
    )
