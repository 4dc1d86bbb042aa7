"""Integrator and noise propagation factor δ: closed forms, the paper's parameters, a scalar
Monte Carlo loop, stability."""

import numpy as np
import pytest
import scipy.linalg

from lgswfs.loop.controller import (
    Integrator,
    UnstableLoopError,
    matrix_noise_covariance,
    modal_noise_factor,
    noise_propagation_factor,
    simulate_scalar_loop,
)


def test_one_frame_delay_matches_the_closed_form():
    """d = 1: δ = g / (2 − g) (the classic integrator result)."""
    for g in (0.1, 0.3, 0.5, 1.0):
        assert Integrator(g, 1).noise_propagation() == pytest.approx(g / (2 - g), rel=1e-10)


def test_paper_controller_gives_0242_not_033():
    assert Integrator(0.3, 2).noise_propagation() == pytest.approx(0.24224, abs=1e-5)
    assert noise_propagation_factor(0.3, 2, 0.33) == 0.33


def test_scalar_monte_carlo_loop_agrees_with_the_transfer_function():
    """var(e)/σ_w² of a simulated loop → δ; tolerance from the variance of a sample variance of
    a Gaussian process with autocorrelation ρ_k: SE = δ √(2 Σ_k ρ_k² / N)."""
    loop = Integrator(0.3, 2)
    delta = loop.noise_propagation()
    n = 200_000
    e = simulate_scalar_loop(loop, n + 100, np.random.default_rng(3))[100:]
    h = loop.noise_impulse_response()
    acf = np.correlate(h, h, mode="full")[h.size - 1 :] / np.sum(h**2)
    se = delta * np.sqrt(2 * (2 * np.sum(acf**2) - 1) / n)
    assert abs(e.var() - delta) < 4 * se


def test_stability_limit_and_refusal():
    """d = 2: poles of z² − z + g, stable for g < 1; an unstable loop has no δ."""
    assert Integrator(0.99, 2).is_stable() and not Integrator(1.01, 2).is_stable()
    assert np.abs(Integrator(0.3, 2).poles()).max() == pytest.approx(np.sqrt(0.3))
    with pytest.raises(ValueError, match="unstable"):
        Integrator(1.2, 2).noise_propagation()
    with pytest.raises(ValueError, match="delay_frames"):
        Integrator(0.3, 0)


@pytest.mark.parametrize("optical_gain", [0.5, 0.8, 1.3])
def test_optical_gain_scales_the_loop_gain_and_the_noise(optical_gain):
    """A sensor of gain og relative to its calibration: var(e)/σ_w² → δ(g·og)/og² (Monte Carlo,
    the same standard error as above with the NTF of the loop at gain g·og)."""
    loop = Integrator(0.3, 2)
    expected = modal_noise_factor(0.3, 2, optical_gain)
    assert expected == pytest.approx(
        Integrator(0.3 * optical_gain, 2).noise_propagation() / optical_gain**2
    )
    n = 200_000
    e = simulate_scalar_loop(loop, n + 200, np.random.default_rng(5), optical_gain=optical_gain)
    e = e[200:]
    h = loop.noise_impulse_response(optical_gain=optical_gain)
    acf = np.correlate(h, h, mode="full")[h.size - 1 :] / np.sum(h**2)
    se = expected * np.sqrt(2 * (2 * np.sum(acf**2) - 1) / n)
    assert abs(e.var() - expected) < 4 * se


def test_noise_propagations_are_the_scalar_ones_exactly():
    """The vectorised δ of many optical gains (lengths from 64 to ~4·10⁴ terms, out of order,
    repeated) is each gain's own :meth:`Integrator.noise_propagation`, bit for bit; an unstable
    gain among them is refused."""
    loop = Integrator(0.3, 2)
    og = np.concatenate([np.geomspace(0.1, 3.0, 40), [1.0, 0.5, 1.0, 2.9]])
    og = np.random.default_rng(3).permutation(og)
    np.testing.assert_array_equal(
        loop.noise_propagations(og, chunk=7), [loop.noise_propagation(v) for v in og]
    )
    with pytest.raises(UnstableLoopError):
        loop.noise_propagations(np.array([1.0, 4.0]))


def test_modal_noise_factor_shape_and_refusals():
    og = np.array([[1.0, 0.9], [0.5, 1.0]])
    out = modal_noise_factor(0.3, 2, og)
    assert out.shape == og.shape and out[0, 0] == out[1, 1] == pytest.approx(0.24224, abs=1e-5)
    assert out[1, 0] > out[0, 1] > out[0, 0]  # a lower optical gain propagates more noise
    with pytest.raises(ValueError, match="positive"):
        modal_noise_factor(0.3, 2, [0.0])
    with pytest.raises(ValueError, match="unstable"):
        modal_noise_factor(0.3, 2, [4.0])  # g·og = 1.2 > 1


def test_matrix_response_noise_covariance_against_a_vector_monte_carlo():
    """A sensor whose modal response G has cross-talk: the residual covariance of the Lyapunov
    solution against a simulated vector loop (trace within 4 batch-means standard errors), and
    the diagonal case against δ(g·g_i)/g_i²."""
    g_diag = np.array([1.0, 0.7, 0.4])
    S = np.diag([1.0, 2.0, 0.5])
    P = matrix_noise_covariance(0.3, 2, np.diag(g_diag), S)
    np.testing.assert_allclose(np.diag(P), modal_noise_factor(0.3, 2, g_diag) * np.diag(S))
    rng = np.random.default_rng(8)
    n = 4
    G = 0.6 * np.eye(n) + 0.15 * rng.normal(size=(n, n))
    S = np.cov(rng.normal(size=(n, 3 * n)))
    want = np.trace(matrix_noise_covariance(0.3, 2, G, S))
    frames, batch = 200_000, 2_000
    L = np.linalg.cholesky(S)
    w = rng.normal(size=(frames, n)) @ L.T
    u = np.zeros((frames, n))
    for k in range(frames):
        e = -u[k - 2] if k >= 2 else np.zeros(n)
        u[k] = (u[k - 1] if k else 0.0) + 0.3 * (G @ e + w[k])
    tr = (u[1000:] ** 2).sum(axis=1)
    b = tr[: tr.size // batch * batch].reshape(-1, batch).mean(axis=1)
    assert abs(b.mean() - want) < 4 * b.std(ddof=1) / np.sqrt(b.size)
    with pytest.raises(ValueError, match="unstable"):
        matrix_noise_covariance(0.3, 2, 5 * np.eye(2), np.eye(2))


def _lyapunov_covariance(gain, d, G, S):
    """The stacked loop's stationary covariance by the discrete Lyapunov equation (the direct
    O((d n)³) route), u_k's block."""
    n = G.shape[0]
    A = np.zeros((d * n, d * n))
    A[:n, :n] = np.eye(n)
    A[:n, (d - 1) * n :] -= gain * G
    for b in range(1, d):
        A[b * n : (b + 1) * n, (b - 1) * n : b * n] = np.eye(n)
    B = np.zeros((d * n, n))
    B[:n] = gain * np.eye(n)
    return scipy.linalg.solve_discrete_lyapunov(A, B @ S @ B.T)[:n, :n]


@pytest.mark.parametrize("delay", [1, 2, 3])
def test_matrix_noise_covariance_against_the_lyapunov_equation(delay):
    """The eigen-decomposition route against the Lyapunov equation of the stacked loop, for a
    response with cross-talk and complex eigenvalues and a correlated noise, to round-off; and
    at g·g_i = 1/4 with d = 2, where the two poles of the mode coincide."""
    rng = np.random.default_rng(delay)
    n = 6
    G = 0.6 * np.eye(n) + 0.1 * rng.normal(size=(n, n))
    X = rng.normal(size=(n, 2 * n))
    S = X @ X.T / n
    np.testing.assert_allclose(
        matrix_noise_covariance(0.3, delay, G, S),
        _lyapunov_covariance(0.3, delay, G, S),
        atol=1e-12,
        rtol=1e-10,
    )
    if delay == 2:
        G = np.diag([0.25 / 0.3, 0.5])
        np.testing.assert_allclose(
            np.diag(matrix_noise_covariance(0.3, 2, G, np.eye(2))),
            modal_noise_factor(0.3, 2, np.diag(G)),
            rtol=1e-6,
        )
