"""Phase screens: structure function against von Kármán theory within the Monte Carlo error."""

import numpy as np
import pytest

from lgswfs.atmosphere.phase_screens import phase_screens
from lgswfs.atmosphere.turbulence import structure_function

R0, L0, DX, N_PIX, N_SCREENS = 0.15, 25.0, 1 / 16, 256, 200
LAGS = [1, 2, 4, 8, 16, 32, 64]  # pixels: 6 cm to 4 m (a quarter of the 16 m screen)


def per_screen_structure_function(screens: np.ndarray, lag: int) -> np.ndarray:
    """D(lag) of each screen, averaged over x and y separations, shape (n_screens,)."""
    dx = (screens[:, :, lag:] - screens[:, :, :-lag]) ** 2
    dy = (screens[:, lag:, :] - screens[:, :-lag, :]) ** 2
    return 0.5 * (dx.mean(axis=(1, 2)) + dy.mean(axis=(1, 2)))


@pytest.fixture(scope="module")
def screens():
    return phase_screens(N_PIX, DX, R0, L0, N_SCREENS, np.random.default_rng(11))


@pytest.mark.slow
def test_shape_and_zero_mean(screens):
    assert screens.shape == (N_SCREENS, N_PIX, N_PIX)
    assert np.abs(screens.mean(axis=(1, 2))).max() < 1e-10


@pytest.mark.slow
@pytest.mark.parametrize("lag", LAGS)
def test_structure_function_matches_theory(screens, lag):
    """Mean over screens within 3 standard errors (the spread of per-screen estimates / √N)."""
    d = per_screen_structure_function(screens, lag)
    theory = structure_function(lag * DX, R0, L0)
    stderr = d.std(ddof=1) / np.sqrt(d.size)
    assert abs(d.mean() - theory) < 3 * stderr, (d.mean() / theory, stderr / theory)


def test_without_corrections_the_test_fails():
    """The same test detects the known defects of the bare FFT method: missing power beyond
    Nyquist (short lags) and below 1/L (long lags)."""
    s = phase_screens(
        N_PIX, DX, R0, L0, N_SCREENS, np.random.default_rng(11), subharmonic_levels=0, aliases=0
    )
    for lag in (1, 64):
        d = per_screen_structure_function(s, lag)
        theory = structure_function(lag * DX, R0, L0)
        assert abs(d.mean() - theory) > 3 * d.std(ddof=1) / np.sqrt(d.size)


def test_seeded():
    a = phase_screens(32, 0.1, R0, L0, 3, np.random.default_rng(5))
    b = phase_screens(32, 0.1, R0, L0, 3, np.random.default_rng(5))
    np.testing.assert_array_equal(a, b)


def test_scales_with_r0():
    """Same draws at another r0: the phase scales as r0^(−5/6)."""
    a = phase_screens(32, 0.1, 0.1, L0, 2, np.random.default_rng(5))
    b = phase_screens(32, 0.1, 0.2, L0, 2, np.random.default_rng(5))
    np.testing.assert_allclose(b, a * 2 ** (-5 / 6), rtol=1e-10, atol=1e-12)
