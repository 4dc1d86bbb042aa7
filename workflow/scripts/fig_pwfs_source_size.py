"""Rule `fig_pwfs_source_size`: draw the pyramid source-size study."""

import matplotlib

matplotlib.use("Agg")

from lgswfs.datasets import open_dataset  # noqa: E402
from lgswfs.figures_pyramid import plot_pwfs_source_size  # noqa: E402
from lgswfs.runtime import logged  # noqa: E402

with logged(snakemake.log[0], "fig_pwfs_source_size", threads=snakemake.threads):
    plot_pwfs_source_size(open_dataset(snakemake.input[0]), snakemake.output[0])
