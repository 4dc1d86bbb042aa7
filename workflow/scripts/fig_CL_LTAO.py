"""Rule `fig_CL_LTAO`: LTAO approximations against the single sensors."""

from lgswfs.figures import ltao as ltao_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_CL_LTAO", threads=snakemake.threads):
    ltao_figures.plot_ltao(
        open_dataset(snakemake.input[0]), snakemake.output[0], snakemake.params.shade
    )
