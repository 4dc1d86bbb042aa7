"""Stage ``modes``: pupil, DM geometry and the tip/tilt/focus + KL modal basis of one telescope.

The dataset stores what is needed to evaluate any mode on any pupil grid — actuator positions,
the influence-function model and the modal-to-command matrix — instead of a dense cube of mode
maps (4000 modes × 320² pixels would be 3 GB at 40 m). :func:`lgswfs.stages.common.modal_basis`
reads the basis back (its mirror, pupil grid and mode maps).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..atmosphere.turbulence import r0_at_wavelength
from ..optics.aperture import config_keys as aperture_keys
from ..optics.modal_basis import ModalBasis
from ..optics.modal_basis import from_config as basis_from_config
from ..pipeline.variables import variable

log = logging.getLogger(__name__)

MODEL = "kl_double_diagonalisation_fourier_covariance"


def compute(
    cfg: Mapping[str, Any], workers: int | None = None, progress: bool = True
) -> xr.Dataset:
    """Compute the modes dataset of one telescope.

    Parameters
    ----------
    cfg : mapping
        The telescope's config slice (:func:`lgswfs.pipeline.config.telescope_slice`): diameter_m,
        central_obstruction, n_subapertures, mechanical_coupling, valid_actuator_margin, n_modes,
        pixels_per_subaperture, atmosphere {r0_m, r0_wavelength_m, L0_m}, wavelength_sensing_m.
    workers : int, optional
        Threads for FFTs.
    progress : bool
        Show progress bars.

    Returns
    -------
    xarray.Dataset
        Dimensions ``y``, ``x`` (pupil grid), ``actuator``, ``mode``.
    """
    atm = cfg["atmosphere"]
    wl = cfg["wavelength_sensing_m"]
    r0 = r0_at_wavelength(atm["r0_m"], atm["r0_wavelength_m"], wl)
    log.info(
        "telescope %s: D = %.1f m, %d×%d subapertures, %d modes, r0(%.0f nm) = %.3f m",
        cfg.get("telescope", "?"),
        cfg["diameter_m"],
        cfg["n_subapertures"],
        cfg["n_subapertures"],
        cfg["n_modes"],
        wl * 1e9,
        r0,
    )
    basis = basis_from_config(cfg, workers=workers, progress=progress)
    log.info("%d valid actuators", basis.mirror.n_valid)

    attrs = {"r0_sensing_m": r0, "L0_m": atm["L0_m"], "wavelength_sensing_m": wl}
    attrs.update(aperture_keys(cfg, as_attributes=True))  # as stages.common.modal_basis reads it
    return basis_dataset(basis, attrs)


def basis_dataset(basis: ModalBasis, attrs: Mapping[str, Any] | None = None) -> xr.Dataset:
    """The basis as a ``modes`` dataset (what :func:`lgswfs.stages.common.modal_basis` reads
    back): the pupil, the valid actuators, M2C, each mode's turbulence variance and kind;
    ``attrs`` are added to the mirror's and the pupil's (e.g. the atmosphere the KL modes
    diagonalise)."""
    dm, grid = basis.mirror, basis.pupil_grid()
    xa, ya = dm.actuator_positions()
    ia, ja = dm.lattice_indices()
    c = grid.coordinates
    return xr.Dataset(
        {
            "pupil": variable("pupil", ("y", "x"), grid.mask().astype(np.int8)),
            "actuator_x": variable("actuator_x", "actuator", xa),
            "actuator_y": variable("actuator_y", "actuator", ya),
            "actuator_i": variable("actuator_i", "actuator", ia.astype(np.int32)),
            "actuator_j": variable("actuator_j", "actuator", ja.astype(np.int32)),
            "m2c": variable("m2c", ("actuator", "mode"), basis.m2c),
            "turbulence_variance": variable("turbulence_variance", "mode", basis.variance),
            "mode_kind": variable("mode_kind", "mode", np.array(basis.kind, dtype=object)),
        },
        coords={
            "x": variable("x", "x", c),
            "y": variable("y", "y", c),
            "actuator": variable("actuator", "actuator", np.arange(dm.n_valid, dtype=np.int32)),
            "mode": variable("mode", "mode", np.arange(1, basis.n_modes + 1, dtype=np.int32)),
        },
        attrs={
            "diameter_m": dm.diameter,
            "central_obstruction": grid.central_obstruction,
            "n_subapertures": dm.n_subapertures,
            "pitch_m": dm.pitch,
            "mechanical_coupling": dm.mechanical_coupling,
            "valid_actuator_margin": dm.valid_margin,
            "influence_threshold": dm.threshold,
            "influence_function": "exp(ln(mechanical_coupling) (r / pitch)^2), 1 at the actuator",
            "pixels_per_subaperture": basis.pixels_per_subaperture,
            **dict(attrs or {}),
        },
    )
