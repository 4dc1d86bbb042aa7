"""Figures of the closed-loop stage: ``fig_CL`` and ``fig_CL_noise_validation``."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import xarray as xr

from ._common import CL_STYLE, photons_at


def model_strehl_curve(
    ds: xr.Dataset, magnitudes: np.ndarray, baseline: str, photon_only: bool = False
) -> np.ndarray:
    """The noise model's SR of a closed-loop summary at any magnitude.

    σ²_RON ∝ N_ph⁻² and σ²_γ ∝ N_ph⁻¹ with N_ph ∝ 10^(−0.4 m), so the model at one of the
    summary's magnitudes gives it exactly at any other (a loop run at a few magnitudes still has
    its whole model curve); SR = exp(−σ²_0 − δ σ²_noise)
    with σ²_0 the baseline. At the summary's magnitudes this is its ``model_strehl*`` variables.

    Parameters
    ----------
    ds : xarray.Dataset
        A :func:`lgswfs.stages.closed_loop.summary` dataset.
    magnitudes : numpy.ndarray
        Guide-star magnitudes, mag, (n,).
    baseline : {"fit_alias", "own"}
        σ²_0: σ²_fit+alias (the paper's) or this loop's own noiseless residual.
    photon_only : bool
        Photon noise only (no RON).

    Returns
    -------
    numpy.ndarray
        SR at 589 nm, (n,).
    """
    m0 = float(ds["magnitude"].values[0])
    x = np.asarray(magnitudes, dtype=float)
    # N_ph ∝ 10^(−0.4 m): σ²_γ ∝ 10^(0.4 m), σ²_RON ∝ 10^(0.8 m), exact at any magnitude
    noise = float(ds["model_sigma2_photon"].values[0]) * 10 ** (0.4 * (x - m0))
    if not photon_only:
        noise = noise + float(ds["model_sigma2_ron"].values[0]) * 10 ** (0.8 * (x - m0))
    base = ds.attrs["fit_alias" if baseline == "fit_alias" else "noiseless_residual"]
    return np.exp(-base - ds.attrs["delta_model"] * noise)


def _screens(ds: xr.Dataset) -> str:
    n = int(ds.attrs.get("n_screens", 1))
    return f"{n} screen{'s' if n > 1 else ''}"


RESIDUAL_LABEL = "residual model (optical gains), photon + RON"


def _has_residual(ds: xr.Dataset) -> bool:
    """The summary carries the residual noise model (issue 21 datasets, a modelled sensor)."""
    return "model_noise_residual" in ds and bool(
        np.isfinite(ds["model_noise_residual"].sel(noise_model="residual")).any()
    )


def _residual_model_curve(ax, ds: xr.Dataset, colour) -> None:
    """SR = exp(−noiseless residual − the residual model's noise) at its magnitudes."""
    if not _has_residual(ds):
        return
    noise = ds["model_noise_residual"].sel(noise_model="residual").values
    ok = np.isfinite(noise)
    sr = np.exp(-ds.attrs["noiseless_residual"] - noise[ok])
    ax.plot(ds["magnitude"].values[ok], sr, "s-", color=colour, ms=3, lw=2, alpha=0.45)


CL_BASELINES = {
    "fit_alias": (
        ("-", "--"),
        r"model on $\sigma^2_{fit+alias}$ (mean of {runs} noiseless NGS PWFS screens)",
    ),
    "own": (
        ("-.", ":"),
        "model on each loop's own noiseless residual (the screens of its E2E points)",
    ),
}
"""fig_CL columns: line styles (photon + RON, photon only) and title of each model baseline."""


def plot_closed_loop(
    summaries: dict[tuple[str, str], xr.Dataset], systems: list[str], path: str
) -> None:
    """fig_CL: SR at 589 nm against guide-star magnitude, one row per system.

    Left: the paper's model, SR = exp(−σ²_fit+alias − δσ²_noise) (solid: photon + RON, dashed:
    photon only). Right: the same noise model on each loop's own noiseless residual (dash-dot:
    photon + RON, dotted: photon only), the baseline its E2E points share, so that the gap
    between points and curves is the noise propagation alone; with it, where the case has one,
    the residual noise model on the same baseline (thick translucent line, squares at the
    magnitudes it was solved at). Both: E2E markers with their
    frame-to-frame spread, diverged loops as × at SR = 0, the fit + alias level as a grey line.
    """
    fig = plt.figure(figsize=(11.0, 4.3 * len(systems)), layout="constrained")
    subfigs = np.atleast_1d(fig.subfigures(len(systems), 1))
    for sub, system in zip(subfigs, systems, strict=True):
        row = sub.subplots(1, 2, sharey=True)
        present = [(c, summaries[(system, c)]) for c in CL_STYLE if (system, c) in summaries]
        first = present[0][1]
        fa = first.attrs["fit_alias"]
        diverged = any((ds["e2e_status"].values == "diverged").any() for _, ds in present)
        span = np.concatenate([ds["magnitude"].values for _, ds in present])
        fine = np.linspace(span.min(), span.max(), 300)
        for ax, (baseline, (styles, title)) in zip(row, CL_BASELINES.items(), strict=True):
            for case, ds in present:
                colour, label = CL_STYLE[case]
                m = ds["magnitude"].values
                for style, photon_only in zip(styles, (False, True), strict=True):
                    sr = model_strehl_curve(ds, fine, baseline, photon_only)
                    ax.plot(fine, sr, style, color=colour, lw=1.3)
                if baseline == "own":
                    _residual_model_curve(ax, ds, colour)
                sr = ds["e2e_strehl"].values
                ok = np.isfinite(sr)
                ax.errorbar(
                    m[ok],
                    sr[ok],
                    yerr=ds["e2e_strehl_spread"].values[ok],
                    fmt="o",
                    color=colour,
                    ms=5,
                    capsize=2,
                    label=f"{label} E2E ({ds.attrs['validation'].replace('_', ' ')}, "
                    f"{_screens(ds)})",
                )
                bad = ds["e2e_status"].values == "diverged"
                if bad.any():
                    ax.plot(m[bad], 0 * m[bad], "x", color=colour, ms=8, mew=2, clip_on=False)
            ax.axhline(np.exp(-fa), color="0.55", lw=0.8)
            ax.annotate(
                r"$e^{-\sigma^2_{fit+alias}}$",
                (0.01, np.exp(-fa)),
                xycoords=("axes fraction", "data"),
                xytext=(2, 2),
                textcoords="offset points",
                fontsize=8,
                color="0.4",
            )
            ax.plot([], [], styles[0], color="k", label="linear model: photon + RON")
            ax.plot([], [], styles[1], color="k", label="linear model: photon only")
            if baseline == "own" and any(_has_residual(ds) for _, ds in present):
                ax.plot([], [], "s-", color="k", ms=3, lw=2, alpha=0.45, label=RESIDUAL_LABEL)
            if diverged:
                ax.plot(
                    [], [], "x", color="k", mew=2, label="E2E loop diverged (on a screen at least)"
                )
            ax.set_ylim(0, None)
            ax.set_xlabel("guide-star magnitude")
            ax.set_title(title.replace("{runs}", str(first.attrs["fit_alias_runs"])), fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="lower left")
        row[0].set_ylabel("Strehl ratio at 589 nm")
        sub.suptitle(
            f"{system}: {first.attrs['diameter_m']:g} m telescope, RON "
            f"{first.attrs['ron_electrons']:g} e⁻, model δ = {first.attrs['delta_model']:.3f}, "
            + photons_at(first, 10.0),
            fontsize=10,
        )
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_noise_validation(
    summaries: dict[tuple[str, str], xr.Dataset], systems: list[str], path: str
) -> None:
    """Companion of fig_CL: the noise part of every E2E loop against each noise model.

    Per magnitude, the E2E residual minus the same loop's noiseless residual (same screen, same
    sensor: fitting and aliasing cancel) against the model's noise contribution
    (``model_noise_residual``): open markers the linear model (δ of the controller on the
    flat-wavefront sensitivities), filled the residual model (optical gains and noise at the
    residual, where the case has it). On the diagonal the model predicts the loop; the dashed
    line is the linear model with the paper's δ = 0.33. Magnitudes where a screen's loop diverged
    are left out.
    """
    fig, axes = plt.subplots(
        1, len(systems), figsize=(5.4 * len(systems), 4.6), layout="constrained", squeeze=False
    )
    for ax, system in zip(axes[0], systems, strict=True):
        lo, hi = np.inf, 0.0
        ratio_paper = np.nan
        for case, (colour, label) in CL_STYLE.items():
            ds = summaries.get((system, case))
            if ds is None:
                continue
            excess, err = ds["e2e_noise_mean"].values, ds["e2e_noise_sem"].values
            converged = ds["e2e_status"].values != "diverged"  # on every screen
            for name, face in (("linear", "none"), ("residual", colour)):
                x = ds["model_noise_residual"].sel(noise_model=name).values
                ok = converged & np.isfinite(excess) & (excess > 0) & np.isfinite(x) & (x > 0)
                if not ok.any():
                    continue
                ax.errorbar(
                    x[ok],
                    excess[ok],
                    yerr=err[ok],
                    fmt="o",
                    mfc=face,
                    color=colour,
                    ms=5,
                    capsize=2,
                    label=f"{label}, {name} model ({_screens(ds)})",
                )
                lo, hi = min(lo, x[ok].min(), excess[ok].min()), max(hi, x[ok].max())
            ratio_paper = ds.attrs["delta_paper"] / ds.attrs["delta_model"]
        x = np.geomspace(lo, hi, 50)
        ax.loglog(x, x, "k-", lw=1, label="loop = model")
        ax.loglog(x, ratio_paper * x, "k--", lw=1, label="linear model with the paper's δ = 0.33")
        ax.set_xlabel("model noise contribution to the residual [rad²]")
        ax.set_ylabel("E2E residual − noiseless residual [rad²]")
        ax.set_title(f"{system}: noise propagated by the loops against the models")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.savefig(path, dpi=130)
    plt.close(fig)
