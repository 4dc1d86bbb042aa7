"""The loop-noise diagnostics against exact results: push-pull optical gains of linear and
non-linear sensors, the injected noise's covariance, and a loop whose sensor has an optical gain
g_i propagating δ(g·g_i)/g_i² of its measurement noise (Monte Carlo with the standard error of a
sample variance of the loop's autocorrelated residual)."""

from dataclasses import dataclass

import numpy as np
import pytest
import scipy.sparse as sp

from lgswfs.loop.controller import Integrator, modal_noise_factor
from lgswfs.loop.end_to_end import ClosedLoop, Convergence, InjectedNoiseSensor
from lgswfs.loop.optical_gains import push_pull_gains

N = 24


def _pupil_and_maps(n_modes: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A round pupil and ``n_modes`` orthonormal maps on it (1 rad RMS each, piston-free), and
    one more piston-free map orthogonal to them (the part of a screen the modes cannot fit)."""
    y, x = np.mgrid[:N, :N] - (N - 1) / 2
    pupil = x**2 + y**2 <= (N / 2) ** 2
    n_px = int(pupil.sum())
    a = np.column_stack(
        [np.ones(n_px), np.random.default_rng(seed).normal(size=(n_px, n_modes + 1))]
    )
    q, _ = np.linalg.qr(a)
    return pupil, q[:, 1:] * np.sqrt(n_px)


@dataclass
class ScaledModalSensor:
    """Measures ``gain`` × the modal coefficients of the phase (noiseless): a sensor whose
    optical gain is ``gain`` for every mode, about any phase."""

    maps: np.ndarray
    pupil: np.ndarray
    gain: float = 1.0
    samples: int = 1
    sensor_model: str = "toy"
    estimator: str = "toy"

    def measure(self, phase, n_photons, ron, rng):
        return self.gain * (self.maps.T @ phase[self.pupil]) / self.pupil.sum()


def _field(pupil, maps, coefficients):
    out = np.zeros(pupil.shape)
    out[pupil] = maps @ coefficients
    return out


def test_push_pull_gain_of_a_linear_sensor_is_its_scale_about_any_residual():
    pupil, maps = _pupil_and_maps(5)
    maps = maps[:, :5]
    sensor = ScaledModalSensor(maps, pupil, gain=0.8)
    rng = np.random.default_rng(1)
    snaps = np.stack([_field(pupil, maps, rng.normal(0, 2, 5)) for _ in range(3)])
    z = np.stack([_field(pupil, maps, np.eye(5)[i]) for i in range(5)])
    g = push_pull_gains(lambda p: sensor.measure(p, None, 0, None), snaps, z, np.arange(5), 0.1)
    np.testing.assert_allclose(g, 0.8, rtol=1e-12)


def test_push_pull_gain_of_a_saturating_sensor_is_its_derivative_about_the_residual():
    """y = tanh(B a) of the modal coefficients a, reconstructed with R = B⁻¹ (its calibration at
    a = 0): g_i(e) = [B⁻¹ diag(1 − tanh²(B a_e)) B]_ii, to O(amplitude²)."""
    n = 4
    pupil, maps = _pupil_and_maps(n)
    maps = maps[:, :n]
    B = np.eye(n) + 0.3 * np.random.default_rng(2).normal(size=(n, n))
    R = np.linalg.inv(B)

    def response(phase):
        a = maps.T @ phase[pupil] / pupil.sum()
        return R @ np.tanh(B @ a)

    a_e = np.array([0.4, -0.7, 0.2, 0.9])
    snaps = _field(pupil, maps, a_e)[None]
    z = np.stack([_field(pupil, maps, np.eye(n)[i]) for i in range(n)])
    amplitude = 1e-3
    g = push_pull_gains(response, snaps, z, np.arange(n), amplitude)[0]
    exact = np.diag(R @ np.diag(1 - np.tanh(B @ a_e) ** 2) @ B)
    # central difference: error ≤ a² max|f'''|/6 per measurement, |f'''| ≤ 2 |B|³ for tanh
    bound = amplitude**2 / 6 * 2 * np.abs(R).sum(axis=1) * np.abs(B).max() ** 3 * n**3
    assert np.all(np.abs(g - exact) <= bound)
    assert np.all(exact < 1)  # a saturating sensor loses gain about a residual
    flat = push_pull_gains(response, np.zeros_like(snaps), z, np.arange(n), amplitude)[0]
    np.testing.assert_allclose(flat, 1.0, atol=1e-6)


def test_injected_noise_has_the_model_covariance():
    """Sample covariance of many draws against (σ_RON/N)² L_R L_Rᵀ + L_γ L_γᵀ / N: each entry
    within 5 standard errors of a Gaussian sample covariance, SE² = (C_ij² + C_ii C_jj)/n."""
    pupil, maps = _pupil_and_maps(3)
    maps = maps[:, :3]
    base = ScaledModalSensor(maps, pupil)
    L_ron = sp.csr_matrix(np.array([[1.0, 0, 0], [0.5, 2.0, 0], [0, 0, 0.5]]))
    L_ph = sp.diags([0.3, 0.2, 1.0]).tocsr()
    sensor = InjectedNoiseSensor(base, L_ron, L_ph, photon_fraction=0.5)
    n_ph, ron, n = 200.0, 3.0, 40_000
    rng = np.random.default_rng(4)
    y = np.array([sensor.measure(np.zeros((N, N)), n_ph, ron, rng) for _ in range(n)])
    N_eff = n_ph * 0.5
    C = (ron / N_eff) ** 2 * (L_ron @ L_ron.T).toarray() + (L_ph @ L_ph.T).toarray() / N_eff
    se = np.sqrt((C**2 + np.outer(np.diag(C), np.diag(C))) / n)
    assert np.all(np.abs(np.cov(y.T) - C) < 5 * se)
    np.testing.assert_array_equal(sensor.measure(np.zeros((N, N)), None, ron, rng), 0.0)
    assert sensor.estimator == "injected_gaussian_model_covariance"


@pytest.mark.parametrize("optical_gain", [1.0, 0.6])
def test_loop_with_an_optical_gain_propagates_the_predicted_noise(optical_gain):
    """A screen with a part the modes cannot fit (variance 1 rad²), white noise of variance σ² per mode
    injected after a sensor of gain g_i: the residual variance → 1 + n_modes · δ(g·g_i)/g_i² · σ²
    (the modes are orthonormal, piston-free and orthogonal to the screen), and the push-pull
    gains about the loop's own residual snapshots are g_i."""
    n_modes, sigma = 6, 0.05
    pupil, all_maps = _pupil_and_maps(n_modes, seed=3)
    maps, unfit = all_maps[:, :n_modes], all_maps[:, n_modes]
    base = ScaledModalSensor(maps, pupil, gain=optical_gain)
    eye = sp.identity(n_modes, format="csr")
    # N = 1 photon, RON 0: the noise is L_γ z with L_γ = σ 𝟙
    sensor = InjectedNoiseSensor(base, 0 * eye, sigma * eye, photon_fraction=1.0)
    loop = ClosedLoop(
        screen=_field(pupil, np.column_stack([unfit, maps]), np.r_[1.0, np.full(n_modes, 0.8)]),
        pupil=pupil,
        mode_operator=lambda u: maps @ u,
        sensor=sensor,
        science_samples=1,
        reconstructor=np.eye(n_modes),
        controlled=np.arange(n_modes),
        controller=Integrator(0.3, 2),
        n_modes=n_modes,
    )
    frames = 20_000
    cv = Convergence(50, 50, 5, frames, relative_tolerance=0, strehl_tolerance=0)
    res = loop.run(1.0, 0.0, np.random.default_rng(6), cv, progress=False, snapshot_every=5000)
    per_mode = modal_noise_factor(0.3, 2, optical_gain) * sigma**2
    expected = 1.0 + n_modes * per_mode
    h = Integrator(0.3, 2).noise_impulse_response(optical_gain=optical_gain)
    acf = np.correlate(h, h, mode="full")[h.size - 1 :] / np.sum(h**2)
    kept = frames - 50
    # the residual variance is a sum of n_modes independent squared AR processes (ddof of np.var
    # over the pupil is negligible): SE of its mean = per_mode √(2 n_modes Σ_k ρ_k² / kept)
    se = per_mode * np.sqrt(2 * n_modes * (2 * np.sum(acf**2) - 1) / kept)
    assert abs(res.mean - expected) < 4 * se
    assert res.snapshots.shape == (4, N, N)
    z = np.stack([_field(pupil, maps, np.eye(n_modes)[i]) for i in range(n_modes)])
    g = push_pull_gains(
        lambda p: base.measure(p, None, 0, None), res.snapshots, z, np.arange(n_modes), 0.01
    )
    np.testing.assert_allclose(g, optical_gain, rtol=1e-10)


def test_push_pull_matrix_recovers_a_coupled_linear_response():
    """y = C a (C with cross-talk), R = 𝟙: the push-pull matrix is C about any residual, and
    its diagonal the push-pull gains."""
    from lgswfs.loop.optical_gains import push_pull_matrix

    n = 4
    pupil, maps = _pupil_and_maps(n)
    maps = maps[:, :n]
    C = 0.7 * np.eye(n) + 0.1 * np.random.default_rng(9).normal(size=(n, n))

    def response(phase):
        return C @ (maps.T @ phase[pupil] / pupil.sum())

    snaps = np.stack([_field(pupil, maps, np.random.default_rng(s).normal(size=n)) for s in (1, 2)])
    z = np.stack([_field(pupil, maps, np.eye(n)[i]) for i in range(n)])
    G = push_pull_matrix(response, snaps, z, 0.05)
    np.testing.assert_allclose(G, C, atol=1e-12)
    np.testing.assert_allclose(
        push_pull_gains(response, snaps, z, np.arange(n), 0.05).mean(0), np.diag(C), atol=1e-12
    )


def test_residual_model_delta_is_its_noise_over_the_linear_sum():
    """The table's residual-model δ: the noise-model dataset's noise at the case's magnitudes
    over the case's Σσ²_i; NaN where the model did not converge or there is none."""
    import xarray as xr

    from lgswfs.stages.loop_noise import residual_model_delta

    case = xr.Dataset(
        {"model_sigma2_total": ("magnitude", [0.5, 2.0])}, coords={"magnitude": [12.0, 13.0]}
    )
    model = xr.Dataset(
        {
            "model_noise_residual": ("magnitude", [0.01, 0.2, 0.9, 50.0]),
            "model_converged": ("magnitude", np.array([1, 1, 1, 0], dtype=np.int8)),
        },
        coords={"magnitude": [10.0, 12.0, 13.0, 14.0]},
    )
    np.testing.assert_allclose(residual_model_delta(case, model), [0.4, 0.45])
    late = case.assign_coords(magnitude=[13.0, 14.0])
    np.testing.assert_allclose(residual_model_delta(late, model), [0.9 / 0.5, np.nan])
    assert np.isnan(residual_model_delta(case, None)).all()
