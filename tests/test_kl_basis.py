"""Modal basis: orthonormality, tip/tilt/focus first, KL statistics against phase screens."""

import numpy as np
import pytest

from lgswfs.atmosphere.phase_screens import phase_screens
from lgswfs.atmosphere.turbulence import phase_covariance, r0_at_wavelength
from lgswfs.optics.deformable_mirror import DeformableMirror
from lgswfs.optics.modal_basis import evaluate_modes, influence_covariance, kl_basis
from lgswfs.optics.pupil import PupilGrid
from lgswfs.optics.zernike import zernike

R0_SENSING = r0_at_wavelength(0.15, 500e-9, 589e-9)  # as the basis_8m fixture
L0 = 25.0


@pytest.fixture(scope="module")
def maps(basis_8m):
    dm, grid, basis = basis_8m
    mask = grid.mask()
    return evaluate_modes(basis.m2c, dm, grid)[:, mask], mask


def test_orthonormal_on_the_pupil(maps):
    A, mask = maps
    gram = A @ A.T / mask.sum()
    assert np.abs(gram - np.eye(A.shape[0])).max() < 1e-6


def test_zero_mean(maps):
    A, _ = maps
    assert np.abs(A.mean(axis=1)).max() < 1e-8


def test_first_modes_are_tip_tilt_focus_with_positive_sign(maps, basis_8m):
    """Modes 1-3 correlate with Zernike tip (along x), tilt (along y) and focus, positively."""
    A, mask = maps
    _, grid, basis = basis_8m
    x, y = grid.meshgrid()
    for k, j in enumerate((2, 3, 4)):
        z = zernike(j, x[mask], y[mask], grid.diameter / 2)
        z = z - z.mean()
        corr = A[k] @ z / np.linalg.norm(A[k]) / np.linalg.norm(z)
        assert corr > 0.99
    assert basis.kind[:4] == ["tip", "tilt", "focus", "KL"]
    # sign convention: positive tip increases with x, positive tilt with y
    assert np.polyfit(x[mask], A[0], 1)[0] > 0
    assert np.polyfit(y[mask], A[1], 1)[0] > 0


def test_kl_variances_decrease_and_follow_kolmogorov(basis_8m):
    _, _, basis = basis_8m
    kl = basis.variance[3:]
    assert np.all(np.diff(kl) <= 1e-9 * kl[:-1])
    # above the outer-scale knee and below the DM cut-off, λ_j ∝ j^(−11/6) (Noll 1976 asymptote)
    j = np.arange(4, 4 + kl.size)
    sel = (j >= 20) & (j <= 150)
    slope = np.polyfit(np.log(j[sel]), np.log(kl[sel]), 1)[0]
    assert slope == pytest.approx(-11 / 6, abs=0.15)


@pytest.mark.slow
def test_kl_variances_match_phase_screens(maps, basis_8m):
    """Monte Carlo: project independent von Kármán screens (FFT method, an independent code path)
    on the modes. The sample variance of each coefficient is unbiased with relative standard error
    √(2/N); averaged over a block of n modes, √(2/(N n)). KL coefficients are uncorrelated."""
    A, mask = maps
    _, grid, basis = basis_8m
    n_screens = 400
    n = grid.n_pixels
    screens = phase_screens(
        4 * n, grid.pixel_size, R0_SENSING, L0, n_screens, np.random.default_rng(3)
    )
    pupil_phase = screens[:, 3 * n // 2 : 5 * n // 2, 3 * n // 2 : 5 * n // 2][:, mask]
    coeffs = pupil_phase @ A.T / mask.sum()
    ratio = coeffs.var(axis=0, ddof=1) / basis.variance
    for lo, hi in [(0, 3), (3, 10), (10, 30), (30, 100), (100, 200)]:
        err = np.sqrt(2 / (n_screens * (hi - lo)))
        assert abs(ratio[lo:hi].mean() - 1) < 3 * err, (lo, hi, ratio[lo:hi].mean(), err)
    corr = np.corrcoef(coeffs[:, 3:30].T) - np.eye(27)
    assert np.abs(corr).max() < 4.5 / np.sqrt(n_screens)


def test_fourier_covariance_equals_brute_force():
    """The FFT-convolution covariance equals Fᵀ B F / n_p² with B the dense pixel covariance
    (affordable on a tiny pupil), up to the constant B(0) the FFT kernel leaves out."""
    dm = DeformableMirror(2.0, 4, 0.35, 0.3)
    grid = PupilGrid(2.0, 16)
    mask = grid.mask()
    x, y = grid.meshgrid()
    F = dm.influence_matrix(grid.coordinates, mask).toarray()
    n_p = mask.sum()
    r = np.hypot(x[mask][:, None] - x[mask][None, :], y[mask][:, None] - y[mask][None, :])
    brute = F.T @ phase_covariance(r, 0.1, 20.0) @ F / n_p**2
    fast = influence_covariance(F, mask, grid.pixel_size, 0.1, 20.0, chunk=5, progress=False)
    w = F.sum(axis=0) / n_p
    b0 = phase_covariance(0.0, 0.1, 20.0)
    np.testing.assert_allclose(
        fast + b0 * np.outer(w, w), brute, rtol=1e-9, atol=1e-9 * np.abs(brute).max()
    )


def test_too_many_modes_is_refused():
    dm = DeformableMirror(2.0, 4, 0.35, 0.3)
    with pytest.raises(ValueError, match="n_modes"):
        kl_basis(dm, PupilGrid(2.0, 16), 0.1, 20.0, dm.n_valid, progress=False)


def test_deterministic():
    dm = DeformableMirror(2.0, 4, 0.35, 0.3)
    a = kl_basis(dm, PupilGrid(2.0, 16), 0.1, 20.0, 12, progress=False)
    b = kl_basis(dm, PupilGrid(2.0, 16), 0.1, 20.0, 12, progress=False)
    np.testing.assert_array_equal(a.m2c, b.m2c)
