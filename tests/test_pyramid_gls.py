"""The pyramid's estimator on the intensities of one or several LGS (issue 13: the LTAO pyramid
on the single pyramid's estimator): the least squares of the stacked reduced intensities,
computed per pixel from the scores J_iᵀ ΔI_i (:func:`lgswfs.estimation.performance.score_noise_sums`).

Checked against the direct D⁺ of the sensitivity stage (one sensor), exactly 1/N for N identical
sensors, and a Monte Carlo of the stacked least squares on noisy frames of three launchers."""

import numpy as np
import pytest
import scipy.sparse as sp

from lgswfs.estimation.performance import block_noise_sums, modal_noise_sums, score_noise_sums
from lgswfs.lgs.guide_star import LaserGuideStar
from lgswfs.pyramid.local import local_pyramid, score_covariances, slopes_matrix, tilt_estimator

WL = 589e-9


def lgs(angle_deg: float) -> LaserGuideStar:
    a = np.radians(angle_deg)
    return LaserGuideStar(
        np.linspace(80e3, 100e3, 21), np.full(21, 1 / 21), (4 * np.cos(a), 4 * np.sin(a)), 1.0
    )


def sensors(angles):
    return [local_pyramid(8.0, 8, WL, lgs(a)) for a in angles]


def random_tilts(n_pix: int, n_modes: int, seed: int = 0) -> np.ndarray:
    """Local tilts of some modes (arcsec per rad RMS), (2 n_pix, n_modes)."""
    return np.random.default_rng(seed).normal(size=(2 * n_pix, n_modes))


def test_jacobian_blocks_are_the_sparse_jacobian():
    lp = sensors([-90])[0]
    J, n = lp.jacobian_blocks(), lp.n_valid
    dense = lp.tilt_jacobian().toarray()
    for q in range(4):
        np.testing.assert_array_equal(J[:, q, 0], np.diag(dense[q * n : (q + 1) * n, :n]))
        np.testing.assert_array_equal(J[:, q, 1], np.diag(dense[q * n : (q + 1) * n, n:]))


def test_tilt_estimator_recovers_the_tilts_of_a_local_interaction_matrix():
    lp = sensors([-90])[0]
    T = random_tilts(lp.n_valid, 12)
    D = lp.tilt_jacobian() @ T
    np.testing.assert_allclose(
        slopes_matrix(tilt_estimator(lp.jacobian_blocks())) @ D, T, atol=1e-9
    )


def test_one_sensor_is_the_reduced_intensity_least_squares():
    """N = 1: the score route gives the V_RON and V_γ of D⁺ on the reduced intensity with
    covariances 𝟙 and diag(I0) (the sensitivity stage's)."""
    lp = sensors([-90])[0]
    T = random_tilts(lp.n_valid, 20, seed=1)
    D = np.asarray(lp.tilt_jacobian() @ T)
    I0 = lp.reference().ravel()
    ctrl = np.arange(3, 20)
    direct = modal_noise_sums(D[:, ctrl], [sp.identity(I0.size), sp.diags(I0)])
    ron, photon = lp.score_covariances()
    assert score_noise_sums(T, ron, ron, photon) == pytest.approx(direct, rel=1e-9)


def test_n_identical_sensors_give_one_nth_in_both_routes():
    lp = sensors([-90])[0]
    T = random_tilts(lp.n_valid, 20, seed=2)
    ron, photon = lp.score_covariances()
    one = np.array(score_noise_sums(T, ron, ron, photon))
    slope_ron, slope_ph = lp.slope_covariances()
    S = slopes_matrix(lp.slopes_coefficients())
    DS = np.asarray(S @ lp.tilt_jacobian() @ T)
    one_slopes = np.array(block_noise_sums(DS, slope_ron, slope_ph))
    for n in (2, 6):
        many = score_noise_sums(T, n * ron, n * ron, n * photon)
        np.testing.assert_allclose(many, one / n, rtol=1e-10)
        np.testing.assert_allclose(
            block_noise_sums(DS, slope_ron / n, slope_ph / n), one_slopes / n, rtol=1e-10
        )


def test_monte_carlo_of_the_stacked_least_squares():
    """Three launchers at 120°: Poisson + RON frames of each sensor, the modes estimated by the
    least squares of the stacked reduced intensities; the summed sample variance of the
    estimates matches V_RON σ²/N² + V_γ/N within the sampling error of a trace, √(2/n) (4σ)."""
    lps = sensors([-90, 30, 150])
    n_modes = 8
    T = random_tilts(lps[0].n_valid, n_modes, seed=3)
    D = np.vstack([np.asarray(lp.tilt_jacobian() @ T) for lp in lps])
    scores = [score_covariances(lp.jacobian_blocks(), lp.reference()) for lp in lps]
    W = sum(s[0] for s in scores)
    P = sum(s[1] for s in scores)
    v_ron, v_ph = score_noise_sums(T, W, W, P, source="ngs")
    n_ph, sigma, draws = 5e4, 15.0, 20000  # RON and photon noise of the same size
    rng = np.random.default_rng(4)
    I0 = np.concatenate([lp.reference().ravel() for lp in lps])
    frames = (
        rng.poisson(I0 * n_ph, size=(draws, I0.size)) + rng.normal(0, sigma, size=(draws, I0.size))
    ) / n_ph - I0  # zero wavefront: the estimate is its error
    est = np.linalg.lstsq(D, frames.T, rcond=None)[0]
    sample = float((est**2).mean(axis=1).sum())
    model = v_ron * sigma**2 / n_ph**2 + v_ph / n_ph
    assert sample / model == pytest.approx(1, abs=4 * np.sqrt(2 / draws))
