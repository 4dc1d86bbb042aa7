"""Stage ``pwfs_sensitivity``: interaction matrix and sensitivities of a pyramid design.

Models (each dataset records its own in ``lgswfs_model``):

- NGS (modulated, ``modulation_lambda_over_d``): the diffractive pyramid of
  :mod:`lgswfs.pyramid`, interaction matrix = exact linear response (:meth:`PyramidModel.jacobian`);
- LGS (unmodulated): the local (geometric) pyramid of :mod:`lgswfs.pyramid_local`, validated
  against the diffractive LGS reference of :mod:`lgswfs.pyramid_lgs` by the convergence study
  (``fig_pwfs_lgs_model_convergence``): the brute-force reference does not fit at 8–40 m.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.sparse as sp
import xarray as xr
from tqdm.auto import tqdm

from ..lgs import LaserGuideStar
from ..lgs import from_config as lgs_from_config
from ..pyramid import Pyramid, PyramidModel, mode_phases, pyramid_model
from ..pyramid_local import LocalPyramid, local_pyramid
from ..sensitivity import least_squares_variances
from . import modes as modes_stage

MODELS = {"lgs": "pyramid_local_geometric", "ngs": "pyramid_diffractive_jacobian"}
MODES_PER_CHUNK = 100

log = logging.getLogger(__name__)


def sensitivity(cfg: Mapping[str, Any], modes_ds: xr.Dataset, source: str = "lgs") -> xr.Dataset:
    """s_RON and s_γ per mode of a pyramid design with the LGS or the modulated NGS.

    The measurement is the reduced intensity of the 4 × N_sap valid pixels; read-out noise has
    covariance 𝟙 (Σ_RON = 1, N_ph = 1) and photon noise diag(I0); N_sap = valid pixel positions.
    The LGS dataset also holds the per-pixel slopes covariances the GLS stage combines.
    """
    if source == "ngs":
        return _ngs_sensitivity(cfg, modes_ds)
    if source != "lgs":
        raise ValueError(f"source must be 'lgs' or 'ngs', got {source!r}")
    lp = local_model(cfg)
    dm = modes_stage.mirror(modes_ds)
    F = dm.influence_matrix(lp.geometry.pupil_grid.coordinates)
    D = np.asarray((lp.phase_operator() @ F) @ modes_ds["m2c"].values)
    I0 = lp.reference()
    xs, ys = lp.geometry.subaperture_centres()
    v = lp.geometry.valid()
    ds = _dataset(cfg, modes_ds, D, I0, xs[v], ys[v], "lgs")
    ds.attrs["photon_fraction"] = lp.photon_fraction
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
    v_ron, v_ph = least_squares_variances(
        D, [sp.identity(4 * n, format="csr"), sp.diags(np.asarray(I0, dtype=float).ravel())]
    )
    return xr.Dataset(
        {
            "s_ron": (
                "mode",
                np.sqrt(n / v_ron),
                {"units": "1", "long_name": "sensitivity to read-out noise (Eq. 9)"},
            ),
            "s_gamma": (
                "mode",
                1.0 / np.sqrt(v_ph),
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
