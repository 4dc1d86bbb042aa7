"""Centre-of-gravity photon noise of one subaperture: the matrix model, its closed forms and a
Monte Carlo of photon-noisy frames (paper App. A).

The paper's matrix noise model (App. A, Eq. A.7 = appeq:cog_cov) of the centroids Ξ is

    ⟨Ξ Ξᵀ⟩ = M diag(I0) Mᵀ / N_ph

(M the linear CoG matrix of :mod:`lgswfs.shack_hartmann.centroiding`, I0 the noiseless image per unit pupil
flux, N_ph the pupil flux in photons per frame). For one square subaperture it has the closed
forms of Thomas et al. (2006):

- a diffraction-limited spot in a field of view of W λ/d: σ² ≈ 2 W / n_ph (Eq. A.8 =
  eq:SH_DL_pn; :func:`theory_diffraction_limited`);
- a Gaussian spot of FWHM N_T pixels, N_samp pixels per λ/d:
  σ² = π² / (2 ln 2) (N_T / N_samp)² / n_ph (:func:`theory_gaussian`);
- the diffraction-limited spot convolved with a Gaussian object: the sum of the two (App. B).

Units. All variances are per axis, in rad² of phase difference across the subaperture: a
centroid α (arcsec) is the tilt 2π α / (λ/d) rad across d, so σ²[rad²] = (2π / (λ/d)″)²
σ²[arcsec²] (:func:`rad2_per_arcsec2`); the Monte Carlo and :func:`model_variance` return
arcsec². n_ph is the number of photons detected in the subaperture's field of view per frame.
The defaults are the paper's: d = 0.5 m, λ = 589 nm.

Estimators. The Monte Carlo (:func:`cog_monte_carlo`) draws Poisson frames k of mean
n_ph I0 / ΣI0 (exactly n_ph photons on average in the field) and applies

- the *linear* CoG of the model, s = M k / N_ph with N_ph = n_ph / ΣI0 (the pupil flux, so that
  k / N_ph is the frame in the units of I0); its denominator is the noiseless flux, frozen, as in
  :func:`lgswfs.shack_hartmann.centroiding.centroider`. The model is exact for it: E[var_mc] = variance_model;
- the *true* (nonlinear) CoG, Σ x k / Σ k − c, which divides by each frame's own flux K. It is
  s · n_ph / K exactly, and since given K the photons are K independent draws of the spot, its
  variance is the model's times n_ph E[1/K | K ≥ 1] (K ~ Poisson(n_ph)): 1.0102 at 100 photons
  (:func:`nonlinear_cog_factor`).

Where the formulas depart from the model (measured in the App. A studies, with the cause; see
``tests/test_appendix_a.py``):

- pixels: integrating over pixels of Δ adds Δ²/12 (Sheppard), π²/(3 N_samp²)/n_ph rad²
  (:func:`pixel_term`); the Gaussian formula is 9 % low at 2 pixels per FWHM;
- DL: 2W/n_ph is the large-W asymptote; the model exceeds it by ≈ (4/π² + π²/12)/n_ph (the
  flux outside the field, and pixels), 8 % at W = 8, 2 % at W = 30;
- crop: once the FWHM exceeds ≈ FoV/4 the field cuts the spot and the model and Monte Carlo
  fall below the formulas (by 2.6× at a 3″ FWHM in a 3″ field).

No optical gains are applied (plain CoG, unit gains). Sample variances have the standard error
√((m₄ − s⁴)/n) of the sample fourth central moment m₄ (:func:`variance_and_stderr`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import erf, gammaln, xlogy

from ..units import FWHM_TO_SIGMA, RAD_TO_ARCSEC
from .centroiding import centroider, covariance_blocks

WAVELENGTH = 589e-9  # m
SUBAPERTURE_DIAMETER = 0.5  # m
_MAX_CHUNK_ELEMENTS = 2**24  # Poisson draws per chunk (128 MB of int64)


def lambda_over_d_arcsec(
    wavelength: float = WAVELENGTH, diameter: float = SUBAPERTURE_DIAMETER
) -> float:
    """λ/d of a subaperture, arcsec (0.243″ for 589 nm and 0.5 m)."""
    return wavelength / diameter * RAD_TO_ARCSEC


def rad2_per_arcsec2(lambda_over_d: float) -> float:
    """Factor (2π / (λ/d))² converting a centroid variance (arcsec²) to rad² of phase difference
    across the subaperture; ``lambda_over_d`` in arcsec."""
    return (2 * np.pi / lambda_over_d) ** 2


def theory_diffraction_limited(fov_lambda_over_d: np.ndarray, n_photons: float) -> np.ndarray:
    """Thomas et al. (2006) CoG photon-noise variance of a diffraction-limited spot (paper Eq.
    A.7): 2 W / n_ph, rad², for a field of view of W λ/d (asymptotic in W)."""
    return 2.0 * np.asarray(fov_lambda_over_d, dtype=float) / n_photons


def theory_gaussian(
    fwhm_arcsec: np.ndarray, pixel_scale_arcsec: float, lambda_over_d: float, n_photons: float
) -> np.ndarray:
    """Thomas et al. (2006) CoG photon-noise variance of a Gaussian spot, rad²:
    π²/(2 ln 2) (N_T/N_samp)² / n_ph, N_T = FWHM/pixel, N_samp = (λ/d)/pixel (no field crop)."""
    n_t = np.asarray(fwhm_arcsec, dtype=float) / pixel_scale_arcsec
    n_samp = lambda_over_d / pixel_scale_arcsec
    return np.pi**2 / (2 * np.log(2)) * (n_t / n_samp) ** 2 / n_photons


def pixel_term(pixel_scale_arcsec: float, lambda_over_d: float, n_photons: float) -> float:
    """Variance added by integrating a smooth (or band-limited) spot over pixels of width Δ
    (Sheppard's correction Δ²/12), rad²: π²/(3 N_samp²) / n_ph. Not in the paper's formulas;
    exact for a sinc² spot (its spectrum ends below 1/Δ for Δ ≤ λ/(2d)) and, to exponentially small
    terms, for a Gaussian, before any field-of-view crop."""
    n_samp = lambda_over_d / pixel_scale_arcsec
    return float(np.pi**2 / (3 * n_samp**2) / n_photons)


def nonlinear_cog_factor(n_photons: float) -> float:
    """n E[1/K | K ≥ 1] for K ~ Poisson(n): variance of the true CoG (per-frame flux) over that
    of the linear CoG (frozen flux) under photon noise. ≈ 1 + 1/n + 2/n²; 1.0102 for n = 100."""
    k = np.arange(1, int(n_photons + 40 * np.sqrt(n_photons) + 50))
    p = np.exp(xlogy(k, n_photons) - gammaln(k + 1) - n_photons)  # Poisson pmf (scipy.stats')
    return float(n_photons * np.sum(p / k) / np.sum(p))


def gaussian_pixel_image(
    fwhm_arcsec: float,
    pixel_scale_arcsec: float,
    n_pixels: int,
    shift_arcsec: tuple[float, float] = (0.0, 0.0),
) -> np.ndarray:
    """A unit-flux circular Gaussian integrated over each pixel (erf differences), cropped.

    Parameters
    ----------
    fwhm_arcsec : float
        FWHM of the spot, arcsec.
    pixel_scale_arcsec : float
        Pixel size, arcsec; pixel centres at (j − (n_pixels − 1)/2) × pixel.
    n_pixels : int
        Pixels across the field of view.
    shift_arcsec : tuple of float
        (x, y) position of the spot centre, arcsec.

    Returns
    -------
    numpy.ndarray
        Shape (1, n_pixels, n_pixels), indexed [subaperture, y, x]; sums to the flux fraction in
        the field of view (the normalisation I / N_ph of :mod:`lgswfs.shack_hartmann.diffractive`).
    """
    c = (np.arange(n_pixels) - (n_pixels - 1) / 2) * pixel_scale_arcsec
    s = fwhm_arcsec * FWHM_TO_SIGMA * np.sqrt(2.0)

    def profile(shift: float) -> np.ndarray:
        return 0.5 * (
            erf((c + pixel_scale_arcsec / 2 - shift) / s)
            - erf((c - pixel_scale_arcsec / 2 - shift) / s)
        )

    return np.outer(profile(shift_arcsec[1]), profile(shift_arcsec[0]))[None]


@dataclass(frozen=True)
class CogSamples:
    """Per-frame centroids of a Monte Carlo, arcsec, shape (n_draws, 2) (x, y).

    Attributes
    ----------
    linear : numpy.ndarray
        Linear CoG M k / N_ph (noiseless denominator), relative to the reference centroid.
    nonlinear : numpy.ndarray
        True CoG Σ x k / Σ k − c (each frame's own flux; frames with no photon are dropped,
        probability e^{−n_ph}).
    flux : numpy.ndarray
        Photons detected per frame K, shape (n_draws,).
    """

    linear: np.ndarray
    nonlinear: np.ndarray
    flux: np.ndarray


def cog_monte_carlo(
    reference: np.ndarray,
    pixel_scale_arcsec: float,
    n_photons: float,
    n_draws: int,
    rng: np.random.Generator,
    chunk: int = 10_000,
) -> CogSamples:
    """Photon-noise Monte Carlo of the CoG of one subaperture.

    Parameters
    ----------
    reference : numpy.ndarray
        Noiseless image I0 (any normalisation), shape (1, n_pix, n_pix), non-negative.
    pixel_scale_arcsec : float
        Pixel, arcsec.
    n_photons : float
        Mean photons per frame in the field of view: frames are Poisson of n_ph I0 / ΣI0.
    n_draws : int
        Frames.
    rng : numpy.random.Generator
        Random generator.
    chunk : int
        Frames drawn at once (reduced so that a chunk holds at most 2²⁴ pixels).

    Returns
    -------
    CogSamples
        Centroids in arcsec. Counts are exact in float32 and each chunk's centroids are one
        float32 GEMM (relative rounding ~1e-6, far below the sampling error).
    """
    ref = np.asarray(reference, dtype=float)
    if ref.ndim != 3 or ref.shape[0] != 1:
        raise ValueError(f"one subaperture expected, shape (1, n_pix, n_pix), got {ref.shape}")
    n_pix2 = ref[0].size
    lam = (n_photons * ref / ref.sum()).ravel()
    cent = centroider(ref, np.ones_like(ref), pixel_scale_arcsec)
    n_ph_pupil = n_photons / ref.sum()  # N_ph: k / N_ph is the frame in the units of I0
    # one GEMM per chunk: columns x-slope, y-slope (M / N_ph) and the flux
    A = np.empty((n_pix2, 3), dtype=np.float32)
    A[:, :2] = (cent.matrix.toarray() / n_ph_pupil).T
    A[:, 2] = 1.0
    chunk = max(1, min(chunk, _MAX_CHUNK_ELEMENTS // n_pix2))
    lin = np.empty((n_draws, 2))
    flux = np.empty(n_draws)
    for s in range(0, n_draws, chunk):
        n = min(chunk, n_draws - s)
        frames = rng.poisson(lam, size=(n, n_pix2)).astype(np.float32)
        r = frames @ A
        lin[s : s + n] = r[:, :2]
        flux[s : s + n] = r[:, 2]
    ok = flux > 0
    nonlinear = lin[ok] * (n_photons / flux[ok, None])  # Σ(x − c)k/K = (M k/N_ph) n_ph / K
    return CogSamples(lin, nonlinear, flux)


def variance_and_stderr(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unbiased sample variance along axis 0 and its standard error √((m₄ − s⁴)/n)."""
    n = samples.shape[0]
    dev = samples - samples.mean(axis=0)
    var = (dev**2).sum(axis=0) / (n - 1)
    m4 = (dev**4).mean(axis=0)
    return var, np.sqrt(np.clip(m4 - var**2, 0.0, None) / n)


def model_variance(
    reference: np.ndarray, pixel_scale_arcsec: float, n_photons: float
) -> np.ndarray:
    """Diagonal of M diag(I0) Mᵀ / N_ph (x, y), arcsec², for n_ph photons in the field of view
    (N_ph = n_ph / ΣI0 with I0 per unit pupil flux)."""
    ref = np.asarray(reference, dtype=float)
    cent = centroider(ref, np.ones_like(ref), pixel_scale_arcsec)
    block = covariance_blocks(cent, ref)[0]
    return np.diag(block) / (n_photons / ref.sum())
