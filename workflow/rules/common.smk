# Helpers shared by all rules: config validation at start-up, config slices, resources.

import re

from snakemake.exceptions import WorkflowError

from lgswfs.config import ConfigError, telescope_slice, validate_config

try:
    _validated = validate_config(
        config, schema_path=f"{workflow.basedir}/workflow/schemas/config.schema.yaml"
    )
except ConfigError as err:
    raise WorkflowError(f"invalid configuration: {err}") from None
config.clear()
config.update(_validated)

TELESCOPES = list(config["telescopes"])


def _alternatives(names):
    return "|".join(re.escape(n) for n in names)


wildcard_constraints:
    telescope=_alternatives(TELESCOPES),


def modes_mem_mb(wildcards):
    """Memory of the modes stage: a few dense actuators² matrices plus one FFT batch."""
    tel = config["telescopes"][wildcards.telescope]
    n_act = (tel["n_subapertures"] + 1) ** 2
    n_pix = tel["n_subapertures"] * tel["pixels_per_subaperture"]
    fft_batch = 32 * (2 * n_pix) ** 2 * 8 * 3
    return int(1000 + (10 * n_act**2 * 8 + fft_batch) / 1e6)


def modes_runtime_min(wildcards):
    """Wall-clock budget of the modes stage, minutes (about 2 min at 40 m, 4 px/subaperture)."""
    tel = config["telescopes"][wildcards.telescope]
    n_act = (tel["n_subapertures"] + 1) ** 2
    return int(10 + 60 * (n_act / 6561) ** 1.5 * (tel["pixels_per_subaperture"] / 4) ** 2)


def all_outputs():
    """Every final output of the pipeline for the configured cases."""
    return expand("results/figures/modes_{telescope}.png", telescope=TELESCOPES)
