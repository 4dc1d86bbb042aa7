"""Predictions from the sensitivity model (paper §3.2, DESIGN §3.7): SR against magnitude for
the SH with the LGS, the pyramid with the LGS and the pyramid with the NGS, and limiting
magnitudes.

SR(m) = exp(−σ²_fit+alias − δ (σ²_RON(m) + σ²_γ(m))), with the noise model of
:func:`lgswfs.stages.closed_loop.noise_model` (the same D⁺ on the controlled modes as the loops
that validated it) and δ from the controller. Its sums V_RON, V_γ of each sensor are a dataset
of their own (:func:`sensor_noise_sums`, rule ``noise_sums``), computed once per sensor and read
by every prediction, variant and estimator stage that uses the sensor. σ²_fit+alias comes from the E2E noiseless NGS loops
of a closed-loop system (``fit_alias_from``): the 40 m system has the same pitch and r0 as the 8 and
16 m ones, and the paper notes that the performance is then nearly independent of the diameter
(an ASSUMPTION: the 40 m loops are not run).

With a residual noise model (``noise_model_ds``, :func:`lgswfs.stages.noise_model.prediction`,
issue 21) the curves are given a second time with its noise: the ratio of its noise to the
linear model's, solved on a coarse grid, is interpolated linearly in magnitude and held at the
nearest solved magnitude outside it; from the first magnitude where its loop is lost, SR = 0.

Limiting magnitude (the paper does not define it): where SR falls to each of the
``limiting_fractions`` of its noise-free value exp(−σ²_fit+alias); RON- and photon-limited curves
have different slopes, so differences between systems depend on the threshold (a ``threshold``
dimension).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..estimation.performance import limiting_magnitudes, noise_variances
from ..loop.controller import noise_propagation_factor
from ..optics.aperture import from_config as aperture_from_config
from ..optics.photometry import photons
from ..pipeline.variables import variable
from .common import CASES, NOISE_SUMS, noise_ratio, noise_sums, read_noise_sums


def sensor_noise_sums(case: str, sensor_ds: Mapping[str, xr.Dataset]) -> xr.Dataset:
    """V_RON, V_γ (rad², RON = 1 e⁻ and N_ph = 1) and the photon fraction of a sensor's
    estimator in a case (:func:`lgswfs.stages.common.noise_sums`), as a dataset.

    Parameters
    ----------
    case : {"sh_lgs", "pwfs_lgs", "pwfs_ngs"}
        The sensor and its guide star.
    sensor_ds : mapping
        ``sh_lgs``: ``calibration`` and ``sensitivity`` of the SH design; the pyramid's cases:
        ``sensitivity``.
    """
    sums = noise_sums(case, sensor_ds)
    return xr.Dataset(
        {v: variable(v, (), x) for v, x in zip(NOISE_SUMS, sums, strict=True)}, attrs={"case": case}
    )


def _residual_curves(
    noise_model_ds: xr.Dataset,
    cases: list[str],
    mags: np.ndarray,
    noise: np.ndarray,
    fa: float,
    thresholds: np.ndarray,
) -> dict[str, tuple]:
    """The residual noise model's noise, SR and limiting magnitudes of the cases, from the
    linear model's noise ``noise`` (rad², (case, magnitude))."""
    dims = ("case", "magnitude")
    ratio = np.array([noise_ratio(noise_model_ds, c, mags) for c in cases])
    res = ratio * noise
    sr_res = np.exp(-fa - res)
    return {
        "model_noise_residual": variable("model_noise_residual", dims, res),
        "noise_ratio_residual": variable("noise_ratio_residual", dims, ratio),
        "model_strehl_residual_noise": variable("model_strehl_residual_noise", dims, sr_res),
        "limiting_magnitude_residual_noise": variable(
            "limiting_magnitude_residual_noise",
            ("case", "threshold"),
            np.array([limiting_magnitudes(mags, s, thresholds) for s in sr_res]),
        ),
    }


def curves(
    cfg: Mapping[str, Any],
    sums_ds: Mapping[str, xr.Dataset],
    fit_alias_ds: xr.Dataset,
    noise_model_ds: xr.Dataset | None = None,
) -> xr.Dataset:
    """Model SR curves and limiting magnitudes of the three cases of a system.

    Parameters
    ----------
    cfg : mapping
        ``magnitudes`` (grid), ``limiting_fractions``, ``ron_electrons``, ``photometry``, ``loop``,
        ``diameter_m``.
    sums_ds : mapping
        Per case, its sensor's :func:`sensor_noise_sums` dataset.
    fit_alias_ds : xarray.Dataset
        A ``fit_alias`` dataset.
    noise_model_ds : xarray.Dataset, optional
        The system's residual noise model: adds ``model_noise_residual``, its ratio to the
        linear model's ``noise_ratio_residual`` (what LTAO reads),
        ``model_strehl_residual_noise`` and ``limiting_magnitude_residual_noise``.
    """
    mags = np.asarray(cfg["magnitudes"], dtype=float)
    n_ph = photons(cfg["photometry"], mags, aperture_from_config(cfg))
    lp = cfg["loop"]
    delta = noise_propagation_factor(lp["gain"], lp["delay_frames"], lp["noise_propagation"])
    fa = float(fit_alias_ds["fit_alias"])
    cases = [c for c in CASES if c in sums_ds]
    sr = np.empty((len(cases), mags.size))
    sr_ph = np.empty_like(sr)
    noise = np.empty_like(sr)
    fractions = np.asarray(cfg["limiting_fractions"], dtype=float)
    thresholds = fractions * np.exp(-fa)
    sums = np.empty((len(cases), 3))
    for i, case in enumerate(cases):
        sums[i] = read_noise_sums(sums_ds[case])
        ron, ph = noise_variances(tuple(sums[i]), n_ph, cfg["ron_electrons"])
        noise[i] = delta * (ron + ph)
        sr[i] = np.exp(-fa - noise[i])
        sr_ph[i] = np.exp(-fa - delta * ph)
    lim = np.array([limiting_magnitudes(mags, s, thresholds) for s in sr])
    lim_ph = np.array([limiting_magnitudes(mags, s, thresholds) for s in sr_ph])
    dims = ("case", "magnitude")
    extra = {}
    if noise_model_ds is not None:
        extra = _residual_curves(noise_model_ds, cases, mags, noise, fa, thresholds)
    return xr.Dataset(
        {
            **extra,
            "model_strehl": variable("model_strehl", dims, sr),
            "model_strehl_photon": variable("model_strehl_photon", dims, sr_ph),
            "n_photons": variable("n_photons", ("magnitude",), n_ph),
            "limiting_magnitude": variable("limiting_magnitude", ("case", "threshold"), lim),
            "v_ron": variable("v_ron", ("case",), sums[:, 0]),
            "v_photon": variable("v_photon", ("case",), sums[:, 1]),
            "photon_fraction": variable("photon_fraction", ("case",), sums[:, 2]),
            "limiting_magnitude_photon": variable(
                "limiting_magnitude_photon", ("case", "threshold"), lim_ph
            ),
        },
        coords={
            "case": variable("case", "case", np.array(cases, dtype=object)),
            "magnitude": variable("magnitude", "magnitude", mags),
            "threshold": variable("threshold", "threshold", fractions),
        },
        attrs={
            "diameter_m": cfg["diameter_m"],
            "fit_alias": fa,
            "fit_alias_system": fit_alias_ds.attrs.get("system", ""),
            "delta": delta,
            "ron_electrons": cfg["ron_electrons"],
        },
    )
