"""Rule `plot_single_spot`: figure of an App. A single-spot study."""

from lgswfs.figures.appendix_a import plot_single_spot
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

TITLES = {
    "fig_SH_DL_test": "CoG, diffraction-limited spot: photon noise vs field of view",
    "fig_SH_gauss_test": "CoG, Gaussian spot: photon noise vs FWHM",
    "fig_SH_DL_conv_gauss_test": "CoG, diffraction-limited spot ⊗ Gaussian: photon noise vs FWHM",
}

with logged(snakemake.log[0], "plot_single_spot", threads=snakemake.threads):
    name = snakemake.wildcards.single_spot
    plot_single_spot(open_dataset(snakemake.input[0]), snakemake.output[0], TITLES[name])
