"""Rule `fig_pwfs_source_size`: draw the pyramid source-size study."""

from lgswfs.figures.pyramid import plot_pwfs_source_size
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_pwfs_source_size", threads=snakemake.threads):
    plot_pwfs_source_size(open_dataset(snakemake.input[0]), snakemake.output[0])
