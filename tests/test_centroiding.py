"""Centroiding matrix: CoG position, WCoG optical gain and noise against closed forms (Gaussian
spot, Gaussian weight), the model against a Monte Carlo of noisy frames, sensitivities against a
brute-force G⁺ = D⁺ M."""

import numpy as np
import pytest
from conftest import direct_wcog, top_hat_lgs
from scipy.special import erf

from lgswfs.estimation.sensitivity import block_diagonal, sensitivities
from lgswfs.lgs.guide_star import LaserGuideStar
from lgswfs.shack_hartmann.calibration import optical_gains, tilt_phases
from lgswfs.shack_hartmann.centroiding import centroider, covariance_blocks, weighting
from lgswfs.shack_hartmann.diffractive import ShackHartmann, detector_frame, spot_model
from lgswfs.units import FWHM_TO_SIGMA

WL = 589e-9
PIX = 0.1  # arcsec


FWHM_SPOT = 1.0
N_PIX = 60  # 6″ field of 0.1″ pixels


def gaussian_image(dx: float = 0.0, dy: float = 0.0) -> np.ndarray:
    """A 1″-FWHM Gaussian spot shifted by (dx, dy) arcsec, integrated over 0.1″ pixels, unit
    flux; shape (1, N_PIX, N_PIX)."""
    c = (np.arange(N_PIX) - (N_PIX - 1) / 2) * PIX
    s = FWHM_SPOT * FWHM_TO_SIGMA * np.sqrt(2)

    def prof(shift):
        return 0.5 * (erf((c + PIX / 2 - shift) / s) - erf((c - PIX / 2 - shift) / s))

    return np.outer(prof(dy), prof(dx))[None]


def test_cog_of_a_shifted_spot_is_the_shift():
    ref = gaussian_image()
    cent = centroider(ref, np.ones_like(ref), PIX)
    assert np.abs(cent.slopes(ref)).max() < 1e-12  # M I0 = 0
    np.testing.assert_allclose(cent.slopes(gaussian_image(0.13, -0.07)), [0.13, -0.07], atol=1e-6)


def test_cog_sees_a_phase_tilt_with_the_right_sign():
    """Through the diffractive model: +α of tilt phase gives +α of CoG (0.5 m subaperture)."""
    sh = ShackHartmann(0.5, 1, 0.06, 6.0, WL, pupil_samples=32, square_pupil=True)
    model = spot_model(sh, LaserGuideStar.gaussian_spot(FWHM_SPOT))
    ref = model.images()
    cent = centroider(ref, np.ones_like(ref), 0.06)
    np.testing.assert_allclose(
        cent.slopes(model.images(tilt_phases(model, 0.2, -0.1))), [0.2, -0.1], rtol=0.02
    )


def analytic_wcog(sigma_s: float, sigma_w: float, pixel: float) -> dict[str, float]:
    """Gaussian spot (σ_s) and Gaussian weight (σ_w, peak 1), linear WCoG with frozen denominator
    and unit-response gain g = (σ_s² + σ_w²)/σ_w²; per-axis variances for N_ph = 1 (photon) and
    for Σ_RON = 1, N_ph = 1 (read-out noise, pixels of ``pixel``). Derivation: products of
    Gaussians; Thomas et al. (2006) give the same without the gain."""
    s2, w2 = sigma_s**2, sigma_w**2
    gain = (s2 + w2) / w2
    photon = s2 * (s2 + w2) ** 4 / (w2**2 * (2 * s2 + w2) ** 2)
    ron = np.pi * (s2 + w2) ** 4 / (2 * pixel**2 * w2**2)
    return {"gain": gain, "photon": photon, "ron": ron}


@pytest.mark.parametrize("fwhm_weight", [0.5, 1.0, 2.0])
def test_wcog_gain_and_noise_match_closed_form(fwhm_weight):
    """A single Gaussian subaperture: the gain making the response to a known shift unitary, and
    G⁺ = D⁺ M (D = unit tilt response after the gain calibration) reproduce the analytic WCoG
    gain, photon and RON variances."""
    ref = gaussian_image()
    cent = centroider(ref, weighting(ref, "image_gaussian", PIX, fwhm_weight), PIX)
    delta = 0.01
    response = (
        cent.slopes(gaussian_image(delta, delta)) - cent.slopes(gaussian_image(-delta, -delta))
    ) / (2 * delta)
    cent = cent.with_gains(np.array([1.0 / response]))
    sigma_s = np.sqrt((FWHM_SPOT * FWHM_TO_SIGMA) ** 2 + PIX**2 / 12)  # pixels add Δ²/12
    sigma_w = np.sqrt(sigma_s**2 + (fwhm_weight * FWHM_TO_SIGMA) ** 2)
    expect = analytic_wcog(sigma_s, sigma_w, PIX)
    np.testing.assert_allclose(cent.gains[0], expect["gain"], rtol=2e-3)
    D = np.eye(2)  # unit response to x and y shifts after calibration
    G = np.linalg.pinv(D) @ cent.matrix.toarray()
    photon = np.diag(G @ np.diag(ref.ravel()) @ G.T)
    ron = np.diag(G @ G.T)
    np.testing.assert_allclose(photon, expect["photon"], rtol=5e-3)
    np.testing.assert_allclose(ron, expect["ron"], rtol=5e-3)
    blocks = covariance_blocks(cent, ref)
    np.testing.assert_allclose(np.diag(blocks[0]), photon, rtol=1e-10)
    np.testing.assert_allclose(np.diag(covariance_blocks(cent)[0]), ron, rtol=1e-10)


@pytest.mark.slow
def test_model_covariance_matches_monte_carlo():
    """8 m, 16×16 SH, LGS-like elongated spots, WCoG, RON 2 e⁻, 100 photons per subaperture:
    the per-subaperture centroid variances of 4000 noisy frames agree with Σ_RON²/N_ph² M Mᵀ +
    M diag(I0) Mᵀ / N_ph; the sample variance has relative standard error ≈ √(2/n)."""
    sh = ShackHartmann(8.0, 16, 0.5, 5.0, WL, pupil_samples=8)
    model = spot_model(sh, top_hat_lgs(8.0))
    ref = model.images().astype(float)
    cent = centroider(ref, weighting(ref, "image_gaussian", 0.5, 1.0), 0.5)
    cent = cent.with_gains(optical_gains(model, cent))
    n_ph, ron, n_draws = 100.0 * model.n_valid, 2.0, 4000
    rng = np.random.default_rng(2)
    frames = np.stack([detector_frame(ref * n_ph, ron, rng) for _ in range(n_draws)]) / n_ph
    var_mc = cent.slopes(frames).var(axis=0, ddof=1)
    b_ron, b_ph = covariance_blocks(cent), covariance_blocks(cent, ref)
    model_var = (ron**2 / n_ph**2) * np.concatenate([b_ron[:, 0, 0], b_ron[:, 1, 1]])
    model_var += np.concatenate([b_ph[:, 0, 0], b_ph[:, 1, 1]]) / n_ph
    ratio = var_mc / model_var
    err = np.sqrt(2 / n_draws)
    assert abs(ratio.mean() - 1) < 4 * err / np.sqrt(ratio.size)
    assert ratio.std() < 1.3 * err  # scatter consistent with the sampling error alone
    # x and y differ: the elongation is along y
    assert b_ph[:, 1, 1].mean() > 1.5 * b_ph[:, 0, 0].mean()


def test_block_sensitivities_equal_brute_force():
    """s_RON and s_γ from the 2 × 2 blocks equal those of the dense G⁺ = D⁺ M."""
    sh = ShackHartmann(4.0, 4, 0.5, 3.0, WL, pupil_samples=8)
    model = spot_model(
        sh, LaserGuideStar((np.array([85e3, 95e3])), np.array([0.6, 0.4]), (0.0, -2.0), 1.0)
    )
    ref = model.images().astype(float)
    cent = centroider(ref, weighting(ref, "image", 0.5), 0.5)
    rng = np.random.default_rng(0)
    D = rng.normal(size=(2 * model.n_valid, 5))
    Dp = np.linalg.pinv(D)
    G = Dp @ cent.matrix.toarray()
    s_ron, s_g = sensitivities(
        Dp,
        block_diagonal(covariance_blocks(cent)),
        block_diagonal(covariance_blocks(cent, ref)),
        model.n_valid,
    )
    np.testing.assert_allclose(s_ron, np.sqrt(model.n_valid / np.diag(G @ G.T)), rtol=1e-10)
    np.testing.assert_allclose(
        s_g, 1 / np.sqrt(np.diag(G @ np.diag(ref.ravel()) @ G.T)), rtol=1e-10
    )


def test_least_squares_variances_equal_pseudo_inverse():
    from lgswfs.estimation.sensitivity import least_squares_variances, propagated_variance

    rng = np.random.default_rng(4)
    D = rng.normal(size=(60, 12))
    blocks = rng.normal(size=(30, 2, 2))
    C = block_diagonal(np.einsum("kij,klj->kil", blocks, blocks))  # SPD 2 × 2 blocks
    (fast,) = least_squares_variances(D, [C])
    np.testing.assert_allclose(fast, propagated_variance(np.linalg.pinv(D), C), rtol=1e-9)


def test_least_squares_reconstructor_is_the_pseudo_inverse():
    """The Cholesky route against the SVD's: equal on a full-rank D (to rounding, 1e-9), and on
    a rank-deficient or ill-conditioned D it falls back to the pseudo-inverse itself (a
    repeated column: DᵀD singular; a column 10⁻⁷ of the others: its factor's diagonal spans
    more than 10⁵)."""
    from lgswfs.estimation.sensitivity import least_squares_reconstructor

    rng = np.random.default_rng(5)
    D = rng.normal(size=(80, 20))
    np.testing.assert_allclose(least_squares_reconstructor(D), np.linalg.pinv(D), atol=1e-12)
    for bad in (np.hstack([D, D[:, :1]]), np.hstack([D, 1e-7 * D[:, :1] + 1e-9 * D[:, 1:2]])):
        np.testing.assert_array_equal(least_squares_reconstructor(bad), np.linalg.pinv(bad))


def test_per_frame_wcog_of_a_shifted_gaussian_is_the_shift():
    """Gaussian spot (σ_s) shifted by d, Gaussian weight (σ_w) at the reference: the weighted
    centroid of the frame is d σ_w²/(σ_s² + σ_w²) exactly (product of Gaussians), so with the
    calibrated gain (σ_s² + σ_w²)/σ_w² the per-frame WCoG returns d at any shift, while the
    frozen denominator returns d exp(−|d|²/(2(σ_s² + σ_w²))) (the weighted flux falls)."""
    ref = gaussian_image()
    cent = centroider(ref, weighting(ref, "image_gaussian", PIX, 1.0), PIX)
    w = weighting(ref, "image_gaussian", PIX, 1.0)
    delta = 0.01
    response = (
        cent.slopes(gaussian_image(delta, delta)) - cent.slopes(gaussian_image(-delta, -delta))
    ) / (2 * delta)
    cent = cent.with_gains(np.array([1.0 / response]))
    sigma_s2 = (FWHM_SPOT * FWHM_TO_SIGMA) ** 2 + PIX**2 / 12
    sigma_w2 = sigma_s2 + (1.0 * FWHM_TO_SIGMA) ** 2
    d = np.array([0.8, -0.5])  # arcsec, well inside the 6″ field
    img = gaussian_image(*d)
    np.testing.assert_allclose(cent.slopes_nonlinear(img, w, ref), d, rtol=3e-3)
    frozen = d * np.exp(-(d @ d) / (2 * (sigma_s2 + sigma_w2)))
    np.testing.assert_allclose(cent.slopes(img), frozen, rtol=3e-3)


def test_per_frame_wcog_is_the_direct_weighted_centroid():
    """Noisy frames of LGS spots (faint, RON 2 e⁻): slopes_nonlinear equals the weighted
    centroid of each noisy subaperture image minus the reference centroid, times the calibrated
    gain, computed directly; a subaperture whose weighted flux is ≤ 0 gives NaN, or the
    ``invalid`` value."""
    sh = ShackHartmann(4.0, 8, 0.5, 4.0, WL, pupil_samples=8)
    model = spot_model(sh, top_hat_lgs(4.0))
    ref = model.images().astype(float)
    w = weighting(ref, "image_gaussian", 0.5, 1.0)
    cent = centroider(ref, w, 0.5)
    cent = cent.with_gains(optical_gains(model, cent))
    rng = np.random.default_rng(5)
    n_ph = 3.0 * model.n_valid  # 3 photons per subaperture: some weighted fluxes go negative
    frames = np.stack([detector_frame(ref * n_ph, 2.0, rng) for _ in range(20)]) / n_ph
    expect, flux = direct_wcog(frames, ref, w, cent.gains, 0.5)
    bad = np.concatenate([flux <= 0, flux <= 0], axis=1)
    assert 0 < bad.sum() < 0.5 * bad.size  # both branches are exercised
    got = cent.slopes_nonlinear(frames, w, ref)
    np.testing.assert_allclose(got[~bad], expect[~bad], rtol=1e-9, atol=1e-12)
    assert np.isnan(got[bad]).all()
    zero = cent.slopes_nonlinear(frames, w, ref, invalid=0.0)
    np.testing.assert_array_equal(zero[bad], 0.0)
    np.testing.assert_array_equal(zero[~bad], got[~bad])
    # noiseless, on the reference: exactly the reference centroid, zero slopes
    assert np.abs(cent.slopes_nonlinear(ref, w, ref)).max() < 1e-12


@pytest.mark.parametrize(("shift", "ron"), [(0.0, 0.0), (0.0, 3.0), (0.25, 1.0)])
def test_per_frame_wcog_variance_matches_a_monte_carlo(shift, ron):
    """The per-frame WCoG (its own Σ W I) of Poisson + RON frames: its slope variance against
    the second-order expansion, on a spot displaced by ``shift`` arcsec (the s₀² term), at a
    flux where the denominator's relative variance r is a few %. Tolerance: 4 Monte Carlo
    standard errors of a sample variance (√(2/n) relative) plus the neglected O(r²) (20 r²)."""
    from lgswfs.shack_hartmann.centroiding import per_frame_variance
    from lgswfs.shack_hartmann.cog_theory import gaussian_pixel_image

    pix, npx = 0.5, 10
    ref = gaussian_pixel_image(1.5, pix, npx)
    img = gaussian_pixel_image(1.5, pix, npx, shift_arcsec=(shift, 0.0))
    w = weighting(ref, "image_gaussian", pix, fwhm_arcsec=1.0)
    cent = centroider(ref, w, pix)
    n_ph = 150.0
    n = 200_000
    rng = np.random.default_rng(11)
    frames = rng.poisson(n_ph * img, size=(n, *img.shape[1:])) + rng.normal(0, ron, (n, npx, npx))
    x = (np.arange(npx) - (npx - 1) / 2) * pix
    B = (frames * w[0]).sum(axis=(1, 2))
    sx = (frames * w[0] * x[None, None, :]).sum(axis=(1, 2)) / B - cent.reference_centroid[0, 0]
    s0 = np.array([cent.slopes_nonlinear(img, w, ref)[[0, 1]]])
    want = per_frame_variance(cent, w, ref, n_ph, ron, img, s0, s0**2)
    v = img[0] / n_ph + ron**2 / n_ph**2
    r = float((w[0] ** 2 * v).sum() / (w[0] * img[0]).sum() ** 2)
    assert 0.005 < r < 0.05
    got = sx.var() * cent.gains[0, 0] ** 2
    tol = want[0, 0] * (4 * np.sqrt(2 / n) + 20 * r**2)
    assert abs(got - want[0, 0]) < tol
    # with read-out noise, the frozen M's variance is measurably below it (the test can fail)
    lin = (cent.matrix[0].multiply(cent.matrix[0]) @ (ref[0] / n_ph + ron**2 / n_ph**2).ravel())[0]
    assert ron == 0 or want[0, 0] - lin > 2 * tol
