"""Rule `noise_sums`: V_RON, V_γ and the photon fraction of one sensor's estimator in a case."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import predictions

with logged(snakemake.log[0], "noise_sums", threads=snakemake.threads):
    w = snakemake.wildcards
    sensor = {k: open_dataset(v) for k, v in snakemake.input.items()}
    ds = predictions.sensor_noise_sums(w.case, sensor)
    write_dataset(
        ds,
        snakemake.output[0],
        stage="noise_sums",
        config_slice=snakemake.params.cfg,
        model="sensitivity_model_noise_sums",
        title=f"noise sums, {w.case} {w.design}",
    )
