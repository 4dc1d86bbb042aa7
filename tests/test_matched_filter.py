"""Matched-filter centroiding and the Cramér-Rao bound of the tilt (lgswfs.shack_hartmann.matched_filter):
against the analytic bound of a Gaussian spot in photon and in read-out noise, its constraints,
a Monte Carlo of Poisson + RON frames, and the ordering bound ≤ matched filter ≤ WCoG."""

import numpy as np
import pytest
from scipy.special import erf

from lgswfs.estimation.best_estimators import pixel_variances
from lgswfs.shack_hartmann.centroiding import centroider, covariance_blocks
from lgswfs.shack_hartmann.matched_filter import cramer_rao, matched_filter


def pixel_gaussian(n_pix, pixel, sigma_x, sigma_y=None, x0=0.0, y0=0.0):
    """A Gaussian spot integrated over square pixels (sums to ≈ 1) and its exact derivatives
    with respect to the spot's x and y position, per arcsec; shape (1, n_pix, n_pix)."""
    sigma_y = sigma_x if sigma_y is None else sigma_y
    edges = (np.arange(n_pix + 1) - n_pix / 2) * pixel

    def axis(e, c, s):
        u = (e - c) / (np.sqrt(2) * s)
        cdf = 0.5 * (1 + erf(u))
        pdf = np.exp(-(u**2)) / (np.sqrt(2 * np.pi) * s)
        return np.diff(cdf), -np.diff(pdf)  # P and ∂P/∂c

    px, dpx = axis(edges, x0, sigma_x)
    py, dpy = axis(edges, y0, sigma_y)
    I0 = np.outer(py, px)[None]
    return I0, np.outer(py, dpx)[None], np.outer(dpy, px)[None]


def mf_covariance(I0, gx, gy, n, ron, **kw):
    cent = matched_filter(I0, gx, gy, n, ron, **kw)
    var = pixel_variances(I0, n, ron)
    M = cent.matrix
    return cent, (M.multiply(var.ravel()[None, :]) @ M.T).toarray()


def test_photon_noise_bound_of_a_gaussian_spot_is_sigma2_over_n():
    """Photon noise only, pixels of σ/10 in a field of ±6σ: the matched filter reaches the
    continuum Cramér-Rao bound σ²/N (pixelation raises it by ≈ p²/(12σ²) = 0.08 %)."""
    sigma, n = 0.5, 1000.0
    I0, gx, gy = pixel_gaussian(120, sigma / 10, sigma)
    _, cov = mf_covariance(I0, gx, gy, n, 0.0)
    assert cov[0, 0] == pytest.approx(sigma**2 / n, rel=2e-3)
    assert cov[1, 1] == pytest.approx(sigma**2 / n, rel=2e-3)
    assert abs(cov[0, 1]) < 1e-6 * cov[0, 0]


def test_read_out_noise_bound_of_a_gaussian_spot():
    """RON only (σ_RON ≫ signal): the information is N²/σ_RON² Σ_p (∂P_p/∂x)², and for pixels
    p ≪ σ, ∂P_p/∂x ≈ p² ∂g/∂x, so Σ_p (∂P_p/∂x)² ≈ p² ∫∫ (∂g/∂x)² = p²/(8π σ⁴) for the unit
    Gaussian g."""
    sigma, n, ron, p = 0.5, 1000.0, 1e4, 0.05
    I0, gx, gy = pixel_gaussian(120, p, sigma)
    _, cov = mf_covariance(I0, gx, gy, n, ron)
    info = n**2 / ron**2 / (8 * np.pi * sigma**4) * p**2
    assert cov[0, 0] == pytest.approx(1 / info, rel=5e-3)


def test_constraints_and_the_flux_constraint_is_free_for_a_symmetric_spot():
    sigma = 0.5
    I0, gx, gy = pixel_gaussian(40, 0.1, sigma, 1.5 * sigma)
    for flux in (True, False):
        cent = matched_filter(I0, gx, gy, 500.0, 2.0, constrain_flux=flux)
        M = cent.matrix
        np.testing.assert_allclose(M @ gx.ravel(), [1, 0], atol=1e-9)
        np.testing.assert_allclose(M @ gy.ravel(), [0, 1], atol=1e-9)
        if flux:
            np.testing.assert_allclose(M @ I0.ravel(), 0, atol=1e-9)
    free = mf_covariance(I0, gx, gy, 500.0, 2.0, constrain_flux=False)[1]
    constrained = mf_covariance(I0, gx, gy, 500.0, 2.0)[1]
    np.testing.assert_allclose(constrained, free, rtol=1e-8, atol=1e-15)
    np.testing.assert_allclose(free, cramer_rao(I0, gx, gy, 500.0, 2.0)[0], rtol=1e-8, atol=1e-15)


def test_the_flux_constraint_is_free_unless_the_field_crops_the_spot():
    """Moving a whole spot leaves Σ_p F(I_p) unchanged for any F, so the tilt's information is
    orthogonal to the flux in the C⁻¹ metric and M I0 = 0 costs nothing — for any spot shape
    (here two Gaussians of unequal flux) in a field that holds it. A field that crops the spot
    breaks that invariance, and the constraint raises the variance above the bound."""
    a = pixel_gaussian(40, 0.1, 0.4, x0=-0.4)
    b = pixel_gaussian(40, 0.1, 0.4, x0=0.5)
    I0, gx, gy = (0.7 * u + 0.3 * v for u, v in zip(a, b, strict=True))
    free = mf_covariance(I0, gx, gy, 500.0, 3.0)[1][0, 0]
    assert free == pytest.approx(cramer_rao(I0, gx, gy, 500.0, 3.0)[0][0, 0], rel=1e-6)
    I0, gx, gy = pixel_gaussian(12, 0.1, 0.4, x0=0.45)  # the spot's edge is cut at 0.6″
    cropped = mf_covariance(I0, gx, gy, 500.0, 3.0)[1][0, 0]
    assert cropped > cramer_rao(I0, gx, gy, 500.0, 3.0)[0][0, 0] * 1.01


def test_the_bound_is_below_wcog_and_the_matched_filter():
    """Elongated spot, photon + RON: bound ≤ matched filter ≤ WCoG (image weighting, unit
    gains) along both axes."""
    I0, gx, gy = pixel_gaussian(30, 0.25, 0.45, 1.6)
    n, ron = 800.0, 3.0
    bound = cramer_rao(I0, gx, gy, n, ron)[0]
    mf = mf_covariance(I0, gx, gy, n, ron)[1]
    w = centroider(I0, I0 / I0.max(), 0.25)
    gains = 1.0 / np.array([[w.matrix[0] @ gx.ravel(), w.matrix[1] @ gy.ravel()]]).reshape(1, 2)
    w = w.with_gains(gains)
    wcog = (ron / n) ** 2 * covariance_blocks(w)[0] + covariance_blocks(w, I0)[0] / n
    for a in (0, 1):
        assert bound[a, a] <= mf[a, a] * (1 + 1e-9)
        assert mf[a, a] < wcog[a, a]


def test_monte_carlo_of_poisson_and_read_out_noise_frames():
    """Frames of N photons (Poisson) and RON (Gaussian): the matched filter's sample covariance
    matches M C Mᵀ within the sampling error √(2/n) (4σ); the Gaussian approximation of the
    pixel noise is exact in variance."""
    I0, gx, gy = pixel_gaussian(16, 0.3, 0.5, 1.2)
    n, ron, draws = 300.0, 2.0, 40000
    cent, cov = mf_covariance(I0, gx, gy, n, ron)
    rng = np.random.default_rng(1)
    frames = (
        rng.poisson(I0.ravel() * n, (draws, I0.size)) + rng.normal(0, ron, (draws, I0.size))
    ) / n
    s = (cent.matrix @ frames.T).T
    sample = np.cov(s.T)
    for a in (0, 1):
        assert sample[a, a] / cov[a, a] == pytest.approx(1, abs=4 * np.sqrt(2 / draws))


def test_monte_carlo_of_displaced_spots_and_the_linear_range():
    """Poisson + RON frames of spots displaced by α (not the reference the filter was built on):
    the estimate's mean is the noiseless response M I(α), within 2.5 % of α inside the linear range
    (α ≤ 0.3σ here) and below it by more than 10 % at α = 1.5σ (the matched filter's known
    weakness); its variance is M C(I(α)) Mᵀ within the sampling error (4σ)."""
    sigma, n, ron, draws = 0.5, 300.0, 2.0, 20000
    I0, gx, gy = pixel_gaussian(16, 0.3, sigma, 1.2 * sigma)
    cent = matched_filter(I0, gx, gy, n, ron)
    M = cent.matrix
    rng = np.random.default_rng(3)
    for alpha, inside in ((0.3 * sigma, True), (1.5 * sigma, False)):
        img = pixel_gaussian(16, 0.3, sigma, 1.2 * sigma, x0=alpha)[0].ravel()
        frames = (
            rng.poisson(img * n, (draws, img.size)) + rng.normal(0, ron, (draws, img.size))
        ) / n
        s = (M @ frames.T).T[:, 0]
        noiseless = float((M @ img)[0])
        var = float((M.multiply(pixel_variances(img, n, ron)[None, :]) @ M.T).toarray()[0, 0])
        assert s.mean() == pytest.approx(noiseless, abs=4 * np.sqrt(var / draws))
        assert s.var() / var == pytest.approx(1, abs=4 * np.sqrt(2 / draws))
        if inside:
            assert noiseless == pytest.approx(alpha, rel=0.025)  # 1.6 %
        else:
            assert noiseless < 0.9 * alpha
