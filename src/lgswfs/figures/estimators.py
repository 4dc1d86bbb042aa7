"""Figure of the estimators stage: ``fig_estimators_{system}`` (e.g. ``fig_estimators_40m``)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.axes import Axes

ESTIMATOR_STYLE = {
    "sh_wcog": ("tab:green", "-", "SH, WCoG (paper)"),
    "sh_matched_filter": ("tab:olive", "-", "SH, matched filter"),
    "sh_matched_filter_weighted": ("tab:cyan", "-", "SH, matched filter, noise-weighted"),
    "sh_crb": ("tab:green", ":", "SH, Cramér-Rao bound"),
    "pwfs": ("tab:red", "-", "PWFS, least squares (paper)"),
    "pwfs_weighted": ("tab:purple", "-", "PWFS, noise-weighted"),
    "pwfs_crb": ("tab:red", ":", "PWFS, Cramér-Rao bound"),
}
"""Estimator → (colour, line style, label); an LTAO estimator ``ltao_<e>`` is drawn as ``<e>``."""

CENTROIDER_STYLE = {"wcog": "tab:green", "matched_filter": "tab:olive"}


def _bound_of(ds: xr.Dataset, est: str) -> str:
    """The Cramér-Rao bound of an estimator's sensor and number of LGS."""
    prefix = "ltao_" if est.startswith("ltao_") else ""
    sensor = str(ds["sensor"].sel(estimator=est).values)
    return prefix + ("sh_crb" if sensor == "shack_hartmann" else "pwfs_crb")


def _sr_panel(
    ax: Axes,
    ds: xr.Dataset,
    estimators: list[str],
    shade: tuple[float, float] | None,
    title: str,
) -> None:
    """Model SR against magnitude of some estimators, their limiting magnitudes in the legend:
    with the residual noise model solid where the dataset has it (the linear model's dash-dot
    beside it), else the linear model's."""
    m = ds["magnitude"].values
    if shade is not None:
        ax.axvspan(*shade, color="gold", alpha=0.3, label="expected LGS return")
    both = False
    for est in estimators:
        colour, ls, label = ESTIMATOR_STYLE[est.removeprefix("ltao_")]
        lin = ds["strehl"].sel(estimator=est)
        suffix = _residual_suffix(ds, est)
        lims = np.atleast_1d(ds["limiting_magnitude" + suffix].sel(estimator=est).values)
        at = ", ".join(f"{x:.2f}" for x in lims)
        ax.plot(
            m, ds["strehl" + suffix].sel(estimator=est), ls, color=colour, label=f"{label} ({at})"
        )
        if suffix:
            both = True
            ax.plot(m, lin, "-.", color=colour, lw=0.8)
    ax.set_ylabel("Strehl ratio at 589 nm (model)")
    ax.set_ylim(0, None)
    fr = ", ".join(f"{t:g}" for t in ds["threshold"].values)
    models = (
        "\nsolid: residual noise model (bounds: dotted, linear), dash-dot: linear" if both else ""
    )
    ax.set_title(
        f"{title}; legend: limiting magnitude at SR = {fr} × noise-free{models}", fontsize=9
    )


def _residual_suffix(ds: xr.Dataset, est: str) -> str:
    """``_residual_noise`` if the dataset has the residual noise model's SR of an estimator."""
    if "strehl_residual_noise" not in ds:
        return ""
    return (
        "_residual_noise"
        if np.isfinite(ds["strehl_residual_noise"].sel(estimator=est)).any()
        else ""
    )


def _design_magnitude_line(ax: Axes, ds: xr.Dataset) -> None:
    """The design magnitude (dashed), the magnitude axis label and the grid of a panel."""
    ax.axvline(ds.attrs["design_magnitude"], color="0.4", lw=0.7, ls="--")
    ax.set_xlabel("LGS magnitude")
    ax.grid(alpha=0.3)


def _loop_points(ax: Axes, loop: xr.Dataset) -> None:
    """The matched-filter SH's end-to-end SR and its model with the loop's noiseless residual."""
    colour = ESTIMATOR_STYLE["sh_matched_filter"][0]
    lm, sr = loop["magnitude"].values, loop["e2e_strehl"].values
    noiseless = np.exp(-loop.attrs["noiseless_residual"])
    ax.errorbar(
        lm,
        sr,
        yerr=sr * loop["e2e_noise_sem"].values,
        fmt="o",
        color=colour,
        ms=5,
        capsize=2,
        label=f"E2E, matched filter ({loop.attrs.get('n_screens', 1)} screens; noiseless E2E SR "
        f"{noiseless:.3f})",
    )
    ax.plot(
        lm,
        loop["model_strehl_own_noiseless"],
        "s",
        mfc="none",
        color=colour,
        ms=7,
        label="its model, with the loop's noiseless residual",
    )


def _panel_single_sr(
    ax: Axes,
    ds: xr.Dataset,
    shade: tuple[float, float] | None,
    loop: xr.Dataset | None,
) -> None:
    """SR of the single sensors' estimators, with the loop's E2E points if given."""
    single = [str(e) for e in ds["estimator"].values if not str(e).startswith("ltao_")]
    _sr_panel(ax, ds, single, shade, "single sensor")
    if loop is not None:
        _loop_points(ax, loop)
    ax.legend(fontsize=7, loc="lower left")
    _design_magnitude_line(ax, ds)
    dm = ds.attrs["design_magnitude"]
    ax.text(dm, 0.01, " design flux", rotation=90, fontsize=7, color="0.3", va="bottom")


def _panel_ltao_sr(ax: Axes, ds: xr.Dataset, shade: tuple[float, float] | None) -> None:
    """SR of the LTAO system's estimators."""
    ltao = [str(e) for e in ds["estimator"].values if str(e).startswith("ltao_")]
    _sr_panel(ax, ds, ltao, shade, f"LTAO, {int(ds['n_lgs'].max())} LGS")
    ax.legend(fontsize=7, loc="lower left")
    _design_magnitude_line(ax, ds)


def _panel_efficiency(ax: Axes, ds: xr.Dataset) -> None:
    """Each estimator's modal noise over its sensor's Cramér-Rao bound (LTAO dashed)."""
    names = [str(e) for e in ds["estimator"].values]
    m = ds["magnitude"].values
    for est in names:
        colour, ls, label = ESTIMATOR_STYLE[est.removeprefix("ltao_")]
        if est.startswith("ltao_"):
            ls, label = "--" if ls == "-" else ls, f"LTAO: {label}"
        ratio = ds["modal_noise"].sel(estimator=est) / ds["modal_noise"].sel(
            estimator=_bound_of(ds, est)
        )
        ax.plot(m, ratio, ls, color=colour, label=label, lw=1.0 if "ltao" in est else 1.5)
    _design_magnitude_line(ax, ds)
    ax.set_yscale("log")
    ticks = [t for t in (1, 1.2, 1.5, 2, 3, 5, 10, 20, 50) if t <= ax.get_ylim()[1]]
    ax.set_yticks(ticks, [f"{t:g}" for t in ticks])
    ax.minorticks_off()
    ax.set_ylabel("modal noise / Cramér-Rao bound of the sensor")
    has_ltao = any(e.startswith("ltao_") for e in names)
    ax.set_title(
        "efficiency, linear noise model (1 = the bound" + ("; dashed: LTAO)" if has_ltao else ")"),
        fontsize=9,
    )
    ax.legend(fontsize=6.5, loc="center right", ncol=2)


def _range_label(value: float, largest_tilt: float) -> str:
    """A linear range in arcsec; NaN (linear over every measured tilt) as beyond the largest."""
    return f"{value:.2f}″" if np.isfinite(value) else f"> {largest_tilt:.1f}″"


def _median_ranges(ds: xr.Dataset, centroider: object) -> list[str]:
    """A centroider's median linear range over the subapertures, x and y."""
    r = ds["linear_range"].sel(centroider=centroider).values
    m = np.median(np.where(np.isnan(r), np.inf, r), axis=0)  # a NaN range is beyond the largest
    return [_range_label(v, ds["tilt"].values[-1]) for v in m]


def _panel_linearity(ax: Axes, ds: xr.Dataset) -> None:
    """The WCoG's and matched filter's noiseless slope over tilt, most elongated subaperture."""
    tilt = ds["tilt"].values
    ax.axhspan(0.9, 1.1, color="0.88", label="±10 % of linear")
    k_el = int(ds.attrs["response_subaperture"])
    for c in ds["centroider"].values:
        for axis, ls in (("x", "-"), ("y", "--")):
            r = ds["response"].sel(centroider=c, axis=axis) / tilt
            rng = float(ds["linear_range"].sel(centroider=c, axis=axis)[k_el])
            at = _range_label(rng, tilt[-1])
            ax.plot(
                tilt, r, ls, color=CENTROIDER_STYLE[str(c)], label=f"{c}, {axis}: linear to {at}"
            )
    note = "; ".join(f"{c} {', '.join(_median_ranges(ds, c))}" for c in ds["centroider"].values)
    ax.set_xscale("log")
    ax.set_ylim(0, 1.4)
    ax.set_xlabel("tilt of the spot (arcsec)")
    ax.set_ylabel("slope / tilt (noiseless)")
    ax.set_title(
        "linear range, most elongated subaperture "
        f"({ds.attrs['response_subaperture_elongation_arcsec']:.1f}″ long)\n"
        f"median over subapertures (x, y): {note}",
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left")


def plot_estimators(
    ds: xr.Dataset,
    path: str,
    title: str,
    shade: tuple[float, float] | None = None,
    loop: xr.Dataset | None = None,
) -> None:
    """SR against magnitude per estimator of the single sensors (with ``loop``, the
    matched-filter SH's E2E points and its model with the loop's own noiseless residual) and,
    if the dataset has them, of the LTAO system; each estimator's modal noise over its sensor's
    Cramér-Rao bound; the WCoG's and matched filter's noiseless response to a tilt (most
    elongated subaperture)."""
    if any(str(e).startswith("ltao_") for e in ds["estimator"].values):
        fig, axes = plt.subplots(2, 2, figsize=(13, 9.5), layout="constrained")
        ax, ax_lt, ax_eff, ax_lin = axes.ravel()
    else:
        fig, axes = plt.subplots(1, 3, figsize=(17, 5.2), layout="constrained")
        (ax, ax_eff, ax_lin), ax_lt = axes, None
    _panel_single_sr(ax, ds, shade, loop)
    if ax_lt is not None:
        _panel_ltao_sr(ax_lt, ds, shade)
    _panel_efficiency(ax_eff, ds)
    _panel_linearity(ax_lin, ds)
    fig.suptitle(title, fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
