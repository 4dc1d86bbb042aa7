"""Rule `plot_sh_spots`: elongation map, cropped flux and reference images of a design."""

from lgswfs.figures.shack_hartmann import plot_spots
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "plot_sh_spots", threads=snakemake.threads):
    plot_spots(open_dataset(snakemake.input[0]), snakemake.output[0])
