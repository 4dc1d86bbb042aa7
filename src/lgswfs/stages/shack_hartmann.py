"""Stages of the Shack-Hartmann with the LGS: spots → calibration → sensitivity.

- :func:`spots`: the sensor's noiseless LGS images I0 (normalised by the pupil's flux), the
  weighting masks, the elongation map and the flux cropped by the field of view;
- :func:`calibration`: the centroiding matrix M (as its per-pixel coefficients: the design's
  (W)CoG or matched filter), the optical gains
  and the modal interaction matrix D (diffractive push-pull of every mode, or the paper's shift
  shortcut: one actuator's response, shifted, then D = D_zonal · M2C);
- :func:`sensitivity`: s_RON and s_γ per mode (paper Eq. 9-10) and the per-subaperture centroid
  covariances for read-out and photon noise (App. A).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..estimation.sensitivity import block_diagonal, least_squares_variances
from ..optics.aperture import config_keys as aperture_keys
from ..pipeline.datasets import inherited_attrs
from ..pipeline.variables import variable
from ..shack_hartmann.calibration import gradient_operator, push_pull, shift_shortcut
from ..shack_hartmann.centroiding import Centroider, covariance_blocks
from ..shack_hartmann.design import design_centroider, design_photons, model_of
from ..shack_hartmann.diffractive import SpotModel
from .common import centroider_from_calibration, design_weighting, modal_basis

log = logging.getLogger(__name__)

MODEL = "diffractive_sh_band_limited_mft"


def _subaperture_coords(model: SpotModel) -> dict[str, Any]:
    xs, ys = model.centres
    n = model.n_valid
    px = model.sensor.pixel_coordinates()
    return {
        "subaperture": variable("subaperture", "subaperture", np.arange(n, dtype=np.int32)),
        "subaperture_x": variable("subaperture_x", "subaperture", xs),
        "subaperture_y": variable("subaperture_y", "subaperture", ys),
        "pixel_y": variable("pixel_y", "pixel_y", px),
        "pixel_x": variable("pixel_x", "pixel_x", px),
    }


def spots(cfg: Mapping[str, Any], source: str = "lgs") -> xr.Dataset:
    """Noiseless images, weights, elongation and cropping of a Shack-Hartmann design.

    Returns
    -------
    xarray.Dataset
        ``reference_image`` (subaperture, pixel_y, pixel_x) = I0/N_ph, ``weight``,
        ``cropped_fraction``, ``elongation_length``, ``elongation_rms``, ``elongation_angle``.
    """
    model = model_of(cfg, source)
    sh = model.sensor
    ref, cropped = model.images(return_cropped=True)
    w = design_weighting(cfg, ref, sh.pixel_scale_arcsec)
    n_over = int((cropped > cfg["crop_warning_fraction"]).sum())
    if n_over:
        log.warning(
            "%d of %d subapertures lose more than %.0f %% of their light outside the %.3g″ field "
            "of view (worst %.1f %%): raise fov_arcsec to keep it",
            n_over,
            model.n_valid,
            100 * cfg["crop_warning_fraction"],
            sh.n_pixels * sh.pixel_scale_arcsec,
            100 * cropped.max(),
        )
    xs, ys = model.centres
    if model.lgs is not None:
        el = model.lgs.elongation(xs, ys)
    else:
        el = {k: np.zeros(model.n_valid) for k in ("length_arcsec", "rms_arcsec", "angle_deg")}
    sub = ("subaperture",)
    ds = xr.Dataset(
        {
            "reference_image": variable(
                "reference_image", ("subaperture", "pixel_y", "pixel_x"), ref
            ),
            "weight": variable(
                "weight",
                ("subaperture", "pixel_y", "pixel_x"),
                w,
                weighting=cfg["weighting"]["kind"],
            ),
            "cropped_fraction": variable("cropped_fraction", sub, cropped),
            "elongation_length": variable("elongation_length", sub, el["length_arcsec"]),
            "elongation_rms": variable("elongation_rms", sub, el["rms_arcsec"]),
            "elongation_angle": variable("elongation_angle", sub, el["angle_deg"]),
        },
        coords=_subaperture_coords(model),
        attrs={
            "design": cfg["design"],
            "guide_star": source,
            "diameter_m": sh.diameter,
            **aperture_keys(cfg["telescope_config"], as_attributes=True),
            "n_subapertures": sh.n_subapertures,
            "n_valid_subapertures": model.n_valid,
            "pixel_scale_arcsec": sh.pixel_scale_arcsec,
            "n_pixels": sh.n_pixels,
            "pupil_samples": sh.pupil_samples,
            "lambda_over_d_arcsec": sh.lambda_over_d_arcsec,
            "focal_step_arcsec": sh.focal_step_arcsec,
            "focal_grid_samples": model.n_focal,
            "psf_samples": model.psf_samples,
            "h_ref_m": model.lgs.h_ref if model.lgs is not None else np.inf,
            "launch_x_m": model.lgs.launch_position[0] if model.lgs is not None else np.nan,
            "launch_y_m": model.lgs.launch_position[1] if model.lgs is not None else np.nan,
        },
    )
    return ds


def _interaction_method(cfg: Mapping[str, Any]) -> str:
    """The interaction-matrix method of a design: ``auto`` is the diffractive push-pull up to
    40 × 40, then the paper's shift shortcut where it holds (SH and DM lattices alike, on the
    disc: a translated response needs a translation-invariant pupil, which an obstruction,
    spiders or segments break), the mean gradient over each subaperture's lit part otherwise
    (HARMONI's 68 × 68 on the 81 × 81 DM; the obstructed 40 m)."""
    method = cfg["interaction_matrix"]
    if method == "auto":
        tel = cfg["telescope_config"]
        if cfg["n_subapertures"] <= 40:
            method = "push_pull"
        elif cfg["n_subapertures"] == tel["n_subapertures"] and not aperture_keys(tel):
            method = "shift"
        else:
            method = "geometric"
    return method


def interaction_matrix(
    cfg: Mapping[str, Any],
    model: SpotModel,
    cent: Centroider,
    modes_ds: xr.Dataset,
    method: str,
    progress: bool = True,
) -> np.ndarray:
    """Modal interaction matrix D, arcsec per rad RMS, shape (2 n_valid, n_modes)."""
    sh = model.sensor
    a = cfg["push_amplitude_rad"]
    dm = modal_basis(modes_ds).mirror
    grid = sh.pupil_grid
    m2c = modes_ds["m2c"].values[:, : cfg.get("n_modes")]
    F = dm.influence_matrix(grid.coordinates)  # on the full sensor grid: (n², n_act), sparse
    if method == "push_pull":
        n_modes = m2c.shape[1]
        log.info("push-pull of %d modes through the diffractive model", n_modes)

        def phases():
            for i in range(n_modes):
                phase = (F @ m2c[:, i]).reshape(grid.n_pixels, grid.n_pixels)
                yield sh.subaperture_phases(phase)

        return push_pull(model, cent, phases(), a, progress=progress, desc="push-pull modes")
    if method == "shift":
        ia, ja = modes_ds["actuator_i"].values, modes_ds["actuator_j"].values
        centre = (dm.n_subapertures // 2, dm.n_subapertures // 2)
        if sh.n_subapertures != dm.n_subapertures:
            raise ValueError("the shift shortcut needs the SH and DM lattices to coincide")
        if aperture_keys(cfg["telescope_config"]):
            raise ValueError(
                "the shift shortcut needs the disc pupil (interaction_matrix: shift on an "
                "obstructed, spidered or segmented pupil): use geometric or push_pull"
            )
        k = int(np.flatnonzero((ia == centre[0]) & (ja == centre[1]))[0])
        phase = F[:, k].toarray().reshape(grid.n_pixels, grid.n_pixels)
        log.info("shift shortcut: push-pull of actuator %d at lattice %s", k, centre)
        col = push_pull(model, cent, [sh.subaperture_phases(phase)], a, progress=False)[:, 0]
        n = model.n_valid
        N = sh.n_subapertures
        valid = sh.valid()
        resp = np.zeros((2, N * N))
        resp[0, valid], resp[1, valid] = col[:n], col[n:]
        Dz = shift_shortcut(resp.reshape(2, N, N), centre, ia, ja, valid, N)
        return np.asarray(Dz @ m2c)
    if method == "geometric":
        log.info("geometric interaction matrix: mean phase gradient over each subaperture")
        return np.asarray((gradient_operator(sh) @ F) @ m2c)
    raise ValueError(f"unknown interaction-matrix method '{method}'")


def calibration(
    cfg: Mapping[str, Any], spots_ds: xr.Dataset, modes_ds: xr.Dataset, progress: bool = True
) -> xr.Dataset:
    """Optical gains, the centroiding matrix (as coefficients) and the modal interaction matrix."""
    model = model_of(cfg, spots_ds.attrs["guide_star"])
    ref = spots_ds["reference_image"].values.astype(float)
    cent = design_centroider(cfg, model, ref, spots_ds["weight"].values)
    gains = cent.gains
    if cfg["centroiding"] == "matched_filter":
        mf = cfg["matched_filter"]
        estimator_attrs = {
            "design_magnitude": mf["design_magnitude"],
            "design_photons": design_photons(cfg),
            "design_ron_electrons": cfg["ron_electrons"],
            "constrain_flux": int(mf["constrain_flux"]),
        }
        log.info(
            "matched filter at magnitude %g (%.4g photons per frame on the pupil, RON %g e-), "
            "optical gains %.4f ... %.4f",
            mf["design_magnitude"],
            estimator_attrs["design_photons"],
            cfg["ron_electrons"],
            gains.min(),
            gains.max(),
        )
    else:
        estimator_attrs = {}
    method = _interaction_method(cfg)
    D = interaction_matrix(cfg, model, cent, modes_ds, method, progress=progress)
    n = model.n_valid
    npx = model.sensor.n_pixels
    mx, my = cent.coefficients(npx)
    slope = np.arange(2 * n, dtype=np.int32)
    ds = xr.Dataset(
        {
            "optical_gain": variable("optical_gain", ("subaperture", "axis"), gains),
            "reference_centroid": variable(
                "reference_centroid", ("subaperture", "axis"), cent.reference_centroid
            ),
            "centroiding_x": variable("centroiding_x", ("subaperture", "pixel_y", "pixel_x"), mx),
            "centroiding_y": variable("centroiding_y", ("subaperture", "pixel_y", "pixel_x"), my),
            "interaction_matrix": variable(
                "interaction_matrix", ("slope", "mode"), D.astype(np.float64), units="arcsec rad-1"
            ),
        },
        coords={
            **{k: v for k, v in _subaperture_coords(model).items()},
            "axis": variable("axis", "axis", np.array(["x", "y"], dtype=object)),
            "slope": variable("slope", "slope", slope),
            "mode": ("mode", modes_ds["mode"].values[: D.shape[1]], modes_ds["mode"].attrs),
        },
        attrs={
            **inherited_attrs(spots_ds),
            "interaction_method": method,
            "push_amplitude_rad": cfg["push_amplitude_rad"],
            "centroiding": cfg["centroiding"],
            **estimator_attrs,
        },
    )
    return ds


def sensitivity(spots_ds: xr.Dataset, calib: xr.Dataset, modes: slice = slice(None)) -> xr.Dataset:
    """s_RON, s_γ per mode and per-subaperture centroid covariances of a calibrated SH.

    Parameters
    ----------
    modes : slice
        Modes of the reconstructor (default: all modes of the interaction matrix).
    """
    cent = centroider_from_calibration(calib)
    ref = spots_ds["reference_image"].values.astype(float)
    b_ron = covariance_blocks(cent)
    b_ph = covariance_blocks(cent, ref)
    D = calib["interaction_matrix"].values[:, modes]
    n = cent.n_subapertures
    v_ron, v_ph = least_squares_variances(D, [block_diagonal(b_ron), block_diagonal(b_ph)])
    s_ron, s_g = np.sqrt(n / v_ron), 1.0 / np.sqrt(v_ph)
    mode = calib["mode"].values[modes]
    ds = xr.Dataset(
        {
            "s_ron": variable("s_ron", "mode", s_ron),
            "s_gamma": variable("s_gamma", "mode", s_g),
            "centroid_cov_ron": variable(
                "centroid_cov_ron", ("subaperture", "axis", "axis2"), b_ron
            ),
            "centroid_cov_photon": variable(
                "centroid_cov_photon", ("subaperture", "axis", "axis2"), b_ph
            ),
        },
        coords={
            "mode": ("mode", mode, calib["mode"].attrs),
            "subaperture": calib["subaperture"],
            "subaperture_x": calib["subaperture_x"],
            "subaperture_y": calib["subaperture_y"],
            "axis": calib["axis"],
            "axis2": variable("axis2", "axis2", np.array(["x", "y"], dtype=object)),
        },
        attrs={**inherited_attrs(calib), "n_sap": n},
    )
    return ds
