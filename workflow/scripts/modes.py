"""Rule `modes`: compute the modal basis of one telescope and write its dataset."""

from lgswfs.datasets import write_dataset
from lgswfs.runtime import logged
from lgswfs.stages import modes

with logged(snakemake.log[0], "modes"):  # noqa: F821
    cfg = snakemake.params.cfg  # noqa: F821
    ds = modes.compute(cfg, workers=snakemake.threads)  # noqa: F821
    write_dataset(
        ds,
        snakemake.output[0],  # noqa: F821
        stage="modes",
        config_slice=cfg,
        model=modes.MODEL,
        title=f"lgswfs modal basis of telescope {cfg['telescope']}",
    )
