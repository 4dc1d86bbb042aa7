"""Centroiding as a matrix: CoG and weighted CoG of Shack-Hartmann images (paper Eq. 6-8).

For subaperture k with pixel positions (x_p, y_p) (arcsec), weights W_kp and the noiseless
reference image I0 (normalised by the flux of the whole pupil, I/N_ph),

    s_x,k = g_x,k Σ_p W_kp (x_p − c_x,k) I_p / S_k,   S_k = Σ_p W_kp I0_kp,
    c_x,k = Σ_p W_kp x_p I0_kp / S_k                   (the reference centroid),

and likewise along y. The denominator is frozen at its noiseless value (the paper's assumption
that the share of light of each subaperture is constant), so the centroids are linear in I:
s = M (I/N_ph), with M sparse, shape (2 n_sub, n_sub n_pix²), rows x-slopes then y-slopes,
columns in the C order of the image stack [subaperture, y, x]. M I0 = 0 by construction. The
optical gains g make the response to a known tilt unitary (Thomas et al. 2006); slopes are in
arcsec.

Noise (paper App. A): with ⟨n nᵀ⟩ = Σ_RON²/N_ph² 𝟙 for read-out noise and diag(I0)/N_ph for
photon noise, the centroid covariances are Σ_RON²/N_ph² M Mᵀ and M diag(I0) Mᵀ / N_ph. Both are
block diagonal (one 2 × 2 block per subaperture); :func:`covariance_blocks` returns the blocks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.ndimage import convolve

from ..estimation.sensitivity import diagonal_blocks
from ..units import FWHM_TO_SIGMA


def weighting(
    reference: np.ndarray, kind: str, pixel_scale_arcsec: float, fwhm_arcsec: float | None = None
) -> np.ndarray:
    """Weighting masks of the WCoG.

    Parameters
    ----------
    reference : numpy.ndarray
        Noiseless images, shape (n_sub, n_pix, n_pix).
    kind : {"image_gaussian", "image", "none"}
        Noiseless image convolved with a Gaussian of ``fwhm_arcsec``; the noiseless image; or
        uniform weights (plain CoG).
    pixel_scale_arcsec : float
        Detector pixel, arcsec.
    fwhm_arcsec : float, optional
        FWHM of the Gaussian for ``image_gaussian``.

    Returns
    -------
    numpy.ndarray
        Weights, shape of ``reference``, each subaperture's maximum scaled to 1.
    """
    ref = np.asarray(reference, dtype=float)
    if kind == "none":
        return np.ones_like(ref)
    if kind == "image":
        w = ref.copy()
    elif kind == "image_gaussian":
        if fwhm_arcsec is None:
            raise ValueError("image_gaussian weighting needs fwhm_arcsec")
        s = fwhm_arcsec * FWHM_TO_SIGMA / pixel_scale_arcsec  # pixels
        half = int(np.ceil(4 * s))
        u = np.arange(-half, half + 1)
        g = np.exp(-0.5 * (u / s) ** 2)
        g2 = np.outer(g, g)[None] / g.sum() ** 2
        w = convolve(ref, g2, mode="constant", cval=0.0)
    else:
        raise ValueError(f"unknown weighting kind '{kind}'")
    w = np.clip(w, 0.0, None)
    peak = w.max(axis=(1, 2), keepdims=True)
    return w / np.where(peak > 0, peak, 1.0)


@dataclass(frozen=True)
class Centroider:
    """A linear (W)CoG: the sparse matrix M and what it was built from.

    Attributes
    ----------
    matrix : scipy.sparse.csr_matrix
        M, shape (2 n_sub, n_sub n_pix²): slopes (arcsec) from images normalised by N_ph.
    reference_centroid : numpy.ndarray
        c_k, arcsec, shape (n_sub, 2) (x, y) of the weighted reference image.
    gains : numpy.ndarray
        Optical gains g_k, shape (n_sub, 2), applied in ``matrix``.
    """

    matrix: sp.csr_matrix
    reference_centroid: np.ndarray
    gains: np.ndarray

    @classmethod
    def from_coefficients(
        cls, mx: np.ndarray, my: np.ndarray, reference_centroid: np.ndarray, gains: np.ndarray
    ) -> Centroider:
        """Assemble M from its rows as images: mx, my of shape (n_sub, n_pix, n_pix) (arcsec per
        unit of I/N_ph; row k of M is non-zero on subaperture k's pixels only)."""
        n_sub, npx, _ = mx.shape
        npix2 = npx * npx
        # CSR directly: row k (x) and row n_sub + k (y) hold subaperture k's pixels, which are
        # the contiguous columns k npix2 … (k + 1) npix2 − 1, already sorted (a COO matrix of
        # 25 M entries at 40 m took 6 s to convert)
        cols = np.arange(n_sub * npix2, dtype=np.int32)
        M = sp.csr_matrix(
            (
                np.concatenate([mx.ravel(), my.ravel()]),
                np.concatenate([cols, cols]),
                np.arange(2 * n_sub + 1, dtype=np.int64) * npix2,
            ),
            shape=(2 * n_sub, n_sub * npix2),
        )
        M.eliminate_zeros()
        return cls(M, np.asarray(reference_centroid), np.asarray(gains, dtype=float))

    def coefficients(self, n_pixels: int) -> tuple[np.ndarray, np.ndarray]:
        """Rows of M as images, (mx, my), each (n_sub, n_pixels, n_pixels): the inverse of
        :meth:`from_coefficients`."""
        n, npix2 = self.n_subapertures, n_pixels * n_pixels
        dense = np.zeros((2 * n, npix2))
        M = self.matrix.tocoo()
        dense[M.row, M.col - (M.row % n) * npix2] = M.data
        return dense[:n].reshape(n, n_pixels, n_pixels), dense[n:].reshape(n, n_pixels, n_pixels)

    @property
    def n_subapertures(self) -> int:
        return int(self.gains.shape[0])

    def slopes(self, images: np.ndarray) -> np.ndarray:
        """Slopes (arcsec), shape (…, 2 n_sub), of images (…, n_sub, n_pix, n_pix) in I/N_ph."""
        flat = np.asarray(images).reshape(images.shape[:-3] + (-1,))
        return (self.matrix @ flat.reshape(-1, flat.shape[-1]).T).T.reshape(
            images.shape[:-3] + (-1,)
        )

    def slopes_nonlinear(
        self,
        images: np.ndarray,
        weights: np.ndarray,
        reference: np.ndarray,
        invalid: float = np.nan,
    ) -> np.ndarray:
        """The true (W)CoG of each frame: normalised by its own weighted flux Σ_p W_kp I_kp
        instead of the reference's S_k = Σ_p W_kp I0_kp, which the linear M freezes.

        With the same weights, reference centroid c_k and optical gains g_k as M,

            s_x,k = g_x,k (Σ_p W_kp x_p I_kp / Σ_p W_kp I_kp − c_x,k),

        and likewise along y; it equals M I × S_k / Σ_p W_kp I_kp.

        Parameters
        ----------
        images : numpy.ndarray
            Frames in I/N_ph (N_ph the photons on the pupil), shape (…, n_sub, n_pix, n_pix).
        weights : numpy.ndarray
            The weighting masks M was built with, shape (n_sub, n_pix, n_pix) (ones for CoG).
        reference : numpy.ndarray
            The noiseless images I0/N_ph M was built with, shape (n_sub, n_pix, n_pix).
        invalid : float
            Slope given to a subaperture whose measured weighted flux Σ W I is ≤ 0 (possible
            with read-out noise at faint flux), where the centroid is undefined: NaN (default,
            to count such frames) or e.g. 0 (what a real-time computer outputs for a rejected
            subaperture).

        Returns
        -------
        numpy.ndarray
            Slopes, arcsec, shape (…, 2 n_sub): x of every subaperture, then y.
        """
        lin = self.slopes(images)
        S = (weights * reference).sum(axis=(-1, -2))
        measured = (weights * images).sum(axis=(-1, -2))
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = np.where(measured > 0, S / measured, np.nan)
        s = lin * np.concatenate([factor, factor], axis=-1)
        if not np.isnan(invalid):
            bad = np.concatenate([measured <= 0, measured <= 0], axis=-1)
            s = np.where(bad, invalid, s)
        return s

    def with_gains(self, gains: np.ndarray) -> Centroider:
        """The same centroider with optical gains ``gains`` (n_sub, 2) replacing the current ones."""
        n = self.n_subapertures
        scale = np.concatenate([gains[:, 0] / self.gains[:, 0], gains[:, 1] / self.gains[:, 1]])
        assert scale.size == 2 * n
        return Centroider(sp.diags(scale) @ self.matrix, self.reference_centroid, np.array(gains))


def centroider(
    reference: np.ndarray,
    weights: np.ndarray,
    pixel_scale_arcsec: float,
    gains: np.ndarray | None = None,
) -> Centroider:
    """Build the centroiding matrix M.

    Parameters
    ----------
    reference : numpy.ndarray
        Noiseless images I0 / N_ph, shape (n_sub, n_pix, n_pix).
    weights : numpy.ndarray
        Weighting masks, same shape (ones for CoG).
    pixel_scale_arcsec : float
        Detector pixel, arcsec; pixel centres at (j − (n_pix − 1)/2) × pixel.
    gains : numpy.ndarray, optional
        Optical gains (n_sub, 2); default 1.

    Returns
    -------
    Centroider
    """
    ref = np.asarray(reference, dtype=float)
    w = np.asarray(weights, dtype=float)
    n_sub, npx, _ = ref.shape
    c = (np.arange(npx) - (npx - 1) / 2) * pixel_scale_arcsec
    X = np.broadcast_to(c[None, None, :], ref.shape)
    Y = np.broadcast_to(c[None, :, None], ref.shape)
    S = (w * ref).sum(axis=(1, 2))
    if np.any(S <= 0):
        raise ValueError(f"{int((S <= 0).sum())} subapertures have no weighted reference flux")
    cx = (w * ref * X).sum(axis=(1, 2)) / S
    cy = (w * ref * Y).sum(axis=(1, 2)) / S
    g = np.ones((n_sub, 2)) if gains is None else np.asarray(gains, dtype=float)
    mx = g[:, 0, None, None] * w * (X - cx[:, None, None]) / S[:, None, None]
    my = g[:, 1, None, None] * w * (Y - cy[:, None, None]) / S[:, None, None]
    return Centroider.from_coefficients(mx, my, np.stack([cx, cy], axis=1), g)


def covariance_blocks(cent: Centroider, reference: np.ndarray | None = None) -> np.ndarray:
    """Per-subaperture 2 × 2 blocks of M Mᵀ (reference None) or M diag(I0) Mᵀ.

    Multiply by Σ_RON²/N_ph² (read-out noise) or 1/N_ph (photon noise) to get centroid
    covariances in arcsec².

    Returns
    -------
    numpy.ndarray
        Shape (n_sub, 2, 2), arcsec² (per unit of the factor above); [k, 0, 0] is x, [k, 1, 1] y.
    """
    M = cent.matrix
    if reference is not None:
        M2 = M.multiply(np.asarray(reference, dtype=float).ravel()[None, :]).tocsr()
    else:
        M2 = M
    return diagonal_blocks(M2 @ M.T)


def per_frame_variance(
    cent: Centroider,
    weights: np.ndarray,
    reference: np.ndarray,
    n_photons: float,
    ron: float,
    image: np.ndarray | None = None,
    slope_mean: np.ndarray | None = None,
    slope_variance: np.ndarray | None = None,
) -> np.ndarray:
    """Slope variance of the per-frame (W)CoG to second order in the noise of its denominator.

    The per-frame estimator of subaperture k is s = g a/B with a = Σ_p W_p (x_p − c) I_p and
    B = Σ_p W_p I_p its own weighted flux (the linear M freezes B at the calibration's
    Σ_p W_p I0_p). About an expected image Ī (weighted flux B̄, noiseless slope s₀), with pixel
    noise of variance v_p = Ī_p/N + σ²/N² and third cumulant κ₃,p = Ī_p/N² (Poisson; the
    read-out noise is Gaussian), expanding 1/(B̄ + β) to second order,

        var(s) ≈ m (1 + 3 r) + 6 c² − 2 Σ_p M̄_p² W_p κ₃,p / B̄ + ⟨s₀²⟩ r − 2 ⟨s₀⟩ c,

    with M̄ = M Σ W I0 / B̄ the linear estimator about Ī, m = Σ_p M̄_p² v_p its variance,
    r = Σ_p W_p² v_p / B̄² the relative variance of the weighted flux and c = Σ_p M̄_p W_p v_p / B̄
    the covariance of slope and flux noise (the flux noise multiplies the slope s₀; over a
    loop's frames ⟨s₀⟩ ≈ 0 and ⟨s₀²⟩ is the residual's slope variance). Valid while r ≪ 1 (the
    neglected terms are O(r²)); as r nears 0.1 the ratio's heavy tail takes over (and the loop's
    estimator rejects B ≤ 0).

    Parameters
    ----------
    cent : Centroider
        The calibrated M (with its gains).
    weights : numpy.ndarray
        W, (n_sub, n_pix, n_pix).
    reference : numpy.ndarray
        The calibration's I0 / N_ph, (n_sub, n_pix, n_pix).
    n_photons : float
        N_ph, photons per frame on the pupil.
    ron : float
        Read-out noise, e⁻ per pixel.
    image : numpy.ndarray, optional
        Ī / N_ph, the expected image (default: ``reference``).
    slope_mean, slope_variance : numpy.ndarray, optional
        ⟨s₀⟩ (arcsec) and ⟨s₀²⟩ (arcsec²) per subaperture and axis, (n_sub, 2) (default 0).

    Returns
    -------
    numpy.ndarray
        var(s), arcsec², (n_sub, 2) (x, y).
    """
    n_sub = cent.n_subapertures
    I0 = np.asarray(reference, dtype=float).reshape(n_sub, -1)
    Ie = I0 if image is None else np.asarray(image, dtype=float).reshape(n_sub, -1)
    W = np.asarray(weights, dtype=float).reshape(n_sub, -1)
    v = Ie / n_photons + ron**2 / n_photons**2
    k3 = Ie / n_photons**2
    B = (W * Ie).sum(axis=1)
    r = (W**2 * v).sum(axis=1) / B**2
    scale = np.tile((W * I0).sum(axis=1) / B, 2)
    M = (sp.diags(scale) @ cent.matrix).tocsr()
    M2 = M.multiply(M).tocsr()
    mean = np.zeros((n_sub, 2)) if slope_mean is None else np.asarray(slope_mean)
    square = np.zeros((n_sub, 2)) if slope_variance is None else np.asarray(slope_variance)
    out = np.empty((n_sub, 2))
    for axis in range(2):
        rows = slice(axis * n_sub, (axis + 1) * n_sub)
        lin = M2[rows] @ v.ravel()
        c = (M[rows] @ (W * v).ravel()) / B
        skew = (M2[rows] @ (W * k3).ravel()) / B
        out[:, axis] = (
            lin * (1 + 3 * r) + 6 * c**2 - 2 * skew + square[:, axis] * r - 2 * mean[:, axis] * c
        )
    return out


def frozen_variance(
    cent: Centroider, image: np.ndarray, n_photons: float, ron: float
) -> np.ndarray:
    """Slope variance of the linear M (frozen denominator) applied to noisy frames of the
    expected image Ī (I/N_ph, (n_sub, n_pix, n_pix)): Σ_p M_p² (Ī_p/N + σ²/N²), arcsec²,
    (n_sub, 2); the model's own (diag of M C Mᵀ) when Ī = I0."""
    n_sub = cent.n_subapertures
    v = np.asarray(image, dtype=float).ravel() / n_photons + ron**2 / n_photons**2
    lin = cent.matrix.multiply(cent.matrix) @ v
    return np.stack([lin[:n_sub], lin[n_sub:]], axis=1)
