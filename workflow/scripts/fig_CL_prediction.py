"""Rule `fig_CL_prediction`: model SR curves and limiting magnitudes of a system (fig_CL_40m)."""

from lgswfs.figures import predictions as prediction_figures
from lgswfs.figures.pyramid import pwfs_lgs_model_note
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.pipeline.runtime import logged

with logged(snakemake.log[0], "fig_CL_prediction", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    ds = open_dataset(snakemake.input.prediction)
    prediction_figures.plot_prediction(
        ds,
        snakemake.output[0],
        f"{cfg['system']}: {cfg['diameter_m']:g} m, model (δ = {ds.attrs['delta']:.3f}, fit + alias from {cfg['fit_alias_from']})",
        tuple(cfg["lgs_return_magnitudes"]),
        note="PWFS LGS: " + pwfs_lgs_model_note(open_dataset(snakemake.input.pwfs_lgs)),
    )
