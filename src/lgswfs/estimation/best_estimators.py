"""Each sensor at its best linear estimator of the modes, and the Cramér-Rao bound neither can
beat (beyond the paper: issue 14).

A sensor's measurement is linear around the reference: y = D m + n, with n_meas detector values
(the pyramid's reduced intensities, or the SH's slopes), D in measurement units per rad RMS, and
noise of covariance C. At a flux of n photons per frame in the measurement pixels and RON σ
(e⁻), a pixel of reference intensity I0 (per photon) has variance

    c = I0 / n + σ² / n²                       (photon + read-out noise, independent pixels).

- **Least squares** D⁺ = (DᵀD)⁻¹Dᵀ (the paper's pyramid): noise D⁺ C D⁺ᵀ.
- **Noise-weighted least squares** R = (DᵀWD)⁻¹DᵀW, W = C_d⁻¹ frozen at a design flux: at any
  flux its noise is R C(n) Rᵀ = V_RON σ²/n² + V_γ/n, the form of
  :func:`lgswfs.estimation.performance.noise_variances`, with V_RON = tr(R Rᵀ), V_γ = tr(R diag(I0) Rᵀ)
  (:func:`weighted_noise_sums`).
- **The Cramér-Rao bound** (Dᵀ C(n)⁻¹ D)⁻¹, the inverse of the Fisher information of the
  pixels about the modes in the Gaussian approximation of Poisson + RON noise (variance n I0 + σ²
  per pixel, in photons): no unbiased estimator does better; the weighted least squares reaches
  it at its design flux (:func:`fisher_bound_sum`). It is not of the two-term form: it is
  computed at each flux.

For the SH, the pixels of subaperture k see its tilt only (the tilt-only approximation the
interaction matrix's shift shortcut makes too), so its information about the modes is
Tᵀ F T with F the per-subaperture 2 × 2 tilt information (:func:`lgswfs.shack_hartmann.matched_filter.tilt_information`)
and T the local tilts of the modes (:func:`block_fisher_bound_sum`). The pyramid's local model
has the same structure, D = J T, with F_k = Σ_q J_kqᵀ J_kq / c_kq (:func:`jacobian_gram`). Both
add over the LGS of an asterism that see the same turbulence (LTAO's approximation in
:mod:`lgswfs.stages.ltao`): the information of N sensors is the sum of theirs.

The modal sums are over the controlled modes (:func:`lgswfs.estimation.performance.controlled_modes`): the
estimator reconstructs these only, as the pipeline's D⁺ does.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg
import scipy.sparse as sp

from .performance import controlled_modes
from .sensitivity import least_squares_variances


def pixel_variances(reference: np.ndarray, n_photons: float, ron_electrons: float) -> np.ndarray:
    """Per-pixel variance I0/n + σ²/n² of a measurement normalised by n photons per frame
    (``reference`` I0 per photon, any shape; negative values clipped to 0)."""
    if n_photons <= 0:
        raise ValueError(f"the flux must be positive, got {n_photons} photons")
    ref = np.clip(np.asarray(reference, dtype=float), 0.0, None)
    return ref / n_photons + (ron_electrons / n_photons) ** 2


def _gram(D: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Dᵀ diag(w) D for weights w ≥ 0, as XᵀX with X = diag(√w) D: the product of an array
    with its own transpose, which numpy hands to BLAS's symmetric rank-k update (half the work
    of a general product, and measured here several times faster than Dᵀ (w D))."""
    X = np.sqrt(w)[:, None] * D
    return X.T @ X


def weighted_reconstructor(D: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """R = (DᵀWD)⁻¹DᵀW, W = diag(weights): modes (rad RMS) per measurement unit,
    (n_modes, n_meas)."""
    D = np.asarray(D, dtype=float)
    w = np.asarray(weights, dtype=float)
    factor = scipy.linalg.cho_factor(_gram(D, w))
    return scipy.linalg.cho_solve(factor, (D * w[:, None]).T)


def weighted_variances(
    D: np.ndarray, weights: np.ndarray, variances: Sequence[np.ndarray]
) -> list[np.ndarray]:
    """diag(R V Rᵀ) per mode for R = (DᵀWD)⁻¹DᵀW (:func:`weighted_reconstructor`) and each
    diagonal covariance V = diag(v). With D_w = W^½ D, R = D_w⁺ W^½, so R V Rᵀ is the least
    squares of D_w propagating the covariance diag(w v)
    (:func:`lgswfs.estimation.sensitivity.least_squares_variances`).

    Returns
    -------
    list of numpy.ndarray
        (n_modes,) each, rad² for D in measurement units per rad RMS.
    """
    w = np.asarray(weights, dtype=float)
    Dw = np.sqrt(w)[:, None] * np.asarray(D, dtype=float)
    return least_squares_variances(
        Dw, [sp.diags(w * np.asarray(v, dtype=float)) for v in variances]
    )


def weighted_noise_sums(
    D: np.ndarray, weights: np.ndarray, variances: Sequence[np.ndarray], source: str = "lgs"
) -> tuple[float, ...]:
    """Σ_i (R V R^T)_ii over the controlled modes for the weighted least squares
    R = (DᵀWD)⁻¹DᵀW, W = diag(weights), and each diagonal covariance V = diag(v).

    Parameters
    ----------
    D : numpy.ndarray
        Interaction matrix (n_meas, n_modes), measurement units per rad RMS.
    weights : numpy.ndarray
        (n_meas,), > 0: 1/c at the design flux (:func:`pixel_variances`); ones give D⁺.
    variances : sequence of numpy.ndarray
        (n_meas,) each, e.g. ones (RON = 1 e⁻, n = 1 → V_RON) and I0 (photon noise, n = 1 → V_γ).
    source : {"lgs", "ngs"}
        Guide star: which modes are controlled.

    Returns
    -------
    tuple of float
        One sum per variance, rad².
    """
    Dc = np.asarray(D, dtype=float)[:, controlled_modes(source, D.shape[1])]
    return tuple(float(v.sum()) for v in weighted_variances(Dc, weights, variances))


def fisher_bound_sum(D: np.ndarray, variance: np.ndarray, source: str = "lgs") -> float:
    """tr((Dᵀ diag(1/variance) D)⁻¹) over the controlled modes, rad²: the summed Cramér-Rao
    bound of the modes from measurements of independent noise ``variance`` (n_meas,).

    The trace of the inverse is the squared Frobenius norm of L⁻¹, L the Cholesky factor of
    the information: one factorisation and one triangular inversion.
    """
    Dc = np.asarray(D, dtype=float)[:, controlled_modes(source, D.shape[1])]
    L = scipy.linalg.cholesky(_gram(Dc, 1.0 / np.asarray(variance, dtype=float)), lower=True)
    Linv, info = scipy.linalg.lapack.dtrtri(L, lower=1)
    if info:
        raise np.linalg.LinAlgError(f"the information matrix is singular (dtrtri info {info})")
    return float(np.sum(np.tril(Linv) ** 2))


def block_fisher_bound_sum(T: np.ndarray, information: np.ndarray, source: str = "lgs") -> float:
    """tr((Tᵀ F T)⁻¹) over the controlled modes, rad², for a block-diagonal information F of
    2 × 2 blocks (x slopes of every subaperture, then y): the summed Cramér-Rao bound of the
    modes when subaperture k's pixels carry the information F_k about its tilt (T: local tilts
    of the modes, (2 n_sub, n_modes)). With F_k = L_k L_kᵀ it is :func:`fisher_bound_sum` of the
    whitened tilts L_kᵀ T_k with unit variance."""
    L = np.linalg.cholesky(np.asarray(information, dtype=float))
    n = L.shape[0]
    T = np.asarray(T, dtype=float)
    x, y = T[:n], T[n:]
    # (L_kᵀ t_k) row-wise: [L00 x + L10 y, L11 y]
    wx = L[:, 0, 0, None] * x + L[:, 1, 0, None] * y
    wy = L[:, 1, 1, None] * y
    return fisher_bound_sum(np.concatenate([wx, wy]), np.ones(2 * n), source=source)


def jacobian_gram(jacobian: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Σ_q w_qk J_kqᵀ J_kq per pupil pixel k of a pyramid (local model): with w = 1/c its
    information about its local tilt (arcsec⁻²), with w = v/c_d² the covariance of its weighted
    score Σ_q J_kqᵀ ΔI_kq / c_d,kq under a noise of variance v.

    Parameters
    ----------
    jacobian : numpy.ndarray
        J, reduced intensity per arcsec, (n, 4, 2) (:meth:`LocalPyramid.jacobian_blocks`).
    weights : numpy.ndarray
        (4, n), faces first as the reference intensities.

    Returns
    -------
    numpy.ndarray
        (n, 2, 2).
    """
    J = np.asarray(jacobian, dtype=float)
    return np.einsum("kqa,qk,kqb->kab", J, np.asarray(weights, dtype=float), J)


def interpolate_log(x_coarse: np.ndarray, y_coarse: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Values of a positive, smooth curve on the grid ``x`` from samples on ``x_coarse``, by a
    cubic spline of log y (modal noise against magnitude: a bound evaluated at a coarse grid of
    fluxes, drawn on the predictions' fine grid). Outside the coarse grid: NaN."""
    from scipy.interpolate import CubicSpline

    spline = CubicSpline(np.asarray(x_coarse, float), np.log(np.asarray(y_coarse, float)))
    x = np.asarray(x, dtype=float)
    out = np.exp(spline(x))
    out[(x < x_coarse[0]) | (x > x_coarse[-1])] = np.nan
    return out
