"""Stages of the end-to-end loops (fig_CL, paper §3.1, DESIGN §3.6).

- :func:`run`: one case (``sh_lgs``, ``pwfs_lgs``, ``pwfs_ngs``) at one magnitude (or noiseless)
  on the system's static screen → residual variance per frame, converged mean, SR;
- :func:`fit_alias`: 20 noiseless NGS pyramid loops on independent screens → σ²_fit+alias;
- :func:`summary`: the runs of one case with the noise model (σ²_RON, σ²_γ from the same D and
  reconstructor the loop used), the model SR curves and the noise propagation factor δ measured
  from the runs (noisy − noiseless residual over the model noise).

Every case senses the same screen (index 0 of the system), so the sensors are compared on the
same turbulence; noise draws are seeded by (seed, system, case, magnitude). The loops themselves
(screens, sensors, reconstructors, controller, stopping rule) are built by
:mod:`lgswfs.stages.loops`, which the loop-noise study shares.

The loops test the noise model, so they estimate as a real system would: the SH with the WCoG
of each noisy frame (its own denominator Σ W I, the weights of the spots dataset), not with the
linear M of the sensitivity model. Every dataset names its loop's frame model and estimator
(attributes ``sensor_model``, ``estimator``); the summary adds the sensitivity's model and
whether the comparison is an independent test or a consistency check (:func:`validation_kind`).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

from ..estimation.performance import noise_variances
from ..loop.controller import PAPER_NOISE_PROPAGATION, Integrator, noise_propagation_factor
from ..loop.end_to_end import (
    LoopResult,
)
from ..optics.modal_basis import fitting_residuals
from ..optics.photometry import photons
from ..pipeline.datasets import inherited_attrs
from ..pipeline.variables import variable
from .common import (
    CASES,
    E2E_MODEL,
    NOISE_MODELS,
    aperture_of,
    modal_basis,
    noise_sums,
    pooled_mean,
    source_of,
)
from .loops import (
    build_loop,
    convergence,
    science_grid,
    screen,
    seed_stream,
    sensor_attrs,
)

log = logging.getLogger(__name__)

MODEL = E2E_MODEL
NAMING_ATTRS = ("sensor_model", "estimator", "sensitivity_model", "validation")
"""Attributes of a case's summary that say what its loop tested (described in
:data:`lgswfs.pipeline.variables.CATALOGUE`)."""


EXACT_FRAME_MODELS = frozenset({"pyramid_exact_diffractive_lgs"})
"""Frame models without approximation beyond their sampling (the exact 3D-LGS pyramid): a
loop with them tests the noise model even when the sensitivity is their own linearisation."""


def validation_kind(sensor_model: str, sensitivity_model: str) -> str:
    """What a loop's comparison with the noise model is (DESIGN §3.6).

    ``consistency_check`` when the loop's frames come from the very model the sensitivity was
    computed with (the frame model ``sensitivity_model`` names before any ``;``): the loop then
    tests the linearisation, the noise statistics and δ, but shares that model's physics and
    cannot find its errors (the pyramid with the LGS sensed with the local model, whether or not
    its sensitivity carries the measured correction). ``independent_test`` otherwise: the SH
    loop's diffractive frames with the per-frame WCoG against the frozen-denominator M, the NGS
    pyramid's diffractive frames against its Jacobian, and the exact 3D-LGS pyramid's frames
    (:data:`EXACT_FRAME_MODELS`) against any pyramid-LGS sensitivity, its own linearisation
    included: they share no approximation with it, only the linear noise propagation is tested.

    Parameters
    ----------
    sensor_model : str
        The loop sensor's frame model (:attr:`LoopSensor.sensor_model`).
    sensitivity_model : str
        The ``lgswfs_model`` of the sensitivity dataset the noise model read.
    """
    frames = sensitivity_model.split(";")[0].strip()
    # the same frame model, possibly with a measured correction (``…_corrected``)
    same = frames == sensor_model or frames.startswith(f"{sensor_model}_")
    if sensor_model in EXACT_FRAME_MODELS:
        same = False  # exact frames share no approximation: only linearity and δ are tested
    return "consistency_check" if same else "independent_test"


def _result_dataset(res: LoopResult, attrs: dict[str, Any]) -> xr.Dataset:
    n = res.residual.size
    status = "diverged" if res.diverged else ("converged" if res.converged else "max_frames")
    sr = np.nan if res.diverged else float(np.exp(-res.mean))
    return xr.Dataset(
        {
            "residual_variance": variable("residual_variance", "frame", res.residual),
            "e2e_residual": variable("e2e_residual", (), res.mean),
            "e2e_residual_sem": variable("e2e_residual_sem", (), res.sem),
            "e2e_strehl": variable("e2e_strehl", (), sr),
            "e2e_strehl_spread": variable(
                "e2e_strehl_spread",
                (),
                float(np.std(res.strehl_frames, ddof=1)) if res.strehl_frames.size > 1 else np.nan,
            ),
        },
        coords={"frame": variable("frame", "frame", np.arange(n, dtype=np.int32))},
        attrs={**attrs, "status": status, "settle_frames": res.settle, "n_frames": n},
    )


def run(
    case: str,
    magnitude: float | None,
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    progress: bool = True,
    threads: int = 1,
) -> xr.Dataset:
    """One E2E loop of a case at one magnitude (None: noiseless)."""
    loop, _ = build_loop(case, cfg, modes_ds, sensor_ds, threads=threads)
    aperture = aperture_of(modes_ds)
    n_ph = (
        None if magnitude is None else float(photons(cfg["photometry"], [magnitude], aperture)[0])
    )
    ron = cfg["ron_electrons"]
    rng = np.random.default_rng(seed_stream(cfg["seed"], "noise", cfg["system"], case, magnitude))
    cv = convergence(cfg)
    label = "noiseless" if magnitude is None else f"m = {magnitude:g}"
    log.info("%s %s: %s photons per frame, settle %d frames", cfg["system"], case, n_ph, cv.settle)
    res = loop.run(n_ph, ron, rng, cv, progress=progress, desc=f"{case} {label}")
    if res.diverged:
        log.warning(
            "%s %s %s: the loop DIVERGED after %d frames",
            cfg["system"],
            case,
            label,
            res.residual.size,
        )
    log.info(
        "%s %s %s: %d frames, mean residual %.4g ± %.2g rad², status %s",
        cfg["system"],
        case,
        label,
        res.residual.size,
        res.mean,
        res.sem,
        "diverged" if res.diverged else ("converged" if res.converged else "max_frames"),
    )
    attrs = {
        "system": cfg["system"],
        "case": case,
        "guide_star": source_of(case),
        "magnitude": np.nan if magnitude is None else float(magnitude),
        "noiseless": int(magnitude is None),
        "n_photons": np.nan if n_ph is None else n_ph,
        "ron_electrons": ron,
        "open_loop_variance": loop.open_loop_variance(),
        "n_modes": loop.n_modes,
        "n_controlled": int(loop.controlled.size),
        "diameter_m": aperture.diameter,
        **sensor_attrs(loop.sensor, sensor_ds),
    }
    return _result_dataset(res, attrs)


def _over_screens(values: np.ndarray, name: str) -> dict[str, tuple]:
    """Dataset variables ``name`` and ``name_sem``: the mean of per-screen residual variances
    (rad²) and its standard error over the screens."""
    return {
        name: variable(name, (), float(values.mean())),
        f"{name}_sem": variable(
            f"{name}_sem", (), float(values.std(ddof=1) / np.sqrt(values.size))
        ),
    }


def _screen_coords(n: int) -> dict[str, tuple]:
    """The ``run`` coordinate of screens 1 … n."""
    return {"run": variable("run", "run", np.arange(1, n + 1, dtype=np.int32))}


def fit_alias(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    pwfs_ngs_ds: xr.Dataset,
    progress: bool = True,
) -> xr.Dataset:
    """σ²_fit+alias: mean converged residual of noiseless NGS pyramid loops on independent
    screens 1 … ``fit_alias_runs`` (paper §3.1)."""
    n = cfg["fit_alias_runs"]
    cv = convergence(cfg)
    means, sems, frames = np.empty(n), np.empty(n), np.empty(n, dtype=np.int32)
    loop, _ = build_loop("pwfs_ngs", cfg, modes_ds, {"sensitivity": pwfs_ngs_ds}, screen_index=1)
    grid = science_grid(modes_ds, cfg["science_samples"])
    for i in range(n):
        if i:  # the sensor, reconstructor and mirror are the same: only the screen changes
            loop.screen = screen(cfg, grid, i + 1)
        res = loop.run(
            None,
            0.0,
            np.random.default_rng(0),
            cv,
            progress=progress,
            desc=f"fit+alias {i + 1}/{n}",
        )
        if res.diverged:
            raise RuntimeError(f"the noiseless NGS loop diverged on screen {i + 1}")
        means[i], sems[i], frames[i] = res.mean, res.sem, res.residual.size
        log.info("fit+alias screen %d: %.4g rad² (%d frames)", i + 1, res.mean, res.residual.size)
    run_dim = ("run",)
    return xr.Dataset(
        {
            "noiseless_residual": variable("noiseless_residual", run_dim, means),
            "noiseless_residual_sem": variable("noiseless_residual_sem", run_dim, sems),
            "n_frames": variable("n_frames", run_dim, frames),
            **_over_screens(means, "fit_alias"),
        },
        coords=_screen_coords(n),
        attrs={
            "system": cfg["system"],
            "diameter_m": float(modes_ds.attrs["diameter_m"]),
            "case": "pwfs_ngs",
            **sensor_attrs(loop.sensor, {"sensitivity": pwfs_ngs_ds}),
        },
    )


def noise_model(
    case: str,
    sensor_ds: Mapping[str, xr.Dataset],
    n_photons: np.ndarray,
    ron: float,
) -> tuple[np.ndarray, np.ndarray]:
    """σ²_RON and σ²_γ per frame (rad², summed over the controlled modes) for the same D and
    reconstructor D⁺ as the loop (paper Eq. 3 with G⁺ = D⁺M for the SH, D⁺ for the pyramid);
    :func:`noise_sums` (of the loop's own D) then :func:`noise_variances`."""
    return noise_variances(noise_sums(case, sensor_ds, loop=True), n_photons, ron)


def summary(
    case: str,
    cfg: Mapping[str, Any],
    runs: Sequence[xr.Dataset],
    noiseless: xr.Dataset,
    fit_alias_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    noise_model_ds: xr.Dataset | None = None,
) -> xr.Dataset:
    """E2E results of a case against the noise model, and δ measured.

    δ measured at a magnitude = (E2E residual − the same loop's noiseless residual) / (σ²_RON +
    σ²_γ of the model); its standard error from the runs' standard errors. The model SR curves
    use the configured δ (``loop.noise_propagation``) on two baselines: σ²_fit+alias of the NGS
    pyramid runs (the paper's), and this loop's own noiseless residual (the same screen and
    sensor as the E2E points, so that only the noise propagation separates them).

    ``model_noise_residual(noise_model, magnitude)``: ``linear`` δσ²_noise, ``residual`` that
    of ``noise_model_ds`` (NaN without it); ``e2e_over_model``: the loops' excess over each;
    ``model_strehl_residual``: the residual model's SR on the loop's own noiseless residual.

    The linear noise model is the sensitivity model of the sensitivity dataset, whatever the
    loop's estimator; the dataset names the loop's frame model and estimator (``sensor_model``,
    ``estimator``, which every run must share), the sensitivity's model and whether the
    comparison is an independent test or a consistency check (:func:`validation_kind`).
    """
    runs = sorted(runs, key=lambda d: d.attrs["magnitude"])
    _check_same_sensor(case, [noiseless, *runs])
    sensitivity_model = str(sensor_ds["sensitivity"].attrs["lgswfs_model"])
    mag, n_ph, e2e, e2e_sem, spread, status, frames = _run_columns(runs)
    ron = cfg["ron_electrons"]
    lp = cfg["loop"]
    delta = noise_propagation_factor(lp["gain"], lp["delay_frames"], lp["noise_propagation"])
    delta_tf = Integrator(lp["gain"], lp["delay_frames"]).noise_propagation()
    s_ron, s_ph = noise_model(case, sensor_ds, n_ph, ron)
    fa = float(fit_alias_ds["fit_alias"])
    base = float(noiseless["e2e_residual"])
    excess = e2e - base
    noise = s_ron + s_ph
    d_meas = excess / noise
    d_sem = np.sqrt(e2e_sem**2 + float(noiseless["e2e_residual_sem"]) ** 2) / noise
    sr = np.where(status == "diverged", np.nan, np.exp(-e2e))
    models = np.stack([delta * noise, _residual_noise(noise_model_ds, mag)])
    m = ("magnitude",)
    return xr.Dataset(
        {
            "n_photons": variable("n_photons", m, n_ph),
            "e2e_residual": variable("e2e_residual", m, e2e),
            "e2e_residual_sem": variable("e2e_residual_sem", m, e2e_sem),
            "e2e_strehl": variable("e2e_strehl", m, sr),
            "e2e_strehl_spread": variable("e2e_strehl_spread", m, spread),
            "e2e_status": variable("e2e_status", m, status),
            "n_frames": variable("n_frames", m, frames),
            "model_sigma2_ron": variable("model_sigma2_ron", m, s_ron),
            "model_sigma2_photon": variable("model_sigma2_photon", m, s_ph),
            **_model_curves(fa, base, delta * noise, delta * s_ph),
            "deviation_strehl": variable("deviation_strehl", m, sr - np.exp(-fa - delta * noise)),
            "deviation_residual": variable("deviation_residual", m, excess - delta * noise),
            "delta_measured": variable("delta_measured", m, d_meas),
            "delta_measured_sem": variable("delta_measured_sem", m, d_sem),
            **_against_noise_models(models, excess, d_sem * noise, base),
        },
        coords={
            "magnitude": variable("magnitude", "magnitude", mag),
            "noise_model": variable("noise_model", "noise_model", np.array(NOISE_MODELS)),
        },
        attrs={
            **inherited_attrs(noiseless),
            "magnitude": np.nan,
            "noiseless_residual": base,
            "fit_alias": fa,
            "fit_alias_runs": int(fit_alias_ds.sizes["run"]),
            "delta_model": delta,
            "delta_transfer_function": delta_tf,
            "delta_paper": PAPER_NOISE_PROPAGATION,
            "n_diverged": int((status == "diverged").sum()),
            "sensitivity_model": sensitivity_model,
            "validation": validation_kind(noiseless.attrs["sensor_model"], sensitivity_model),
        },
    )


def _model_curves(
    fit_alias: float, noiseless: float, noise: np.ndarray, photon: np.ndarray
) -> dict[str, tuple]:
    """The linear model's SR curves on σ²_fit+alias and on the loop's own noiseless residual,
    with its noise δσ² (rad², per magnitude) and its photon part alone."""
    m = ("magnitude",)
    return {
        "model_strehl": variable("model_strehl", m, np.exp(-fit_alias - noise)),
        "model_strehl_photon": variable("model_strehl_photon", m, np.exp(-fit_alias - photon)),
        "model_strehl_own_noiseless": variable(
            "model_strehl_own_noiseless", m, np.exp(-noiseless - noise)
        ),
        "model_strehl_own_noiseless_photon": variable(
            "model_strehl_own_noiseless_photon", m, np.exp(-noiseless - photon)
        ),
    }


def _against_noise_models(
    models: np.ndarray, excess: np.ndarray, excess_sem: np.ndarray, noiseless: float
) -> dict[str, tuple]:
    """Each noise model's noise (rad², (noise_model, magnitude)) and the loops' excess over
    their noiseless residual divided by it, with its standard error; the residual model's SR
    on the loop's noiseless residual (rad²)."""
    nm = ("noise_model", "magnitude")
    return {
        "model_noise_residual": variable("model_noise_residual", nm, models),
        "e2e_over_model": variable("e2e_over_model", nm, excess / models),
        "e2e_over_model_sem": variable("e2e_over_model_sem", nm, excess_sem / models),
        "model_strehl_residual": variable(
            "model_strehl_residual", ("magnitude",), np.exp(-noiseless - models[1])
        ),
    }


def _residual_noise(noise_model_ds: xr.Dataset | None, magnitudes: np.ndarray) -> np.ndarray:
    """The residual noise model's noise at the runs' magnitudes, rad² (NaN without one)."""
    if noise_model_ds is None:
        return np.full(magnitudes.size, np.nan)
    have = noise_model_ds["magnitude"].values
    missing = [f"{m:g}" for m in magnitudes if not np.any(np.isclose(have, m))]
    if missing:
        raise ValueError(
            f"the noise-model dataset has no magnitude {', '.join(missing)}: rerun it "
            "(snakemake --forcerun closed_loop_noise_model)"
        )
    idx = [int(np.argmin(np.abs(have - m))) for m in magnitudes]
    return noise_model_ds["model_noise_residual"].values[idx]


def _check_same_sensor(case: str, runs: Sequence[xr.Dataset]) -> None:
    """Refuse runs that do not name their sensor, or that name different sensors or
    estimators (ValueError saying what to rerun)."""
    if any("sensor_model" not in d.attrs for d in runs):
        raise ValueError(
            f"a {case} run does not name its sensor (made by an older lgswfs): rerun the loops "
            "(snakemake --forcerun closed_loop_run fit_alias)"
        )
    named = {(d.attrs["sensor_model"], d.attrs["estimator"]) for d in runs}
    if len(named) != 1:
        raise ValueError(f"the {case} runs come from different sensors {sorted(named)}: rerun them")


def _run_columns(runs: Sequence[xr.Dataset]) -> tuple[np.ndarray, ...]:
    """Per run (in the order given): magnitude, photons per frame, E2E residual and its
    standard error (rad²), Strehl spread, status and number of frames."""
    return (
        np.array([d.attrs["magnitude"] for d in runs]),
        np.array([d.attrs["n_photons"] for d in runs]),
        np.array([float(d["e2e_residual"]) for d in runs]),
        np.array([float(d["e2e_residual_sem"]) for d in runs]),
        np.array([float(d["e2e_strehl_spread"]) for d in runs]),
        np.array([d.attrs["status"] for d in runs], dtype=object),
        np.array([d.attrs["n_frames"] for d in runs], dtype=np.int32),
    )


def fitting_error(cfg: Mapping[str, Any], modes_ds: xr.Dataset) -> xr.Dataset:
    """σ²_fit: the residual of the least-squares fit of the modal basis to the screens of
    :func:`fit_alias` (1 … ``fit_alias_runs``), without a sensor (paper §3.1: "fitting error
    alone"), piston free (:func:`lgswfs.optics.modal_basis.fitting_residuals`)."""
    grid = science_grid(modes_ds, cfg["science_samples"])
    mask = grid.mask()
    n_modes = modes_ds.sizes["mode"]
    F = modal_basis(modes_ds).mirror.influence_matrix(grid.coordinates, mask).tocsr()
    m2c = modes_ds["m2c"].values[:, :n_modes]
    n = cfg["fit_alias_runs"]
    screens = np.array([screen(cfg, grid, i + 1)[mask] for i in range(n)])
    fit = np.var(fitting_residuals(screens, F, m2c), axis=1)
    for i in range(n):
        log.info("fitting error, screen %d: %.4g rad²", i + 1, fit[i])
    return xr.Dataset(
        {
            "fitting_residual": variable("fitting_residual", ("run",), fit),
            **_over_screens(fit, "fitting"),
        },
        coords=_screen_coords(n),
        attrs={
            "system": cfg["system"],
            "diameter_m": float(modes_ds.attrs["diameter_m"]),
            "n_modes": n_modes,
        },
    )


def noise_propagation_table(
    summaries: Mapping[tuple[str, str], xr.Dataset],
    min_noise: float = 0.05,
    max_noise: float = 1.0,
) -> xr.Dataset:
    """δ measured in the loops, per system and case, beside the transfer-function value and 0.33.

    Per case, the inverse-variance weighted mean of :func:`summary`'s ``delta_measured`` over the
    magnitudes where the model noise δσ²_noise lies between ``min_noise`` and ``max_noise`` rad²:
    large enough to stand out of the frame-to-frame scatter, small enough for the loop to stay
    linear (at SR ≳ 0.05); on the same magnitudes, ``e2e_over_model(system, case,
    noise_model)``: the loops' noise over each noise model's, pooled the same way. Each case
    also carries its loop's frame model, estimator, the model of its sensitivity and the kind of
    comparison (:data:`NAMING_ATTRS`; "" where not run).
    """
    systems = sorted({s for s, _ in summaries})
    cases = [c for c in CASES if any(k[1] == c for k in summaries)]
    dm = np.full((len(systems), len(cases)), np.nan)
    ds_ = np.full_like(dm, np.nan)
    nm = np.zeros(dm.shape, dtype=np.int32)
    names = {k: np.full(dm.shape, "", dtype=object) for k in NAMING_ATTRS}
    run = np.full(dm.shape, "", dtype=object)
    ratio = np.full((len(systems), len(cases), len(NOISE_MODELS)), np.nan)
    ratio_sem = np.full_like(ratio, np.nan)
    delta_model = delta_tf = np.nan
    for (s, c), ds in summaries.items():
        i, j = systems.index(s), cases.index(c)
        for k in NAMING_ATTRS:
            names[k][i, j] = ds.attrs[k]
        run[i, j] = ", ".join(f"{m:g}" for m in ds["magnitude"].values)
        delta_model, delta_tf = ds.attrs["delta_model"], ds.attrs["delta_transfer_function"]
        noise = delta_model * (ds["model_sigma2_ron"] + ds["model_sigma2_photon"]).values
        d, e = ds["delta_measured"].values, ds["delta_measured_sem"].values
        ok = (noise >= min_noise) & (noise <= max_noise) & np.isfinite(d) & (e > 0)
        nm[i, j] = int(ok.sum())
        if ok.any():
            dm[i, j], ds_[i, j] = pooled_mean(d[ok], e[ok])
        for k, name in enumerate(NOISE_MODELS if "e2e_over_model" in ds else ()):
            r = ds["e2e_over_model"].sel(noise_model=name).values
            re = ds["e2e_over_model_sem"].sel(noise_model=name).values
            use = ok & np.isfinite(r) & (re > 0)
            if use.any():
                ratio[i, j, k], ratio_sem[i, j, k] = pooled_mean(r[use], re[use])
    dims = ("system", "case")
    return xr.Dataset(
        {
            "delta_measured": variable("delta_measured", dims, dm),
            "delta_measured_sem": variable("delta_measured_sem", dims, ds_),
            "n_magnitudes": variable("n_magnitudes", dims, nm),
            "magnitudes_run": variable("magnitudes_run", dims, run),
            **{k: variable(k, dims, names[k]) for k in NAMING_ATTRS},
            "delta_transfer_function": variable("delta_transfer_function", (), delta_tf),
            "delta_paper": variable("delta_paper", (), PAPER_NOISE_PROPAGATION),
            "e2e_over_model": variable("e2e_over_model", (*dims, "noise_model"), ratio),
            "e2e_over_model_sem": variable("e2e_over_model_sem", (*dims, "noise_model"), ratio_sem),
        },
        coords={
            "system": variable("system", "system", np.array(systems, dtype=object)),
            "case": variable("case", "case", np.array(cases, dtype=object)),
            "noise_model": variable("noise_model", "noise_model", np.array(NOISE_MODELS)),
        },
        attrs={
            "min_noise_rad2": min_noise,
            "max_noise_rad2": max_noise,
            "delta_model": delta_model,
        },
    )
