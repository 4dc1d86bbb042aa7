"""LTAO approximations (paper §3.3): the noise of each sensor replaced by the combination of an
asterism's LGS (:mod:`lgswfs.stages.asterism`), with the same estimator as the single sensor, so
that single and LTAO differ only by the number of LGS; a RON sweep; a sub-electron pyramid; the
ideal "Ingot" (a pyramid that sees a non-elongated 1″ spot from every LGS).

The systems (``sensor_system`` of ``results/predictions/ltao.nc``):

- ``sh_single``, ``pwfs_single``: the single sensors of the prediction stage (SH: WCoG centroids
  with the design's weighting and optical gains, least squares on the centroids; pyramid: least
  squares D⁺ on the reduced intensity, paper Eq. 1).
- ``sh_ltao``: the same centroids of every LGS combined per subaperture by the GLS weighted with
  their RON covariances (paper App. C), then the same least squares. Both noises go through this
  one estimator (photon noise with the RON weights).
- ``pwfs_ltao``: the single pyramid's estimator on the intensities of all the LGS: the least
  squares of the stacked reduced intensities, i.e. per pupil pixel the GLS of its tilt from the
  4 N intensities (Jacobians J_i, RON covariance 𝟙) and a modal least squares weighted by each
  pixel's information Σ_i J_iᵀJ_i (:func:`lgswfs.estimation.performance.score_noise_sums`). One LGS gives
  ``pwfs_single`` exactly (checked on every run); N identical LGS 1/N of it.
- ``ingot_ltao``: ``pwfs_ltao`` with the round spot's Jacobians for every LGS.
- the paper's routes, kept as labelled variants: ``sh_ltao_per_noise`` (each noise combined with
  its own GLS weights, as paper App. C and Table 2: the RON and photon variances then come from
  two different estimators); ``pwfs_ltao_slopes``, ``pwfs_single_slopes`` and
  ``ingot_ltao_slopes`` (the pyramid in slope space, S·D_I with S the local model's slopes
  operator, unit response to a pixel's own tilt, and per-noise GLS of the slopes). The slopes
  give every pixel the same weight whatever its noise, which loses information (0.4 mag at 40 m
  with the stand-in profile).

The pyramid's routes need the local model's relation D = J T (T: the modes' local tilts), which
holds for the ``local`` and ``local_corrected`` models (the corrected columns are T c); T is
recovered from the stored D with the per-pixel least-squares tilt estimator
(:func:`lgswfs.pyramid.local.tilt_estimator`). The pyramid's systems depend on nothing of the
SH: they are their own dataset (:func:`pyramid_systems`, ``results/{vdir}predictions/
ltao_pyramid.nc``), computed once for every variant that keeps the baseline's pyramid.

Per-frame noise for N_ph photons and a RON σ: σ²(N_ph, σ) = V_RON σ² / N_ph² + V_γ / N_ph,
V = Σ over the controlled modes of the estimator's modal covariance for RON (σ = 1, N_ph = 1) and
photon noise (N_ph = 1).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..estimation.gls import gls_covariance
from ..estimation.performance import (
    block_noise_sums,
    first_crossing,
    limiting_magnitudes,
    score_noise_sums,
)
from ..loop.controller import noise_propagation_factor
from ..optics.aperture import from_config as aperture_from_config
from ..optics.photometry import photons
from ..pipeline.variables import variable
from ..pyramid import local as pyramid_local
from ..pyramid.local import slopes_matrix
from .common import NOISE_SUMS, read_noise_sums

CONSISTENCY_RTOL = 1e-6
"""Largest relative difference allowed between a single sensor's sums as the prediction stage
computed them and as the LTAO route computes them for one LGS."""


def _same(route: tuple[float, ...], stored: tuple[float, ...], what: str) -> None:
    """Raise ValueError if (V_RON, V_γ) of the LTAO route (``route``) and of the single sensor
    (``stored``) differ by more than :data:`CONSISTENCY_RTOL`."""
    r, s = np.asarray(route[:2]), np.asarray(stored[:2])
    if not np.allclose(r, s, rtol=CONSISTENCY_RTOL, atol=0):
        raise ValueError(
            f"{what}: the LTAO route with one LGS gives V_RON, V_γ = {r[0]:.6g}, {r[1]:.6g}, the "
            f"prediction stage {s[0]:.6g}, {s[1]:.6g}: the single sensor and the asterism's "
            "first LGS are not the same sensor"
        )


def local_tilts(pw_sensitivity: xr.Dataset) -> np.ndarray:
    """T, the local tilts of the modes (arcsec per rad RMS, (2 n_pix, n_modes)), from the LGS
    pyramid's interaction matrix D = J T and its tilt Jacobian J
    (:func:`lgswfs.pyramid.local.local_tilts`).

    Raises
    ------
    ValueError
        If D is not of that form (an exact diffractive model): the LTAO routes need the local
        model.
    """
    try:
        return pyramid_local.local_tilts(
            pw_sensitivity["interaction_matrix"].values,
            pw_sensitivity["tilt_jacobian"].values,
            CONSISTENCY_RTOL,
        )
    except ValueError as err:
        raise ValueError(
            f"the pyramid's {err} (lgs_model {pw_sensitivity.attrs.get('lgs_model')!r}): the "
            "LTAO routes need lgs_model local or local_corrected"
        ) from None


PYRAMID_SYSTEMS = (
    "pwfs_single",
    "pwfs_ltao",
    "ingot_ltao",
    "pwfs_single_slopes",
    "pwfs_ltao_slopes",
    "ingot_ltao_slopes",
)
"""The pyramid's systems: they depend on the pyramid and its asterism only, so they are a
dataset of their own (:func:`pyramid_systems`, rule ``ltao_pyramid``) that a variant which does
not change the pyramid reads from the baseline."""


def pyramid_systems(
    pw_sums: xr.Dataset, pw_sensitivity: xr.Dataset, pw_asterism: xr.Dataset
) -> xr.Dataset:
    """V_RON, V_γ and the photon fraction of the pyramid's systems (:data:`PYRAMID_SYSTEMS`).

    Parameters
    ----------
    pw_sums : xarray.Dataset
        The single LGS pyramid's noise sums (:func:`lgswfs.stages.predictions.sensor_noise_sums`):
        the score route with the asterism's first LGS must give them (checked).
    pw_sensitivity : xarray.Dataset
        Its LGS sensitivity (local model: D = J T).
    pw_asterism : xarray.Dataset
        Its asterism (:mod:`lgswfs.stages.asterism`).
    """
    single = read_noise_sums(pw_sums)
    n = pw_asterism.sizes["lgs"]
    fraction = single[2]  # every route uses the same pixels

    # the single sensor's estimator (the scores of the pixels)
    T = local_tilts(pw_sensitivity)
    w_ron = pw_asterism["single_score_cov_ron"].values
    w_ph = pw_asterism["single_score_cov_photon"].values
    _same(score_noise_sums(T, w_ron[0], w_ron[0], w_ph[0]), single, "PWFS")
    ltao = score_noise_sums(T, w_ron.sum(0), w_ron.sum(0), w_ph.sum(0))
    r_ron = pw_asterism["round_score_cov_ron"].values
    ingot = score_noise_sums(T, r_ron, r_ron, pw_asterism["round_score_cov_photon"].values)

    # the paper's slopes route: its three systems share S·D_I (one factorisation)
    S = slopes_matrix(pw_sensitivity["slopes_coefficient"].values)
    slopes = block_noise_sums(
        np.asarray(S @ pw_sensitivity["interaction_matrix"].values),
        pw_sensitivity["slope_cov_ron"].values,
        pw_sensitivity["slope_cov_photon"].values,
        pw_asterism["gls_cov_ron"].values,
        pw_asterism["gls_cov_photon"].values,
        pw_asterism["round_cov_ron"].values / n,
        pw_asterism["round_cov_photon"].values / n,
    )
    sums = {
        "pwfs_single": single,
        "pwfs_ltao": (*ltao, fraction),
        "ingot_ltao": (ingot[0] / n, ingot[1] / n, fraction),
        "pwfs_single_slopes": (*slopes[0:2], fraction),
        "pwfs_ltao_slopes": (*slopes[2:4], fraction),
        "ingot_ltao_slopes": (*slopes[4:6], fraction),
    }
    return sums_dataset(sums)


def sums_dataset(sums: Mapping[str, tuple[float, float, float]]) -> xr.Dataset:
    """System → (V_RON, V_γ, photon fraction) as a dataset along ``sensor_system``."""
    names = list(sums)
    data = {
        v: variable(v, ("sensor_system",), [sums[c][k] for c in names])
        for k, v in enumerate(NOISE_SUMS)
    }
    coords = {
        "sensor_system": variable("sensor_system", "sensor_system", np.array(names, dtype=object))
    }
    return xr.Dataset(data, coords=coords)


def systems(
    prediction: xr.Dataset,
    sh_calibration: xr.Dataset,
    sh_asterism: xr.Dataset,
    pyramid: xr.Dataset,
) -> dict[str, tuple[float, float, float]]:
    """(V_RON, V_γ, photon fraction) of every system of the module's list, in its order: the
    SH's from its calibration and asterism, the pyramid's read from its :func:`pyramid_systems`
    dataset (``pyramid``). The prediction's SH must be the asterism's first launcher (checked;
    that both are the LTAO's designs is checked at start-up, :mod:`lgswfs.pipeline.config`)."""
    sh_single = tuple(float(prediction[v].sel(case="sh_lgs")) for v in NOISE_SUMS)
    # one factorisation for the single sensor (check) and the three combinations
    a_ron, a_ph = sh_asterism["single_cov_ron"].values, sh_asterism["single_cov_photon"].values
    sh = block_noise_sums(
        sh_calibration["interaction_matrix"].values,
        a_ron[0],
        a_ph[0],
        sh_asterism["gls_cov_ron"].values,
        gls_covariance(a_ph, weighting=a_ron),
        sh_asterism["gls_cov_photon"].values,
    )
    _same(sh[0:2], sh_single, "SH")
    pw = {
        c: tuple(float(pyramid[v].sel(sensor_system=c)) for v in NOISE_SUMS)
        for c in PYRAMID_SYSTEMS
    }
    return {
        "sh_single": sh_single,
        "sh_ltao": (*sh[2:4], 1.0),
        **{c: pw[c] for c in PYRAMID_SYSTEMS[:3]},
        "sh_ltao_per_noise": (sh[2], sh[4], 1.0),
        **{c: pw[c] for c in PYRAMID_SYSTEMS[3:]},
    }


HEADLINE = ("sh_ltao", "pwfs_ltao")
"""The LTAO systems whose difference is the paper's conclusion (§3.3), like for like."""

PAPER_ROUTES = ("sh_ltao_per_noise", "pwfs_ltao_slopes")
"""The same comparison in the paper's routes (per-noise GLS; the pyramid's slopes)."""


def ron_crossing(rons: np.ndarray, pwfs_minus_sh: np.ndarray) -> tuple[float, str]:
    """The RON above which the pyramid system's limiting magnitude is above the SH one's, and
    what the value means."""
    x = first_crossing(rons, pwfs_minus_sh)
    if np.isnan(x):
        return x, "the SH system is ahead over the whole sweep"
    if x == rons[0]:
        return x, "the pyramid system is ahead over the whole sweep"
    return x, "RON above which the pyramid system is ahead"


def residual_ratio(prediction: xr.Dataset, system: str) -> np.ndarray:
    """The single sensor's noise ratio residual / linear model (``noise_ratio_residual`` of a
    prediction with the residual noise model, on its magnitudes) that an LTAO system of the
    same sensor takes.

    The same ratio at the same magnitude: each LGS of the asterism gives its sensor the single
    sensor's photons per subaperture, hence its estimator statistics, and the optical gains do
    not move with the noise level where the limits are read (40 m: the SH's mean gain 0.927 to
    0.926, the LGS pyramid's 0.995, from m = 5 to 10), so the lower noise of the combination
    does not change them."""
    case = "sh_lgs" if system.startswith("sh_") else "pwfs_lgs"
    return prediction["noise_ratio_residual"].sel(case=case).values


def _ratios(prediction: xr.Dataset, mags: np.ndarray, cases: list[str]) -> dict[str, np.ndarray]:
    """Each system's :func:`residual_ratio`, interpolated onto ``mags``. Where the single
    sensor's loop is lost (an infinite ratio) the last finite ratio is held: the combination,
    whose noise is lower, is not lost there."""
    at = prediction["magnitude"].values
    out = {}
    for c in cases:
        r = residual_ratio(prediction, c)
        finite = np.isfinite(r)
        out[c] = np.interp(mags, at[finite], r[finite])
    return out


def _residual_variables(
    mags: np.ndarray,
    ratios: Mapping[str, np.ndarray],
    noise: Callable[[str, float], np.ndarray],
    rons: tuple[float, np.ndarray],
    fit_alias: float,
    thresholds: np.ndarray,
) -> dict[str, tuple]:
    """Each system's SR and limiting magnitudes with the residual model's ratio (``ratios``:
    system → ratio on ``mags``) applied to its linear noise at the RON ``rons[0]``, and the
    pyramid LTAO system's limits at the sub-electron RONs ``rons[1]``."""
    ron, subs = rons
    sr = np.array([np.exp(-fit_alias - ratios[c] * noise(c, ron)) for c in ratios])
    sub = [np.exp(-fit_alias - ratios["pwfs_ltao"] * noise("pwfs_ltao", r)) for r in subs]
    return {
        "limiting_magnitude_subelectron_residual_noise": variable(
            "limiting_magnitude_subelectron_residual_noise",
            ("sub_electron_ron", "threshold"),
            np.array([limiting_magnitudes(mags, s, thresholds) for s in sub]),
        ),
        "model_strehl_residual_noise": variable(
            "model_strehl_residual_noise", ("sensor_system", "magnitude"), sr
        ),
        "limiting_magnitude_residual_noise": variable(
            "limiting_magnitude_residual_noise",
            ("sensor_system", "threshold"),
            np.array([limiting_magnitudes(mags, s, thresholds) for s in sr]),
        ),
    }


def curves(
    cfg: Mapping[str, Any],
    sums: Mapping[str, tuple[float, float, float]],
    fit_alias: float,
    prediction: xr.Dataset | None = None,
) -> xr.Dataset:
    """SR curves of the systems at the configured RON, their limiting magnitudes at each
    threshold, the pyramid LTAO system at each sub-electron RON, and the limiting magnitudes of
    the LTAO systems against RON, with the RON where the pyramid system overtakes the SH one.

    Parameters
    ----------
    cfg : mapping
        :func:`lgswfs.pipeline.config.ltao_slice`: ``magnitudes``, ``photometry``, ``diameter_m``,
        ``loop``, ``limiting_fractions`` (thresholds, fractions of the noise-free SR),
        ``ron_electrons``, ``sub_electron_ron`` (list, e⁻), ``ron_sweep_electrons``.
    sums : mapping
        System → (V_RON, V_γ, photon fraction) (:func:`systems`).
    fit_alias : float
        σ²_fit+alias, rad².
    prediction : xarray.Dataset, optional
        The single sensors' prediction: with a residual noise model, every system's curves and
        limits with it too (``model_strehl_residual_noise``, ``limiting_magnitude_residual_noise``,
        ``limiting_magnitude_subelectron_residual_noise``; :func:`residual_ratio`); the RON
        sweep stays linear.
    """
    mags = np.asarray(cfg["magnitudes"], dtype=float)
    lp = cfg["loop"]
    delta = noise_propagation_factor(lp["gain"], lp["delay_frames"], lp["noise_propagation"])
    fractions = np.asarray(cfg["limiting_fractions"], dtype=float)
    thresholds = fractions * np.exp(-fit_alias)
    ron0 = cfg["ron_electrons"]
    subs = np.asarray(cfg["sub_electron_ron"], dtype=float)
    rons = np.asarray(cfg["ron_sweep_electrons"], dtype=float)
    cases = list(sums)
    n_ph = photons(cfg["photometry"], mags, aperture_from_config(cfg))
    noise = _noise_model(n_ph, sums, delta)

    def strehl(name: str, ron: float) -> np.ndarray:
        return np.exp(-fit_alias - noise(name, ron))

    sr = np.array([strehl(c, ron0) for c in cases])
    lim = np.array([limiting_magnitudes(mags, s, thresholds) for s in sr])
    sr_sub = np.array([strehl("pwfs_ltao", r) for r in subs])
    lim_sub = np.array([limiting_magnitudes(mags, s, thresholds) for s in sr_sub])
    ltao = [c for c in (*HEADLINE, *PAPER_ROUTES) if c in sums]
    data = {
        "model_strehl": variable("model_strehl", ("sensor_system", "magnitude"), sr),
        "limiting_magnitude": variable("limiting_magnitude", ("sensor_system", "threshold"), lim),
        "v_ron": variable("v_ron", ("sensor_system",), [sums[c][0] for c in cases]),
        "v_photon": variable("v_photon", ("sensor_system",), [sums[c][1] for c in cases]),
        "photon_fraction": variable(
            "photon_fraction", ("sensor_system",), [sums[c][2] for c in cases]
        ),
        "model_strehl_subelectron": variable(
            "model_strehl_subelectron", ("sub_electron_ron", "magnitude"), sr_sub
        ),
        "limiting_magnitude_subelectron": variable(
            "limiting_magnitude_subelectron", ("sub_electron_ron", "threshold"), lim_sub
        ),
        **_ron_sweep(mags, strehl, ltao, rons, thresholds),
    }
    if prediction is not None and "noise_ratio_residual" in prediction:
        ratios = _ratios(prediction, mags, cases)
        data.update(_residual_variables(mags, ratios, noise, (ron0, subs), fit_alias, thresholds))
    coords = {
        "sensor_system": variable("sensor_system", "sensor_system", np.array(cases, dtype=object)),
        "magnitude": variable("magnitude", "magnitude", mags),
        "threshold": variable("threshold", "threshold", fractions),
        "sub_electron_ron": variable("sub_electron_ron", "sub_electron_ron", subs),
        "ltao": variable("ltao", "ltao", np.array(ltao, dtype=object)),
        "ron": variable("ron", "ron", rons),
    }
    attrs = {
        "fit_alias": fit_alias,
        "delta": delta,
        "ron_electrons": ron0,
        "diameter_m": cfg["diameter_m"],
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _noise_model(
    n_photons: np.ndarray, sums: Mapping[str, tuple[float, float, float]], delta: float
) -> Callable[[str, float], np.ndarray]:
    """The linear noise δ (V_RON σ²/N² + V_γ/N) of a system at a RON σ (e⁻), rad², per
    magnitude, N the photons per frame (``n_photons``) times the system's fraction."""

    def noise(name: str, ron: float) -> np.ndarray:
        v_ron, v_ph, frac = sums[name]
        n = n_photons * frac
        return delta * (v_ron * ron**2 / n**2 + v_ph / n)

    return noise


def _ron_sweep(
    mags: np.ndarray,
    strehl: Callable[[str, float], np.ndarray],
    ltao: list[str],
    rons: np.ndarray,
    thresholds: np.ndarray,
) -> dict[str, tuple]:
    """The LTAO systems' limiting magnitudes against RON and the RONs where the pyramid
    systems overtake the SH ones (like for like, and in the paper's routes when present)."""
    sweep = np.array(
        [[limiting_magnitudes(mags, strehl(c, r), thresholds) for r in rons] for c in ltao]
    )  # (ltao, ron, threshold)
    like = _crossings(HEADLINE, ltao, rons, sweep)
    paper = (
        _crossings(PAPER_ROUTES, ltao, rons, sweep)
        if set(PAPER_ROUTES) <= set(ltao)
        else [(np.nan, "")] * len(like)
    )
    return {
        "limiting_magnitude_vs_ron": variable(
            "limiting_magnitude_vs_ron", ("ltao", "ron", "threshold"), sweep
        ),
        **_crossing_variables(like, paper),
    }


def _crossings(
    pair: tuple[str, str], ltao: list[str], rons: np.ndarray, sweep: np.ndarray
) -> list[tuple[float, str]]:
    """Per threshold, the RON (e⁻) where the pair's pyramid system overtakes its SH system, and
    a note (:func:`ron_crossing`); ``sweep`` is (ltao, ron, threshold)."""
    sh, pw = (sweep[ltao.index(c)] for c in pair)
    return [ron_crossing(rons, pw[:, k] - sh[:, k]) for k in range(sweep.shape[2])]


def _crossing_variables(
    like: list[tuple[float, str]], paper: list[tuple[float, str]]
) -> dict[str, tuple]:
    """The RON crossings of the like-for-like and the paper's routes as dataset variables."""
    return {
        "ron_pwfs_overtakes_sh": variable(
            "ron_pwfs_overtakes_sh", ("threshold",), [c[0] for c in like]
        ),
        "ron_crossing_note": variable(
            "ron_crossing_note", ("threshold",), np.array([c[1] for c in like], dtype=object)
        ),
        "ron_pwfs_overtakes_sh_paper_routes": variable(
            "ron_pwfs_overtakes_sh_paper_routes", ("threshold",), [c[0] for c in paper]
        ),
    }
