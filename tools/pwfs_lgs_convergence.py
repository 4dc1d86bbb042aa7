"""Convergence of the local (geometric) pyramid model towards the diffractive reference with the
3D LGS, as the (scaled) source grows from ~2 to ~10 λ/D (DESIGN §3.4).

Usage: ``python tools/pwfs_lgs_convergence.py OUTDIR [--sizes 2 4 6 8 10]``. Writes
``OUTDIR/pwfs_lgs_model_convergence.nc`` and ``OUTDIR/fig_pwfs_lgs_model_convergence.png``.
"""

from __future__ import annotations

import argparse
import logging
import os
import time
from pathlib import Path

os.environ.setdefault("MPLBACKEND", "Agg")  # headless: the package never chooses a backend

import numpy as np

from lgswfs.figures.pyramid import plot_pwfs_convergence as plot
from lgswfs.stages.pwfs_lgs_convergence import convergence_study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("outdir", type=Path)
    ap.add_argument("--sizes", type=float, nargs="+", default=[2.0, 4.0, 6.0, 8.0, 10.0])
    ap.add_argument("--n-kl", type=int, default=5)
    ap.add_argument(
        "--padding", type=float, default=2.0, help="focal samples per λ/D (2: images touch)"
    )
    ap.add_argument("--tag", default="", help="suffix of the output file names")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(message)s")
    args.outdir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    ds = convergence_study(tuple(args.sizes), n_kl=args.n_kl, padding=args.padding)
    ds.to_netcdf(args.outdir / f"pwfs_lgs_model_convergence{args.tag}.nc")
    plot(ds, args.outdir / f"fig_pwfs_lgs_model_convergence{args.tag}.png")
    np.set_printoptions(precision=4, suppress=True, linewidth=150)
    for v in ds.data_vars:
        print(v, ds[v].values)
    print(f"total {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
