"""Figures of the App. A single-spot studies: ``fig_SH_DL_test``, ``fig_SH_gauss_test`` and
``fig_SH_DL_conv_gauss_test``."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from matplotlib.ticker import FuncFormatter, NullFormatter

_NICE = np.array([1, 1.5, 2, 3, 4, 5, 6, 8])
_RATIO_LIMITS = (0.75, 1.25)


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
    if coord == "fov_lambda_over_d":
        return r"theory $2W/n_{ph}$ (Eq. A.8)"
    gauss = r"\frac{\pi^2}{2\ln 2}\frac{(N_T/N_{samp})^2}{n_{ph}}"
    if "fov_lambda_over_d" in attrs:
        return r"theory $2W/n_{ph} + " + gauss + "$ (App. B)"
    return r"theory $" + gauss + "$"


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
    coord = "fov_lambda_over_d" if "fov_lambda_over_d" in ds.coords else "fwhm_arcsec"
    x = ds[coord].values
    a = ds.attrs
    pixel, lod = a["pixel_scale_arcsec"], a["lambda_over_d_arcsec"]
    if coord == "fov_lambda_over_d":
        xlabel = r"field of view of the subaperture $W$ [$\lambda/d$]"
        to_pix = (lambda w: w * lod / pixel, lambda n: n * pixel / lod)
        top_label = "field of view"
        unit = " λ/d"
    else:
        what = "object" if "fov_lambda_over_d" in a else "spot"
        xlabel = f"FWHM of the Gaussian {what} [arcsec]"
        to_pix = (lambda f: f / pixel, lambda n: n * pixel)
        top_label = "FWHM"
        unit = "″"
    model = ds["variance_model"].sel(axis="x").values
    theory = ds["variance_theory"].values
    theory_pix = ds["variance_theory_pixelised"].values
    fig, (ax, axr) = plt.subplots(
        2, 1, figsize=(6.4, 6.8), sharex=True, height_ratios=(2.2, 1), layout="constrained"
    )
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
    ax.plot(
        x,
        model,
        "-",
        color="C1",
        lw=3,
        alpha=0.75,
        label=r"model $M\,\mathrm{diag}(I_0)\,M^t/N_{ph}$",
    )
    ax.plot(x, theory, "-", color="C3", lw=1.3, label=_theory_label(coord, a))
    ax.plot(
        x,
        theory_pix,
        ":",
        color="C3",
        lw=1.5,
        label=r"theory + pixel term $\pi^2/(3N_{samp}^2 n_{ph})$",
    )
    axr.axhline(1.0, color="C1", lw=3, alpha=0.75)
    axr.plot(x, theory / model, "-", color="C3", lw=1.3, label="theory / model")
    axr.plot(x, theory_pix / model, ":", color="C3", lw=1.5, label="(theory + pixel term) / model")
    styles = {"x": ("o", "C0", 0.985), "y": ("s", "C2", 1.015)}  # y nudged sideways to be seen
    for axis, (marker, colour, nudge) in styles.items():
        v = ds["variance_mc"].sel(axis=axis).values
        e = ds["variance_mc_stderr"].sel(axis=axis).values
        m = ds["variance_model"].sel(axis=axis).values
        kw = {"fmt": marker, "color": colour, "ms": 4.5, "capsize": 2, "lw": 1, "zorder": 3}
        kw["mfc"] = "white" if axis == "y" else colour
        ax.errorbar(x * nudge, v, yerr=e, label=f"Monte Carlo, {axis} centroid (±1σ)", **kw)
        axr.errorbar(x * nudge, v / m, yerr=e / m, **kw)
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
    lo, hi = _RATIO_LIMITS
    out = np.flatnonzero((theory / model > hi) | (theory / model < lo))
    if out.size:
        i = out[-1] if theory[out[-1]] / model[out[-1]] > hi else out[0]
        r = theory[i] / model[i]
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
    axr.set_ylim(lo, hi)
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
    sec.set_xlabel(f"{top_label} [pixels of {pixel:.3g}″]", fontsize=9)
    ax.set_ylabel(r"centroid variance $\sigma^2_\gamma$ [rad$^2$]")
    axr.set_ylabel("ratio to the model")
    axr.set_xlabel(xlabel)
    for a_ in (ax, axr):
        a_.grid(True, which="major", alpha=0.35)
    ax.legend(fontsize=7.5, loc="upper left", framealpha=0.9)
    axr.legend(
        fontsize=7,
        loc="lower right" if coord == "fwhm_arcsec" else "upper right",
        framealpha=0.9,
        ncol=1,
    )
    field = ""
    if "fov_arcsec" in a:
        field = f", field of view {a['fov_arcsec']:.3g}″"
        if "fov_lambda_over_d" in a:
            field += f" = {a['fov_lambda_over_d']:.3g} λ/d"
    fig.suptitle(title, fontsize=10.5)
    ax.set_title(
        f"CoG (uniform weights, linear: noiseless denominator), photon noise only, "
        f"{a['n_photons']:g} photons\nper subaperture and frame, {a['n_draws']:,} frames per point; "
        f"d = {a['subaperture_diameter_m']:g} m, λ = {a['wavelength_m'] * 1e9:.0f} nm, "
        f"λ/d = {lod:.3g}″\npixel {pixel:.3g}″ ({lod / pixel:.3g} per λ/d){field}; "
        "variance as phase difference across d",
        fontsize=7.8,
    )
    fig.savefig(path, dpi=130)
    plt.close(fig)
