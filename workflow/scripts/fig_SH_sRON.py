"""Rule `fig_SH_sRON`: SH and PWFS sensitivities per telescope."""

from lgswfs import figures
from lgswfs.datasets import open_dataset
from lgswfs.runtime import logged

with logged(snakemake.log[0], "fig_SH_sRON", threads=snakemake.threads):
    sh = [open_dataset(f) for f in snakemake.input.sh]
    pw = [open_dataset(f) for f in snakemake.input.pw]
    figures.plot_sron(sh, pw, list(snakemake.params.labels), snakemake.output[0])
