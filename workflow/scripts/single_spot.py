"""Rule `single_spot`: one of the App. A single-spot CoG studies (MC vs model vs theory)."""

from lgswfs.pipeline.datasets import write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import appendix_a

with logged(snakemake.log[0], "single_spot", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    name = snakemake.wildcards.single_spot
    common = {"n_photons": cfg["n_photons"], "n_draws": cfg["n_draws"], "seed": cfg["seed"]}
    if name == "fig_SH_DL_test":
        ds = appendix_a.dl_fov_study(cfg["fov_lambda_over_d"], **common)
    elif name == "fig_SH_gauss_test":
        ds = appendix_a.gaussian_fwhm_study(
            cfg["fwhm_arcsec"], cfg["gaussian_fov_arcsec"], cfg["pixel_scale_arcsec"], **common
        )
    else:
        ds = appendix_a.dl_convolved_gaussian_study(
            cfg["fwhm_arcsec"],
            cfg["convolved_fov_lambda_over_d"],
            cfg["pixel_scale_arcsec"],
            **common,
        )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="study",
        config_slice=cfg,
        model="monte_carlo_vs_matrix_model_vs_thomas2006",
        title=name,
    )
