"""Rules `fig_*` of the SH studies: the figure named after the paper's label."""

from lgswfs.figures import sh_studies as sh_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

PLOTS = {
    "fig_LGS_Centroiding": sh_figures.plot_lgs_centroiding,
    "fig_SH_OL_16m": sh_figures.plot_open_loop,
}

with logged(snakemake.log[0], snakemake.rule, threads=snakemake.threads):
    PLOTS[snakemake.rule](open_dataset(snakemake.input[0]), snakemake.output[0])
