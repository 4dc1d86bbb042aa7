"""Rule `fig_GLS`: GLS variance maps of both sensors and tab_SignalVariances."""

from lgswfs.datasets import open_dataset, write_dataset
from lgswfs.figures import ltao as ltao_figures
from lgswfs.runtime import logged
from lgswfs.stages import asterism

with logged(snakemake.log[0], "fig_GLS"):
    sh, pw = open_dataset(snakemake.input.sh), open_dataset(snakemake.input.pw)
    ltao_figures.plot_gls_maps(sh, snakemake.output.sh)
    ltao_figures.plot_gls_maps(pw, snakemake.output.pw)
    table = asterism.signal_variances_table([sh, pw])
    table.to_dataframe().to_csv(snakemake.output.table)
    write_dataset(
        table,
        snakemake.output.nc,
        stage="asterism",
        config_slice={"designs": [sh.attrs["design"], pw.attrs["design"]]},
        model="gls_normalised_average_variances",
        title="tab_SignalVariances",
    )
