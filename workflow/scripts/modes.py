"""Rule `modes`: compute the modal basis of one telescope and write its dataset."""

from lgswfs.pipeline.datasets import write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import modes

with logged(snakemake.log[0], "modes", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    ds = modes.compute(cfg, workers=snakemake.threads)
    write_dataset(
        ds,
        snakemake.output[0],
        stage="modes",
        config_slice=cfg,
        model=modes.MODEL,
        title=f"lgswfs modal basis of telescope {cfg['telescope']}",
    )
