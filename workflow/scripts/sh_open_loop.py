"""Rule `sh_open_loop`: open-loop residual phase variance from noise vs the model (fig_SH_OL_16m)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import sh_studies

with logged(snakemake.log[0], "sh_open_loop", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    ds = sh_studies.open_loop(
        open_dataset(snakemake.input.spots),
        open_dataset(snakemake.input.calibration),
        cfg["photometry"],
        cfg["magnitudes"],
        cfg["ron_electrons"],
        cfg["n_realisations"],
        cfg["seed"],
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="study",
        config_slice=cfg,
        model="monte_carlo_vs_sensitivity_model",
        title="fig_SH_OL_16m",
    )
