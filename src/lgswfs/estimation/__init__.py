"""Estimation: noise sensitivities, GLS, best linear estimators and bounds, limiting magnitudes.

- :func:`sensitivities` — s_RON and s_γ of each mode of a linear sensor (:mod:`.sensitivity`).
- :func:`least_squares_reconstructor` — D⁺ of an interaction matrix (Cholesky).
- :func:`least_squares_variances` — modal noise of the least-squares reconstructor.
- :func:`gls_covariance` — generalised least squares of several LGS sensors (:mod:`.gls`).
- :func:`weighted_reconstructor` — noise-weighted least squares (:mod:`.best_estimators`).
- :func:`fisher_bound_sum` — the Cramér-Rao bound of the modes from a sensor's pixels.
- :func:`noise_variances` — modal noise against magnitude, rad² (:mod:`.performance`).
- :func:`limiting_magnitudes` — where the Strehl falls to a fraction of the noise-free one.
"""

from .best_estimators import fisher_bound_sum, weighted_reconstructor
from .gls import gls_covariance
from .performance import limiting_magnitudes, noise_variances
from .sensitivity import least_squares_reconstructor, least_squares_variances, sensitivities

__all__ = [
    "fisher_bound_sum",
    "gls_covariance",
    "least_squares_reconstructor",
    "least_squares_variances",
    "limiting_magnitudes",
    "noise_variances",
    "sensitivities",
    "weighted_reconstructor",
]
