"""A configured Shack-Hartmann design: the sensor and its image model with a guide star.

A design is its config slice (:func:`lgswfs.config.shack_hartmann_slice`: the design's keys, its
telescope, the LGS and the sensing wavelength).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .lgs import from_config as lgs_from_config
from .shack_hartmann import ShackHartmann, SpotModel, spot_model


def sensor(cfg: Mapping[str, Any]) -> ShackHartmann:
    """The :class:`ShackHartmann` of a design's config slice
    (:func:`lgswfs.config.shack_hartmann_slice`)."""
    tel = cfg["telescope_config"]
    return ShackHartmann(
        diameter=tel["diameter_m"],
        n_subapertures=cfg["n_subapertures"],
        pixel_scale_arcsec=cfg["pixel_scale_arcsec"],
        fov_arcsec=cfg["fov_arcsec"],
        wavelength=cfg["wavelength_sensing_m"],
        pupil_samples=cfg["pupil_samples"],
        valid_threshold=cfg["valid_subaperture_threshold"],
        central_obstruction=tel["central_obstruction"],
    )


def model_of(cfg: Mapping[str, Any], source: str = "lgs") -> SpotModel:
    """The image model of a design with its guide star (``"lgs"`` or ``"ngs"``)."""
    sh = sensor(cfg)
    lgs = lgs_from_config(cfg["lgs"], sh.diameter) if source == "lgs" else None
    return spot_model(sh, lgs)
