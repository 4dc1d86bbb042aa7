"""Rule `prediction_loops_summary`: a case's loops on every screen of a prediction's telescope
against the prediction's noise models."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import prediction_loops

with logged(snakemake.log[0], "prediction_loops_summary", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    case = snakemake.wildcards.case
    ds = prediction_loops.summary(
        case,
        [open_dataset(p) for p in snakemake.input.runs],
        open_dataset(snakemake.input.prediction),
        threshold=snakemake.params.threshold,
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="prediction_loops_summary",
        config_slice={**cfg, "case": case, "threshold": snakemake.params.threshold},
        model=prediction_loops.MODEL,
        title=f"E2E loops {cfg['system']} {case} against the prediction's noise models",
    )
