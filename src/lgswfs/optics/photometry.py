"""Photometry: photons per frame from a guide-star magnitude.

N_ph = ZP · 10^(−0.4 m) · A · T_frame · throughput, A the aperture's collecting area
(:mod:`lgswfs.optics.aperture`), with the Na-band zero point of OOMAO/OOPAO,
ZP = 3.3e12 / 368 ≈ 8.96e9 photons/s/m² (paper Table 1).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from .aperture import Aperture

#: Zero point of the sodium band (photons/s/m² for magnitude 0), paper Table 1.
ZERO_POINT_PHOTONS_PER_S_PER_M2 = 8.96e9


def photons_per_frame(
    magnitude: ArrayLike,
    area_m2: float,
    frame_rate_hz: float,
    zero_point: float = ZERO_POINT_PHOTONS_PER_S_PER_M2,
    throughput: float = 1.0,
) -> np.ndarray:
    """Photons collected per frame on the full pupil.

    Parameters
    ----------
    magnitude : array_like
        Guide-star magnitude(s) in the sensing band.
    area_m2 : float
        Collecting area, m².
    frame_rate_hz : float
        Frame rate, Hz (exposure = 1 / frame_rate_hz).
    zero_point : float
        Photons/s/m² of a magnitude-0 star.
    throughput : float
        End-to-end transmission (0, 1].

    Returns
    -------
    numpy.ndarray
        Photons per frame, same shape as ``magnitude``.
    """
    if frame_rate_hz <= 0:
        raise ValueError(f"frame_rate_hz must be positive, got {frame_rate_hz}")
    if not 0.0 < throughput <= 1.0:
        raise ValueError(f"throughput must be in (0, 1], got {throughput}")
    m = np.asarray(magnitude, dtype=float)
    return zero_point * 10.0 ** (-0.4 * m) * area_m2 * throughput / frame_rate_hz


def magnitude_from_photons(
    n_photons: ArrayLike,
    area_m2: float,
    frame_rate_hz: float,
    zero_point: float = ZERO_POINT_PHOTONS_PER_S_PER_M2,
    throughput: float = 1.0,
) -> np.ndarray:
    """Inverse of :func:`photons_per_frame`: magnitude giving ``n_photons`` per frame."""
    n = np.asarray(n_photons, dtype=float)
    return -2.5 * np.log10(n * frame_rate_hz / (zero_point * area_m2 * throughput))


def photons(
    photometry: Mapping[str, Any], magnitudes: Sequence[float] | np.ndarray, aperture: Aperture
) -> np.ndarray:
    """Photons per frame on a telescope's ``aperture`` (its collecting area:
    :meth:`lgswfs.optics.aperture.Aperture.area`) for the ``photometry`` config section (``frame_rate_hz``,
    ``zero_point_photons_per_s_per_m2``, ``throughput``).

    Returns
    -------
    numpy.ndarray
        Photons per frame, one per magnitude.
    """
    return photons_per_frame(
        np.asarray(magnitudes, dtype=float),
        aperture.area(),
        photometry["frame_rate_hz"],
        photometry["zero_point_photons_per_s_per_m2"],
        photometry["throughput"],
    )
