"""Rule `fig_conclusions_study`: the two main conclusions for the baseline and every variant."""

from lgswfs.figures import ltao as ltao_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import conclusions

with logged(snakemake.log[0], "fig_conclusions_study", threads=snakemake.threads):
    ltao_figures.plot_conclusions_study(
        open_dataset(snakemake.input[0]),
        conclusions.profile_curves(snakemake.params.profiles),
        snakemake.output[0],
    )
