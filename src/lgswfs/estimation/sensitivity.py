"""Noise sensitivities of a linear wavefront sensor (paper Eq. 3, 9, 10; Chambouleyron et al. 2023).

With the reconstructor G⁺ from the normalised detector signal to modes, G⁺ = D⁺ M for the SH
(D⁺ for the pyramid, whose signal is the reduced intensity itself):

    s_RON(φ_i) = sqrt(N_sap / (G⁺ G⁺ᵀ)_ii),     s_γ(φ_i) = 1 / sqrt((G⁺ diag(I0) G⁺ᵀ)_ii),

and the phase variance per frame σ²_RON = Σ_i N_sap Σ_RON² / (N_ph² s_RON²),
σ²_γ = Σ_i 1 / (N_ph s_γ²). For the SH, G⁺ never needs to be formed: G⁺ G⁺ᵀ = D⁺ (M Mᵀ) D⁺ᵀ and
M Mᵀ, M diag(I0) Mᵀ are block diagonal (2 × 2 per subaperture), so the cost is that of D⁺.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp


def block_diagonal(blocks: np.ndarray) -> sp.csr_matrix:
    """Sparse (2n × 2n) matrix in slope order (x of all, then y of all) from (n, 2, 2) blocks."""
    n = blocks.shape[0]
    k = np.arange(n)
    rows = np.concatenate([k, k, k + n, k + n])
    cols = np.concatenate([k, k + n, k, k + n])
    data = np.concatenate([blocks[:, 0, 0], blocks[:, 0, 1], blocks[:, 1, 0], blocks[:, 1, 1]])
    return sp.csr_matrix((data, (rows, cols)), shape=(2 * n, 2 * n))


def diagonal_blocks(C: sp.spmatrix) -> np.ndarray:
    """The (n, 2, 2) blocks of a (2n × 2n) matrix in slope order: the inverse of
    :func:`block_diagonal` (entries outside the blocks are ignored)."""
    C = sp.csr_matrix(C)
    n = C.shape[0] // 2
    k = np.arange(n)
    out = np.empty((n, 2, 2))
    out[:, 0, 0] = C[k, k].A1
    out[:, 1, 1] = C[k + n, k + n].A1
    out[:, 0, 1] = out[:, 1, 0] = C[k, k + n].A1
    return out


def propagated_variance(reconstructor: np.ndarray, covariance: sp.spmatrix) -> np.ndarray:
    """diag(R C Rᵀ) for a dense reconstructor R (n_modes × n_meas) and a sparse covariance C."""
    RC = (covariance @ reconstructor.T).T  # C symmetric
    return np.einsum("ij,ij->i", RC, reconstructor)


def least_squares_reconstructor(D: np.ndarray) -> np.ndarray:
    """The least-squares reconstructor D⁺ = (DᵀD)⁻¹Dᵀ of a full-column-rank D, from the
    Cholesky factor of DᵀD (two n_meas × n_modes² products, a third of an SVD's work), shape
    (n_modes, n_meas).

    Falls back to the SVD pseudo-inverse when DᵀD is not positive definite or its factor's
    diagonal spans more than 10⁵ (DᵀD's condition number is then above 10¹⁰, where the normal
    equations lose digits that the SVD keeps; the diagonal bounds the condition number from
    below only, so a matrix ill-conditioned in another way is not caught).
    """
    import scipy.linalg

    try:
        factor = scipy.linalg.cho_factor(D.T @ D)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(D)
    diagonal = np.abs(np.diag(factor[0]))
    if diagonal.max() > 1e5 * diagonal.min():
        return np.linalg.pinv(D)
    return scipy.linalg.cho_solve(factor, D.T)


def least_squares_variances(D: np.ndarray, covariances: list[sp.spmatrix]) -> list[np.ndarray]:
    """diag(D⁺ C D⁺ᵀ) for the least-squares reconstructor D⁺ = (DᵀD)⁻¹Dᵀ (paper §2.1,
    :func:`least_squares_reconstructor`), for several sparse covariances C
    (:func:`propagated_variance`)."""
    R = least_squares_reconstructor(D)
    return [propagated_variance(R, C) for C in covariances]


def sensitivities(
    reconstructor: np.ndarray, ron_cov: sp.spmatrix, photon_cov: sp.spmatrix, n_sap: int
) -> tuple[np.ndarray, np.ndarray]:
    """s_RON and s_γ per mode.

    Parameters
    ----------
    reconstructor : numpy.ndarray
        D⁺ (n_modes × n_measurements), modes (rad RMS) per measurement unit.
    ron_cov : scipy.sparse matrix
        Covariance of the measurements for Σ_RON = 1 e⁻ and N_ph = 1 (M Mᵀ for the SH, 𝟙 for a
        signal made of pixels).
    photon_cov : scipy.sparse matrix
        Covariance for N_ph = 1 under photon noise (M diag(I0) Mᵀ; diag(I0)).
    n_sap : int
        Number of subapertures N_sap of Eq. 9.

    Returns
    -------
    s_ron, s_gamma : numpy.ndarray
        Shape (n_modes,), dimensionless.
    """
    return (
        np.sqrt(n_sap / propagated_variance(reconstructor, ron_cov)),
        1.0 / np.sqrt(propagated_variance(reconstructor, photon_cov)),
    )


def noise_variance(
    s_ron: np.ndarray, s_gamma: np.ndarray, n_sap: int, n_photons: np.ndarray, ron_electrons: float
) -> tuple[np.ndarray, np.ndarray]:
    """σ²_RON and σ²_γ (rad², summed over the given modes) per frame for photon counts N_ph.

    Returns arrays of the shape of ``n_photons`` (paper Eq. 3).
    """
    n_ph = np.asarray(n_photons, dtype=float)[..., None]
    ron = np.sum(n_sap * ron_electrons**2 / (n_ph**2 * s_ron**2), axis=-1)
    gam = np.sum(1.0 / (n_ph * s_gamma**2), axis=-1)
    return ron, gam


def mean_ratio(numerator: np.ndarray, denominator: np.ndarray, first: int = 0) -> float:
    """The mean over modes of the per-mode ratio numerator / denominator, over the modes both
    hold from zero-based index ``first`` on: how many times one sensitivity curve is the other
    on average (the quantity behind "the PWFS is on average 3 times more sensitive", paper
    §3.1). Not the ratio of the means, which weights the modes by their sensitivity."""
    n = min(np.size(numerator), np.size(denominator))
    a = np.asarray(numerator, dtype=float)[first:n]
    b = np.asarray(denominator, dtype=float)[first:n]
    return float(np.mean(a / b))
