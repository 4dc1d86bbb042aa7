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
