"""A configured pyramid design: its models and their responses to a modal basis.

A design is its config slice (:func:`lgswfs.pipeline.config.pyramid_slice`: the design's keys, its
telescope, the LGS, the sensing wavelength). From it:

- :func:`diffractive_model`: the modulated diffractive pyramid of :mod:`lgswfs.pyramid.diffractive` (NGS);
- :func:`local_model`: the local geometric model of :mod:`lgswfs.pyramid.local` with the LGS,
  and :func:`local_response`, its interaction matrix D = J · G · F · M2C;
- :func:`exact_lgs_sensor` and :func:`exact_lgs_response`: the exact diffractive pyramid with the
  3D LGS (:mod:`lgswfs.pyramid.extended_source`) on the local model's valid pixels, and its exact
  Jacobian;
- :func:`sensitivities_of`: s_RON, s_γ of a reduced-intensity interaction matrix;
- :func:`mode_frequencies`: each mode's spatial frequency (the argument of the local model's
  correction, :mod:`lgswfs.pyramid.correction`).

Modal bases are :class:`lgswfs.optics.modal_basis.ModalBasis` objects.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
from tqdm.auto import tqdm

from ..estimation.sensitivity import least_squares_variances
from ..lgs.guide_star import LaserGuideStar
from ..lgs.guide_star import from_config as lgs_from_config
from ..optics.aperture import from_config as aperture_from_config
from ..optics.modal_basis import ModalBasis
from .correction import spatial_frequency
from .diffractive import Pyramid, PyramidModel, mode_phases, pyramid_model
from .extended_source import (
    ExtendedSourcePyramid,
    choose_method,
    point_sum_pyramid,
    required_pupil_samples,
)
from .local import LocalPyramid, local_pyramid

MODES_PER_CHUNK = 100
"""Mode maps evaluated at once (the maps of 4000 modes at 40 m would be 3 GB)."""

EXACT_MODES_PER_CHUNK = 25
"""Modes per call of the exact model's Jacobian."""

log = logging.getLogger(__name__)


def diffractive_model(cfg: Mapping[str, Any], workers: int = 1) -> PyramidModel:
    """The diffractive modulated pyramid of a design's config slice (NGS); ``workers``: its
    threads (:class:`lgswfs.pyramid.diffractive.PyramidModel`)."""
    tel = cfg["telescope_config"]
    pyr = Pyramid(
        tel["diameter_m"],
        cfg["n_subapertures"],
        cfg["wavelength_sensing_m"],
        cfg["modulation_lambda_over_d"],
        n_modulation_points=None
        if cfg["n_modulation_points"] == "auto"
        else cfg["n_modulation_points"],
        pupil_samples=cfg["pupil_samples"],
        padding=cfg["padding"],
        aperture=aperture_from_config(tel),
    )
    return pyramid_model(pyr, valid_threshold=cfg["valid_pixel_threshold"], workers=workers)


def local_response(
    cfg: Mapping[str, Any],
    basis: ModalBasis,
    lgs: LaserGuideStar | None = None,
    model: LocalPyramid | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Interaction matrix (4 N_sap, n_modes) and I0 (4, N_sap) of the local model of a design
    with its LGS (or ``lgs``; or the already built ``model``): D = J · G · F · M2C."""
    lp = local_model(cfg, lgs) if model is None else model
    F = basis.mirror.influence_matrix(lp.geometry.pupil_grid.coordinates)
    return np.asarray((lp.phase_operator() @ F) @ basis.m2c), lp.reference()


def local_valid_pixels(cfg: Mapping[str, Any], lgs: LaserGuideStar | None = None) -> np.ndarray:
    """The local model's valid pixel positions, boolean (N, N): the exact models use them too."""
    N = cfg["n_subapertures"]
    return local_model(cfg, lgs).geometry.valid().reshape(N, N)


def local_model(cfg: Mapping[str, Any], lgs: LaserGuideStar | None = None) -> LocalPyramid:
    """The local (geometric) pyramid of a design's config slice with its LGS (or ``lgs``)."""
    D_m = cfg["telescope_config"]["diameter_m"]
    return local_pyramid(
        D_m,
        cfg["n_subapertures"],
        cfg["wavelength_sensing_m"],
        lgs_from_config(cfg["lgs"], D_m) if lgs is None else lgs,
        pupil_samples=cfg["pupil_samples"],
        valid_threshold=cfg["valid_pixel_threshold"],
        aperture=aperture_from_config(cfg["telescope_config"]),
    )


@dataclass(frozen=True)
class ExactLGSResponse:
    """Interaction matrix and I0 of the exact diffractive pyramid with an LGS.

    Attributes
    ----------
    D : numpy.ndarray
        ΔI per rad RMS, (4 N_sap, n_modes).
    I0 : numpy.ndarray
        Flat-wavefront intensities of the valid pixels, (4, N_sap), summing to 1.
    photon_fraction : float
        Share of the pupil's photons in the valid pixels.
    method : str
        ``mutual_intensity`` or ``point_sum`` (:func:`lgswfs.pyramid.extended_source.choose_method`).
    pupil_samples : int
        Pupil samples per detector pixel of the diffractive grid.
    n_terms : int
        Offsets Δ (mutual intensity) or point samples (point sum) of one frame.
    """

    D: np.ndarray
    I0: np.ndarray
    photon_fraction: float
    method: str
    pupil_samples: int
    n_terms: int


def exact_lgs_response(
    cfg: Mapping[str, Any],
    basis: ModalBasis,
    lgs: LaserGuideStar | None = None,
    modes: np.ndarray | None = None,
    pupil_samples: int | None = None,
    workers: int = 1,
    progress: bool = True,
) -> ExactLGSResponse:
    """Exact diffractive interaction matrix of a pyramid design with its LGS (or ``lgs``).

    The unmodulated pyramid of :mod:`lgswfs.pyramid.diffractive` on the valid pixels of the local model,
    with the source summed exactly (:mod:`lgswfs.pyramid.extended_source`: the mutual-intensity sum, or
    the point sum for a small round source, whichever is cheaper), on the smallest pupil grid that
    holds the source (:func:`~lgswfs.pyramid.extended_source.required_pupil_samples`) and at least
    ``diffractive.min_pupil_samples``; the Jacobian is exact (no push-pull).

    Parameters
    ----------
    cfg : mapping
        The design's config slice (:func:`lgswfs.pipeline.config.pyramid_slice`).
    basis : ModalBasis
        The telescope's modes.
    lgs : LaserGuideStar, optional
        Source (default: the configured LGS on this telescope).
    modes : numpy.ndarray, optional
        Mode indices (default all).
    pupil_samples : int, optional
        Impose the pupil sampling (convergence checks).
    workers : int
        FFT threads.
    progress : bool
        Progress bar over the modes.
    """
    tel = cfg["telescope_config"]
    D_m, N, wl = tel["diameter_m"], cfg["n_subapertures"], cfg["wavelength_sensing_m"]
    src = lgs_from_config(cfg["lgs"], D_m) if lgs is None else lgs
    opts = cfg["diffractive"]
    ps = pupil_samples or max(
        required_pupil_samples(D_m, N, wl, src), int(opts["min_pupil_samples"])
    )
    ps += (N * ps) % 2
    pyr = Pyramid(D_m, N, wl, 0.0, pupil_samples=ps, aperture=aperture_from_config(tel))
    tol = float(opts["coherence_tolerance"])
    method = choose_method(pyr, src, tol)
    if method == "mutual_intensity":
        sensor = exact_lgs_sensor(cfg, ps, workers=workers, lgs=src)
        model, n_terms = sensor.model, sensor.offsets.n
        fraction = model.detector_fraction * sensor.valid_flux
        i0 = sensor.i0
    else:
        sensor = point_sum_pyramid(
            pyr, src.beam_fwhm_arcsec, valid_pixels=local_valid_pixels(cfg, src), workers=workers
        )
        model, n_terms = sensor, int(sensor.source_positions.shape[0])
        fraction = model.detector_fraction * (1 - model.outside_valid_fraction)
        i0 = sensor.i0
    idx = np.arange(basis.n_modes) if modes is None else np.asarray(modes)
    log.info(
        "exact LGS pyramid (%s): %d pupil samples per pixel, %d terms per frame, %d modes",
        method,
        ps,
        n_terms,
        idx.size,
    )
    D = np.empty((model.n_valid, idx.size))
    bar = tqdm(total=idx.size, disable=not progress, desc=f"PWFS LGS exact Jacobian ({method})")
    for c in range(0, idx.size, EXACT_MODES_PER_CHUNK):
        sel = idx[c : c + EXACT_MODES_PER_CHUNK]
        D[:, c : c + sel.size] = sensor.jacobian(mode_phases(basis, pyr, sel))
        bar.update(sel.size)
    bar.close()
    return ExactLGSResponse(
        D, np.asarray(i0, dtype=float).reshape(4, -1), fraction, method, ps, n_terms
    )


def exact_lgs_sensor(
    cfg: Mapping[str, Any],
    pupil_samples: int,
    workers: int = 1,
    lgs: LaserGuideStar | None = None,
) -> ExtendedSourcePyramid:
    """The exact diffractive pyramid of a design with its configured LGS (or ``lgs``) by the
    mutual-intensity sum, on ``pupil_samples`` per pixel and the local model's valid pixels: the
    frame model of :func:`exact_lgs_response` and of the E2E loop's exact sensor."""
    tel = cfg["telescope_config"]
    D_m, N, wl = tel["diameter_m"], cfg["n_subapertures"], cfg["wavelength_sensing_m"]
    src = lgs_from_config(cfg["lgs"], D_m) if lgs is None else lgs
    valid = local_valid_pixels(cfg, src)
    pyr = Pyramid(D_m, N, wl, 0.0, pupil_samples=pupil_samples, aperture=aperture_from_config(tel))
    tol = float(cfg["diffractive"]["coherence_tolerance"])
    return ExtendedSourcePyramid(
        pyramid_model(pyr, valid_pixels=valid, workers=workers), src, tol, workers=workers
    )


def sensitivities_of(D: np.ndarray, I0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """s_RON and s_γ per mode of the reduced intensity (paper Eq. 9, 10 with G⁺ = D⁺): RON
    covariance 𝟙, photon noise diag(I0), N_sap = I0.shape[1] pixel positions."""
    n = I0.shape[1]
    v_ron, v_ph = least_squares_variances(
        D, [sp.identity(4 * n, format="csr"), sp.diags(np.asarray(I0, dtype=float).ravel())]
    )
    return np.sqrt(n / v_ron), 1.0 / np.sqrt(v_ph)


def mode_frequencies(cfg: Mapping[str, Any], basis: ModalBasis) -> np.ndarray:
    """Spatial frequency of every mode in cycles per pupil pixel, from its map at the local
    model's sampling (``pupil_samples`` per pixel), as :func:`lgswfs.pyramid.correction.spatial_frequency`."""
    ps = cfg["pupil_samples"]
    grid = basis.pupil_grid(ps)
    mask = grid.mask()
    pitch = cfg["telescope_config"]["diameter_m"] / cfg["n_subapertures"]
    n = basis.n_modes
    out = np.empty(n)
    for c in range(0, n, MODES_PER_CHUNK):  # the maps of 4000 modes at 40 m would be 3 GB
        sel = np.arange(c, min(c + MODES_PER_CHUNK, n))
        maps = basis.maps(sel, ps)
        out[sel] = spatial_frequency(maps, mask, grid.pixel_size, pitch)
    return out
