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
    screen_noise,
    source_of,
)
from .loops import (
    build_loop,
    convergence,
    loop_frames,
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


def _status(res: LoopResult) -> str:
    return "diverged" if res.diverged else ("converged" if res.converged else "max_frames")


def _result_dataset(
    results: Sequence[LoopResult], open_loop: Sequence[float], attrs: dict[str, Any]
) -> xr.Dataset:
    """A case's loops at one magnitude, one per screen: per-frame residuals (NaN after a
    screen's last frame), converged means and Strehl per screen; ``status`` is ``diverged`` if
    a screen's loop diverged, ``converged`` if every screen's did."""
    n = max(r.residual.size for r in results)
    frames = np.full((len(results), n), np.nan)
    for row, r in zip(frames, results, strict=True):
        row[: r.residual.size] = r.residual
    status = np.array([_status(r) for r in results], dtype=object)
    spread = [
        float(np.std(r.strehl_frames, ddof=1)) if r.strehl_frames.size > 1 else np.nan
        for r in results
    ]
    mean = np.array([r.mean for r in results])
    s = ("screen",)
    overall = (
        "diverged"
        if "diverged" in status
        else ("converged" if (status == "converged").all() else "max_frames")
    )
    return xr.Dataset(
        {
            "residual_variance": variable("residual_variance", ("screen", "frame"), frames),
            "e2e_residual": variable("e2e_residual", s, mean),
            "e2e_residual_sem": variable("e2e_residual_sem", s, [r.sem for r in results]),
            "e2e_strehl": variable(
                "e2e_strehl", s, np.where(status == "diverged", np.nan, np.exp(-mean))
            ),
            "e2e_strehl_spread": variable("e2e_strehl_spread", s, spread),
            "e2e_status": variable("e2e_status", s, status),
            "n_frames": variable(
                "n_frames", s, np.array([r.residual.size for r in results], dtype=np.int32)
            ),
            "open_loop_variance": variable("open_loop_variance", s, np.asarray(open_loop)),
        },
        coords={
            "screen": variable("screen", s, np.arange(len(results), dtype=np.int32)),
            "frame": variable("frame", "frame", np.arange(n, dtype=np.int32)),
        },
        attrs={**attrs, "status": overall, "settle_frames": results[0].settle},
    )


def _noise_seed(
    cfg: Mapping[str, Any], case: str, magnitude: float | None, index: int
) -> list[int]:
    """The noise draws of a loop: seeded by (seed, system, case, magnitude), and the screen
    from screen 1 on (screen 0 keeps the seeds of the single-screen loops)."""
    parts: list[Any] = [cfg["seed"], "noise", cfg["system"], case, magnitude]
    return seed_stream(*parts, *(("screen", index) if index else ()))


def run(
    case: str,
    magnitude: float | None,
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    progress: bool = True,
    threads: int = 1,
) -> xr.Dataset:
    """The E2E loops of a case at one magnitude (None: noiseless) on the system's screens.

    Screens 0 … n − 1 (n = ``cfg["screens"]``, default 1) with the same sensor, reconstructor
    and mirror: only the screen and the noise draws change, so that the summary's noise (the
    residual minus the same screen's noiseless residual) is a mean over screens with its error.
    Each loop runs ``cfg["frames"]`` frames after its transient, or by the stopping rule where
    the slice has none (:func:`lgswfs.stages.loops.loop_frames`).
    """
    loop, _ = build_loop(case, cfg, modes_ds, sensor_ds, threads=threads)
    grid = science_grid(modes_ds, cfg["science_samples"])
    aperture = aperture_of(modes_ds)
    n_ph = (
        None if magnitude is None else float(photons(cfg["photometry"], [magnitude], aperture)[0])
    )
    ron = cfg["ron_electrons"]
    cv = loop_frames(cfg)
    n_screens = int(cfg.get("screens", 1))
    label = "noiseless" if magnitude is None else f"m = {magnitude:g}"
    log.info(
        "%s %s: %s photons per frame, settle %d frames, %d screens",
        cfg["system"],
        case,
        n_ph,
        cv.settle,
        n_screens,
    )
    results, open_loop = [], []
    for index in range(n_screens):
        if index:  # the sensor, reconstructor and mirror are the same: only the screen changes
            loop.screen = screen(cfg, grid, index)
        rng = np.random.default_rng(_noise_seed(cfg, case, magnitude, index))
        desc = f"{case} {label} screen {index}"
        res = loop.run(n_ph, ron, rng, cv, progress=progress, desc=desc)
        log_level = logging.WARNING if res.diverged else logging.INFO
        log.log(
            log_level,
            "%s %s %s screen %d: %d frames, mean residual %.4g ± %.2g rad², status %s",
            cfg["system"],
            case,
            label,
            index,
            res.residual.size,
            res.mean,
            res.sem,
            _status(res),
        )
        results.append(res)
        open_loop.append(loop.open_loop_variance())
    attrs = {
        "system": cfg["system"],
        "case": case,
        "guide_star": source_of(case),
        "magnitude": np.nan if magnitude is None else float(magnitude),
        "noiseless": int(magnitude is None),
        "n_photons": np.nan if n_ph is None else n_ph,
        "ron_electrons": ron,
        "n_modes": loop.n_modes,
        "n_controlled": int(loop.controlled.size),
        "diameter_m": aperture.diameter,
        **sensor_attrs(loop.sensor, sensor_ds),
    }
    return _result_dataset(results, open_loop, attrs)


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

    Every run holds the same screens (:func:`_e2e_variables`: the loops' noise is a mean over
    them); the attribute ``noiseless_residual`` is the mean noiseless residual. δ measured =
    ``e2e_noise_mean`` / (σ²_RON + σ²_γ of the model). The model SR curves use the configured
    δ (``loop.noise_propagation``) on two baselines: σ²_fit+alias of the NGS pyramid runs (the
    paper's), and this loop's own mean noiseless residual (the same screens and sensor as the
    E2E points, so that only the noise propagation separates them).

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
    _check_same_screens(case, noiseless, runs)
    sensitivity_model = str(sensor_ds["sensitivity"].attrs["lgswfs_model"])
    col = _run_columns(runs)
    mag, n_ph, status = col["magnitude"], col["n_photons"], col["status"]
    ron = cfg["ron_electrons"]
    lp = cfg["loop"]
    delta = noise_propagation_factor(lp["gain"], lp["delay_frames"], lp["noise_propagation"])
    delta_tf = Integrator(lp["gain"], lp["delay_frames"]).noise_propagation()
    s_ron, s_ph = noise_model(case, sensor_ds, n_ph, ron)
    fa = float(fit_alias_ds["fit_alias"])
    base = float(noiseless["e2e_residual"].mean())
    e2e_vars = _e2e_variables(col, noiseless)
    excess, excess_sem = e2e_vars["e2e_noise_mean"][1], e2e_vars["e2e_noise_sem"][1]
    sr = e2e_vars["e2e_strehl"][1]
    noise = s_ron + s_ph
    models = np.stack([delta * noise, _residual_noise(noise_model_ds, mag)])
    m = ("magnitude",)
    return xr.Dataset(
        {
            "n_photons": variable("n_photons", m, n_ph),
            **e2e_vars,
            "model_sigma2_ron": variable("model_sigma2_ron", m, s_ron),
            "model_sigma2_photon": variable("model_sigma2_photon", m, s_ph),
            **_model_curves(fa, base, delta * noise, delta * s_ph),
            "deviation_strehl": variable("deviation_strehl", m, sr - np.exp(-fa - delta * noise)),
            "deviation_residual": variable("deviation_residual", m, excess - delta * noise),
            "delta_measured": variable("delta_measured", m, excess / noise),
            "delta_measured_sem": variable("delta_measured_sem", m, excess_sem / noise),
            **_against_noise_models(models, excess, excess_sem, base),
        },
        coords={
            "magnitude": variable("magnitude", "magnitude", mag),
            "screen": variable("screen", "screen", noiseless["screen"].values),
            "noise_model": variable("noise_model", "noise_model", np.array(NOISE_MODELS)),
        },
        attrs={
            **inherited_attrs(noiseless),
            "magnitude": np.nan,
            "noiseless_residual": base,
            "n_screens": int(noiseless.sizes["screen"]),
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


def _e2e_variables(col: Mapping[str, np.ndarray], noiseless: xr.Dataset) -> dict[str, tuple]:
    """The loops' variables of :func:`summary` per magnitude from :func:`_run_columns`: the
    noise on each screen and its mean over the screens (:func:`screen_noise`), the mean residual
    (the mean noiseless residual + that noise) and its SR, NaN where a screen's loop diverged."""
    st = screen_noise(
        noiseless["e2e_residual"].values,
        noiseless["e2e_residual_sem"].values,
        col["e2e"].T,
        col["e2e_sem"].T,
        col["e2e_status"].T != "diverged",
    )
    status = col["status"]
    base = float(noiseless["e2e_residual"].mean())
    e2e = np.where(status == "diverged", np.nan, base + st["mean"])
    m = ("magnitude",)
    return {
        "e2e_residual": variable("e2e_residual", m, e2e),
        "e2e_noise": variable("e2e_noise", ("screen", "magnitude"), st["noise"]),
        "e2e_noise_mean": variable("e2e_noise_mean", m, st["mean"]),
        "e2e_noise_sem": variable("e2e_noise_sem", m, st["sem"]),
        "n_converged": variable("n_converged", m, st["n_ok"].astype(np.int32)),
        "e2e_strehl": variable("e2e_strehl", m, np.exp(-e2e)),
        "e2e_strehl_spread": variable("e2e_strehl_spread", m, col["spread"]),
        "e2e_status": variable("e2e_status", m, status),
        "n_frames": variable("n_frames", m, col["frames"]),
    }


def _check_same_screens(case: str, noiseless: xr.Dataset, runs: Sequence[xr.Dataset]) -> None:
    """Refuse runs on other screens than the noiseless run's (ValueError saying what to rerun)."""
    screens = noiseless["screen"].values
    if any(not np.array_equal(d["screen"].values, screens) for d in runs):
        raise ValueError(
            f"the {case} runs are not all on the noiseless run's screens {screens.tolist()}: "
            "rerun them (snakemake --forcerun closed_loop_run)"
        )


def _run_columns(runs: Sequence[xr.Dataset]) -> dict[str, np.ndarray]:
    """Per run (in the order given): ``magnitude``, ``n_photons``, its status over the screens
    (``status``: diverged if a screen's loop diverged), frames summed over the screens, the mean
    frame-to-frame Strehl spread; per run and screen (run, screen): ``e2e`` and ``e2e_sem``
    (rad²), ``e2e_status``."""
    return {
        "magnitude": np.array([d.attrs["magnitude"] for d in runs]),
        "n_photons": np.array([d.attrs["n_photons"] for d in runs]),
        "status": np.array([d.attrs["status"] for d in runs], dtype=object),
        "frames": np.array([int(d["n_frames"].sum()) for d in runs], dtype=np.int32),
        "spread": np.array([float(np.nanmean(d["e2e_strehl_spread"].values)) for d in runs]),
        "e2e": np.stack([d["e2e_residual"].values for d in runs]),
        "e2e_sem": np.stack([d["e2e_residual_sem"].values for d in runs]),
        "e2e_status": np.stack([d["e2e_status"].values for d in runs]).astype(str),
    }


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


def pooled_over_screens(ratios: np.ndarray, sem: np.ndarray) -> tuple[float, float]:
    """A ratio pooled over magnitudes whose loops ran on the same screens.

    The inverse-variance weighted mean over the magnitudes of the screens' mean ratio, as
    :func:`lgswfs.stages.common.pooled_mean`. Its error is not that function's: the magnitudes
    share the screens, so their screen-to-screen errors are correlated (a screen that leaves a
    larger residual propagates more noise at every magnitude). So each screen's ratios are
    pooled with the same weights, and the error is the larger of their scatter over √n and the
    independent-errors value.

    Parameters
    ----------
    ratios : numpy.ndarray
        Per screen and magnitude, (n_screens, n_magnitudes): loop noise over model noise.
    sem : numpy.ndarray
        The standard errors of the screens' mean ratio per magnitude, (n_magnitudes,).

    Returns
    -------
    tuple of float
        The pooled ratio and its standard error.
    """
    mean, independent = pooled_mean(np.nanmean(ratios, axis=0), sem)
    w = 1.0 / np.asarray(sem) ** 2
    per_screen = np.nansum(w * ratios, axis=1) / w.sum()
    if per_screen.size < 2 or not np.isfinite(ratios).all():
        return mean, independent
    return mean, float(max(independent, per_screen.std(ddof=1) / np.sqrt(per_screen.size)))


def noise_propagation_table(
    summaries: Mapping[tuple[str, str], xr.Dataset],
    min_noise: float = 0.05,
    max_noise: float = 1.0,
) -> xr.Dataset:
    """δ measured in the loops, per system and case, beside the transfer-function value and 0.33.

    Per case, the inverse-variance weighted mean of :func:`summary`'s ``delta_measured`` over the
    magnitudes where every screen's loop converged and the model noise δσ²_noise lies between ``min_noise`` and ``max_noise`` rad²:
    large enough to stand out of the frame-to-frame scatter, small enough for the loop to stay
    linear (at SR ≳ 0.05); on the same magnitudes, ``e2e_over_model(system, case,
    noise_model)``: the loops' noise over each noise model's, pooled the same way (errors:
    :func:`pooled_over_screens`). Each case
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
        converged = ds["e2e_status"].values != "diverged" if "e2e_status" in ds else True
        ok = (noise >= min_noise) & (noise <= max_noise) & np.isfinite(d) & (e > 0) & converged
        nm[i, j] = int(ok.sum())
        screens = ds["e2e_noise"].values if "e2e_noise" in ds else None
        if ok.any():
            # δ per screen: its noise over Σσ² (noise is δ_model Σσ²)
            per_screen = d[None] if screens is None else screens * delta_model / noise
            dm[i, j], ds_[i, j] = pooled_over_screens(per_screen[:, ok], e[ok])
        for k, name in enumerate(NOISE_MODELS if "e2e_over_model" in ds else ()):
            r = ds["e2e_over_model"].sel(noise_model=name).values
            re = ds["e2e_over_model_sem"].sel(noise_model=name).values
            use = ok & np.isfinite(r) & (re > 0)
            if use.any():
                model = ds["model_noise_residual"].sel(noise_model=name).values
                per_screen = r[None] if screens is None else screens / model
                ratio[i, j, k], ratio_sem[i, j, k] = pooled_over_screens(
                    per_screen[:, use], re[use]
                )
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
