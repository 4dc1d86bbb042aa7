"""Appendix A single-spot validations: CoG photon-noise variance, Monte Carlo vs the matrix model
M diag(I0) Mᵀ / N_ph vs the Thomas et al. (2006) formulas (reduced draws, a few points).

Statistics. The model is exact for the linear CoG (noiseless denominator) that the Monte Carlo
applies, so |MC − model| < 4 standard errors at every point and axis (false alarm ≈ 6e-5 per
comparison). Theory is compared with the model, which has no sampling noise, with tolerances
derived from the known corrections (see each test)."""

import numpy as np
import pytest
from scipy.special import sici

from lgswfs.figures.appendix_a import plot_single_spot
from lgswfs.pipeline.datasets import missing_attributes
from lgswfs.shack_hartmann import cog_theory as cog
from lgswfs.shack_hartmann.calibration import tilt_phases
from lgswfs.shack_hartmann.centroiding import centroider
from lgswfs.shack_hartmann.diffractive import spot_model
from lgswfs.stages import appendix_a as aa

N_DRAWS = 20_000
LOD = cog.lambda_over_d_arcsec()  # 0.243″


@pytest.fixture(scope="module")
def dl():
    return aa.dl_fov_study([4, 8, 16], n_draws=N_DRAWS, seed=11)


@pytest.fixture(scope="module")
def gauss():
    # 3″ field: FoV/4 = 0.75″
    return aa.gaussian_fwhm_study([0.25, 0.5, 0.75, 2.0], n_draws=N_DRAWS, seed=12)


@pytest.fixture(scope="module")
def conv():
    return aa.dl_convolved_gaussian_study([0.3, 1.0, 2.0], n_draws=N_DRAWS, seed=13)


@pytest.mark.parametrize("study", ["dl", "gauss", "conv"])
def test_monte_carlo_matches_model_within_statistical_error(study, request):
    ds = request.getfixturevalue(study)
    mc, err, model = ds["variance_mc"], ds["variance_mc_stderr"], ds["variance_model"]
    z = np.abs(mc - model) / err
    assert float(z.max()) < 4.0, z.values
    # the standard error is that of a near-Gaussian centroid: ≈ √(2/n) relative
    rel = (err / model).values
    assert np.all((rel > 0.9 * np.sqrt(2 / N_DRAWS)) & (rel < 1.3 * np.sqrt(2 / N_DRAWS)))
    # x and y agree (symmetric spots and pixel grid)
    np.testing.assert_allclose(model.sel(axis="x"), model.sel(axis="y"), rtol=1e-5)


def test_true_cog_is_the_model_times_n_mean_inverse_flux(request):
    """The true CoG divides by each frame's flux K: it is s_lin n_ph / K, and its variance is the
    model's times n_ph E[1/K] (1.0102 at 100 photons). On the same frames the excess
    E[s_nl² − s_lin²] = model (factor − 1) is measured far more precisely than either variance."""
    ref = cog.gaussian_pixel_image(0.5, 0.12, 25)
    n_draws = 40_000
    mc = cog.cog_monte_carlo(ref, 0.12, 100, n_draws, np.random.default_rng(5))
    np.testing.assert_allclose(mc.nonlinear, mc.linear * 100 / mc.flux[:, None], rtol=1e-6)
    model = cog.model_variance(ref, 0.12, 100)
    f = cog.nonlinear_cog_factor(100)
    assert f == pytest.approx(1 + 1 / 100 + 2 / 100**2, abs=1e-5)
    d = mc.nonlinear**2 - mc.linear**2
    stderr = d.std(axis=0, ddof=1) / np.sqrt(n_draws)
    excess = model * (f - 1)
    assert np.all(np.abs(d.mean(axis=0) - excess) < 4 * stderr)
    assert np.all(d.mean(axis=0) > 2 * stderr)  # the 1 % excess is resolved
    for name in ("dl", "gauss", "conv"):
        ds = request.getfixturevalue(name)
        z = (ds["variance_mc_nonlinear"] - f * ds["variance_model"]) / ds[
            "variance_mc_nonlinear_stderr"
        ]
        assert float(np.abs(z).max()) < 4.0


def _sinc2_integral(a: float, b: float) -> float:
    """∫_a^b sinc²(u) du (u in λ/d) with the sine integral."""

    def primitive(u: float) -> float:
        if u == 0:
            return 0.0
        return -(np.sin(np.pi * u) ** 2) / (np.pi**2 * u) + sici(2 * np.pi * u)[0] / np.pi

    return primitive(b) - primitive(a)


def test_diffraction_limited_theory(dl):
    """2W/n_ph is the large-W asymptote. The model exceeds it by a nearly constant
    ≈ (4/π² + π²/12)/n_ph = 1.23/n_ph: the flux lost outside the field (the CoG divides by
    F = ∫_FoV sinc² ≈ 1 − 2/(π² W)) and the pixel integration (Δ²/12 with Δ = λ/(2d), exact for a
    band-limited sinc²). Hence 7.9 % at W = 8, 4 % at 16: within 10 % for W ≥ 8. With both
    corrections the closed form 4π² [W/(2π²)] / F + π²/12, per n_ph, holds to 0.3 % for an even
    number of λ/d (field edges on zeros of sinc²), an independent check of spot model + M."""
    model = dl["variance_model"].sel(axis="x")
    theory = dl["variance_theory"]
    w = dl["fov_lambda_over_d"].values
    ratio = (model / theory).values
    assert np.all(ratio > 1)
    assert np.all(np.abs(ratio[w >= 8] - 1) < 0.10)
    assert ratio[w == 4][0] > 1.10  # the asymptote is not yet reached at 4 λ/d
    n = dl.attrs["n_photons"]
    for wi, m in zip(w, model.values, strict=True):
        f = _sinc2_integral(-wi / 2, wi / 2)
        closed = (2 * wi / f + np.pi**2 / 12) / n
        assert m == pytest.approx(closed, rel=5e-3)


def test_gaussian_theory(gauss):
    """For FWHM ≤ FoV/4 the crop is negligible (the 3″ field holds ±4σ at 0.75″) and the model is
    the formula plus the pixel term π²/(3 N_samp²)/n_ph (Sheppard's Δ²/12) to 1e-3. The paper's
    formula alone is 9 % low at 0.25″ (2 pixels per FWHM), within 5 % from ≈0.37″ (3 pixels per
    FWHM) to FoV/4. Beyond, the field crops the spot and the theory overestimates."""
    model = gauss["variance_model"].sel(axis="x")
    fwhm = gauss["fwhm_arcsec"].values
    small = fwhm <= gauss.attrs["fov_arcsec"] / 4
    np.testing.assert_allclose(gauss["variance_theory_pixelised"][small], model[small], rtol=1e-3)
    ratio = (gauss["variance_theory"] / model).values
    assert np.all(np.abs(ratio[small & (fwhm >= 0.4)] - 1) < 0.05)
    assert ratio[fwhm == 0.25][0] < 0.95
    assert ratio[fwhm == 2.0][0] > 1.3  # cropped: MC and model (test above) agree, theory does not


def test_convolved_theory(conv):
    """App. B: the variances of the diffraction-limited spot and of the Gaussian object add. True
    to 3 % while the field (3.6″ = 14.8 λ/d) holds the spot (FWHM ≤ 1″); the crop then takes the
    Gaussian wings (and the DL term, defined by the crop itself, is no longer separable)."""
    ratio = (conv["variance_theory"] / conv["variance_model"].sel(axis="x")).values
    fwhm = conv["fwhm_arcsec"].values
    assert np.all(np.abs(ratio[fwhm <= 1.0] - 1) < 0.05)
    assert ratio[fwhm == 2.0][0] > 1.15


@pytest.mark.parametrize(("ax", "ay"), [(0.3, 0.0), (0.0, 0.3), (-0.3, 0.2)])
def test_tilt_gives_the_cog_shift_with_the_right_sign(ax, ay):
    """A sub-pixel tilt (in pixels of λ/(2d)) of the diffraction-limited spot, applied as a phase,
    moves the unit-gain CoG by +α (response 0.996 in an 8 λ/d field: light crossing its edges)."""
    sh = aa._square_subaperture(LOD / 2, 8 * LOD, cog.WAVELENGTH, 0.5, aa.default_pupil_samples(8))
    model = spot_model(sh, None)
    ref = model.images().astype(float)
    cent = centroider(ref, np.ones_like(ref), sh.pixel_scale_arcsec)
    alpha = np.array([ax, ay]) * sh.pixel_scale_arcsec
    s = cent.slopes(model.images(tilt_phases(model, *alpha)).astype(float))
    for k in range(2):
        if alpha[k] == 0:
            assert abs(s[k]) < 1e-3 * np.abs(alpha).max()
        else:
            assert np.sign(s[k]) == np.sign(alpha[k])
            assert s[k] / alpha[k] == pytest.approx(1.0, abs=0.01)


def test_datasets_are_self_describing_and_reproducible(dl, gauss, conv):
    for ds in (dl, gauss, conv):
        assert missing_attributes(ds) == []
        for name in ("variance_mc", "variance_mc_stderr", "variance_model", "variance_theory"):
            assert ds[name].attrs["units"] == "rad2"
        for key in ("n_photons", "n_draws", "pixel_scale_arcsec", "lambda_over_d_arcsec"):
            assert key in ds.attrs
    a = aa.dl_fov_study([4], n_draws=2000, seed=3)
    b = aa.dl_fov_study([4], n_draws=2000, seed=3)
    np.testing.assert_array_equal(a["variance_mc"], b["variance_mc"])


def test_plot_writes_a_png(gauss, tmp_path):
    path = tmp_path / "fig_SH_gauss_test.png"
    plot_single_spot(gauss, str(path), "Gaussian spot")
    assert path.stat().st_size > 10_000
