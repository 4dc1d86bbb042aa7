"""Appendix A validations: CoG photon-noise centroid variance of a single spot.

The paper (App. A, Eq. A.7 = appeq:cog_cov; figures ``fig_SH_DL_test``, ``fig_SH_gauss_test`` and
``fig_SH_DL_conv_gauss_test``) checks its matrix noise model

    ⟨Ξ Ξᵀ⟩ = M diag(I0) Mᵀ / N_ph

(M the linear CoG matrix of :mod:`lgswfs.centroiding`, I0 the noiseless image per unit pupil
flux) against a Monte Carlo of photon-noisy frames and against the closed forms of Thomas et al.
(2006), for one square subaperture (d = 0.5 m, λ = 589 nm):

- a diffraction-limited spot in a field of view of W λ/d: σ² ≈ 2 W / n_ph (Eq. A.8 = eq:SH_DL_pn);
- a Gaussian spot of FWHM N_T pixels, N_samp pixels per λ/d:
  σ² = π² / (2 ln 2) (N_T / N_samp)² / n_ph;
- the diffraction-limited spot convolved with a Gaussian object: the sum of the two (App. B).

All variances are per axis, in rad² of phase difference across the subaperture: a centroid α
(arcsec) is the tilt 2π α / (λ/d) rad across d, so σ²[rad²] = (2π / (λ/d)″)² σ²[arcsec²].
n_ph is the number of photons detected in the subaperture's field of view per frame.

Estimators. The Monte Carlo draws Poisson frames k of mean n_ph I0 / ΣI0 (exactly n_ph photons on
average in the field) and applies

- the *linear* CoG of the model, s = M k / N_ph with N_ph = n_ph / ΣI0 (the pupil flux, so that
  k / N_ph is the frame in the units of I0); its denominator is the noiseless flux, frozen, as in
  :func:`lgswfs.centroiding.centroider`. The model is exact for it: E[var_mc] = variance_model;
- the *true* (nonlinear) CoG, Σ x k / Σ k − c, which divides by each frame's own flux K. It is
  s · n_ph / K exactly, and since given K the photons are K independent draws of the spot, its
  variance is the model's times n_ph E[1/K | K ≥ 1] (K ~ Poisson(n_ph)): 1.0102 at 100 photons
  (:func:`nonlinear_cog_factor`).

Where the formulas depart from the model (measured, with the cause; see the tests):

- pixels: integrating over pixels of Δ adds Δ²/12 (Sheppard), π²/(3 N_samp²)/n_ph rad²
  (``variance_theory_pixelised``); the Gaussian formula is 9 % low at 2 pixels per FWHM;
- DL: 2W/n_ph is the large-W asymptote; the model exceeds it by ≈ (4/π² + π²/12)/n_ph (the
  flux outside the field, and pixels), 8 % at W = 8, 2 % at W = 30;
- crop: once the FWHM exceeds ≈ FoV/4 the field cuts the spot and the model and Monte Carlo
  fall below the formulas (by 2.6× at a 3″ FWHM in a 3″ field).

No optical gains are applied (plain CoG, unit gains). Sample variances have the standard error
√((m₄ − s⁴)/n) of the sample fourth central moment m₄.

Random numbers: ``numpy.random.default_rng(seed).spawn(n_points)``, one generator per point of a
study, so a point's draws depend only on the seed and its index.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import xarray as xr
from scipy.special import erf
from scipy.stats import poisson

from ..centroiding import centroider, covariance_blocks
from ..lgs import FWHM_TO_SIGMA, RAD_TO_ARCSEC, LaserGuideStar
from ..shack_hartmann import ShackHartmann, spot_model

log = logging.getLogger(__name__)

WAVELENGTH = 589e-9  # m
SUBAPERTURE_DIAMETER = 0.5  # m
MODEL = "linear_cog_photon_noise_M_diagI0_Mt"
PUPIL_SAMPLES_PER_LAMBDA_OVER_D = 16  # pupil samples per λ/d of field of view (see dl_fov_study)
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
    p = poisson.pmf(k, n_photons)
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
        the field of view (the normalisation I / N_ph of :mod:`lgswfs.shack_hartmann`).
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


def _study_point(
    reference: np.ndarray,
    pixel_scale_arcsec: float,
    lod: float,
    n_photons: float,
    n_draws: int,
    rng: np.random.Generator,
) -> dict[str, np.ndarray | float]:
    """Model and Monte Carlo (linear and nonlinear CoG) variances of one spot, rad²."""
    ref = np.clip(np.asarray(reference, dtype=float), 0.0, None)  # float32 FFT noise in the wings
    conv = rad2_per_arcsec2(lod)
    mc = cog_monte_carlo(ref, pixel_scale_arcsec, n_photons, n_draws, rng)
    var, err = variance_and_stderr(mc.linear)
    var_nl, err_nl = variance_and_stderr(mc.nonlinear)
    return {
        "variance_mc": var * conv,
        "variance_mc_stderr": err * conv,
        "variance_mc_nonlinear": var_nl * conv,
        "variance_mc_nonlinear_stderr": err_nl * conv,
        "variance_model": model_variance(ref, pixel_scale_arcsec, n_photons) * conv,
        "flux_in_fov": float(ref.sum()),
    }


_VAR_ATTRS = {
    "variance_mc": (
        "Monte Carlo variance of the linear CoG centroid (noiseless denominator, as the model), "
        "as phase difference across the subaperture"
    ),
    "variance_mc_stderr": "standard error of variance_mc, sqrt((m4 - var^2) / n_draws)",
    "variance_mc_nonlinear": (
        "Monte Carlo variance of the true CoG centroid (each frame divided by its own flux), as "
        "phase difference across the subaperture"
    ),
    "variance_mc_nonlinear_stderr": "standard error of variance_mc_nonlinear",
    "variance_model": (
        "matrix model M diag(I0) M^T / N_ph (paper Eq. A.7), as phase difference across the "
        "subaperture"
    ),
}


def _dataset(
    coord: str,
    values: np.ndarray,
    coord_attrs: dict[str, str],
    points: Sequence[dict[str, np.ndarray | float]],
    theory: np.ndarray,
    theory_long_name: str,
    extra: dict[str, tuple[np.ndarray, dict[str, str]]],
    attrs: dict[str, object],
) -> xr.Dataset:
    data: dict[str, tuple] = {}
    for name, long_name in _VAR_ATTRS.items():
        data[name] = (
            (coord, "axis"),
            np.stack([np.asarray(p[name]) for p in points]),
            {"units": "rad2", "long_name": long_name},
        )
    data["variance_theory"] = (coord, theory, {"units": "rad2", "long_name": theory_long_name})
    data["variance_theory_pixelised"] = (
        coord,
        theory + attrs["pixel_term_rad2"],
        {
            "units": "rad2",
            "long_name": "variance_theory plus the pixel-integration term pi^2/(3 N_samp^2)/n_ph "
            "(Sheppard's Delta^2/12, not in the paper's formula)",
        },
    )
    data["flux_in_fov"] = (
        coord,
        np.array([p["flux_in_fov"] for p in points]),
        {"units": "1", "long_name": "fraction of the spot's flux inside the field of view"},
    )
    for name, (v, a) in extra.items():
        data[name] = (coord, v, a)
    return xr.Dataset(
        data,
        coords={
            coord: (coord, np.asarray(values, dtype=float), coord_attrs),
            "axis": ("axis", np.array(["x", "y"]), {"units": "1", "long_name": "centroid axis"}),
        },
        attrs=attrs,
    )


def _common_attrs(
    n_photons: float,
    n_draws: int,
    seed: int,
    pixel_scale_arcsec: float,
    lod: float,
    wavelength: float,
    diameter: float,
) -> dict[str, object]:
    return {
        "n_photons": float(n_photons),
        "n_photons_meaning": "mean photons per frame detected in the subaperture's field of view",
        "n_draws": int(n_draws),
        "seed": int(seed),
        "pixel_scale_arcsec": float(pixel_scale_arcsec),
        "lambda_over_d_arcsec": float(lod),
        "pixels_per_lambda_over_d": float(lod / pixel_scale_arcsec),
        "wavelength_m": float(wavelength),
        "subaperture_diameter_m": float(diameter),
        "rad2_per_arcsec2": rad2_per_arcsec2(lod),
        "pixel_term_rad2": pixel_term(pixel_scale_arcsec, lod, n_photons),
        "nonlinear_cog_factor": nonlinear_cog_factor(n_photons),
        "centroiding": "CoG (uniform weights), unit gains, photon noise only",
        "model": MODEL,
    }


def _rngs(seed: int, n: int) -> list[np.random.Generator]:
    return np.random.default_rng(seed).spawn(n)


def _square_subaperture(
    pixel_scale_arcsec: float,
    fov_arcsec: float,
    wavelength: float,
    diameter: float,
    pupil_samples: int,
) -> ShackHartmann:
    return ShackHartmann(
        diameter=diameter,
        n_subapertures=1,
        pixel_scale_arcsec=pixel_scale_arcsec,
        fov_arcsec=fov_arcsec,
        wavelength=wavelength,
        pupil_samples=pupil_samples,
        square_pupil=True,
    )


def default_pupil_samples(fov_lambda_over_d: float) -> int:
    """Pupil samples across the subaperture for a field of W λ/d: 16 ⌈W⌉ (at least 32).

    The sampled pupil's PSF is the Dirichlet kernel sin²(πu)/(P² sin²(πu/P)), periodic in P λ/d,
    which exceeds sinc²(u) by (πu/P)²/sin²(πu/P). P ≥ W + 4 keeps the next period out of the field,
    but the CoG variance weights the wings by u² (each λ/d of wing adds about the same), so the
    excess must be small across the whole field: the model variance is 29 % (W = 30, P = 34),
    6 % (P = 2W), 1.6 % (P = 4W), 0.3 % (P = 8W) above its P → ∞ limit; 16 W is within 0.1 %.
    """
    return max(32, PUPIL_SAMPLES_PER_LAMBDA_OVER_D * int(np.ceil(fov_lambda_over_d)))


def dl_fov_study(
    fov_lambda_over_d: Sequence[float] | np.ndarray,
    n_photons: float = 100,
    n_draws: int = 100_000,
    seed: int = 0,
    pixels_per_lambda_over_d: float = 2,
    wavelength: float = WAVELENGTH,
    subaperture_diameter: float = SUBAPERTURE_DIAMETER,
    pupil_samples: int | None = None,
) -> xr.Dataset:
    """``fig_SH_DL_test``: CoG photon-noise variance of a diffraction-limited spot vs field of view.

    Parameters
    ----------
    fov_lambda_over_d : array_like
        Fields of view W, λ/d, shape (n,); each is rounded to a whole number of pixels and the
        coordinate holds the field actually used.
    n_photons : float
        Mean photons per frame in the field of view.
    n_draws : int
        Monte Carlo frames per point.
    seed : int
        Seed of ``numpy.random.default_rng``.
    pixels_per_lambda_over_d : float
        N_samp (2: Nyquist).
    wavelength : float
        m.
    subaperture_diameter : float
        Side d of the square subaperture, m.
    pupil_samples : int, optional
        Pupil samples P across the subaperture; default :func:`default_pupil_samples` per point.

    Returns
    -------
    xarray.Dataset
        Dimensions ``fov_lambda_over_d`` (n), ``axis`` (x, y); variances in rad².
    """
    lod = lambda_over_d_arcsec(wavelength, subaperture_diameter)
    pixel = lod / pixels_per_lambda_over_d
    w_req = np.atleast_1d(np.asarray(fov_lambda_over_d, dtype=float))
    rngs = _rngs(seed, w_req.size)
    points, w_used, n_pix, p_used = [], [], [], []
    for w, rng in zip(w_req, rngs, strict=True):
        p = pupil_samples or default_pupil_samples(w)
        sh = _square_subaperture(pixel, w * lod, wavelength, subaperture_diameter, p)
        ref = spot_model(sh, None).images()
        points.append(_study_point(ref, pixel, lod, n_photons, n_draws, rng))
        w_used.append(sh.n_pixels / pixels_per_lambda_over_d)
        n_pix.append(sh.n_pixels)
        p_used.append(p)
        log.info("DL spot, W = %.1f λ/d (%d px, P = %d): done", w_used[-1], sh.n_pixels, p)
    w_used = np.array(w_used)
    attrs = _common_attrs(n_photons, n_draws, seed, pixel, lod, wavelength, subaperture_diameter)
    attrs.update(
        {
            "study": "fig_SH_DL_test",
            "spot": "diffraction-limited, square subaperture, flat wavefront (lgswfs spot model)",
            "theory": "2 W / n_ph (Thomas et al. 2006; paper Eq. A.8)",
        }
    )
    return _dataset(
        "fov_lambda_over_d",
        w_used,
        {"units": "lambda/d", "long_name": "field of view of the subaperture W"},
        points,
        theory_diffraction_limited(w_used, n_photons),
        "Thomas et al. (2006) diffraction-limited CoG photon-noise variance 2 W / n_ph",
        {
            "n_pixels": (
                np.array(n_pix, dtype=np.int32),
                {"units": "1", "long_name": "detector pixels across the field of view"},
            ),
            "pupil_samples": (
                np.array(p_used, dtype=np.int32),
                {"units": "1", "long_name": "pupil samples across the subaperture (spot model)"},
            ),
        },
        attrs,
    )


def gaussian_fwhm_study(
    fwhm_arcsec: Sequence[float] | np.ndarray,
    fov_arcsec: float = 3.0,
    pixel_scale_arcsec: float = 0.12,
    n_photons: float = 100,
    n_draws: int = 100_000,
    seed: int = 0,
    wavelength: float = WAVELENGTH,
    subaperture_diameter: float = SUBAPERTURE_DIAMETER,
) -> xr.Dataset:
    """``fig_SH_gauss_test``: CoG photon-noise variance of a pure Gaussian spot vs its FWHM.

    The image is the Gaussian integrated over pixels (:func:`gaussian_pixel_image`), cropped to
    the field of view: no diffraction. The model and the Monte Carlo include the crop, the
    theory does not (it departs once the FWHM is a sizeable fraction of the field).

    Parameters
    ----------
    fwhm_arcsec : array_like
        Spot FWHM, arcsec, shape (n,).
    fov_arcsec : float
        Field of view, arcsec (rounded to whole pixels).
    pixel_scale_arcsec : float
        Pixel, arcsec.
    n_photons, n_draws, seed, wavelength, subaperture_diameter
        As :func:`dl_fov_study`; λ/d only sets N_samp and the conversion to rad².

    Returns
    -------
    xarray.Dataset
        Dimensions ``fwhm_arcsec`` (n), ``axis`` (x, y); variances in rad².
    """
    lod = lambda_over_d_arcsec(wavelength, subaperture_diameter)
    fwhm = np.atleast_1d(np.asarray(fwhm_arcsec, dtype=float))
    n_pix = max(int(round(fov_arcsec / pixel_scale_arcsec)), 1)
    rngs = _rngs(seed, fwhm.size)
    points = [
        _study_point(
            gaussian_pixel_image(f, pixel_scale_arcsec, n_pix),
            pixel_scale_arcsec,
            lod,
            n_photons,
            n_draws,
            rng,
        )
        for f, rng in zip(fwhm, rngs, strict=True)
    ]
    attrs = _common_attrs(
        n_photons, n_draws, seed, pixel_scale_arcsec, lod, wavelength, subaperture_diameter
    )
    attrs.update(
        {
            "study": "fig_SH_gauss_test",
            "spot": "circular Gaussian integrated over pixels (erf), no diffraction",
            "fov_arcsec": n_pix * pixel_scale_arcsec,
            "n_pixels": n_pix,
            "theory": "pi^2/(2 ln 2) (N_T/N_samp)^2 / n_ph (Thomas et al. 2006; paper App. A)",
        }
    )
    return _dataset(
        "fwhm_arcsec",
        fwhm,
        {"units": "arcsec", "long_name": "FWHM of the Gaussian spot"},
        points,
        theory_gaussian(fwhm, pixel_scale_arcsec, lod, n_photons),
        "Thomas et al. (2006) Gaussian-spot CoG photon-noise variance "
        "pi^2/(2 ln 2) (N_T/N_samp)^2 / n_ph",
        {},
        attrs,
    )


def dl_convolved_gaussian_study(
    fwhm_arcsec: Sequence[float] | np.ndarray,
    fov_lambda_over_d: float = 15,
    pixel_scale_arcsec: float = 0.12,
    n_photons: float = 100,
    n_draws: int = 100_000,
    seed: int = 0,
    wavelength: float = WAVELENGTH,
    subaperture_diameter: float = SUBAPERTURE_DIAMETER,
    pupil_samples: int | None = None,
) -> xr.Dataset:
    """``fig_SH_DL_conv_gauss_test``: diffraction-limited spot ⊗ Gaussian object vs object FWHM.

    The image is the lgswfs spot model of one square subaperture with the kernel
    :meth:`LaserGuideStar.gaussian_spot`. Theory (paper App. B): the CoG variances of the two
    add, 2 W / n_ph + π²/(2 ln 2) (N_T/N_samp)² / n_ph, W the field actually used.

    Parameters
    ----------
    fwhm_arcsec : array_like
        FWHM of the Gaussian object, arcsec, shape (n,).
    fov_lambda_over_d : float
        Field of view, λ/d (rounded to whole pixels).
    pixel_scale_arcsec : float
        Pixel, arcsec.
    n_photons, n_draws, seed, wavelength, subaperture_diameter
        As :func:`dl_fov_study`.
    pupil_samples : int, optional
        Default :func:`default_pupil_samples` of the field.

    Returns
    -------
    xarray.Dataset
        Dimensions ``fwhm_arcsec`` (n), ``axis`` (x, y); variances in rad².
    """
    lod = lambda_over_d_arcsec(wavelength, subaperture_diameter)
    fwhm = np.atleast_1d(np.asarray(fwhm_arcsec, dtype=float))
    p = pupil_samples or default_pupil_samples(fov_lambda_over_d)
    sh = _square_subaperture(
        pixel_scale_arcsec, fov_lambda_over_d * lod, wavelength, subaperture_diameter, p
    )
    w_used = sh.n_pixels * pixel_scale_arcsec / lod
    rngs = _rngs(seed, fwhm.size)
    points = []
    for f, rng in zip(fwhm, rngs, strict=True):
        ref = spot_model(sh, LaserGuideStar.gaussian_spot(f)).images()
        points.append(_study_point(ref, pixel_scale_arcsec, lod, n_photons, n_draws, rng))
    theory = theory_diffraction_limited(w_used, n_photons) + theory_gaussian(
        fwhm, pixel_scale_arcsec, lod, n_photons
    )
    attrs = _common_attrs(
        n_photons, n_draws, seed, pixel_scale_arcsec, lod, wavelength, subaperture_diameter
    )
    attrs.update(
        {
            "study": "fig_SH_DL_conv_gauss_test",
            "spot": "diffraction-limited square subaperture convolved with a Gaussian object "
            "(lgswfs spot model)",
            "fov_lambda_over_d": float(w_used),
            "fov_arcsec": sh.n_pixels * pixel_scale_arcsec,
            "n_pixels": sh.n_pixels,
            "pupil_samples": p,
            "theory": "2 W / n_ph + pi^2/(2 ln 2) (N_T/N_samp)^2 / n_ph (paper App. B)",
        }
    )
    return _dataset(
        "fwhm_arcsec",
        fwhm,
        {"units": "arcsec", "long_name": "FWHM of the Gaussian object"},
        points,
        theory,
        "sum of the diffraction-limited and Gaussian CoG photon-noise variances (paper App. B)",
        {},
        attrs,
    )
