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


def _checked(covariances: np.ndarray) -> np.ndarray:
    cov = np.asarray(covariances, dtype=float)
    if cov.ndim != 4 or cov.shape[-2:] != (2, 2):
        raise ValueError("covariances must have shape (n_sensors, n_subapertures, 2, 2)")
    return cov


def _rotations(angles: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray | None:
    """R(θ_i) per sensor and subaperture, (n_sensors, n_sub, 2, 2), or None."""
    if angles is None:
        return None
    return rotation(
        np.broadcast_to(np.asarray(angles, dtype=float).reshape(shape[0], -1), shape[:2])
    )


def _information(covariances: np.ndarray, angles: np.ndarray | None) -> np.ndarray:
    """R_iᵀ Σ_i⁻¹ R_i per sensor and subaperture, (n_sensors, n_sub, 2, 2)."""
    cov = _checked(covariances)
    info = np.linalg.inv(cov)
    R = _rotations(angles, cov.shape)
    return info if R is None else np.swapaxes(R, -1, -2) @ info @ R


def gls_covariance(
    covariances: np.ndarray,
    angles: np.ndarray | None = None,
    weighting: np.ndarray | None = None,
) -> np.ndarray:
    """Covariance of the GLS combination per subaperture.

    With the optimal weights (``weighting`` None) it is (Σ_i R_iᵀ Σ_i⁻¹ R_i)⁻¹. With weights
    built from other covariances W_i (the estimator x̂ = G Σ_i R_iᵀ W_i⁻¹ x'_i,
    G = (Σ_i R_iᵀ W_i⁻¹ R_i)⁻¹, e.g. the weights of the RON covariances used under photon noise)
    it is G (Σ_i R_iᵀ W_i⁻¹ Σ_i W_i⁻¹ R_i) G.

    Parameters
    ----------
    covariances : numpy.ndarray
        Σ_i of every sensor and subaperture in the sensor's measurement axes, any unit² (arcsec²
        for centroids), shape (n_sensors, n_subapertures, 2, 2); each block positive definite.
    angles : numpy.ndarray, optional
        θ_i of the measurement axes from the pupil's x, rad, shape (n_sensors,) or
        (n_sensors, n_subapertures); None: every sensor measures along x/y.
    weighting : numpy.ndarray, optional
        W_i, the covariances the weights are built from, shape as ``covariances``; None: Σ_i.

    Returns
    -------
    numpy.ndarray
        Shape (n_subapertures, 2, 2), in the pupil's x/y axes.
    """
    if weighting is None:
        return np.linalg.inv(_information(covariances, angles).sum(axis=0))
    cov = _checked(covariances)
    A = np.linalg.inv(_checked(weighting))  # W_i⁻¹, then R_iᵀ W_i⁻¹
    if A.shape != cov.shape:
        raise ValueError(f"weighting has shape {A.shape}, covariances {cov.shape}")
    R = _rotations(angles, cov.shape)
    if R is not None:
        A = np.swapaxes(R, -1, -2) @ A
    G = np.linalg.inv((A if R is None else A @ R).sum(axis=0))
    return G @ (A @ cov @ np.swapaxes(A, -1, -2)).sum(axis=0) @ G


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
    cov = _checked(covariances)
    w = np.linalg.inv(cov) @ np.asarray(measurements, dtype=float)[..., None]  # Σ_i⁻¹ x'_i
    R = _rotations(angles, cov.shape)
    if R is not None:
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
