"""Rule `loop_noise_table`: the loop-noise study's cases in one table (δ per mechanism)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import loop_noise

with logged(snakemake.log[0], "loop_noise_table", threads=snakemake.threads):
    cases = [open_dataset(p) for p in snakemake.input.cases]
    ds = loop_noise.table(cases, [open_dataset(p) for p in snakemake.input.models])
    write_dataset(
        ds,
        snakemake.output[0],
        stage="loop_noise",
        config_slice={"cases": [f"{c.attrs['system']}/{c.attrs['case']}" for c in cases]},
        model=loop_noise.MODEL,
        title="loop noise: delta per mechanism",
    )
