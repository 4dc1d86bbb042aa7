"""Rule `asterism`: per-subaperture covariances of each LGS of the asterism and their GLS."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import asterism

with logged(snakemake.log[0], "asterism", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    sensor = "shack_hartmann" if snakemake.wildcards.family == "sh" else "pyramid"
    ds = asterism.dataset(
        sensor,
        cfg,
        cfg["n_lgs"],
        open_dataset(snakemake.input.sensitivity),
        workers=snakemake.threads,
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="asterism",
        config_slice=cfg,
        model=f"gls_of_{'sh_wcog_covariances' if sensor == 'shack_hartmann' else 'pyramid_local_geometric_slopes'}",
        title=f"{cfg['n_lgs']} LGS combined by GLS, {sensor} {cfg['design']}",
    )
