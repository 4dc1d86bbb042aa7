"""Rule `fig_GLS`: GLS variance maps of both sensors and tab_SignalVariances as a table."""

from lgswfs.figures import ltao as ltao_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_GLS", threads=snakemake.threads):
    ltao_figures.plot_gls_maps(open_dataset(snakemake.input.sh), snakemake.output.sh)
    ltao_figures.plot_gls_maps(open_dataset(snakemake.input.pw), snakemake.output.pw)
    open_dataset(snakemake.input.table).to_dataframe().to_csv(snakemake.output.table)
