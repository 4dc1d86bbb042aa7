"""Rules `fig_*` of the SH studies: the figure named after the paper's label."""

from lgswfs import figures
from lgswfs.datasets import open_dataset
from lgswfs.runtime import logged

PLOTS = {
    "fig_LGS_Centroiding": figures.plot_lgs_centroiding,
    "fig_SH_OL_16m": figures.plot_open_loop,
}

with logged(snakemake.log[0], snakemake.rule, threads=snakemake.threads):
    PLOTS[snakemake.rule](open_dataset(snakemake.input[0]), snakemake.output[0])
