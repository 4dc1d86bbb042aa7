"""Stage ``pwfs_sensitivity``: interaction matrix and sensitivities of a pyramid design.

Models (each dataset records its own in ``lgswfs_model`` and ``lgs_model``):

- NGS (modulated, ``modulation_lambda_over_d``): the diffractive pyramid of
  :mod:`lgswfs.pyramid`, interaction matrix = exact linear response (:meth:`PyramidModel.jacobian`);
- LGS (unmodulated), by the design's ``lgs_model``: the exact diffractive 3D-LGS model of
  :mod:`lgswfs.pyramid_extended` (``diffractive``, where its pupil grid fits: 8 m), or the local
  geometric model of :mod:`lgswfs.pyramid_local` × the correction measured against the exact
  model by the ``pwfs_source_size`` study (``local_corrected``, :mod:`lgswfs.pyramid_correction`),
  or the local model as it is (``local``; it over-estimates the sensitivities, fig_pwfs_source_size).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp
import xarray as xr
from tqdm.auto import tqdm

from ..lgs import LaserGuideStar
from ..lgs import from_config as lgs_from_config
from ..pyramid import Pyramid, PyramidModel, mode_phases, pyramid_model
from ..pyramid_correction import fit_correction, spatial_frequency
from ..pyramid_extended import (
    ExtendedSourcePyramid,
    choose_method,
    point_sum_pyramid,
    required_pupil_samples,
)
from ..pyramid_local import LocalPyramid, local_pyramid
from ..sensitivity import least_squares_variances
from . import modes as modes_stage

MODES_PER_CHUNK = 100
EXACT_MODES_PER_CHUNK = 25

log = logging.getLogger(__name__)


def sensitivity(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    source: str = "lgs",
    correction_ds: xr.Dataset | None = None,
    workers: int = 1,
    progress: bool = True,
) -> xr.Dataset:
    """s_RON and s_γ per mode of a pyramid design with the LGS or the modulated NGS.

    The measurement is the reduced intensity of the 4 × N_sap valid pixels; read-out noise has
    covariance 𝟙 (Σ_RON = 1, N_ph = 1) and photon noise diag(I0); N_sap = valid pixel positions.
    With the LGS, the design's ``lgs_model`` chooses the interaction matrix and I0:

    - ``diffractive``: the exact diffractive model (:func:`exact_lgs_response`);
    - ``local_corrected``: the local model with its IM columns multiplied by the correction
      c(f) measured against the exact model in ``correction_ds`` (the ``pwfs_source_size``
      study, :mod:`lgswfs.pyramid_correction`), f the mode's spatial frequency;
    - ``local``: the local geometric model as it is.

    The LGS dataset also holds the per-pixel slopes covariances of the local model, which the
    GLS stage combines, and the measured error of its model (attributes ``lgs_model_error_*``).
    """
    if source == "ngs":
        return _ngs_sensitivity(cfg, modes_ds)
    if source != "lgs":
        raise ValueError(f"source must be 'lgs' or 'ngs', got {source!r}")
    kind = cfg["lgs_model"]
    lp = local_model(cfg)
    xs, ys = lp.geometry.subaperture_centres()
    v = lp.geometry.valid()
    attrs: dict[str, Any] = {"lgs_model": kind}
    if kind == "diffractive":
        exact = exact_lgs_response(cfg, modes_ds, workers=workers, progress=progress)
        D, I0, fraction = exact.D, exact.I0, exact.photon_fraction
        attrs.update(
            exact_method=exact.method,
            exact_pupil_samples=exact.pupil_samples,
            exact_terms=exact.n_terms,
        )
        attrs["lgs_model_error_basis"] = (
            "exact diffractive model, checked against the brute-force sum (tests); its pupil-"
            "sampling convergence is in results/studies/pwfs_source_size.nc"
        )
    else:
        D, I0 = local_response(cfg, modes_ds, model=lp)
        fraction = lp.photon_fraction
        if kind == "local_corrected":
            if correction_ds is None or "correction_lgs" not in correction_ds:
                raise ValueError(
                    f"pyramid.{cfg['design']}.lgs_model local_corrected needs the "
                    "pwfs_source_size study with include_lgs"
                )
            c = correction_ds
            first = int(c.attrs["first_controlled_mode"]) - 1
            fit = fit_correction(
                c["mode_frequency"].values[first:], c["correction_lgs"].values[first:]
            )
            factor = fit(mode_frequencies(cfg, modes_ds))
            D = D * factor[None, :]
            attrs.update(_corrected_error_attrs(c))
            attrs["correction_from"] = str(c.attrs["design"])
            log.info(
                "local model corrected by the %s study: column factors %.3f … %.3f",
                c.attrs["design"],
                factor.min(),
                factor.max(),
            )
    ds = _dataset(cfg, modes_ds, D, I0, xs[v], ys[v], "lgs")
    ds.attrs["photon_fraction"] = fraction
    ds.attrs.update(attrs)
    if kind == "local_corrected":
        ds["correction_factor"] = (
            "mode",
            factor,
            {
                "units": "1",
                "long_name": "factor c(f) applied to the local model's IM column (and s) of each mode",
            },
        )
    cov_ron, cov_ph = lp.slope_covariances()
    axes = {"units": "1", "long_name": "slope axis"}
    return ds.assign(
        slope_cov_ron=(
            ("pixel", "axis", "axis2"),
            cov_ron,
            {
                "units": "arcsec2",
                "long_name": "slopes covariance for RON = 1 e- and N_ph = 1 (multiply by RON^2/N_ph^2)",
            },
        ),
        slope_cov_photon=(
            ("pixel", "axis", "axis2"),
            cov_ph,
            {
                "units": "arcsec2",
                "long_name": "slopes covariance from photon noise for N_ph = 1 (divide by N_ph)",
            },
        ),
    ).assign_coords(
        axis=("axis", np.array(["x", "y"], dtype=object), axes),
        axis2=(
            "axis2",
            np.array(["x", "y"], dtype=object),
            {**axes, "long_name": "slope axis (second)"},
        ),
    )


def mode_frequencies(cfg: Mapping[str, Any], modes_ds: xr.Dataset) -> np.ndarray:
    """Spatial frequency of every mode in cycles per pupil pixel, from its map at the local
    model's sampling (``pupil_samples`` per pixel), as :func:`lgswfs.pyramid_correction.spatial_frequency`."""
    ps = cfg["pupil_samples"]
    grid = modes_stage.pupil_grid(modes_ds, ps)
    mask = grid.mask()
    pitch = cfg["telescope_config"]["diameter_m"] / cfg["n_subapertures"]
    n = modes_ds.sizes["mode"]
    out = np.empty(n)
    for c in range(0, n, MODES_PER_CHUNK):  # the maps of 4000 modes at 40 m would be 3 GB
        sel = np.arange(c, min(c + MODES_PER_CHUNK, n))
        maps = modes_stage.mode_maps(modes_ds, sel, ps)
        out[sel] = spatial_frequency(maps, mask, grid.pixel_size, pitch)
    return out


def model_name(cfg: Mapping[str, Any], source: str) -> str:
    """The ``lgswfs_model`` of a pyramid sensitivity dataset."""
    if source == "ngs":
        return "pyramid_diffractive_jacobian"
    return {
        "local": "pyramid_local_geometric",
        "local_corrected": "pyramid_local_geometric_corrected",
        "diffractive": "pyramid_exact_diffractive_lgs",
    }[cfg["lgs_model"]]


def _corrected_error_attrs(study: xr.Dataset) -> dict[str, Any]:
    """Remaining error of the corrected local model: the correction measured on the study's
    transfer design applied to the studied design, against its exact model (configured LGS)."""
    if "local_corrected" not in study["model"].values:
        return {"lgs_model_error_basis": "not measured (the study has no transfer_from design)"}
    sel = {"model": "local_corrected"}
    out = {
        f"lgs_model_error_{q}_{k}": float(study[f"{q}_error_{k}_lgs"].sel(sel))
        for q in ("s_ron", "s_gamma")
        for k in ("mean_ratio", "noise", "max_abs")
    }
    out["correction_tested_from"] = str(study.attrs["transfer_from"])
    out["lgs_model_error_basis"] = (
        f"correction measured on {study.attrs['transfer_from']} applied to the local model of "
        f"{study.attrs['design']}, against its exact diffractive model, configured LGS, modes >= "
        f"{study.attrs['first_controlled_mode']} (results/studies/pwfs_source_size.nc)"
    )
    return out


def local_response(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    lgs: LaserGuideStar | None = None,
    model: LocalPyramid | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Interaction matrix (4 N_sap, n_modes) and I0 (4, N_sap) of the local model of a design
    with its LGS (or ``lgs``; or the already built ``model``): D = J · G · F · M2C."""
    lp = local_model(cfg, lgs) if model is None else model
    F = modes_stage.mirror(modes_ds).influence_matrix(lp.geometry.pupil_grid.coordinates)
    return np.asarray((lp.phase_operator() @ F) @ modes_ds["m2c"].values), lp.reference()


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
        ``mutual_intensity`` or ``point_sum`` (:func:`lgswfs.pyramid_extended.choose_method`).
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
    modes_ds: xr.Dataset,
    lgs: LaserGuideStar | None = None,
    modes: np.ndarray | None = None,
    pupil_samples: int | None = None,
    workers: int = 1,
    progress: bool = True,
) -> ExactLGSResponse:
    """Exact diffractive interaction matrix of a pyramid design with its LGS (or ``lgs``).

    The unmodulated pyramid of :mod:`lgswfs.pyramid` on the valid pixels of the local model,
    with the source summed exactly (:mod:`lgswfs.pyramid_extended`: the mutual-intensity sum, or
    the point sum for a small round source, whichever is cheaper), on the smallest pupil grid that
    holds the source (:func:`~lgswfs.pyramid_extended.required_pupil_samples`) and at least
    ``diffractive.min_pupil_samples``; the Jacobian is exact (no push-pull).

    Parameters
    ----------
    cfg : mapping
        The design's config slice (:func:`lgswfs.config.pyramid_slice`).
    modes_ds : xarray.Dataset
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
    pyr = Pyramid(D_m, N, wl, 0.0, pupil_samples=ps)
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
    idx = np.arange(modes_ds.sizes["mode"]) if modes is None else np.asarray(modes)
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
        D[:, c : c + sel.size] = sensor.jacobian(mode_phases(modes_ds, pyr, sel))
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
    pyr = Pyramid(D_m, N, wl, 0.0, pupil_samples=pupil_samples)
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


def diffractive_model(cfg: Mapping[str, Any]) -> PyramidModel:
    """The diffractive modulated pyramid of a design's config slice (NGS)."""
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
        central_obstruction=tel.get("central_obstruction", 0.0),
    )
    return pyramid_model(pyr, valid_threshold=cfg["valid_pixel_threshold"])


def _ngs_sensitivity(cfg: Mapping[str, Any], modes_ds: xr.Dataset) -> xr.Dataset:
    """Diffractive modulated pyramid with the NGS; modes propagated in chunks of
    :data:`MODES_PER_CHUNK` (their maps on the pupil grid are never all in memory)."""
    model = diffractive_model(cfg)
    pyr = model.sensor
    n_modes = modes_ds.sizes["mode"]
    log.info(
        "diffractive PWFS: %d modes, %d valid pixels, %d modulation points",
        n_modes,
        model.n_sap,
        pyr.n_points,
    )
    D = np.empty((model.n_valid, n_modes))
    chunks = range(0, n_modes, MODES_PER_CHUNK)
    for c in tqdm(chunks, desc="PWFS NGS interaction matrix (chunks of modes)"):
        sel = slice(c, min(c + MODES_PER_CHUNK, n_modes))
        D[:, sel] = model.jacobian(mode_phases(modes_ds, pyr, sel))
    cx = (np.arange(pyr.n_subapertures) - (pyr.n_subapertures - 1) / 2) * pyr.pitch
    X, Y = np.meshgrid(cx, cx)
    v = model.valid_pixels
    ds = _dataset(cfg, modes_ds, D, model.i0.reshape(4, -1), X[v], Y[v], "ngs")
    ds.attrs["n_modulation_points"] = pyr.n_points
    ds.attrs["outside_valid_fraction"] = model.outside_valid_fraction
    ds.attrs["photon_fraction"] = model.detector_fraction * (1 - model.outside_valid_fraction)
    return ds


def _dataset(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    D: np.ndarray,
    I0: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    source: str,
) -> xr.Dataset:
    """Sensitivities (least squares on D with 𝟙 and diag(I0)), I0 and D as a dataset."""
    n = I0.shape[1]
    s_ron, s_gamma = sensitivities_of(D, I0)
    return xr.Dataset(
        {
            "s_ron": (
                "mode",
                s_ron,
                {"units": "1", "long_name": "sensitivity to read-out noise (Eq. 9)"},
            ),
            "s_gamma": (
                "mode",
                s_gamma,
                {"units": "1", "long_name": "sensitivity to photon noise (Eq. 10)"},
            ),
            "reference_intensity": (
                ("face", "pixel"),
                I0,
                {
                    "units": "1",
                    "long_name": "I0: flat-wavefront intensity per photon in the valid pixels",
                },
            ),
            "interaction_matrix": (
                ("measurement", "mode"),
                D,
                {"units": "rad-1", "long_name": "reduced intensity per rad RMS of each mode"},
            ),
        },
        coords={
            "mode": ("mode", modes_ds["mode"].values, modes_ds["mode"].attrs),
            "face": (
                "face",
                np.arange(4, dtype=np.int32),
                {"units": "1", "long_name": "pyramid face: (-x,-y), (+x,-y), (-x,+y), (+x,+y)"},
            ),
            "pixel": (
                "pixel",
                np.arange(n, dtype=np.int32),
                {"units": "1", "long_name": "valid pupil pixel"},
            ),
            "pixel_x": ("pixel", x, {"units": "m", "long_name": "pupil pixel centre x"}),
            "pixel_y": ("pixel", y, {"units": "m", "long_name": "pupil pixel centre y"}),
            "measurement": (
                "measurement",
                np.arange(4 * n, dtype=np.int32),
                {"units": "1", "long_name": "face-major index of the reduced intensity"},
            ),
        },
        attrs={
            "design": cfg["design"],
            "guide_star": source,
            "diameter_m": cfg["telescope_config"]["diameter_m"],
            "n_subapertures": cfg["n_subapertures"],
            "n_sap": n,
            "modulation_lambda_over_d": cfg["modulation_lambda_over_d"] if source == "ngs" else 0.0,
        },
    )
