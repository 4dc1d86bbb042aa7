"""Rule `sh_sensitivity`: s_RON, s_gamma per mode and centroid covariances per subaperture."""

from lgswfs.pipeline.datasets import dataset_config, open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import shack_hartmann as sh

with logged(snakemake.log[0], "sh_sensitivity", threads=snakemake.threads):
    calib = open_dataset(snakemake.input.calibration)
    ds = sh.sensitivity(open_dataset(snakemake.input.spots), calib)
    write_dataset(
        ds,
        snakemake.output[0],
        stage="sensitivity",
        config_slice=dataset_config(calib),
        model=calib.attrs["lgswfs_model"],
        title=f"Shack-Hartmann {calib.attrs['design']} sensitivities",
    )
