"""A configured Shack-Hartmann design: the sensor and its image model with a guide star.

A design is its config slice (:func:`lgswfs.pipeline.config.shack_hartmann_slice`: the design's keys, its
telescope, the LGS and the sensing wavelength; for a matched filter also the photometry and the
detector's RON, which set its design flux).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..lgs.guide_star import from_config as lgs_from_config
from ..optics.aperture import from_config as aperture_from_config
from ..optics.photometry import photons
from .calibration import optical_gains
from .centroiding import Centroider, centroider
from .diffractive import ShackHartmann, SpotModel, spot_model
from .matched_filter import derivative_images, matched_filter


def sensor(cfg: Mapping[str, Any]) -> ShackHartmann:
    """The :class:`ShackHartmann` of a design's config slice
    (:func:`lgswfs.pipeline.config.shack_hartmann_slice`)."""
    tel = cfg["telescope_config"]
    return ShackHartmann(
        diameter=tel["diameter_m"],
        n_subapertures=cfg["n_subapertures"],
        pixel_scale_arcsec=cfg["pixel_scale_arcsec"],
        fov_arcsec=cfg["fov_arcsec"],
        wavelength=cfg["wavelength_sensing_m"],
        pupil_samples=cfg["pupil_samples"],
        valid_threshold=cfg["valid_subaperture_threshold"],
        aperture=aperture_from_config(tel),
    )


def model_of(cfg: Mapping[str, Any], source: str = "lgs") -> SpotModel:
    """The image model of a design with its guide star (``"lgs"`` or ``"ngs"``)."""
    sh = sensor(cfg)
    lgs = lgs_from_config(cfg["lgs"], sh.diameter) if source == "lgs" else None
    return spot_model(sh, lgs)


def design_photons(cfg: Mapping[str, Any]) -> float:
    """Photons per frame on the pupil at the matched filter's design magnitude
    (``matched_filter.design_magnitude``, with the slice's ``photometry``)."""
    mag = cfg["matched_filter"]["design_magnitude"]
    return float(
        photons(cfg["photometry"], [mag], aperture_from_config(cfg["telescope_config"]))[0]
    )


def design_centroider(
    cfg: Mapping[str, Any],
    model: SpotModel,
    reference: np.ndarray,
    weights: np.ndarray | None = None,
    derivatives: tuple[np.ndarray, np.ndarray] | None = None,
) -> Centroider:
    """The centroider of a design with its optical gains: the (W)CoG of ``weights`` or, for
    ``centroiding: matched_filter``, the matched filter at the design flux
    (:func:`design_photons`, the slice's ``ron_electrons``) from the image's tilt derivatives
    through ``model``. The gains make the response to a ±0.05″ tilt unitary in both cases (for
    the matched filter, whose derivatives are that same push-pull at the default step, they are
    1 to rounding).

    Parameters
    ----------
    reference : numpy.ndarray
        Noiseless images I0/N_ph of ``model``, (n_sub, n_pix, n_pix).
    weights : numpy.ndarray, optional
        The WCoG's weighting masks, same shape (required for a (W)CoG, unused by the matched
        filter).
    derivatives : (numpy.ndarray, numpy.ndarray), optional
        The images' tilt derivatives (:func:`lgswfs.shack_hartmann.matched_filter.derivative_images` at the
        design's ``derivative_arcsec``) if the caller has them; computed otherwise.
    """
    ref = np.asarray(reference, dtype=float)
    if cfg["centroiding"] == "matched_filter":
        mf = cfg["matched_filter"]
        gx, gy = derivatives or derivative_images(model, mf["derivative_arcsec"])
        cent = matched_filter(
            ref, gx, gy, design_photons(cfg), cfg["ron_electrons"], mf["constrain_flux"]
        )
    else:
        if weights is None:
            raise ValueError(f"a {cfg['centroiding']} design needs its weighting masks")
        cent = centroider(ref, np.asarray(weights, dtype=float), model.sensor.pixel_scale_arcsec)
    return cent.with_gains(optical_gains(model, cent))
