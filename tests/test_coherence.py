"""Long-exposure coherence of residual phases (optics.coherence): the flat wavefront, a
random-tilt ensemble (J Gaussian in closed form), white residuals (J at the coherent floor),
and the sign convention (a tilt puts the spread where the forward transform puts the PSF)."""

import numpy as np
import pytest

from lgswfs.optics.coherence import residual_coherence

N_PUP = 16
N_FFT = 32


def disc(n: int = N_PUP) -> np.ndarray:
    c = np.arange(n) + 0.5 - n / 2
    return np.hypot(*np.meshgrid(c, c)) <= n / 2


def test_flat_wavefront_is_fully_coherent():
    coh = residual_coherence(np.zeros((2, N_PUP, N_PUP)), disc(), N_FFT)
    assert coh.floor == pytest.approx(1.0)
    assert coh.variance == 0.0
    np.testing.assert_allclose(coh.coherence, 1.0, atol=1e-12)
    spread = coh.spread()
    assert spread[0, 0] == pytest.approx(1.0, abs=1e-12)
    assert spread.sum() == pytest.approx(1.0, abs=1e-12)


def test_random_tilts_give_a_gaussian_coherence():
    """φ = a x with a ~ N(0, s²) rad per pupil sample: J(ρ) = E[e^{i a ρ_x}] = e^{−s²ρ_x²/2}.
    Each draw's J is exactly e^{i a ρ_x}; the mean of S draws has a standard error
    √((1 − e^{−s²ρ²})² / 2 / S) per component at most 1/√(2S): tolerance 5/√(2S)."""
    p = disc()
    s, n = 0.15, 2000
    a = np.random.default_rng(4).normal(0.0, s, n)
    x = np.arange(N_PUP)[None, :] * np.ones((N_PUP, 1))
    coh = residual_coherence(a[:, None, None] * x[None], p, N_FFT)
    rho = np.arange(1, 8)
    expected = np.exp(-(s**2) * rho**2 / 2)
    np.testing.assert_allclose(coh.coherence[0, rho].real, expected, atol=5 / np.sqrt(2 * n))
    np.testing.assert_allclose(coh.coherence[rho, 0].real, 1.0, atol=1e-12)  # no tilt along y


def test_white_residual_sits_on_the_coherent_floor():
    """Independent pixels of variance σ²: J(ρ ≠ 0) = e^{−σ²} exactly, the floor too."""
    p = disc()
    sigma2, n = 0.5, 400
    res = np.random.default_rng(5).normal(0.0, np.sqrt(sigma2), (n, N_PUP, N_PUP))
    coh = residual_coherence(res, p, N_FFT)
    assert coh.variance == pytest.approx(sigma2, rel=0.02)
    assert coh.floor == pytest.approx(np.exp(-sigma2), abs=0.02)
    j = coh.coherence.real.copy()
    j[0, 0] = np.nan
    assert np.nanmax(np.abs(j - np.exp(-sigma2))) < 0.05


def test_a_tilt_puts_the_spread_where_the_forward_transform_puts_the_psf():
    """φ = 2π u₀ x / n_fft moves the PSF of the forward transform to focal sample u₀ (x: +3,
    y: −2); the spread (most of it, the rest the truncation's ringing) peaks there."""
    p = disc()
    yy, xx = np.mgrid[:N_PUP, :N_PUP]
    phase = 2 * np.pi * (3 * xx - 2 * yy) / N_FFT
    spread = residual_coherence(phase[None], p, N_FFT, min_overlap=0.01).spread()
    assert np.unravel_index(np.argmax(spread), spread.shape) == (N_FFT - 2, 3)
    psf = np.abs(np.fft.fft2(np.exp(1j * phase) * p, s=(N_FFT, N_FFT))) ** 2
    assert np.unravel_index(np.argmax(psf), psf.shape) == (N_FFT - 2, 3)


def test_refuses_a_grid_that_wraps():
    with pytest.raises(ValueError, match="wraps"):
        residual_coherence(np.zeros((1, N_PUP, N_PUP)), disc(), N_PUP)
