"""Reference (diffractive) pyramid with the 3D LGS: the point-source limit, flux, the sign and
size of the slices' local tilts, and the refusals."""

import numpy as np
import pytest

from lgswfs.lgs.guide_star import LaserGuideStar
from lgswfs.pyramid.diffractive import Pyramid, pupil_images, pyramid_model
from lgswfs.pyramid.local import local_pyramid
from lgswfs.pyramid.reference import reference_frame, scaled_lgs, slice_phase
from lgswfs.units import RAD_TO_ARCSEC

WL = 589e-9
D_TEL = 2.0
N = 8


@pytest.fixture(scope="module")
def model():
    return pyramid_model(Pyramid(D_TEL, N, WL, 0.0, pupil_samples=4))


def point_lgs(h: float = 90e3) -> LaserGuideStar:
    """One slice at h = h_ref, a beam far below λ/D: a point source."""
    return LaserGuideStar(np.array([h]), np.array([1.0]), (0.0, -D_TEL / 2), 1e-6)


def test_point_source_limit_is_the_ngs_model(model):
    rng = np.random.default_rng(3)
    phase = 0.5 * rng.normal(size=(model.sensor.n_pupil,) * 2)
    for ph in (None, phase):
        ref = reference_frame(model, point_lgs(), ph)
        ngs = model.frame(ph)
        np.testing.assert_allclose(ref, ngs, rtol=0, atol=1e-5 * ngs.max())


def test_flux_is_conserved(model):
    """Weights sum to 1 and the images tile the grid (padding 2): every frame sums to 1."""
    lgs = scaled_lgs(D_TEL, WL, 3.0)
    rng = np.random.default_rng(4)
    phase = 0.3 * rng.normal(size=(model.sensor.n_pupil,) * 2)
    for ph in (None, phase):
        assert reference_frame(model, lgs, ph).sum() == pytest.approx(1.0, abs=1e-5)


def test_slice_phase_has_the_local_tilts_of_lgs(model):
    """(λ/2π)∇φ of a slice at h ≠ h_ref and beam offset β is θ(r, h) + β of :mod:`lgswfs.lgs`,
    with the sign of the SH convention (a phase 2π α x/λ moves the image by +α)."""
    lgs = LaserGuideStar(np.array([85e3, 95e3]), np.array([0.5, 0.5]), (0.3, -D_TEL / 2), 1.0)
    beta = (2e-7, -1e-7)
    h = 85e3
    ph = slice_phase(model, lgs, h, beta)
    grid = model.sensor.pupil_grid
    x, y = grid.meshgrid()
    dx = grid.pixel_size
    # central differences are exact for a quadratic phase
    tx = (ph[:, 2:] - ph[:, :-2]) / (2 * dx) * WL / (2 * np.pi)
    ty = (ph[2:, :] - ph[:-2, :]) / (2 * dx) * WL / (2 * np.pi)
    g = 1 / h - 1 / lgs.h_ref
    np.testing.assert_allclose(tx, (lgs.launch_position[0] - x[:, 1:-1]) * g + beta[0], atol=1e-13)
    np.testing.assert_allclose(ty, (lgs.launch_position[1] - y[1:-1, :]) * g + beta[1], atol=1e-13)
    # lgs.offsets_arcsec_per_m is the same g (arcsec per metre of baseline)
    assert lgs.offsets_arcsec_per_m[0] == pytest.approx(g * RAD_TO_ARCSEC)
    # and a beam tilt is a phase 2π β·r/λ (+ piston)
    flat = slice_phase(model, lgs, lgs.h_ref, beta)
    tilt = 2 * np.pi * (beta[0] * x + beta[1] * y) / WL
    assert np.ptp(flat - tilt) < 1e-9


def test_reference_is_the_incoherent_sum_of_slice_frames(model):
    """Tiny beam, two slices: the frame is Σ_h w_h × the point-source frame of the slice phase."""
    lgs = LaserGuideStar(np.array([87e3, 93e3]), np.array([0.4, 0.6]), (0.0, -D_TEL / 2), 1e-6)
    ref = reference_frame(model, lgs)
    direct = sum(
        w * model.frame(slice_phase(model, lgs, h))
        for h, w in zip(lgs.altitudes, lgs.weights, strict=True)
    )
    np.testing.assert_allclose(ref, direct, rtol=0, atol=1e-5 * direct.max())


def test_slice_moves_light_as_in_the_local_model():
    """A slice below h_ref, launcher at −y: pupil points above the launcher see it towards −y
    (θ_y = (y_L − y) g < 0). The y signal its phase adds to the reference frame (beam 1.5 λ/D,
    over the flat frame) has the sign of the local model's signal for that slice."""
    lod = WL / D_TEL
    g = 3 * lod / D_TEL  # the slice 3 λ/D off at the far pupil edge
    h_ref = 90e3
    h1, h2 = 1 / (1 / h_ref + g), 1 / (1 / h_ref - g)
    two = LaserGuideStar(np.array([h1, h2]), np.array([0.5, 0.5]), (0.0, -D_TEL / 2), 0.0)
    beam = LaserGuideStar(
        np.array([two.h_ref]), np.array([1.0]), two.launch_position, 1.5 * lod * RAD_TO_ARCSEC
    )
    lp = local_pyramid(D_TEL, N, WL, two, pupil_samples=4)
    v = lp.geometry.valid().reshape(N, N)
    m = pyramid_model(Pyramid(D_TEL, N, WL, 0.0, pupil_samples=4), valid_pixels=v)
    ref = pupil_images(reference_frame(m, beam, slice_phase(m, two, h1)))[:, v]
    flat = pupil_images(reference_frame(m, beam))[:, v]
    sy = lambda i: (i[2] + i[3] - i[0] - i[1]) / i.sum(0)  # noqa: E731
    d_ref = sy(ref) - sy(flat)
    # local model: the same beam, the slice's centres (lgs_source) as tilts
    lp_beam = local_pyramid(D_TEL, N, WL, beam, pupil_samples=4)
    s_loc = sy(lp_beam.intensities(lp.source.centres[:, 0, :]))
    assert np.all(lp.source.centres[:, 0, 1] < 0)  # every valid pixel is above the launcher
    strong = np.abs(s_loc) > 0.2
    assert strong.sum() > lp.n_valid // 2
    assert np.all(np.sign(d_ref[strong]) == np.sign(s_loc[strong]))
    assert np.all(s_loc[strong] < 0)


def test_refusals(model):
    with pytest.raises(ValueError, match="pupil_samples"):
        reference_frame(model, scaled_lgs(D_TEL, WL, 12.0))
    modulated = pyramid_model(Pyramid(D_TEL, N, WL, 3.0, pupil_samples=4))
    with pytest.raises(ValueError, match="unmodulated"):
        reference_frame(modulated, point_lgs())


def test_extrapolation_recovers_a_power_law():
    """Differences that fall exactly as a s^b are extrapolated to a target without error."""
    import xarray as xr

    from lgswfs.stages.pwfs_lgs_convergence import extrapolate_convergence

    s = np.array([2.0, 4.0, 6.0, 10.0])
    b = np.array([-1.0, -0.5])
    v = 0.3 * s[:, None] ** b[None, :]
    dims = ("source_size", "mode")
    ds = xr.Dataset(
        {k: (dims, v) for k in ("s_ron_rel_diff", "s_gamma_rel_diff", "im_rel_diff")},
        coords={"source_size": s, "mode": [1, 2]},
        attrs={"n_subapertures": 8},
    )
    e = extrapolate_convergence(ds, target_lambda_over_pixel=4.0)
    assert e.attrs["target_source_size"] == 32.0
    assert np.allclose(e["fit_exponent_s_gamma_rel_diff"], b)
    assert np.allclose(e["extrapolated_s_gamma_rel_diff"], 0.3 * 32.0**b)
