"""Rule `pwfs_source_size`: exact diffractive vs fast pyramid models with the LGS (8 m design)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import pwfs_source_size

with logged(snakemake.log[0], "pwfs_source_size", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    transfer = None
    if snakemake.params.transfer is not None:
        transfer = (snakemake.params.transfer, open_dataset(snakemake.input.transfer_modes))
    stored = snakemake.input.get("lgs_sensitivity")
    ds = pwfs_source_size.compute(
        cfg,
        open_dataset(snakemake.input.modes),
        workers=snakemake.threads,
        transfer=transfer,
        lgs_sensitivity=open_dataset(stored) if stored else None,
        ngs_sensitivity=open_dataset(snakemake.input.ngs_sensitivity),
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="study",
        config_slice={"study": cfg, "transfer": snakemake.params.transfer},
        model=pwfs_source_size.MODEL,
        title="fig_pwfs_source_size",
    )
