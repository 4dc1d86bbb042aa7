"""Stage ``modes``: pupil, DM geometry and the tip/tilt/focus + KL modal basis of one telescope.

The dataset stores what is needed to evaluate any mode on any pupil grid — actuator positions,
the influence-function model and the modal-to-command matrix — instead of a dense cube of mode
maps (4000 modes × 320² pixels would be 3 GB at 40 m). :func:`mirror`, :func:`pupil_grid` and
:func:`mode_maps` rebuild the objects from a dataset.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..deformable_mirror import DeformableMirror
from ..kl_basis import ModalBasis
from ..kl_basis import from_config as basis_from_config
from ..pupil import PupilGrid
from ..turbulence import r0_at_wavelength

log = logging.getLogger(__name__)

MODEL = "kl_double_diagonalisation_fourier_covariance"


def compute(
    cfg: Mapping[str, Any], workers: int | None = None, progress: bool = True
) -> xr.Dataset:
    """Compute the modes dataset of one telescope.

    Parameters
    ----------
    cfg : mapping
        The telescope's config slice (:func:`lgswfs.config.telescope_slice`): diameter_m,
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
    dm, grid = basis.mirror, basis.pupil_grid()
    log.info("%d valid actuators", dm.n_valid)

    xa, ya = dm.actuator_positions()
    ia, ja = dm.lattice_indices()
    c = grid.coordinates
    n_modes = basis.m2c.shape[1]
    ds = xr.Dataset(
        {
            "pupil": (
                ("y", "x"),
                grid.mask().astype(np.int8),
                {"units": "1", "long_name": "pupil transmission (1 inside, 0 outside)"},
            ),
            "actuator_x": (
                "actuator",
                xa,
                {"units": "m", "long_name": "actuator position along x"},
            ),
            "actuator_y": (
                "actuator",
                ya,
                {"units": "m", "long_name": "actuator position along y"},
            ),
            "actuator_i": (
                "actuator",
                ia.astype(np.int32),
                {"units": "1", "long_name": "actuator lattice column index (along x)"},
            ),
            "actuator_j": (
                "actuator",
                ja.astype(np.int32),
                {"units": "1", "long_name": "actuator lattice row index (along y)"},
            ),
            "m2c": (
                ("actuator", "mode"),
                basis.m2c,
                {
                    "units": "rad",
                    "long_name": "modal-to-command matrix: actuator commands (peak phase of each "
                    "influence function) giving each mode at 1 rad RMS on the pupil",
                },
            ),
            "turbulence_variance": (
                "mode",
                basis.variance,
                {
                    "units": "rad2",
                    "long_name": "von Karman variance of each mode coefficient at the sensing "
                    "wavelength",
                },
            ),
            "mode_kind": (
                "mode",
                np.array(basis.kind, dtype=object),
                {"units": "1", "long_name": "tip, tilt, focus or KL"},
            ),
        },
        coords={
            "x": ("x", c, {"units": "m", "long_name": "pupil x (pixel centres)"}),
            "y": ("y", c, {"units": "m", "long_name": "pupil y (pixel centres)"}),
            "actuator": (
                "actuator",
                np.arange(dm.n_valid, dtype=np.int32),
                {"units": "1", "long_name": "valid actuator index"},
            ),
            "mode": (
                "mode",
                np.arange(1, n_modes + 1, dtype=np.int32),
                {"units": "1", "long_name": "mode number (1 tip, 2 tilt, 3 focus, then KL)"},
            ),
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
            "pixels_per_subaperture": cfg["pixels_per_subaperture"],
            "r0_sensing_m": r0,
            "L0_m": atm["L0_m"],
            "wavelength_sensing_m": wl,
        },
    )
    return ds


def mirror(ds: xr.Dataset) -> DeformableMirror:
    """The :class:`DeformableMirror` a modes dataset was computed for."""
    return ModalBasis.from_dataset(ds).mirror


def pupil_grid(ds: xr.Dataset, pixels_per_subaperture: int | None = None) -> PupilGrid:
    """A pupil grid for the dataset's telescope (by default the one the basis is orthonormal on)."""
    return ModalBasis.from_dataset(ds).pupil_grid(pixels_per_subaperture)


def mode_maps(
    ds: xr.Dataset,
    modes: slice | np.ndarray = slice(None),
    pixels_per_subaperture: int | None = None,
) -> np.ndarray:
    """Phase maps of selected modes, rad, shape (n_selected, n, n), indexed [mode, y, x]."""
    return ModalBasis.from_dataset(ds).maps(modes, pixels_per_subaperture)
