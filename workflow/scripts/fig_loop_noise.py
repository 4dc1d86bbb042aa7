"""Rule `fig_loop_noise`: δ of each loop variant and the optical gains, per studied case."""

from lgswfs.figures import loop_noise as figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_loop_noise", threads=snakemake.threads):
    cases = [open_dataset(p) for p in snakemake.input.cases]
    figures.plot_loop_noise(cases, snakemake.output.figure, open_dataset(snakemake.input.table))
