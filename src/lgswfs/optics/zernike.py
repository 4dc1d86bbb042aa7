"""The few Zernike polynomials the KL basis starts from (Noll 1976 normalisation).

Noll, R. J. 1976, J. Opt. Soc. Am. 66, 207: Z_j has unit RMS over the unit disc.
Only piston (j=1), tip (j=2, along x), tilt (j=3, along y) and focus (j=4) are needed.
"""

from __future__ import annotations

import numpy as np

NAMES = {1: "piston", 2: "tip", 3: "tilt", 4: "focus"}


def zernike(j: int, x: np.ndarray, y: np.ndarray, radius: float) -> np.ndarray:
    """Noll Zernike polynomial ``j`` ∈ {1, 2, 3, 4} at positions (x, y).

    Parameters
    ----------
    j : int
        Noll index.
    x, y : numpy.ndarray
        Positions, m, any shape (same for both).
    radius : float
        Pupil radius, m.

    Returns
    -------
    numpy.ndarray
        Z_j(x/radius, y/radius), dimensionless, unit RMS over the disc. Positive tip increases
        with x, positive tilt increases with y.
    """
    u, v = np.asarray(x) / radius, np.asarray(y) / radius
    if j == 1:
        return np.ones_like(u)
    if j == 2:
        return 2.0 * u
    if j == 3:
        return 2.0 * v
    if j == 4:
        return np.sqrt(3.0) * (2.0 * (u**2 + v**2) - 1.0)
    raise ValueError(f"only Noll indices 1-4 are implemented, got {j}")
