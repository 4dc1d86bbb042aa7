"""Rule `claims`: every headline number of the paper next to what the pipeline computed."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import claims

with logged(snakemake.log[0], "claims", threads=snakemake.threads) as log:
    cfg = snakemake.params.cfg
    datasets = {k.replace("__", "/"): open_dataset(p) for k, p in snakemake.input.items()}
    ds = claims.table(cfg, datasets)
    for cid, verdict, value, note in zip(
        ds["claim"].values,
        ds["verdict"].values,
        ds["computed"].values,
        ds["note"].values,
        strict=True,
    ):
        log.info("%-40s %-13s %10.4g  %s", cid, verdict, value, note)
    log.info(
        "%d claims: %d agree, %d differ, %d reported, %d not computed",
        ds.attrs["n_claims"],
        ds.attrs["n_agree"],
        ds.attrs["n_differ"],
        ds.attrs["n_reported"],
        ds.attrs["n_not_computed"],
    )
    claims.as_dataframe(ds).to_csv(snakemake.output.csv)  # one row per claim, its id first
    write_dataset(
        ds,
        snakemake.output.nc,
        stage="claims",
        config_slice=cfg,
        model="paper_claims_against_pipeline",
        title="the paper's headline claims against the pipeline",
    )
