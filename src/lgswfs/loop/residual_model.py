"""The noise model at the closed-loop residual (``noise_model: residual``, issue 21).

The linear model propagates the measurement noise of a sensor calibrated on a flat wavefront
through the controller: per frame, a residual noise variance δ(g) σ²_i in mode i. A loop runs at
a residual, not at a flat wavefront, and there the sensor answers mode i with an optical gain
g_i < 1 and its photon noise is that of the residual's intensity. The loop's effective gain is
then g·g_i and it sees its noise in units of n/g_i: the residual noise of mode i is

    v_i = δ(g·g_i) / g_i² · σ²_i(residual)            (:func:`~lgswfs.loop.controller.modal_noise_factor`)

The residual depends on the noise, so the model is solved per magnitude as a fixed point
(:meth:`ResidualNoiseModel.solve`):

1. residual phases r = φ_fit + Σ_i (e_i + n_i) z_i: the fitting residual of independent
   von Kármán screens (what the modes cannot fit, :func:`fitting_residuals`), the static
   aliasing error the loop converges to on them, e = −a/g_i with a = R y(φ_fit) the
   reconstructed signal of the fitting residual, and Gaussian noise errors n_i of variance v_i;
2. the optical gains about them from their coherence (:class:`~lgswfs.pyramid.ResidualOpticalGains`,
   the convolutional model) and the photon noise of their mean intensity;
3. v_i from (1) with those; repeat from 1 until Σ v_i changes by less than ``tolerance``.

Nothing is taken from a loop: the screens are the model's own (their seeds are not the loops'),
the only inputs are the sensor's model, its interaction matrix and reconstructor, the controller
and the photometry. Where no fixed point exists below ``max_noise`` rad² (the gains collapse as
fast as the noise grows), the model says the loop does not converge (``converged`` False).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..optics.coherence import residual_coherence
from .controller import modal_noise_factor


def fitting_residuals(screens: np.ndarray, mode_maps: np.ndarray, pupil: np.ndarray) -> np.ndarray:
    """What the modes cannot fit of each screen: φ − Σ c_i z_i, c the least-squares fit over
    the pupil with piston free, rad, zero outside the pupil.

    Parameters
    ----------
    screens : numpy.ndarray
        Phases, rad, (n_screens, n, n).
    mode_maps : numpy.ndarray
        The mirror's modes on the same grid, rad, (n_modes, n, n).
    pupil : numpy.ndarray
        Boolean pupil, (n, n).

    Returns
    -------
    numpy.ndarray
        (n_screens, n, n), piston removed.
    """
    p = np.asarray(pupil, dtype=bool)
    B = np.asarray(mode_maps, dtype=float)[:, p].T
    B = np.column_stack([B, np.ones(B.shape[0])])  # piston is free
    phi = np.asarray(screens, dtype=float)[:, p].T
    coef, *_ = np.linalg.lstsq(B, phi, rcond=None)
    out = np.zeros(np.shape(screens))
    out[:, p] = (phi - B @ coef).T
    return out


@dataclass(frozen=True)
class ResidualState:
    """The model's fixed point at one magnitude.

    Attributes
    ----------
    noise : numpy.ndarray
        v_i, residual noise variance of each controlled mode, rad², (n_controlled,).
    optical_gains : numpy.ndarray
        g_i about the residual, (n_controlled,).
    measurement_noise : numpy.ndarray
        σ²_i, the reconstructed measurement noise per frame about the residual, rad²,
        (n_controlled,).
    residual_variance : float
        Mean pupil variance of the model's residual phases (fitting + aliasing + noise), rad².
    iterations : int
        Fixed-point iterations done.
    converged : bool
        False where no fixed point was found below ``max_noise``.
    """

    noise: np.ndarray
    optical_gains: np.ndarray
    measurement_noise: np.ndarray
    residual_variance: float
    iterations: int
    converged: bool


@dataclass
class PyramidNoise:
    """A pyramid's optical gains and measurement noise about residual phases.

    Parameters
    ----------
    signal : callable
        Noiseless reduced intensity of a phase on the sensor's pupil grid (rad, (n, n)) →
        ΔI, (n_measurements,).
    optical_gains : callable
        Coherence of residuals (:class:`~lgswfs.optics.coherence.ResidualCoherence`) → g_i of
        the controlled modes (:class:`~lgswfs.pyramid.ResidualOpticalGains`).
    pupil : numpy.ndarray
        Boolean pupil of the sensor's grid, (n, n).
    n_fft : int
        The sensor's FFT size (the coherence's grid).
    reconstructor : numpy.ndarray
        R, (n_controlled, n_measurements).
    reference_intensity : numpy.ndarray
        I0 on the flat wavefront, per photon in the measurement pixels, (n_measurements,).
    photon_fraction : float
        Share of the pupil's photons in the measurement pixels.
    """

    signal: Callable[[np.ndarray], np.ndarray]
    optical_gains: Callable
    pupil: np.ndarray
    n_fft: int
    reconstructor: np.ndarray
    reference_intensity: np.ndarray
    photon_fraction: float

    def __post_init__(self) -> None:
        self._ron_diag = np.einsum("ij,ij->i", self.reconstructor, self.reconstructor)

    def gains(self, residuals: np.ndarray) -> np.ndarray:
        """g_i about the residuals (rad, (n_res, n, n)) from their coherence, (n_controlled,)."""
        return self.optical_gains(residual_coherence(residuals, self.pupil, self.n_fft))

    def measurement_noise(self, residuals: np.ndarray, n_photons: float, ron: float):
        """σ²_i per frame about the residuals: RON of the pixels and photon noise of their mean
        intensity, through R, rad², (n_controlled,)."""
        n = n_photons * self.photon_fraction
        mean = self.reference_intensity + np.mean([self.signal(r) for r in residuals], axis=0)
        R = self.reconstructor
        photon = np.einsum("ij,j,ij->i", R, np.clip(mean, 0.0, None), R) / n
        return (ron / n) ** 2 * self._ron_diag + photon


@dataclass
class ResidualNoiseModel:
    """The residual noise model of a loop (module docstring).

    Parameters
    ----------
    sensor : PyramidNoise
        Its ``signal``, ``reconstructor``, ``gains`` and ``measurement_noise`` about residuals.
    mode_maps : numpy.ndarray
        Controlled modes on the sensor's pupil grid, rad (1 rad RMS), (n_controlled, n, n).
    pupil : numpy.ndarray
        Boolean pupil of the sensor's grid, (n, n).
    fitting : numpy.ndarray
        Fitting residuals of the model's screens (:func:`fitting_residuals`), rad, (n_s, n, n).
    gain, delay_frames : float, int
        The integrator.
    draws : int
        Noise draws per screen in the residuals of one iteration.
    """

    sensor: PyramidNoise
    mode_maps: np.ndarray
    pupil: np.ndarray
    fitting: np.ndarray
    gain: float
    delay_frames: int
    draws: int = 4
    _aliasing: np.ndarray = field(init=False, repr=False)
    _maps: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        R = self.sensor.reconstructor
        # a = R y(φ_fit): what the sensor reads of each screen's fitting residual
        self._aliasing = np.array([R @ self.sensor.signal(f) for f in self.fitting])
        self._maps = self.mode_maps[:, self.pupil].T  # (n_pixels, n_controlled)

    def fitting_variance(self) -> float:
        """Mean pupil variance of the fitting residuals, rad²."""
        return float(np.mean([np.var(f[self.pupil]) for f in self.fitting]))

    def residuals(self, gains: np.ndarray, noise: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Residual phases about which the loop runs with these gains and modal noise
        variances, rad, (n_screens × draws, n, n).

        ``normal``: standard normal draws, (n_screens, draws, n_controlled), the same at every
        iteration of :meth:`solve` (common random numbers: the fixed point is then a
        deterministic function of the draws)."""
        out = []
        for fit, a, z in zip(self.fitting, self._aliasing, normal, strict=True):
            for zk in z:
                r = fit.copy()
                r[self.pupil] += self._maps @ (-a / gains + zk * np.sqrt(noise))
                out.append(r)
        return np.asarray(out)

    def solve(
        self,
        n_photons: float,
        ron: float,
        rng: np.random.Generator,
        tolerance: float = 0.01,
        max_iterations: int = 20,
        max_noise: float = 10.0,
    ) -> ResidualState:
        """The fixed point residual → gains → noise → residual at one flux (module docstring).

        Parameters
        ----------
        n_photons : float
            Photons per frame entering the pupil.
        ron : float
            Read-out noise, e⁻ RMS per pixel.
        rng : numpy.random.Generator
            The model's noise draws.
        tolerance : float
            Relative change of Σ v_i and of every g_i at which the iteration stops.
        max_iterations : int
            Iterations before giving up (``converged`` False).
        max_noise : float
            Σ v_i, rad², beyond which the loop is declared lost.
        """
        n_ctrl = self.mode_maps.shape[0]
        normal = rng.standard_normal((self.fitting.shape[0], self.draws, n_ctrl))
        g = np.ones(n_ctrl)
        flat = np.zeros((1, *self.pupil.shape))
        sigma2 = self.sensor.measurement_noise(flat, n_photons, ron)
        v = modal_noise_factor(self.gain, self.delay_frames, g) * sigma2
        for it in range(1, max_iterations + 1):
            res = self.residuals(g, v, normal)
            g_new = np.clip(self.sensor.gains(res), 1e-3, None)
            sigma2 = self.sensor.measurement_noise(res, n_photons, ron)
            variance = float(np.mean([np.var(r[self.pupil]) for r in res]))
            new = modal_noise_factor(self.gain, self.delay_frames, g_new) * sigma2
            change = max(
                abs(new.sum() - v.sum()) / max(v.sum(), 1e-30), float(np.max(np.abs(g_new / g - 1)))
            )
            v, g = new, g_new
            if v.sum() > max_noise:
                return ResidualState(v, g, sigma2, variance, it, False)
            if change < tolerance:
                return ResidualState(v, g, sigma2, variance, it, True)
        return ResidualState(v, g, sigma2, variance, max_iterations, False)
