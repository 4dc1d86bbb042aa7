"""Validation studies of the SH noise model: fig_LGS_Centroiding (App. A) and fig_SH_OL_16m (§2.2).

Both draw noisy detector frames of a flat wavefront (Poisson photon noise on I0 · N_ph plus
Gaussian RON on every pixel) and compare the measured variances with the matrix model:

- :func:`lgs_centroiding`: per-subaperture centroid variances (x and y) against
  Σ_RON²/N_ph² M Mᵀ + M diag(I0) Mᵀ / N_ph;
- :func:`open_loop`: residual phase variance of the open-loop reconstruction D⁺ s (over the modes
  the LGS loop controls: tip, tilt and focus excluded) against σ²_RON + σ²_γ of Eq. 3.

The Monte Carlo uses both the linear centroider M (frozen denominator: what the model describes)
and the true (W)CoG normalised by each frame's own flux (what a real-time computer does).

:func:`sensitivity_ratios` reduces the SH and pyramid sensitivities of each telescope to their mean
PWFS / SH ratios (fig_SH_sRON's companion dataset, read by the claims table).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from ..estimation.sensitivity import (
    block_diagonal,
    least_squares_reconstructor,
    mean_ratio,
    noise_variance,
    sensitivities,
)
from ..lgs.guide_star import LGS_NOISELESS_MODES
from ..optics.photometry import photons_per_frame
from ..pipeline.datasets import inherited_attrs
from ..pipeline.variables import variable
from ..shack_hartmann.centroiding import covariance_blocks
from ..shack_hartmann.diffractive import detector_frame
from .common import aperture_of, centroider_from_calibration

log = logging.getLogger(__name__)


def lgs_centroiding(
    spots_ds: xr.Dataset,
    calib: xr.Dataset,
    photons_per_subaperture: float,
    ron_electrons: float,
    n_draws: int,
    seed: int,
    chunk: int = 500,
    progress: bool = True,
) -> xr.Dataset:
    """Per-subaperture centroid variance: Monte Carlo against the model (App. A, Eq. A.5, A.7).

    The flux per subaperture is ``photons_per_subaperture`` on average: N_ph (the pupil's
    photons) = photons_per_subaperture × n_valid.
    """
    cent = centroider_from_calibration(calib)
    ref = spots_ds["reference_image"].values.astype(float)
    w = spots_ds["weight"].values.astype(float)
    n = cent.n_subapertures
    n_ph = photons_per_subaperture * n
    rng = np.random.default_rng(seed)
    acc = np.zeros((2, 2 * n))  # sum, sum of squares — linear centroider
    acc_nl = np.zeros((2, 2 * n))
    n_nl = np.zeros(2 * n)
    for s in tqdm(
        range(0, n_draws, chunk), desc="centroiding draws", disable=not progress, mininterval=2
    ):
        k = min(chunk, n_draws - s)
        frames = (
            detector_frame(np.broadcast_to(ref * n_ph, (k,) + ref.shape), ron_electrons, rng) / n_ph
        )
        sl = cent.slopes(frames)
        acc += [sl.sum(0), (sl**2).sum(0)]
        nl = cent.slopes_nonlinear(frames, w, ref)
        ok = np.isfinite(nl)
        acc_nl += [np.where(ok, nl, 0).sum(0), np.where(ok, nl**2, 0).sum(0)]
        n_nl += ok.sum(0)
    var = acc[1] / n_draws - (acc[0] / n_draws) ** 2
    var_nl = acc_nl[1] / n_nl - (acc_nl[0] / n_nl) ** 2
    b_ron, b_ph = covariance_blocks(cent), covariance_blocks(cent, ref)
    m_ron = ron_electrons**2 / n_ph**2 * np.stack([b_ron[:, 0, 0], b_ron[:, 1, 1]])
    m_ph = np.stack([b_ph[:, 0, 0], b_ph[:, 1, 1]]) / n_ph
    dims = ("axis", "subaperture")
    ds = xr.Dataset(
        {
            "centroid_variance_mc": variable("centroid_variance_mc", dims, var.reshape(2, n)),
            "centroid_variance_mc_wcog": variable(
                "centroid_variance_mc_wcog", dims, var_nl.reshape(2, n)
            ),
            "centroid_variance_mc_stderr": variable(
                "centroid_variance_mc_stderr",
                dims,
                var.reshape(2, n) * np.sqrt(2.0 / (n_draws - 1)),
            ),
            "centroid_variance_model_ron": variable("centroid_variance_model_ron", dims, m_ron),
            "centroid_variance_model_photon": variable(
                "centroid_variance_model_photon", dims, m_ph
            ),
            "centroid_variance_model_total": variable(
                "centroid_variance_model_total", dims, m_ron + m_ph
            ),
        },
        coords={
            "axis": calib["axis"],
            "subaperture": calib["subaperture"],
            "subaperture_x": calib["subaperture_x"],
            "subaperture_y": calib["subaperture_y"],
        },
        attrs={
            **inherited_attrs(calib),
            "photons_per_subaperture": photons_per_subaperture,
            "ron_electrons": ron_electrons,
            "n_draws": n_draws,
            "n_photons_pupil": n_ph,
        },
    )
    return ds


def open_loop(
    spots_ds: xr.Dataset,
    calib: xr.Dataset,
    photometry: Mapping[str, Any],
    magnitudes: list[float],
    ron_electrons: float,
    n_realisations: int,
    seed: int,
    first_mode: int = LGS_NOISELESS_MODES + 1,
    progress: bool = True,
) -> xr.Dataset:
    """Open-loop residual phase variance from noise against the sensitivity model (fig_SH_OL_16m).

    Parameters
    ----------
    first_mode : int
        First reconstructed mode, 1-based (default 4: tip, tilt and focus are left to the
        separate loop, :data:`lgswfs.lgs.guide_star.LGS_NOISELESS_MODES`).
    """
    cent = centroider_from_calibration(calib)
    ref = spots_ds["reference_image"].values.astype(float)
    w = spots_ds["weight"].values.astype(float)
    n = cent.n_subapertures
    D = calib["interaction_matrix"].values[:, first_mode - 1 :]
    R = least_squares_reconstructor(D)
    s_ron, s_g = sensitivities(
        R, block_diagonal(covariance_blocks(cent)), block_diagonal(covariance_blocks(cent, ref)), n
    )
    area = aperture_of(spots_ds).area()
    n_ph = photons_per_frame(
        np.asarray(magnitudes, dtype=float),
        area,
        photometry["frame_rate_hz"],
        photometry["zero_point_photons_per_s_per_m2"],
        photometry["throughput"],
    )
    model_ron, model_ph = noise_variance(s_ron, s_g, n, n_ph, ron_electrons)
    rng = np.random.default_rng(seed)
    res = np.empty((len(magnitudes), n_realisations))
    res_nl = np.empty((len(magnitudes), n_realisations))
    for i in tqdm(range(len(magnitudes)), desc="open-loop magnitudes", disable=not progress):
        frames = (
            detector_frame(
                np.broadcast_to(ref * n_ph[i], (n_realisations,) + ref.shape), ron_electrons, rng
            )
            / n_ph[i]
        )
        a = cent.slopes(frames) @ R.T
        res[i] = (a**2).sum(axis=1)
        nl = cent.slopes_nonlinear(frames, w, ref)
        a_nl = np.nan_to_num(nl, nan=0.0) @ R.T
        res_nl[i] = (a_nl**2).sum(axis=1)
    mag = ("magnitude",)
    ds = xr.Dataset(
        {
            "n_photons": variable("n_photons", mag, n_ph),
            "residual_mean": variable("residual_mean", mag, res.mean(1)),
            "residual_std": variable("residual_std", mag, res.std(1, ddof=1)),
            "residual_wcog_mean": variable("residual_wcog_mean", mag, res_nl.mean(1)),
            "residual_wcog_std": variable("residual_wcog_std", mag, res_nl.std(1, ddof=1)),
            "model_sigma2_ron": variable("model_sigma2_ron", mag, model_ron),
            "model_sigma2_photon": variable("model_sigma2_photon", mag, model_ph),
            "model_sigma2_total": variable("model_sigma2_total", mag, model_ron + model_ph),
        },
        coords={
            "magnitude": variable("magnitude", "magnitude", np.asarray(magnitudes, dtype=float))
        },
        attrs={
            **inherited_attrs(calib),
            "ron_electrons": ron_electrons,
            "n_realisations": n_realisations,
            "first_mode": first_mode,
            "n_modes_reconstructed": int(R.shape[0]),
        },
    )
    return ds


def sensitivity_ratios(sh: list[xr.Dataset], pw: list[xr.Dataset], labels: list[str]) -> xr.Dataset:
    """Mean PWFS / SH sensitivity ratios per telescope over the modes the LGS loop controls
    (tip, tilt and focus excluded), for the claims table."""
    r_ron, r_g = [], []
    for a, b in zip(sh, pw, strict=True):
        r_ron.append(mean_ratio(b["s_ron"].values, a["s_ron"].values, LGS_NOISELESS_MODES))
        r_g.append(mean_ratio(b["s_gamma"].values, a["s_gamma"].values, LGS_NOISELESS_MODES))
    dim = ("telescope",)
    return xr.Dataset(
        {
            "ratio_s_ron": variable("ratio_s_ron", dim, r_ron),
            "ratio_s_gamma": variable("ratio_s_gamma", dim, r_g),
        },
        coords={"telescope": variable("telescope", "telescope", np.array(labels, dtype=object))},
        attrs={"pwfs_model": "; ".join(str(b.attrs.get("lgswfs_model", "")) for b in pw)},
    )
