"""Study ``loop_noise``: why the E2E loops propagate more noise than the linear model, one
mechanism at a time (issue 21; ``results/studies/loop_noise/{system}/{case}.nc``).

On each of several screens (the fit + alias screens 1 … n), the loop of a case runs without
noise, then at each magnitude in three controlled variants that differ in one thing each:

- ``injected``: the noiseless frames of the loop's sensor plus Gaussian noise in measurement
  space with the noise model's covariance (:class:`~lgswfs.loop.end_to_end.InjectedNoiseSensor`).
  Its noise residual is δ(g·g_i)/g_i² σ²_i per mode, g_i the sensor's optical gains at the
  residual: δ σ²_i where they are 1 — it checks the controller and the run's statistics, and
  measures what the optical gains alone do;
- ``frozen`` (SH with a WCoG only): the noisy diffractive frames through the linear M of the
  sensitivity model (frozen denominator): the frames' own noise (photon noise of the residual's
  images rather than of I0) without the estimator's non-linearity. A pyramid's reduced intensity
  is already linear in the frame (its normalisation is frozen), so there it is ``full``;
- ``full``: the loop as the pipeline runs it (per-frame WCoG, matched filter, exact frames).

The modal optical gains g_i of each variant's estimator are measured by push-pull
(:mod:`lgswfs.loop.optical_gains`) about residual snapshots of the flat wavefront (g = 1 by
calibration: the check), of the noiseless loop and of the ``full`` loop at each magnitude, for a
subset of the controlled modes, and interpolated over the mode index. Each variant's predicted
δ, Σ_i δ(g·g_i)/g_i² σ'²_i / Σ_i σ²_i with σ'²_i its estimator's noise about the residual
(:func:`lgswfs.loop.residual_noise.predicted_mode_noise`), is set beside its measured one:
its residual minus the same screen's noiseless residual, over Σ_i σ²_i (the linear model's
noise before δ). The prediction is diagonal in the modes; where the response about the
residual has cross-talk (the 16 m NGS pyramid at SR 0.13), ``tools/loop_noise_matrix.py``
measures the full matrix.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import scipy.sparse as sp
import xarray as xr

from ..estimation.sensitivity import block_diagonal
from ..loop.controller import Integrator, modal_noise_factor
from ..loop.end_to_end import (
    ClosedLoop,
    Convergence,
    InjectedNoiseSensor,
    LoopSensor,
    ShackHartmannSensor,
    block_mean,
)
from ..loop.optical_gains import geometric_modes, push_pull_gains
from ..loop.residual_noise import modal_variances, predicted_mode_noise
from ..optics.photometry import photons
from ..pipeline.variables import variable
from .common import aperture_of
from .loops import (
    RESIDUAL_MODEL_CASES,
    build_loop,
    fixed_frames,
    residual_sensor,
    science_grid,
    seed_stream,
    sensor_attrs,
)

log = logging.getLogger(__name__)

MODEL = "loop_noise_controlled_variants_push_pull_optical_gains"


def noise_factors(
    case: str, sensor_ds: Mapping[str, xr.Dataset]
) -> tuple[sp.spmatrix, sp.spmatrix, float]:
    """The noise model's covariance of the loop's measurement as factors L (L Lᵀ = C) for RON
    (RON = 1 e⁻, N = 1) and photon noise (N = 1), and the photon fraction N counts.

    Read from the sensitivity dataset the noise model itself reads: the SH's per-subaperture
    slope covariances (M Mᵀ and M diag(I0) Mᵀ), the pyramid's 𝟙 and diag(I0) of its reduced
    intensity.
    """
    s = sensor_ds["sensitivity"]
    if case == "sh_lgs":
        blocks = (s["centroid_cov_ron"].values, s["centroid_cov_photon"].values)
        return *(block_diagonal(np.linalg.cholesky(b)) for b in blocks), 1.0
    i0 = s["reference_intensity"].values.ravel().astype(float)
    return (
        sp.identity(i0.size, format="csr"),
        sp.diags(np.sqrt(i0)).tocsr(),
        float(s.attrs["photon_fraction"]),
    )


def variants(loop: ClosedLoop, factors: tuple) -> dict[str, LoopSensor]:
    """The study's sensors of a loop by name: ``injected`` (noise of the model's covariance,
    ``factors`` of :func:`noise_factors`), ``frozen`` (SH with a WCoG) and ``full``."""
    base = loop.sensor
    out: dict[str, LoopSensor] = {"injected": InjectedNoiseSensor(base, *factors)}
    if isinstance(base, ShackHartmannSensor) and base.weights is not None:
        out["frozen"] = replace(base, frozen_denominator=True)
    out["full"] = base
    return out


def sensor_grid_modes(loop: ClosedLoop, selected: np.ndarray) -> np.ndarray:
    """Phase maps (rad, 1 rad RMS) of the selected controlled modes as the sensor sees them:
    the loop's mirror phase of each mode on the science grid, block-averaged to the sensor's
    sampling as the loop does with the residual."""
    factor = loop.science_samples // loop.sensor.samples
    maps = []
    for i in loop.controlled[selected]:
        u = np.zeros(loop.n_modes)
        u[i] = 1.0
        z = np.zeros(loop.pupil.shape)
        z[loop.pupil] = loop.mode_operator(u)
        maps.append(z if factor == 1 else block_mean(z, factor, loop.pupil))
    return np.asarray(maps)


def _rng(cfg: Mapping[str, Any], *parts: Any) -> np.random.Generator:
    return np.random.default_rng(seed_stream(cfg["seed"], "loop_noise", cfg["system"], *parts))


def one_screen(
    case: str,
    cfg: Mapping[str, Any],
    study: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    index: int,
    progress: bool = True,
    threads: int = 1,
    model_sensor: Any = None,
) -> dict[str, Any]:
    """Every loop of the study on screen ``index`` and the optical gains about its residuals
    (``model_sensor``: the residual noise model's view of the sensor, for its gains beside
    the push-pull ones; built once per case by :func:`compute`).

    Returns
    -------
    dict
        ``noiseless`` (mean, sem) rad²; ``runs`` {variant: (n_mag, 3) mean, sem, diverged};
        ``predicted`` {variant: (n_mag, n_controlled)} the estimators' noise about the
        residual (:func:`predicted_mode_noise`); ``gains`` (n_states, n_selected) for the
        states flat, noiseless, each magnitude, and ``gains_frozen`` (n_mag, n_selected) of
        the frozen estimator (which loses the flux that the residual moves out of the weights,
        where the per-frame WCoG renormalises it; the loop's estimator for other sensors);
        ``variances`` (σ²_RON per mode for RON = 1 e⁻,
        N = 1; σ²_γ for N = 1) of the loop's R; ``selected`` the measured modes; ``attrs`` of
        the sensor.
    """
    loop, _ = build_loop(case, cfg, modes_ds, sensor_ds, screen_index=index, threads=threads)
    base = loop.sensor
    factors = noise_factors(case, sensor_ds)
    sensors = variants(loop, factors)
    cv = fixed_frames(cfg, study["frames"])
    every = max(1, study["frames"] // study["snapshots"])
    label = f"{case} s{index}"
    clean = loop.run(None, 0.0, _rng(cfg, case, index), cv, progress, f"{label} noiseless", every)
    runs, predicted, snaps = _noisy_variants(
        loop, case, sensors, factors, cfg, study, modes_ds, index, cv, every, progress
    )
    selected = geometric_modes(loop.controlled.size, study["optical_gain_modes"])
    maps = sensor_grid_modes(loop, selected)
    states = [np.zeros_like(clean.snapshots[:1]), clean.snapshots, *snaps]
    gains = _optical_gains(loop, base, states, maps, selected, study)
    frozen = sensors.get("frozen")
    return {
        "gains_model": _model_gains(model_sensor, states, selected),
        "noiseless": (clean.mean, clean.sem),
        "runs": runs,
        "gains": gains,
        "gains_frozen": gains[2:]
        if frozen is None
        else _optical_gains(loop, frozen, snaps, maps, selected, study),
        "variances": modal_variances(loop.reconstructor, factors),
        "photon_fraction": factors[2],
        "predicted": predicted,
        "selected": selected,
        "attrs": sensor_attrs(base, sensor_ds),
        "n_controlled": int(loop.controlled.size),
    }


def _noisy_variants(
    loop: ClosedLoop,
    case: str,
    sensors: Mapping[str, LoopSensor],
    factors: tuple,
    cfg: Mapping[str, Any],
    study: Mapping[str, Any],
    modes_ds: xr.Dataset,
    index: int,
    cv: Convergence,
    every: int,
    progress: bool,
) -> tuple[dict, dict, list]:
    """Each variant's loop at each magnitude on the loop's screen: residuals (mean, sem,
    diverged) per variant, the estimators' predicted modal noise about the full loop's
    residuals, and the full loop's residual snapshots (NaN where it diverged)."""
    base = loop.sensor
    mags, ron = study["magnitudes"], cfg["ron_electrons"]
    aperture = aperture_of(modes_ds)
    runs = {name: np.full((len(mags), 3), np.nan) for name in sensors}
    predicted = {v: np.full((len(mags), loop.controlled.size), np.nan) for v in sensors}
    snaps = []
    for j, m in enumerate(mags):
        n_ph = float(photons(cfg["photometry"], [m], aperture)[0])
        for name, sensor in sensors.items():
            loop.sensor = sensor
            rng = _rng(cfg, case, index, name, m)
            desc = f"s{index} m={m:g} {name}"
            res = loop.run(n_ph, ron, rng, cv, progress, desc, every)
            runs[name][j] = res.mean, res.sem, float(res.diverged)
            log.info("screen %d m = %g %s: %.5g ± %.2g rad²", index, m, name, res.mean, res.sem)
        loop.sensor = base
        if res.diverged:  # the last variant is the full loop: no residual to measure about
            snaps.append(np.empty((0, 1, 1)))
            continue
        snaps.append(res.snapshots)
        pred = predicted_mode_noise(loop, base, factors, res.snapshots, n_ph, ron)
        for v in sensors:
            predicted[v][j] = pred[v]
    return runs, predicted, snaps


def _optical_gains(
    loop: ClosedLoop,
    base: LoopSensor,
    states: list[np.ndarray],
    maps: np.ndarray,
    selected: np.ndarray,
    study: Mapping[str, Any],
) -> np.ndarray:
    """Mean push-pull optical gain of the selected modes about each state's residual
    snapshots, (n_states, n_selected); NaN for a state without snapshots (a diverged loop)."""

    def response(phase: np.ndarray) -> np.ndarray:
        return loop.reconstructor @ base.measure(phase, None, 0.0, None)

    a = study["optical_gain_amplitude"]
    return np.array(
        [
            np.full(selected.size, np.nan)
            if s.size == 0 or not np.all(np.isfinite(s))
            else push_pull_gains(response, s, maps, selected, a).mean(axis=0)
            for s in states
        ]
    )


def _model_gains(sensor: Any, states: list[np.ndarray], selected: np.ndarray) -> np.ndarray:
    """The residual noise model's optical gains of the selected modes about each state's
    snapshots (``sensor``: :func:`lgswfs.stages.loops.residual_sensor`, the convolutional
    model for the NGS pyramid, tilt push-pull for the SH), (n_states, n_selected); NaN without
    a sensor or where a state has no snapshot."""
    out = np.full((len(states), selected.size), np.nan)
    if sensor is None:
        return out
    for k, snaps in enumerate(states):
        if snaps.size and np.all(np.isfinite(snaps)):
            out[k] = sensor.sensor_gains(snaps)[selected]
    return out


def compute(
    case: str,
    cfg: Mapping[str, Any],
    study: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    progress: bool = True,
    threads: int = 1,
) -> xr.Dataset:
    """The loop-noise study of one case of a closed-loop system.

    Parameters
    ----------
    case : str
        ``sh_lgs``, ``pwfs_lgs`` or ``pwfs_ngs``.
    cfg : mapping
        The system's closed-loop slice (:func:`lgswfs.pipeline.config.closed_loop_slice`).
    study : mapping
        ``screens`` (screens 1 … n), ``magnitudes``, ``frames`` (after the transient),
        ``snapshots`` (residuals kept per loop for the optical gains), ``optical_gain_modes``
        and ``optical_gain_amplitude`` (rad RMS).
    modes_ds, sensor_ds
        As for :func:`lgswfs.stages.closed_loop.run`.
    """
    screens = np.arange(1, study["screens"] + 1)
    pupil = science_grid(modes_ds, cfg["science_samples"]).mask()
    model_sensor = (
        residual_sensor(case, cfg, modes_ds, sensor_ds, pupil)
        if case in RESIDUAL_MODEL_CASES
        else None
    )
    per = [
        one_screen(case, cfg, study, modes_ds, sensor_ds, int(s), progress, threads, model_sensor)
        for s in screens
    ]
    return _dataset(case, cfg, study, modes_ds, per, screens)


def _dataset(
    case: str,
    cfg: Mapping[str, Any],
    study: Mapping[str, Any],
    modes_ds: xr.Dataset,
    per: list[dict[str, Any]],
    screens: np.ndarray,
) -> xr.Dataset:
    """The study's dataset from the per-screen results of :func:`one_screen`."""
    mags = np.asarray(study["magnitudes"], dtype=float)
    names = list(per[0]["runs"])
    v_ron, v_ph = per[0]["variances"]
    selected = per[0]["selected"]
    D_m = float(modes_ds.attrs["diameter_m"])
    frac = per[0]["photon_fraction"]
    n = photons(cfg["photometry"], mags, aperture_of(modes_ds)) * frac
    ron = cfg["ron_electrons"]
    mode_noise = v_ron[None, :] * ron**2 / n[:, None] ** 2 + v_ph[None, :] / n[:, None]
    states = np.array(["flat", "noiseless", *[f"m{m:g}" for m in mags]], dtype=object)
    gains = np.stack([p["gains"] for p in per], axis=1)  # (state, screen, gain_mode)
    gains_model = np.stack([p["gains_model"] for p in per], axis=1)
    frozen_gains = np.stack([p["gains_frozen"] for p in per], axis=1)  # (mag, screen, mode)
    # each variant's loop runs at its own estimator's optical gains
    variant_gains = np.stack([frozen_gains if v == "frozen" else gains[2:] for v in names])
    lp = cfg["loop"]
    noise_sum = mode_noise.sum(axis=1)
    pred = np.stack(
        [[p["predicted"][v] for p in per] for v in names]
    )  # (variant, screen, mag, mode)
    by_variant = ("loop_variant", "screen", "magnitude")
    return xr.Dataset(
        {
            **_loop_variables(per, names, noise_sum),
            "model_sigma2_total": variable("model_sigma2_total", ("magnitude",), noise_sum),
            "mode_noise": variable("mode_noise", ("magnitude", "controlled_mode"), mode_noise),
            "modal_optical_gain": variable(
                "modal_optical_gain", ("gain_state", "screen", "gain_mode"), gains
            ),
            "modal_optical_gain_model": variable(
                "modal_optical_gain_model", ("gain_state", "screen", "gain_mode"), gains_model
            ),
            "modal_optical_gain_frozen": variable(
                "modal_optical_gain_frozen", ("magnitude", "screen", "gain_mode"), frozen_gains
            ),
            "delta_model": variable(
                "delta_model",
                by_variant,
                _variant_prediction(variant_gains, selected, pred, noise_sum, lp),
            ),
        },
        coords={
            "loop_variant": variable("loop_variant", "loop_variant", np.array(names, dtype=object)),
            "screen": variable("screen", "screen", screens.astype(np.int32)),
            "magnitude": variable("magnitude", "magnitude", mags),
            "controlled_mode": variable(
                "controlled_mode", "controlled_mode", np.arange(mode_noise.shape[1], dtype=np.int32)
            ),
            "gain_state": variable("gain_state", "gain_state", states),
            "gain_mode": variable("gain_mode", "gain_mode", selected.astype(np.int32)),
        },
        attrs={
            "system": cfg["system"],
            "case": case,
            "diameter_m": D_m,
            "ron_electrons": ron,
            "photon_fraction": frac,
            "delta_transfer_function": Integrator(
                lp["gain"], lp["delay_frames"]
            ).noise_propagation(),
            "frames": int(study["frames"]),
            "optical_gain_amplitude": float(study["optical_gain_amplitude"]),
            "n_controlled": per[0]["n_controlled"],
            **per[0]["attrs"],
        },
    )


def _loop_variables(
    per: list[dict[str, Any]], names: list[str], noise_sum: np.ndarray
) -> dict[str, tuple]:
    """The loops' residuals (rad²), divergence and δ_measured = (residual − the screen's
    noiseless residual) / Σσ²_i, with standard errors, as dataset variables."""
    runs = np.stack([[p["runs"][v] for p in per] for v in names])  # (variant, screen, mag, 3)
    noiseless = np.array([p["noiseless"] for p in per])
    excess = runs[..., 0] - noiseless[None, :, 0:1]
    sem = np.sqrt(runs[..., 1] ** 2 + noiseless[None, :, 1:2] ** 2)
    dims = ("loop_variant", "screen", "magnitude")
    return {
        "noiseless_residual": variable("noiseless_residual", ("screen",), noiseless[:, 0]),
        "noiseless_residual_sem": variable("noiseless_residual_sem", ("screen",), noiseless[:, 1]),
        "loop_residual": variable("loop_residual", dims, runs[..., 0]),
        "loop_residual_sem": variable("loop_residual_sem", dims, runs[..., 1]),
        "loop_diverged": variable("loop_diverged", dims, runs[..., 2].astype(np.int8)),
        "delta_measured": variable("delta_measured", dims, excess / noise_sum),
        "delta_measured_sem": variable("delta_measured_sem", dims, sem / noise_sum),
    }


def _variant_prediction(
    gains: np.ndarray,
    selected: np.ndarray,
    mode_noise: np.ndarray,
    noise_sum: np.ndarray,
    loop_cfg: Mapping[str, Any],
) -> np.ndarray:
    """δ each variant should measure: Σ_i δ(g·g_i)/g_i² σ'²_i / Σ_i σ²_i with σ'²_i its
    estimator's noise about the residual (:func:`predicted_mode_noise`), g_i its estimator's
    measured optical gains and σ²_i the linear model's noise. ``gains`` (variant, magnitude,
    screen, gain_mode), ``mode_noise`` (variant, screen, magnitude, mode); returns (variant,
    screen, magnitude)."""
    n_modes = mode_noise.shape[-1]
    out = np.full(mode_noise.shape[:3], np.nan)
    for v, j, s in np.ndindex(*gains.shape[:3]):
        g = gains[v, j, s]
        if not np.all(np.isfinite(g)):
            continue
        g_all = np.interp(np.arange(n_modes), selected, g)
        factor = modal_noise_factor(loop_cfg["gain"], loop_cfg["delay_frames"], g_all)
        out[v, s, j] = (mode_noise[v, s, j] * factor).sum() / noise_sum[j]
    return out


def residual_model_delta(case: xr.Dataset, model: xr.Dataset | None) -> np.ndarray:
    """The residual noise model's δ at a studied case's magnitudes: its noise contribution
    (``model_noise_residual`` of the case's noise-model dataset) over the linear model's
    Σσ²_i, the unit of ``delta_measured`` (NaN without a model or where it did not converge)."""
    mags = case["magnitude"].values
    if model is None:
        return np.full(mags.size, np.nan)
    sel = model.sel(magnitude=mags)
    noise = np.where(sel["model_converged"].values == 1, sel["model_noise_residual"].values, np.nan)
    return noise / case["model_sigma2_total"].values


def table(cases: list[xr.Dataset], models: list[xr.Dataset] | None = None) -> xr.Dataset:
    """The study's cases in one table: per (system, case, magnitude) point, the mean over the
    screens where the loop converged of δ_measured of each variant and of its prediction
    (δ_model), with their standard errors over those screens, how many converged, and the mean
    optical gain of the measured modes, pushed and pulled and as the residual noise model has it
    about the same residuals; with ``models`` (the cases' noise-model datasets, in order) the
    residual noise model's δ (:func:`residual_model_delta`), solved without any loop."""
    variants = ["injected", "frozen", "full"]
    models = list(models) if models is not None else [None] * len(cases)
    residual = np.concatenate(
        [residual_model_delta(ds, m) for ds, m in zip(cases, models, strict=True)]
    )
    rows: dict[str, list] = {k: [] for k in ("system", "case", "magnitude")}
    stats = {k: [] for k in ("d", "d_sem", "og", "og_sem", "g", "gm", "n")}
    for ds in cases:
        for m in ds["magnitude"].values:
            rows["system"].append(ds.attrs["system"])
            rows["case"].append(ds.attrs["case"])
            rows["magnitude"].append(float(m))
            d = _per_variant(ds, "delta_measured", m, variants)
            stats["d"].append([_mean_sem(x)[0] for x in d])
            stats["d_sem"].append([_mean_sem(x)[1] for x in d])
            stats["n"].append([int(np.isfinite(x).sum()) for x in d])
            og = _per_variant(ds, "delta_model", m, variants)
            stats["og"].append([_mean_sem(x)[0] for x in og])
            stats["og_sem"].append([_mean_sem(x)[1] for x in og])
            for key, name in (("g", "modal_optical_gain"), ("gm", "modal_optical_gain_model")):
                gains = ds[name].sel(gain_state=f"m{m:g}").values if name in ds else [np.nan]
                stats[key].append(np.nanmean(gains) if np.isfinite(gains).any() else np.nan)
    point = ("point",)
    both = ("point", "loop_variant")
    tf = [ds.attrs["delta_transfer_function"] for ds in cases for _ in ds["magnitude"].values]
    return xr.Dataset(
        {
            "delta_measured": variable("delta_measured", both, np.array(stats["d"])),
            "delta_measured_sem": variable("delta_measured_sem", both, np.array(stats["d_sem"])),
            "n_converged": variable("n_converged", both, np.array(stats["n"], dtype=np.int32)),
            "delta_model": variable("delta_model", both, np.array(stats["og"])),
            "delta_model_sem": variable("delta_model_sem", both, np.array(stats["og_sem"])),
            "modal_optical_gain": variable("modal_optical_gain", point, np.array(stats["g"])),
            "modal_optical_gain_model": variable(
                "modal_optical_gain_model", point, np.array(stats["gm"])
            ),
            "delta_residual_model": variable("delta_residual_model", point, residual),
            "delta_transfer_function": variable(
                "delta_transfer_function", point, np.array(tf, dtype=float)
            ),
            "system": variable("system", point, np.array(rows["system"], dtype=object)),
            "case": variable("case", point, np.array(rows["case"], dtype=object)),
            "magnitude": variable("magnitude", point, np.array(rows["magnitude"])),
        },
        coords={
            "point": variable("point", "point", np.arange(len(rows["case"]), dtype=np.int32)),
            "loop_variant": variable(
                "loop_variant", "loop_variant", np.array(variants, dtype=object)
            ),
        },
    )


def _per_variant(ds: xr.Dataset, name: str, m: float, variants: list[str]) -> list[np.ndarray]:
    """``name`` at magnitude ``m`` over the screens, per variant (NaN for one the case lacks)."""
    return [
        ds[name].sel(loop_variant=v, magnitude=m).values
        if v in ds["loop_variant"].values
        else np.full(ds.sizes["screen"], np.nan)
        for v in variants
    ]


def _mean_sem(x: np.ndarray) -> tuple[float, float]:
    """Mean and standard error of the finite values (NaN, NaN with fewer than two)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 2:
        return (float(x[0]) if x.size else np.nan), np.nan
    return float(x.mean()), float(x.std(ddof=1) / np.sqrt(x.size))
