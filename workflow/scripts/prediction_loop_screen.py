"""Rule `prediction_loop_screen`: a case's E2E loops on one screen of a prediction's telescope,
noiseless and at each magnitude."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import prediction_loops

with logged(snakemake.log[0], "prediction_loop_screen", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    case, index = snakemake.wildcards.case, int(snakemake.wildcards.screen)
    inputs = {k: open_dataset(v) for k, v in snakemake.input.items() if k != "modes"}
    ds = prediction_loops.screen_runs(case, cfg, open_dataset(snakemake.input.modes), inputs, index)
    write_dataset(
        ds,
        snakemake.output[0],
        stage="prediction_loop_screen",
        config_slice={**cfg, "case": case, "screen": index},
        model=prediction_loops.MODEL,
        title=f"E2E loops {cfg['system']} {case} screen {index}",
    )
