"""Figures of the App. A single-spot studies: ``fig_SH_DL_test``, ``fig_SH_gauss_test`` and
``fig_SH_DL_conv_gauss_test``."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.ticker import FuncFormatter, NullFormatter

_NICE = np.array([1, 1.5, 2, 3, 4, 5, 6, 8])
_RATIO_LIMITS = (0.75, 1.25)
_MC_STYLES = {"x": ("o", "C0", 0.985), "y": ("s", "C2", 1.015)}
"""Centroid axis → (marker, colour, sideways nudge) of its Monte Carlo points (y nudged to be
seen)."""


def _nice_ticks(lo: float, hi: float) -> np.ndarray:
    """1-1.5-2-3-4-5-6-8 × 10^k ticks within [lo, hi]."""
    k = np.arange(np.floor(np.log10(lo)) - 1, np.ceil(np.log10(hi)) + 1)
    t = (_NICE[None, :] * 10.0 ** k[:, None]).ravel()
    t = t[(t >= lo * (1 - 1e-9)) & (t <= hi * (1 + 1e-9))]
    return (
        t
        if t.size <= 10
        else t[np.isin(np.round(t / 10 ** np.floor(np.log10(t)), 6), [1, 2, 3, 5])]
    )


def _minor_label(v: float, _pos: object) -> str:
    """Label the 2 and 5 minor ticks of a log axis."""
    mantissa = round(v / 10 ** np.floor(np.log10(v)), 6)
    return f"{v:g}" if mantissa in (2.0, 5.0) else ""


def _theory_label(coord: str, attrs: dict) -> str:
    """Legend label of the theory curve of a study."""
    if coord == "fov_lambda_over_d":
        return r"theory $2W/n_{ph}$ (Eq. A.8)"
    gauss = r"\frac{\pi^2}{2\ln 2}\frac{(N_T/N_{samp})^2}{n_{ph}}"
    if "fov_lambda_over_d" in attrs:
        return r"theory $2W/n_{ph} + " + gauss + "$ (App. B)"
    return r"theory $" + gauss + "$"


class _Abscissa(NamedTuple):
    """What a study varies: its coordinate, axis label, conversion to pixels, top label, unit."""

    coord: str
    label: str
    to_pix: tuple[Callable[[Any], Any], Callable[[Any], Any]]
    top_label: str
    unit: str


def _abscissa(ds: xr.Dataset) -> _Abscissa:
    """The abscissa of a study: field of view in λ/d, or FWHM of the spot or object."""
    a = ds.attrs
    pixel, lod = a["pixel_scale_arcsec"], a["lambda_over_d_arcsec"]
    if "fov_lambda_over_d" in ds.coords:
        return _Abscissa(
            "fov_lambda_over_d",
            r"field of view of the subaperture $W$ [$\lambda/d$]",
            (lambda w: w * lod / pixel, lambda n: n * pixel / lod),
            "field of view",
            " λ/d",
        )
    what = "object" if "fov_lambda_over_d" in a else "spot"
    return _Abscissa(
        "fwhm_arcsec",
        f"FWHM of the Gaussian {what} [arcsec]",
        (lambda f: f / pixel, lambda n: n * pixel),
        "FWHM",
        "″",
    )


def _mc_style(axis: str) -> dict:
    """Errorbar style of the Monte Carlo points of a centroid axis."""
    marker, colour, _ = _MC_STYLES[axis]
    kw = {"fmt": marker, "color": colour, "ms": 4.5, "capsize": 2, "lw": 1, "zorder": 3}
    kw["mfc"] = "white" if axis == "y" else colour
    return kw


def _shade_cropped_spots(ax: Axes, axr: Axes, ds: xr.Dataset, coord: str) -> None:
    """Grey band, in both panels, where the spot's FWHM exceeds a quarter of the field."""
    a, x = ds.attrs, ds[coord].values
    if coord == "fwhm_arcsec" and "fov_arcsec" in a and x.max() > a["fov_arcsec"] / 4:
        for a_ in (ax, axr):
            a_.axvspan(a["fov_arcsec"] / 4, x.max() * 1.1, color="0.92", zorder=0)
        ax.text(
            a["fov_arcsec"] / 4 * 1.04,
            0.04,
            "FWHM > FoV/4:\nthe field crops the spot",
            transform=ax.get_xaxis_transform(),
            fontsize=7.5,
            color="0.35",
        )


def _panel_variances(ax: Axes, ds: xr.Dataset, coord: str) -> None:
    """Top panel: model, theory and Monte Carlo centroid variances."""
    x = ds[coord].values
    ax.plot(
        x,
        ds["variance_model"].sel(axis="x").values,
        "-",
        color="C1",
        lw=3,
        alpha=0.75,
        label=r"model $M\,\mathrm{diag}(I_0)\,M^t/N_{ph}$",
    )
    ax.plot(
        x,
        ds["variance_theory"].values,
        "-",
        color="C3",
        lw=1.3,
        label=_theory_label(coord, ds.attrs),
    )
    ax.plot(
        x,
        ds["variance_theory_pixelised"].values,
        ":",
        color="C3",
        lw=1.5,
        label=r"theory + pixel term $\pi^2/(3N_{samp}^2 n_{ph})$",
    )
    for axis, (_, _, nudge) in _MC_STYLES.items():
        v = ds["variance_mc"].sel(axis=axis).values
        e = ds["variance_mc_stderr"].sel(axis=axis).values
        label = f"Monte Carlo, {axis} centroid (±1σ)"
        ax.errorbar(x * nudge, v, yerr=e, label=label, **_mc_style(axis))


def _panel_ratios(axr: Axes, ds: xr.Dataset, coord: str, unit: str) -> None:
    """Bottom panel: theory and Monte Carlo over the model, within the ratio limits."""
    x = ds[coord].values
    model = ds["variance_model"].sel(axis="x").values
    theory = ds["variance_theory"].values
    theory_pix = ds["variance_theory_pixelised"].values
    axr.axhline(1.0, color="C1", lw=3, alpha=0.75)
    axr.plot(x, theory / model, "-", color="C3", lw=1.3, label="theory / model")
    axr.plot(x, theory_pix / model, ":", color="C3", lw=1.5, label="(theory + pixel term) / model")
    for axis, (_, _, nudge) in _MC_STYLES.items():
        v = ds["variance_mc"].sel(axis=axis).values
        e = ds["variance_mc_stderr"].sel(axis=axis).values
        m = ds["variance_model"].sel(axis=axis).values
        axr.errorbar(x * nudge, v / m, yerr=e / m, **_mc_style(axis))
    nl = ds["variance_mc_nonlinear"].sel(axis="x").values
    axr.plot(
        x,
        nl / model,
        "+",
        color="0.3",
        ms=6,
        zorder=4,
        label="Monte Carlo, true CoG (÷ frame flux), x",
    )
    _annotate_off_scale_theory(axr, x, theory / model, unit)
    axr.set_ylim(*_RATIO_LIMITS)


def _annotate_off_scale_theory(axr: Axes, x: np.ndarray, ratio: np.ndarray, unit: str) -> None:
    """Arrow to the theory / model ratio beyond the panel's limits, with its value."""
    lo, hi = _RATIO_LIMITS
    out = np.flatnonzero((ratio > hi) | (ratio < lo))
    if out.size:
        i = out[-1] if ratio[out[-1]] > hi else out[0]
        r = ratio[i]
        axr.annotate(
            f"theory / model = {r:.2f} at {x[i]:g}{unit} (off scale)",
            xy=(x[i], hi if r > hi else lo),
            xytext=(0.03, 0.95 if r > hi else 0.05),
            textcoords="axes fraction",
            va="top" if r > hi else "bottom",
            fontsize=7.5,
            color="C3",
            arrowprops={"arrowstyle": "->", "color": "C3", "lw": 0.8},
        )


def _format_axes(ax: Axes, axr: Axes, ds: xr.Dataset, abscissa: _Abscissa) -> None:
    """Log scales, ticks, limits, the pixel axis on top, axis labels and grids of both panels."""
    x = ds[abscissa.coord].values
    pixel = ds.attrs["pixel_scale_arcsec"]
    to_pix = abscissa.to_pix
    ax.set_xscale("log")
    ax.set_yscale("log")
    g = FuncFormatter(lambda v, _: f"{v:g}")
    xt = _nice_ticks(x.min(), x.max())
    axr.set_xticks(xt)
    axr.xaxis.set_major_formatter(g)
    axr.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_major_formatter(g)
    ax.yaxis.set_minor_formatter(FuncFormatter(_minor_label))
    ax.tick_params(axis="y", which="minor", labelsize=7)
    ax.set_xlim(x.min() / 1.1, x.max() * 1.1)
    sec = ax.secondary_xaxis("top", functions=to_pix)
    lo_p, hi_p = to_pix[0](x.min()), to_pix[0](x.max())
    sec.set_xticks(_nice_ticks(lo_p, hi_p))
    sec.xaxis.set_major_formatter(g)
    sec.xaxis.set_minor_formatter(NullFormatter())
    sec.set_xlabel(f"{abscissa.top_label} [pixels of {pixel:.3g}″]", fontsize=9)
    ax.set_ylabel(r"centroid variance $\sigma^2_\gamma$ [rad$^2$]")
    axr.set_ylabel("ratio to the model")
    axr.set_xlabel(abscissa.label)
    for a_ in (ax, axr):
        a_.grid(True, which="major", alpha=0.35)


def _legends(ax: Axes, axr: Axes, coord: str) -> None:
    """Legends of the variance and ratio panels."""
    ax.legend(fontsize=7.5, loc="upper left", framealpha=0.9)
    axr.legend(
        fontsize=7,
        loc="lower right" if coord == "fwhm_arcsec" else "upper right",
        framealpha=0.9,
        ncol=1,
    )


def _conditions(attrs: dict) -> str:
    """Title of the variance panel: the centroider, photons, frames, optics and field."""
    a = attrs
    pixel, lod = a["pixel_scale_arcsec"], a["lambda_over_d_arcsec"]
    field = ""
    if "fov_arcsec" in a:
        field = f", field of view {a['fov_arcsec']:.3g}″"
        if "fov_lambda_over_d" in a:
            field += f" = {a['fov_lambda_over_d']:.3g} λ/d"
    return (
        f"CoG (uniform weights, linear: noiseless denominator), photon noise only, "
        f"{a['n_photons']:g} photons\nper subaperture and frame, {a['n_draws']:,} frames per point; "
        f"d = {a['subaperture_diameter_m']:g} m, λ = {a['wavelength_m'] * 1e9:.0f} nm, "
        f"λ/d = {lod:.3g}″\npixel {pixel:.3g}″ ({lod / pixel:.3g} per λ/d){field}; "
        "variance as phase difference across d"
    )


def plot_single_spot(ds: xr.Dataset, path: str, title: str) -> None:
    """Figure of one study: Monte Carlo (markers, ±1 standard error), model and theory.

    Top: variances (log-log), detector pixels on the upper axis. Bottom: the same divided by the
    model, where a per-cent disagreement is visible (theory beyond the panel is annotated).

    Parameters
    ----------
    ds : xarray.Dataset
        Output of :func:`lgswfs.stages.appendix_a.dl_fov_study`,
        :func:`~lgswfs.stages.appendix_a.gaussian_fwhm_study` or
        :func:`~lgswfs.stages.appendix_a.dl_convolved_gaussian_study`.
    path : str
        Output image file (PNG).
    title : str
        Figure title.
    """
    abscissa = _abscissa(ds)
    fig, (ax, axr) = plt.subplots(
        2, 1, figsize=(6.4, 6.8), sharex=True, height_ratios=(2.2, 1), layout="constrained"
    )
    _shade_cropped_spots(ax, axr, ds, abscissa.coord)
    _panel_variances(ax, ds, abscissa.coord)
    _panel_ratios(axr, ds, abscissa.coord, abscissa.unit)
    _format_axes(ax, axr, ds, abscissa)
    _legends(ax, axr, abscissa.coord)
    fig.suptitle(title, fontsize=10.5)
    ax.set_title(_conditions(ds.attrs), fontsize=7.8)
    fig.savefig(path, dpi=130)
    plt.close(fig)
