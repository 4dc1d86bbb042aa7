"""Rule `fitting_error`: the modal basis fitted to the fit + alias screens, without a sensor."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import closed_loop

with logged(snakemake.log[0], "fitting_error", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    ds = closed_loop.fitting_error(cfg, open_dataset(snakemake.input.modes))
    write_dataset(
        ds,
        snakemake.output[0],
        stage="closed_loop",
        config_slice=cfg,
        model="least_squares_modal_fit_of_static_screens",
        title=f"fitting error, {cfg['system']}",
    )
