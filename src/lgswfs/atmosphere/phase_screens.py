"""Von Kármán phase screens by the FFT method with subharmonic low-order correction.

The FFT method (McGlamery 1976) draws complex Gaussian Fourier coefficients with variance
Φ(f) Δf² on the screen's frequency grid; it misses the power below Δf = 1/(N dx). The
subharmonic method (Lane, Glindemann & Dainty 1992) adds, for levels p = 1…P, the 8 frequencies
(m, n) Δf / 3^p, (m, n) ∈ {−1, 0, 1}² \\ (0, 0), with variance Φ Δf_p². The power above Nyquist is
folded back (the pixels are point samples), so the structure function is right at one pixel.
A screen is periodic: its structure function falls short of the theory at lags approaching half
its size, so draw screens a few times larger than the largest separation of interest and crop.
The real and imaginary parts of one complex draw are two independent screens.
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from .turbulence import phase_psd


def phase_screens(
    n_pixels: int,
    pixel_size: float,
    r0: float,
    L0: float,
    n_screens: int,
    rng: np.random.Generator,
    subharmonic_levels: int = 3,
    aliases: int = 4,
    workers: int | None = None,
) -> np.ndarray:
    """Independent von Kármán phase screens.

    Parameters
    ----------
    n_pixels : int
        Screen size, pixels (square).
    pixel_size : float
        Pixel pitch, m.
    r0, L0 : float
        Fried parameter and outer scale, m, at the wavelength of the returned phase.
    n_screens : int
        Number of screens.
    rng : numpy.random.Generator
        Source of randomness (seed it from the config).
    subharmonic_levels : int
        Number of subharmonic levels P (0 disables the low-order correction).
    aliases : int
        Aliased spectral copies folded in along each axis (0: the PSD truncated at Nyquist).
    workers : int, optional
        Threads for the FFT.

    Returns
    -------
    numpy.ndarray
        Phase, rad, shape (n_screens, n_pixels, n_pixels) indexed [screen, y, x]; each screen has
        zero mean.
    """
    if n_screens < 1:
        raise ValueError("n_screens must be >= 1")
    n = int(n_pixels)
    df = 1.0 / (n * pixel_size)
    f1 = scipy.fft.fftfreq(n, pixel_size)
    fx, fy = np.meshgrid(f1, f1, indexing="xy")
    # The pixels are point samples of a continuous field: their spectrum is the PSD folded over
    # the sampling frequency (aliased power beyond Nyquist), which makes lag statistics exact on
    # the lattice instead of short of the high-frequency power.
    fs = 1.0 / pixel_size
    psd = np.zeros_like(fx)
    for kx in range(-aliases, aliases + 1):
        for ky in range(-aliases, aliases + 1):
            psd += phase_psd(np.hypot(fx + kx * fs, fy + ky * fs), r0, L0)
    amplitude = np.sqrt(psd) * df
    amplitude[0, 0] = 0.0  # no piston
    n_complex = (n_screens + 1) // 2
    coeffs = rng.standard_normal((n_complex, n, n)) + 1j * rng.standard_normal((n_complex, n, n))
    coeffs *= amplitude
    # phi(x) = sum_f c(f) exp(2 i pi f x): an inverse DFT times n²
    screens = scipy.fft.ifft2(coeffs, workers=workers, overwrite_x=True) * (n * n)

    if subharmonic_levels > 0:
        x = (np.arange(n) - n / 2) * pixel_size
        xx, yy = np.meshgrid(x, x, indexing="xy")
        low = np.zeros((n_complex, n, n), dtype=complex)
        mn = [(m, k) for m in (-1, 0, 1) for k in (-1, 0, 1) if (m, k) != (0, 0)]
        for p in range(1, subharmonic_levels + 1):
            dfp = df / 3**p
            for m, k in mn:
                fxp, fyp = m * dfp, k * dfp
                amp = np.sqrt(phase_psd(np.hypot(fxp, fyp), r0, L0)) * dfp
                c = (rng.standard_normal(n_complex) + 1j * rng.standard_normal(n_complex)) * amp
                low += c[:, None, None] * np.exp(2j * np.pi * (fxp * xx + fyp * yy))[None]
        screens += low

    out = np.concatenate([screens.real, screens.imag])[:n_screens]
    out -= out.mean(axis=(1, 2), keepdims=True)
    return out
