"""Rule `signal_variances`: tab_SignalVariances, the GLS variances of both sensors normalised."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import asterism

with logged(snakemake.log[0], "signal_variances", threads=snakemake.threads):
    sh, pw = open_dataset(snakemake.input.sh), open_dataset(snakemake.input.pw)
    table = asterism.signal_variances_table([sh, pw])
    write_dataset(
        table,
        snakemake.output[0],
        stage="asterism",
        config_slice={"designs": [sh.attrs["design"], pw.attrs["design"]]},
        model="gls_normalised_average_variances",
        title="tab_SignalVariances",
    )
