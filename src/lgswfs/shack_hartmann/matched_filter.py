"""Matched-filter centroiding of Shack-Hartmann images and the Cramér-Rao bound of the local tilt
(Gilles & Ellerbroek 2006, "Shack-Hartmann wavefront sensing with elongated sodium laser
beacons: centroiding versus matched filtering", Appl. Opt. 45, 6568).

For subaperture k, with its noiseless image I0 (per photon on the pupil, I/N_ph, n_pix² pixels),
the derivatives of that image with respect to the x and y tilt, G = [∂I/∂α_x, ∂I/∂α_y]
(per arcsec), and the pixel noise at the design flux N (photons on the pupil per frame) and RON σ
(e⁻), in units of I/N_ph,

    C = diag(I0 / N + σ² / N²)                    (photon + read-out noise, independent pixels),

the matched filter is the linear estimator of the tilt with the least variance under the
constraints M G = 𝟙 (unit response to tilt) and, optionally, M I0 = 0 (no response to the spot's
flux): with G' = [G, I0],

    M = first two rows of (G'ᵀ C⁻¹ G')⁻¹ G'ᵀ C⁻¹,     Cov = M C Mᵀ.

Without the flux constraint the covariance is (Gᵀ C⁻¹ G)⁻¹, the Cramér-Rao bound of the tilt in
the Gaussian approximation of Poisson + RON noise (variance N I0 + σ² per pixel, in photons): no
unbiased estimator of the tilt from these pixels does better. With it, the covariance is larger
by the part of the tilt's information that the flux shares (zero for a spot symmetric about its
centre). The estimator is linear, so it slots into the pipeline's centroiding matrix
(:class:`lgswfs.shack_hartmann.centroiding.Centroider`); its weights depend on the design flux: a matched filter
is optimal at one flux, and its noise at another flux is M C(N') Mᵀ.
"""

from __future__ import annotations

import numpy as np

from ..estimation.best_estimators import pixel_variances
from .calibration import tilt_phases
from .centroiding import Centroider
from .diffractive import SpotModel


def derivative_images(
    model: SpotModel, amplitude_arcsec: float = 0.05
) -> tuple[np.ndarray, np.ndarray]:
    """∂I/∂α_x and ∂I/∂α_y of every subaperture's image, by central differences of a tilt of
    ±``amplitude_arcsec`` through the diffractive model.

    Returns
    -------
    gx, gy : numpy.ndarray
        Per arcsec, in I/N_ph, shape (n_valid, n_pix, n_pix) each.
    """
    a = float(amplitude_arcsec)
    out = []
    for ax, ay in ((a, 0.0), (0.0, a)):
        plus = model.images(tilt_phases(model, ax, ay)).astype(float)
        minus = model.images(tilt_phases(model, -ax, -ay)).astype(float)
        out.append((plus - minus) / (2 * a))
    return out[0], out[1]


def _normal_matrices(
    reference: np.ndarray, gx: np.ndarray, gy: np.ndarray, variance: np.ndarray, flux: bool
) -> tuple[list[np.ndarray], np.ndarray, np.ndarray]:
    """The columns of G' (each (n_sub, n_pix²): ∂I/∂α_x, ∂I/∂α_y and, with ``flux``, I0), the
    weights C⁻¹ (n_sub, n_pix²) and G'ᵀ C⁻¹ G' (n_sub, k, k), column pair by column pair (at
    40 m a stacked G' and a three-operand einsum cost seconds of 100 MB temporaries)."""
    n = reference.shape[0]
    cols = [gx.reshape(n, -1), gy.reshape(n, -1)]
    if flux:
        cols.append(reference.reshape(n, -1))
    w = 1.0 / variance.reshape(n, -1)
    A = np.empty((n, len(cols), len(cols)))
    for a, ca in enumerate(cols):
        cw = ca * w
        for b in range(a, len(cols)):
            A[:, a, b] = A[:, b, a] = np.einsum("kp,kp->k", cw, cols[b])
    return cols, w, A


def matched_filter(
    reference: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    n_photons: float,
    ron_electrons: float,
    constrain_flux: bool = True,
) -> Centroider:
    """The matched filter of every subaperture at a design flux, as a centroiding matrix.

    Parameters
    ----------
    reference : numpy.ndarray
        Noiseless images I0/N_ph, shape (n_sub, n_pix, n_pix).
    gx, gy : numpy.ndarray
        Their derivatives with respect to the x and y tilt, per arcsec, same shape
        (:func:`derivative_images`).
    n_photons : float
        Design flux: photons on the pupil per frame (the images hold I/N_ph of it).
    ron_electrons : float
        Read-out noise per pixel, e⁻.
    constrain_flux : bool
        Also require no response to the spot's flux (M I0 = 0).

    Returns
    -------
    Centroider
        M (arcsec per unit of I/N_ph), unit response to tilt (gains 1), reference centroid 0:
        the slopes of an image I are M I, of the reference 0 (with the flux constraint).
    """
    ref = np.asarray(reference, dtype=float)
    var = pixel_variances(ref, n_photons, ron_electrons)
    cols, w, A = _normal_matrices(
        ref, np.asarray(gx, float), np.asarray(gy, float), var, constrain_flux
    )
    n, npx = ref.shape[0], ref.shape[1]
    # M' = A⁻¹ G'ᵀ C⁻¹, rows x and y: row a = (Σ_b (A⁻¹)_ab G'_b) C⁻¹
    Ainv = np.linalg.inv(A)
    mx, my = (
        (sum(Ainv[:, a, b, None] * c for b, c in enumerate(cols)) * w).reshape(n, npx, npx)
        for a in (0, 1)
    )
    return Centroider.from_coefficients(mx, my, np.zeros((n, 2)), np.ones((n, 2)))


def cramer_rao(
    reference: np.ndarray, gx: np.ndarray, gy: np.ndarray, n_photons: float, ron_electrons: float
) -> np.ndarray:
    """Cramér-Rao bound of each subaperture's tilt, (Gᵀ C⁻¹ G)⁻¹, arcsec², at N photons per
    frame and RON σ (Gaussian approximation of Poisson + RON noise).

    Returns
    -------
    numpy.ndarray
        Shape (n_sub, 2, 2).
    """
    ref = np.asarray(reference, dtype=float)
    var = pixel_variances(ref, n_photons, ron_electrons)
    A = _normal_matrices(ref, np.asarray(gx, float), np.asarray(gy, float), var, False)[2]
    return np.linalg.inv(A)


def tilt_information(
    reference: np.ndarray,
    gx: np.ndarray,
    gy: np.ndarray,
    n_photons: float | np.ndarray,
    ron_electrons: float,
) -> np.ndarray:
    """Gᵀ C⁻¹ G per subaperture, arcsec⁻²: the Fisher information of its tilt (the inverse of
    :func:`cramer_rao`), at one flux or several.

    Returns
    -------
    numpy.ndarray
        (n_sub, 2, 2) for a scalar ``n_photons``, (n_flux, n_sub, 2, 2) for an array of them.
        The per-pixel buffers are allocated once for all the fluxes (at 40 m a fresh 100 MB
        temporary costs more than the arithmetic on it).
    """
    ref = np.clip(np.asarray(reference, dtype=float), 0.0, None)
    n = ref.shape[0]
    ref = ref.reshape(n, -1)
    g = [np.asarray(gx, dtype=float).reshape(n, -1), np.asarray(gy, dtype=float).reshape(n, -1)]
    fluxes = np.atleast_1d(np.asarray(n_photons, dtype=float))
    if np.any(fluxes <= 0):
        raise ValueError(f"the flux must be positive, got {fluxes.min()} photons")
    out = np.empty((fluxes.size, n, 2, 2))
    w, gw = np.empty_like(ref), np.empty_like(ref)
    for f, n_ph in enumerate(fluxes):
        np.divide(ref, n_ph, out=w)  # w = 1 / (I0/N + σ²/N²), :func:`pixel_variances`
        w += (ron_electrons / n_ph) ** 2
        np.reciprocal(w, out=w)
        for a in (0, 1):
            np.multiply(g[a], w, out=gw)
            for b in range(a, 2):
                out[f, :, a, b] = out[f, :, b, a] = np.einsum("kp,kp->k", gw, g[b])
    return out[0] if np.ndim(n_photons) == 0 else out
