"""Rule `estimators`: each sensor at its best linear estimator and at its Cramér-Rao bound."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import estimators

with logged(snakemake.log[0], "estimators", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    i = snakemake.input
    sh = {
        role: {
            kind: open_dataset(i[f"{role}_{kind}"])
            for kind in ("spots", "calibration", "sensitivity", "noise_sums")
        }
        for role in ("shack_hartmann", "matched_filter")
    }
    ds = estimators.curves(
        cfg,
        sh["shack_hartmann"],
        sh["matched_filter"],
        open_dataset(i.pwfs),
        open_dataset(i.fit_alias),
        {
            k.removeprefix("noise_model_"): open_dataset(v)
            for k, v in i.items()
            if k.startswith("noise_model_")
        },
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="estimators",
        config_slice=cfg,
        model="sensitivity_model_strehl; cramer_rao_bound",
        title=f"best linear estimators and Cramér-Rao bounds, {cfg['system']}",
    )
