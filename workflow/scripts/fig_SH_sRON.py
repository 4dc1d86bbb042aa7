"""Rule `fig_SH_sRON`: SH and PWFS sensitivities per telescope, and their mean ratios."""

from lgswfs.datasets import open_dataset, write_dataset
from lgswfs.figures import sh_studies as sh_figures
from lgswfs.runtime import logged
from lgswfs.stages.sh_studies import sensitivity_ratios

with logged(snakemake.log[0], "fig_SH_sRON"):
    sh = [open_dataset(f) for f in snakemake.input.sh]
    pw = [open_dataset(f) for f in snakemake.input.pw]
    labels = list(snakemake.params.labels)
    sh_figures.plot_sron(sh, pw, labels, snakemake.output.figure)
    ratios = sensitivity_ratios(sh, pw, labels)
    write_dataset(
        ratios,
        snakemake.output.ratios,
        stage="sensitivity",
        config_slice={"designs": labels},
        model=ratios.attrs["pwfs_model"],
        title="PWFS / SH sensitivity ratios",
    )
