"""Stage ``pwfs_sensitivity``: interaction matrix and sensitivities of a pyramid design.

Models (each dataset records its own in ``lgswfs_model`` and ``lgs_model``):

- NGS (modulated, ``modulation_lambda_over_d``): the diffractive pyramid of
  :mod:`lgswfs.pyramid.diffractive`, interaction matrix = exact linear response (:meth:`PyramidModel.jacobian`);
- LGS (unmodulated), by the design's ``lgs_model``: the exact diffractive 3D-LGS model of
  :mod:`lgswfs.pyramid.extended_source` (``diffractive``, where its pupil grid fits: 8 m), or the local
  geometric model of :mod:`lgswfs.pyramid.local` × the correction measured against the exact
  model by the ``pwfs_source_size`` study (``local_corrected``, :mod:`lgswfs.pyramid.correction`),
  or the local model as it is (``local``; it over-estimates the sensitivities, fig_pwfs_source_size).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from ..estimation.best_estimators import pixel_variances, weighted_variances
from ..optics.aperture import from_config as aperture_from_config
from ..optics.modal_basis import ModalBasis
from ..optics.photometry import photons
from ..pipeline.variables import variable
from ..pyramid.correction import fit_correction
from ..pyramid.design import (
    MODES_PER_CHUNK,
    diffractive_model,
    exact_lgs_response,
    local_model,
    local_response,
    mode_frequencies,
    sensitivities_of,
)
from ..pyramid.diffractive import mode_phases
from ..pyramid.local import LocalPyramid
from .common import modal_basis

log = logging.getLogger(__name__)


def sensitivity(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    source: str = "lgs",
    correction_ds: xr.Dataset | None = None,
    workers: int = 1,
    progress: bool = True,
    twin_ds: xr.Dataset | None = None,
) -> xr.Dataset:
    """s_RON and s_γ per mode of a pyramid design with the LGS or the modulated NGS.

    With the NGS, ``twin_ds`` is the NGS dataset of a least-squares design with the same optics
    (:func:`lgswfs.pipeline.config.least_squares_twin`): a weighted design takes its interaction
    matrix and I0 and only reweights them (the same dataset as computing D again).

    The measurement is the reduced intensity of the 4 × N_sap valid pixels; read-out noise has
    covariance 𝟙 (Σ_RON = 1, N_ph = 1) and photon noise diag(I0); N_sap = valid pixel positions.
    With the LGS, the design's ``lgs_model`` chooses the interaction matrix and I0:

    - ``diffractive``: the exact diffractive model (:func:`exact_lgs_response`);
    - ``local_corrected``: the local model with its IM columns multiplied by the correction
      c(f) measured against the exact model in ``correction_ds`` (the ``pwfs_source_size``
      study, :mod:`lgswfs.pyramid.correction`), f the mode's spatial frequency;
    - ``local``: the local geometric model as it is.

    The LGS dataset also holds the local model's per-pixel tilt Jacobian and the covariances
    of its slopes and of its scores J_kᵀ ΔI_k, which the asterism and LTAO stages combine, and the measured error of its model (attributes ``lgs_model_error_*``).
    """
    if source == "ngs":
        if twin_ds is not None:
            return _reweighted(cfg, modes_ds, twin_ds)
        return _ngs_sensitivity(cfg, modes_ds, workers)
    if source != "lgs":
        raise ValueError(f"source must be 'lgs' or 'ngs', got {source!r}")
    kind = cfg["lgs_model"]
    basis = modal_basis(modes_ds)
    lp = local_model(cfg)
    xs, ys = lp.geometry.subaperture_centres()
    v = lp.geometry.valid()
    attrs: dict[str, Any] = {"lgs_model": kind}
    factor = None
    if kind == "diffractive":
        D, I0, fraction, exact_attrs = _exact_response(cfg, basis, workers, progress)
        attrs.update(exact_attrs)
    else:
        D, I0 = local_response(cfg, basis, model=lp)
        fraction = lp.photon_fraction
        if kind == "local_corrected":
            factor, corrected_attrs = _correction_factor(cfg, basis, correction_ds)
            D = D * factor[None, :]
            attrs.update(corrected_attrs)
    ds = _dataset(cfg, modes_ds, D, I0, xs[v], ys[v], "lgs", fraction)
    ds.attrs.update(attrs)
    if factor is not None:
        ds["correction_factor"] = variable("correction_factor", "mode", factor)
    return _with_local_covariances(ds, lp)


def _exact_response(
    cfg: Mapping[str, Any], basis: ModalBasis, workers: int, progress: bool
) -> tuple[np.ndarray, np.ndarray, float, dict[str, Any]]:
    """The exact diffractive LGS interaction matrix (reduced intensity per rad RMS, shape
    (4 N_sap, n_modes)), I0, the photon fraction on the valid pixels and the attributes that
    say how it was computed."""
    exact = exact_lgs_response(cfg, basis, workers=workers, progress=progress)
    attrs = {
        "exact_method": exact.method,
        "exact_pupil_samples": exact.pupil_samples,
        "exact_terms": exact.n_terms,
        "lgs_model_error_basis": (
            "exact diffractive model, checked against the brute-force sum (tests); its pupil-"
            "sampling convergence is in results/studies/pwfs_source_size.nc"
        ),
    }
    return exact.D, exact.I0, exact.photon_fraction, attrs


def _correction_factor(
    cfg: Mapping[str, Any], basis: ModalBasis, correction_ds: xr.Dataset | None
) -> tuple[np.ndarray, dict[str, Any]]:
    """The local model's column factors c(f) per mode, fitted to the exact/local ratio that the
    ``pwfs_source_size`` study measured, with the attributes naming the study and its error."""
    if correction_ds is None or "correction_lgs" not in correction_ds:
        raise ValueError(
            f"pyramid.{cfg['design']}.lgs_model local_corrected needs the "
            "pwfs_source_size study with include_lgs"
        )
    c = correction_ds
    first = int(c.attrs["first_controlled_mode"]) - 1
    fit = fit_correction(c["mode_frequency"].values[first:], c["correction_lgs"].values[first:])
    factor = fit(mode_frequencies(cfg, basis))
    attrs = {**_corrected_error_attrs(c), "correction_from": str(c.attrs["design"])}
    log.info(
        "local model corrected by the %s study: column factors %.3f … %.3f",
        c.attrs["design"],
        factor.min(),
        factor.max(),
    )
    return factor, attrs


def _with_local_covariances(ds: xr.Dataset, lp: LocalPyramid) -> xr.Dataset:
    """``ds`` with the local model's slope and score covariances per pixel (RON and photon
    noise, 2 × 2 blocks), its slope coefficients and its per-pixel tilt Jacobian, which the
    asterism and LTAO stages combine."""
    cov_ron, cov_ph = lp.slope_covariances()
    score_ron, score_ph = lp.score_covariances()
    blocks = ("pixel", "axis", "axis2")
    return ds.assign(
        slope_cov_ron=variable("slope_cov_ron", blocks, cov_ron),
        slope_cov_photon=variable("slope_cov_photon", blocks, cov_ph),
        score_cov_ron=variable("score_cov_ron", blocks, score_ron),
        score_cov_photon=variable("score_cov_photon", blocks, score_ph),
        slopes_coefficient=variable(
            "slopes_coefficient", ("axis", "face", "pixel"), lp.slopes_coefficients()
        ),
        tilt_jacobian=variable("tilt_jacobian", ("pixel", "face", "axis"), lp.jacobian_blocks()),
    ).assign_coords(
        axis=variable("axis", "axis", np.array(["x", "y"], dtype=object)),
        axis2=variable("axis2", "axis2", np.array(["x", "y"], dtype=object)),
    )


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


def _ngs_sensitivity(cfg: Mapping[str, Any], modes_ds: xr.Dataset, workers: int) -> xr.Dataset:
    """Diffractive modulated pyramid with the NGS; modes propagated in chunks of
    :data:`MODES_PER_CHUNK` (their maps on the pupil grid are never all in memory)."""
    model = diffractive_model(cfg, workers)
    pyr = model.sensor
    n_modes = modes_ds.sizes["mode"]
    basis = modal_basis(modes_ds)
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
        D[:, sel] = model.jacobian(mode_phases(basis, pyr, sel))
    cx = (np.arange(pyr.n_subapertures) - (pyr.n_subapertures - 1) / 2) * pyr.pitch
    X, Y = np.meshgrid(cx, cx)
    v = model.valid_pixels
    fraction = model.detector_fraction * (1 - model.outside_valid_fraction)
    ds = _dataset(cfg, modes_ds, D, model.i0.reshape(4, -1), X[v], Y[v], "ngs", fraction)
    ds.attrs["n_modulation_points"] = pyr.n_points
    ds.attrs["outside_valid_fraction"] = model.outside_valid_fraction
    return ds


def _reweighted(cfg: Mapping[str, Any], modes_ds: xr.Dataset, twin_ds: xr.Dataset) -> xr.Dataset:
    """The NGS dataset of a weighted design from its least-squares twin's: the same D, I0,
    pixels and photon fraction, this design's estimator."""
    if (
        twin_ds.attrs.get("guide_star") != "ngs"
        or twin_ds.attrs.get("estimator") != "least_squares"
    ):
        raise ValueError(
            f"the twin of {cfg['design']!r} must be a least-squares NGS dataset, got "
            f"{twin_ds.attrs.get('guide_star')!r} / {twin_ds.attrs.get('estimator')!r}"
        )
    if twin_ds.sizes["mode"] != modes_ds.sizes["mode"]:
        raise ValueError(
            f"the twin {twin_ds.attrs.get('design')!r} has {twin_ds.sizes['mode']} modes, "
            f"{cfg['design']!r} {modes_ds.sizes['mode']}"
        )
    log.info("NGS interaction matrix of %s, reweighted", twin_ds.attrs.get("design"))
    ds = _dataset(
        cfg,
        modes_ds,
        twin_ds["interaction_matrix"].values,
        twin_ds["reference_intensity"].values,
        twin_ds["pupil_x"].values,
        twin_ds["pupil_y"].values,
        "ngs",
        float(twin_ds.attrs["photon_fraction"]),
    )
    for key in ("n_modulation_points", "outside_valid_fraction"):
        ds.attrs[key] = twin_ds.attrs[key]
    return ds


def _dataset(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    D: np.ndarray,
    I0: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    source: str,
    fraction: float,
) -> xr.Dataset:
    """Sensitivities (least squares on D with 𝟙 and diag(I0), or for ``estimator: weighted``
    the least squares weighted by the pixels' noise at the design flux), I0 and D as a dataset;
    ``fraction``: the share of the pupil's photons in the measurement pixels."""
    n = I0.shape[1]
    extra: dict[str, Any] = {}
    attrs: dict[str, Any] = {"photon_fraction": fraction, "estimator": "least_squares"}
    if cfg.get("estimator", "least_squares") == "weighted":
        mag = cfg["weighted"]["design_magnitude"]
        aperture = aperture_from_config(cfg["telescope_config"])
        n_d = float(photons(cfg["photometry"], [mag], aperture)[0])
        w = 1.0 / pixel_variances(I0, n_d * fraction, cfg["ron_electrons"])
        w = w / w.mean()  # the reconstructor depends on the weights' ratios only
        v_ron, v_ph = weighted_variances(D, w.ravel(), [np.ones(I0.size), np.ravel(I0)])
        s_ron, s_gamma = np.sqrt(n / v_ron), 1.0 / np.sqrt(v_ph)
        extra["noise_weight"] = variable("noise_weight", ("face", "pixel"), w)
        attrs.update(estimator="weighted", design_magnitude=mag, design_photons=n_d)
        log.info("weighted least squares at magnitude %g (%.4g photons on the pupil)", mag, n_d)
    else:
        s_ron, s_gamma = sensitivities_of(D, I0)
    return xr.Dataset(
        {
            "s_ron": variable("s_ron", "mode", s_ron),
            "s_gamma": variable("s_gamma", "mode", s_gamma),
            "reference_intensity": variable("reference_intensity", ("face", "pixel"), I0),
            "interaction_matrix": variable(
                "interaction_matrix", ("measurement", "mode"), D, units="rad-1"
            ),
            **extra,
        },
        coords={
            "mode": ("mode", modes_ds["mode"].values, modes_ds["mode"].attrs),
            "face": variable("face", "face", np.arange(4, dtype=np.int32)),
            "pixel": variable("pixel", "pixel", np.arange(n, dtype=np.int32)),
            "pupil_x": variable("pupil_x", "pixel", x),
            "pupil_y": variable("pupil_y", "pixel", y),
            "measurement": variable("measurement", "measurement", np.arange(4 * n, dtype=np.int32)),
        },
        attrs={
            "design": cfg["design"],
            "guide_star": source,
            "diameter_m": cfg["telescope_config"]["diameter_m"],
            "n_subapertures": cfg["n_subapertures"],
            "n_sap": n,
            "modulation_lambda_over_d": cfg["modulation_lambda_over_d"] if source == "ngs" else 0.0,
            **attrs,
        },
    )
