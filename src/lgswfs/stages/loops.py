"""The loops of a configured closed-loop system, shared by the closed-loop stage
(:mod:`lgswfs.stages.closed_loop`) and the loop-noise study (:mod:`lgswfs.stages.loop_noise`):
its screens, its sensor with the matrix it was calibrated with, the reconstructor, controller and
start-up of each case (:func:`build_loop`), and the stopping rule (:func:`convergence`).

Every case senses the same screen (index 0 of the system), so the sensors are compared on the
same turbulence; screens 1 … n are the fit + alias screens. Noise draws are seeded by (seed,
system, case, magnitude).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..atmosphere.phase_screens import phase_screens
from ..atmosphere.turbulence import r0_at_wavelength
from ..estimation.performance import controlled_modes
from ..estimation.sensitivity import block_diagonal, least_squares_reconstructor
from ..lgs.guide_star import LGS_NOISELESS_MODES
from ..loop.controller import Integrator
from ..loop.end_to_end import (
    ClosedLoop,
    Convergence,
    DiffractivePyramidSensor,
    ExactLGSPyramidSensor,
    LocalPyramidSensor,
    LoopSensor,
    ShackHartmannSensor,
)
from ..loop.optical_gains import SelectedModeGains, geometric_modes, interpolated_gains
from ..loop.residual_model import CoherenceGains, PyramidNoise, ShackHartmannNoise
from ..optics.pupil import PupilGrid
from ..pyramid.convolutional import ResidualOpticalGains
from ..pyramid.design import diffractive_model, exact_lgs_sensor, local_model
from ..pyramid.diffractive import mode_phases
from ..shack_hartmann.design import model_of
from ..shack_hartmann.design import sensor as sh_sensor
from .common import (
    centroider_from,
    centroider_from_calibration,
    loop_matrix,
    modal_basis,
    pyramid_reconstructor,
    same_reference_images,
    source_of,
)


def seed_stream(*parts: Any) -> list[int]:
    """Stable integers for a numpy SeedSequence from labels."""
    h = hashlib.sha256("/".join(map(str, parts)).encode()).digest()
    return [int.from_bytes(h[i : i + 4], "little") for i in range(0, 16, 4)]


def science_grid(modes_ds: xr.Dataset, samples: int) -> PupilGrid:
    """The science grid of a telescope: ``samples`` phase samples per subaperture."""
    return modal_basis(modes_ds).pupil_grid(samples)


def residual_grid(case: str, cfg: Mapping[str, Any], modes_ds: xr.Dataset) -> PupilGrid:
    """The grid the residual noise model's phases live on: the science grid
    (:func:`science_grid`), which the sensor's grid divides (its block means are what the
    sensor sees), unless the case's Shack-Hartmann has a grid that does not divide it (a design
    of another subaperture count than the telescope's, e.g. HARMONI's 68 × 68 on the 40 m
    telescope's 80 × 80): then the SH's own pupil grid."""
    grid = science_grid(modes_ds, cfg["science_samples"])
    if case == "sh_lgs":
        own = sh_sensor(cfg["shack_hartmann"]).pupil_grid
        if grid.n_pixels % own.n_pixels:
            return own
    return grid


def von_karman_screens(
    cfg: Mapping[str, Any], grid: PupilGrid, n: int, rng: np.random.Generator
) -> np.ndarray:
    """``n`` von Kármán screens of the config's atmosphere on a grid, rad at the sensing
    wavelength (r0 scaled from its reference wavelength as λ^(6/5)), (n, N, N)."""
    atm = cfg["atmosphere"]
    wl = cfg.get("shack_hartmann", cfg.get("pyramid"))["wavelength_sensing_m"]
    r0 = r0_at_wavelength(atm["r0_m"], atm["r0_wavelength_m"], wl)
    return phase_screens(grid.n_pixels, grid.pixel_size, r0, atm["L0_m"], n, rng)


def screen(cfg: Mapping[str, Any], grid: PupilGrid, index: int = 0) -> np.ndarray:
    """Static von Kármán screen ``index`` of the system (0: the E2E screen), rad at the sensing
    wavelength, (n, n), zero outside the pupil."""
    rng = np.random.default_rng(seed_stream(cfg["seed"], "screen", cfg["system"], index))
    return von_karman_screens(cfg, grid, 1, rng)[0] * grid.mask()


def sensor_and_matrix(
    case: str, cfg: Mapping[str, Any], sensor_ds: Mapping[str, xr.Dataset], threads: int = 1
):
    """The loop sensor of a case and the interaction matrix it was calibrated with.

    The SH estimates with the true WCoG of each frame (:class:`ShackHartmannSensor`): the
    weighting masks and reference images of the ``spots`` dataset, the reference centroids and
    optical gains of the ``calibration`` (which was built from those spots: checked); or, for a
    design with ``centroiding: matched_filter``, with the calibration's matched filter applied
    to each frame.

    Parameters
    ----------
    case : str
        One of :data:`CASES`.
    cfg : mapping
        The system's config slice (:func:`lgswfs.pipeline.config.closed_loop_slice`).
    sensor_ds : mapping
        ``spots`` and ``calibration`` (SH) or ``sensitivity`` (pyramid) datasets of the case.

    Returns
    -------
    sensor, D : LoopSensor, numpy.ndarray
        The sensor and D, (n_measurements, n_modes), measurement units per rad RMS.

    Raises
    ------
    ValueError
        If a stored dataset was made for another sensor than the config's.
    """
    if case == "sh_lgs":
        calib, spots = sensor_ds["calibration"], sensor_ds["spots"]
        model = model_of(cfg["shack_hartmann"], "lgs")
        cent = centroider_from_calibration(calib)
        reference = spots["reference_image"].values.astype(np.float64)
        if calib.attrs.get("centroiding") == "matched_filter":
            weights = None
        else:
            weights = spots["weight"].values.astype(np.float64)
            own = centroider_from(spots).reference_centroid
            if not np.allclose(own, cent.reference_centroid, rtol=0, atol=1e-9):
                raise ValueError(
                    "the SH calibration was not made from these spots (reference centroids differ)"
                )
        if not same_reference_images(model.images().astype(np.float64), reference):
            raise ValueError("the SH spots dataset was made for another sensor (I0 differs)")
        sensor = ShackHartmannSensor(model, cent, weights, reference)
        return sensor, calib["interaction_matrix"].values
    ds = sensor_ds["sensitivity"]
    if case == "pwfs_lgs" and ds.attrs.get("lgs_model") == "diffractive":
        exact = exact_lgs_sensor(
            cfg["pyramid"], int(ds.attrs["exact_pupil_samples"]), workers=threads
        )
        sensor = ExactLGSPyramidSensor(exact, cfg["science_samples"])
        i0 = exact.i0.reshape(4, -1)
    elif case == "pwfs_lgs":
        sensor = LocalPyramidSensor(local_model(cfg["pyramid"]))
        i0 = sensor.model.reference()
    else:
        sensor = DiffractivePyramidSensor(diffractive_model(cfg["pyramid"]))
        i0 = sensor.model.i0.reshape(4, -1)
    stored = ds["reference_intensity"].values
    if stored.shape != i0.shape or not np.allclose(stored, i0, rtol=1e-4, atol=1e-7):
        raise ValueError(
            f"the {case} sensitivity dataset was made for another sensor (I0 differs): rerun it"
        )
    return sensor, loop_matrix(ds)


def sensor_attrs(sensor: LoopSensor, sensor_ds: Mapping[str, xr.Dataset]) -> dict[str, str]:
    """The dataset attributes naming a loop sensor's frame model and estimator (a pyramid's
    least squares weighted by its pixels' noise when its sensitivity has ``noise_weight``)."""
    estimator = sensor.estimator
    if "noise_weight" in sensor_ds.get("sensitivity", {}):
        estimator = estimator.replace("least_squares", "weighted_least_squares")
    return {"sensor_model": sensor.sensor_model, "estimator": estimator}


def build_loop(
    case: str,
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    screen_index: int = 0,
    threads: int = 1,
) -> tuple[ClosedLoop, np.ndarray]:
    """Assemble the loop of a case on screen ``screen_index``; also returns D. ``threads``:
    for the exact 3D-LGS pyramid sensor."""
    grid = science_grid(modes_ds, cfg["science_samples"])
    mask = grid.mask()
    sensor, D = sensor_and_matrix(case, cfg, sensor_ds, threads=threads)
    n_modes = D.shape[1]
    ctrl = controlled_modes(source_of(case), n_modes)
    if case == "sh_lgs":
        R = least_squares_reconstructor(D[:, ctrl])
    else:
        R = pyramid_reconstructor(sensor_ds["sensitivity"], D, source_of(case))
    F = modal_basis(modes_ds).mirror.influence_matrix(grid.coordinates, mask).tocsr()
    m2c = modes_ds["m2c"].values[:, :n_modes]

    def mirror_phase(u: np.ndarray) -> np.ndarray:
        return F @ (m2c @ u)

    # start-up sensor: the KL modes are orthonormal (1 rad RMS) on the pupil, so their
    # coefficients are ≈ ⟨e B_i⟩ = (M2Cᵀ Fᵀ e)_i / n_pixels (exact enough to hand over to the WFS)
    n_px = int(mask.sum())
    m2c_ctrl_t = np.ascontiguousarray(m2c[:, ctrl].T)
    Ft = F.T.tocsr()

    def ideal_modal_sensor(e_pupil: np.ndarray) -> np.ndarray:
        return m2c_ctrl_t @ (Ft @ e_pupil) / n_px

    noiseless = None
    maps = None
    if source_of(case) == "lgs":
        noiseless = np.arange(LGS_NOISELESS_MODES)
        maps = np.asarray(F @ m2c[:, noiseless])
    lp = cfg["loop"]
    controller = Integrator(lp["gain"], lp["delay_frames"])
    loop = ClosedLoop(
        screen=screen(cfg, grid, screen_index),
        pupil=mask,
        mode_operator=mirror_phase,
        sensor=sensor,
        science_samples=cfg["science_samples"],
        reconstructor=R,
        controlled=ctrl,
        controller=controller,
        n_modes=n_modes,
        noiseless_modes=noiseless,
        noiseless_maps=maps,
        bootstrap=ideal_modal_sensor,
        bootstrap_frames=controller.settling_frames(1e-3),
    )
    return loop, D


def _pyramid_noise(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensitivity: xr.Dataset,
    science_pupil: np.ndarray,
    threads: int,
    cross_talk: bool = True,
) -> PyramidNoise:
    """The NGS pyramid as the loops sense with it: its diffractive model, the loop's D and
    reconstructor, the convolutional gains of the controlled modes on its grid (of
    ``noise_model.ngs_gain_modes`` geometrically spaced ones, interpolated, when set), and
    (with ``cross_talk``) its full response about a residual, R J(residual) Z (the diffractive
    Jacobian about it: the cross-talk, :class:`lgswfs.loop.residual_model.CrossTalk`)."""
    model = diffractive_model(cfg["pyramid"], threads)
    pyr = model.sensor
    D = loop_matrix(sensitivity)
    ctrl = controlled_modes("ngs", D.shape[1])
    R = pyramid_reconstructor(sensitivity, D, "ngs")
    basis = modal_basis(modes_ds)
    n_selected = cfg.get("noise_model", {}).get("ngs_gain_modes")
    every_mode = n_selected is None or n_selected >= ctrl.size
    # every controlled mode's map only where they are used: the cross-talk, all modes' gains
    maps = mode_phases(basis, pyr, ctrl) if cross_talk or every_mode else None
    if every_mode:
        model_gains = ResidualOpticalGains(model, maps, R, workers=threads)
    else:  # the convolutional gains of selected modes, interpolated
        sel = geometric_modes(ctrl.size, n_selected)
        selected = mode_phases(basis, pyr, ctrl[sel]) if maps is None else maps[sel]
        model_gains = SelectedModeGains(
            ResidualOpticalGains(model, selected, R[sel], workers=threads), sel, ctrl.size
        )
    gains = CoherenceGains(model_gains, pyr.pupil_mask(), pyr.n_fft)

    def response_of(residual: np.ndarray) -> np.ndarray:
        return R @ model.jacobian(maps, about=residual)

    return _intensity_noise(
        lambda phase: model.signal(phase).astype(np.float64),
        gains,
        pyr.pupil_mask(),
        R,
        sensitivity,
        science_pupil,
        response_of if cross_talk else None,
    )


def _intensity_noise(
    signal_of, gains, pupil, R, sensitivity, science_pupil, response_of=None
) -> PyramidNoise:
    """A pyramid's :class:`PyramidNoise` with the I0 and photon fraction of its sensitivity."""
    return PyramidNoise(
        signal_of=signal_of,
        optical_gains=gains,
        pupil=pupil,
        reconstructor=R,
        reference_intensity=sensitivity["reference_intensity"].values.ravel().astype(float),
        photon_fraction=float(sensitivity.attrs["photon_fraction"]),
        science_pupil=science_pupil,
        response_of=response_of,
    )


def _pyramid_lgs_noise(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensitivity: xr.Dataset,
    science_pupil: np.ndarray,
    threads: int,
) -> PyramidNoise:
    """The LGS pyramid as the loops sense with it (the local model, or the exact 3D-LGS frames:
    :func:`sensor_and_matrix`): its gains by push-pull of the sensor itself about the
    residuals (``noise_model.gain_residuals`` of them), for ``noise_model.gain_modes``
    geometrically spaced controlled modes interpolated onto the others
    (:func:`lgswfs.loop.optical_gains.interpolated_gains`)."""
    sensor, D = sensor_and_matrix("pwfs_lgs", cfg, {"sensitivity": sensitivity}, threads)
    ctrl = controlled_modes("lgs", D.shape[1])
    R = pyramid_reconstructor(sensitivity, D, "lgs")
    nm = cfg["noise_model"]
    selected = geometric_modes(ctrl.size, nm["gain_modes"])
    basis = modal_basis(modes_ds)
    maps = basis.maps(ctrl[selected], sensor.samples)

    def signal_of(phase: np.ndarray) -> np.ndarray:
        return sensor.measure(phase, None, 0.0, None)

    def gains(sensed: np.ndarray) -> np.ndarray:
        # noise_model.gain_residuals of the residuals, spread over the screens
        pick = np.unique(np.linspace(0, len(sensed) - 1, nm["gain_residuals"]).astype(int))
        return interpolated_gains(
            lambda ph: R @ signal_of(ph),
            sensed[pick],
            maps,
            selected,
            ctrl.size,
            nm["gain_amplitude"],
        )

    pupil = basis.pupil_grid(sensor.samples).mask()
    return _intensity_noise(signal_of, gains, pupil, R, sensitivity, science_pupil)


def _shack_hartmann_noise(
    cfg: Mapping[str, Any], sensor_ds: Mapping[str, xr.Dataset], science_pupil: np.ndarray
) -> ShackHartmannNoise:
    """The SH as the loops sense with it (:func:`lgswfs.stages.loops.sensor_and_matrix`), with
    the model's slope covariances of its sensitivity dataset."""
    sensor, D = sensor_and_matrix("sh_lgs", cfg, sensor_ds)
    ctrl = controlled_modes("lgs", D.shape[1])
    s = sensor_ds["sensitivity"]
    cov = tuple(block_diagonal(s[k].values) for k in ("centroid_cov_ron", "centroid_cov_photon"))
    Dc = D[:, ctrl]
    return ShackHartmannNoise(sensor, least_squares_reconstructor(Dc), Dc, cov, science_pupil)


RESIDUAL_MODEL_CASES = frozenset({"pwfs_ngs", "sh_lgs", "pwfs_lgs"})
"""Cases whose sensor the residual noise model has (:func:`residual_sensor`)."""


def residual_sensor(
    case: str,
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    sensor_ds: Mapping[str, xr.Dataset],
    science_pupil: np.ndarray,
    threads: int = 1,
) -> PyramidNoise | ShackHartmannNoise:
    """A case's loop sensor as the residual noise model sees it: its optical gains and
    measurement noise about residual phases (the NGS pyramid's cross-talk unless
    ``noise_model.cross_talk`` is false)."""
    if case == "pwfs_ngs":
        cross_talk = cfg.get("noise_model", {}).get("cross_talk", True)
        return _pyramid_noise(
            cfg, modes_ds, sensor_ds["sensitivity"], science_pupil, threads, cross_talk
        )
    if case == "sh_lgs":
        return _shack_hartmann_noise(cfg, sensor_ds, science_pupil)
    if case == "pwfs_lgs":
        return _pyramid_lgs_noise(cfg, modes_ds, sensor_ds["sensitivity"], science_pupil, threads)
    raise ValueError(f"no residual noise model for {case!r} (only {sorted(RESIDUAL_MODEL_CASES)})")


def fixed_frames(cfg: Mapping[str, Any], frames: int, settle: int | None = None) -> Convergence:
    """The transient (``settle`` frames; default that of :func:`convergence`), then exactly
    ``frames`` frames: the stopping rule is never consulted (more blocks than the frames fill),
    only divergence stops a loop. The noiseless and noisy loops of a screen then average the
    same frames, and no loop stops at a quiet moment of its noise (a stopping rule's bias
    towards low residuals)."""
    cv = convergence(cfg)
    settle = cv.settle if settle is None else int(settle)
    return Convergence(
        settle=settle,
        block=cv.block,
        min_blocks=frames // cv.block + 1,
        max_frames=settle + frames,
        relative_tolerance=0.0,
        strehl_tolerance=0.0,
    )


def loop_frames(cfg: Mapping[str, Any]) -> Convergence:
    """The frames of a closed loop of fig_CL: :func:`fixed_frames` with the slice's ``frames``,
    or the stopping rule (:func:`convergence`) where it has none."""
    frames = cfg.get("frames")
    return convergence(cfg) if frames is None else fixed_frames(cfg, frames)


def convergence(cfg: Mapping[str, Any]) -> Convergence:
    """Stopping rule of the config; the transient is the settling time of the loop with its gain
    × ``settle_optical_gain``."""
    c = cfg["convergence"]
    lp = cfg["loop"]
    settle = Integrator(lp["gain"], lp["delay_frames"]).settling_frames(
        1e-3, optical_gain=c["settle_optical_gain"]
    )
    return Convergence(
        settle=settle,
        block=c["block"],
        min_blocks=c["min_blocks"],
        max_frames=max(c["max_frames"], settle + c["min_blocks"] * c["block"]),
        relative_tolerance=c["relative_tolerance"],
        strehl_tolerance=c["strehl_tolerance"],
    )
