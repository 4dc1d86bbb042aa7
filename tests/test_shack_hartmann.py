"""Diffractive Shack-Hartmann images: sinc² PSF, Gaussian spots, sign of tilts, flux, no wrapping."""

import numpy as np
import pytest
from conftest import top_hat_lgs
from scipy.special import erf, sici

from lgswfs.lgs.guide_star import LaserGuideStar
from lgswfs.shack_hartmann.calibration import tilt_phases
from lgswfs.shack_hartmann.centroiding import centroider
from lgswfs.shack_hartmann.diffractive import ShackHartmann, detector_frame, spot_model
from lgswfs.units import FWHM_TO_SIGMA

WL = 589e-9


def pixel_integrated_gaussian(centres: np.ndarray, pixel: float, sigma: float, shift: float = 0.0):
    """1-D integral of a unit Gaussian over each pixel."""
    a = (centres - pixel / 2 - shift) / (np.sqrt(2) * sigma)
    b = (centres + pixel / 2 - shift) / (np.sqrt(2) * sigma)
    return 0.5 * (erf(b) - erf(a))


def sinc2_pixel_integral(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """∫_a^b sinc²(x) dx (x in λ/d), closed form with the sine integral Si."""

    def primitive(x):
        x = np.asarray(x, dtype=float)
        safe = np.where(x == 0, 1.0, x)
        return np.where(
            x == 0,
            0.0,
            -(np.sin(np.pi * x) ** 2) / (np.pi**2 * safe) + sici(2 * np.pi * x)[0] / np.pi,
        )

    return primitive(b) - primitive(a)


def test_flat_wavefront_psf_is_sinc_squared():
    """A square subaperture: the pixel-integrated PSF is ∫∫ sinc²(x d/λ) sinc²(y d/λ) over each
    pixel. The residual is the pupil's sampling (p points across): it falls as 1/p²."""
    d = 0.5
    lod = WL / d * 206264.80624709636
    errors = []
    for p in (32, 64):
        sh = ShackHartmann(d, 1, lod / 2, 8 * lod, WL, pupil_samples=p, square_pupil=True)
        img = spot_model(sh).images()[0]
        c = sh.pixel_coordinates() / lod
        prof = sinc2_pixel_integral(c - 0.25, c + 0.25)
        ref = np.outer(prof, prof)
        errors.append(np.abs(img - ref).max() / ref.max())
    assert errors[0] < 1e-3
    assert errors[1] < errors[0] / 3


def test_gaussian_object_through_a_large_subaperture_is_the_pixelised_gaussian():
    """With λ/d ≪ FWHM the image is the object: checks the kernel convolution, the crop and the
    pixel integration against erf integrals."""
    sh = ShackHartmann(8.0, 1, 0.1, 4.0, WL, pupil_samples=8, square_pupil=True)  # λ/d = 0.015″
    fwhm = 0.8
    img = spot_model(sh, LaserGuideStar.gaussian_spot(fwhm)).images()[0]
    p = pixel_integrated_gaussian(sh.pixel_coordinates(), 0.1, fwhm * FWHM_TO_SIGMA)
    assert np.abs(img - np.outer(p, p)).max() < 2e-3 * img.max()


@pytest.mark.parametrize(("ax", "ay"), [(0.2, 0.0), (0.0, 0.2), (-0.15, 0.1)])
def test_positive_tilt_moves_the_spot_positively(ax, ay):
    """Sign convention: the phase 2π(α_x x + α_y y)/λ moves the spot by (+α_x, +α_y)."""
    sh = ShackHartmann(8.0, 16, 0.1, 3.0, WL, pupil_samples=16)
    model = spot_model(sh)
    ref = model.images()
    cent = centroider(ref, np.ones_like(ref), 0.1)
    s = cent.slopes(model.images(tilt_phases(model, ax, ay)))
    n = model.n_valid
    assert s[:n].mean() == pytest.approx(ax, abs=0.1 * abs(ax) + 2e-3)
    assert s[n:].mean() == pytest.approx(ay, abs=0.1 * abs(ay) + 2e-3)


def test_flux_is_conserved_and_cropping_reported():
    """Images sum to the illuminated share minus what falls outside the field of view."""
    lgs = top_hat_lgs(16.0)
    wide = spot_model(ShackHartmann(16.0, 8, 0.5, 20.0, WL), lgs)
    img, cropped = wide.images(return_cropped=True)
    assert cropped.max() < 1e-4
    assert img.sum() == pytest.approx(1.0, abs=1e-4)
    narrow = spot_model(ShackHartmann(16.0, 8, 0.5, 3.0, WL), lgs)
    img_n, cropped_n = narrow.images(return_cropped=True)
    np.testing.assert_allclose(
        img_n.sum(axis=(1, 2)), img.sum(axis=(1, 2)) * (1 - cropped_n), rtol=1e-4
    )
    # far from the launcher (at −y) the 16 m streak is ≈8″ long: most of it is cropped by 3″
    far = np.argmax(narrow.centres[1])
    assert cropped_n[far] > 0.3


def test_focal_grid_never_wraps_light_into_the_field():
    """Doubling the focal grid changes nothing inside the field of view (to float32 rounding)."""
    sh = ShackHartmann(16.0, 8, 0.5, 4.0, WL)
    lgs = top_hat_lgs(16.0, position_angle_deg=0.0)
    a = spot_model(sh, lgs)
    b = type(a)(
        sh,
        lgs,
        n_focal=2 * a.n_focal + (a.n_focal % 2),
        psf_samples=a.psf_samples,
        reach_arcsec=a.reach_arcsec,
    )
    np.testing.assert_allclose(a.images(), b.images(), atol=1e-5 * a.images().max())


def test_detector_noise_statistics():
    rng = np.random.default_rng(0)
    expected = np.full(200_000, 3.0)
    frame = detector_frame(expected, 2.0, rng)
    n = frame.size
    assert abs(frame.mean() - 3.0) < 4 * np.sqrt(7.0 / n)
    assert frame.var() == pytest.approx(3.0 + 4.0, rel=4 * np.sqrt(2 / n) * 1.2)


def test_a_vignetted_subaperture_measures_the_mean_gradient_of_its_lit_part():
    """An annular pupil (ε = 0.45, 1 m subapertures): a subaperture the obstruction cuts gets
    the light of its lit part only, and its centre of gravity under a focus phase is the mean
    phase gradient over that part (the CoG of a diffraction image is λ/2π ⟨∇φ⟩ over the lit
    pupil, exactly for an unbounded image), not over the square. To 2 %: the light the model
    leaves out is the PSF's wings beyond its computed period (128 samples across: 15.5″),
    most for the narrowest lit parts (their PSF is widest); the square's mean is 14-18 % off."""
    from lgswfs.optics.aperture import circular

    sh = ShackHartmann(
        8.0,
        8,
        0.06,
        16.0,
        WL,
        pupil_samples=128,
        valid_threshold=0.2,
        aperture=circular(8.0, 0.45),
    )
    model = spot_model(sh)
    v = sh.valid()
    ill = sh.illumination()[v]
    flat = model.images()
    full = np.flatnonzero(ill > 1 - 1e-9)
    share = flat.sum(axis=(1, 2)) / flat[full].sum(axis=(1, 2)).mean()
    np.testing.assert_allclose(share, ill, rtol=0.02)
    x, y = sh.pupil_grid.meshgrid()
    a = 0.4  # rad m⁻²: φ = a r²
    img = model.images(sh.subaperture_phases(a * (x**2 + y**2)))
    s = centroider(flat, np.ones_like(flat), sh.pixel_scale_arcsec).slopes(img)
    n = model.n_valid
    measured = np.stack([s[:n], s[n:]], axis=1)
    lit = sh._split(sh.pupil_mask())[v]
    xs, ys = sh._split(x)[v], sh._split(y)[v]
    to_arcsec = 2 * a * WL / (2 * np.pi) * 206264.80624709636
    mean_lit = to_arcsec * np.stack([(xs * lit).sum((1, 2)), (ys * lit).sum((1, 2))], 1)
    mean_lit /= lit.sum((1, 2))[:, None]
    mean_square = to_arcsec * np.stack([xs.mean((1, 2)), ys.mean((1, 2))], 1)
    cut = ill < 0.5
    assert cut.sum() >= 4
    np.testing.assert_allclose(measured, mean_lit, rtol=0.02)
    off = np.abs(mean_square[cut] / mean_lit[cut] - 1)
    assert off.min() > 0.1
