"""Rule `plot_modes`: figure of a modal basis."""

from lgswfs.datasets import open_dataset
from lgswfs.runtime import logged
from lgswfs.stages import modes

with logged(snakemake.log[0], "plot_modes", threads=snakemake.threads):
    modes.plot(
        open_dataset(snakemake.input[0]),
        snakemake.output[0],
        telescope=snakemake.wildcards.telescope,
    )
