"""Von Kármán turbulence statistics of the phase.

Phase power spectral density (f in cycles/m),

    Φ(f) = c_psd · r0^(−5/3) · (f² + 1/L0²)^(−11/6),   c_psd = (24/5 Γ(6/5))^(5/6) Γ(11/6)² / (2 π^(11/3)) ≈ 0.0229,

its covariance function (Conan 2000, Eq. 2.21; Sasiela 1994)

    B(r) = (L0/r0)^(5/3) · c_cov · (2πr/L0)^(5/6) K_(5/6)(2πr/L0),
    c_cov = Γ(11/6) / (2^(5/6) π^(8/3)) · (24/5 Γ(6/5))^(5/6),

and structure function D(r) = 2 (B(0) − B(r)), which tends to Kolmogorov's 6.88 (r/r0)^(5/3) for
r ≪ L0. Phases in rad at the wavelength where r0 is given; :func:`r0_at_wavelength` scales r0 as
λ^(6/5).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import gamma, kv

_FACTOR = (24.0 / 5.0 * gamma(6.0 / 5.0)) ** (5.0 / 6.0)
PSD_CONSTANT = _FACTOR * gamma(11.0 / 6.0) ** 2 / (2.0 * np.pi ** (11.0 / 3.0))
COVARIANCE_CONSTANT = _FACTOR * gamma(11.0 / 6.0) / (2.0 ** (5.0 / 6.0) * np.pi ** (8.0 / 3.0))


def r0_at_wavelength(r0: float, wavelength_r0: float, wavelength: float) -> float:
    """Fried parameter at ``wavelength`` given its value at ``wavelength_r0`` (r0 ∝ λ^(6/5)).

    Parameters
    ----------
    r0 : float
        Fried parameter, m, at ``wavelength_r0``.
    wavelength_r0, wavelength : float
        Wavelengths, m.

    Returns
    -------
    float
        r0 at ``wavelength``, m.
    """
    return float(r0 * (wavelength / wavelength_r0) ** 1.2)


def phase_psd(f: ArrayLike, r0: float, L0: float) -> np.ndarray:
    """Von Kármán phase PSD, rad² m², at spatial frequency ``f`` (cycles/m, any shape)."""
    f = np.asarray(f, dtype=float)
    return PSD_CONSTANT * r0 ** (-5.0 / 3.0) * (f**2 + 1.0 / L0**2) ** (-11.0 / 6.0)


def phase_variance(r0: float, L0: float) -> float:
    """Total phase variance B(0) of von Kármán turbulence, rad² (≈ 0.0858 (L0/r0)^(5/3))."""
    return float(
        (L0 / r0) ** (5.0 / 3.0) * COVARIANCE_CONSTANT * 2.0 ** (-1.0 / 6.0) * gamma(5.0 / 6.0)
    )


def phase_covariance(r: ArrayLike, r0: float, L0: float) -> np.ndarray:
    """Phase covariance B(r), rad², at separation ``r`` (m, any shape, r ≥ 0)."""
    r = np.asarray(r, dtype=float)
    u = 2.0 * np.pi * r / L0
    out = np.empty_like(u)
    small = u < 1e-10
    out[small] = phase_variance(r0, L0)
    us = u[~small]
    out[~small] = (
        (L0 / r0) ** (5.0 / 3.0) * COVARIANCE_CONSTANT * us ** (5.0 / 6.0) * kv(5.0 / 6.0, us)
    )
    return out


def structure_function(r: ArrayLike, r0: float, L0: float) -> np.ndarray:
    """Phase structure function D(r) = 2 (B(0) − B(r)), rad², at separation ``r`` (m)."""
    return 2.0 * (phase_variance(r0, L0) - phase_covariance(r, r0, L0))
