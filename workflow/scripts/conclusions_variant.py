"""Rule `conclusions_variant`: the LTAO systems' limiting magnitudes with one input changed."""

from lgswfs.datasets import open_dataset, write_dataset
from lgswfs.runtime import logged
from lgswfs.stages import conclusions

with logged(snakemake.log[0], "conclusions_variant"):
    cfg = snakemake.params.cfg
    i = snakemake.input
    pyramid = (
        (open_dataset(i.pw_sensitivity), open_dataset(i.pw_asterism))
        if "pw_sensitivity" in i.keys()
        else None
    )
    correction = open_dataset(i.correction) if "correction" in i.keys() else None
    ds = conclusions.run(
        cfg, open_dataset(i.modes), open_dataset(i.fit_alias), pyramid, correction_ds=correction
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="prediction",
        config_slice=cfg,
        model="sensitivity_model_with_gls_slope_covariances",
        title=f"conclusions study, variant {cfg['variant']}",
    )
