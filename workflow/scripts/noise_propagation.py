"""Rule `noise_propagation`: the noise propagation factor δ measured in the E2E loops."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import closed_loop

with logged(snakemake.log[0], "noise_propagation", threads=snakemake.threads):
    systems, cases = list(snakemake.params.systems), list(snakemake.params.cases)
    keys = [(s, c) for s in systems for c in cases]
    summaries = {k: open_dataset(p) for k, p in zip(keys, snakemake.input, strict=True)}
    table = closed_loop.noise_propagation_table(summaries)
    write_dataset(
        table,
        snakemake.output[0],
        stage="closed_loop",
        config_slice={"systems": systems, "cases": cases},
        model=closed_loop.MODEL,
        title="noise propagation factor measured in the E2E loops",
    )
