"""Rule `fig_pwfs_lgs_model_convergence`: the local model's convergence to the diffractive one."""

from lgswfs.figures.pyramid import plot_pwfs_convergence
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_pwfs_lgs_model_convergence", threads=snakemake.threads):
    direct = snakemake.input.get("direct")
    plot_pwfs_convergence(
        open_dataset(snakemake.input.study),
        snakemake.output[0],
        open_dataset(direct) if direct else None,
    )
