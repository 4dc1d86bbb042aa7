"""Rule `fit_alias`: σ²_fit+alias from noiseless NGS pyramid loops on independent screens."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import closed_loop

with logged(snakemake.log[0], "fit_alias", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    ds = closed_loop.fit_alias(
        cfg, open_dataset(snakemake.input.modes), open_dataset(snakemake.input.sensitivity)
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="closed_loop",
        config_slice=cfg,
        model=closed_loop.MODEL,
        title=f"fitting + aliasing, {snakemake.wildcards.system}",
    )
