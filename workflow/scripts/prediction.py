"""Rule `prediction`: model SR curves and limiting magnitudes of a system (fig_CL_40m)."""

import xarray as xr

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import predictions

with logged(snakemake.log[0], "prediction", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    i = snakemake.input
    sums = {k.removeprefix("sums_"): open_dataset(i[k]) for k in i.keys() if k.startswith("sums_")}
    cases = [k for k in i.keys() if k.startswith("noise_model_")]
    noise_model = (
        xr.concat([open_dataset(i[k]) for k in cases], dim="case", combine_attrs="drop")
        if cases
        else None
    )
    ds = predictions.curves(cfg, sums, open_dataset(i.fit_alias), noise_model)
    write_dataset(
        ds,
        snakemake.output[0],
        stage="prediction",
        config_slice=cfg,
        model="sensitivity_model_strehl",
        title=f"model SR curves, {cfg['system']}",
    )
