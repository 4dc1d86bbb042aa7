"""Rule `fig_estimators`: the estimators of a system (fig_estimators_40m)."""

from lgswfs.figures.estimators import plot_estimators
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_estimators", threads=snakemake.threads):
    ds = open_dataset(snakemake.input.estimators)
    loop = open_dataset(snakemake.input.loop) if "loop" in snakemake.input.keys() else None
    plot_estimators(
        ds,
        snakemake.output[0],
        f"{ds.attrs['system']}: {ds.attrs['diameter_m']:g} m, each sensor with the LGS at its best "
        f"linear estimator; matched filter and weighted pyramid designed at magnitude "
        f"{ds.attrs['design_magnitude']:g}, RON {ds.attrs['ron_electrons']:g} e⁻ "
        f"(δ = {ds.attrs['delta']:.3f})",
        snakemake.params.shade,
        loop=loop,
    )
