"""Stage ``estimators`` (beyond the paper, issue 14): each sensor with the LGS at its best linear
estimator, and the Cramér-Rao bound of its pixels.

Per system (a telescope with a SH and a pyramid design), model SR curves as in
:mod:`lgswfs.stages.predictions` (fit + alias, δ, the same photometry and controlled modes) for

- ``sh_wcog``: the paper's SH, weighted centre of gravity;
- ``sh_matched_filter``: the same sensor with the matched filter of its design flux
  (``centroiding: matched_filter``, :mod:`lgswfs.shack_hartmann.matched_filter`);
- ``sh_matched_filter_weighted``: its slopes reconstructed by least squares weighted by their
  noise at the design flux (the 2 × 2 covariance of each subaperture's slopes) instead of D⁺:
  the SH's counterpart of ``pwfs_weighted`` (elongation makes the subapertures' noise unequal, so
  D⁺ of even optimal slopes is not the best modal estimate);
- ``sh_crb``: the Cramér-Rao bound of its pixels in the tilt-only approximation, Tᵀ F(N) T with
  F the per-subaperture tilt information (:func:`lgswfs.shack_hartmann.matched_filter.tilt_information`) and T
  the matched filter's interaction matrix (its slopes have unit response to a pure tilt by
  construction, so its D is the local tilts of the modes);
- ``pwfs``: the pyramid's least squares on its reduced intensities (the paper);
- ``pwfs_weighted``: the least squares weighted by the pixels' noise at the matched filter's
  design flux (:func:`lgswfs.estimation.best_estimators.weighted_noise_sums`);
- ``pwfs_crb``: the Cramér-Rao bound of its pixels, (Dᵀ C(N)⁻¹ D)⁻¹
  (:func:`lgswfs.estimation.best_estimators.fisher_bound_sum`).

The linear estimators' noise is V_RON σ²/N² + V_γ/N at every magnitude; the bounds are not of
that form and are computed on a coarse grid (``bound_magnitudes`` and the design magnitude),
interpolated by a spline of their logarithm (0.2 % from the exact curve at a 1 mag step, for a
two-term curve: ``tests/test_estimators.py``). At the design magnitude, where each weighted estimator is the one the bound is
attained by, ``pwfs_weighted`` = ``pwfs_crb`` is checked, and ``sh_matched_filter_weighted`` ≥
``sh_crb`` (equal but for the part of the tilt's information the matched filter's flux
constraint gives up, which is zero unless the field crops the spots); the ratios are stored.

Also the centroiders' linear range: the tilt at which the noiseless diffractive response departs
10 % from linear, per subaperture and axis, for the WCoG (its per-frame denominator, as the
loops apply it) and the matched filter (linear in the pixels).

With the residual noise model (issue 21; the system in ``estimators.noise_model``), each linear
estimator's noise is also multiplied by the ratio residual / linear of the residual noise model
of its design (:data:`RESIDUAL_MODELS`; :func:`lgswfs.stages.common.noise_ratio`): the
WCoG's of the SH design, the matched filter's of the matched-filter design (the design's own
optical gains and estimator variance about the residual), the pyramid's of the pyramid design.
Two estimators take a ratio computed for another estimator of the same pixels: the weighted
reconstructions (``*_weighted``) their unweighted design's (the weighting changes how the
slopes are combined, not the gains or the slopes' variance at the residual), and the LTAO
estimators the single sensor's (each LGS gives its sensor the single sensor's photons per
subaperture: :func:`lgswfs.stages.ltao.residual_ratio`), the last finite ratio held where the
single loop is lost. The bounds have none (the Fisher information about the residual's images is
not computed): NaN.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from ..estimation.best_estimators import (
    block_fisher_bound_sum,
    fisher_bound_sum,
    interpolate_log,
    jacobian_gram,
    pixel_variances,
    weighted_noise_sums,
)
from ..estimation.performance import limiting_magnitudes, noise_variances, score_noise_sums
from ..lgs.guide_star import LaserGuideStar, launch_angles, with_launch_angle
from ..lgs.guide_star import from_config as lgs_from_config
from ..loop.controller import noise_propagation_factor
from ..optics.aperture import from_config as aperture_from_config
from ..optics.photometry import photons
from ..pipeline.variables import variable
from ..pyramid.design import local_model
from ..pyramid.local import local_tilts
from ..shack_hartmann.centroiding import Centroider, covariance_blocks
from ..shack_hartmann.design import design_centroider, model_of
from ..shack_hartmann.design import sensor as sh_sensor
from ..shack_hartmann.diffractive import ShackHartmann, SpotModel, spot_model
from ..shack_hartmann.matched_filter import derivative_images, tilt_information
from .common import (
    centroider_from_calibration,
    noise_ratio,
    read_noise_sums,
    same_reference_images,
)

log = logging.getLogger(__name__)

RESIDUAL_MODELS = {
    "sh_wcog": "shack_hartmann",
    "sh_matched_filter": "matched_filter",
    "sh_matched_filter_weighted": "matched_filter",
    "pwfs": "pyramid",
    "pwfs_weighted": "pyramid",
    "ltao_sh_matched_filter_weighted": "matched_filter",
    "ltao_pwfs": "pyramid",
    "ltao_pwfs_weighted": "pyramid",
}
"""Linear estimator → the design (role in the system) whose residual noise model gives its ratio
residual / linear (module docstring); the bounds have none."""

ESTIMATORS = (
    "sh_wcog",
    "sh_matched_filter",
    "sh_matched_filter_weighted",
    "sh_crb",
    "pwfs",
    "pwfs_weighted",
    "pwfs_crb",
)
"""The estimators of a system, SH first."""

LINEARITY_TOLERANCE = 0.1
r"""The response departs from linear when :math:`|s(\alpha) - \alpha| > 0.1 |\alpha|` (its
small-signal slope is 1)."""


def linear_range(tilts: np.ndarray, response: np.ndarray) -> np.ndarray:
    r"""The first tilt at which :math:`|s(\alpha) - \alpha|` exceeds :data:`LINEARITY_TOLERANCE`
    × α, by linear interpolation between samples; NaN if it never does over ``tilts``.

    Parameters
    ----------
    tilts : numpy.ndarray
        Increasing tilts α > 0, arcsec, (n_tilt,).
    response : numpy.ndarray
        Slopes s(α), arcsec, (..., n_tilt).

    Returns
    -------
    numpy.ndarray
        Shape ``response.shape[:-1]``, arcsec.
    """
    a = np.asarray(tilts, dtype=float)
    excess = np.abs(np.asarray(response, dtype=float) - a) - LINEARITY_TOLERANCE * a
    over = excess > 0
    first = np.argmax(over, axis=-1)
    found = over.any(axis=-1)
    k = np.clip(first, 1, a.size - 1)
    e0 = np.take_along_axis(excess, (k - 1)[..., None], -1)[..., 0]
    e1 = np.take_along_axis(excess, k[..., None], -1)[..., 0]
    t = np.where(e1 != e0, -e0 / np.where(e1 != e0, e1 - e0, 1.0), 0.0)
    out = a[k - 1] + t * (a[k] - a[k - 1])
    out = np.where(first == 0, a[0], out)
    return np.where(found, out, np.nan)


def responses(
    model: SpotModel,
    centroiders: Mapping[str, tuple[Centroider, np.ndarray | None]],
    reference: np.ndarray,
    tilts: np.ndarray,
    progress: bool = True,
) -> dict[str, np.ndarray]:
    """Noiseless slopes of each centroider for tilts along x and along y: the model's images
    moved by each tilt (:meth:`SpotModel.images` ``shift_arcsec``, exact for a pure tilt and
    free of the tilt phase's aliasing beyond pupil_samples λ/(2d); build ``model`` with a
    ``margin_arcsec`` of at least the largest tilt).

    Parameters
    ----------
    centroiders : mapping
        Name → (centroider, weights): weights for a WCoG (applied with its per-frame
        denominator, :meth:`Centroider.slopes_nonlinear`), None for a matched filter (M I).
    reference : numpy.ndarray
        I0/N_ph, (n_sub, n_pix, n_pix).

    Returns
    -------
    dict
        Name → slopes along the tilt's own axis, arcsec, (n_sub, 2, n_tilt).
    """
    n = model.n_valid
    out = {k: np.empty((n, 2, len(tilts))) for k in centroiders}
    steps = [(axis, j, a) for axis in (0, 1) for j, a in enumerate(tilts)]
    for axis, j, a in tqdm(steps, desc="linear range (tilts)", disable=not progress):
        img = model.images(shift_arcsec=(a, 0.0) if axis == 0 else (0.0, a)).astype(float)
        for name, (cent, weights) in centroiders.items():
            if weights is None:
                s = cent.slopes(img)
            else:
                s = cent.slopes_nonlinear(img, weights, reference)
            out[name][:, axis, j] = s[axis * n : (axis + 1) * n]
    return out


LTAO_ESTIMATORS = (
    "ltao_sh_matched_filter_weighted",
    "ltao_sh_crb",
    "ltao_pwfs",
    "ltao_pwfs_weighted",
    "ltao_pwfs_crb",
)
"""The estimators of the LTAO system (``n_lgs`` LGS around the pupil, the same turbulence)."""


def _sh_launcher_terms(
    mf_cfg: Mapping[str, Any],
    sensor: ShackHartmann,
    lgs: LaserGuideStar,
    ron: float,
    design_photons: float,
    bound_photons: np.ndarray,
) -> dict[str, np.ndarray]:
    """One launcher's terms of the LTAO SH: its own matched filter (its own spots), the weights
    of its slopes at the design flux and the tilt information of its pixels.

    Parameters
    ----------
    mf_cfg : mapping
        The matched-filter design's slice (``matched_filter.derivative_arcsec``).
    sensor : ShackHartmann
        The SH.
    lgs : LaserGuideStar
        This launcher's LGS.
    ron : float
        Read-out noise, e⁻.
    design_photons : float
        The design flux, photons per frame on the pupil.
    bound_photons : numpy.ndarray
        The bounds' fluxes, photons per frame, (n_bound,).

    Returns
    -------
    dict
        ``sh_w``: W = Σ⁻¹ of the slopes at the design flux, arcsec⁻², (n_sub, 2, 2);
        ``sh_ron``, ``sh_ph``: W Σ W for RON = 1 e⁻ and photon noise, N_ph = 1, arcsec⁻²,
        (n_sub, 2, 2); ``sh_info``: the tilt information, arcsec⁻², (n_bound, n_sub, 2, 2).
    """
    model = spot_model(sensor, lgs)
    ref = model.images().astype(float)
    gx, gy = derivative_images(model, mf_cfg["matched_filter"]["derivative_arcsec"])
    cent = design_centroider(mf_cfg, model, ref, derivatives=(gx, gy))
    b_ron, b_ph = covariance_blocks(cent), covariance_blocks(cent, ref)
    W = np.linalg.inv(b_ron * (ron / design_photons) ** 2 + b_ph / design_photons)
    return {
        "sh_w": W,
        "sh_ron": W @ b_ron @ W,
        "sh_ph": W @ b_ph @ W,
        "sh_info": tilt_information(ref, gx, gy, np.asarray(bound_photons), ron),
    }


def _pyramid_launcher_terms(
    pw_cfg: Mapping[str, Any],
    lgs: LaserGuideStar,
    ron: float,
    design_photons: float,
    fraction: float,
    bound_photons: np.ndarray,
) -> dict[str, np.ndarray]:
    """One launcher's terms of the LTAO pyramid (local model): the per-pixel Grams of its tilt
    Jacobian for the least squares, the noise-weighted least squares and the bound.

    Parameters
    ----------
    pw_cfg : mapping
        The pyramid design's slice.
    lgs : LaserGuideStar
        This launcher's LGS.
    ron : float
        Read-out noise, e⁻.
    design_photons : float
        The design flux, photons per frame on the pupil.
    fraction : float
        The share of the pupil's photons the pyramid's pixels receive.
    bound_photons : numpy.ndarray
        The bounds' fluxes, photons per frame on the pupil, (n_bound,).

    Returns
    -------
    dict
        Σ_q w_q J_qᵀ J_q per pupil pixel, (n_pix, 2, 2), for w = 1 (``pw_ls``), I0
        (``pw_ls_ph``), 1/c (``pw_w``), 1/c² (``pw_ron``) and I0/c² (``pw_ph``), c the pixels'
        variances at the design flux; ``pw_info``: 1/c at each bound's flux, arcsec⁻²,
        (n_bound, n_pix, 2, 2).
    """
    lp = local_model(pw_cfg, lgs)
    J, i0 = lp.jacobian_blocks(), lp.reference()
    cd = pixel_variances(i0, design_photons * fraction, ron)
    return {
        "pw_ls": jacobian_gram(J, np.ones_like(i0)),
        "pw_ls_ph": jacobian_gram(J, i0),
        "pw_w": jacobian_gram(J, 1.0 / cd),
        "pw_ron": jacobian_gram(J, 1.0 / cd**2),
        "pw_ph": jacobian_gram(J, i0 / cd**2),
        "pw_info": np.stack(
            [
                jacobian_gram(J, 1.0 / pixel_variances(i0, float(n) * fraction, ron))
                for n in bound_photons
            ]
        ),
    }


def _weighted_ltao_sums(
    T_sh: np.ndarray, T_pw: np.ndarray, acc: Mapping[str, np.ndarray], fraction: float
) -> dict[str, tuple[float, float, float]]:
    """(V_RON, V_γ, photon fraction) of the noise-weighted SH and pyramid of the launchers
    accumulated so far.

    Parameters
    ----------
    T_sh, T_pw : numpy.ndarray
        Local tilts of the modes of the SH subapertures and of the pyramid's pixels, arcsec per
        rad RMS, (2 n_sub, n_modes) and (2 n_pix, n_modes).
    acc : mapping
        The launchers' summed terms (:func:`_sh_launcher_terms`, :func:`_pyramid_launcher_terms`).
    fraction : float
        The pyramid's photon fraction.

    Returns
    -------
    dict
        ``sh_matched_filter_weighted`` and ``pwfs_weighted`` → sums, rad².
    """
    return {
        "sh_matched_filter_weighted": (
            *score_noise_sums(T_sh, acc["sh_w"], acc["sh_ron"], acc["sh_ph"]),
            1.0,
        ),
        "pwfs_weighted": (
            *score_noise_sums(T_pw, acc["pw_w"], acc["pw_ron"], acc["pw_ph"]),
            fraction,
        ),
    }


def ltao(
    cfg: Mapping[str, Any],
    T_sh: np.ndarray,
    pwfs: xr.Dataset,
    design_photons: float,
    bound_photons: np.ndarray,
    progress: bool = True,
) -> tuple[dict[str, tuple[float, float, float]], np.ndarray, dict[str, Any]]:
    """The estimators of an asterism of ``cfg["n_lgs"]`` LGS, each sensor's pixels of every LGS
    used together (LTAO's approximation of :mod:`lgswfs.stages.ltao`: every LGS sees the same
    phase).

    - SH: each LGS's matched filter (its own spots), the slopes of all LGS combined by least
      squares weighted by their noise at the design flux (per subaperture Σ_i Σ_i⁻¹, scores
      Σ_i Σ_i⁻¹ t̂_i); the bound Tᵀ (Σ_i F_i(N)) T.
    - pyramid: least squares on all the LGS's intensities (``ltao_pwfs``: the LTAO stage's
      ``pwfs_ltao``), the same weighted by the pixels' noise at the design flux, and the bound
      Tᵀ (Σ_i Σ_q J_iqᵀ J_iq / c_iq(N)) T, with T the local tilts of the pyramid's D (which holds
      the measured correction of a ``local_corrected`` model).

    The first launcher is the configured one: with it alone the routes give the single sensors'
    values, which the caller checks.

    Returns
    -------
    sums : dict
        Estimator → (V_RON, V_γ, photon fraction) of the linear ones, and of the first
        launcher alone (keys ``first_*``).
    bounds : numpy.ndarray
        (2, n_bound): the SH and pyramid bounds at ``bound_photons``, rad².
    attrs : dict
        Launch angles.
    """
    mf_cfg, pw_cfg = cfg["matched_filter_config"], cfg["pyramid_config"]
    ron = float(cfg["ron_electrons"])
    nd = float(design_photons)
    lgs_cfg = mf_cfg["lgs"]
    diameter = mf_cfg["telescope_config"]["diameter_m"]
    angles = launch_angles(
        lgs_cfg.get("launch", {}).get("position_angle_deg", -90.0), int(cfg["n_lgs"])
    )
    sensor = sh_sensor(mf_cfg)
    T_pw = local_tilts(pwfs["interaction_matrix"].values, pwfs["tilt_jacobian"].values)
    fraction = float(pwfs.attrs["photon_fraction"])
    nb = len(bound_photons)
    acc: dict[str, np.ndarray] = {}
    out: dict[str, tuple[float, float, float]] = {}
    bounds = np.zeros((2, nb))
    for i, angle in enumerate(tqdm(angles, desc="LTAO launchers", disable=not progress)):
        lgs = lgs_from_config(with_launch_angle(lgs_cfg, angle), diameter)
        for terms in (
            _sh_launcher_terms(mf_cfg, sensor, lgs, ron, nd, bound_photons),
            _pyramid_launcher_terms(pw_cfg, lgs, ron, nd, fraction, bound_photons),
        ):
            for name, value in terms.items():
                acc[name] = acc.get(name, 0.0) + value
        if i == 0:  # the configured launcher alone: the single sensors, to check the routes
            first = _weighted_ltao_sums(T_sh, T_pw, acc, fraction)
            out.update({f"first_{k}": v for k, v in first.items()})
    for j in tqdm(range(nb), desc="LTAO Cramer-Rao bounds", disable=not progress):
        bounds[0, j] = block_fisher_bound_sum(T_sh, acc["sh_info"][j])
        bounds[1, j] = block_fisher_bound_sum(T_pw, acc["pw_info"][j])
    weighted = _weighted_ltao_sums(T_sh, T_pw, acc, fraction)
    out["ltao_sh_matched_filter_weighted"] = weighted["sh_matched_filter_weighted"]
    out["ltao_pwfs"] = (
        *score_noise_sums(T_pw, acc["pw_ls"], acc["pw_ls"], acc["pw_ls_ph"]),
        fraction,
    )
    out["ltao_pwfs_weighted"] = weighted["pwfs_weighted"]
    return out, bounds, {"ltao_launch_angles_deg": angles}


@dataclass(frozen=True)
class _MagnitudeGrids:
    """The magnitudes of a system's curves and of its bounds' coarse grid, with their fluxes.

    Attributes
    ----------
    magnitudes, photons : numpy.ndarray
        The curves' magnitudes, mag, and photons per frame on the pupil there, (n_mag,).
    bound_magnitudes, bound_photons : numpy.ndarray
        The bounds' grid (``bound_magnitudes`` and the design magnitude), mag, and photons per
        frame on the pupil there, (n_bound_mag,).
    design_magnitude, design_photons : float
        The matched filter's design flux: mag, and photons per frame on the pupil.
    """

    magnitudes: np.ndarray
    photons: np.ndarray
    bound_magnitudes: np.ndarray
    bound_photons: np.ndarray
    design_magnitude: float
    design_photons: float


def _magnitude_grids(cfg: Mapping[str, Any], mf_calibration: xr.Dataset) -> _MagnitudeGrids:
    """The curves' and the bounds' magnitude grids of a system, and its matched filter's design
    flux (which joins the bounds' grid: the identities at the design flux are checked there).

    Parameters
    ----------
    cfg : mapping
        The system's slice: ``magnitudes``, ``bound_magnitudes``, ``photometry``, ``diameter_m``.
    mf_calibration : xarray.Dataset
        The matched filter design's calibration (``design_magnitude``, ``design_photons``).

    Returns
    -------
    _MagnitudeGrids
    """
    if mf_calibration.attrs.get("centroiding") != "matched_filter":
        raise ValueError(
            f"{cfg['matched_filter']}: its calibration is not a matched filter "
            f"(centroiding {mf_calibration.attrs.get('centroiding')!r})"
        )
    mags = np.asarray(cfg["magnitudes"], dtype=float)
    design_mag = float(mf_calibration.attrs["design_magnitude"])
    design_ph = float(mf_calibration.attrs["design_photons"])
    bmags = np.union1d(np.asarray(cfg["bound_magnitudes"], dtype=float), [design_mag])
    aperture = aperture_from_config(cfg)
    n_ph, n_ph_b = (
        photons(cfg["photometry"], mags, aperture),
        photons(cfg["photometry"], bmags, aperture),
    )
    return _MagnitudeGrids(mags, n_ph, bmags, n_ph_b, design_mag, design_ph)


def _pyramid_arrays(pwfs: xr.Dataset) -> tuple[np.ndarray, np.ndarray, float]:
    """The pyramid's interaction matrix D (reduced intensity per rad RMS, (n_meas, n_modes)), its
    reference intensities I0 per photon ((n_meas,), float) and its photon fraction."""
    D_pw = pwfs["interaction_matrix"].values
    i0 = pwfs["reference_intensity"].values.ravel().astype(float)
    return D_pw, i0, float(pwfs.attrs["photon_fraction"])


def _pyramid_sums(
    pwfs: xr.Dataset, grids: _MagnitudeGrids, ron: float
) -> dict[str, tuple[float, float, float]]:
    """(V_RON, V_γ, photon fraction) of the pyramid's least squares (``pwfs``: the paper's,
    whatever the design's estimator) and of its least squares weighted by the pixels' noise at
    the design flux (``pwfs_weighted``); V in rad² for RON = 1 e⁻ and N_ph = 1.

    Parameters
    ----------
    pwfs : xarray.Dataset
        The pyramid's LGS sensitivity dataset.
    grids : _MagnitudeGrids
        The design flux.
    ron : float
        Read-out noise, e⁻.
    """
    D_pw, i0, fraction = _pyramid_arrays(pwfs)
    sums = {
        "pwfs": (*weighted_noise_sums(D_pw, np.ones_like(i0), [np.ones_like(i0), i0]), fraction)
    }
    w_design = 1.0 / pixel_variances(i0, grids.design_photons * fraction, ron)
    log.info("pwfs_weighted: least squares weighted at magnitude %g", grids.design_magnitude)
    sums["pwfs_weighted"] = (
        *weighted_noise_sums(D_pw, w_design, [np.ones_like(i0), i0]),
        fraction,
    )
    return sums


def _sh_weighted_sums(
    sh_mf: Mapping[str, xr.Dataset], grids: _MagnitudeGrids, ron: float
) -> tuple[float, float, float]:
    """(V_RON, V_γ, 1) of the matched filter's slopes reconstructed by least squares weighted by
    their 2 × 2 noise covariance per subaperture at the design flux
    (``sh_matched_filter_weighted``), rad² for RON = 1 e⁻ and N_ph = 1.

    Parameters
    ----------
    sh_mf : mapping
        ``calibration`` (its D, arcsec per rad RMS, (2 n_sub, n_modes)) and ``sensitivity``
        (the slopes' covariance blocks, (n_sub, 2, 2)) of the matched filter design.
    grids : _MagnitudeGrids
        The design flux.
    ron : float
        Read-out noise, e⁻.
    """
    design_ph = grids.design_photons
    T = sh_mf["calibration"]["interaction_matrix"].values
    b_ron = sh_mf["sensitivity"]["centroid_cov_ron"].values
    b_ph = sh_mf["sensitivity"]["centroid_cov_photon"].values
    W = np.linalg.inv(b_ron * (ron / design_ph) ** 2 + b_ph / design_ph)
    log.info("sh_matched_filter_weighted: slopes weighted at magnitude %g", grids.design_magnitude)
    return (*score_noise_sums(T, W, W @ b_ron @ W, W @ b_ph @ W), 1.0)


def _linear_estimator_sums(
    sh_wcog: Mapping[str, xr.Dataset],
    sh_mf: Mapping[str, xr.Dataset],
    pwfs: xr.Dataset,
    grids: _MagnitudeGrids,
    ron: float,
) -> dict[str, tuple[float, float, float]]:
    """(V_RON, V_γ, photon fraction) of the system's linear estimators: the WCoG and the matched
    filter as designed (D⁺), the pyramid's least squares and both sensors' noise-weighted least
    squares at the design flux; V in rad² for RON = 1 e⁻ and N_ph = 1.

    Returns
    -------
    dict
        ``sh_wcog``, ``sh_matched_filter``, ``pwfs``, ``pwfs_weighted``,
        ``sh_matched_filter_weighted`` → sums.
    """
    sums: dict[str, tuple[float, float, float]] = {
        "sh_wcog": read_noise_sums(sh_wcog["noise_sums"]),
        "sh_matched_filter": read_noise_sums(sh_mf["noise_sums"]),
    }
    sums.update(_pyramid_sums(pwfs, grids, ron))
    sums["sh_matched_filter_weighted"] = _sh_weighted_sums(sh_mf, grids, ron)
    return sums


def _reference_spot_model(
    cfg: Mapping[str, Any], sh_mf: Mapping[str, xr.Dataset]
) -> tuple[SpotModel, np.ndarray]:
    """The matched filter design's spot model and its stored reference images I0/N_ph,
    (n_sub, n_pix, n_pix), checked to be the model's."""
    model = model_of(cfg["matched_filter_config"], "lgs")
    ref = sh_mf["spots"]["reference_image"].values.astype(float)
    if not same_reference_images(model.images(), ref):
        raise ValueError(f"the spots of {cfg['matched_filter']} were made for another sensor")
    return model, ref


def _cramer_rao_bounds(
    cfg: Mapping[str, Any],
    model: SpotModel,
    ref: np.ndarray,
    T: np.ndarray,
    pwfs: xr.Dataset,
    grids: _MagnitudeGrids,
    ron: float,
    progress: bool = True,
) -> dict[str, np.ndarray]:
    """The Cramér-Rao bounds of the SH's pixels (tilt-only, Tᵀ F(N) T) and of the pyramid's,
    (Dᵀ C(N)⁻¹ D)⁻¹, on the bounds' coarse grid.

    Parameters
    ----------
    cfg : mapping
        The system's slice (``matched_filter_config.matched_filter.derivative_arcsec``).
    model, ref : SpotModel, numpy.ndarray
        The matched filter design's spot model and reference images (:func:`_reference_spot_model`).
    T : numpy.ndarray
        The matched filter's interaction matrix, arcsec per rad RMS, (2 n_sub, n_modes).
    pwfs : xarray.Dataset
        The pyramid's LGS sensitivity dataset.
    grids : _MagnitudeGrids
        The bounds' fluxes.
    ron : float
        Read-out noise, e⁻.

    Returns
    -------
    dict
        ``sh_crb``, ``pwfs_crb`` → summed modal noise, rad², (n_bound_mag,).
    """
    D_pw, i0, fraction = _pyramid_arrays(pwfs)
    bmags, n_ph_b = grids.bound_magnitudes, grids.bound_photons
    gx, gy = derivative_images(
        model, cfg["matched_filter_config"]["matched_filter"]["derivative_arcsec"]
    )
    bounds: dict[str, np.ndarray] = {b: np.empty(bmags.size) for b in ("sh_crb", "pwfs_crb")}
    info = tilt_information(ref, gx, gy, n_ph_b, ron)
    for j in tqdm(range(bmags.size), desc="Cramer-Rao bounds (magnitudes)", disable=not progress):
        bounds["sh_crb"][j] = block_fisher_bound_sum(T, info[j])
        bounds["pwfs_crb"][j] = fisher_bound_sum(
            D_pw, pixel_variances(i0, n_ph_b[j] * fraction, ron)
        )
    return bounds


def _ltao_sums_and_bounds(
    cfg: Mapping[str, Any],
    T: np.ndarray,
    pwfs: xr.Dataset,
    grids: _MagnitudeGrids,
    sums: Mapping[str, tuple[float, float, float]],
    progress: bool = True,
) -> tuple[dict[str, tuple[float, float, float]], dict[str, np.ndarray], dict[str, Any]]:
    """The LTAO estimators (:func:`ltao`), their routes checked against the single sensors'
    ``sums`` with the configured launcher alone.

    Returns
    -------
    sums : dict
        ``ltao_*`` linear estimator → (V_RON, V_γ, photon fraction), rad².
    bounds : dict
        ``ltao_sh_crb``, ``ltao_pwfs_crb`` → summed modal noise, rad², (n_bound_mag,).
    attrs : dict
        Launch angles and number of LGS.
    """
    lt_sums, lt_bounds, attrs = ltao(
        cfg, T, pwfs, grids.design_photons, grids.bound_photons, progress
    )
    for est in ("sh_matched_filter_weighted", "pwfs_weighted"):
        got, want = np.array(lt_sums.pop(f"first_{est}")[:2]), np.array(sums[est][:2])
        if not np.allclose(got, want, rtol=1e-6, atol=0):
            raise AssertionError(
                f"{est}: the LTAO route with the configured launcher alone gives V_RON, V_γ "
                f"= {got}, the single sensor {want}"
            )
    bounds: dict[str, np.ndarray] = {}
    bounds["ltao_sh_crb"], bounds["ltao_pwfs_crb"] = lt_bounds
    attrs["ltao_n_lgs"] = int(cfg["n_lgs"])
    return lt_sums, bounds, attrs


def _modal_noise(
    estimators: tuple[str, ...],
    sums: Mapping[str, tuple[float, float, float]],
    bounds: Mapping[str, np.ndarray],
    grids: _MagnitudeGrids,
    ron: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The summed modal noise of each estimator on the curves' grid: V_RON σ²/N² + V_γ/N for
    the linear ones, the spline of the logarithm of the coarse grid's values for the bounds.

    Returns
    -------
    noise : numpy.ndarray
        rad², (n_estimator, n_mag).
    v_ron, v_photon : numpy.ndarray
        V_RON and V_γ, rad², (n_estimator,); NaN for the bounds.
    """
    mags, n_ph = grids.magnitudes, grids.photons
    noise = np.empty((len(estimators), mags.size))
    v_ron = np.full(len(estimators), np.nan)
    v_ph = np.full(len(estimators), np.nan)
    for i, name in enumerate(estimators):
        if name in bounds:
            noise[i] = interpolate_log(grids.bound_magnitudes, bounds[name], mags)
            continue
        r, p = noise_variances(sums[name], n_ph, ron)
        noise[i] = r + p
        v_ron[i], v_ph[i] = sums[name][:2]
    return noise, v_ron, v_ph


def _strehl_curves(
    estimators: tuple[str, ...],
    sums: Mapping[str, tuple[float, float, float]],
    bounds: Mapping[str, np.ndarray],
    grids: _MagnitudeGrids,
    ron: float,
    fit_alias: float,
    delta: float,
    thresholds: np.ndarray,
) -> dict[str, np.ndarray]:
    """The estimators' model SR exp(−fit_alias − δ σ²_noise) on the curves' grid and their
    limiting magnitudes, where the SR falls to each threshold × exp(−fit_alias).

    Parameters
    ----------
    fit_alias : float
        Fitting + aliasing variance, rad².
    delta : float
        The loop's noise propagation factor δ.
    thresholds : numpy.ndarray
        Fractions of the noiseless SR, (n_threshold,).

    Returns
    -------
    dict
        ``strehl`` (1) and ``modal_noise`` (rad²), (n_estimator, n_mag); ``limiting_magnitude``
        (mag), (n_estimator, n_threshold); ``v_ron``, ``v_photon`` (rad², NaN for the bounds),
        (n_estimator,).
    """
    noise, v_ron, v_ph = _modal_noise(estimators, sums, bounds, grids, ron)
    sr = np.exp(-fit_alias - delta * noise)
    floor = thresholds * np.exp(-fit_alias)
    lim = np.array([limiting_magnitudes(grids.magnitudes, s, floor) for s in sr])
    return {
        "strehl": sr,
        "modal_noise": noise,
        "limiting_magnitude": lim,
        "v_ron": v_ron,
        "v_photon": v_ph,
    }


def residual_ratios(
    estimators: tuple[str, ...],
    noise_models: Mapping[str, xr.Dataset],
    mags: np.ndarray,
) -> np.ndarray:
    """Each estimator's noise ratio residual / linear model on ``mags`` (module docstring): the
    residual noise model of its design (``noise_models``: role → a noise-model dataset of one
    case), the last finite ratio held for the LTAO estimators, NaN for the bounds and where the
    design has no noise model. (n_estimator, n_mag)."""
    out = np.full((len(estimators), mags.size), np.nan)
    for i, name in enumerate(estimators):
        role = RESIDUAL_MODELS.get(name)
        if role not in noise_models:
            continue
        ds = noise_models[role]
        out[i] = noise_ratio(
            ds, str(ds["case"].values[0]), mags, hold_lost=name.startswith("ltao_")
        )
    return out


def _residual_curves(
    ratios: np.ndarray,
    model_curves: Mapping[str, np.ndarray],
    grids: _MagnitudeGrids,
    fit_alias: float,
    delta: float,
    thresholds: np.ndarray,
) -> dict[str, tuple]:
    """The estimators' SR and limiting magnitudes with the residual noise model: the linear
    model's noise δ σ²_noise times ``ratios`` (:func:`residual_ratios`); NaN where it has none."""
    sr = np.exp(-fit_alias - ratios * delta * model_curves["modal_noise"])
    floor = thresholds * np.exp(-fit_alias)
    lim = np.full((len(sr), thresholds.size), np.nan)
    for i, s in enumerate(sr):
        if np.isfinite(ratios[i]).any():
            lim[i] = limiting_magnitudes(grids.magnitudes, s, floor)
    by_estimator = ("estimator", "magnitude")
    return {
        "noise_ratio_residual": variable("noise_ratio_residual", by_estimator, ratios),
        "strehl_residual_noise": variable("strehl_residual_noise", by_estimator, sr),
        "limiting_magnitude_residual_noise": variable(
            "limiting_magnitude_residual_noise", ("estimator", "threshold"), lim
        ),
    }


def _ratios_to_bounds_at_design(
    sums: Mapping[str, tuple[float, float, float]],
    bounds: Mapping[str, np.ndarray],
    grids: _MagnitudeGrids,
    ron: float,
) -> dict[str, float]:
    """Each weighted estimator's noise over its bound at the design magnitude (on the bounds'
    grid), checked: 1 for the weighted pyramid, ≥ 1 for all.

    Returns
    -------
    dict
        ``<estimator>_over_bound_at_design`` → ratio (dimensionless), of the estimators present.
    """
    bmags, n_ph_b = grids.bound_magnitudes, grids.bound_photons
    j = int(np.flatnonzero(np.isclose(bmags, grids.design_magnitude))[0])
    checks: dict[str, float] = {}
    for est, b in (
        ("pwfs_weighted", "pwfs_crb"),
        ("sh_matched_filter", "sh_crb"),
        ("sh_matched_filter_weighted", "sh_crb"),
        ("ltao_pwfs_weighted", "ltao_pwfs_crb"),
        ("ltao_sh_matched_filter_weighted", "ltao_sh_crb"),
    ):
        if est in sums:
            r, p = noise_variances(sums[est], n_ph_b[j : j + 1], ron)
            checks[f"{est}_over_bound_at_design"] = float((r + p)[0] / bounds[b][j])
    log.info("at the design magnitude, estimator / bound: %s", checks)
    for est, ratio in checks.items():
        if "pwfs_weighted" in est and abs(ratio - 1) > 1e-6:
            raise AssertionError(
                f"the weighted pyramid at its design flux must reach its Cramér-Rao bound: {est} "
                f"{ratio}"
            )
        if ratio < 1 - 1e-6:
            raise AssertionError(f"{est} beats the Cramér-Rao bound of its pixels")
    return checks


@dataclass(frozen=True)
class _LinearRanges:
    """The centroiders' (WCoG, matched filter) linear ranges and noiseless responses.

    Attributes
    ----------
    tilts : numpy.ndarray
        The tilts, arcsec, (n_tilt,).
    ranges : numpy.ndarray
        The linear range per subaperture and axis, arcsec, (2, n_sub, 2); NaN beyond the tilts.
    response : numpy.ndarray
        The slopes of the most elongated subaperture for the tilts, arcsec, (2, 2, n_tilt).
    subaperture : int
        Index of the most elongated subaperture.
    elongation : float
        Its spot's elongation length, arcsec.
    """

    tilts: np.ndarray
    ranges: np.ndarray
    response: np.ndarray
    subaperture: int
    elongation: float


_CENTROIDERS = ("wcog", "matched_filter")
"""The centroiders of the linear ranges."""


def _linear_ranges(
    cfg: Mapping[str, Any],
    sh_wcog: Mapping[str, xr.Dataset],
    sh_mf: Mapping[str, xr.Dataset],
    model: SpotModel,
    ref: np.ndarray,
    progress: bool = True,
) -> _LinearRanges:
    """The linear ranges of the WCoG (with its per-frame denominator) and of the matched filter:
    the tilt at which the noiseless diffractive response departs 10 % from linear.

    Parameters
    ----------
    cfg : mapping
        The system's slice (``linear_range_tilts``, arcsec).
    sh_wcog, sh_mf : mapping
        ``spots`` and ``calibration`` datasets of the WCoG and of the matched filter design.
    model, ref : SpotModel, numpy.ndarray
        The spot model and reference images I0/N_ph, (n_sub, n_pix, n_pix)
        (:func:`_reference_spot_model`).
    """
    cw = centroider_from_calibration(sh_wcog["calibration"])
    cm = centroider_from_calibration(sh_mf["calibration"])
    weights = sh_wcog["spots"]["weight"].values.astype(float)
    tilts = np.asarray(cfg["linear_range_tilts"], dtype=float)
    roomy = spot_model(model.sensor, model.lgs, margin_arcsec=float(tilts.max()))
    resp = responses(
        roomy, {"wcog": (cw, weights), "matched_filter": (cm, None)}, ref, tilts, progress
    )
    ranges = np.stack([linear_range(tilts, resp[k]) for k in _CENTROIDERS])
    elong = sh_wcog["spots"]["elongation_length"].values
    k_el = int(np.argmax(elong))
    for name, r in zip(_CENTROIDERS, ranges, strict=True):
        log.info(
            "linear range of the %s (x, y): median %.3g, %.3g arcsec; most elongated "
            "subaperture %.3g, %.3g arcsec",
            name,
            *np.median(np.where(np.isnan(r), np.inf, r), axis=0),  # NaN: beyond the tilts
            *r[k_el],
        )
    response = np.stack([resp[k][k_el] for k in _CENTROIDERS])
    return _LinearRanges(tilts, ranges, response, k_el, float(elong[k_el]))


def _estimators_dataset(
    cfg: Mapping[str, Any],
    estimators: tuple[str, ...],
    curves: Mapping[str, np.ndarray],
    bounds: Mapping[str, np.ndarray],
    grids: _MagnitudeGrids,
    thresholds: np.ndarray,
    lin: _LinearRanges,
    calibration: xr.Dataset,
    attrs: Mapping[str, Any],
) -> xr.Dataset:
    """The estimators dataset of a system.

    Parameters
    ----------
    estimators : tuple of str
        The estimators, (n_estimator,).
    curves : mapping
        ``strehl``, ``modal_noise`` (rad²) (n_estimator, n_mag); ``limiting_magnitude`` (mag)
        (n_estimator, n_threshold); ``v_ron``, ``v_photon`` (rad²) (n_estimator,).
    bounds : mapping
        Bound → summed modal noise on the coarse grid, rad², (n_bound_mag,).
    thresholds : numpy.ndarray
        SR fractions of the limiting magnitudes, (n_threshold,).
    calibration : xarray.Dataset
        The WCoG design's calibration (its subaperture and axis coordinates).
    attrs : mapping
        The dataset's attributes.
    """
    sensor = np.array(["shack_hartmann" if "sh_" in e else "pyramid" for e in estimators])
    n_lgs = np.array([int(cfg["n_lgs"]) if e.startswith("ltao_") else 1 for e in estimators])
    by_estimator = ("estimator", "magnitude")
    data_vars = {
        "strehl": variable("strehl", by_estimator, curves["strehl"]),
        "modal_noise": variable("modal_noise", by_estimator, curves["modal_noise"]),
        "limiting_magnitude": variable(
            "limiting_magnitude", ("estimator", "threshold"), curves["limiting_magnitude"]
        ),
        "v_ron": variable("v_ron", ("estimator",), curves["v_ron"]),
        "v_photon": variable("v_photon", ("estimator",), curves["v_photon"]),
        "bound_modal_noise": variable(
            "bound_modal_noise", ("bound", "bound_magnitude"), np.stack(list(bounds.values()))
        ),
        "n_photons": variable("n_photons", ("magnitude",), grids.photons),
        "linear_range": variable("linear_range", ("centroider", "subaperture", "axis"), lin.ranges),
        "response": variable("response", ("centroider", "axis", "tilt"), lin.response),
    }
    coords = {
        "estimator": variable("estimator", "estimator", np.array(estimators, dtype=object)),
        "sensor": variable("sensor", "estimator", sensor.astype(object)),
        "bound": variable("bound", "bound", np.array(list(bounds), dtype=object)),
        "n_lgs": variable("n_lgs", "estimator", n_lgs),
        "magnitude": variable("magnitude", "magnitude", grids.magnitudes),
        "bound_magnitude": variable("bound_magnitude", "bound_magnitude", grids.bound_magnitudes),
        "threshold": variable("threshold", "threshold", thresholds),
        "centroider": variable("centroider", "centroider", np.array(_CENTROIDERS, dtype=object)),
        "subaperture": calibration["subaperture"],
        "subaperture_x": calibration["subaperture_x"],
        "subaperture_y": calibration["subaperture_y"],
        "axis": calibration["axis"],
        "tilt": variable("tilt", "tilt", lin.tilts),
    }
    return xr.Dataset(data_vars, coords=coords, attrs=dict(attrs))


def curves(
    cfg: Mapping[str, Any],
    sh_wcog: Mapping[str, xr.Dataset],
    sh_mf: Mapping[str, xr.Dataset],
    pwfs: xr.Dataset,
    fit_alias_ds: xr.Dataset,
    noise_models: Mapping[str, xr.Dataset] | None = None,
    progress: bool = True,
) -> xr.Dataset:
    """SR curves, limiting magnitudes and linear ranges of the estimators of one system, and
    with ``noise_models`` those of the residual noise model.

    Parameters
    ----------
    cfg : mapping
        The system's slice (:func:`lgswfs.pipeline.config.estimators_slice`): ``magnitudes``,
        ``bound_magnitudes``, ``limiting_fractions``, ``ron_electrons``, ``photometry``,
        ``loop``, ``diameter_m``, the two SH designs' slices (``shack_hartmann_config``,
        ``matched_filter_config``) and ``linear_range_tilts``.
    sh_wcog, sh_mf : mapping
        ``spots``, ``calibration``, ``sensitivity`` and ``noise_sums``
        (:func:`lgswfs.stages.predictions.sensor_noise_sums`) datasets of the WCoG and of the
        matched filter design.
    pwfs : xarray.Dataset
        The pyramid's LGS sensitivity dataset.
    fit_alias_ds : xarray.Dataset
        A ``fit_alias`` dataset.
    noise_models : mapping, optional
        Role (``shack_hartmann``, ``matched_filter``, ``pyramid``) → the residual noise model of
        that design (a ``prediction_noise_model`` dataset: :mod:`lgswfs.stages.noise_model`).
    """
    grids = _magnitude_grids(cfg, sh_mf["calibration"])
    ron = float(cfg["ron_electrons"])
    lp = cfg["loop"]
    delta = noise_propagation_factor(lp["gain"], lp["delay_frames"], lp["noise_propagation"])
    fa = float(fit_alias_ds["fit_alias"])

    sums = _linear_estimator_sums(sh_wcog, sh_mf, pwfs, grids, ron)
    T = sh_mf["calibration"]["interaction_matrix"].values
    model, ref = _reference_spot_model(cfg, sh_mf)
    bounds = _cramer_rao_bounds(cfg, model, ref, T, pwfs, grids, ron, progress)
    estimators = ESTIMATORS
    ltao_attrs: dict[str, Any] = {}
    if cfg.get("n_lgs"):
        lt_sums, lt_bounds, ltao_attrs = _ltao_sums_and_bounds(cfg, T, pwfs, grids, sums, progress)
        sums.update(lt_sums)
        bounds.update(lt_bounds)
        estimators = ESTIMATORS + LTAO_ESTIMATORS

    fractions = np.asarray(cfg["limiting_fractions"], dtype=float)
    model_curves = _strehl_curves(estimators, sums, bounds, grids, ron, fa, delta, fractions)
    checks = _ratios_to_bounds_at_design(sums, bounds, grids, ron)
    lin = _linear_ranges(cfg, sh_wcog, sh_mf, model, ref, progress)

    attrs = {
        "system": cfg["system"],
        "shack_hartmann": cfg["shack_hartmann"],
        "matched_filter": cfg["matched_filter"],
        "pyramid": cfg["pyramid"],
        "pyramid_lgs_model": str(pwfs.attrs.get("lgs_model", "")),
        "diameter_m": cfg["diameter_m"],
        "fit_alias": fa,
        "delta": delta,
        "ron_electrons": ron,
        "design_magnitude": grids.design_magnitude,
        "design_photons": grids.design_photons,
        "response_subaperture": lin.subaperture,
        "response_subaperture_elongation_arcsec": lin.elongation,
        "sh_crb_approximation": "tilt-only: each subaperture's pixels see its tilt",
        **checks,
        **ltao_attrs,
    }
    ds = _estimators_dataset(
        cfg, estimators, model_curves, bounds, grids, fractions, lin, sh_wcog["calibration"], attrs
    )
    if noise_models:
        ratios = residual_ratios(estimators, noise_models, grids.magnitudes)
        ds = ds.assign(_residual_curves(ratios, model_curves, grids, fa, delta, fractions))
    return ds
