"""Rule `pwfs_sensitivity`: interaction matrix and sensitivities of a pyramid design."""

from lgswfs.datasets import open_dataset, write_dataset
from lgswfs.runtime import logged
from lgswfs.stages import pyramid

with logged(snakemake.log[0], "pwfs_sensitivity"):
    cfg = snakemake.params.cfg
    source = snakemake.wildcards.source
    ds = pyramid.sensitivity(cfg, open_dataset(snakemake.input.modes), source)
    write_dataset(
        ds,
        snakemake.output[0],
        stage="sensitivity",
        config_slice={**cfg, "source": source},
        model=pyramid.MODELS[source],
        title=f"Pyramid {cfg['design']} sensitivities ({source})",
    )
