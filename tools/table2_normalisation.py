"""How the SH rows of tab_SignalVariances depend on the spot that normalises them.

The paper normalises the GLS variances of 6 LGS by "the variance of a non-elongated 1″ spot"
without saying which centroider sees that spot. The pipeline uses the same sensor and weighting
rule (noiseless image ⊗ the design's Gaussian). This tool keeps the stored GLS covariances and
recomputes only the round spot's variance with other weightings.

Usage: ``python tools/table2_normalisation.py [--asterism results/asterism/sh_40m_cl.nc]
[--config config/config.yaml] [--fwhm 0.5 1 2]``. Prints the RON and photon ratios per weighting.
"""

from __future__ import annotations

import argparse
import copy
from pathlib import Path

import numpy as np
import yaml

from lgswfs.lgs.guide_star import from_config as lgs_from_config
from lgswfs.pipeline.config import shack_hartmann_slice, validate_config
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.stages import asterism

REPO = Path(__file__).resolve().parents[1]


def mean_variance(cov: np.ndarray) -> float:
    """Mean of the x and y variances over subapertures of (n, 2, 2) covariance blocks."""
    return float(np.mean(np.diagonal(cov, axis1=1, axis2=2)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--asterism", type=Path, default=REPO / "results/asterism/sh_40m_cl.nc")
    ap.add_argument("--config", type=Path, default=REPO / "config/config.yaml")
    ap.add_argument("--fwhm", type=float, nargs="+", default=[0.5, 1.0, 2.0])
    args = ap.parse_args()

    cfg = validate_config(
        yaml.safe_load(args.config.read_text()),
        schema_path=REPO / "workflow/schemas/config.schema.yaml",
    )
    ds = open_dataset(args.asterism)
    base = shack_hartmann_slice(cfg, ds.attrs["design"])
    spot = asterism.round_spot(lgs_from_config(base["lgs"], base["telescope_config"]["diameter_m"]))
    gls_ron = mean_variance(ds["gls_cov_ron"].values)
    gls_ph = mean_variance(ds["gls_cov_photon"].values)
    print(
        f"{ds.attrs['design']}: stored ratios RON {ds.attrs['ratio_ron']:.3f}, "
        f"photon {ds.attrs['ratio_photon']:.3f} (paper Table 2: 0.81, 0.24)"
    )
    weightings = [{"kind": "image_gaussian", "fwhm_arcsec": w} for w in args.fwhm]
    weightings.append({"kind": "image"})
    for w in weightings:
        c = copy.deepcopy(base)
        c["weighting"] = w
        ron, ph = asterism.sh_covariances(c, spot)
        label = f"image ⊗ {w['fwhm_arcsec']:g}″" if "fwhm_arcsec" in w else "image"
        print(
            f"round spot with weighting {label:12s}: RON {gls_ron / mean_variance(ron):.3f}, "
            f"photon {gls_ph / mean_variance(ph):.3f}"
        )


if __name__ == "__main__":
    main()
