"""The three single-spot validations of the paper's Appendix A, at full size.

Usage (from the repository root, with the lgswfs environment)::

    python tools/appendix_a_figures.py [OUTDIR] [--draws 100000] [--seed 20240601] [--netcdf]

Computes :func:`lgswfs.stages.appendix_a.dl_fov_study` (``fig_SH_DL_test``),
:func:`~lgswfs.stages.appendix_a.gaussian_fwhm_study` (``fig_SH_gauss_test``) and
:func:`~lgswfs.stages.appendix_a.dl_convolved_gaussian_study` (``fig_SH_DL_conv_gauss_test``)
with 100 photons per subaperture, writes ``OUTDIR/<figure label>.png`` (default
``/tmp/appendix_a/``; with ``--netcdf`` also the datasets), and prints per study the timing, the
Monte Carlo / model ratio range, the largest |MC − model| / standard error, and theory / model.
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")  # headless: the package never chooses a backend

import numpy as np
import xarray as xr

from lgswfs.figures.appendix_a import plot_single_spot
from lgswfs.stages import appendix_a as aa

FOV_LAMBDA_OVER_D = np.array([2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30], dtype=float)
FWHM_ARCSEC = np.geomspace(0.2, 3.0, 12)


def summary(name: str, ds: xr.Dataset, seconds: float) -> None:
    """Print the agreement numbers of one study."""
    ratio = ds["variance_mc"] / ds["variance_model"]
    z = (ds["variance_mc"] - ds["variance_model"]) / ds["variance_mc_stderr"]
    rel = ds["variance_mc_stderr"] / ds["variance_model"]
    nl = ds["variance_mc_nonlinear"] / ds["variance_model"]
    th = ds["variance_theory"] / ds["variance_model"].sel(axis="x")
    thp = ds["variance_theory_pixelised"] / ds["variance_model"].sel(axis="x")
    coord = next(iter(ds["variance_theory"].dims))
    print(f"\n{name}: {seconds:.1f} s ({ds.attrs['n_draws']} frames per point)")
    print(
        f"  MC/model: {float(ratio.min()):.4f} .. {float(ratio.max()):.4f}; "
        f"max |MC − model|/stderr = {float(abs(z).max()):.2f}; "
        f"relative stderr {float(rel.min()):.4f} .. {float(rel.max()):.4f}"
    )
    print(
        f"  true (nonlinear) CoG / model: mean {float(nl.mean()):.4f} "
        f"(expected {ds.attrs['nonlinear_cog_factor']:.4f})"
    )
    print(
        f"  {coord:>18} {'model':>9} {'theory/model':>13} {'(+pixel)/model':>15} {'MC/model x, y':>16}"
    )
    for i, v in enumerate(ds[coord].values):
        print(
            f"  {v:18.3f} {float(ds['variance_model'][i, 0]):9.4f} {float(th[i]):13.4f} "
            f"{float(thp[i]):15.4f} {float(ratio[i, 0]):8.4f} {float(ratio[i, 1]):.4f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("outdir", nargs="?", default="/tmp/appendix_a/")
    parser.add_argument("--draws", type=int, default=100_000, help="frames per point")
    parser.add_argument("--seed", type=int, default=20240601)
    parser.add_argument("--netcdf", action="store_true", help="also write the datasets")
    args = parser.parse_args()
    logging.basicConfig(level=logging.WARNING)
    out = Path(args.outdir)
    out.mkdir(parents=True, exist_ok=True)
    studies = [
        (
            "fig_SH_DL_test",
            "Diffraction-limited spot: CoG photon noise vs field of view",
            lambda: aa.dl_fov_study(FOV_LAMBDA_OVER_D, n_draws=args.draws, seed=args.seed),
        ),
        (
            "fig_SH_gauss_test",
            "Gaussian spot (no diffraction): CoG photon noise vs FWHM",
            lambda: aa.gaussian_fwhm_study(FWHM_ARCSEC, n_draws=args.draws, seed=args.seed + 1),
        ),
        (
            "fig_SH_DL_conv_gauss_test",
            "Diffraction-limited spot ⊗ Gaussian object: CoG photon noise vs FWHM",
            lambda: aa.dl_convolved_gaussian_study(
                FWHM_ARCSEC, n_draws=args.draws, seed=args.seed + 2
            ),
        ),
    ]
    total = time.perf_counter()
    for label, title, run in studies:
        t0 = time.perf_counter()
        ds = run()
        seconds = time.perf_counter() - t0
        path = out / f"{label}.png"
        plot_single_spot(ds, str(path), title)
        if args.netcdf:
            from lgswfs.pipeline.datasets import write_dataset

            write_dataset(
                ds,
                out / f"{label}.nc",
                stage="appendix_a",
                config_slice={"study": label, "n_draws": args.draws, "seed": args.seed},
                model=aa.MODEL,
                title=title,
            )
        summary(label, ds, seconds)
        print(f"  wrote {path}")
    print(f"\ntotal {time.perf_counter() - total:.1f} s")


if __name__ == "__main__":
    main()
