"""Rule `pwfs_lgs_convergence`: local vs diffractive reference pyramid model with the LGS."""

from lgswfs.pipeline.datasets import write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages.pwfs_lgs_convergence import convergence_study, extrapolate_convergence

with logged(snakemake.log[0], "pwfs_lgs_convergence", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    ds = convergence_study(
        tuple(cfg["sizes_lambda_over_d"]),
        diameter=cfg["diameter_m"],
        n_subapertures=cfg["n_subapertures"],
        wavelength=cfg["wavelength_sensing_m"],
        n_kl=cfg["n_kl"],
        padding=cfg["padding"],
    )
    ds = extrapolate_convergence(ds, cfg["target_lambda_over_pixel"])
    write_dataset(
        ds,
        snakemake.output[0],
        stage="study",
        config_slice=cfg,
        model="pyramid_local_geometric_vs_diffractive_reference",
        title="fig_pwfs_lgs_model_convergence",
    )
