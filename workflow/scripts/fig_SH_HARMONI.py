"""Rule `fig_SH_HARMONI`: 80×80 PWFS, 80×80 SH and HARMONI's 68×68 SH at 40 m."""

from lgswfs.datasets import open_dataset
from lgswfs.figures import sh_studies as sh_figures
from lgswfs.runtime import logged

with logged(snakemake.log[0], "fig_SH_HARMONI", threads=snakemake.threads):
    ds = [open_dataset(snakemake.input[k]) for k in ("pw", "sh", "harmoni")]
    labels = ["PWFS 80×80", "SH 80×80, 0.5″/pix", "SH 68×68, 1.15″/pix (HARMONI)"]
    sh_figures.plot_harmoni(ds, labels, snakemake.output[0])
