"""Rule `ltao_pyramid`: the LTAO pyramid's systems (score and slopes routes, the Ingot)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import ltao

with logged(snakemake.log[0], "ltao_pyramid", threads=snakemake.threads):
    i = snakemake.input
    ds = ltao.pyramid_systems(
        open_dataset(i.sums), open_dataset(i.sensitivity), open_dataset(i.asterism)
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="prediction",
        config_slice=snakemake.params.cfg,
        model="single_sensor_estimators_on_n_lgs",
        title="LTAO approximations, the pyramid's systems",
    )
