"""Rule `plot_sh_sensitivity`: s_RON and s_gamma of the SH designs."""

from lgswfs.figures.shack_hartmann import plot_sensitivity
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "plot_sh_sensitivity", threads=snakemake.threads):
    plot_sensitivity(
        [open_dataset(f) for f in snakemake.input],
        list(snakemake.params.labels),
        snakemake.output[0],
    )
