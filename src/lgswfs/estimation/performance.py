"""Noise propagated to the modes, Strehl ratio and limiting magnitude (paper Eq. 3, §3).

The least-squares reconstructor D⁺ of an interaction matrix D propagates a measurement noise of
covariance C to the modes as D⁺ C D⁺ᵀ; summed over the controlled modes it gives the per-frame
modal noise of the model:

    σ²(N_ph, σ) = V_RON σ² / N² + V_γ / N,   N = N_ph × photon fraction,

with V_RON the sum for read-out noise of σ = 1 e⁻ and N_ph = 1, V_γ that for photon noise with
N_ph = 1. In closed loop the residual noise is δ σ² (δ the noise propagation factor of the
controller, :func:`lgswfs.loop.controller.noise_propagation_factor`) and the Strehl ratio
exp(−fit_alias − δ σ²); the limiting magnitude is where it falls to a fraction of its noise-free
value.

An LGS loop leaves tip, tilt and focus to a noiseless loop
(:data:`lgswfs.lgs.guide_star.LGS_NOISELESS_MODES`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from ..lgs.guide_star import LGS_NOISELESS_MODES
from .sensitivity import block_diagonal, least_squares_variances


def controlled_modes(source: str, n_modes: int) -> np.ndarray:
    """Zero-based indices of the modes a sensor with guide star ``source`` ("lgs" or "ngs")
    controls among ``n_modes``: all for the NGS, all but tip, tilt and focus for the LGS."""
    if source not in ("lgs", "ngs"):
        raise ValueError(f"source must be 'lgs' or 'ngs', got {source!r}")
    return np.arange(LGS_NOISELESS_MODES if source == "lgs" else 0, n_modes)


def modal_noise_sums(D: np.ndarray, covariances: Sequence[sp.spmatrix]) -> tuple[float, ...]:
    """Σ_i (D⁺ C D⁺ᵀ)_ii for each covariance C: the summed modal noise of the reconstructor D⁺,
    rad² when D is in measurement units per rad RMS and C in measurement units²."""
    return tuple(float(v.sum()) for v in least_squares_variances(D, list(covariances)))


def block_noise_sums(D: np.ndarray, *blocks: np.ndarray, source: str = "lgs") -> tuple[float, ...]:
    """Summed modal noise of D⁺ on the controlled modes for each per-subaperture 2 × 2 slope
    covariance, with one factorisation of DᵀD for all of them.

    Parameters
    ----------
    D : numpy.ndarray
        Interaction matrix, arcsec per rad RMS, (2 n_sub, n_modes), x slopes then y.
    *blocks : numpy.ndarray
        (n_sub, 2, 2) covariances, arcsec², e.g. for RON = 1 e⁻ and N_ph = 1 (→ V_RON) and for
        photon noise with N_ph = 1 (→ V_γ).
    source : {"lgs", "ngs"}
        Guide star: which modes are controlled (:func:`controlled_modes`).

    Returns
    -------
    tuple of float
        One sum per covariance, rad².
    """
    ctrl = controlled_modes(source, D.shape[1])
    return modal_noise_sums(D[:, ctrl], [block_diagonal(b) for b in blocks])


def score_noise_sums(
    T: np.ndarray, information: np.ndarray, *score_covariances: np.ndarray, source: str = "lgs"
) -> tuple[float, ...]:
    """Summed modal noise, on the controlled modes, of the least-squares estimate of the modes
    from the intensities of one or several pyramids (local model), per covariance of the scores.

    Sensor i's reduced intensity is ΔI_i = J_i T m + n_i, with J_i its per-pixel tilt Jacobian
    and T the local tilts of the modes. The least-squares estimate from all the sensors' pixels,
    m̂ = (Σ_i D_iᵀD_i)⁻¹ Σ_i D_iᵀ ΔI_i with D_i = J_i T, is m̂ = (Tᵀ W T)⁻¹ Tᵀ s with the
    per-pixel scores s = Σ_i J_iᵀ ΔI_i and W = Σ_i J_iᵀ J_i (block-diagonal, 2 × 2 per pixel):
    a GLS of each pixel's tilt from its 4 N intensities followed by a modal least squares
    weighted by the pixels' information. For one sensor it is the reduced intensity's D⁺ (paper
    Eq. 1); for N identical sensors its variance is 1/N of one sensor's. With the Cholesky
    factor W_k = L_k L_kᵀ it is the unweighted least squares of the whitened tilts L_kᵀ t̂_k,
    whose covariance is L_k⁻¹ S_k L_k⁻ᵀ for a score covariance S_k (𝟙 when S = W, RON):
    :func:`block_noise_sums` then does the rest with one factorisation.

    Parameters
    ----------
    T : numpy.ndarray
        Local tilts of the modes, arcsec per rad RMS, (2 n_pix, n_modes), x of every pixel then
        y (:func:`lgswfs.pyramid.local.tilt_estimator` recovers it from a local model's D).
    information : numpy.ndarray
        W = Σ_i J_iᵀ J_i per pixel, arcsec⁻², (n_pix, 2, 2).
    *score_covariances : numpy.ndarray
        Covariances of s per pixel, (n_pix, 2, 2), e.g. Σ_i J_iᵀ J_i (RON = 1 e⁻, N_ph = 1:
        → V_RON) and Σ_i J_iᵀ diag(I0_i) J_i (photon noise, N_ph = 1: → V_γ)
        (:func:`lgswfs.pyramid.local.score_covariances`).
    source : {"lgs", "ngs"}
        Guide star: which modes are controlled (:func:`controlled_modes`).

    Returns
    -------
    tuple of float
        One sum per score covariance, rad².
    """
    L = np.linalg.cholesky(np.asarray(information, dtype=float))
    Linv = np.linalg.inv(L)
    D = block_diagonal(np.swapaxes(L, 1, 2)) @ np.asarray(T)
    blocks = [
        Linv @ np.asarray(S, dtype=float) @ np.swapaxes(Linv, 1, 2) for S in score_covariances
    ]
    return block_noise_sums(D, *blocks, source=source)


def noise_variances(
    sums: tuple[float, float, float], n_photons: np.ndarray, ron: float
) -> tuple[np.ndarray, np.ndarray]:
    """σ²_RON = V_RON σ²/N², σ²_γ = V_γ/N per frame, rad², with N = N_ph × photon fraction.

    Parameters
    ----------
    sums : (float, float, float)
        V_RON, V_γ (rad²) and the photon fraction.
    n_photons : numpy.ndarray
        Photons per frame on the pupil.
    ron : float
        Read-out noise per pixel, e⁻.
    """
    v_ron, v_ph, fraction = sums
    n = np.asarray(n_photons, dtype=float) * fraction
    return v_ron * ron**2 / n**2, v_ph / n


def limiting_magnitude(magnitudes: np.ndarray, strehl: np.ndarray, threshold: float) -> float:
    """First magnitude where ``strehl`` (decreasing with magnitude) falls to ``threshold``,
    by linear interpolation of log SR; NaN if it does not within the range."""
    m = np.asarray(magnitudes, dtype=float)
    s = np.asarray(strehl, dtype=float)
    below = np.flatnonzero(s <= threshold)
    if below.size == 0:
        return float("nan")
    k = int(below[0])
    if k == 0:
        return float(m[0])
    y0, y1 = np.log(s[k - 1]), np.log(max(s[k], 1e-300))
    t = (np.log(threshold) - y0) / (y1 - y0)
    return float(m[k - 1] + t * (m[k] - m[k - 1]))


def limiting_magnitudes(
    magnitudes: np.ndarray, strehl: np.ndarray, thresholds: Sequence[float]
) -> np.ndarray:
    """:func:`limiting_magnitude` of one curve at each threshold, shape (n_thresholds,)."""
    return np.array([limiting_magnitude(magnitudes, strehl, t) for t in thresholds])


def first_crossing(x: np.ndarray, y: np.ndarray) -> float:
    """The first x where y turns positive (linear interpolation between samples); x[0] if y is
    positive there already; NaN if it never is."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if y[0] > 0:
        return float(x[0])
    k = np.flatnonzero((y[:-1] <= 0) & (y[1:] > 0))
    if not k.size:
        return float("nan")
    j = int(k[0])
    return float(x[j] - y[j] * (x[j + 1] - x[j]) / (y[j + 1] - y[j]))
