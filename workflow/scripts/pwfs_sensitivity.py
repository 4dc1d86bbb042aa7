"""Rule `pwfs_sensitivity`: interaction matrix and sensitivities of a pyramid design."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import pyramid

with logged(snakemake.log[0], "pwfs_sensitivity", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    source = snakemake.wildcards.source
    correction = snakemake.input.get("correction")
    twin = snakemake.input.get("twin")
    ds = pyramid.sensitivity(
        cfg,
        open_dataset(snakemake.input.modes),
        source,
        correction_ds=open_dataset(correction) if correction else None,
        workers=snakemake.threads,
        twin_ds=open_dataset(twin) if twin else None,
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="sensitivity",
        config_slice={**cfg, "source": source},
        model=pyramid.model_name(cfg, source),
        title=f"Pyramid {cfg['design']} sensitivities ({source})",
    )
