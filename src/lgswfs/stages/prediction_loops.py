"""End-to-end loops on a prediction's own telescope (the 40 m): its noise models checked where
they operate (opt-in target ``prediction_loops``; not in the paper, issue 21).

The paper predicts 40 m from the 8 m and 16 m loops, without simulating 40 m. Two of its loops
are cheap enough to run there: the NGS pyramid (a diffractive frame of the 80 × 80 pyramid with
52 modulation points is ≈ 0.3 s) and the SH with the LGS (5000 diffractive LGS spots, ≈ 0.8 s).
They are independent of the models: diffractive frames, photon and read noise drawn per pixel,
the per-frame estimator, the least-squares reconstructor of the prediction's own interaction
matrix, the integrator. Each job runs one screen (screens 1 … n of the system, independent of
the noise model's own), noiseless and at each magnitude, on the same screen and mirror and for
the same frames (:func:`lgswfs.stages.loops.fixed_frames`). The summary compares the loops' noise (the residual at a
magnitude minus the same screen's noiseless residual), averaged over the screens with its
standard error, with the prediction's two noise models (``model_noise_residual`` and the linear
``model_strehl``'s).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

from ..loop.end_to_end import Convergence
from ..optics.photometry import photons
from ..pipeline.variables import variable
from .common import E2E_MODEL, NOISE_MODELS, aperture_of, pooled_mean, screen_noise
from .loops import build_loop, fixed_frames, seed_stream, sensor_attrs

log = logging.getLogger(__name__)

MODEL = E2E_MODEL
CASES = ("sh_lgs", "pwfs_ngs")
"""The cases the loops may run at a prediction's telescope: those whose frames are independent
of the model (the LGS pyramid's 40 m frames would be its local model's own: a consistency
check)."""


def screen_runs(
    case: str,
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    screen_index: int,
    progress: bool = True,
) -> xr.Dataset:
    """The loops of one case on one screen: noiseless, then at each of ``cfg["magnitudes"]``.

    Parameters
    ----------
    case : {"sh_lgs", "pwfs_ngs"}
        The sensor of the loop.
    cfg : mapping
        :func:`lgswfs.pipeline.config.prediction_loops_slice`.
    modes_ds, sensor_ds : xarray.Dataset, mapping
        The telescope's modes and the case's sensor datasets (as the closed loops read them).
    screen_index : int
        The system's screen (1 …; 0 is the closed loops' fig_CL screen).

    Returns
    -------
    xarray.Dataset
        ``noiseless_residual`` and ``e2e_residual(magnitude)``, rad² at the sensing
        wavelength, with their standard errors (over blocks of frames), statuses and frames.
    """
    if case not in CASES:
        raise ValueError(f"case {case!r}: the loops at a prediction's telescope run {CASES}")
    loop, _ = build_loop(case, cfg, modes_ds, sensor_ds, screen_index=screen_index)
    aperture = aperture_of(modes_ds)
    mags = np.asarray(cfg["magnitudes"], dtype=float)
    n_ph = photons(cfg["photometry"], mags, aperture)
    cv = fixed_frames(cfg, cfg["frames"], cfg["settle_frames"])
    out: dict[str, list] = {"mean": [], "sem": [], "status": [], "frames": []}
    for m, n in zip([None, *mags], [None, *n_ph], strict=True):
        res, status = _run_one(loop, case, cfg, screen_index, m, n, cv, progress)
        for k, v in zip(out, (res.mean, res.sem, status, res.residual.size), strict=True):
            out[k].append(v)
    m_dim = ("magnitude",)
    return xr.Dataset(
        {
            "noiseless_residual": variable("noiseless_residual", (), out["mean"][0]),
            "noiseless_residual_sem": variable("noiseless_residual_sem", (), out["sem"][0]),
            "e2e_residual": variable("e2e_residual", m_dim, np.array(out["mean"][1:])),
            "e2e_residual_sem": variable("e2e_residual_sem", m_dim, np.array(out["sem"][1:])),
            "e2e_status": variable("e2e_status", m_dim, np.array(out["status"][1:], dtype=object)),
            "n_frames": variable("n_frames", m_dim, np.array(out["frames"][1:], dtype=np.int32)),
            "n_photons": variable("n_photons", m_dim, np.asarray(n_ph, dtype=float)),
        },
        coords={"magnitude": variable("magnitude", m_dim, mags)},
        attrs={
            "system": cfg["system"],
            "case": case,
            "screen": int(screen_index),
            "noiseless_status": out["status"][0],
            "noiseless_frames": int(out["frames"][0]),
            "ron_electrons": float(cfg["ron_electrons"]),
            "n_modes": loop.n_modes,
            "n_controlled": int(loop.controlled.size),
            "diameter_m": aperture.diameter,
            **sensor_attrs(loop.sensor, sensor_ds),
        },
    )


def _run_one(
    loop: Any,
    case: str,
    cfg: Mapping[str, Any],
    screen_index: int,
    magnitude: float | None,
    n_photons: float | None,
    cv: Convergence,
    progress: bool,
) -> tuple[Any, str]:
    """One loop of :func:`screen_runs` (``magnitude`` None: noiseless) and its status; its
    noise from a seed of the system, case, magnitude and screen."""
    label = "noiseless" if magnitude is None else f"m = {magnitude:g}"
    rng = np.random.default_rng(
        seed_stream(cfg["seed"], "noise", cfg["system"], case, magnitude, "screen", screen_index)
    )
    res = loop.run(
        None if n_photons is None else float(n_photons),
        cfg["ron_electrons"],
        rng,
        cv,
        progress=progress,
        desc=f"{cfg['system']} {case} screen {screen_index} {label}",
    )
    status = "diverged" if res.diverged else ("converged" if res.converged else "max_frames")
    if magnitude is None and res.diverged:
        raise RuntimeError(
            f"the noiseless {case} loop diverged on screen {screen_index} of {cfg['system']}"
        )
    log.info(
        "%s %s screen %d %s: %d frames, mean residual %.4g ± %.2g rad², %s",
        cfg["system"],
        case,
        screen_index,
        label,
        res.residual.size,
        res.mean,
        res.sem,
        status,
    )
    return res, status


def summary(
    case: str,
    runs: Sequence[xr.Dataset],
    prediction: xr.Dataset,
    threshold: float = 0.5,
) -> xr.Dataset:
    """The loops of every screen against the prediction's noise models.

    Per screen and magnitude the loop's noise is its residual minus the same screen's noiseless
    residual; its mean over the screens whose loop converged and the standard error of that
    mean (the screen-to-screen scatter, or the loops' own errors propagated where those are
    larger: a few screens can scatter less than their frames do, by chance) are compared with each
    noise model's noise at the magnitude: ``e2e_over_model(noise_model, magnitude)``, pooled
    (inverse-variance weights) over the magnitudes where every screen converged. The loops'
    limiting magnitude is where their mean noise reaches ln(1 / ``threshold``) rad² (the SR
    at ``threshold`` of its noise-free value, the prediction's criterion), log-linear between
    the bracketing magnitudes.

    Parameters
    ----------
    case : str
        The case of the runs (a case of the prediction).
    runs : sequence of xarray.Dataset
        :func:`screen_runs` of one case, one per screen, the same magnitudes.
    prediction : xarray.Dataset
        The prediction of the system (``results/predictions/{system}.nc``).
    threshold : float
        Fraction of the noise-free SR that defines the limiting magnitude.

    Returns
    -------
    xarray.Dataset
        Dimensions ``screen``, ``magnitude``, ``noise_model``.
    """
    runs = sorted(runs, key=lambda d: d.attrs["screen"])
    mags = runs[0]["magnitude"].values
    _check_runs(case, runs, mags)
    screens = np.array([d.attrs["screen"] for d in runs])
    st = _screen_noise(runs)
    base, mean, sem, n_ok = st["base"], st["mean"], st["sem"], st["n_ok"]
    models = np.stack(
        [_linear_noise(prediction, case, mags), _residual_noise(prediction, case, mags)]
    )
    ratio, ratio_sem = mean / models, sem / models
    pooled, pooled_sem = _pooled(ratio, ratio_sem, n_ok == len(runs))
    limit, limit_err = limiting_magnitude(mags, mean, sem, np.log(1 / threshold))
    pm = prediction.sel(threshold=threshold, case=case)
    model_lims = [float(pm[k]) for k in ("limiting_magnitude", "limiting_magnitude_residual_noise")]
    s, m, nm = ("screen",), ("magnitude",), ("noise_model", "magnitude")
    return xr.Dataset(
        {
            **_screen_variables(st),
            "model_noise_residual": variable("model_noise_residual", nm, models),
            "e2e_over_model": variable("e2e_over_model", nm, ratio),
            "e2e_over_model_sem": variable("e2e_over_model_sem", nm, ratio_sem),
            "e2e_over_model_pooled": variable("e2e_over_model_pooled", ("noise_model",), pooled),
            "e2e_over_model_pooled_sem": variable(
                "e2e_over_model_pooled_sem", ("noise_model",), pooled_sem
            ),
            "e2e_limiting_magnitude": variable("e2e_limiting_magnitude", (), limit),
            "e2e_limiting_magnitude_err": variable("e2e_limiting_magnitude_err", (), limit_err),
            "model_limiting_magnitude": variable("model_limiting_magnitude", nm[:1], model_lims),
        },
        coords={
            "screen": variable("screen", s, screens.astype(np.int32)),
            "magnitude": variable("magnitude", m, mags),
            "noise_model": variable("noise_model", ("noise_model",), np.array(NOISE_MODELS)),
        },
        attrs=_summary_attrs(case, runs, base, prediction, threshold),
    )


def _summary_attrs(
    case: str,
    runs: Sequence[xr.Dataset],
    base: np.ndarray,
    prediction: xr.Dataset,
    threshold: float,
) -> dict[str, Any]:
    """The summary's attributes: what ran, the screens' mean noiseless residual (with its
    screen-to-screen standard error) beside the prediction's σ²_fit+alias."""
    sem = float(base.std(ddof=1) / np.sqrt(base.size)) if base.size > 1 else np.nan
    return {
        "system": runs[0].attrs["system"],
        "case": case,
        "diameter_m": runs[0].attrs["diameter_m"],
        "sensor_model": runs[0].attrs["sensor_model"],
        "estimator": runs[0].attrs["estimator"],
        "validation": "independent",
        "threshold": threshold,
        "noiseless_residual_mean": float(base.mean()),
        "noiseless_residual_sem_screens": sem,
        "prediction_fit_alias": float(prediction.attrs["fit_alias"]),
        "prediction_fit_alias_system": str(prediction.attrs.get("fit_alias_system", "")),
    }


def _check_runs(case: str, runs: Sequence[xr.Dataset], mags: np.ndarray) -> None:
    """Refuse runs of another case or at other magnitudes (ValueError saying to rerun)."""
    for d in runs:
        if d.attrs["case"] != case or not np.array_equal(d["magnitude"].values, mags):
            raise ValueError(
                f"screen {d.attrs['screen']}: a {d.attrs['case']} run at magnitudes "
                f"{d['magnitude'].values.tolist()}, not {case} at {mags.tolist()}: rerun it"
            )


def _screen_variables(st: Mapping[str, np.ndarray]) -> dict[str, tuple]:
    """The per-screen and per-magnitude variables of :func:`summary` from :func:`_screen_noise`."""
    s, m, n = ("screen",), ("magnitude",), ("screen", "magnitude")
    return {
        "noiseless_residual": variable("noiseless_residual", s, st["base"]),
        "noiseless_residual_sem": variable("noiseless_residual_sem", s, st["base_sem"]),
        "e2e_residual": variable("e2e_residual", n, st["e2e"]),
        "e2e_residual_sem": variable("e2e_residual_sem", n, st["e2e_sem"]),
        "e2e_status": variable("e2e_status", n, st["status"].astype(object)),
        "e2e_noise": variable("e2e_noise", n, st["noise"]),
        "e2e_noise_mean": variable("e2e_noise_mean", m, st["mean"]),
        "e2e_noise_sem": variable("e2e_noise_sem", m, st["sem"]),
        "n_converged": variable("n_converged", m, st["n_ok"].astype(np.int32)),
    }


def _screen_noise(runs: Sequence[xr.Dataset]) -> dict[str, np.ndarray]:
    """Per screen (rows) and magnitude: the loops' residuals, statuses and noise; per magnitude
    its mean over the screens, the mean's standard error and the number of screens
    (:func:`lgswfs.stages.common.screen_noise`, for :func:`summary`)."""
    base = np.array([float(d["noiseless_residual"]) for d in runs])
    base_sem = np.array([float(d["noiseless_residual_sem"]) for d in runs])
    e2e = np.stack([d["e2e_residual"].values for d in runs])
    e2e_sem = np.stack([d["e2e_residual_sem"].values for d in runs])
    status = np.stack([d["e2e_status"].values for d in runs]).astype(str)
    return {
        "base": base,
        "base_sem": base_sem,
        "e2e": e2e,
        "e2e_sem": e2e_sem,
        "status": status,
        **screen_noise(base, base_sem, e2e, e2e_sem, status != "diverged"),
    }


def _pooled(
    ratio: np.ndarray, ratio_sem: np.ndarray, use: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse-variance weighted mean of each row of ``ratio`` over the columns ``use`` (and
    finite), with its standard error; NaN for a row with none."""
    pooled = np.full(ratio.shape[0], np.nan)
    pooled_sem = np.full(ratio.shape[0], np.nan)
    for k in range(ratio.shape[0]):
        sel = use & np.isfinite(ratio[k]) & (ratio_sem[k] > 0)
        if sel.any():
            pooled[k], pooled_sem[k] = pooled_mean(ratio[k, sel], ratio_sem[k, sel])
    return pooled, pooled_sem


def _prediction_at(prediction: xr.Dataset, name: str, case: str, mags: np.ndarray) -> np.ndarray:
    """A prediction variable of a case at the loops' magnitudes (on its grid: refused off it)."""
    have = prediction["magnitude"].values
    idx = np.array([int(np.argmin(np.abs(have - m))) for m in mags])
    if not np.allclose(have[idx], mags, rtol=0, atol=1e-9):
        raise ValueError(
            f"the loops' magnitudes {mags.tolist()} are not all on the prediction's grid "
            "(predictions.magnitude_range)"
        )
    return prediction[name].sel(case=case).values[idx]


def _linear_noise(prediction: xr.Dataset, case: str, mags: np.ndarray) -> np.ndarray:
    """The linear model's noise, rad²: −ln(model SR) − σ²_fit+alias."""
    sr = _prediction_at(prediction, "model_strehl", case, mags)
    return -np.log(sr) - float(prediction.attrs["fit_alias"])


def _residual_noise(prediction: xr.Dataset, case: str, mags: np.ndarray) -> np.ndarray:
    """The residual noise model's noise, rad² (NaN where the prediction has none)."""
    return _prediction_at(prediction, "model_noise_residual", case, mags)


def limiting_magnitude(
    mags: np.ndarray, noise: np.ndarray, noise_sem: np.ndarray, level: float
) -> tuple[float, float]:
    """Where a noise that grows with magnitude reaches ``level`` rad², log-linear between the
    first two magnitudes that bracket it, and its error from the bracketing points' standard
    errors (first order). NaN when no pair of finite points brackets it.

    Parameters
    ----------
    mags : numpy.ndarray
        Magnitudes, increasing, (n,).
    noise, noise_sem : numpy.ndarray
        Noise and its standard error, rad², (n,).
    level : float
        Noise at the limit, rad² (ln 2 for the SR at half its noise-free value).

    Returns
    -------
    limit, error : float
        mag.
    """
    for i in range(len(mags) - 1):
        a, b = noise[i], noise[i + 1]
        if not (np.isfinite(a) and np.isfinite(b) and 0 < a <= level < b):
            continue
        la, lb, lv = np.log(a), np.log(b), np.log(level)
        dm = mags[i + 1] - mags[i]
        m = mags[i] + (lv - la) / (lb - la) * dm
        # ∂m/∂ln a and ∂m/∂ln b; σ(ln x) = σ(x) / x
        da = dm * (lv - lb) / (lb - la) ** 2
        db = -dm * (lv - la) / (lb - la) ** 2
        sa = noise_sem[i] / a if np.isfinite(noise_sem[i]) else np.nan
        sb = noise_sem[i + 1] / b if np.isfinite(noise_sem[i + 1]) else np.nan
        return float(m), float(np.hypot(da * sa, db * sb))
    return np.nan, np.nan
