"""Where the pipeline writes the datasets the tools read (the baseline's; the rules in
workflow/rules/ are the reference)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def closed_loop_inputs(cfg: Mapping[str, Any], system: str, case: str) -> dict[str, str]:
    """Datasets a closed-loop case of a system reads, relative to the working directory:
    ``modes`` and the SH ``spots`` + ``calibration`` + ``sensitivity``, or the pyramid
    ``sensitivity`` (as rule ``closed_loop_run``)."""
    names = cfg["closed_loop"]["systems"][system]
    sh, pw = names["shack_hartmann"], names["pyramid"]
    paths = {"modes": f"results/modes/{cfg['pyramid'][pw]['telescope']}.nc"}
    if case == "sh_lgs":
        paths["spots"] = f"results/spots/sh_{sh}_lgs.nc"
        paths["calibration"] = f"results/calibration/sh_{sh}_lgs.nc"
        paths["sensitivity"] = f"results/sensitivity/sh_{sh}_lgs.nc"
    else:
        paths["sensitivity"] = f"results/sensitivity/pwfs_{pw}_{case.rsplit('_', 1)[1]}.nc"
    return paths
