"""Figures of the pyramid-with-LGS studies (the backend is the caller's: scripts set it, or
``MPLBACKEND``)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import matplotlib.ticker
import xarray as xr

MODEL_STYLE = {
    "local": ("tab:red", "local geometric"),
    "convolutional": ("tab:purple", "convolutional (paper's route)"),
    "local_corrected": ("tab:orange", "local, corrected"),
}


def plot_pwfs_source_size(ds: xr.Dataset, path: str) -> None:
    """fig_pwfs_source_size: fast pyramid models over the exact diffractive one, per mode and
    against the source size, for round Gaussian sources and the configured LGS."""
    a = ds.attrs
    first = int(a["first_controlled_mode"])
    mode = ds["mode"].values
    fwhm = ds["fwhm_arcsec"].values
    models = [str(m) for m in ds["model"].values if str(m) != "diffractive"]
    has_lgs = "s_ron_lgs" in ds
    fig, axes = plt.subplots(2, 2, figsize=(13, 8.5), layout="constrained")
    cmap = plt.get_cmap("viridis")
    for ax, q, name in ((axes[0, 0], "s_ron", "s_RON"), (axes[0, 1], "s_gamma", "s_γ")):
        exact = ds[q].sel(model="diffractive")
        for j, f in enumerate(fwhm):
            c = cmap(j / max(fwhm.size - 1, 1) * 0.85)
            r = ds[q].sel(model="local").values[j] / exact.values[j]
            ax.plot(mode, r, color=c, lw=1, label=f"round {f:g}″ (local)")
        if has_lgs:
            r = (
                ds[f"{q}_lgs"].sel(model="local").values
                / ds[f"{q}_lgs"].sel(model="diffractive").values
            )
            ax.plot(mode, r, color="k", lw=1.8, label="configured LGS (local)")
            for m in models:
                if m == "local":
                    continue
                c, lab = MODEL_STYLE.get(m, ("0.5", m))
                r = (
                    ds[f"{q}_lgs"].sel(model=m).values
                    / ds[f"{q}_lgs"].sel(model="diffractive").values
                )
                ax.plot(mode, r, color=c, lw=1.8, ls="--", label=f"configured LGS ({lab})")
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
    ax = axes[1, 0]
    x = ds["fwhm_lambda_over_pixel"].values
    lod = float(a["lambda_over_pixel_arcsec"])
    for m in models:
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
    ax.set_ylabel(f"error over modes ≥ {first} [%]")
    ax.set_title("mean error (solid) and error of the summed noise Σ1/s² (dotted)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    sec = ax.secondary_xaxis("top", functions=(lambda v: v * lod, lambda v: v / lod))
    sec.set_xlabel("source FWHM [arcsec]")
    ax = axes[1, 1]
    cm = ds["check_mode"].values
    for j, f in enumerate(fwhm):
        c = cmap(j / max(fwhm.size - 1, 1) * 0.85)
        ax.plot(
            cm,
            100 * ds["exact_im_sampling_change"].values[j],
            "o-",
            color=c,
            ms=3,
            lw=1,
            label=f"round {f:g}″: {int(ds['exact_pupil_samples'].values[j])} → {int(ds['exact_pupil_samples_check'].values[j])} px/pixel",
        )
    if has_lgs:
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
    fig.suptitle(
        f"Pyramid + LGS, fast models against the exact diffractive model: {a['design']} design "
        f"(D = {a['diameter_m']:g} m, {a['n_subapertures']}×{a['n_subapertures']} pixels, "
        f"unmodulated; local model with {a['local_pupil_samples']} samples per pixel)",
        fontsize=11,
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)
