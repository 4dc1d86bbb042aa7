"""Stage of the noise model at the residual (``noise_model: residual``, issue 21): one case of a
closed-loop system, every magnitude of its loops, without running a loop.

:func:`compute` builds the case's sensor as the loops sense with it (the same design, interaction
matrix and reconstructor, :mod:`lgswfs.stages.loops`), fitting residuals of the model's own
screens (seeded by ``closed_loop.noise_model.seed``, not the loops' seed), and solves the fixed
point of :class:`lgswfs.loop.residual_model.ResidualNoiseModel` at each magnitude. The
closed-loop summary puts its noise next to the linear model's
(``model_noise_residual(noise_model, magnitude)``).

Modelled: the diffractive NGS pyramid (optical gains from the convolutional model about the
residual, :class:`lgswfs.pyramid.ResidualOpticalGains`; photon noise at the residual's
intensity). The SH and the LGS pyramid are not modelled yet: their dataset says so
(``residual_model = "not_modelled"``) and holds NaN.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from ..atmosphere.phase_screens import phase_screens
from ..atmosphere.turbulence import r0_at_wavelength
from ..estimation.performance import controlled_modes
from ..loop.end_to_end import block_mean
from ..loop.residual_model import PyramidNoise, ResidualNoiseModel, fitting_residuals
from ..optics.photometry import photons
from ..pipeline.variables import variable
from ..pyramid.convolutional import ResidualOpticalGains
from ..pyramid.design import diffractive_model
from ..pyramid.diffractive import mode_phases
from .common import loop_matrix, modal_basis, pyramid_reconstructor, source_of
from .loops import science_grid, seed_stream

log = logging.getLogger(__name__)

MODEL = "residual_noise_model_fixed_point_convolutional_optical_gains"
MODELLED_CASES = frozenset({"pwfs_ngs"})


def model_screens(cfg: Mapping[str, Any], modes_ds: xr.Dataset, pupil_samples: int) -> np.ndarray:
    """The model's von Kármán screens (``noise_model.screens``, its own seed) on the science
    grid, block-averaged to a sensor's ``pupil_samples`` per subaperture as the loops sense
    them; rad at the sensing wavelength, (n_screens, n, n), zero outside the pupil."""
    nm = cfg["noise_model"]
    grid = science_grid(modes_ds, cfg["science_samples"])
    mask = grid.mask()
    atm = cfg["atmosphere"]
    wl = cfg["shack_hartmann"]["wavelength_sensing_m"]
    r0 = r0_at_wavelength(atm["r0_m"], atm["r0_wavelength_m"], wl)
    rng = np.random.default_rng(seed_stream(nm["seed"], "noise_model_screen", cfg["system"]))
    phi = phase_screens(grid.n_pixels, grid.pixel_size, r0, atm["L0_m"], nm["screens"], rng)
    factor = cfg["science_samples"] // pupil_samples
    return np.array([block_mean(p * mask, factor, mask) for p in phi])


def pyramid_ngs_model(
    cfg: Mapping[str, Any], modes_ds: xr.Dataset, sensitivity: xr.Dataset, threads: int = 1
) -> ResidualNoiseModel:
    """The residual noise model of the NGS pyramid loop of a system: its diffractive model, the
    loop's D and reconstructor, the controlled modes' maps on its pupil grid and the fitting
    residuals of :func:`model_screens`."""
    model = diffractive_model(cfg["pyramid"], threads)
    pyr = model.sensor
    D = loop_matrix(sensitivity)
    ctrl = controlled_modes("ngs", D.shape[1])
    R = pyramid_reconstructor(sensitivity, D, "ngs")
    maps = mode_phases(modal_basis(modes_ds), pyr, np.arange(D.shape[1]))
    pupil = pyr.pupil_mask()
    fitting = fitting_residuals(model_screens(cfg, modes_ds, pyr.pupil_samples), maps, pupil)
    sensor = PyramidNoise(
        signal=lambda phase: model.signal(phase).astype(np.float64),
        optical_gains=ResidualOpticalGains(model, maps[ctrl], R, workers=threads),
        pupil=pupil,
        n_fft=pyr.n_fft,
        reconstructor=R,
        reference_intensity=sensitivity["reference_intensity"].values.ravel().astype(float),
        photon_fraction=float(sensitivity.attrs["photon_fraction"]),
    )
    lp = cfg["loop"]
    return ResidualNoiseModel(
        sensor,
        maps[ctrl],
        pupil,
        fitting,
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
    gains = np.full((mags.size, rm.mode_maps.shape[0]), np.nan)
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
    n_ctrl = controlled_modes(source_of(case), modes_ds.sizes["mode"]).size
    attrs: dict[str, Any] = {"system": cfg["system"], "case": case}
    if case in MODELLED_CASES:
        rm = pyramid_ngs_model(cfg, modes_ds, sensor_ds["sensitivity"], threads)
        attrs |= {"residual_model": MODEL, "fitting_variance": rm.fitting_variance()}
        n_ph = photons(cfg["photometry"], mags, float(modes_ds.attrs["diameter_m"]))
        out, gains = _solve(rm, cfg, case, mags, n_ph, progress)
    else:
        attrs["residual_model"] = "not_modelled"
        log.warning("%s %s: no residual noise model for this sensor yet", cfg["system"], case)
        out = {k: np.full(mags.size, np.nan) for k in _COLUMNS}
        gains = np.full((mags.size, n_ctrl), np.nan)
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
                "controlled_mode", "controlled_mode", np.arange(n_ctrl, dtype=np.int32)
            ),
        },
        attrs=attrs,
    )
