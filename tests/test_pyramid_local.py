"""Local (geometric) pyramid model: flux, the modulated gain 1/(πR), linearity of its Jacobian,
and the LGS geometry."""

import numpy as np
import pytest

from lgswfs.lgs.guide_star import LaserGuideStar
from lgswfs.pyramid.local import local_pyramid, modulated_source
from lgswfs.units import RAD_TO_ARCSEC

WL = 589e-9


def x_signal(intens: np.ndarray) -> np.ndarray:
    """Normalised x slope signal of each pupil pixel from the four faces."""
    return (intens[1] + intens[3] - intens[0] - intens[2]) / intens.sum(axis=0)


def test_flat_wavefront_flux():
    lp = local_pyramid(8.0, 16, WL, "ngs")
    I0 = lp.reference()
    assert I0.sum() == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(I0.sum(axis=1), 0.25, atol=1e-12)  # symmetric source: equal faces


@pytest.mark.parametrize("radius", [3.0, 6.0])
def test_modulated_gain_is_geometric(radius):
    """For a ring of radius R λ/D, the fraction of the ring beyond a face edge shifted by t is
    arccos(−t/R)/π, so the normalised slope gain is 2/(πR) (λ/D units); with the PSF core width
    σ = 0.45 λ/D the correction is O((σ/R)²) — here we take σ = 0.05 λ/D."""
    lod = WL / 8.0 * RAD_TO_ARCSEC
    lp = local_pyramid(8.0, 8, WL, "ngs", modulation_lambda_over_d=radius, n_modulation_points=720)
    src = modulated_source(lp.n_valid, radius, 720, lod, psf_sigma_lambda_over_d=0.05)
    lp.source = src
    t = 0.01 * lod
    gain = x_signal(lp.intensities(np.tile([t, 0.0], (lp.n_valid, 1)))).mean() / (t / lod)
    assert gain == pytest.approx(2 / (np.pi * radius), rel=3e-3)


def test_jacobian_matches_finite_differences_and_sign():
    lgs = LaserGuideStar(np.array([85e3, 90e3, 95e3]), np.array([0.3, 0.4, 0.3]), (0.0, -8.0), 1.0)
    lp = local_pyramid(16.0, 8, WL, lgs)
    rng = np.random.default_rng(1)
    t = rng.normal(scale=1e-3, size=(lp.n_valid, 2))
    fd = (lp.intensities(t) - lp.intensities(-t)).ravel() / 2
    lin = lp.tilt_jacobian() @ np.concatenate([t[:, 0], t[:, 1]])
    np.testing.assert_allclose(
        lin, fd, atol=1e-5 * np.abs(fd).max()
    )  # central difference: O((t/σ)²)
    # a positive x tilt sends light to the +x faces (1 and 3)
    d = lp.intensities(np.tile([0.1, 0.0], (lp.n_valid, 1))) - lp.reference()
    assert (d[1] + d[3]).sum() > 0 > (d[0] + d[2]).sum()


def test_elongated_lgs_lowers_the_gain_away_from_the_launcher():
    """Pupil pixels far from the launcher see a longer streak: a smaller tilt gain along it."""
    lgs = LaserGuideStar(np.linspace(80e3, 100e3, 41), np.full(41, 1 / 41), (0.0, -20.0), 1.0)
    lp = local_pyramid(40.0, 20, WL, lgs)
    J = lp.tilt_jacobian().toarray()
    n = lp.n_valid
    gy = np.abs(J[:n, n:].diagonal())  # face 0 response to a y tilt
    y = lp.geometry.subaperture_centres()[1][lp.geometry.valid()]
    near, far = y < -15, y > 15
    assert gy[far].mean() < 0.5 * gy[near].mean()


def test_pyramid_stage_dataset_and_source_size(tmp_path):
    """The stage's dataset follows the contract; the modulated NGS (4 λ/D ≈ 0.06″ at 8 m) is far
    more sensitive than the ≥1″ LGS (the extension acts as a larger modulation)."""
    from lgswfs.pipeline.datasets import missing_attributes, write_dataset
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import pyramid as pyramid_stage

    tel = {
        "diameter_m": 8.0,
        "central_obstruction": 0.0,
        "n_subapertures": 8,
        "mechanical_coupling": 0.35,
        "valid_actuator_margin": 0.3,
        "n_modes": 30,
        "pixels_per_subaperture": 4,
    }
    modes = modes_stage.compute(
        {
            **tel,
            "telescope": "8m",
            "atmosphere": {"r0_m": 0.15, "r0_wavelength_m": 5e-7, "L0_m": 25.0},
            "wavelength_sensing_m": WL,
        },
        progress=False,
    )
    lgs = {
        "sodium_profile": {
            "kind": "top_hat",
            "bottom_km": 80.0,
            "top_km": 100.0,
            "n_altitudes": 21,
        },
        "beam_fwhm_arcsec": 1.0,
        "return_inverse_square": True,
        "zenith_angle_deg": 0.0,
        "launch": {"position_angle_deg": -90.0, "radius_fraction": 1.0},
    }
    cfg = {
        "design": "8m",
        "n_subapertures": 8,
        "modulation_lambda_over_d": 4.0,
        "n_modulation_points": "auto",
        "padding": 2.0,
        "pupil_samples": 4,
        "valid_pixel_threshold": 0.5,
        "lgs_model": "local",
        "telescope_config": tel,
        "lgs": lgs,
        "wavelength_sensing_m": WL,
    }
    s_lgs = pyramid_stage.sensitivity(cfg, modes, "lgs")
    s_ngs = pyramid_stage.sensitivity(cfg, modes, "ngs")
    for source, ds in (("lgs", s_lgs), ("ngs", s_ngs)):
        assert missing_attributes(ds) == []
        model = pyramid_stage.model_name(cfg, source)
        write_dataset(
            ds, tmp_path / f"{source}.nc", stage="sensitivity", config_slice=cfg, model=model
        )
    assert np.all(s_ngs["s_ron"] > 3 * s_lgs["s_ron"])
    assert np.all(s_ngs["s_gamma"] > 3 * s_lgs["s_gamma"])


def test_slopes_are_unit_tilt_response_and_their_noise_matches_monte_carlo():
    """Slopes respond 1:1 to a pixel's tilt; their covariances equal the Monte Carlo of Poisson
    + RON noise on the face intensities within the sampling error √(2/n)."""
    lgs = LaserGuideStar(np.linspace(80e3, 100e3, 21), np.full(21, 1 / 21), (0.0, -4.0), 1.0)
    lp = local_pyramid(8.0, 8, WL, lgs)
    S = lp.slopes_operator()
    resp = (S @ lp.tilt_jacobian()).toarray()
    np.testing.assert_allclose(np.diag(resp), 1.0, rtol=1e-12)
    ron, photon = lp.slope_covariances()
    n_ph, sigma, draws = 2e4, 2.0, 20000
    rng = np.random.default_rng(3)
    I0 = lp.reference().ravel()
    frames = (
        rng.poisson(I0 * n_ph, size=(draws, I0.size)) + rng.normal(0, sigma, size=(draws, I0.size))
    ) / n_ph
    var_mc = (S @ frames.T).T.var(axis=0)
    model = np.concatenate([ron[:, 0, 0], ron[:, 1, 1]]) * sigma**2 / n_ph**2
    model += np.concatenate([photon[:, 0, 0], photon[:, 1, 1]]) / n_ph
    ratio = var_mc / model
    assert abs(ratio.mean() - 1) < 4 * np.sqrt(2 / draws) / np.sqrt(ratio.size)
    assert ratio.std() < 1.3 * np.sqrt(2 / draws)


def test_local_model_on_an_obstructed_pupil_has_the_diffractive_models_pixels():
    """On an annulus with spiders the local model's valid pixels are the diffractive pyramid's
    (the same rule on the same aperture: at least half lit), the obstruction's are gone, and the
    light is shared by the lit pixels only."""
    from lgswfs.optics.aperture import circular
    from lgswfs.pyramid.diffractive import Pyramid, pyramid_model

    aperture = circular(8.0, 0.3, {"count": 3, "width_m": 0.2, "angle_deg": 90.0})
    lp = local_pyramid(8.0, 16, WL, LaserGuideStar.gaussian_spot(1.0), aperture=aperture)
    diffractive = pyramid_model(Pyramid(8.0, 16, WL, 3.0, pupil_samples=4, aperture=aperture))
    np.testing.assert_array_equal(lp.geometry.valid().reshape(16, 16), diffractive.valid_pixels)
    assert not lp.geometry.valid().reshape(16, 16)[8, 8]
    assert lp.n_valid < local_pyramid(8.0, 16, WL, "ngs").n_valid
    assert lp.reference().sum() == pytest.approx(1.0, abs=1e-12)
