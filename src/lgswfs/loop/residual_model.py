"""The noise model at the closed-loop residual (``noise_model: residual``, issue 21).

The linear model propagates the measurement noise of a sensor calibrated on a flat wavefront
through the controller: per frame, a residual noise variance δ(g) σ²_i in mode i. A loop runs at
a residual, not at a flat wavefront, and there the sensor answers mode i with an optical gain
g_i < 1 and its photon noise is that of the residual's intensity. The loop's effective gain is
then g·g_i and it sees its noise in units of n/g_i: the residual noise of mode i is

    v_i = δ(g·g_i) / g_i² · σ²_i(residual)            (:func:`~lgswfs.loop.controller.modal_noise_factor`)

The residual depends on the noise, so the model is solved per magnitude as a fixed point
(:meth:`ResidualNoiseModel.solve`):

1. residual phases r = φ_fit + Σ_i (e_i + n_i) z_i on the science grid: the fitting residual
   of independent von Kármán screens (what the modes cannot fit,
   :func:`lgswfs.optics.modal_basis.fitting_residuals`), the static aliasing error the loop
   converges to on them, e = −a/g_i with a = R y(φ_fit) the reconstructed signal of the fitting
   residual, and Gaussian noise errors n_i of variance v_i;
2. the sensor's optical gains and measurement noise about them: for the pyramid
   (:class:`PyramidNoise`) the convolutional model with their coherence
   (:class:`~lgswfs.pyramid.ResidualOpticalGains`) and the photon noise of their mean
   intensity; for the SH (:class:`ShackHartmannNoise`) each slope's response to a tilt pushed
   and pulled about them and the estimator's variance about their images (the per-frame WCoG
   to second order, :func:`lgswfs.loop.residual_noise.sh_slope_variances`);
3. v_i from (1) with those; repeat from 1 until Σ v_i changes by less than ``tolerance``.

For a sensor that gives its full response about a residual (``response_of``: the NGS pyramid's
diffractive Jacobian), the loop's noise is that of the integrator with the response matrix of
each screen, cross-talk included (:class:`CrossTalk`): the diagonal gains alone under-predict
the 8 and 16 m NGS pyramid loops' noise by 12–20 %. That response is taken about the loop's own
noiseless operating point (:meth:`ResidualNoiseModel.operating_point`: where the integrator
stops, R y = 0, iterated with the sensor itself), not about the first-order static error −a/g_i:
at 40 m the two residuals differ by 0.55 rad², and the response about the first-order one has
eigenvalues with a negative real part (a loop the model would call unstable), the one about the
operating point none.

Nothing is taken from a loop: the screens are the model's own (their seeds are not the loops'),
the only inputs are the sensor's model, its interaction matrix and reconstructor, the controller
and the photometry. Where no fixed point exists below ``max_noise`` rad² (the gains collapse as
fast as the noise grows), the model says the loop does not converge (``converged`` False).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from ..optics.coherence import residual_coherence
from ..units import RAD_TO_ARCSEC
from .controller import UnstableLoopError, matrix_noise_covariance, modal_noise_factor
from .end_to_end import ShackHartmannSensor, block_mean
from .residual_noise import sh_slope_variances

log = logging.getLogger(__name__)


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


def _sensed(phase: np.ndarray, factor: int, science_pupil: np.ndarray) -> np.ndarray:
    """A science-grid phase block-averaged by ``factor`` onto a sensor's grid (as the loops
    do), or as it is for factor 1."""
    return phase if factor == 1 else block_mean(phase, factor, science_pupil)


@dataclass
class CoherenceGains:
    """Optical gains from the residuals' coherence: J (:func:`residual_coherence` on the
    sensor's grid padded to ``n_fft``) → ``gains`` (e.g.
    :class:`~lgswfs.pyramid.ResidualOpticalGains`)."""

    gains: Callable
    pupil: np.ndarray
    n_fft: int

    def __call__(self, sensed: np.ndarray) -> np.ndarray:
        return self.gains(residual_coherence(sensed, self.pupil, self.n_fft))


@dataclass
class PyramidNoise:
    """A pyramid's optical gains and measurement noise about residual phases.

    Parameters
    ----------
    signal_of : callable
        Noiseless reduced intensity of a phase on the sensor's pupil grid (rad, (n, n)) →
        ΔI, (n_measurements,).
    optical_gains : callable
        Residual phases on the sensor's grid (rad, (n_res, n, n)) → g_i of the controlled
        modes: :class:`CoherenceGains` (the convolutional model of a point-source pyramid) or
        :func:`~lgswfs.loop.optical_gains.interpolated_gains` (push-pull of the sensor itself).
    pupil : numpy.ndarray
        Boolean pupil of the sensor's grid, (n, n).
    reconstructor : numpy.ndarray
        R, (n_controlled, n_measurements).
    reference_intensity : numpy.ndarray
        I0 on the flat wavefront, per photon in the measurement pixels, (n_measurements,).
    photon_fraction : float
        Share of the pupil's photons in the measurement pixels.
    science_pupil : numpy.ndarray
        Boolean pupil of the science grid the residuals live on, (N, N), N a multiple of n.
    response_of : callable, optional
        A residual on the sensor's grid (rad, (n, n)) → the full modal response about it,
        G = R J(residual) Z of the controlled modes, (n_controlled, n_controlled): the optical
        gains and the cross-talk (:class:`CrossTalk`). None: the diagonal gains only.
    """

    signal_of: Callable[[np.ndarray], np.ndarray]
    optical_gains: Callable[[np.ndarray], np.ndarray]
    pupil: np.ndarray
    reconstructor: np.ndarray
    reference_intensity: np.ndarray
    photon_fraction: float
    science_pupil: np.ndarray
    response_of: Callable[[np.ndarray], np.ndarray] | None = None

    def __post_init__(self) -> None:
        self._factor = self.science_pupil.shape[0] // self.pupil.shape[0]

    def sensed(self, phase: np.ndarray) -> np.ndarray:
        """A science-grid phase as the pyramid sees it: block means on its grid, (n, n)."""
        return _sensed(phase, self._factor, self.science_pupil)

    def signal(self, phase: np.ndarray) -> np.ndarray:
        """Noiseless ΔI of a science-grid phase, (n_measurements,)."""
        return self.signal_of(self.sensed(phase))

    def gains(self, residuals: np.ndarray) -> np.ndarray:
        """g_i about science-grid residuals (rad, (n_res, N, N)), (n_controlled,)."""
        return self.sensor_gains(np.array([self.sensed(r) for r in residuals]))

    def sensor_gains(self, sensed: np.ndarray) -> np.ndarray:
        """g_i about residuals on the pyramid's own grid (rad, (n_res, n, n)), (n_controlled,)."""
        return self.optical_gains(sensed)

    def response(self, phase: np.ndarray) -> np.ndarray:
        """G about a science-grid residual (``response_of``), (n_controlled, n_controlled)."""
        return self.response_of(self.sensed(phase))

    def _pixel_variance(self, residuals: np.ndarray, n_photons: float, ron: float):
        """Per-pixel noise variance of ΔI per frame about the residuals: RON and the photon
        noise of their mean intensity, (n_measurements,)."""
        n = n_photons * self.photon_fraction
        mean = self.reference_intensity + np.mean([self.signal(r) for r in residuals], axis=0)
        return (ron / n) ** 2 + np.clip(mean, 0.0, None) / n

    def measurement_noise(self, residuals: np.ndarray, n_photons: float, ron: float):
        """σ²_i per frame about the residuals: RON of the pixels and photon noise of their mean
        intensity, through R, rad², (n_controlled,)."""
        R = self.reconstructor
        return np.einsum("ij,j,ij->i", R, self._pixel_variance(residuals, n_photons, ron), R)

    def measurement_covariance(self, residuals: np.ndarray, n_photons: float, ron: float):
        """Σ = R C Rᵀ per frame about the residuals (C the pixels' variances, independent),
        rad², (n_controlled, n_controlled); its diagonal is :meth:`measurement_noise`."""
        R = self.reconstructor
        return (R * self._pixel_variance(residuals, n_photons, ron)) @ R.T


@dataclass
class ShackHartmannNoise:
    """A Shack-Hartmann's optical gains and measurement noise about residual phases.

    Optical gains: each slope's response to a tilt of ``tilt_arcsec`` pushed and pulled about
    every residual, over its response on the flat wavefront (x slopes
    from the tip, y slopes from the tilt), averaged over the residuals; the modal gains are the
    diagonal of R diag(g_slopes) D. Noise: the estimator's slope variance about the residuals'
    images (:func:`lgswfs.loop.residual_noise.sh_slope_variances`: the per-frame WCoG to second
    order, the matched filter's linear variance), which rescales the model's slope covariance
    (its correlations kept), through R.

    Parameters
    ----------
    loop_sensor : ShackHartmannSensor
        The loop's sensor (frames, estimator).
    reconstructor : numpy.ndarray
        R, (n_controlled, 2 n_sub).
    interaction_matrix : numpy.ndarray
        D of the controlled modes, (2 n_sub, n_controlled).
    covariance : tuple of scipy.sparse matrices
        The model's slope covariances for RON = 1 e⁻, N = 1 and photon noise, N = 1, arcsec²
        (x of every subaperture, then y).
    science_pupil : numpy.ndarray
        Boolean pupil of the science grid the residuals live on, (N, N), N a multiple of the
        SH's grid.
    tilt_arcsec : float
        The pushed tip and tilt, arcsec on the sky (well inside the estimator's linear range).
    """

    loop_sensor: ShackHartmannSensor
    reconstructor: np.ndarray
    interaction_matrix: np.ndarray
    covariance: tuple
    science_pupil: np.ndarray
    tilt_arcsec: float = 0.02

    def __post_init__(self) -> None:
        sh = self.loop_sensor.model.sensor
        n = sh.pupil_samples * sh.n_subapertures
        self._factor = self.science_pupil.shape[0] // n
        x_m = (np.arange(n) + 0.5 - n / 2) * sh.diameter / n
        slope = 2 * np.pi / sh.wavelength * self.tilt_arcsec / RAD_TO_ARCSEC  # rad of phase per m
        x = np.broadcast_to(slope * x_m[None, :], (n, n))
        self._tilts = np.stack([x, x.T])  # tip (along x), tilt (along y)
        self._flat = self._tilt_response(np.zeros((n, n)))

    def sensed(self, phase: np.ndarray) -> np.ndarray:
        """A science-grid phase on the SH's grid (block means), (n, n)."""
        return _sensed(phase, self._factor, self.science_pupil)

    def signal(self, phase: np.ndarray) -> np.ndarray:
        """Noiseless slopes of a science-grid phase, (2 n_sub,)."""
        return self.loop_sensor.measure(self.sensed(phase), None, 0.0, None)

    def _tilt_response(self, phase: np.ndarray) -> np.ndarray:
        """x slopes' response to the tip and y slopes' to the tilt about a phase, (2 n_sub,)."""
        n_sub = self.interaction_matrix.shape[0] // 2
        measure = self.loop_sensor.measure
        out = []
        for t, part in zip(self._tilts, (slice(0, n_sub), slice(n_sub, None)), strict=True):
            push, pull = measure(phase + t, None, 0.0, None), measure(phase - t, None, 0.0, None)
            out.append((push - pull)[part])
        return np.concatenate(out)

    def gains(self, residuals: np.ndarray) -> np.ndarray:
        """Modal optical gains about science-grid residuals, (n_controlled,)."""
        return self.sensor_gains(np.array([self.sensed(r) for r in residuals]))

    def sensor_gains(self, sensed: np.ndarray) -> np.ndarray:
        """Modal optical gains about residuals on the SH's own grid, (n_controlled,)."""
        g = np.mean([self._tilt_response(r) for r in sensed], axis=0) / self._flat
        return np.einsum("ij,j,ji->i", self.reconstructor, g, self.interaction_matrix)

    def measurement_noise(self, residuals: np.ndarray, n_photons: float, ron: float):
        """σ²_i per frame about the residuals, rad², (n_controlled,)."""
        c_ron, c_ph = self.covariance
        model = (ron / n_photons) ** 2 * c_ron + c_ph / n_photons
        sensed = np.array([self.sensed(r) for r in residuals])
        var = sh_slope_variances(self.loop_sensor, sensed, n_photons, ron)["full"]
        d = sp.diags(np.sqrt(np.concatenate([var[:, 0], var[:, 1]]) / model.diagonal()))
        scaled = d @ model @ d
        R = self.reconstructor
        return np.einsum("ij,ij->i", (scaled @ R.T).T, R)


@dataclass(frozen=True)
class CrossTalk:
    """A sensor's full modal response about each screen's residual, and the loop's noise and
    static error with it.

    About a static residual the sensor's response to mode j is not only in mode i = j: the
    residual's own structure mixes the modes (measured for the 16 m NGS pyramid: the diagonal
    gains alone predict δ = 0.37 where the injected loops give 0.41–0.48, the full response
    0.43–0.47). The response of screen s, G_s = R J(r_s) Z, is computed once about its residual
    without noise r_s (:meth:`ResidualNoiseModel.operating_point`); at a magnitude its columns are
    scaled by the change of the diagonal gains with the noise, G_s diag(g/g₀)
    (``reference_gains`` g₀, the diagonal gains about r_s), and the loop's noise is the
    covariance of the loop with that response
    (:func:`~lgswfs.loop.controller.matrix_noise_covariance`), its static error −G⁻¹ a_s, with
    a_s = −G_s e_s the signal that stands for the fitting residual about r_s = φ_fit + Z e_s (so
    that the static error at zero noise is the operating point's own, e_s).

    Attributes
    ----------
    responses : numpy.ndarray
        G_s of each screen, (n_screens, n_controlled, n_controlled).
    reference_gains : numpy.ndarray
        g₀, the diagonal gains the responses were computed with, (n_controlled,).
    operating_point : numpy.ndarray
        e_s, each screen's noiseless static error the responses were computed about
        (:meth:`ResidualNoiseModel.operating_point`), rad, (n_screens, n_controlled).
    """

    responses: np.ndarray
    reference_gains: np.ndarray
    operating_point: np.ndarray

    def at(self, gains: np.ndarray) -> np.ndarray:
        """G_s diag(g/g₀) of every screen for the diagonal gains g, (n_screens, n, n)."""
        return self.responses * (gains / self.reference_gains)[None, None, :]

    def propagate(
        self,
        gains: np.ndarray,
        covariance: np.ndarray,
        gain: float,
        delay_frames: int,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per screen: the residual noise variance of each mode (the diagonal of the loop's
        noise covariance), rad², and the static error −G⁻¹ a, rad; and the optical gains
        diag G averaged over the screens, each (n_screens, n_controlled) but the last.

        Raises
        ------
        ValueError
            If a screen's loop is unstable with its response.
        """
        G = self.at(gains)
        noise = np.array(
            [np.diag(matrix_noise_covariance(gain, delay_frames, g, covariance)) for g in G]
        )
        a = -np.einsum("sij,sj->si", self.responses, self.operating_point)
        static = -np.array([np.linalg.solve(g, x) for g, x in zip(G, a, strict=True)])
        return noise, static, np.diagonal(G, axis1=1, axis2=2).mean(axis=0)


@dataclass
class ResidualNoiseModel:
    """The residual noise model of a loop (module docstring).

    Parameters
    ----------
    sensor : PyramidNoise or ShackHartmannNoise
        Its ``signal``, ``reconstructor``, ``gains`` and ``measurement_noise`` about residuals.
    mode_operator : callable
        Coefficients of the controlled modes (rad RMS, (n_controlled,)) → the mirror's phase on
        the science grid's pupil pixels, rad, (n_pixels,).
    pupil : numpy.ndarray
        Boolean pupil of the science grid, (N, N).
    fitting : numpy.ndarray
        Fitting residuals of the model's screens on the pupil's pixels
        (:func:`lgswfs.optics.modal_basis.fitting_residuals`), rad, (n_screens, n_pixels).
    n_controlled : int
        Controlled modes.
    gain, delay_frames : float, int
        The integrator.
    draws : int
        Noise draws per screen in the residuals of one iteration.
    """

    sensor: PyramidNoise | ShackHartmannNoise
    mode_operator: Callable[[np.ndarray], np.ndarray]
    pupil: np.ndarray
    fitting: np.ndarray
    n_controlled: int
    gain: float
    delay_frames: int
    draws: int = 4
    _aliasing: np.ndarray = field(init=False, repr=False)
    _cross_talk: CrossTalk | None = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        R = self.sensor.reconstructor
        # a = R y(φ_fit): what the sensor reads of each screen's fitting residual
        self._aliasing = np.array([R @ self.sensor.signal(self._phase(f)) for f in self.fitting])

    def _phase(self, pixels: np.ndarray) -> np.ndarray:
        out = np.zeros(self.pupil.shape)
        out[self.pupil] = pixels
        return out

    def fitting_variance(self) -> float:
        """Mean pupil variance of the fitting residuals, rad²."""
        return float(np.mean(np.var(self.fitting, axis=1)))

    def residuals(self, gains: np.ndarray, noise: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Residual phases about which the loop runs with these gains and modal noise
        variances, rad, (n_screens × draws, N, N): the static error −a/g_i of each screen.

        ``normal``: standard normal draws, (n_screens, draws, n_controlled), the same at every
        iteration of :meth:`solve` (common random numbers: the fixed point is then a
        deterministic function of the draws)."""
        n_s = self.fitting.shape[0]
        return self._residuals(
            -self._aliasing / gains, np.broadcast_to(noise, (n_s, noise.size)), normal
        )

    def _residuals(self, static: np.ndarray, noise: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Residual phases with each screen's static modal error and modal noise variances
        (both (n_screens, n_controlled)), rad, (n_screens × draws, N, N)."""
        out = []
        for fit, e, v, z in zip(self.fitting, static, noise, normal, strict=True):
            for zk in z:
                out.append(self._phase(fit + self.mode_operator(e + zk * np.sqrt(v))))
        return np.asarray(out)

    def operating_point(
        self, tolerance: float = 0.01, block: int = 50, max_iterations: int = 2000
    ) -> np.ndarray:
        """Each screen's noiseless static error where the loop's integrator stops,
        R y(φ_fit + Z e) = 0, rad, (n_screens, n_controlled).

        Iterated as the noiseless loop runs, e ← e − g R y(φ_fit + Z e) (the loop gain g; the
        delay does not move a static equilibrium), from e = 0 (the start-up's ideal
        correction), until the residual's pupil variance changes by less than ``tolerance``
        (relative) over ``block`` iterations. The diagonal model's −a/g_i is its first-order
        solution about the flat wavefront."""
        out = []
        for s, fit in enumerate(self.fitting):
            e = np.zeros(self.n_controlled)
            last = None
            for k in range(1, max_iterations + 1):
                phase = self._phase(fit + self.mode_operator(e))
                e = e - self.gain * (self.sensor.reconstructor @ self.sensor.signal(phase))
                if k % block == 0:
                    v = float(np.var(phase[self.pupil]))
                    if last is not None and abs(v - last) < tolerance * last:
                        break
                    last = v
            v = float(np.var(self._phase(fit + self.mode_operator(e))[self.pupil]))
            log.info("screen %d: noiseless operating point %.4g rad² after %d iterations", s, v, k)
            out.append(e)
        return np.asarray(out)

    def cross_talk(self) -> CrossTalk | None:
        """The sensor's full response about each screen's noiseless operating point
        (:meth:`operating_point`; computed once, then kept), or None for a sensor without
        ``response_of`` (:class:`CrossTalk`)."""
        if getattr(self.sensor, "response_of", None) is None:
            return None
        if self._cross_talk is None:
            static = self.operating_point()
            normal = np.zeros((self.fitting.shape[0], 1, self.n_controlled))
            res = self._residuals(static, np.zeros_like(static), normal)
            G = np.array([self.sensor.response(r) for r in res])
            self._cross_talk = CrossTalk(G, np.clip(self.sensor.gains(res), 1e-3, None), static)
        return self._cross_talk

    def _noise(self, gains, residuals, n_photons, ron, cross_talk):
        """(per-screen modal noise, per-screen static error, σ²_i, reported gains) about the
        residuals for the diagonal gains."""
        n_s = self.fitting.shape[0]
        if cross_talk is None:
            sigma2 = self.sensor.measurement_noise(residuals, n_photons, ron)
            v = modal_noise_factor(self.gain, self.delay_frames, gains) * sigma2
            return np.broadcast_to(v, (n_s, v.size)), -self._aliasing / gains, sigma2, gains
        cov = self.sensor.measurement_covariance(residuals, n_photons, ron)
        noise, static, g = cross_talk.propagate(gains, cov, self.gain, self.delay_frames)
        return noise, static, np.diag(cov).copy(), g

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

        With a sensor that has its full response (:meth:`cross_talk`), the noise and static
        error are those of the loop with the cross-talk (:class:`CrossTalk`).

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
        normal = rng.standard_normal((self.fitting.shape[0], self.draws, self.n_controlled))
        xt = self.cross_talk()
        return self._fixed_point(n_photons, ron, normal, tolerance, max_iterations, xt, max_noise)

    def _fixed_point(
        self,
        n_photons: float,
        ron: float,
        normal: np.ndarray,
        tolerance: float,
        max_iterations: int,
        xt: CrossTalk | None,
        max_noise: float = 10.0,
    ) -> ResidualState:
        """:meth:`solve` for given draws, with or without the cross-talk ``xt``."""
        g = np.ones(self.n_controlled) if xt is None else xt.reference_gains
        flat = np.zeros((1, *self.pupil.shape))
        try:
            noise, static, sigma2, reported = self._noise(g, flat, n_photons, ron, xt)
        except UnstableLoopError:  # unstable already about the noiseless residual
            lost = np.full(self.n_controlled, np.nan)
            return ResidualState(lost, g, lost, float("nan"), 0, False)
        v = noise.mean(axis=0)
        for it in range(1, max_iterations + 1):
            res = self._residuals(static, noise, normal)
            g_new = np.clip(self.sensor.gains(res), 1e-3, None)
            variance = float(np.mean([np.var(r[self.pupil]) for r in res]))
            try:
                noise, static, sigma2, reported = self._noise(g_new, res, n_photons, ron, xt)
            except UnstableLoopError:  # e.g. the cross-talk puts a pole outside the unit circle
                return ResidualState(v, reported, sigma2, variance, it, False)
            new = noise.mean(axis=0)
            change = max(
                abs(new.sum() - v.sum()) / max(v.sum(), 1e-30), float(np.max(np.abs(g_new / g - 1)))
            )
            v, g = new, g_new
            if v.sum() > max_noise:
                return ResidualState(v, reported, sigma2, variance, it, False)
            if change < tolerance:
                return ResidualState(v, reported, sigma2, variance, it, True)
        return ResidualState(v, reported, sigma2, variance, max_iterations, False)
