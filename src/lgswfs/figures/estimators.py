"""Figure of the estimators stage: ``fig_estimators_{system}`` (e.g. ``fig_estimators_40m``)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

ESTIMATOR_STYLE = {
    "sh_wcog": ("tab:green", "-", "SH, WCoG (paper)"),
    "sh_matched_filter": ("tab:olive", "-", "SH, matched filter"),
    "sh_matched_filter_weighted": ("tab:cyan", "-", "SH, matched filter, noise-weighted"),
    "sh_crb": ("tab:green", ":", "SH, Cramér-Rao bound"),
    "pwfs": ("tab:red", "-", "PWFS, least squares (paper)"),
    "pwfs_weighted": ("tab:purple", "-", "PWFS, noise-weighted"),
    "pwfs_crb": ("tab:red", ":", "PWFS, Cramér-Rao bound"),
}
"""Estimator → (colour, line style, label)."""

CENTROIDER_STYLE = {"wcog": "tab:green", "matched_filter": "tab:olive"}


def plot_estimators(
    ds: xr.Dataset,
    path: str,
    title: str,
    shade: tuple[float, float] | None = None,
    loop: xr.Dataset | None = None,
) -> None:
    """Three panels: SR against magnitude per estimator (limiting magnitudes in the legend;
    with ``loop``, the matched-filter SH's E2E points and its model with the loop's own
    noiseless residual), each estimator's modal noise over its sensor's Cramér-Rao bound, and
    the WCoG's and matched filter's noiseless response to a tilt (most elongated
    subaperture)."""
    fig, axes = plt.subplots(
        1, 3, figsize=(15, 4.8), layout="constrained", gridspec_kw={"width_ratios": [1.3, 1, 1]}
    )
    ax, ax_eff, ax_lin = axes
    m = ds["magnitude"].values
    if shade is not None:
        ax.axvspan(*shade, color="gold", alpha=0.3, label="expected LGS return")
    bounds = {"shack_hartmann": "sh_crb", "pyramid": "pwfs_crb"}
    for est in ds["estimator"].values:
        colour, ls, label = ESTIMATOR_STYLE[str(est)]
        lims = np.atleast_1d(ds["limiting_magnitude"].sel(estimator=est).values)
        at = ", ".join(f"{x:.2f}" for x in lims)
        ax.plot(m, ds["strehl"].sel(estimator=est), ls, color=colour, label=f"{label} ({at})")
        bound = bounds[str(ds["sensor"].sel(estimator=est).values)]
        ratio = ds["modal_noise"].sel(estimator=est) / ds["modal_noise"].sel(estimator=bound)
        ax_eff.plot(m, ratio, ls, color=colour, label=label)
    if loop is not None:
        colour = ESTIMATOR_STYLE["sh_matched_filter"][0]
        lm, sr = loop["magnitude"].values, loop["e2e_strehl"].values
        err = sr * loop["e2e_residual_sem"].values
        ax.errorbar(
            lm,
            sr,
            yerr=err,
            fmt="o",
            color=colour,
            ms=5,
            capsize=2,
            label=f"E2E, matched filter (noiseless SR {np.exp(-loop.attrs['noiseless_residual']):.3f})",
        )
        ax.plot(
            lm,
            loop["model_strehl_own_noiseless"],
            "s",
            mfc="none",
            color=colour,
            ms=6,
            label="its model, with the loop's noiseless residual",
        )
    dm = ds.attrs["design_magnitude"]
    for a in (ax, ax_eff):
        a.axvline(dm, color="0.4", lw=0.7, ls="--")
        a.set_xlabel("LGS magnitude")
        a.grid(alpha=0.3)
    ax.text(dm, 0.02, " design flux", rotation=90, fontsize=7, color="0.3", va="bottom")
    ax.set_ylabel("Strehl ratio at 589 nm (model)")
    ax.set_ylim(0, None)
    fr = ", ".join(f"{t:g}" for t in ds["threshold"].values)
    ax.set_title(f"SR; legend: limiting magnitude at SR = {fr} × noise-free", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    ax_eff.set_ylabel("modal noise / Cramér-Rao bound of the sensor")
    ax_eff.set_title("efficiency (1 = the bound)", fontsize=9)
    ax_eff.legend(fontsize=7, loc="upper left")

    tilt = ds["tilt"].values
    ax_lin.axhspan(0.9, 1.1, color="0.88", label="±10 % of linear")
    k_el = int(ds.attrs["response_subaperture"])
    for c in ds["centroider"].values:
        for axis, ls in (("x", "-"), ("y", "--")):
            r = ds["response"].sel(centroider=c, axis=axis) / tilt
            rng = float(ds["linear_range"].sel(centroider=c, axis=axis)[k_el])
            at = f"{rng:.2f}″" if np.isfinite(rng) else f"> {tilt[-1]:.1f}″"
            ax_lin.plot(
                tilt, r, ls, color=CENTROIDER_STYLE[str(c)], label=f"{c}, {axis}: linear to {at}"
            )
    ax_lin.set_xscale("log")
    ax_lin.set_ylim(0, 1.4)
    ax_lin.set_xlabel("tilt of the spot (arcsec)")
    ax_lin.set_ylabel("slope / tilt (noiseless)")
    ax_lin.set_title(
        "linear range, most elongated subaperture "
        f"({ds.attrs['response_subaperture_elongation_arcsec']:.1f}″ long)",
        fontsize=9,
    )
    ax_lin.grid(alpha=0.3)
    ax_lin.legend(fontsize=7, loc="lower left")
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=130)
    plt.close(fig)
