"""Rule `prediction_noise_model`: the residual noise model of one sensor design in one case on a
coarse magnitude grid, on its own telescope (issue 21)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import noise_model

with logged(snakemake.log[0], "prediction_noise_model", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    case = snakemake.wildcards.case
    inputs = {k: open_dataset(v) for k, v in snakemake.input.items() if k != "modes"}
    ds = noise_model.prediction(
        case, cfg, open_dataset(snakemake.input.modes), inputs, threads=snakemake.threads
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="prediction_noise_model",
        config_slice=cfg,
        model=ds.attrs["residual_model"],
        title=f"residual noise model, {case} {snakemake.wildcards.design}",
    )
