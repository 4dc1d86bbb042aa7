"""Appendix A validations: CoG photon-noise centroid variance of a single spot.

The paper (App. A; figures ``fig_SH_DL_test``, ``fig_SH_gauss_test`` and
``fig_SH_DL_conv_gauss_test``) checks its matrix noise model ⟨Ξ Ξᵀ⟩ = M diag(I0) Mᵀ / N_ph
(Eq. A.7) against a Monte Carlo of photon-noisy frames and against the closed forms of Thomas
et al. (2006), for one square subaperture (d = 0.5 m, λ = 589 nm). The model, the closed forms,
the Monte Carlo and where they depart from each other are :mod:`lgswfs.shack_hartmann.cog_theory`; this stage
evaluates them over the three studies and returns one dataset each:

- :func:`dl_fov_study`: a diffraction-limited spot (the lgswfs spot model) against its field of
  view W λ/d, theory 2 W / n_ph (Eq. A.8);
- :func:`gaussian_fwhm_study`: a Gaussian spot integrated over pixels (no diffraction) against
  its FWHM, theory π² / (2 ln 2) (N_T / N_samp)² / n_ph;
- :func:`dl_convolved_gaussian_study`: the diffraction-limited spot convolved with a Gaussian
  object against the object's FWHM, theory the sum of the two (App. B).

Variances are per axis, in rad² of phase difference across the subaperture; n_ph is the number
of photons detected in the subaperture's field of view per frame.

Random numbers: ``numpy.random.default_rng(seed).spawn(n_points)``, one generator per point of a
study, so a point's draws depend only on the seed and its index.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import xarray as xr

from ..lgs.guide_star import LaserGuideStar
from ..pipeline.variables import variable
from ..shack_hartmann.cog_theory import (
    SUBAPERTURE_DIAMETER,
    WAVELENGTH,
    cog_monte_carlo,
    gaussian_pixel_image,
    lambda_over_d_arcsec,
    model_variance,
    nonlinear_cog_factor,
    pixel_term,
    rad2_per_arcsec2,
    theory_diffraction_limited,
    theory_gaussian,
    variance_and_stderr,
)
from ..shack_hartmann.diffractive import ShackHartmann, spot_model

log = logging.getLogger(__name__)

MODEL = "linear_cog_photon_noise_M_diagI0_Mt"
PUPIL_SAMPLES_PER_LAMBDA_OVER_D = 16  # pupil samples per λ/d of field of view (see dl_fov_study)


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


_MC_VARIABLES = (
    "variance_mc",
    "variance_mc_stderr",
    "variance_mc_nonlinear",
    "variance_mc_nonlinear_stderr",
    "variance_model",
)
"""Per-point variances of the studies (:data:`lgswfs.pipeline.variables.CATALOGUE`), along x and y."""


def _dataset(
    coord: str,
    values: np.ndarray,
    points: Sequence[dict[str, np.ndarray | float]],
    theory: np.ndarray,
    extra: dict[str, np.ndarray],
    attrs: dict[str, object],
    **coord_attrs: str,
) -> xr.Dataset:
    """A study's dataset along ``coord`` (its ``values``; ``coord_attrs``: extra attributes of
    the coordinate), the theory's variance (``attrs["theory"]`` says which)."""
    data: dict[str, tuple] = {}
    for name in _MC_VARIABLES:
        data[name] = variable(
            name, (coord, "axis"), np.stack([np.asarray(p[name]) for p in points])
        )
    data["variance_theory"] = variable("variance_theory", coord, theory)
    data["variance_theory_pixelised"] = variable(
        "variance_theory_pixelised", coord, theory + attrs["pixel_term_rad2"]
    )
    data["flux_in_fov"] = variable(
        "flux_in_fov", coord, np.array([p["flux_in_fov"] for p in points])
    )
    for name, v in extra.items():
        data[name] = variable(name, coord, v)
    return xr.Dataset(
        data,
        coords={
            coord: variable(coord, coord, np.asarray(values, dtype=float), **coord_attrs),
            "axis": variable("axis", "axis", np.array(["x", "y"])),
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
        points,
        theory_diffraction_limited(w_used, n_photons),
        {
            "n_pixels": np.array(n_pix, dtype=np.int32),
            "pupil_samples": np.array(p_used, dtype=np.int32),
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
        points,
        theory_gaussian(fwhm, pixel_scale_arcsec, lod, n_photons),
        {},
        attrs,
        gaussian="spot",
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
    return _dataset("fwhm_arcsec", fwhm, points, theory, {}, attrs, gaussian="object")
