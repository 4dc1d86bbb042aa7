"""Rule `prediction`: model SR curves and limiting magnitudes of a system (fig_CL_40m)."""

from lgswfs.datasets import open_dataset, write_dataset
from lgswfs.figures import predictions as prediction_figures
from lgswfs.figures.pyramid import pwfs_lgs_model_note
from lgswfs.runtime import logged
from lgswfs.stages import predictions

with logged(snakemake.log[0], "prediction"):
    cfg = snakemake.params.cfg
    i = snakemake.input
    sensors = {
        "sh_lgs": {
            "calibration": open_dataset(i.sh_calibration),
            "sensitivity": open_dataset(i.sh_sensitivity),
        },
        "pwfs_lgs": {"sensitivity": open_dataset(i.pwfs_lgs)},
        "pwfs_ngs": {"sensitivity": open_dataset(i.pwfs_ngs)},
    }
    ds = predictions.curves(cfg, sensors, open_dataset(i.fit_alias))
    write_dataset(
        ds,
        snakemake.output.data,
        stage="prediction",
        config_slice=cfg,
        model="sensitivity_model_strehl",
        title=f"model SR curves, {cfg['system']}",
    )

    prediction_figures.plot_prediction(
        ds,
        snakemake.output.figure,
        f"{cfg['system']}: {cfg['diameter_m']:g} m, model (δ = {ds.attrs['delta']:.3f}, fit + alias from {cfg['fit_alias_from']})",
        tuple(cfg["lgs_return_magnitudes"]),
        note="PWFS LGS: " + pwfs_lgs_model_note(sensors["pwfs_lgs"]["sensitivity"]),
    )
