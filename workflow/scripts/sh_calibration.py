"""Rule `sh_calibration`: optical gains, centroiding matrix and modal interaction matrix."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import shack_hartmann as sh

with logged(snakemake.log[0], "sh_calibration", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    spots = open_dataset(snakemake.input.spots)
    ds = sh.calibration(cfg, spots, open_dataset(snakemake.input.modes))
    write_dataset(
        ds,
        snakemake.output[0],
        stage="calibration",
        config_slice=cfg,
        model=f"{sh.MODEL}; interaction matrix: {ds.attrs['interaction_method']}",
        title=f"Shack-Hartmann {cfg['design']} calibration",
    )
