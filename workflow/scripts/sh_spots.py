"""Rule `sh_spots`: noiseless images, weights and elongation map of a Shack-Hartmann design."""

from lgswfs.pipeline.datasets import write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import shack_hartmann as sh

with logged(snakemake.log[0], "sh_spots", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    source = snakemake.wildcards.source
    ds = sh.spots(cfg, source)
    write_dataset(
        ds,
        snakemake.output[0],
        stage="spots",
        config_slice={**cfg, "source": source},
        model=sh.MODEL,
        title=f"Shack-Hartmann {cfg['design']} reference images ({source})",
    )
