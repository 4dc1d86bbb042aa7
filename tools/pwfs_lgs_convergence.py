"""Convergence of the local (geometric) pyramid model towards the diffractive reference with the
3D LGS, as the (scaled) source grows from ~2 to ~10 λ/D (DESIGN §3.4).

Usage: ``python tools/pwfs_lgs_convergence.py OUTDIR [--sizes 2 4 6 8 10]``. Writes
``OUTDIR/pwfs_lgs_model_convergence.nc`` and ``OUTDIR/fig_pwfs_lgs_model_convergence.png``.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np

from lgswfs.pyramid_lgs import convergence_study


def plot(ds, path: Path) -> None:
    """Relative differences (local − reference) against the source size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    s = ds["source_size"].values
    kinds = ds["mode_kind"].values
    labels = [
        f"{k} {j}" if k == "KL" else str(k) for j, k in zip(ds["mode"].values, kinds, strict=True)
    ]
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.2), layout="constrained")
    ax = axes[0]
    ax.plot(s, 100 * ds["i0_rel_diff"], "ko-", label="‖ΔI0‖/‖I0‖")
    ax.plot(s, 100 * ds["i0_max_rel_diff"], "ks--", label="max|ΔI0| / max I0")
    ax.set_title("I0")
    ax.legend()
    for name, ax, title in (
        ("im_rel_diff", axes[1], "IM columns ‖D_loc − D_ref‖/‖D_ref‖"),
        ("s_ron_rel_diff", axes[2], "s_RON local / reference − 1"),
        ("s_gamma_rel_diff", axes[3], "s_γ local / reference − 1"),
    ):
        for j, lab in enumerate(labels):
            ax.plot(s, 100 * ds[name].values[:, j], "o-", ms=3, label=lab)
        ax.set_title(title)
        ax.axhline(0, color="k", lw=0.5)
    axes[1].legend(fontsize=7)
    for ax in axes:
        ax.set_xlabel("source size s [λ/D]")
        ax.set_ylabel("relative difference [%]")
        ax.grid(alpha=0.3)
    a = ds.attrs
    fig.suptitle(
        f"Pyramid + 3D LGS: local geometric model vs diffractive reference "
        f"(D = {a['diameter_m']:g} m, {a['n_subapertures']}×{a['n_subapertures']} px, "
        f"unmodulated, padding {a['padding']:g}; s = beam FWHM = elongation seen from ρ = D)"
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)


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
