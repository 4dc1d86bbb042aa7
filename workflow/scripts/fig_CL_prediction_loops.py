"""Rule `fig_CL_prediction_loops`: the loops on a prediction's telescope against its noise
models (fig_CL_40m_loops)."""

from lgswfs.figures import predictions as prediction_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_CL_prediction_loops", threads=snakemake.threads):
    prediction_figures.plot_prediction_loops(
        [open_dataset(p) for p in snakemake.input.summaries],
        open_dataset(snakemake.input.prediction),
        snakemake.output[0],
    )
