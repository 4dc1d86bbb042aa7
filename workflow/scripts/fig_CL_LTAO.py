"""Rule `fig_CL_LTAO`: LTAO approximations (GLS of the asterism) against the single sensors."""

from lgswfs.datasets import open_dataset, write_dataset
from lgswfs.figures import ltao as ltao_figures
from lgswfs.runtime import logged
from lgswfs.stages import ltao

with logged(snakemake.log[0], "fig_CL_LTAO"):
    cfg = snakemake.params.cfg
    i = snakemake.input
    sums = ltao.systems(
        cfg,
        open_dataset(i.prediction),
        open_dataset(i.sh_calibration),
        open_dataset(i.pw_sensitivity),
        open_dataset(i.sh_asterism),
        open_dataset(i.pw_asterism),
    )
    ds = ltao.curves(cfg, sums, float(open_dataset(i.fit_alias)["fit_alias"]))
    write_dataset(
        ds,
        snakemake.output.data,
        stage="prediction",
        config_slice=cfg,
        model="sensitivity_model_with_gls_slope_covariances",
        title="LTAO approximations",
    )
    ltao_figures.plot_ltao(ds, snakemake.output.figure, tuple(cfg["lgs_return_magnitudes"]))
