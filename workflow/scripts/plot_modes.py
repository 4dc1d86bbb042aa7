"""Rule `plot_modes`: figure of a modal basis."""

import numpy as np

from lgswfs.figures import modes as modes_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages.common import modal_basis

with logged(snakemake.log[0], "plot_modes", threads=snakemake.threads):
    ds = open_dataset(snakemake.input[0])
    picks = modes_figures.mode_picks(ds.sizes["mode"])
    modes_figures.plot_modes(
        ds,
        modal_basis(ds).maps(np.array(picks)),
        snakemake.output[0],
        telescope=snakemake.wildcards.telescope,
    )
