"""Figures of the pyramid-with-LGS stage and studies: ``fig_pwfs_lgs_model_convergence``,
``fig_pwfs_source_size``, and the note on a pyramid LGS model that other figures print."""

from __future__ import annotations

import matplotlib.pyplot as plt
import matplotlib.ticker
import numpy as np
import xarray as xr
from matplotlib.axes import Axes

PWFS_LGS_MODEL_SHORT = {
    "diffractive": "exact diffractive",
    "local_corrected": "local × c(f)",
    "local": "local, uncorrected",
}


def pwfs_lgs_model_note(ds: xr.Dataset) -> str:
    """One line on the model of a pyramid LGS sensitivity dataset and its measured error."""
    a = ds.attrs
    kind = a.get("lgs_model", "local")
    if kind == "diffractive":
        return (
            f"exact diffractive 3D-LGS model ({a.get('exact_method', '')}, "
            f"{a.get('exact_pupil_samples', '?')} pupil samples per pixel)"
        )
    if kind == "local_corrected" and "lgs_model_error_s_ron_mean_ratio" in a:
        worst = max(a["lgs_model_error_s_ron_max_abs"], a["lgs_model_error_s_gamma_max_abs"])
        return (
            f"local × c(f) from {a.get('correction_from')}; transfer error "
            f"({a.get('correction_tested_from')}→{a.get('correction_from')}): mean "
            f"{100 * a['lgs_model_error_s_ron_mean_ratio']:+.1f} % (s_RON), "
            f"{100 * a['lgs_model_error_s_gamma_mean_ratio']:+.1f} % (s_γ), "
            f"worst mode {100 * worst:.1f} %"
        )
    if kind == "local_corrected":
        return f"local × c(f) from {a.get('correction_from')} (transfer error not measured)"
    return "local geometric model, uncorrected (over-estimates: fig_pwfs_source_size)"


def _mode_labels(ds: xr.Dataset) -> list[str]:
    """Legend label of each mode of a convergence study: ``KL j`` or the Zernike's name."""
    kinds = ds["mode_kind"].values
    return [
        f"{k} {j}" if k == "KL" else str(k) for j, k in zip(ds["mode"].values, kinds, strict=True)
    ]


def _panel_i0(ax: Axes, ds: xr.Dataset) -> None:
    """Relative difference of the reference intensities I0 against the source size."""
    s = ds["source_size"].values
    ax.loglog(s, 100 * ds["i0_rel_diff"], "ko-", label="‖ΔI0‖/‖I0‖")
    ax.loglog(s, 100 * ds["i0_max_rel_diff"], "ks--", label="max|ΔI0| / max I0")
    ax.set_title("I0")
    ax.legend(fontsize=8)


def _panel_mode_differences(
    ax: Axes, ds: xr.Dataset, name: str, title: str, extrapolate: bool
) -> None:
    """One quantity's local − reference difference per mode against the source size, with the
    power-law fits extended to the pipeline's LGS (dotted) if ``extrapolate``."""
    s = ds["source_size"].values
    target = ds.attrs.get("target_source_size")
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, lab in enumerate(_mode_labels(ds)):
        c = colours[j % len(colours)]
        ax.loglog(s, 100 * np.abs(ds[name].values[:, j]), "o-", ms=3, color=c, label=lab)
        if extrapolate and target is not None and f"extrapolated_{name}" in ds:
            b = ds[f"fit_exponent_{name}"].values[j]
            x = np.array([ds.attrs["fit_from_lambda_over_d"], target])
            y = ds[f"extrapolated_{name}"].values[j] * (x / target) ** b
            ax.loglog(x, 100 * y, ":", color=c, lw=1)
    ax.set_title(title)


def _direct_points(ax: Axes, ds: xr.Dataset, direct: xr.Dataset, q: str) -> None:
    """The source-size study's local-model errors at the pipeline's sizes (black), and legend."""
    n_pix = int(ds.attrs["n_subapertures"])
    x = direct["fwhm_lambda_over_pixel"].values * n_pix
    lod = float(direct.attrs["lambda_over_pixel_arcsec"])
    err = direct[f"{q}_error_mean_ratio"].sel(model="local").values
    ax.loglog(
        x,
        100 * np.abs(err),
        "kD",
        ms=6,
        label=f"{direct.attrs['design']}: round, mean modes ≥ 4",
    )
    if f"{q}_error_mean_ratio_lgs" in direct:
        xl = float(direct.attrs["lgs_beam_fwhm_arcsec"]) / lod * n_pix
        e = float(direct[f"{q}_error_mean_ratio_lgs"].sel(model="local"))
        ax.loglog(
            [xl],
            [100 * abs(e)],
            "k*",
            ms=13,
            label=f"{direct.attrs['design']}: configured LGS",
        )
    ax.legend(fontsize=7)


def _format_source_size_axis(ax: Axes, target: float | None) -> None:
    """Labels, ticks and grid of a convergence panel, and the pipeline's LGS size marked."""
    ticks = [2, 3, 5, 10, 20] + ([round(target)] if target is not None else [])
    ax.set_xlabel("source size s [λ/D]")
    ax.set_ylabel("relative difference [%]")
    ax.grid(alpha=0.3, which="both")
    ax.set_xticks(ticks, [str(t) for t in ticks])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    if target is not None:
        ax.axvline(target, color="0.3", ls="--", lw=1)
        ax.text(
            target,
            ax.get_ylim()[1],
            " pipeline LGS",
            rotation=90,
            va="top",
            ha="right",
            fontsize=8,
        )


def _convergence_title(ds: xr.Dataset, direct: xr.Dataset | None) -> str:
    """Suptitle of the convergence figure: the design, and what the black or dotted marks are."""
    a = ds.attrs
    target = a.get("target_source_size")
    extra = ""
    if direct is not None:
        extra = (
            f"\nblack: measured directly at the pipeline's sizes on the {direct.attrs['design']} "
            f"design ({direct.attrs['diameter_m']:g} m, {direct.attrs['n_subapertures']}×"
            f"{direct.attrs['n_subapertures']}), placed at the same source size in λ/d_pix "
            "(fig_pwfs_source_size)"
        )
    elif target is not None:
        med = 100 * np.median(ds["extrapolated_s_gamma_rel_diff"].values)
        worst = 100 * np.max(ds["extrapolated_s_gamma_rel_diff"].values)
        extra = (
            f"\ndotted: power-law fits extended to the pipeline's LGS "
            f"({a['target_lambda_over_pixel']:.1f} λ/d_pix = {target:.0f} λ/D here): "
            f"|Δs_γ| median {med:.1f} %, worst {worst:.1f} %"
        )
    return (
        f"Pyramid + 3D LGS: local geometric model vs diffractive reference "
        f"(D = {a['diameter_m']:g} m, {a['n_subapertures']}×{a['n_subapertures']} px, "
        f"unmodulated, padding {a['padding']:g}; s = beam FWHM = elongation seen from ρ = D){extra}"
    )


def plot_pwfs_convergence(ds: xr.Dataset, path: str, direct: xr.Dataset | None = None) -> None:
    """fig_pwfs_lgs_model_convergence: local − reference pyramid model against the source size,
    log-log, with direct measurements at the pipeline's sizes from the ``pwfs_source_size``
    study (``direct``: round sources and the configured LGS, mean over modes ≥ 4, placed at the
    same source size in λ per pupil pixel), or else the power-law fits extended to the
    pipeline's LGS."""
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.4), layout="constrained")
    _panel_i0(axes[0], ds)
    for name, ax, title in (
        ("im_rel_diff", axes[1], "IM columns ‖D_loc − D_ref‖/‖D_ref‖"),
        ("s_ron_rel_diff", axes[2], "|s_RON local / reference − 1|"),
        ("s_gamma_rel_diff", axes[3], "|s_γ local / reference − 1|"),
    ):
        _panel_mode_differences(ax, ds, name, title, extrapolate=direct is None)
    if direct is not None:
        for ax, q in ((axes[2], "s_ron"), (axes[3], "s_gamma")):
            _direct_points(ax, ds, direct, q)
    axes[1].legend(fontsize=7, ncol=2)
    for ax in axes:
        _format_source_size_axis(ax, ds.attrs.get("target_source_size"))
    fig.suptitle(_convergence_title(ds, direct), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


MODEL_STYLE = {
    "local": ("tab:red", "local geometric"),
    "convolutional": ("tab:purple", "convolutional (paper's route)"),
    "local_corrected": ("tab:orange", "local, corrected"),
}


def _fast_models(ds: xr.Dataset) -> list[str]:
    """The models of a source-size study other than the exact diffractive one."""
    return [str(m) for m in ds["model"].values if str(m) != "diffractive"]


def _round_colour(j: int, n: int) -> tuple[float, float, float, float]:
    """Colour of the j-th of n round sources (viridis, its yellow end left out)."""
    return plt.get_cmap("viridis")(j / max(n - 1, 1) * 0.85)


def _lgs_mode_ratios(ax: Axes, ds: xr.Dataset, q: str) -> None:
    """The configured LGS's fast-model / exact ratio per mode: local solid, others dashed."""
    mode = ds["mode"].values
    exact = ds[f"{q}_lgs"].sel(model="diffractive").values
    r = ds[f"{q}_lgs"].sel(model="local").values / exact
    ax.plot(mode, r, color="k", lw=1.8, label="configured LGS (local)")
    for m in _fast_models(ds):
        if m == "local":
            continue
        c, lab = MODEL_STYLE.get(m, ("0.5", m))
        r = ds[f"{q}_lgs"].sel(model=m).values / exact
        ax.plot(mode, r, color=c, lw=1.8, ls="--", label=f"configured LGS ({lab})")


def _panel_mode_ratios(ax: Axes, ds: xr.Dataset, q: str, name: str) -> None:
    """One sensitivity's fast model over the exact diffractive one, per mode, for each round
    source (local model) and the configured LGS."""
    first = int(ds.attrs["first_controlled_mode"])
    mode = ds["mode"].values
    fwhm = ds["fwhm_arcsec"].values
    exact = ds[q].sel(model="diffractive")
    for j, f in enumerate(fwhm):
        r = ds[q].sel(model="local").values[j] / exact.values[j]
        ax.plot(mode, r, color=_round_colour(j, fwhm.size), lw=1, label=f"round {f:g}″ (local)")
    if "s_ron_lgs" in ds:
        _lgs_mode_ratios(ax, ds, q)
    ax.axhline(1, color="0.3", lw=0.8)
    ax.axhspan(0.9, 1.1, color="0.85", zorder=0, label="±10 %")
    ax.axvline(first - 0.5, color="0.5", ls=":", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    lo, hi = ax.get_ylim()
    ticks = [t for t in (0.7, 0.8, 0.9, 1, 1.1, 1.25, 1.5, 2, 3, 4, 5) if lo <= t <= hi]
    ax.set_yticks(ticks, [f"{t:g}" for t in ticks])
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("mode (1–3: tip, tilt, focus; then KL)")
    ax.set_ylabel(f"{name} model / {name} exact")
    ax.set_title(f"{name}: fast model over exact diffractive, per mode")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)


def _panel_mean_errors(ax: Axes, ds: xr.Dataset) -> None:
    """Each fast model's mean and summed-noise errors over the controlled modes against the
    source FWHM (λ per pupil pixel below, arcsec on top), the configured LGS as open rings."""
    a = ds.attrs
    has_lgs = "s_ron_lgs" in ds
    x = ds["fwhm_lambda_over_pixel"].values
    lod = float(a["lambda_over_pixel_arcsec"])
    for m in _fast_models(ds):
        c, lab = MODEL_STYLE.get(m, ("0.5", m))
        for q, mk, qn in (("s_ron", "o", "s_RON"), ("s_gamma", "s", "s_γ")):
            y = 100 * ds[f"{q}_error_mean_ratio"].sel(model=m).values
            ax.plot(x, y, mk + "-", color=c, ms=5, label=f"{lab}: mean {qn} error")
            yn = 100 * ds[f"{q}_error_noise"].sel(model=m).values
            ax.plot(
                x, yn, mk + ":", color=c, ms=4, mfc="none", label=f"{lab}: noise-sum {qn} error"
            )
            if has_lgs:
                xl = float(a["lgs_beam_fwhm_arcsec"]) / lod
                ax.plot(
                    xl,
                    100 * float(ds[f"{q}_error_mean_ratio_lgs"].sel(model=m)),
                    mk,
                    color=c,
                    ms=10,
                    mfc="none",
                    mew=2,
                )
    if has_lgs:
        ax.plot([], [], "ko", ms=10, mfc="none", mew=2, label="configured LGS (at its beam FWHM)")
    ax.axhspan(-3, 3, color="0.85", zorder=0, label="±3 %")
    ax.axhline(0, color="0.3", lw=0.8)
    ax.set_yscale("symlog", linthresh=3, linscale=0.6)
    lo, hi = ax.get_ylim()
    ticks = [t for t in (-30, -10, -3, 0, 3, 10, 30, 100, 300) if lo <= t <= hi]
    ax.set_yticks(ticks, [f"{t:g}" for t in ticks])
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xscale("log")
    ax.set_xlabel("source FWHM [λ / pupil pixel]")
    ax.set_ylabel(f"error over modes ≥ {int(a['first_controlled_mode'])} [%]")
    ax.set_title("mean error (solid) and error of the summed noise Σ1/s² (dotted)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    sec = ax.secondary_xaxis("top", functions=(lambda v: v * lod, lambda v: v / lod))
    sec.set_xlabel("source FWHM [arcsec]")


def _panel_sampling_check(ax: Axes, ds: xr.Dataset) -> None:
    """Change of the exact model's interaction matrix with a finer pupil grid, per mode."""
    cm = ds["check_mode"].values
    fwhm = ds["fwhm_arcsec"].values
    for j, f in enumerate(fwhm):
        ax.plot(
            cm,
            100 * ds["exact_im_sampling_change"].values[j],
            "o-",
            color=_round_colour(j, fwhm.size),
            ms=3,
            lw=1,
            label=f"round {f:g}″: {int(ds['exact_pupil_samples'].values[j])} → {int(ds['exact_pupil_samples_check'].values[j])} px/pixel",
        )
    if "s_ron_lgs" in ds:
        ax.plot(
            cm,
            100 * ds["exact_im_sampling_change_lgs"].values,
            "ko-",
            ms=3,
            lw=1.8,
            label=f"configured LGS: {int(ds['exact_pupil_samples_lgs'])} → {int(ds['exact_pupil_samples_check_lgs'])} px/pixel",
        )
    ax.set_xscale("log")
    ax.set_xlabel("mode")
    ax.set_ylabel("‖D_finer − D‖ / ‖D‖ [%]")
    ax.set_title("exact model: IM change with a finer pupil grid")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)


def plot_pwfs_source_size(ds: xr.Dataset, path: str) -> None:
    """fig_pwfs_source_size: fast pyramid models over the exact diffractive one, per mode and
    against the source size, for round Gaussian sources and the configured LGS."""
    a = ds.attrs
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), layout="constrained")
    _panel_mode_ratios(axes[0, 0], ds, "s_ron", "s_RON")
    _panel_mode_ratios(axes[0, 1], ds, "s_gamma", "s_γ")
    _panel_mean_errors(axes[1, 0], ds)
    _panel_sampling_check(axes[1, 1], ds)
    fig.suptitle(
        f"Pyramid + LGS, fast models against the exact diffractive model: {a['design']} design "
        f"(D = {a['diameter_m']:g} m, {a['n_subapertures']}×{a['n_subapertures']} pixels, "
        f"unmodulated; local model with {a['local_pupil_samples']} samples per pixel)",
        fontsize=11,
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)
