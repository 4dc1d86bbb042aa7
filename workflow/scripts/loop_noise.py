"""Rule `loop_noise`: the loop-noise study of one case of a closed-loop system (issue 21)."""

from lgswfs.pipeline.datasets import open_dataset, write_dataset
from lgswfs.pipeline.runtime import logged
from lgswfs.stages import loop_noise

with logged(snakemake.log[0], "loop_noise", threads=snakemake.threads):
    cfg = snakemake.params.cfg
    case = snakemake.wildcards.case
    inputs = {k: open_dataset(v) for k, v in snakemake.input.items() if k != "modes"}
    ds = loop_noise.compute(
        case,
        cfg,
        cfg["study"],
        open_dataset(snakemake.input.modes),
        inputs,
        threads=snakemake.threads,
    )
    write_dataset(
        ds,
        snakemake.output[0],
        stage="loop_noise",
        config_slice={**cfg, "case": case},
        model=loop_noise.MODEL,
        title=f"loop noise {snakemake.wildcards.system} {case}",
    )
