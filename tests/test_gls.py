"""GLS combination of several LGS sensors (paper App. C): N identical sensors give Σ/N, the
result does not depend on the axes a sensor measures in, the estimate is unbiased, and a Monte
Carlo of combined noisy measurements has the predicted covariance."""

import numpy as np
import pytest

from lgswfs.estimation.gls import gls_covariance, gls_estimate, normalised_variances, rotation


def elongated(n_sub, rng, ratio=4.0):
    """Random elongated 2 × 2 covariances: variances 1 and ratio² along a random direction."""
    phi = rng.uniform(0, np.pi, n_sub)
    R = rotation(phi)
    D = np.zeros((n_sub, 2, 2))
    D[:, 0, 0], D[:, 1, 1] = 1.0, ratio**2
    return np.swapaxes(R, -1, -2) @ D @ R


def test_identical_independent_sensors_divide_the_covariance_by_n():
    rng = np.random.default_rng(0)
    C = elongated(7, rng)
    for n in (1, 2, 6):
        assert np.allclose(gls_covariance(np.broadcast_to(C, (n, 7, 2, 2))), C / n, rtol=1e-12)


def test_the_measurement_axes_do_not_matter():
    """Σ' = R Σ Rᵀ measured in axes rotated by θ gives the same combination as Σ in x/y."""
    rng = np.random.default_rng(1)
    C = np.stack([elongated(5, rng) for _ in range(6)])
    theta = rng.uniform(0, 2 * np.pi, (6, 5))
    R = rotation(theta)
    rotated = R @ C @ np.swapaxes(R, -1, -2)
    assert np.allclose(gls_covariance(rotated, theta), gls_covariance(C), rtol=1e-10)


def test_six_elongated_lgs_beat_each_of_them():
    """Six LGS elongated at 60° from one another: the combination is nearly round and below the
    best single sensor along every axis."""
    angles = np.radians(np.arange(6) * 60.0)
    base = np.diag([1.0, 16.0])[None]
    R = rotation(angles)[:, None]
    C = np.swapaxes(R, -1, -2) @ base @ R  # (6, 1, 2, 2), long axis rotating
    comb = gls_covariance(C)[0]
    vx, vy = normalised_variances(comb[None], 1.0)
    assert vx[0] == pytest.approx(vy[0], rel=1e-9)
    # information sums: 6 × mean of (1 and 1/16) on each axis → variance 2 / (6 (1 + 1/16))
    assert vx[0] == pytest.approx(2 / (6 * (1 + 1 / 16)), rel=1e-12)


def test_monte_carlo_of_combined_measurements():
    """Draws x'_i = R_i x + n_i, n_i ~ N(0, Σ_i), for 6 sensors in their own axes; the GLS
    estimates are unbiased and their sample covariance matches (Bᵀ Σ⁻¹ B)⁻¹ within the sampling
    error of a sample variance, √(2/n) relative (4σ)."""
    rng = np.random.default_rng(2)
    n_draws, n_sub = 20000, 4
    C = np.stack([elongated(n_sub, rng, ratio=3.0) for _ in range(6)])
    theta = rng.uniform(0, np.pi, 6)
    truth = rng.normal(size=(n_sub, 2))
    L = np.linalg.cholesky(C)
    noise = (L[None] @ rng.normal(size=(n_draws, 6, n_sub, 2, 1)))[..., 0]
    x = (rotation(theta)[:, None] @ truth[None, :, :, None])[..., 0][None] + noise
    est = gls_estimate(x, C, theta)
    pred = gls_covariance(C, theta)
    err = est - truth
    sample = np.einsum("nsi,nsj->sij", err, err) / n_draws
    tol = 4 * np.sqrt(2 / n_draws)
    assert np.all(np.abs(err.mean(0)) < 4 * np.sqrt(np.diagonal(pred, axis1=1, axis2=2) / n_draws))
    d = np.diagonal(sample, axis1=1, axis2=2) / np.diagonal(pred, axis1=1, axis2=2)
    assert np.all(np.abs(d - 1) < tol)


def test_bad_shape_is_refused():
    with pytest.raises(ValueError, match="n_sensors, n_subapertures, 2, 2"):
        gls_covariance(np.eye(2)[None])


def test_weights_from_other_covariances():
    """One sensor: any weights leave its measurement as it is. N identical sensors weighted
    alike: Σ/N. The optimal weights (W = Σ) are never worse than others."""
    rng = np.random.default_rng(4)
    C, W = elongated(5, rng, ratio=3.0), elongated(5, rng, ratio=5.0)
    assert np.allclose(gls_covariance(C[None], weighting=W[None]), C, rtol=1e-12)
    for n in (2, 6):
        same = gls_covariance(
            np.broadcast_to(C, (n, 5, 2, 2)), weighting=np.broadcast_to(W, (n, 5, 2, 2))
        )
        assert np.allclose(same, C / n, rtol=1e-12)
    Cs = np.stack([elongated(5, rng) for _ in range(6)])
    Ws = np.stack([elongated(5, rng) for _ in range(6)])
    assert np.allclose(gls_covariance(Cs, weighting=Cs), gls_covariance(Cs), rtol=1e-12)
    best = np.trace(gls_covariance(Cs), axis1=1, axis2=2)
    other = np.trace(gls_covariance(Cs, weighting=Ws), axis1=1, axis2=2)
    assert np.all(best <= other * (1 + 1e-12))


def test_monte_carlo_with_weights_from_other_covariances():
    """Measurements with noise Σ_i combined with the weights of W_i (the GLS estimate of
    :func:`gls_estimate` given W): their sample covariance is G (Σ R_iᵀ W_i⁻¹ Σ_i W_i⁻¹ R_i) G
    within √(2/n) (4σ)."""
    rng = np.random.default_rng(5)
    n_draws, n_sub = 20000, 4
    C = np.stack([elongated(n_sub, rng, ratio=3.0) for _ in range(6)])
    W = np.stack([elongated(n_sub, rng, ratio=2.0) for _ in range(6)])
    theta = rng.uniform(0, np.pi, 6)
    L = np.linalg.cholesky(C)
    noise = (L[None] @ rng.normal(size=(n_draws, 6, n_sub, 2, 1)))[..., 0]
    err = gls_estimate(noise, W, theta)  # zero truth: the estimate is its error
    pred = gls_covariance(C, theta, weighting=W)
    sample = np.einsum("nsi,nsj->sij", err, err) / n_draws
    d = np.diagonal(sample, axis1=1, axis2=2) / np.diagonal(pred, axis1=1, axis2=2)
    assert np.all(np.abs(d - 1) < 4 * np.sqrt(2 / n_draws))
