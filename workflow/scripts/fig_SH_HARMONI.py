"""Rule `fig_SH_HARMONI`: HARMONI's SH against its like-for-like 80×80 SH (and the pyramid, and
HARMONI's cropping field) at 40 m."""

from lgswfs.figures import sh_studies as sh_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_SH_HARMONI", threads=snakemake.threads):
    i = snakemake.input
    datasets = {role: open_dataset(i[role]) for role in i.keys()}
    sh_figures.plot_harmoni(datasets, snakemake.output[0])
