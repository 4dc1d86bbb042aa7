"""What several stages share: the cases of the end-to-end study, and the physics objects and
noise sums read back from the datasets of upstream stages (the SH's centroider from its spots or
calibration; a case's noise sums from its calibrated sensor). Not a stage itself: the stages
import it and never each other.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import scipy.sparse as sp
import xarray as xr

from ..estimation.best_estimators import weighted_noise_sums, weighted_reconstructor
from ..estimation.performance import block_noise_sums, controlled_modes, modal_noise_sums
from ..estimation.sensitivity import least_squares_reconstructor
from ..optics.aperture import Aperture
from ..optics.aperture import from_config as aperture_from_config
from ..optics.deformable_mirror import DeformableMirror
from ..optics.modal_basis import ModalBasis
from ..shack_hartmann.centroiding import Centroider, centroider, weighting

CASES = ("sh_lgs", "pwfs_lgs", "pwfs_ngs")
"""Sensor + guide star cases of the end-to-end loops and the predictions."""
E2E_MODEL = "end_to_end_static_screen_integrator"
"""The model name of the end-to-end loops' datasets (closed loops and the loops on a
prediction's telescope)."""
NOISE_MODELS = ("linear", "residual")
"""The noise models the E2E loops are compared with (issue 21): the linear model and the
noise model at the residual (the ``noise_model`` dimension of the loops' datasets)."""


def aperture_of(ds: xr.Dataset) -> Aperture:
    """The telescope's aperture of a dataset that carries it (``modes``, SH ``spots``): its
    ``diameter_m`` and, where set, ``central_obstruction`` and ``pupil``
    (:func:`lgswfs.optics.aperture.config_keys`)."""
    keys = ("diameter_m", "central_obstruction", "pupil")
    return aperture_from_config({k: ds.attrs[k] for k in keys if k in ds.attrs})


def modal_basis(modes_ds: xr.Dataset) -> ModalBasis:
    """The basis of a ``modes`` dataset (:func:`lgswfs.stages.modes.compute`): its mirror, its
    aperture (its ``pupil`` attribute, else the disc with its ``central_obstruction``) and
    sampling, M2C, each mode's turbulence variance and kind."""
    a = modes_ds.attrs
    aperture = aperture_of(modes_ds)
    return ModalBasis(
        m2c=modes_ds["m2c"].values,
        mirror=DeformableMirror(
            float(a["diameter_m"]),
            int(a["n_subapertures"]),
            float(a["mechanical_coupling"]),
            float(a["valid_actuator_margin"]),
            float(a["influence_threshold"]),
            aperture,
        ),
        aperture=aperture,
        pixels_per_subaperture=int(a["pixels_per_subaperture"]),
        variance=modes_ds["turbulence_variance"].values,
        kind=[str(k) for k in modes_ds["mode_kind"].values],
    )


def design_weighting(cfg: Mapping, reference: np.ndarray, pixel_scale_arcsec: float) -> np.ndarray:
    """The WCoG weighting mask of a SH design's config slice for reference images
    (n_sub, n_pix, n_pix), in float32 as the spots stage stores it: the calibration, the loops
    and the asterism's other launchers all use these values."""
    w = cfg["weighting"]
    return weighting(reference, w["kind"], pixel_scale_arcsec, w.get("fwhm_arcsec")).astype(
        np.float32
    )


def source_of(case: str) -> str:
    """Guide star of a case: ``lgs`` or ``ngs``."""
    if case not in CASES:
        raise ValueError(f"unknown case {case!r}: one of {CASES}")
    return case.rsplit("_", 1)[1]


def pooled_mean(x: np.ndarray, sem: np.ndarray) -> tuple[float, float]:
    """Inverse-variance weighted mean of ``x`` (standard errors ``sem``) and its standard
    error."""
    w = 1.0 / np.asarray(sem) ** 2
    return float(np.sum(w * np.asarray(x)) / w.sum()), float(1.0 / np.sqrt(w.sum()))


def screen_noise(
    noiseless: np.ndarray,
    noiseless_sem: np.ndarray,
    e2e: np.ndarray,
    e2e_sem: np.ndarray,
    ok: np.ndarray,
) -> dict[str, np.ndarray]:
    """The loops' noise on each screen and its mean over the screens, with its standard error.

    A loop's noise is its residual minus the same screen's noiseless residual: fitting and
    aliasing, which differ from screen to screen, cancel in the difference.

    Parameters
    ----------
    noiseless, noiseless_sem : numpy.ndarray
        Each screen's noiseless residual and its standard error, rad², (n_screens,).
    e2e, e2e_sem : numpy.ndarray
        The loops' residuals and their standard errors (over blocks of frames), rad²,
        (n_screens, n_magnitudes).
    ok : numpy.ndarray of bool
        Where the loop did not diverge, (n_screens, n_magnitudes).

    Returns
    -------
    dict of numpy.ndarray
        ``noise`` (n_screens, n_magnitudes), rad² (NaN where the loop diverged); per magnitude
        ``mean``, rad² (NaN without a converged screen), ``sem``, rad², and ``n_ok`` (screens
        that converged). ``sem`` is the larger of the screen-to-screen scatter over √n and the
        loops' own errors propagated (a few screens can scatter less than their frames do, by
        chance); on one screen it is the loop's own error alone, which leaves out the
        screen-to-screen variation.
    """
    noise = np.where(ok, e2e - noiseless[:, None], np.nan)
    n_ok = ok.sum(axis=0)
    own = np.where(ok, np.hypot(e2e_sem, noiseless_sem[:, None]), 0.0)
    mean, sem = np.full((2, n_ok.size), np.nan)
    some, many = n_ok >= 1, n_ok >= 2
    mean[some] = np.nanmean(noise[:, some], axis=0)
    sem[some] = np.sqrt(np.sum(own[:, some] ** 2, axis=0)) / n_ok[some]
    scatter = np.nanstd(noise[:, many], axis=0, ddof=1) / np.sqrt(n_ok[many])
    sem[many] = np.fmax(scatter, sem[many])
    return {"noise": noise, "mean": mean, "sem": sem, "n_ok": n_ok}


def same_reference_images(images: np.ndarray, reference: np.ndarray) -> bool:
    """Whether a spot model's noiseless images (n_sub, n_pix, n_pix) are a stored reference, i.e.
    come from the same sensor: equal to within 1e-4 relative, or 1e-6 of the peak where the
    pixels are near zero (float32 GEMMs whose round-off depends on the BLAS threads: a 2-thread
    job differs from the 1-thread spots job there by ~2e-7 of the peak)."""
    return images.shape == reference.shape and bool(
        np.allclose(images, reference, rtol=1e-4, atol=1e-6 * float(np.max(reference)))
    )


def centroider_from(spots_ds: xr.Dataset, gains: np.ndarray | None = None) -> Centroider:
    """The (W)CoG of a spots dataset (unit gains unless ``gains``)."""
    return centroider(
        spots_ds["reference_image"].values.astype(float),
        spots_ds["weight"].values.astype(float),
        float(spots_ds.attrs["pixel_scale_arcsec"]),
        gains,
    )


def centroider_from_calibration(calib: xr.Dataset) -> Centroider:
    """Rebuild the centroider (sparse M with its gains) stored in a calibration dataset."""
    return Centroider.from_coefficients(
        calib["centroiding_x"].values,
        calib["centroiding_y"].values,
        calib["reference_centroid"].values,
        calib["optical_gain"].values,
    )


def loop_matrix(ds: xr.Dataset) -> np.ndarray:
    """The interaction matrix a loop sensing with the dataset's own frame model calibrates with:
    the stored one, or for a corrected local pyramid model (``correction_factor``) the local
    model's own, D / c (its loop senses local-model frames: a consistency check)."""
    D = ds["interaction_matrix"].values
    if "correction_factor" in ds:
        return D / ds["correction_factor"].values[None, :]
    return D


def noise_sums(
    case: str, sensor_ds: Mapping[str, xr.Dataset], loop: bool = False
) -> tuple[float, float, float]:
    """(V_RON, V_γ, photon fraction) of a case: the summed modal variances of D⁺ (or, for a
    pyramid with ``estimator: weighted``, of its noise-weighted least squares) for
    RON = 1 e⁻, N_ph = 1 and for photon noise with N_ph = 1, and the share of the pupil's
    photons its measurement pixels receive (1 for the SH, whose images are I/N_ph of the pupil).

    ``loop``: the D of the E2E loop's own sensor (:func:`loop_matrix`) instead of the
    sensitivity's (they differ for a corrected local pyramid model, whose loop senses with the
    local model itself).
    """
    if case == "sh_lgs":
        s = sensor_ds["sensitivity"]
        D = sensor_ds["calibration"]["interaction_matrix"].values
        return (
            *block_noise_sums(D, s["centroid_cov_ron"].values, s["centroid_cov_photon"].values),
            1.0,
        )
    s = sensor_ds["sensitivity"]
    D = loop_matrix(s) if loop else s["interaction_matrix"].values
    i0 = s["reference_intensity"].values.ravel().astype(float)
    fraction = float(s.attrs["photon_fraction"])
    if "noise_weight" in s:  # estimator: weighted
        w = s["noise_weight"].values.ravel()
        sums = weighted_noise_sums(D, w, [np.ones_like(i0), i0], source=source_of(case))
        return (*sums, fraction)
    ctrl = controlled_modes(source_of(case), D.shape[1])
    covs = [sp.identity(i0.size, format="csr"), sp.diags(i0)]
    return (*modal_noise_sums(D[:, ctrl], covs), fraction)


NOISE_SUMS = ("v_ron", "v_photon", "photon_fraction")
"""The variables of a noise-sums dataset (:func:`lgswfs.stages.predictions.sensor_noise_sums`)."""


def read_noise_sums(ds: xr.Dataset) -> tuple[float, float, float]:
    """(V_RON, V_γ, photon fraction) of a noise-sums dataset, the tuple :func:`noise_sums`
    returns."""
    v_ron, v_ph, fraction = (float(ds[v]) for v in NOISE_SUMS)
    return v_ron, v_ph, fraction


def pyramid_reconstructor(sensitivity: xr.Dataset, D: np.ndarray, source: str) -> np.ndarray:
    """The reconstructor of a pyramid's controlled modes from its reduced intensities: D⁺, or
    the noise-weighted least squares of its sensitivity dataset's ``noise_weight``
    (``estimator: weighted``). Shape (n_controlled, n_measurements)."""
    Dc = D[:, controlled_modes(source, D.shape[1])]
    if "noise_weight" in sensitivity:
        return weighted_reconstructor(Dc, sensitivity["noise_weight"].values.ravel())
    return least_squares_reconstructor(Dc)


def noise_ratio(
    noise_model_ds: xr.Dataset, case: str, mags: np.ndarray, hold_lost: bool = False
) -> np.ndarray:
    """The residual noise model's noise over the linear model's for a case on the curves'
    magnitudes ``mags``: interpolated linearly in magnitude from those where its loop converged
    and held outside them (:mod:`lgswfs.stages.predictions`); infinite from the first solved
    magnitude where the loop is lost (the last converged ratio held up to it), unless
    ``hold_lost`` (an LTAO system of the sensor, less noisy, is not lost there)."""
    nm = noise_model_ds.sel(case=case)
    state = nm["model_converged"].values
    converged = state == 1
    if not converged.any():
        raise ValueError(f"the noise-model dataset has no converged magnitude for {case}")
    m = nm["magnitude"].values
    ratio = nm["model_noise_residual"].values / nm["model_noise_linear"].values
    out = np.interp(mags, m[converged], ratio[converged])
    lost = m[state == 0]
    if lost.size and not hold_lost:
        out[mags >= lost.min()] = np.inf
    return out
