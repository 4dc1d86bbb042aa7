"""Generalised least squares combination of several LGS wavefront sensors (paper App. C).

Each subaperture (SH) or pupil pixel (pyramid) is seen by N sensors, each with its own elongated
perspective of its LGS. Sensor i measures the 2-vector x'_i = R(θ_i) x + n_i in its own axes,
rotated by θ_i from the pupil's x/y (e.g. aligned with its elongation), R(θ) = [[cos θ, sin θ],
[−sin θ, cos θ]], with noise covariance Σ_i (2 × 2, in those axes); the sensors' noises are
independent. Stacking the N measurements, x' = B x with Σ = diag(Σ_1 … Σ_N), and the GLS estimate
and its covariance are

    x̂ = (Bᵀ Σ⁻¹ B)⁻¹ Bᵀ Σ⁻¹ x',      Cov(x̂) = (Bᵀ Σ⁻¹ B)⁻¹ = (Σ_i R_iᵀ Σ_i⁻¹ R_i)⁻¹.

Σ is block-diagonal, so everything is per subaperture and per sensor on 2 × 2 blocks: nothing
larger than (n_sensors, n_subapertures, 2, 2) is formed.
"""

from __future__ import annotations

import numpy as np


def rotation(angles: np.ndarray) -> np.ndarray:
    """R(θ) = [[cos θ, sin θ], [−sin θ, cos θ]]: pupil x/y → axes rotated by θ, shape (…, 2, 2)."""
    c, s = np.cos(angles), np.sin(angles)
    return np.stack([np.stack([c, s], -1), np.stack([-s, c], -1)], -2)


def _information(covariances: np.ndarray, angles: np.ndarray | None) -> np.ndarray:
    """R_iᵀ Σ_i⁻¹ R_i per sensor and subaperture, (n_sensors, n_sub, 2, 2)."""
    cov = np.asarray(covariances, dtype=float)
    if cov.ndim != 4 or cov.shape[-2:] != (2, 2):
        raise ValueError("covariances must have shape (n_sensors, n_subapertures, 2, 2)")
    info = np.linalg.inv(cov)
    if angles is not None:
        R = rotation(
            np.broadcast_to(
                np.asarray(angles, dtype=float).reshape(cov.shape[0], -1), cov.shape[:2]
            )
        )
        info = np.swapaxes(R, -1, -2) @ info @ R
    return info


def gls_covariance(covariances: np.ndarray, angles: np.ndarray | None = None) -> np.ndarray:
    """Covariance of the GLS combination, (Σ_i R_iᵀ Σ_i⁻¹ R_i)⁻¹, per subaperture.

    Parameters
    ----------
    covariances : numpy.ndarray
        Σ_i of every sensor and subaperture in the sensor's measurement axes, any unit² (arcsec²
        for centroids), shape (n_sensors, n_subapertures, 2, 2); each block positive definite.
    angles : numpy.ndarray, optional
        θ_i of the measurement axes from the pupil's x, rad, shape (n_sensors,) or
        (n_sensors, n_subapertures); None: every sensor measures along x/y.

    Returns
    -------
    numpy.ndarray
        Shape (n_subapertures, 2, 2), in the pupil's x/y axes.
    """
    return np.linalg.inv(_information(covariances, angles).sum(axis=0))


def gls_estimate(
    measurements: np.ndarray, covariances: np.ndarray, angles: np.ndarray | None = None
) -> np.ndarray:
    """GLS estimate x̂ = (Bᵀ Σ⁻¹ B)⁻¹ Bᵀ Σ⁻¹ x' per subaperture.

    Parameters
    ----------
    measurements : numpy.ndarray
        x'_i, shape (…, n_sensors, n_subapertures, 2) (leading axes: independent draws).
    covariances, angles
        As :func:`gls_covariance`.

    Returns
    -------
    numpy.ndarray
        x̂ in the pupil's x/y axes, shape (…, n_subapertures, 2).
    """
    cov = np.asarray(covariances, dtype=float)
    inv = np.linalg.inv(cov)
    x = np.asarray(measurements, dtype=float)
    w = inv @ x[..., None]  # Σ_i⁻¹ x'_i: (…, n_sensors, n_sub, 2, 1)
    if angles is not None:
        R = rotation(
            np.broadcast_to(
                np.asarray(angles, dtype=float).reshape(cov.shape[0], -1), cov.shape[:2]
            )
        )
        w = np.swapaxes(R, -1, -2) @ w
    rhs = w.sum(axis=-4)[..., 0]  # Bᵀ Σ⁻¹ x': (…, n_sub, 2)
    return (gls_covariance(cov, angles) @ rhs[..., None])[..., 0]


def normalised_variances(
    combined: np.ndarray, reference_variance: float
) -> tuple[np.ndarray, np.ndarray]:
    """x and y variances of combined covariances over a reference (e.g. a 1″ round spot's).

    Returns
    -------
    var_x, var_y : numpy.ndarray
        Shape (n_subapertures,), dimensionless.
    """
    c = np.asarray(combined)
    return c[:, 0, 0] / reference_variance, c[:, 1, 1] / reference_variance
