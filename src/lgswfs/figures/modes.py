"""Figure of the modes stage: ``modes_{telescope}``."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr


def mode_picks(n_modes: int) -> list[int]:
    """Indices (0-based) of the modes whose maps :func:`plot_modes` shows: tip, tilt, focus, the
    first KL mode, modes 10 and 50, the middle and the last one (fewer if ``n_modes`` is small)."""
    n = n_modes
    return sorted({0, 1, 2, 3, min(9, n - 1), min(49, n - 1), n // 2, n - 1})


def plot_modes(ds: xr.Dataset, maps: np.ndarray, path: str, telescope: str = "") -> None:
    """Figure of the basis: turbulence variance per mode against j^(−11/6), and a few mode maps.

    Parameters
    ----------
    ds : xarray.Dataset
        A :func:`lgswfs.stages.modes.compute` dataset.
    maps : numpy.ndarray
        Phase maps of the modes :func:`mode_picks` names, rad, shape (n_picks, n, n), indexed
        [pick, y, x] on the dataset's pupil grid (:meth:`lgswfs.optics.modal_basis.ModalBasis.maps`).
    path : str
        Output image file (PNG).
    telescope : str
        Name of the telescope, in the title.
    """
    var = ds["turbulence_variance"].values
    j = ds["mode"].values
    n = j.size
    picks = mode_picks(n)
    pupil = ds["pupil"].values.astype(bool)

    fig = plt.figure(figsize=(11, 4.8), layout="constrained")
    gs = fig.add_gridspec(2, 6)
    ax = fig.add_subplot(gs[:, :2])
    ax.loglog(j, var, ".", ms=3, label="modes of this basis")
    kl = j >= 4
    # amplitude of the j^(-11/6) trend fitted (in log) over the upper half of the KL range, where
    # the outer scale no longer matters
    fit = kl & (j >= n // 2)
    amp = np.exp(np.mean(np.log(var[fit]) + 11 / 6 * np.log(j[fit])))
    ref = amp * j[kl] ** (-11 / 6)
    ax.loglog(j[kl], ref, "k--", lw=1, label=r"$\propto j^{-11/6}$ (Kolmogorov)")
    ax.set_xlabel("mode number j")
    ax.set_ylabel(
        r"turbulence variance [rad$^2$ at %.0f nm]" % (ds.attrs["wavelength_sensing_m"] * 1e9)
    )
    ax.set_title(
        f"{telescope}: D = {ds.attrs['diameter_m']:g} m, r0 = {ds.attrs['r0_sensing_m']:.3f} m, "
        f"L0 = {ds.attrs['L0_m']:g} m",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    ext = [float(ds.x[0]), float(ds.x[-1]), float(ds.y[0]), float(ds.y[-1])]
    for k, (idx, m) in enumerate(zip(picks, maps, strict=True)):
        a = fig.add_subplot(gs[k // 4, 2 + k % 4])
        lim = np.abs(m[pupil]).max()
        a.imshow(
            np.where(pupil, m, np.nan),
            origin="lower",
            extent=ext,
            cmap="RdBu_r",
            vmin=-lim,
            vmax=lim,
        )
        a.set_title(f"mode {idx + 1} ({ds['mode_kind'].values[idx]})", fontsize=8)
        a.set_xticks([])
        a.set_yticks([])
    fig.suptitle(
        "Modal basis: tip, tilt, focus, then von Kármán KL modes (1 rad RMS each)", fontsize=10
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)
