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

import xarray as xr

from ..kl_basis import from_config as basis_from_config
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
    log.info("%d valid actuators", basis.mirror.n_valid)

    return basis.to_dataset({"r0_sensing_m": r0, "L0_m": atm["L0_m"], "wavelength_sensing_m": wl})
