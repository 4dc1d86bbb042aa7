"""fig_loop_noise: the E2E loops' noise factor δ one mechanism at a time (issue 21).

Top row, per studied case: δ_measured (loop residual minus the same screen's noiseless
residual, over the linear model's Σσ²) of the three controlled variants against magnitude,
mean ± standard error over the screens, beside the δ each should measure,
Σ δ(g·g_i)/g_i² σ'²_i / Σ σ²_i (σ'² its estimator's noise about the residual, g_i the measured
optical gains), the controller's δ (the linear model) and the residual noise model's δ, solved
without a loop (stars). Bottom row: the modal optical gains about the residuals (flat,
noiseless loop, each magnitude's loop) against mode, pushed and pulled (solid) and as the
residual noise model computes them about the same residuals (dashed).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ._common import CL_STYLE

VARIANT_STYLE = {
    "injected": ("o", "tab:purple", "model-covariance noise injected"),
    "frozen": ("s", "tab:orange", "frozen linear M on the noisy frames"),
    "full": ("D", "black", "full loop (as fig_CL)"),
}
"""Loop variant → (marker, colour, label)."""


def _panel_delta(ax: plt.Axes, ds: xr.Dataset, residual: np.ndarray | None = None) -> None:
    """Per variant: δ measured (filled, mean ± standard error over the screens) and the δ its
    estimator's noise and the measured optical gains predict (open, dashed); the linear
    model's δ (grey)."""
    mags = ds["magnitude"].values
    n = ds.sizes["screen"]
    for i, (v, (marker, colour, label)) in enumerate(VARIANT_STYLE.items()):
        if v not in ds["loop_variant"].values:
            continue
        x = mags + 0.06 * (i - 1)
        d = ds["delta_measured"].sel(loop_variant=v).values  # (screen, magnitude), NaN: diverged
        ok = np.isfinite(d).sum(axis=0)
        mean = np.where(ok > 0, np.nansum(d, axis=0) / np.maximum(ok, 1), np.nan)
        err = np.sqrt(
            np.nansum((d - mean) ** 2, axis=0) / np.maximum(ok - 1, 1) / np.maximum(ok, 1)
        )
        ax.errorbar(x, mean, yerr=err, fmt=marker, color=colour, ms=5, capsize=2, label=label)
        for xi, yi, k in zip(x, mean, ok, strict=True):
            if 0 < k < n:  # the loop diverged on some screens: say on how many it converged
                ax.annotate(
                    f"{k}/{n}", (xi, yi), xytext=(4, 4), textcoords="offset points", fontsize=7
                )
        p = ds["delta_model"].sel(loop_variant=v).values
        ax.plot(x, np.nanmean(p, axis=0), marker, ls="--", color=colour, mfc="none", ms=8)
    ax.plot([], [], "o", ls="--", color="grey", mfc="none", label="predicted (open, dashed)")
    if residual is not None and np.isfinite(residual).any():
        ax.plot(mags, residual, "*", color="tab:red", ms=11, label="residual noise model (no loop)")
    ax.axhline(ds.attrs["delta_transfer_function"], color="grey", lw=1, label="linear model δ")
    colour, label = CL_STYLE.get(ds.attrs["case"], ("k", ds.attrs["case"]))
    ax.set_title(f"{ds.attrs['system']} {label} ({n} screens)", color=colour)
    ax.set_xlabel("guide-star magnitude")
    ax.set_ylabel(r"δ = (residual − noiseless) / $\sum_i\sigma_i^2$")
    ax.grid(alpha=0.3)


def _panel_gains(ax: plt.Axes, ds: xr.Dataset) -> None:
    """Mean modal optical gain over the screens against the controlled mode, per state."""
    modes = ds["gain_mode"].values + 1
    states = ds["gain_state"].values
    colours = plt.cm.viridis(np.linspace(0, 0.9, len(states)))
    model = "modal_optical_gain_model" in ds and np.isfinite(ds["modal_optical_gain_model"]).any()
    for state, colour in zip(states, colours, strict=True):
        g = ds["modal_optical_gain"].sel(gain_state=state).values
        ax.plot(modes, np.nanmean(g, axis=0), "o-", ms=3, color=colour, label=str(state))
        if model and state != "flat":
            gm = ds["modal_optical_gain_model"].sel(gain_state=state).values
            ax.plot(modes, np.nanmean(gm, axis=0), "--", lw=1.2, color=colour)
    if model:
        ax.plot([], [], "--", color="grey", label="residual model's gains")
    ax.set_xscale("log")
    ax.set_xlabel("controlled mode")
    ax.set_ylabel("optical gain $g_i$ about the residual")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, title="residual", title_fontsize=7)


def residual_delta(table: xr.Dataset, case: xr.Dataset) -> np.ndarray:
    """The residual noise model's δ at a case's magnitudes, from the study's table
    (``delta_residual_model``; NaN where the table has none)."""
    out = []
    for m in case["magnitude"].values:
        hit = (
            (table["system"].values == case.attrs["system"])
            & (table["case"].values == case.attrs["case"])
            & np.isclose(table["magnitude"].values, m)
        )
        ok = hit.any() and "delta_residual_model" in table
        out.append(float(table["delta_residual_model"].values[hit][0]) if ok else np.nan)
    return np.array(out)


def plot_loop_noise(cases: list[xr.Dataset], path: str, table: xr.Dataset | None = None) -> None:
    """Draw fig_loop_noise from the study's per-case datasets and save it to ``path``; with the
    study's ``table`` the residual noise model's δ as stars."""
    n = max(len(cases), 1)
    fig, axes = plt.subplots(2, n, figsize=(4.8 * n, 8.0), layout="constrained", squeeze=False)
    for k, ds in enumerate(cases):
        delta = None if table is None else residual_delta(table, ds)
        _panel_delta(axes[0, k], ds, delta)
        _panel_gains(axes[1, k], ds)
    if cases:
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8)
    fig.suptitle("Loop noise, one mechanism at a time (issue 21)")
    fig.savefig(path, dpi=120)
    plt.close(fig)
