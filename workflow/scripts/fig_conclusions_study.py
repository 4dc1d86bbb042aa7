"""Rule `fig_conclusions_study`: the two main conclusions for the baseline and every variant."""

from lgswfs.datasets import open_dataset, write_dataset
from lgswfs.figures import ltao as ltao_figures
from lgswfs.runtime import logged
from lgswfs.stages import conclusions

with logged(snakemake.log[0], "fig_conclusions_study"):
    i = snakemake.input
    runs = {v: open_dataset(p) for v, p in zip(snakemake.params.variants, i.variants, strict=True)}
    base = snakemake.params.baseline
    w = base["weighting"] or {}
    label = (
        f"sodium profile {base['sodium_profile']['kind']} (lgs.sodium_profile); "
        f"SH weighting {w.get('kind')} {w.get('fwhm_arcsec', '')}″"
    )
    ds = conclusions.study(
        open_dataset(i.prediction),
        open_dataset(i.ltao),
        open_dataset(i.table),
        runs,
        label,
        w.get("fwhm_arcsec"),
    )
    write_dataset(
        ds,
        snakemake.output.data,
        stage="prediction",
        config_slice={"baseline": base, "variants": snakemake.params.variants},
        model="sensitivity_model_with_gls_slope_covariances",
        title="the two main conclusions against the sodium profile and the SH weighting width",
    )
    profiles = {"baseline": base["sodium_profile"], **snakemake.params.profiles}
    ltao_figures.plot_conclusions_study(
        ds, conclusions.profile_curves(profiles), snakemake.output.figure
    )
