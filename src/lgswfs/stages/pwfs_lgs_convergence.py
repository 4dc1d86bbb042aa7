"""Study: the local (geometric) pyramid against the diffractive reference with a scaled LGS,
against source size (fig_pwfs_lgs_model_convergence; DESIGN §3.4).

The reference is :func:`lgswfs.pyramid.reference.reference_frame` (an incoherent sum of point-source
frames through the unmodulated pyramid), the local model :func:`lgswfs.pyramid.local.local_pyramid`;
:func:`extrapolate_convergence` carries their differences to the pipeline's LGS by a power law
in source size. The exact model of :mod:`lgswfs.pyramid.extended_source` measures the same difference at
the operating point directly (``pwfs_source_size``). Timings are not stored (they belong in
``benchmarks/``): two runs of one configuration write the same dataset.
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp
import xarray as xr
from tqdm.auto import tqdm

from ..estimation import sensitivity as sens
from ..lgs.guide_star import LaserGuideStar
from ..optics.modal_basis import ModalBasis
from ..optics.modal_basis import from_config as basis_from_config
from ..pipeline.variables import variable
from ..pyramid.diffractive import Pyramid, PyramidModel, pupil_images, pyramid_model
from ..pyramid.local import LocalPyramid, local_pyramid
from ..pyramid.reference import (
    beam_grid,
    check_sampling,
    lgs_signal,
    n_propagations,
    reference_frame,
    scaled_lgs,
)
from ..units import FWHM_TO_SIGMA, RAD_TO_ARCSEC

log = logging.getLogger(__name__)


def convergence_study(
    sizes_lambda_over_d: tuple[float, ...] = (2.0, 4.0, 6.0, 8.0, 10.0),
    diameter: float = 2.0,
    n_subapertures: int = 8,
    wavelength: float = 589e-9,
    n_kl: int = 5,
    amplitude: float = 0.05,
    beam_step_lambda_over_d: float = 0.5,
    padding: float = 2.0,
    progress: bool = True,
) -> xr.Dataset:
    """Reference (diffractive) vs local (geometric) pyramid with a scaled LGS, vs source size.

    For each size s (λ/D) the source is :func:`scaled_lgs`; the reference uses an unmodulated
    :class:`~lgswfs.pyramid.diffractive.Pyramid` with ``pupil_samples`` just large enough for the field (and
    ≥ 4), the local model the same valid pixels and 4 phase samples per pixel. Modes: tip, tilt,
    focus and ``n_kl`` KL modes (:func:`lgswfs.optics.modal_basis.from_config`, 8 m-like atmosphere), push-
    pull of ± ``amplitude`` rad RMS for the reference, the analytic Jacobian for the local model.
    Sensitivities over those 3 + n_kl modes (:func:`lgswfs.estimation.sensitivity.sensitivities`).
    ``padding`` (focal samples per λ/D, :class:`~lgswfs.pyramid.diffractive.Pyramid`) sets the gap between
    the reference's pupil images: 2, they touch (light diffracted out of one image lands on its
    neighbours); 4, a gap of n_pup/2 pupil pixels.

    Returns
    -------
    xarray.Dataset
        Coordinates ``source_size`` (λ/D) and ``mode``; relative differences (local − reference)
        of I0 (RMS over the valid pixels), of each IM column (norm of the difference / norm of
        the reference column) and of s_RON, s_γ, plus the raw values.
    """
    basis = _study_basis(diameter, n_subapertures, wavelength, n_kl)
    n_modes = 3 + n_kl
    sizes = np.asarray(sizes_lambda_over_d, dtype=float)
    out = {
        k: np.full((sizes.size, n_modes), np.nan)
        for k in ("im_rel", "sron_ref", "sron_loc", "sg_ref", "sg_loc")
    }
    out["i0_rel"] = np.full(sizes.size, np.nan)
    out["i0_max"] = np.full(sizes.size, np.nan)
    out["n_prop"] = np.zeros(sizes.size, dtype=np.int64)
    out["samples"] = np.zeros(sizes.size, dtype=np.int64)
    for a, s in enumerate(sizes):
        lgs = scaled_lgs(diameter, wavelength, s)
        lp = local_pyramid(diameter, n_subapertures, wavelength, lgs, pupil_samples=4)
        valid = lp.geometry.valid().reshape(n_subapertures, n_subapertures)
        ps, m = _reference_pyramid(
            lgs, valid, diameter, n_subapertures, wavelength, beam_step_lambda_over_d, padding, s
        )
        out["samples"][a] = ps
        out["n_prop"][a] = n_propagations(m, lgs, beam_step_lambda_over_d)
        phases = basis.maps(np.arange(n_modes), ps)
        D_ref, i0_ref = _reference_response(
            m, lgs, phases, amplitude, beam_step_lambda_over_d, f"reference IM, s = {s:g}", progress
        )
        D_loc, i0_loc = _local_geometric_response(lp, basis, n_modes)
        out["i0_rel"][a] = np.linalg.norm(i0_loc - i0_ref) / np.linalg.norm(i0_ref)
        out["i0_max"][a] = np.abs(i0_loc - i0_ref).max() / i0_ref.max()
        out["im_rel"][a] = np.linalg.norm(D_loc - D_ref, axis=0) / np.linalg.norm(D_ref, axis=0)
        n_sap = int(m.valid_pixels.sum())
        out["sron_ref"][a], out["sg_ref"][a] = _intensity_sensitivities(D_ref, i0_ref, n_sap)
        out["sron_loc"][a], out["sg_loc"][a] = _intensity_sensitivities(D_loc, i0_loc, n_sap)
        log.info("size %g λ/D: %d propagations per frame", s, out["n_prop"][a])
    attrs = {
        "diameter_m": diameter,
        "n_subapertures": n_subapertures,
        "wavelength_m": wavelength,
        "push_pull_amplitude_rad": amplitude,
        "beam_step_lambda_over_d": beam_step_lambda_over_d,
        "padding": padding,
    }
    return _comparison_dataset(sizes, [str(k) for k in basis.kind[:n_modes]], out, attrs)


def _study_basis(diameter: float, n_subapertures: int, wavelength: float, n_kl: int) -> ModalBasis:
    """The study's modal basis: tip, tilt, focus and ``n_kl`` KL modes on an unobstructed
    telescope of ``diameter`` m with ``n_subapertures`` pupil pixels across (8 m-like
    atmosphere, r0 = 0.15 m at 500 nm, L0 = 25 m; sensing at ``wavelength`` m)."""
    cfg = {
        "telescope": f"{diameter:g}m",
        "diameter_m": diameter,
        "central_obstruction": 0.0,
        "n_subapertures": n_subapertures,
        "mechanical_coupling": 0.35,
        "valid_actuator_margin": 0.3,
        "n_modes": 3 + n_kl,
        "pixels_per_subaperture": 4,
        "atmosphere": {"r0_m": 0.15, "r0_wavelength_m": 5e-7, "L0_m": 25.0},
        "wavelength_sensing_m": wavelength,
    }
    return basis_from_config(cfg, progress=False)


def _reference_pyramid(
    lgs: LaserGuideStar,
    valid: np.ndarray,
    diameter: float,
    n_subapertures: int,
    wavelength: float,
    beam_step_lambda_over_d: float,
    padding: float,
    size: float,
) -> tuple[int, PyramidModel]:
    """The unmodulated diffractive pyramid of the reference on the coarsest pupil grid whose field
    holds ``lgs`` (extent ≈ s/2 + 3σ√… + a margin of 2).

    Parameters
    ----------
    lgs : LaserGuideStar
        The scaled LGS.
    valid : numpy.ndarray
        Valid pupil pixels, boolean (n_subapertures, n_subapertures), the local model's.
    diameter, wavelength : float
        Telescope diameter and sensing wavelength, m.
    n_subapertures : int
        Pupil pixels across.
    beam_step_lambda_over_d, padding : float
        Step of the beam grid (λ/D) and focal samples per λ/D.
    size : float
        The source size, λ/D.

    Returns
    -------
    pupil_samples : int
        Pupil samples per pixel (4 to 63, the total across even).
    model : PyramidModel
        The pyramid on that grid and the valid pixels.

    Raises
    ------
    ValueError
        If no grid of up to 63 samples per pixel holds the source.
    """
    for ps in range(4, 64, 2 if n_subapertures % 2 else 1):
        if (n_subapertures * ps) % 2:
            continue
        pyr = Pyramid(diameter, n_subapertures, wavelength, 0.0, pupil_samples=ps, padding=padding)
        m = pyramid_model(pyr, valid_pixels=valid, batch=16)
        beam = beam_grid(
            lgs.beam_fwhm_arcsec * FWHM_TO_SIGMA / (wavelength / diameter * RAD_TO_ARCSEC),
            beam_step_lambda_over_d,
        )
        try:
            check_sampling(m, lgs, beam, np.zeros((pyr.n_pupil,) * 2), 2.0)
            break
        except ValueError:
            continue
    else:
        raise ValueError(f"source size {size} λ/D needs more than 63 pupil samples per pixel")
    return ps, m


def _reference_response(
    m: PyramidModel,
    lgs: LaserGuideStar,
    phases: np.ndarray,
    amplitude: float,
    beam_step_lambda_over_d: float,
    desc: str,
    progress: bool,
) -> tuple[np.ndarray, np.ndarray]:
    """Interaction matrix and I0 of the diffractive reference (incoherent sum of point-source
    frames, :func:`reference_frame`) by push-pull of ± ``amplitude`` rad RMS.

    Parameters
    ----------
    m : PyramidModel
        The reference pyramid (:func:`_reference_pyramid`).
    lgs : LaserGuideStar
        The source.
    phases : numpy.ndarray
        Mode maps, rad per rad RMS, (n_modes, n_pupil, n_pupil).
    amplitude : float
        Push-pull amplitude, rad RMS.
    beam_step_lambda_over_d : float
        Step of the beam grid, λ/D.
    desc : str
        Label of the progress bar.
    progress : bool
        Progress bar over the modes.

    Returns
    -------
    D, I0 : numpy.ndarray
        (n_valid, n_modes) per rad RMS, and the flat-wavefront intensities of the valid pixels
        (4, N_sap) summing to 1.
    """

    def frame(ph):
        return reference_frame(m, lgs, ph, beam_step_lambda_over_d)

    n_modes = len(phases)
    f0 = frame(None)
    D_ref = np.empty((m.n_valid, n_modes))
    for i in tqdm(range(n_modes), disable=not progress, desc=desc):
        plus = lgs_signal(m, frame(amplitude * phases[i]), f0)
        minus = lgs_signal(m, frame(-amplitude * phases[i]), f0)
        D_ref[:, i] = (plus - minus) / (2 * amplitude)
    i0_ref = pupil_images(f0)[:, m.valid_pixels]
    return D_ref, i0_ref / i0_ref.sum()


def _local_geometric_response(
    lp: LocalPyramid, basis: ModalBasis, n_modes: int
) -> tuple[np.ndarray, np.ndarray]:
    """Interaction matrix and I0 of the local model on the first ``n_modes`` modes (analytic
    Jacobian J · F · M2C).

    Returns
    -------
    D, I0 : numpy.ndarray
        (4 N_sap, n_modes) per rad RMS, and (4, N_sap) summing to 1.
    """
    i0_loc = lp.reference()
    F = basis.mirror.influence_matrix(lp.geometry.pupil_grid.coordinates)
    return np.asarray((lp.phase_operator() @ F) @ basis.m2c[:, :n_modes]), i0_loc


def _intensity_sensitivities(
    D: np.ndarray, i0: np.ndarray, n_sap: int
) -> tuple[np.ndarray, np.ndarray]:
    """s_RON and s_γ per mode (:func:`lgswfs.estimation.sensitivity.sensitivities`) of an
    interaction matrix ``D`` (4 ``n_sap``, n_modes) with RON covariance 𝟙 and photon noise
    diag(``i0``), ``i0`` of shape (4, ``n_sap``) summing to 1.

    Returns
    -------
    s_ron, s_gamma : numpy.ndarray
        (n_modes,) each.
    """
    eye = sp.identity(4 * n_sap, format="csr")
    return sens.sensitivities(
        sens.least_squares_reconstructor(D), eye, sp.diags(i0.ravel(), format="csr"), n_sap
    )


def _comparison_dataset(
    sizes: np.ndarray,
    kinds: list[str],
    out: dict[str, np.ndarray],
    attrs: dict[str, float],
) -> xr.Dataset:
    """The study's dataset from the per-size values of :func:`convergence_study`.

    Parameters
    ----------
    sizes : numpy.ndarray
        Source sizes, λ/D, (n_sizes,).
    kinds : list of str
        Kind of each mode, (n_modes,).
    out : dict
        ``i0_rel``, ``i0_max`` (relative, unitless), ``n_prop``, ``samples`` (n_sizes,);
        ``im_rel`` (relative), ``sron_ref``, ``sron_loc``, ``sg_ref``, ``sg_loc`` (n_sizes,
        n_modes).
    attrs : dict
        The study's parameters (diameter_m, …, padding), first in the attributes.
    """
    sm = ("source_size", "mode")
    return xr.Dataset(
        {
            "i0_rel_diff": variable("i0_rel_diff", "source_size", out["i0_rel"]),
            "i0_max_rel_diff": variable("i0_max_rel_diff", "source_size", out["i0_max"]),
            "im_rel_diff": variable("im_rel_diff", sm, out["im_rel"]),
            "s_ron_rel_diff": variable("s_ron_rel_diff", sm, out["sron_loc"] / out["sron_ref"] - 1),
            "s_gamma_rel_diff": variable("s_gamma_rel_diff", sm, out["sg_loc"] / out["sg_ref"] - 1),
            "s_ron_reference": variable("s_ron_reference", sm, out["sron_ref"]),
            "s_ron_local": variable("s_ron_local", sm, out["sron_loc"]),
            "s_gamma_reference": variable("s_gamma_reference", sm, out["sg_ref"]),
            "s_gamma_local": variable("s_gamma_local", sm, out["sg_loc"]),
            "n_propagations": variable("n_propagations", "source_size", out["n_prop"]),
            "reference_pupil_samples": variable(
                "reference_pupil_samples", "source_size", out["samples"]
            ),
        },
        coords={
            "source_size": variable("source_size", "source_size", sizes),
            "mode": variable("mode", "mode", np.arange(1, out["im_rel"].shape[1] + 1)),
            "mode_kind": variable("mode_kind", "mode", kinds),
        },
        attrs={
            **attrs,
            "reference_model": "lgswfs.pyramid.reference.reference_frame (diffractive, incoherent sum)",
            "local_model": "lgswfs.pyramid.local.local_pyramid (geometric)",
        },
    )


def extrapolate_convergence(
    ds: xr.Dataset, target_lambda_over_pixel: float, fit_from: float = 4.0
) -> xr.Dataset:
    r"""Extrapolate the local − reference differences of :func:`convergence_study` to a real LGS.

    The local model's premise is a source coherence length λ/θ below the pupil pixel, i.e. a
    source of many λ/d_pix; the study's source of s λ/D on N pupil pixels is s / N λ/d_pix. Each
    \|difference\| (s_RON, s_γ, IM columns per mode) is fitted by a power law a s^b over
    s ≥ ``fit_from`` (or the two largest sizes, if fewer are there) and evaluated at
    s* = ``target_lambda_over_pixel`` × N.

    Parameters
    ----------
    ds : xarray.Dataset
        Output of :func:`convergence_study`.
    target_lambda_over_pixel : float
        Size of the pipeline's LGS in λ/d_pix (beam FWHM / (λ / pupil pixel)).
    fit_from : float
        Smallest source size of the fit, λ/D.

    Returns
    -------
    xarray.Dataset
        ``ds`` with ``fit_exponent_*`` and ``extrapolated_*`` (per mode) and the attribute
        ``target_source_size`` (λ/D).
    """
    s = ds["source_size"].values
    if s.size < 2:
        raise ValueError("at least two source sizes are needed to fit a power law")
    use = s >= fit_from
    if use.sum() < 2:  # a short study: fit its two largest sizes
        use = s >= np.sort(s)[-2]
        fit_from = float(np.sort(s)[-2])
    target = target_lambda_over_pixel * int(ds.attrs["n_subapertures"])
    out = ds.copy()
    for name in ("s_ron_rel_diff", "s_gamma_rel_diff", "im_rel_diff"):
        v = np.abs(ds[name].values[use])  # (n_sizes, n_modes)
        b, loga = np.polyfit(np.log(s[use]), np.log(np.maximum(v, 1e-12)), 1)
        out[f"fit_exponent_{name}"] = variable(f"fit_exponent_{name}", "mode", b)
        out[f"extrapolated_{name}"] = variable(
            f"extrapolated_{name}", "mode", np.exp(loga) * target**b
        )
    out.attrs["target_source_size"] = target
    out.attrs["target_lambda_over_pixel"] = target_lambda_over_pixel
    out.attrs["fit_from_lambda_over_d"] = fit_from
    return out
