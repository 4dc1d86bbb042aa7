"""Figures of the LTAO stages: ``fig_GLSCentroidingVariance{SH,PWFS}``, ``fig_CL_LTAO`` and
``fig_conclusions_study``."""

from __future__ import annotations

from typing import Any

import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
import xarray as xr
from matplotlib.axes import Axes


def plot_gls_maps(ds: xr.Dataset, path: str) -> None:
    """fig_GLSCentroidingVariance{SH,PWFS}: GLS-combined x and y variances per subaperture,
    normalised by a non-elongated 1″ spot, for RON (top) and photon noise (bottom)."""
    x, y = ds["subaperture_x"].values, ds["subaperture_y"].values
    ux, uy = np.unique(np.round(x, 9)), np.unique(np.round(y, 9))
    ix, iy = np.searchsorted(ux, np.round(x, 9)), np.searchsorted(uy, np.round(y, 9))
    half = 0.5 * (ux[1] - ux[0]) if ux.size > 1 else 0.5
    extent = (ux[0] - half, ux[-1] + half, uy[0] - half, uy[-1] + half)
    fig, axes = plt.subplots(2, 2, figsize=(9, 8), layout="constrained")
    for i, noise in enumerate(("ron", "photon")):
        for j, ax_name in enumerate("xy"):
            ax = axes[i, j]
            v = ds[f"normalised_var_{ax_name}_{noise}"].values
            img = np.full((uy.size, ux.size), np.nan)
            img[iy, ix] = v
            sc = ax.imshow(
                img, origin="lower", extent=extent, cmap="viridis", interpolation="nearest"
            )
            ax.set_aspect("equal")
            ax.set_title(
                f"{ax_name} variance, {'RON' if noise == 'ron' else 'photon noise'} (mean {v.mean():.2f})"
            )
            ax.set_xlabel("pupil x [m]")
            ax.set_ylabel("pupil y [m]")
            fig.colorbar(sc, ax=ax, label="variance / 1″ round spot")
    sensor = "SH" if ds.attrs["sensor"] == "shack_hartmann" else "PWFS"
    fig.suptitle(
        f"{sensor} {ds.attrs['design']}: {ds.attrs['n_lgs']} LGS combined by GLS "
        f"(launchers at {', '.join(f'{a:.0f}°' for a in ds['launch_angle'].values)})"
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)


LTAO_STYLE = {
    "sh_single": ("tab:green", "-", "SH, 1 LGS"),
    "pwfs_single": ("tab:red", "-", "PWFS, 1 LGS"),
    "sh_ltao": ("tab:cyan", "-", "6 SH + 6 LGS"),
    "pwfs_ltao": ("black", "-", "6 PWFS + 6 LGS"),
    "ingot_ltao": ("tab:purple", "-", "6 'Ingot' (1″ round spot) + 6 LGS"),
    "sh_ltao_per_noise": ("tab:cyan", ":", "6 SH + 6 LGS, per-noise GLS (paper App. C)"),
    "pwfs_single_slopes": ("tab:red", ":", "PWFS, 1 LGS, slopes (paper's LTAO route)"),
    "pwfs_ltao_slopes": ("black", ":", "6 PWFS + 6 LGS, slopes (paper's route)"),
    "ingot_ltao_slopes": ("tab:purple", ":", "6 'Ingot' + 6 LGS, slopes (paper's route)"),
}
"""Colour, line style and label of each system of :mod:`lgswfs.stages.ltao`: solid the single
sensors' estimators (like for like), dotted the paper's routes."""


def _panel_strehl(ax: Axes, ds: xr.Dataset, shade: tuple[float, float] | None) -> None:
    """Model SR of the like-for-like systems (with the residual noise model, solid, and the
    linear model, dash-dotted, when the dataset has both) and the band of the sub-electron
    pyramid system (linear)."""
    m = ds["magnitude"].values
    thr = ds["threshold"].values
    residual = "model_strehl_residual_noise" in ds
    if shade is not None:
        ax.axvspan(*shade, color="gold", alpha=0.3, label="expected LGS return")
    for name in ds["sensor_system"].values:
        colour, style, label = LTAO_STYLE[name]
        if style != "-":
            continue
        lim = float(ds["limiting_magnitude"].sel(sensor_system=name)[0])
        if residual:
            lim_res = float(ds["limiting_magnitude_residual_noise"].sel(sensor_system=name)[0])
            ax.plot(
                m,
                ds["model_strehl_residual_noise"].sel(sensor_system=name),
                "-",
                color=colour,
                label=f"{label}: limit {lim_res:.2f} (residual model; linear {lim:.2f})",
            )
        ax.plot(
            m,
            ds["model_strehl"].sel(sensor_system=name),
            "-." if residual else style,
            color=colour,
            lw=1.0 if residual else 1.5,
            label=None if residual else f"{label}: limit {lim:.2f}",
        )
    if residual:  # one legend entry for the linear curves
        ax.plot([], [], "-.", color="0.3", lw=1.0, label="dash-dotted: the linear noise model")
    sub = ds["sub_electron_ron"].values
    lo, hi = (
        ds["model_strehl_subelectron"].min("sub_electron_ron"),
        ds["model_strehl_subelectron"].max("sub_electron_ron"),
    )
    ax.fill_between(
        m,
        lo,
        hi,
        color="0.6",
        alpha=0.5,
        label=f"6 PWFS + 6 LGS, RON {sub.min():g}–{sub.max():g} e⁻",
    )
    ax.set_xlabel("LGS magnitude")
    ax.set_ylabel("Strehl ratio at 589 nm")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.set_title(
        f"{ds.attrs['diameter_m']:g} m LTAO approximation, RON {ds.attrs['ron_electrons']:g} e⁻"
        f" (model; limits at SR = {thr[0]:g} × noise-free)",
        fontsize=10,
    )
    ax.legend(fontsize=7, loc="lower left")


def _panel_limit_vs_ron(ax: Axes, ds: xr.Dataset) -> None:
    """LTAO limiting magnitudes against RON in both routes, and where the PWFS gets ahead."""
    r = ds["ron"].values
    sub = ds["sub_electron_ron"].values
    for name in ds["ltao"].values:
        colour, style, label = LTAO_STYLE[name]
        ax.plot(
            r,
            ds["limiting_magnitude_vs_ron"].sel(ltao=name)[:, 0],
            style,
            color=colour,
            label=label,
        )
    ax.axvspan(sub.min(), sub.max(), color="0.6", alpha=0.3, label="sub-electron RON")
    cross = float(ds["ron_pwfs_overtakes_sh"][0])
    note = str(ds["ron_crossing_note"].values[0])
    if np.isfinite(cross) and cross > r[0]:
        ax.axvline(cross, color="0.4", ls="--", lw=0.8, label=f"PWFS ahead above {cross:.2f} e⁻")
    else:
        ax.text(0.03, 0.04, note, transform=ax.transAxes, fontsize=8, color="0.3")
    ax.set_xlabel("read-out noise [e⁻/pix/frame]")
    ax.set_ylabel("limiting magnitude")
    ax.grid(alpha=0.3)
    ax.set_title(
        f"LTAO limiting magnitude against RON (SR = {ds['threshold'].values[0]:g} × noise-free)",
        fontsize=10,
    )
    ax.legend(fontsize=7)


def _panel_limits_per_threshold(ax: Axes, ds: xr.Dataset) -> None:
    """Every system's limiting magnitude at each SR threshold, one row per system."""
    systems = list(ds["sensor_system"].values)
    y = np.arange(len(systems))[::-1]
    markers = ("o", "s", "^", "D")
    for k, t in enumerate(ds["threshold"].values):
        ax.plot(
            ds["limiting_magnitude"][:, k],
            y,
            markers[k % len(markers)],
            mfc="none" if k else None,
            color="black",
            label=f"SR = {t:g} × noise-free",
        )
    ax.set_yticks(y, [LTAO_STYLE[n][2] for n in systems], fontsize=7)
    ax.set_xlabel("limiting magnitude")
    ax.grid(alpha=0.3)
    ax.set_title("each system at each threshold", fontsize=10)
    ax.legend(fontsize=7)


def plot_ltao(ds: xr.Dataset, path: str, shade: tuple[float, float] | None = None) -> None:
    """fig_CL_LTAO: model SR of the single sensors, the LTAO systems (like for like) and the
    sub-electron pyramid system (left); the LTAO limiting magnitudes against RON, in both
    routes (middle); every system's limiting magnitude at each threshold (right)."""
    fig, (ax, ax2, ax3) = plt.subplots(
        1, 3, figsize=(16, 4.8), layout="constrained", width_ratios=[1.5, 1, 0.9]
    )
    _panel_strehl(ax, ds, shade)
    _panel_limit_vs_ron(ax2, ds)
    _panel_limits_per_threshold(ax3, ds)
    fig.savefig(path, dpi=130)
    plt.close(fig)


_CONCLUSION_COLOURS = {"scao_pwfs_minus_sh": "tab:red", "ltao_sh_minus_pwfs": "tab:cyan"}
"""Colour of each conclusion of the study."""


def _first_threshold(ds: xr.Dataset) -> float | None:
    """The study's first SR threshold, if it has thresholds."""
    return float(ds["threshold"].values[0]) if "threshold" in ds.coords else None


def _conclusion_values(ds: xr.Dataset, c: str) -> np.ndarray:
    """A conclusion's value (mag) per variant, at the first threshold."""
    first = _first_threshold(ds)
    return (ds[c].sel(threshold=first) if "threshold" in ds[c].dims else ds[c]).values


def _conclusions(ds: xr.Dataset) -> list[str]:
    """The conclusions of the study: its variables with a paper value (the linear noise
    model's; the residual model's are :func:`_models`')."""
    return [
        v
        for v in ds.data_vars
        if "paper_value" in ds[v].attrs and not str(v).endswith("_residual_noise")
    ]


def _models(ds: xr.Dataset, c: str) -> list[tuple[str, dict[str, Any], str]]:
    """A conclusion's variables, the residual noise model's first where the study has it, with
    their marker styles and legend suffixes: filled for the residual model, open for the
    linear."""
    out = []
    if f"{c}_residual_noise" in ds:
        out.append((f"{c}_residual_noise", {}, " (residual noise model)"))
    linear = {"mfc": "none"} if out else {}
    out.append((c, linear, " (linear noise model)" if out else ""))
    return out


def _panel_profiles(ax: Axes, profiles: dict[str, tuple[np.ndarray, np.ndarray]]) -> None:
    """The sodium density profiles of the baseline (black) and variants."""
    for name, (h, rho) in profiles.items():
        ax.plot(rho, h, "-", lw=1.2, label=name, color="black" if name == "baseline" else None)
    ax.set_xlabel("sodium density [km⁻¹] (unit column)")
    ax.set_ylabel("altitude [km]")
    ax.set_title("sodium profiles")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def _difference_axis(ax: Axes) -> None:
    """Zero line, y label and grid of a limiting-magnitude-difference panel."""
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("limiting-magnitude difference [mag]")
    ax.grid(alpha=0.3)


def _panel_vs_variant(ax: Axes, ds: xr.Dataset) -> None:
    """The conclusions for the baseline, each sodium profile and other override (paper dashed)."""
    kind = ds["variant_kind"].values
    names = ds["variant"].values
    na = [i for i, k in enumerate(kind) if k in ("baseline", "sodium_profile", "override")]
    other = any(k == "override" for k in kind)
    for c in _conclusions(ds):
        paper, label = ds[c].attrs["paper_value"], ds[c].attrs["long_name"]
        for v, style, model in _models(ds, c):
            y = _conclusion_values(ds, v)
            colour = _CONCLUSION_COLOURS[c]
            ax.plot(range(len(na)), y[na], "o", ms=7, color=colour, label=label + model, **style)
        ax.axhline(paper, color=_CONCLUSION_COLOURS[c], ls="--", lw=0.9)
    ax.set_xticks(
        range(len(na)),
        [str(names[i]).removeprefix("na_") for i in na],
        fontsize=8,
        rotation=30,
        ha="right",
    )
    ax.set_xlim(-0.5, len(na) - 0.5)
    ax.set_xlabel(
        "variant: sodium profile or other override"
        if other
        else "sodium profile (baseline SH weighting)"
    )
    _difference_axis(ax)
    ax.set_title(
        "vs sodium profile and other variants (dashed: paper)"
        if other
        else "vs sodium profile (dashed: paper)"
    )


def _panel_vs_weighting(ax: Axes, ds: xr.Dataset) -> None:
    """The conclusions against the SH weighting width (paper dashed)."""
    kind = ds["variant_kind"].values
    width = ds["weighting_fwhm_arcsec"].values
    w = [i for i, k in enumerate(kind) if k in ("baseline", "weighting") and np.isfinite(width[i])]
    wx = width[w]
    order = np.argsort(wx)
    for c in _conclusions(ds):
        paper, label = ds[c].attrs["paper_value"], ds[c].attrs["long_name"]
        for v, style, model in _models(ds, c):
            y = _conclusion_values(ds, v)[np.array(w)[order]]
            line = "o-." if style else "o-"
            colour = _CONCLUSION_COLOURS[c]
            ax.plot(wx[order], y, line, color=colour, label=label + model, **style)
        ax.axhline(paper, color=_CONCLUSION_COLOURS[c], ls="--", lw=0.9)
    ax.set_xscale("log")
    ax.set_xticks(wx[order], [f"{x:g}" for x in wx[order]])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("SH weighting: image ⊗ Gaussian, FWHM [arcsec]")
    _difference_axis(ax)
    ax.set_title("vs SH weighting width (dashed: paper)")
    ax.legend(fontsize=8)


def plot_conclusions_study(
    ds: xr.Dataset,
    profiles: dict[str, tuple[np.ndarray, np.ndarray]],
    path: str,
) -> None:
    """fig_conclusions_study: the sodium profiles (left); the two main conclusions (PWFS − SH
    single, SH − PWFS LTAO, mag) against the sodium profile (middle) and the SH weighting width
    (right), with the paper's values dashed.

    Parameters
    ----------
    ds : xarray.Dataset
        A :func:`lgswfs.stages.conclusions.study` dataset: its conclusions are the variables with
        a ``paper_value`` attribute (mag), labelled by their ``long_name``.
    profiles : dict
        Name → (altitudes km, density km⁻¹) of each sodium profile
        (:func:`lgswfs.stages.conclusions.profile_curves`).
    path : str
        Output image file (PNG).
    """
    fig, (a0, a1, a2) = plt.subplots(
        1, 3, figsize=(13, 4.2), layout="constrained", width_ratios=[1, 1.1, 1.1]
    )
    _panel_profiles(a0, profiles)
    _panel_vs_variant(a1, ds)
    _panel_vs_weighting(a2, ds)
    first = _first_threshold(ds)
    at = f", limiting magnitude at SR = {first:g} × its noise-free value" if first else ""
    fig.suptitle(
        f"{ds.attrs['diameter_m']:g} m, model: red > 0 the single PWFS is ahead, "
        f"cyan > 0 the SH LTAO system is ahead{at}",
        fontsize=10,
    )
    fig.savefig(path, dpi=130)
    plt.close(fig)
