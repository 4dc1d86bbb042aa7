"""Rule `fig_CL_LTAO`: LTAO approximations (GLS of the asterism) against the single sensors."""

from lgswfs import figures
from lgswfs.datasets import open_dataset
from lgswfs.runtime import logged

with logged(snakemake.log[0], "fig_CL_LTAO", threads=snakemake.threads):
    figures.plot_ltao(open_dataset(snakemake.input[0]), snakemake.output[0], snakemake.params.shade)
