"""Rule `ltao`: LTAO approximations (the asterism's LGS combined with the single sensors'
estimators, and the paper's routes) against the single sensors."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import ltao

with logged(snakemake.log[0], "ltao", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    i = snakemake.input
    prediction = open_dataset(i.prediction)
    sums = ltao.systems(
        prediction,
        open_dataset(i.sh_calibration),
        open_dataset(i.sh_asterism),
        open_dataset(i.pyramid),
    )
    ds = ltao.curves(cfg, sums, float(open_dataset(i.fit_alias)["fit_alias"]), prediction)
    write_dataset(
        ds,
        snakemake.output[0],
        stage="prediction",
        config_slice=cfg,
        model="single_sensor_estimators_on_n_lgs",
        title="LTAO approximations",
    )
