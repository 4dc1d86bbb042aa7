"""Rule `plot_modes`: figure of a modal basis."""

import numpy as np

from lgswfs.datasets import open_dataset
from lgswfs.figures import modes as modes_figures
from lgswfs.runtime import logged
from lgswfs.stages import modes

with logged(snakemake.log[0], "plot_modes", threads=snakemake.threads):
    ds = open_dataset(snakemake.input[0])
    picks = modes_figures.mode_picks(ds.sizes["mode"])
    modes_figures.plot_modes(
        ds,
        modes.mode_maps(ds, np.array(picks)),
        snakemake.output[0],
        telescope=snakemake.wildcards.telescope,
    )
