"""How much the pyramid-LGS model moves the 40 m conclusions: the pipeline's predictions and LTAO
recomputed with the local model uncorrected, against the corrected one the pipeline uses.

Usage (from the repository root, after ``snakemake --cores 2``)::

    python tools/pwfs_lgs_model_effect.py [--config config/config.yaml] [--results results]

Reads the datasets of the ``prediction`` (the LTAO's prediction system) and ``fig_CL_LTAO`` rules;
the uncorrected pyramid is the same dataset with its interaction matrix divided by its
``correction_factor`` (the local model's own matrix, :func:`lgswfs.stages.closed_loop.loop_matrix`).
Prints the limiting magnitudes of the single sensors and of the LTAO systems for both, and their
differences.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import yaml

from lgswfs.pipeline.config import ltao_slice, prediction_slice, validate_config
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.stages import ltao, predictions
from lgswfs.stages.closed_loop import loop_matrix


def limits(cfg: dict, res: Path, pw_lgs) -> dict[str, float]:
    """Limiting magnitudes of the single sensors and the LTAO systems with ``pw_lgs``."""
    lt = cfg["ltao"]
    name = lt["prediction"]
    system = cfg["predictions"]["systems"][name]
    sh, pw = system["shack_hartmann"], system["pyramid"]
    pcfg = prediction_slice(cfg, name)
    fa = open_dataset(res / f"closed_loop/{system['fit_alias_from']}/fit_alias.nc")
    sums = {
        "sh_lgs": open_dataset(res / f"predictions/noise_sums/sh_lgs_{sh}.nc"),
        "pwfs_lgs": predictions.sensor_noise_sums("pwfs_lgs", {"sensitivity": pw_lgs}),
        "pwfs_ngs": open_dataset(res / f"predictions/noise_sums/pwfs_ngs_{pw}.nc"),
    }
    pred = predictions.curves(pcfg, sums, fa)
    out = {
        f"single {c}": float(pred["limiting_magnitude"].sel(case=c)[0]) for c in pred["case"].values
    }
    lcfg = ltao_slice(cfg)
    sums = ltao.systems(
        pred,
        open_dataset(res / f"calibration/sh_{lt['shack_hartmann']}_lgs.nc"),
        open_dataset(res / f"asterism/sh_{lt['shack_hartmann']}.nc"),
        ltao.pyramid_systems(
            sums["pwfs_lgs"], pw_lgs, open_dataset(res / f"asterism/pwfs_{lt['pyramid']}.nc")
        ),
    )
    lt_ds = ltao.curves(lcfg, sums, float(fa["fit_alias"]))
    for c in lt_ds["sensor_system"].values:
        out[f"ltao {c}"] = float(lt_ds["limiting_magnitude"].sel(sensor_system=c)[0])
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", type=Path, default=Path("config/config.yaml"))
    parser.add_argument("--results", type=Path, default=Path("results"))
    args = parser.parse_args()
    cfg = validate_config(yaml.safe_load(args.config.read_text()))
    pw = cfg["predictions"]["systems"][cfg["ltao"]["prediction"]]["pyramid"]
    corrected = open_dataset(args.results / f"sensitivity/pwfs_{pw}_lgs.nc")
    if "correction_factor" not in corrected:
        raise SystemExit(f"pwfs_{pw}_lgs.nc is not a corrected local model: nothing to compare")
    local = corrected.copy()
    c = corrected["correction_factor"].values
    local["interaction_matrix"] = (corrected["interaction_matrix"].dims, loop_matrix(corrected))
    for v in ("s_ron", "s_gamma"):
        local[v] = corrected[v] / c
    a, b = limits(cfg, args.results, corrected), limits(cfg, args.results, local)
    print(f"{'limiting magnitude':<34}{'corrected':>10}{'local':>10}{'change':>9}")
    for k in a:
        if np.isfinite(a[k]) or np.isfinite(b[k]):
            print(f"{k:<34}{a[k]:>10.2f}{b[k]:>10.2f}{a[k] - b[k]:>+9.2f}")


if __name__ == "__main__":
    main()
