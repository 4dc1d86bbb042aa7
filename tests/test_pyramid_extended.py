"""Exact extended-source pyramid (mutual-intensity sum) against the brute-force diffractive
reference (`pyramid_lgs.reference_frame`), its own push-pull, the point-source sum, flux, the
truncation of the offsets, symmetry and the sign of a tilt."""

import numpy as np
import pytest

from lgswfs.lgs.guide_star import LaserGuideStar
from lgswfs.optics.zernike import zernike
from lgswfs.pyramid.diffractive import Pyramid, pupil_images, pyramid_model
from lgswfs.pyramid.extended_source import (
    ExtendedSourcePyramid,
    choose_method,
    coherence_radius,
    extended_source_pyramid,
    point_sum_pyramid,
    required_pupil_samples,
)
from lgswfs.pyramid.reference import lgs_signal, reference_frame, scaled_lgs

WL = 589e-9
D_TEL = 2.0
N = 8


def smooth_phase(npup: int, rms: float, seed: int) -> np.ndarray:
    """A smooth random wavefront: a few low spatial frequencies, ``rms`` rad."""
    rng = np.random.default_rng(seed)
    j = (np.arange(npup) + 0.5) / npup
    x, y = np.meshgrid(j, j)
    ph = sum(
        rng.normal() * np.cos(2 * np.pi * (p * x + q * y) + rng.uniform(0, 2 * np.pi))
        for p in range(-2, 3)
        for q in range(0, 3)
    )
    return rms * ph / ph.std()


def probe_modes(model) -> np.ndarray:
    """Tip, tilt, focus and three cosines (1 rad RMS, piston-free on the pupil)."""
    x, y = model.sensor.pupil_grid.meshgrid()
    mask = model.sensor.pupil_mask()
    maps = [zernike(j, x, y, D_TEL / 2) * mask for j in (2, 3, 4)]
    for p, q in ((1, 2), (3, 1), (2, 4)):
        maps.append(np.cos(2 * np.pi * (p * x + q * y) / D_TEL) * mask)
    m = np.stack(maps)
    m -= (m.sum(axis=(1, 2)) / mask.sum())[:, None, None] * mask
    return m / np.sqrt((m**2).sum(axis=(1, 2)) / mask.sum())[:, None, None]


@pytest.fixture(scope="module")
def elongated():
    """A side-launched, elongated 6 λ/D source on a 2 m, 8 × 8 pyramid (the reference fits)."""
    lgs = scaled_lgs(D_TEL, WL, 6.0)
    ps = required_pupil_samples(D_TEL, N, WL, lgs)
    model = pyramid_model(Pyramid(D_TEL, N, WL, 0.0, pupil_samples=ps), workers=1)
    return model, lgs


def test_frame_matches_the_brute_force_reference(elongated):
    """Aberrated wavefront, elongated source: the frame equals the incoherent sum over slices and
    beam samples to ≤ 1e-3 of its largest pixel (measured 1e-5; the reference's beam is a 0.5 λ/D
    grid truncated at 4σ, this one a continuous Gaussian)."""
    model, lgs = elongated
    ex = ExtendedSourcePyramid(model, lgs)
    ph = smooth_phase(model.sensor.n_pupil, 0.8, 1)
    for wf in (None, ph):
        ref = reference_frame(model, lgs, wf)
        np.testing.assert_allclose(ex.frame(wf), ref, rtol=0, atol=1e-3 * ref.max())


@pytest.mark.slow
def test_jacobian_matches_reference_push_pull(elongated):
    """IM columns: exact Jacobian against the brute-force reference's push-pull (± 0.01 rad), to
    ≤ 2e-3 of each column's largest element (measured 3e-4; the O(a²) push-pull error and the
    beam sampling of the reference), and against its own push-pull to 2e-4."""
    model, lgs = elongated
    ex = ExtendedSourcePyramid(model, lgs)
    modes = probe_modes(model)
    D = ex.jacobian(modes)
    a = 0.01
    f0 = reference_frame(model, lgs)
    for i in (0, 2, 4):
        plus = lgs_signal(model, reference_frame(model, lgs, a * modes[i]), f0)
        minus = lgs_signal(model, reference_frame(model, lgs, -a * modes[i]), f0)
        col = (plus - minus) / (2 * a)
        np.testing.assert_allclose(D[:, i], col, rtol=0, atol=2e-3 * np.abs(col).max())
        own = (ex.signal(ex.frame(a * modes[i])) - ex.signal(ex.frame(-a * modes[i]))) / (2 * a)
        np.testing.assert_allclose(D[:, i], own, rtol=0, atol=2e-4 * np.abs(own).max())


def test_truncation_converges(elongated):
    """The error of dropping offsets with C(Δ) < tol falls with tol (a few 1e-4 of the peak at
    tol = 1e-2, < 1e-5 at 1e-4)."""
    model, lgs = elongated
    ph = smooth_phase(model.sensor.n_pupil, 0.5, 2)
    exact = ExtendedSourcePyramid(model, lgs, tolerance=1e-8).frame(ph)
    errors = [
        np.abs(ExtendedSourcePyramid(model, lgs, tolerance=t).frame(ph) - exact).max() / exact.max()
        for t in (1e-2, 1e-3, 1e-4)
    ]
    assert errors[0] > errors[1] > errors[2]
    assert errors[0] < 5e-3 and errors[2] < 1e-5


def test_stored_and_recomputed_fields_agree(elongated):
    model, lgs = elongated
    ph = smooth_phase(model.sensor.n_pupil, 0.5, 3)
    a = ExtendedSourcePyramid(model, lgs, store_fields=True)
    b = ExtendedSourcePyramid(model, lgs, store_fields=False)
    np.testing.assert_allclose(a.frame(ph), b.frame(ph), rtol=0, atol=1e-5 * a.frame(ph).max())
    modes = probe_modes(model)[:2]
    np.testing.assert_allclose(a.jacobian(modes), b.jacobian(modes), rtol=1e-4, atol=1e-7)


def test_flux_is_conserved(elongated):
    """Padding 2: the four images tile the grid, every frame sums to 1 (only Δ = 0 carries flux:
    Σ_u g_Δ(u) = δ_Δ0 because |mask| = 1)."""
    model, lgs = elongated
    ex = ExtendedSourcePyramid(model, lgs)
    ph = smooth_phase(model.sensor.n_pupil, 1.0, 4)
    assert ex.frame(ph).sum() == pytest.approx(1.0, abs=1e-5)
    assert ex.i0.sum() == pytest.approx(1.0, abs=1e-9)


def test_round_source_agrees_with_the_point_sum():
    """A round Gaussian source (no depth): the mutual-intensity sum and the brute-force point sum
    (a PyramidModel whose incoherent points are the beam samples) give the same I0 and Jacobian."""
    lgs = LaserGuideStar.gaussian_spot(0.5)
    ps = required_pupil_samples(D_TEL, N, WL, lgs)
    pyr = Pyramid(D_TEL, N, WL, 0.0, pupil_samples=ps)
    points = point_sum_pyramid(pyr, 0.5, workers=1)
    ex = extended_source_pyramid(
        D_TEL, N, WL, lgs, pupil_samples=ps, valid_pixels=points.valid_pixels
    )
    np.testing.assert_allclose(ex.i0, points.i0, rtol=0, atol=1e-3 * points.i0.max())
    modes = probe_modes(points)
    Dp = points.jacobian(modes)
    De = ex.jacobian(modes)
    err = np.abs(De - Dp).max(axis=0) / np.abs(Dp).max(axis=0)
    assert err.max() < 2e-3, err


def test_round_source_is_symmetric_and_tilt_moves_light_right():
    """x ↔ y symmetry of I0 for a round source (the pyramid and pupil are symmetric), and the
    sign convention of lgswfs.pyramid.diffractive: a positive x-tilt moves light to the +x images."""
    lgs = LaserGuideStar.gaussian_spot(0.8)
    ex = extended_source_pyramid(D_TEL, N, WL, lgs)
    img = pupil_images(ex.i0_frame)  # (−x,−y), (+x,−y), (−x,+y), (+x,+y)
    np.testing.assert_allclose(img[0], img[0].T, atol=1e-6 * img.max())
    np.testing.assert_allclose(img[1], img[2].T, atol=1e-6 * img.max())
    x, _ = ex.model.sensor.pupil_grid.meshgrid()
    tilt = 2 * np.pi * 0.2 / 206265 * x / WL  # 0.2″ towards +x
    f = pupil_images(ex.frame(tilt))
    right, left = f[[1, 3]].sum(), f[[0, 2]].sum()
    right0, left0 = img[[1, 3]].sum(), img[[0, 2]].sum()
    assert right > right0 and left < left0


def test_coherence_radius_and_method_choice():
    """1″ beam at 589 nm: C(Δ) = 1e-4 at √(2 ln 1e4)/(kσ) ≈ 0.195 m; the mutual-intensity sum is
    chosen for the 1″ beam, the point sum for a source of a few λ/D."""
    assert coherence_radius(1.0, WL, 1e-4) == pytest.approx(0.1954, rel=1e-3)
    pyr = Pyramid(8.0, 16, WL, 0.0, pupil_samples=16)
    assert choose_method(pyr, LaserGuideStar.gaussian_spot(1.0)) == "mutual_intensity"
    assert choose_method(pyr, LaserGuideStar.gaussian_spot(0.03)) == "point_sum"


def test_refusals(elongated):
    model, lgs = elongated
    with pytest.raises(ValueError, match="unmodulated"):
        ExtendedSourcePyramid(pyramid_model(Pyramid(D_TEL, N, WL, 3.0, pupil_samples=6)), lgs)
    with pytest.raises(ValueError, match="too small"):
        ExtendedSourcePyramid(model, LaserGuideStar.gaussian_spot(0.01))


def test_threads_give_the_same_frame(elongated):
    """Sharing the offsets between two threads sums the same terms."""
    model, lgs = elongated
    ph = smooth_phase(model.sensor.n_pupil, 0.5, 5)
    one = ExtendedSourcePyramid(model, lgs, workers=1).frame(ph)
    two = ExtendedSourcePyramid(model, lgs, workers=2).frame(ph)
    np.testing.assert_allclose(two, one, rtol=0, atol=1e-6 * one.max())


def test_frame_on_an_obstructed_spidered_pupil_matches_the_reference():
    """The same on an annulus (ε = 0.3) with four 0.1 m spiders: the exact sum sees the
    aperture the reference sees (frames are per photon on the aperture: its area is the
    photometry's)."""
    from lgswfs.optics.aperture import circular

    lgs = scaled_lgs(D_TEL, WL, 6.0)
    ps = required_pupil_samples(D_TEL, N, WL, lgs)
    aperture = circular(D_TEL, 0.3, {"count": 4, "width_m": 0.1, "angle_deg": 45.0})
    model = pyramid_model(Pyramid(D_TEL, N, WL, 0.0, pupil_samples=ps, aperture=aperture))
    mask = model.sensor.pupil_mask()
    assert not mask[mask.shape[0] // 2, mask.shape[1] // 2]
    ex = ExtendedSourcePyramid(model, lgs)
    ph = smooth_phase(model.sensor.n_pupil, 0.8, 2)
    for wf in (None, ph):
        ref = reference_frame(model, lgs, wf)
        np.testing.assert_allclose(ex.frame(wf), ref, rtol=0, atol=1e-3 * ref.max())
