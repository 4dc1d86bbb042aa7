"""Rule `sensitivity_ratios`: mean PWFS / SH sensitivity ratios per telescope (fig_SH_sRON)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages.sh_studies import sensitivity_ratios

with logged(snakemake.log[0], "sensitivity_ratios", threads=snakemake.threads):
    sh = [open_dataset(f) for f in snakemake.input.sh]
    pw = [open_dataset(f) for f in snakemake.input.pw]
    labels = list(snakemake.params.labels)
    ratios = sensitivity_ratios(sh, pw, labels)
    write_dataset(
        ratios,
        snakemake.output[0],
        stage="sensitivity",
        config_slice={"designs": labels},
        model=ratios.attrs["pwfs_model"],
        title="PWFS / SH sensitivity ratios",
    )
