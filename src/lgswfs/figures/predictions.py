"""Figures of the predictions stage: ``fig_CL_{prediction}`` (e.g. ``fig_CL_40m``)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ._common import CL_STYLE


def plot_prediction(
    ds: xr.Dataset,
    path: str,
    title: str,
    shade: tuple[float, float] | None = None,
    note: str | None = None,
) -> None:
    """fig_CL_40m: model SR against magnitude (photon + RON: solid with the residual noise
    model where the dataset has it, dash-dotted with the linear model; dashed: photon only, the
    linear model), limiting magnitudes marked (of the residual model when present), the
    expected LGS return shaded; ``note`` (e.g. the pyramid-LGS model and its measured error)
    under the axes."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5 if note else 4.2), layout="constrained")
    if note:
        fig.text(0.01, 0.005, note, fontsize=6.5, va="bottom")
        fig.get_layout_engine().set(rect=(0, 0.05, 1, 0.95))
    m = ds["magnitude"].values
    if shade is not None:
        ax.axvspan(*shade, color="gold", alpha=0.3, label="expected LGS return")
    residual = "model_strehl_residual_noise" in ds
    for i, case in enumerate(ds["case"].values):
        colour, label = CL_STYLE[case]
        lims = np.atleast_1d(ds["limiting_magnitude"][i].values)
        at = ", ".join(f"{x:.1f}" for x in lims)
        if residual:
            lims = np.atleast_1d(ds["limiting_magnitude_residual_noise"][i].values)
            at_res = ", ".join(f"{x:.1f}" for x in lims)
            ax.plot(
                m,
                ds["model_strehl_residual_noise"][i],
                "-",
                color=colour,
                label=f"{label}: residual noise model (limit {at_res})",
            )
        lim = float(lims[0])
        ax.plot(
            m,
            ds["model_strehl"][i],
            "-." if residual else "-",
            color=colour,
            lw=1.0 if residual else 1.5,
            label=f"{label}: {'linear model, ' if residual else ''}photon + RON (limit {at})",
        )
        ax.plot(m, ds["model_strehl_photon"][i], "--", color=colour, label=f"{label}: photon only")
        if np.isfinite(lim):
            ax.axvline(lim, color=colour, lw=0.6, ls=":")
    ax.set_xlabel("guide-star magnitude")
    ax.set_ylabel("Strehl ratio at 589 nm")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    if "threshold" in ds.coords:
        fr = ", ".join(f"{t:g}" for t in ds["threshold"].values)
        title = f"{title}\nlimits: SR = {fr} × noise-free (dotted: the first)"
    ax.set_title(title, fontsize=10)
    ax.legend(fontsize=7, loc="lower left")
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_prediction_loops(summaries: list[xr.Dataset], prediction: xr.Dataset, path: str) -> None:
    """fig_CL_40m_loops: the E2E loops on the prediction's telescope against its noise models.

    Left: each case's loop noise (rad²; mean over the screens with its standard error, each
    screen's as small dots) and the prediction's linear (dashed) and residual (solid) model
    noise on its grid, ln 2 (the limit at SR half) dotted. Right: loops over model per noise
    model, 1 ± 5 % shaded.
    """
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 4.2), layout="constrained")
    grid = prediction["magnitude"].values
    fa = float(prediction.attrs["fit_alias"])
    for s in summaries:
        case = str(s.attrs["case"])
        colour, label = CL_STYLE[case]
        p = prediction.sel(case=case)
        linear = -np.log(p["model_strehl"].values) - fa
        ax.semilogy(grid, linear, "--", color=colour, lw=1, label=f"{label}: linear model")
        if "model_noise_residual" in p:
            ax.semilogy(
                grid, p["model_noise_residual"], "-", color=colour, label=f"{label}: residual model"
            )
        m = s["magnitude"].values
        for k in range(s.sizes["screen"]):
            ax.plot(m, s["e2e_noise"][k], ".", color=colour, ms=3, alpha=0.5)
        lim, err = float(s["e2e_limiting_magnitude"]), float(s["e2e_limiting_magnitude_err"])
        at = f"{lim:.2f} ± {err:.2f}" if np.isfinite(lim) else "not bracketed"
        model_lims = s["model_limiting_magnitude"].values
        ax.errorbar(
            m,
            s["e2e_noise_mean"],
            s["e2e_noise_sem"],
            fmt="o",
            color=colour,
            capsize=3,
            label=(
                f"{label}: loops, {s.sizes['screen']} screens (limit {at};\n"
                f"models {model_lims[1]:.2f}, linear {model_lims[0]:.2f}; noiseless "
                f"{s.attrs['noiseless_residual_mean']:.2f} ± "
                f"{s.attrs['noiseless_residual_sem_screens']:.2f} rad²)"
            ),
        )
        for k, (name, marker) in enumerate(zip(s["noise_model"].values, ("s", "o"), strict=True)):
            bx.errorbar(
                m + (k - 0.5) * 0.06,
                s["e2e_over_model"][k],
                s["e2e_over_model_sem"][k],
                fmt=marker,
                mfc="none" if name == "linear" else colour,
                color=colour,
                capsize=3,
                label=(
                    f"{label}: over the {name} model (pooled "
                    f"{float(s['e2e_over_model_pooled'][k]):.3f} ± "
                    f"{float(s['e2e_over_model_pooled_sem'][k]):.3f})"
                ),
            )
    ax.axhline(np.log(2), color="k", lw=0.6, ls=":", label="ln 2: SR at half its noise-free value")
    m_all = np.concatenate([s["magnitude"].values for s in summaries])
    ax.set_xlim(m_all.min() - 1, m_all.max() + 0.5)
    ax.set_ylim(1e-2, 30)
    ax.set_xlabel("guide-star magnitude")
    ax.set_ylabel("noise contribution to the residual, rad² at 589 nm")
    ax.set_title(
        f"{summaries[0].attrs['system']} ({summaries[0].attrs['diameter_m']:g} m): loops' noise "
        "and the prediction's models",
        fontsize=10,
    )
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=6.5, loc="upper left")
    bx.axhspan(0.95, 1.05, color="0.85")
    bx.axhline(1.0, color="k", lw=0.6)
    bx.set_xlabel("guide-star magnitude")
    bx.set_ylabel("loops' noise / model noise")
    bx.set_title("E2E / model (mean over screens ± standard error)", fontsize=10)
    bx.grid(alpha=0.3)
    bx.legend(fontsize=6.5)
    fig.savefig(path, dpi=130)
    plt.close(fig)
