"""Figures of the Shack-Hartmann stage: ``sh_spots_{design}`` and ``sh_sensitivity``."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr


def plot_spots(ds: xr.Dataset, path: str) -> None:
    """Elongation map, cropped flux and a mosaic of reference images of an SH design."""
    x, y = ds["subaperture_x"].values, ds["subaperture_y"].values
    L = ds["elongation_length"].values
    ang = np.radians(ds["elongation_angle"].values)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), layout="constrained")
    ax = axes[0]
    pitch = ds.attrs["diameter_m"] / ds.attrs["n_subapertures"]
    size = max(4.0, 4000 / x.size)
    sc = ax.scatter(x, y, c=L, s=size, marker="s", cmap="viridis")
    seg = 0.45 * pitch * L / max(L.max(), 1e-12)  # half-length of a segment along the streak
    ax.plot(
        np.stack([x - seg * np.cos(ang), x + seg * np.cos(ang)]),
        np.stack([y - seg * np.sin(ang), y + seg * np.sin(ang)]),
        "k-",
        lw=0.6,
    )
    ax.plot(ds.attrs["launch_x_m"], ds.attrs["launch_y_m"], "r*", ms=14, label="launch telescope")
    ax.set_aspect("equal")
    ax.set_xlabel("pupil x [m]")
    ax.set_ylabel("pupil y [m]")
    ax.set_title("LGS elongation (segments along the streak)")
    ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(sc, ax=ax, label="elongation [arcsec]")
    ax = axes[1]
    sc = ax.scatter(x, y, c=100 * ds["cropped_fraction"].values, s=size, marker="s", cmap="magma")
    ax.set_aspect("equal")
    ax.set_xlabel("pupil x [m]")
    ax.set_title("light outside the field of view")
    fig.colorbar(sc, ax=ax, label="cropped flux [%]")
    ax = axes[2]
    img = ds["reference_image"].values
    npx = img.shape[1]
    order = np.argsort(L)
    picks = order[np.linspace(0, L.size - 1, 9).astype(int)]
    mosaic = np.zeros((3 * npx, 3 * npx))
    for k, i in enumerate(picks):
        r, c = divmod(k, 3)
        mosaic[r * npx : (r + 1) * npx, c * npx : (c + 1) * npx] = img[i] / img[i].max()
    fov = npx * ds.attrs["pixel_scale_arcsec"]
    ax.imshow(mosaic, origin="lower", cmap="gray", extent=[0, 3 * fov, 0, 3 * fov])
    for k in range(1, 3):
        ax.axhline(k * fov, color="w", lw=0.5)
        ax.axvline(k * fov, color="w", lw=0.5)
    ax.set_xlabel("arcsec")
    ax.set_title(f"I0 of 9 subapertures by elongation\n({ds.attrs['pixel_scale_arcsec']}″ pixels)")
    fig.suptitle(
        f"Shack-Hartmann design {ds.attrs['design']}: D = {ds.attrs['diameter_m']:g} m, "
        f"{ds.attrs['n_subapertures']}×{ds.attrs['n_subapertures']}, FoV {fov:g}″",
        fontsize=10,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sensitivity(datasets: list[xr.Dataset], labels: list[str], path: str) -> None:
    """s_RON (top) and s_γ (bottom) against mode number for several SH designs (dashed: a
    matched-filter design, at its design flux)."""
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 7), sharex=True, layout="constrained")
    for ds, lab in zip(datasets, labels, strict=True):
        j = ds["mode"].values
        mf = ds.attrs.get("centroiding") == "matched_filter"
        style = {"ls": "--", "label": f"{lab} (matched filter)"} if mf else {"label": lab}
        axes[0].loglog(j, ds["s_ron"].values, **style)
        axes[1].loglog(j, ds["s_gamma"].values, **style)
    axes[0].set_ylabel(r"$s_{RON}$")
    axes[1].set_ylabel(r"$s_\gamma$")
    axes[1].set_xlabel("mode number (1-3: tip, tilt, focus; then KL)")
    axes[0].set_title("SH with the LGS: sensitivities (WCoG; dashed: matched filter)")
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
