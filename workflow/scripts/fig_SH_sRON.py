"""Rule `fig_SH_sRON`: SH and PWFS sensitivities per telescope."""

from lgswfs.figures import sh_studies as sh_figures
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_SH_sRON", threads=snakemake.threads):
    sh = [open_dataset(f) for f in snakemake.input.sh]
    pw = [open_dataset(f) for f in snakemake.input.pw]
    sh_figures.plot_sron(sh, pw, list(snakemake.params.labels), snakemake.output[0])
