"""Rule `conclusions`: the two main conclusions for the baseline and every variant."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import conclusions

with logged(snakemake.log[0], "conclusions", threads=snakemake.threads):
    i = snakemake.input
    overrides = snakemake.params.overrides
    runs = {
        v: conclusions.variant(
            v, overrides[v], open_dataset(i[f"ltao__{v}"]), open_dataset(i[f"table__{v}"])
        )
        for v in snakemake.params.variants
    }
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
        snakemake.output[0],
        stage="prediction",
        config_slice={"baseline": base, "variants": snakemake.params.variants},
        model="single_sensor_estimators_on_n_lgs",
        title="the two main conclusions against the sodium profile and the SH weighting width",
    )
