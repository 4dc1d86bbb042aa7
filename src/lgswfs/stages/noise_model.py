"""Stage of the noise model at the residual (``noise_model: residual``, issue 21): one case of a
closed-loop system, every magnitude of its loops, without running a loop.

:func:`compute` builds the case's sensor as the loops sense with it (the same design, interaction
matrix and reconstructor, :mod:`lgswfs.stages.loops`), fitting residuals of the model's own
screens (seeded by ``closed_loop.noise_model.seed``, not the loops' seed), and solves the fixed
point of :class:`lgswfs.loop.residual_model.ResidualNoiseModel` at each magnitude. The
closed-loop summary puts its noise next to the linear model's
(``model_noise_residual(noise_model, magnitude)``). :func:`prediction` does the same for a
sensor design of the predictions (40 m, where no loop runs) on a coarse magnitude grid, with the
linear noise of the same sensor beside it (:func:`linear_noise`), whose ratio the prediction and
LTAO stages apply.

Modelled: the diffractive NGS pyramid (optical gains from the convolutional model about the
residual, :class:`lgswfs.pyramid.ResidualOpticalGains`; the cross-talk between modes from its
diffractive Jacobian about each screen's noiseless residual,
:class:`lgswfs.loop.residual_model.CrossTalk`, unless ``noise_model.cross_talk`` is false;
photon noise at the residual's intensity), the SH (each slope's tilt response about the
residual; the per-frame WCoG's variance to second order, or the matched filter's, about the
residual's images) and the LGS
pyramid (push-pull of its loop sensor about the residuals: the local model, or the exact 3D-LGS
frames, for ``noise_model.gain_modes`` modes).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from ..estimation.performance import controlled_modes, noise_variances
from ..loop.controller import noise_propagation_factor
from ..loop.residual_model import ResidualNoiseModel
from ..optics.aperture import Aperture
from ..optics.modal_basis import fitting_residuals
from ..optics.photometry import photons
from ..optics.pupil import PupilGrid
from ..pipeline.variables import variable
from .common import aperture_of, modal_basis, noise_sums, read_noise_sums, source_of
from .loops import residual_grid, residual_sensor, seed_stream, von_karman_screens

log = logging.getLogger(__name__)

_CROSS_TALK = (
    "cross-talk: the diffractive Jacobian about each screen's noiseless residual, its columns "
    "scaled by the gains' change"
)

MODELS = {
    "pwfs_ngs": "residual_noise_model_fixed_point; optical gains: convolutional about the "
    f"residual's coherence; {_CROSS_TALK}; photon noise at the residual's intensity",
    "sh_lgs": "residual_noise_model_fixed_point; optical gains: tilt push-pull about the "
    "residuals; estimator variance about the residual's images (per-frame WCoG to second order)",
    "pwfs_lgs": "residual_noise_model_fixed_point; optical gains: push-pull of the loop's sensor "
    "about the residuals (selected modes, interpolated); photon noise at the residual's intensity",
}
"""The residual model of each case (:data:`lgswfs.stages.loops.RESIDUAL_MODEL_CASES`), as its
dataset names it."""


def description(case: str, cfg: Mapping[str, Any]) -> str:
    """:data:`MODELS` of a case, saying so when the NGS pyramid's cross-talk is switched off
    (``noise_model.cross_talk``)."""
    if case == "pwfs_ngs" and not cfg["noise_model"].get("cross_talk", True):
        return MODELS[case].replace(
            _CROSS_TALK, "no cross-talk (noise_model.cross_talk false: diagonal gains)"
        )
    return MODELS[case]


def model_screens(cfg: Mapping[str, Any], grid: PupilGrid) -> np.ndarray:
    """The model's von Kármán screens (``noise_model.screens``, its own seed) on the science
    grid's pupil pixels, rad at the sensing wavelength, (n_screens, n_pixels)."""
    nm = cfg["noise_model"]
    rng = np.random.default_rng(seed_stream(nm["seed"], "noise_model_screen", cfg["system"]))
    return von_karman_screens(cfg, grid, nm["screens"], rng)[:, grid.mask()]


def residual_model(
    case: str,
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    threads: int = 1,
) -> ResidualNoiseModel:
    """The residual noise model of a case's loop: its sensor
    (:func:`lgswfs.stages.loops.residual_sensor`), the mirror's controlled modes on the science
    grid and the fitting residuals of :func:`model_screens`."""
    grid = residual_grid(case, cfg, modes_ds)
    mask = grid.mask()
    # the sensor's modes (a design may control fewer than its telescope has: HARMONI's SH 2900
    # of the 40 m's 4000), as its loop would
    n_modes = sensor_ds["sensitivity"].sizes["mode"]
    F = modal_basis(modes_ds).mirror.influence_matrix(grid.coordinates, mask).tocsr()
    m2c = modes_ds["m2c"].values[:, :n_modes]
    ctrl = controlled_modes(source_of(case), n_modes)
    sensor = residual_sensor(case, cfg, modes_ds, sensor_ds, mask, threads)
    m2c_ctrl = np.ascontiguousarray(m2c[:, ctrl])
    lp = cfg["loop"]
    return ResidualNoiseModel(
        sensor,
        lambda c: F @ (m2c_ctrl @ c),
        mask,
        fitting_residuals(model_screens(cfg, grid), F, m2c),
        ctrl.size,
        lp["gain"],
        lp["delay_frames"],
        draws=cfg["noise_model"]["draws"],
    )


_COLUMNS = ("noise", "sigma2", "variance", "converged", "iterations")


def _solve(
    rm: ResidualNoiseModel,
    cfg: Mapping[str, Any],
    case: str,
    mags: np.ndarray,
    n_photons: np.ndarray,
    progress: bool,
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The fixed point at each magnitude: per-magnitude columns (:data:`_COLUMNS`) and the
    optical gains, (n_magnitudes, n_controlled)."""
    nm = cfg["noise_model"]
    out = {k: np.full(mags.size, np.nan) for k in _COLUMNS}
    gains = np.full((mags.size, rm.n_controlled), np.nan)
    for j, m in enumerate(tqdm(mags, disable=not progress, desc=f"{case} noise model")):
        rng = np.random.default_rng(seed_stream(nm["seed"], "noise_model", cfg["system"], m))
        st = rm.solve(
            float(n_photons[j]),
            cfg["ron_electrons"],
            rng,
            tolerance=nm["tolerance"],
            max_iterations=nm["max_iterations"],
        )
        out["noise"][j], out["sigma2"][j] = st.noise.sum(), st.measurement_noise.sum()
        out["variance"][j], out["iterations"][j] = st.residual_variance, st.iterations
        out["converged"][j] = st.converged
        gains[j] = st.optical_gains
        log.info(
            "%s %s m = %g: noise %.4g rad² (%d iterations%s), mean optical gain %.3f",
            cfg["system"],
            case,
            m,
            st.noise.sum(),
            st.iterations,
            "" if st.converged else ", NOT converged",
            st.optical_gains.mean(),
        )
    return out, gains


def compute(
    case: str,
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    threads: int = 1,
    progress: bool = True,
) -> xr.Dataset:
    """The residual noise model of a case at its loops' magnitudes (module docstring).

    Returns
    -------
    xarray.Dataset
        ``model_noise_residual`` (magnitude), rad², the noise's contribution to the residual
        phase variance with the controller and the optical gains applied; ``residual_optical_gain``
        (magnitude, controlled_mode); ``measurement_noise`` (magnitude), Σ σ²_i per frame
        about the residual, rad²; ``model_residual_variance`` (magnitude), rad², of the
        model's residual phases on the sensor's grid; ``model_converged``, ``iterations``.
    """
    mags = np.asarray(cfg["magnitudes"], dtype=float)
    rm = residual_model(case, cfg, modes_ds, sensor_ds, threads)
    n_ph = photons(cfg["photometry"], mags, aperture_of(modes_ds))
    out, gains = _solve(rm, cfg, case, mags, n_ph, progress)
    attrs = {
        "system": cfg["system"],
        "case": case,
        "residual_model": description(case, cfg),
        "fitting_variance": rm.fitting_variance(),
    }
    m_dim = ("magnitude",)
    return xr.Dataset(
        {
            "model_noise_residual": variable("model_noise_residual", m_dim, out["noise"]),
            "measurement_noise": variable("measurement_noise", m_dim, out["sigma2"]),
            "model_residual_variance": variable("model_residual_variance", m_dim, out["variance"]),
            "model_converged": variable(
                "model_converged", m_dim, np.nan_to_num(out["converged"]).astype(np.int8)
            ),
            "iterations": variable(
                "iterations", m_dim, np.nan_to_num(out["iterations"]).astype(np.int32)
            ),
            "residual_optical_gain": variable(
                "residual_optical_gain", ("magnitude", "controlled_mode"), gains
            ),
        },
        coords={
            "magnitude": variable("magnitude", "magnitude", mags),
            "controlled_mode": variable(
                "controlled_mode", "controlled_mode", np.arange(rm.n_controlled, dtype=np.int32)
            ),
        },
        attrs=attrs,
    )


def linear_noise(
    case: str,
    cfg: Mapping[str, Any],
    sensor_ds: Mapping[str, xr.Dataset],
    mags: np.ndarray,
    aperture: Aperture,
) -> np.ndarray:
    """The linear model's noise δ(σ²_RON + σ²_γ) of a case at magnitudes ``mags``, rad², as
    :func:`lgswfs.stages.predictions.curves` computes it, but with the interaction matrix of the
    sensor the residual model runs (the loop's, :func:`lgswfs.stages.common.noise_sums` with
    ``loop``: a corrected local pyramid model's loop senses with the local model itself), so
    that the ratio of the two models is the residual's effect alone. A noise-sums dataset in
    ``sensor_ds["sums"]`` (the ``noise_sums`` rule's, for a sensor whose loop senses with the
    stored matrix) is read instead of computing the sums again."""
    lp = cfg["loop"]
    delta = noise_propagation_factor(lp["gain"], lp["delay_frames"], lp["noise_propagation"])
    n_ph = photons(cfg["photometry"], mags, aperture)
    if "sums" in sensor_ds:
        if "correction_factor" in sensor_ds["sensitivity"]:
            raise ValueError(
                "the noise sums of a corrected local pyramid model are not its loop's: "
                "they cannot stand for the loop's sums"
            )
        sums = read_noise_sums(sensor_ds["sums"])
    else:
        sums = noise_sums(case, sensor_ds, loop=True)
    ron, ph = noise_variances(sums, n_ph, cfg["ron_electrons"])
    return delta * (ron + ph)


def prediction(
    case: str,
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    threads: int = 1,
    progress: bool = True,
) -> xr.Dataset:
    """The residual noise model of one sensor design in one case on its coarse magnitude grid
    (:func:`lgswfs.pipeline.config.sensor_noise_model_slice`).

    The case is solved (:func:`compute`, on the design's own telescope and sensor, as its loops
    would read them: ``sensor_ds``) at the grid's magnitudes where its linear noise
    (:func:`linear_noise`) lies in ``noise_model.noise_range_rad2``: below, the residual is the
    noiseless one and the ratio of the two models settles; above, the loop is near losing lock
    and the curves are far below every limiting threshold.

    Returns
    -------
    xarray.Dataset
        ``model_noise_residual`` and ``model_noise_linear`` (case, magnitude), rad² (the first
        NaN where not solved), the case dimension of length 1; ``model_converged``: 1
        converged, 0 not (the loop taken as lost), −1 not solved; ``mean_optical_gain``,
        ``model_residual_variance``.
    """
    mags = np.asarray(cfg["magnitudes"], dtype=float)
    diameter = float(modes_ds.attrs["diameter_m"])
    aperture = aperture_of(modes_ds)
    low, high = cfg["noise_model"]["noise_range_rad2"]
    out = {k: np.full(mags.size, np.nan) for k in ("res", "gain", "var")}
    converged = np.full(mags.size, -1, dtype=np.int8)
    linear = linear_noise(case, cfg, sensor_ds, mags, aperture)
    solve = (linear >= low) & (linear <= high)
    log.info("%s %s: solved at m = %s", cfg["system"], case, mags[solve].tolist())
    if solve.any():
        one = compute(
            case,
            {**cfg, "magnitudes": mags[solve].tolist()},
            modes_ds,
            sensor_ds,
            threads,
            progress,
        )
        out["res"][solve] = one["model_noise_residual"].values
        out["gain"][solve] = one["residual_optical_gain"].mean("controlled_mode").values
        out["var"][solve] = one["model_residual_variance"].values
        converged[solve] = one["model_converged"].values
    dims = ("case", "magnitude")
    return xr.Dataset(
        {
            "model_noise_residual": variable("model_noise_residual", dims, out["res"][None]),
            "model_noise_linear": variable("model_noise_linear", dims, linear[None]),
            "model_converged": variable("model_converged", dims, converged[None]),
            "mean_optical_gain": variable("mean_optical_gain", dims, out["gain"][None]),
            "model_residual_variance": variable("model_residual_variance", dims, out["var"][None]),
        },
        coords={
            "case": variable("case", "case", np.array([case], dtype=object)),
            "magnitude": variable("magnitude", "magnitude", mags),
        },
        attrs={
            "system": cfg["system"],
            "case": case,
            "diameter_m": diameter,
            "residual_model": description(case, cfg),
        },
    )
