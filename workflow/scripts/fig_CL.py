"""Rule `fig_CL`: Strehl against magnitude, model curves and E2E markers; the noise validation."""

from lgswfs.figures import closed_loop as cl_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_CL", threads=snakemake.threads):
    systems, cases = list(snakemake.params.systems), list(snakemake.params.cases)
    keys = [(s, c) for s in systems for c in cases]
    summaries = {k: open_dataset(p) for k, p in zip(keys, snakemake.input, strict=True)}
    cl_figures.plot_closed_loop(summaries, systems, snakemake.output.figure)
    cl_figures.plot_noise_validation(summaries, systems, snakemake.output.validation)
