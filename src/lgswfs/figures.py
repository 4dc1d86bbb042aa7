"""Figures of the Shack-Hartmann stages and studies (file names follow the paper's labels)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr  # noqa: E402


def plot_spots(ds: xr.Dataset, path: str) -> None:
    """Elongation map, cropped flux and a mosaic of reference images of an SH design."""
    x, y = ds["subaperture_x"].values, ds["subaperture_y"].values
    L = ds["elongation_length"].values
    ang = np.radians(ds["elongation_angle"].values)
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), layout="constrained")
    ax = axes[0]
    pitch = ds.attrs["diameter_m"] / ds.attrs["n_subapertures"]
    size = max(4.0, 4000 / x.size)
    sc = ax.scatter(x, y, c=L, s=size, marker="s", cmap="viridis")
    seg = 0.45 * pitch * L / max(L.max(), 1e-12)  # half-length of a segment along the streak
    ax.plot(
        np.stack([x - seg * np.cos(ang), x + seg * np.cos(ang)]),
        np.stack([y - seg * np.sin(ang), y + seg * np.sin(ang)]),
        "k-",
        lw=0.6,
    )
    ax.plot(ds.attrs["launch_x_m"], ds.attrs["launch_y_m"], "r*", ms=14, label="launch telescope")
    ax.set_aspect("equal")
    ax.set_xlabel("pupil x [m]")
    ax.set_ylabel("pupil y [m]")
    ax.set_title("LGS elongation (segments along the streak)")
    ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(sc, ax=ax, label="elongation [arcsec]")
    ax = axes[1]
    sc = ax.scatter(x, y, c=100 * ds["cropped_fraction"].values, s=size, marker="s", cmap="magma")
    ax.set_aspect("equal")
    ax.set_xlabel("pupil x [m]")
    ax.set_title("light outside the field of view")
    fig.colorbar(sc, ax=ax, label="cropped flux [%]")
    ax = axes[2]
    img = ds["reference_image"].values
    npx = img.shape[1]
    order = np.argsort(L)
    picks = order[np.linspace(0, L.size - 1, 9).astype(int)]
    mosaic = np.zeros((3 * npx, 3 * npx))
    for k, i in enumerate(picks):
        r, c = divmod(k, 3)
        mosaic[r * npx : (r + 1) * npx, c * npx : (c + 1) * npx] = img[i] / img[i].max()
    fov = npx * ds.attrs["pixel_scale_arcsec"]
    ax.imshow(mosaic, origin="lower", cmap="gray", extent=[0, 3 * fov, 0, 3 * fov])
    for k in range(1, 3):
        ax.axhline(k * fov, color="w", lw=0.5)
        ax.axvline(k * fov, color="w", lw=0.5)
    ax.set_xlabel("arcsec")
    ax.set_title(f"I0 of 9 subapertures by elongation\n({ds.attrs['pixel_scale_arcsec']}″ pixels)")
    fig.suptitle(
        f"Shack-Hartmann design {ds.attrs['design']}: D = {ds.attrs['diameter_m']:g} m, "
        f"{ds.attrs['n_subapertures']}×{ds.attrs['n_subapertures']}, FoV {fov:g}″",
        fontsize=10,
    )
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_sensitivity(datasets: list[xr.Dataset], labels: list[str], path: str) -> None:
    """s_RON (top) and s_γ (bottom) against mode number for several SH designs."""
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 7), sharex=True, layout="constrained")
    for ds, lab in zip(datasets, labels, strict=True):
        j = ds["mode"].values
        axes[0].loglog(j, ds["s_ron"].values, label=lab)
        axes[1].loglog(j, ds["s_gamma"].values, label=lab)
    axes[0].set_ylabel(r"$s_{RON}$")
    axes[1].set_ylabel(r"$s_\gamma$")
    axes[1].set_xlabel("mode number (1-3: tip, tilt, focus; then KL)")
    axes[0].set_title("Shack-Hartmann with the LGS: sensitivities (WCoG)")
    for a in axes:
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_lgs_centroiding(ds: xr.Dataset, path: str) -> None:
    """fig_LGS_Centroiding: per-subaperture centroid variance, X then Y: Monte Carlo vs model."""
    n = ds.sizes["subaperture"]
    k = np.arange(2 * n)
    flat = {v: ds[v].values.reshape(-1) for v in ds.data_vars}
    fig, ax = plt.subplots(figsize=(9, 4.5), layout="constrained")
    ax.plot(
        k, flat["variance_mc"], "k-", lw=1.2, label=f"Monte Carlo ({ds.attrs['n_draws']} draws)"
    )
    ax.plot(k, flat["variance_model_ron"], "r-", lw=0.9, label="model: RON")
    ax.plot(k, flat["variance_model_photon"], "b-", lw=0.9, label="model: photon noise")
    ax.plot(k, flat["variance_model_total"], "g--", lw=1.2, label="model: total")
    ax.axvline(n - 0.5, color="gray", lw=0.8)
    for label, pos in (("X", 0.5), ("Y", 1.5)):
        ax.text(
            n * pos,
            0.86,
            label,
            transform=ax.get_xaxis_transform(),
            ha="center",
            va="bottom",
            fontsize=14,
            fontweight="bold",
            color="gray",
        )
    ax.set_xlabel("subaperture (X slopes, then Y slopes)")
    ax.set_ylabel(r"centroid variance [arcsec$^2$]")
    ratio = flat["variance_mc"] / flat["variance_model_total"]
    ax.set_title(
        f"WCoG, {ds.attrs['design']} ({ds.attrs['n_subapertures']}×{ds.attrs['n_subapertures']}, "
        f"D = {ds.attrs['diameter_m']:g} m), LGS, RON {ds.attrs['ron_electrons']:g} e⁻, "
        f"{ds.attrs['photons_per_subaperture']:g} photons/subaperture — "
        f"MC/model = {ratio.mean():.3f} ± {ratio.std():.3f}",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="upper center", ncols=4)
    ax.set_ylim(0, 1.15 * np.nanmax(flat["variance_model_total"]))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_open_loop(ds: xr.Dataset, path: str) -> None:
    """fig_SH_OL_16m: open-loop residual phase variance from noise against magnitude."""
    m = ds["magnitude"].values
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    ax.semilogy(m, ds["model_ron"], "r-", label=r"model: RON ($\sigma^2_{RON}$)")
    ax.semilogy(m, ds["model_photon"], "g-", label=r"model: photon noise ($\sigma^2_\gamma$)")
    ax.semilogy(m, ds["model_total"], "b-", label="model: total")
    ax.errorbar(
        m,
        ds["residual_mean"],
        yerr=ds["residual_std"],
        fmt="o",
        color="C0",
        mfc="none",
        capsize=3,
        label=f"end-to-end, linear WCoG ({ds.attrs['n_realisations']} frames, mean ± std)",
    )
    nl = ds["residual_wcog_mean"].values
    ok = np.isfinite(nl) & (nl < 10 * ds["model_total"].values)
    ax.plot(m[ok], nl[ok], "x", color="k", label="end-to-end, WCoG normalised per frame")
    ax.set_xlabel("LGS magnitude")
    ax.set_ylabel(r"residual phase variance [rad$^2$ at 589 nm]")
    ax.set_title(
        f"Open loop, flat wavefront: {ds.attrs['design']} SH with LGS, D = {ds.attrs['diameter_m']:g} m, "
        f"RON {ds.attrs['ron_electrons']:g} e⁻\n(modes {ds.attrs['first_mode']}–"
        f"{ds.attrs['first_mode'] + ds.attrs['n_modes_reconstructed'] - 1}; "
        f"{_photons_at(ds, 10.0)})",
        fontsize=9,
    )
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _photons_at(ds: xr.Dataset, magnitude: float) -> str:
    """'N_ph = … at magnitude m' from a dataset with n_photons(magnitude)."""
    m, n = ds["magnitude"].values, ds["n_photons"].values
    val = np.exp(np.interp(magnitude, m, np.log(n)))
    e = int(np.floor(np.log10(val)))
    return rf"$N_{{ph}}$ = {val / 10**e:.1f}×10$^{e}$ at magnitude {magnitude:g}"


COLOURS = ["tab:red", "tab:green", "tab:blue", "tab:purple", "tab:orange"]


def plot_sron(sh: list[xr.Dataset], pw: list[xr.Dataset], labels: list[str], path: str) -> None:
    """fig_SH_sRON: s_RON (top) and s_γ (bottom) per mode; SH solid, PWFS dashed; one colour per
    telescope."""
    fig, axes = plt.subplots(2, 1, figsize=(7, 8.4), sharex=True, layout="constrained")
    for i, (a, b, lab) in enumerate(zip(sh, pw, labels, strict=True)):
        c = COLOURS[i % len(COLOURS)]
        short = PWFS_LGS_MODEL_SHORT.get(b.attrs.get("lgs_model", "local"), "")
        for ax, var in zip(axes, ("s_ron", "s_gamma"), strict=True):
            ax.loglog(a["mode"], a[var], "-", color=c, lw=1, label=f"SH {lab}")
            ax.loglog(b["mode"], b[var], "--", color=c, lw=1, label=f"PWFS {lab} ({short})")
    axes[0].set_ylabel(r"$s_{RON}$")
    axes[1].set_ylabel(r"$s_\gamma$")
    axes[1].set_xlabel("mode number (1-3: tip, tilt, focus; then KL)")
    axes[0].set_title("Sensitivities with the LGS: SH (solid, WCoG) and PWFS (dashed)", fontsize=9)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, ncols=2)
    notes = [f"PWFS {lab}: {pwfs_lgs_model_note(b)}" for b, lab in zip(pw, labels, strict=True)]
    fig.text(0.01, 0.0, "\n".join(notes), fontsize=6.5, va="bottom", wrap=True)
    bottom = 0.02 + 0.021 * len(notes)
    fig.get_layout_engine().set(rect=(0, bottom, 1, 1 - bottom))
    fig.savefig(path, dpi=120)
    plt.close(fig)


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


def plot_harmoni(datasets: list[xr.Dataset], labels: list[str], path: str) -> None:
    """fig_SH_HARMONI: sensitivities of the 80×80 PWFS, the 80×80 SH and HARMONI's 68×68 SH."""
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 7.5), sharex=True, layout="constrained")
    for ds, lab, c in zip(datasets, labels, ["tab:red", "tab:blue", "tab:green"], strict=True):
        axes[0].loglog(ds["mode"], ds["s_ron"], color=c, lw=1, label=lab)
        axes[1].loglog(ds["mode"], ds["s_gamma"], color=c, lw=1, label=lab)
    axes[0].set_ylabel(r"$s_{RON}$")
    axes[1].set_ylabel(r"$s_\gamma$")
    axes[1].set_xlabel("mode number")
    axes[0].set_title("40 m with the LGS: PWFS, SH and the HARMONI SH", fontsize=10)
    for ax in axes:
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def sensitivity_ratios(sh: list[xr.Dataset], pw: list[xr.Dataset], labels: list[str]) -> xr.Dataset:
    """Mean PWFS / SH sensitivity ratios per telescope over the modes the LGS loop controls
    (tip, tilt and focus excluded), for the claims table."""
    r_ron, r_g = [], []
    for a, b in zip(sh, pw, strict=True):
        n = min(a.sizes["mode"], b.sizes["mode"])
        r_ron.append(float(np.mean(b["s_ron"].values[3:n] / a["s_ron"].values[3:n])))
        r_g.append(float(np.mean(b["s_gamma"].values[3:n] / a["s_gamma"].values[3:n])))
    dim = ("telescope",)
    return xr.Dataset(
        {
            "ratio_s_ron": (
                dim,
                r_ron,
                {"units": "1", "long_name": "mean over modes 4-N of s_RON(PWFS) / s_RON(SH)"},
            ),
            "ratio_s_gamma": (
                dim,
                r_g,
                {"units": "1", "long_name": "mean over modes 4-N of s_gamma(PWFS) / s_gamma(SH)"},
            ),
        },
        coords={
            "telescope": (
                "telescope",
                np.array(labels, dtype=object),
                {"units": "1", "long_name": "telescope"},
            )
        },
        attrs={"pwfs_model": "; ".join(str(b.attrs.get("lgswfs_model", "")) for b in pw)},
    )


def plot_pwfs_convergence(ds: xr.Dataset, path: str, direct: xr.Dataset | None = None) -> None:
    """fig_pwfs_lgs_model_convergence: local − reference pyramid model against the source size,
    log-log, with direct measurements at the pipeline's sizes from the ``pwfs_source_size``
    study (``direct``: round sources and the configured LGS, mean over modes ≥ 4, placed at the
    same source size in λ per pupil pixel), or else the power-law fits extended to the
    pipeline's LGS."""
    s = ds["source_size"].values
    kinds = ds["mode_kind"].values
    labels = [
        f"{k} {j}" if k == "KL" else str(k) for j, k in zip(ds["mode"].values, kinds, strict=True)
    ]
    target = ds.attrs.get("target_source_size")
    fig, axes = plt.subplots(1, 4, figsize=(16, 4.4), layout="constrained")
    ax = axes[0]
    ax.loglog(s, 100 * ds["i0_rel_diff"], "ko-", label="‖ΔI0‖/‖I0‖")
    ax.loglog(s, 100 * ds["i0_max_rel_diff"], "ks--", label="max|ΔI0| / max I0")
    ax.set_title("I0")
    ax.legend(fontsize=8)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for name, ax, title in (
        ("im_rel_diff", axes[1], "IM columns ‖D_loc − D_ref‖/‖D_ref‖"),
        ("s_ron_rel_diff", axes[2], "|s_RON local / reference − 1|"),
        ("s_gamma_rel_diff", axes[3], "|s_γ local / reference − 1|"),
    ):
        for j, lab in enumerate(labels):
            c = colours[j % len(colours)]
            ax.loglog(s, 100 * np.abs(ds[name].values[:, j]), "o-", ms=3, color=c, label=lab)
            if direct is None and target is not None and f"extrapolated_{name}" in ds:
                b = ds[f"fit_exponent_{name}"].values[j]
                x = np.array([ds.attrs["fit_from_lambda_over_d"], target])
                y = ds[f"extrapolated_{name}"].values[j] * (x / target) ** b
                ax.loglog(x, 100 * y, ":", color=c, lw=1)
        ax.set_title(title)
    if direct is not None:
        n_pix = int(ds.attrs["n_subapertures"])
        x = direct["fwhm_lambda_over_pixel"].values * n_pix
        lod = float(direct.attrs["lambda_over_pixel_arcsec"])
        for ax, q in ((axes[2], "s_ron"), (axes[3], "s_gamma")):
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
    axes[1].legend(fontsize=7, ncol=2)
    ticks = [2, 3, 5, 10, 20] + ([round(target)] if target is not None else [])
    for ax in axes:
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
    a = ds.attrs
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
    fig.suptitle(
        f"Pyramid + 3D LGS: local geometric model vs diffractive reference "
        f"(D = {a['diameter_m']:g} m, {a['n_subapertures']}×{a['n_subapertures']} px, "
        f"unmodulated, padding {a['padding']:g}; s = beam FWHM = elongation seen from ρ = D){extra}",
        fontsize=10,
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)


CL_STYLE = {
    "sh_lgs": ("tab:green", "SH LGS"),
    "pwfs_lgs": ("tab:red", "PWFS LGS"),
    "pwfs_ngs": ("tab:blue", "PWFS NGS"),
}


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


CL_BASELINES = {
    "fit_alias": (
        ("-", "--"),
        r"model on $\sigma^2_{fit+alias}$ (mean of {runs} noiseless NGS PWFS screens)",
    ),
    "own": (
        ("-.", ":"),
        "model on each loop's own noiseless residual (the screen of its E2E points)",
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
    between points and curves is the noise propagation alone. Both: E2E markers with their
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
                    label=f"{label} E2E ({ds.attrs['validation'].replace('_', ' ')})",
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
            ax.plot([], [], styles[0], color="k", label="model: photon + RON")
            ax.plot([], [], styles[1], color="k", label="model: photon only")
            if diverged:
                ax.plot([], [], "x", color="k", mew=2, label="E2E loop diverged")
            ax.set_ylim(0, None)
            ax.set_xlabel("guide-star magnitude")
            ax.set_title(title.replace("{runs}", str(first.attrs["fit_alias_runs"])), fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, loc="lower left")
        row[0].set_ylabel("Strehl ratio at 589 nm")
        sub.suptitle(
            f"{system}: {first.attrs['diameter_m']:g} m telescope, RON "
            f"{first.attrs['ron_electrons']:g} e⁻, model δ = {first.attrs['delta_model']:.3f}, "
            + _photons_at(first, 10.0),
            fontsize=10,
        )
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_noise_validation(
    summaries: dict[tuple[str, str], xr.Dataset], systems: list[str], path: str
) -> None:
    """Companion of fig_CL: the noise part of every E2E loop against the model.

    Per magnitude, the E2E residual minus the same loop's noiseless residual (same screen, same
    sensor: fitting and aliasing cancel) against the model noise σ²_RON + σ²_γ; the lines are
    δ = the transfer-function value (solid) and the paper's 0.33 (dashed). Diverged runs are left out.
    """
    fig, axes = plt.subplots(
        1, len(systems), figsize=(5.2 * len(systems), 4.4), layout="constrained", squeeze=False
    )
    for ax, system in zip(axes[0], systems, strict=True):
        lo, hi = np.inf, 0.0
        for case, (colour, label) in CL_STYLE.items():
            ds = summaries.get((system, case))
            if ds is None:
                continue
            noise = (ds["model_sigma2_ron"] + ds["model_sigma2_photon"]).values
            excess = ds["e2e_residual"].values - ds.attrs["noiseless_residual"]
            err = ds["e2e_residual_sem"].values
            ok = np.isfinite(excess) & (excess > 0)
            ax.errorbar(
                noise[ok],
                excess[ok],
                yerr=err[ok],
                fmt="o",
                color=colour,
                ms=5,
                capsize=2,
                label=label,
            )
            lo, hi = min(lo, noise[ok].min()), max(hi, noise[ok].max())
            d_tf, d_paper = ds.attrs["delta_transfer_function"], ds.attrs["delta_paper"]
        x = np.geomspace(lo, hi, 50)
        ax.loglog(x, d_tf * x, "k-", lw=1, label=f"δ = {d_tf:.3f} (transfer function)")
        ax.loglog(x, d_paper * x, "k--", lw=1, label=f"δ = {d_paper:.2f} (paper)")
        ax.set_xlabel(r"model noise $\sigma^2_{RON} + \sigma^2_\gamma$ per frame [rad$^2$]")
        ax.set_ylabel("E2E residual − noiseless residual [rad²]")
        ax.set_title(f"{system}: noise propagated by the loops")
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=8)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_gls_maps(ds: xr.Dataset, path: str) -> None:
    """fig_GLSCentroidingVariance{SH,PWFS}: GLS-combined x and y variances per subaperture,
    normalised by a non-elongated 1″ spot, for RON (top) and photon noise (bottom)."""
    x, y = ds["subaperture_x"].values, ds["subaperture_y"].values
    ux, uy = np.unique(np.round(x, 9)), np.unique(np.round(y, 9))
    ix, iy = np.searchsorted(ux, np.round(x, 9)), np.searchsorted(uy, np.round(y, 9))
    half = 0.5 * (ux[1] - ux[0]) if ux.size > 1 else 0.5
    extent = (ux[0] - half, ux[-1] + half, uy[0] - half, uy[-1] + half)
    fig, axes = plt.subplots(2, 2, figsize=(9, 8), layout="constrained")
    for i, noise in enumerate(("ron", "photon")):
        for j, ax_name in enumerate("xy"):
            ax = axes[i, j]
            v = ds[f"normalised_var_{ax_name}_{noise}"].values
            img = np.full((uy.size, ux.size), np.nan)
            img[iy, ix] = v
            sc = ax.imshow(
                img, origin="lower", extent=extent, cmap="viridis", interpolation="nearest"
            )
            ax.set_aspect("equal")
            ax.set_title(
                f"{ax_name} variance, {'RON' if noise == 'ron' else 'photon noise'} (mean {v.mean():.2f})"
            )
            ax.set_xlabel("pupil x [m]")
            ax.set_ylabel("pupil y [m]")
            fig.colorbar(sc, ax=ax, label="variance / 1″ round spot")
    sensor = "SH" if ds.attrs["sensor"] == "shack_hartmann" else "PWFS"
    fig.suptitle(
        f"{sensor} {ds.attrs['design']}: {ds.attrs['n_lgs']} LGS combined by GLS "
        f"(launchers at {', '.join(f'{a:.0f}°' for a in ds['launch_angle'].values)})"
    )
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_prediction(
    ds: xr.Dataset,
    path: str,
    title: str,
    shade: tuple[float, float] | None = None,
    note: str | None = None,
) -> None:
    """fig_CL_40m: model SR against magnitude (solid photon + RON, dashed photon only), limiting
    magnitudes marked, the expected LGS return shaded; ``note`` (e.g. the pyramid-LGS model
    and its measured error) under the axes."""
    fig, ax = plt.subplots(figsize=(7.5, 4.5 if note else 4.2), layout="constrained")
    if note:
        fig.text(0.01, 0.005, note, fontsize=6.5, va="bottom")
        fig.get_layout_engine().set(rect=(0, 0.05, 1, 0.95))
    m = ds["magnitude"].values
    if shade is not None:
        ax.axvspan(*shade, color="gold", alpha=0.3, label="expected LGS return")
    for i, case in enumerate(ds["case"].values):
        colour, label = CL_STYLE[case]
        lim = float(ds["limiting_magnitude"][i])
        ax.plot(
            m, ds["strehl"][i], "-", color=colour, label=f"{label}: photon + RON (limit {lim:.1f})"
        )
        ax.plot(m, ds["strehl_photon"][i], "--", color=colour, label=f"{label}: photon only")
        if np.isfinite(lim):
            ax.axvline(lim, color=colour, lw=0.6, ls=":")
    ax.set_xlabel("guide-star magnitude")
    ax.set_ylabel("Strehl ratio at 589 nm")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.set_title(title)
    ax.legend(fontsize=7, loc="lower left")
    fig.savefig(path, dpi=130)
    plt.close(fig)


LTAO_STYLE = {
    "sh_single": ("tab:green", "-", "SH, 1 LGS"),
    "pwfs_single": ("tab:red", "-", "PWFS, 1 LGS"),
    "pwfs_single_slopes": ("tab:red", ":", "PWFS, 1 LGS, slopes (the GLS route)"),
    "sh_ltao": ("tab:cyan", "-", "6 SH + 6 LGS (GLS)"),
    "pwfs_ltao": ("black", "-", "6 PWFS + 6 LGS (GLS)"),
    "pwfs_ltao_subelectron": ("black", "--", "6 PWFS + 6 LGS, sub-electron RON"),
    "ingot_ltao": ("tab:purple", ":", "6 'Ingot' (1″ round spot) + 6 LGS"),
}


def plot_ltao(ds: xr.Dataset, path: str, shade: tuple[float, float] | None = None) -> None:
    """fig_CL_LTAO: model SR of the single sensors and of the LTAO approximations (left), and
    the LTAO limiting magnitudes against RON (right)."""
    fig, (ax, ax2) = plt.subplots(
        1, 2, figsize=(13, 4.4), layout="constrained", width_ratios=[1.6, 1]
    )
    m = ds["magnitude"].values
    if shade is not None:
        ax.axvspan(*shade, color="gold", alpha=0.3, label="expected LGS return")
    for i, name in enumerate(ds["system"].values):
        colour, style, label = LTAO_STYLE[name]
        if name == "pwfs_ltao_subelectron":
            label = f"{label} ({ds.attrs['sub_electron_ron']:g} e⁻)"
        lim = float(ds["limiting_magnitude"][i])
        ax.plot(m, ds["strehl"][i], style, color=colour, label=f"{label}: limit {lim:.2f}")
    ax.set_xlabel("LGS magnitude")
    ax.set_ylabel("Strehl ratio at 589 nm")
    ax.set_ylim(0, None)
    ax.grid(alpha=0.3)
    ax.set_title(
        f"{ds.attrs['diameter_m']:g} m, LTAO approximation, RON {ds.attrs['ron_electrons']:g} e⁻ (model)"
    )
    ax.legend(fontsize=7, loc="lower left")
    r = ds["ron"].values
    for k, name in enumerate(ds["ltao"].values):
        colour, _, label = LTAO_STYLE[name]
        ax2.plot(r, ds["limiting_magnitude_vs_ron"][k], "-", color=colour, label=label)
    cross = ds.attrs["ron_pwfs_overtakes_sh"]
    note = ds.attrs.get("ron_crossing_note", "")
    if np.isfinite(cross) and cross > r[0]:
        ax2.axvline(cross, color="0.4", ls=":", label=f"PWFS ahead above {cross:.2f} e⁻")
    elif note:
        ax2.text(0.03, 0.04, note, transform=ax2.transAxes, fontsize=8, color="0.3")
    ax2.set_xlabel("read-out noise [e⁻/pix/frame]")
    ax2.set_ylabel("limiting magnitude")
    ax2.grid(alpha=0.3)
    ax2.set_title("LTAO limiting magnitude against RON")
    ax2.legend(fontsize=8)
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_conclusions_study(
    ds: xr.Dataset,
    profiles: dict[str, tuple[np.ndarray, np.ndarray]],
    path: str,
) -> None:
    """fig_conclusions_study: the sodium profiles (left); the two main conclusions (PWFS − SH
    single, SH − PWFS LTAO, mag) against the sodium profile (middle) and the SH weighting width
    (right), with the paper's values dashed."""
    from .stages.conclusions import CONCLUSIONS

    fig, (a0, a1, a2) = plt.subplots(
        1, 3, figsize=(13, 4.2), layout="constrained", width_ratios=[1, 1.1, 1.1]
    )
    for name, (h, rho) in profiles.items():
        a0.plot(rho, h, "-", lw=1.2, label=name, color="black" if name == "baseline" else None)
    a0.set_xlabel("sodium density [km⁻¹] (unit column)")
    a0.set_ylabel("altitude [km]")
    a0.set_title("sodium profiles")
    a0.grid(alpha=0.3)
    a0.legend(fontsize=7)
    kind = ds["variant_kind"].values
    names = ds["variant"].values
    colours = {"scao_pwfs_minus_sh": "tab:red", "ltao_sh_minus_pwfs": "tab:cyan"}
    na = [i for i, k in enumerate(kind) if k in ("baseline", "sodium_profile")]
    width = ds["weighting_fwhm_arcsec"].values
    w = [i for i, k in enumerate(kind) if k in ("baseline", "weighting") and np.isfinite(width[i])]
    wx = width[w]
    order = np.argsort(wx)
    for c, (_, _, paper, label) in CONCLUSIONS.items():
        y = ds[c].values
        a1.plot(range(len(na)), y[na], "o", ms=7, color=colours[c], label=label)
        a2.plot(wx[order], y[np.array(w)[order]], "o-", color=colours[c], label=label)
        for ax in (a1, a2):
            ax.axhline(paper, color=colours[c], ls="--", lw=0.9)
    a1.set_xticks(range(len(na)), [str(names[i]) for i in na], fontsize=8)
    a1.set_xlim(-0.5, len(na) - 0.5)
    a1.set_xlabel("sodium profile (baseline SH weighting)")
    a2.set_xscale("log")
    a2.set_xticks(wx[order], [f"{x:g}" for x in wx[order]])
    a2.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    a2.set_xlabel("SH weighting: image ⊗ Gaussian, FWHM [arcsec]")
    for ax in (a1, a2):
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_ylabel("limiting-magnitude difference [mag]")
        ax.grid(alpha=0.3)
    a1.set_title("vs sodium profile (dashed: paper)")
    a2.set_title("vs SH weighting width (dashed: paper)")
    a2.legend(fontsize=8)
    fig.suptitle(
        f"{ds.attrs['diameter_m']:g} m, model: red > 0 the single PWFS is ahead, "
        "cyan > 0 the SH LTAO system is ahead",
        fontsize=10,
    )
    fig.savefig(path, dpi=130)
    plt.close(fig)
