"""Rule `lgs_centroiding`: per-subaperture centroid variances, Monte Carlo vs model (App. A)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import sh_studies

with logged(snakemake.log[0], "lgs_centroiding", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    ds = sh_studies.lgs_centroiding(
        open_dataset(snakemake.input.spots),
        open_dataset(snakemake.input.calibration),
        cfg["photons_per_subaperture"],
        cfg["ron_electrons"],
        cfg["n_draws"],
        cfg["seed"],
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="study",
        config_slice=cfg,
        model="monte_carlo_vs_matrix_model",
        title="fig_LGS_Centroiding",
    )
