"""Figures of the SH studies: ``fig_LGS_Centroiding``, ``fig_SH_OL_16m``, ``fig_SH_sRON`` and
``fig_SH_HARMONI``."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ._common import photons_at
from .pyramid import PWFS_LGS_MODEL_SHORT, pwfs_lgs_model_note


def plot_lgs_centroiding(ds: xr.Dataset, path: str) -> None:
    """fig_LGS_Centroiding: per-subaperture centroid variance, X then Y: Monte Carlo vs model."""
    n = ds.sizes["subaperture"]
    k = np.arange(2 * n)
    flat = {v: ds[v].values.reshape(-1) for v in ds.data_vars}
    fig, ax = plt.subplots(figsize=(9, 4.5), layout="constrained")
    ax.plot(
        k,
        flat["centroid_variance_mc"],
        "k-",
        lw=1.2,
        label=f"Monte Carlo ({ds.attrs['n_draws']} draws)",
    )
    ax.plot(k, flat["centroid_variance_model_ron"], "r-", lw=0.9, label="model: RON")
    ax.plot(k, flat["centroid_variance_model_photon"], "b-", lw=0.9, label="model: photon noise")
    ax.plot(k, flat["centroid_variance_model_total"], "g--", lw=1.2, label="model: total")
    ax.axvline(n - 0.5, color="gray", lw=0.8)
    for label, pos in (("X", 0.5), ("Y", 1.5)):
        ax.text(
            n * pos,
            0.86,
            label,
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=14,
            fontweight="bold",
            color="gray",
        )
    ax.set_xlabel("subaperture (X slopes, then Y slopes)")
    ax.set_ylabel(r"centroid variance [arcsec$^2$]")
    ratio = flat["centroid_variance_mc"] / flat["centroid_variance_model_total"]
    ax.set_title(
        f"WCoG, {ds.attrs['design']} ({ds.attrs['n_subapertures']}×{ds.attrs['n_subapertures']}, "
        f"D = {ds.attrs['diameter_m']:g} m), LGS, RON {ds.attrs['ron_electrons']:g} e⁻, "
        f"{ds.attrs['photons_per_subaperture']:g} photons/subaperture — "
        f"MC/model = {ratio.mean():.3f} ± {ratio.std():.3f}",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="upper center", ncols=4)
    ax.set_ylim(0, 1.15 * np.nanmax(flat["centroid_variance_model_total"]))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_open_loop(ds: xr.Dataset, path: str) -> None:
    """fig_SH_OL_16m: open-loop residual phase variance from noise against magnitude."""
    m = ds["magnitude"].values
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    ax.semilogy(m, ds["model_sigma2_ron"], "r-", label=r"model: RON ($\sigma^2_{RON}$)")
    ax.semilogy(
        m, ds["model_sigma2_photon"], "g-", label=r"model: photon noise ($\sigma^2_\gamma$)"
    )
    ax.semilogy(m, ds["model_sigma2_total"], "b-", label="model: total")
    ax.errorbar(
        m,
        ds["residual_mean"],
        yerr=ds["residual_std"],
        fmt="o",
        color="C0",
        mfc="none",
        capsize=3,
        label=f"end-to-end, linear WCoG ({ds.attrs['n_realisations']} frames, mean ± std)",
    )
    nl = ds["residual_wcog_mean"].values
    ok = np.isfinite(nl) & (nl < 10 * ds["model_sigma2_total"].values)
    ax.plot(m[ok], nl[ok], "x", color="k", label="end-to-end, WCoG normalised per frame")
    ax.set_xlabel("LGS magnitude")
    ax.set_ylabel(r"residual phase variance [rad$^2$ at 589 nm]")
    ax.set_title(
        f"Open loop, flat wavefront: {ds.attrs['design']} SH with LGS, D = {ds.attrs['diameter_m']:g} m, "
        f"RON {ds.attrs['ron_electrons']:g} e⁻\n(modes {ds.attrs['first_mode']}–"
        f"{ds.attrs['first_mode'] + ds.attrs['n_modes_reconstructed'] - 1}; "
        f"{photons_at(ds, 10.0)})",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


COLOURS = ["tab:red", "tab:green", "tab:blue", "tab:purple", "tab:orange"]


def plot_sron(sh: list[xr.Dataset], pw: list[xr.Dataset], labels: list[str], path: str) -> None:
    """fig_SH_sRON: s_RON (top) and s_γ (bottom) per mode; SH solid, PWFS dashed; one colour per
    telescope."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 8.4), sharex=True, layout="constrained")
    for i, (a, b, lab) in enumerate(zip(sh, pw, labels, strict=True)):
        c = COLOURS[i % len(COLOURS)]
        short = PWFS_LGS_MODEL_SHORT.get(b.attrs.get("lgs_model", "local"), "")
        for ax, var in zip(axes, ("s_ron", "s_gamma"), strict=True):
            ax.loglog(a["mode"], a[var], "-", color=c, lw=1, label=f"SH {lab}")
            ax.loglog(b["mode"], b[var], "--", color=c, lw=1, label=f"PWFS {lab} ({short})")
    axes[0].set_ylabel(r"$s_{RON}$")
    axes[1].set_ylabel(r"$s_\gamma$")
    axes[1].set_xlabel("mode number (1-3: tip, tilt, focus; then KL)")
    axes[0].set_title("Sensitivities with the LGS: SH (solid, WCoG) and PWFS (dashed)", fontsize=9)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, ncols=2)
    notes = [f"PWFS {lab}: {pwfs_lgs_model_note(b)}" for b, lab in zip(pw, labels, strict=True)]
    fig.text(0.01, 0.0, "\n".join(notes), fontsize=6.5, va="bottom", wrap=True)
    bottom = 0.02 + 0.021 * len(notes)
    fig.get_layout_engine().set(rect=(0, bottom, 1, 1 - bottom))
    fig.savefig(path, dpi=120)
    plt.close(fig)


HARMONI_STYLE = {
    "pyramid": ("tab:red", "-", "PWFS"),
    "reference": ("tab:blue", "-", "SH"),
    "shack_hartmann": ("tab:green", "-", "HARMONI SH"),
    "cropped": ("tab:green", ":", "HARMONI SH, cropping field"),
}
"""Colour, line style and label of each role of ``studies.harmoni``."""


def _sh_label(ds: xr.Dataset) -> str:
    a = ds.attrs
    n = int(a["n_subapertures"])
    fov = a["n_pixels"] * a["pixel_scale_arcsec"]
    return f"{n}×{n}, {a['pixel_scale_arcsec']:g}″/pix, {fov:.3g}″ field"


def plot_harmoni(datasets: dict[str, xr.Dataset], path: str) -> None:
    """fig_SH_HARMONI: s_RON (top) and s_γ (bottom) per mode of HARMONI's SH, the
    80×80 SH that differs from it only in its sampling (same modes, weighting and
    interaction-matrix method), the pyramid, and HARMONI's SH with a cropping field (dotted).

    Parameters
    ----------
    datasets : dict
        Role of ``studies.harmoni`` (``shack_hartmann``, ``reference``, ``cropped``,
        ``pyramid``) → its LGS sensitivity dataset.
    path : str
        Output image file (PNG).
    """
    fig, axes = plt.subplots(2, 1, figsize=(7, 7.8), sharex=True, layout="constrained")
    for role in ("pyramid", "reference", "shack_hartmann", "cropped"):
        if role not in datasets:
            continue
        ds = datasets[role]
        colour, style, name = HARMONI_STYLE[role]
        label = name if role == "pyramid" else f"{name} {_sh_label(ds)}"
        for ax, v in zip(axes, ("s_ron", "s_gamma"), strict=True):
            ax.loglog(ds["mode"], ds[v], style, color=colour, lw=1, label=label)
    axes[0].set_ylabel(r"$s_{RON}$")
    axes[1].set_ylabel(r"$s_\gamma$")
    axes[1].set_xlabel("mode number")
    d = next(iter(datasets.values())).attrs["diameter_m"]
    axes[0].set_title(
        f"{d:g} m with the LGS: HARMONI's SH against an SH that differs only in its sampling",
        fontsize=10,
    )
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)
