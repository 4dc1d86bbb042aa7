"""The Shack-Hartmann sensor: spots, centroiding, calibration, matched filter, CoG theory.

- :class:`ShackHartmann` — diffractive lenslet array with extended (LGS) spots
  (:mod:`.diffractive`).
- :func:`spot_model` — build the image model of a sensor with a guide star.
- :class:`SpotModel` — a sensor with its guide star: noiseless detector images.
- :func:`detector_frame` — a photon- and read-noisy detector frame of the images.
- :class:`Centroider` — centroiding matrix M of CoG / weighted CoG (:mod:`.centroiding`).
- :func:`centroider` — the :class:`Centroider` of reference images and weights.
- :func:`weighting` — weighted-CoG weights: the image convolved with a Gaussian.
- :func:`covariance_blocks` — per-subaperture RON and photon covariances of the slopes.
- :func:`push_pull` — interaction matrix by push-pull of the modes (:mod:`.calibration`).
- :func:`shift_shortcut` — the paper's shift-shortcut interaction matrix (40 m).
- :func:`optical_gains` — per-subaperture, per-axis response to a known tilt.
- :func:`matched_filter` — matched-filter centroiding rows (:mod:`.matched_filter`).
- :func:`tilt_information` — Fisher information of the local tilt of each subaperture.
- :func:`model_variance` — CoG noise of one subaperture by the matrix model (:mod:`.cog_theory`).
- :func:`design_centroider` — the configured design's centroider (:mod:`.design`).
"""

from .calibration import optical_gains, push_pull, shift_shortcut
from .centroiding import Centroider, centroider, covariance_blocks, weighting
from .cog_theory import model_variance
from .design import design_centroider
from .diffractive import ShackHartmann, SpotModel, detector_frame, spot_model
from .matched_filter import matched_filter, tilt_information

__all__ = [
    "Centroider",
    "ShackHartmann",
    "SpotModel",
    "centroider",
    "covariance_blocks",
    "design_centroider",
    "detector_frame",
    "matched_filter",
    "model_variance",
    "optical_gains",
    "push_pull",
    "shift_shortcut",
    "spot_model",
    "tilt_information",
    "weighting",
]
