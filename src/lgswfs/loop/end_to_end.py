"""End-to-end closed AO loop on a static phase screen (DESIGN §3.6, paper §3.1).

One step per WFS frame: the residual phase e = φ − m on a fine *science grid* is sensed by a
:class:`LoopSensor` (a noisy detector frame turned into the measurement the sensor was calibrated
with), reconstructed by the modal least-squares reconstructor R = D⁺ on the controlled modes, and
integrated by the controller of :mod:`lgswfs.loop.controller` (gain g, delay d: the mirror applies the
command after measurement k at frame k + d). With the LGS, tip, tilt and focus are left out of R
and corrected by a separate noiseless loop (same gain and delay) from the exact projection of the
residual phase onto those modes.

The residual variance (piston removed, rad² at the sensing wavelength) is recorded every frame;
the converged level is the mean after the transient, with the number of frames chosen by
convergence (:func:`run_loop`). A loop that diverges is flagged, and no Strehl is returned for it.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import ClassVar, Protocol

import numpy as np
import scipy.sparse as sp
from scipy.ndimage import distance_transform_edt, map_coordinates
from tqdm.auto import tqdm

from ..optics.pupil import PupilGrid
from ..pyramid.diffractive import PyramidModel
from ..pyramid.extended_source import ExtendedSourcePyramid
from ..pyramid.local import LocalPyramid
from ..shack_hartmann.calibration import gradient_operator
from ..shack_hartmann.centroiding import Centroider
from ..shack_hartmann.diffractive import SpotModel, detector_frame
from .controller import Integrator

log = logging.getLogger(__name__)


class LoopSensor(Protocol):
    """What the loop needs from a wavefront sensor, and what it says about itself.

    ``sensor_model`` and ``estimator`` name the frame model (how the detector frame is made from
    the phase) and the estimator (how the measurement is made from the frame); the stages copy
    them into every closed-loop dataset, so that a comparison with the sensitivity model says
    whether the loop tested it independently or reused its approximations.
    """

    samples: int
    """Phase samples per subaperture (or pupil pixel) the sensor works at."""

    @property
    def sensor_model(self) -> str:
        """Frame model, e.g. ``shack_hartmann_diffractive_lgs_kernels``."""
        ...

    @property
    def estimator(self) -> str:
        """Estimator applied to each frame, e.g. ``wcog_per_frame_denominator``."""
        ...

    def measure(
        self, phase: np.ndarray, n_photons: float | None, ron: float, rng: np.random.Generator
    ) -> np.ndarray:
        """Measurement vector of the calibrated sensor (the rows of its D) for a phase on its
        own pupil grid; ``n_photons`` = None: noiseless."""
        ...


def block_mean(phase: np.ndarray, factor: int, mask: np.ndarray) -> np.ndarray:
    """Average a (n, n) phase over the samples inside ``mask`` of each factor × factor block →
    (n/factor, n/factor) (0 where a block has none)."""
    n = phase.shape[0] // factor
    w = mask.reshape(n, factor, n, factor).sum(axis=(1, 3))
    s = (phase * mask).reshape(n, factor, n, factor).sum(axis=(1, 3))
    return np.divide(s, w, out=np.zeros_like(s), where=w > 0)


@dataclass
class ShackHartmannSensor:
    """Shack-Hartmann with its LGS: diffractive lenslet images of the LGS kernels (band-limited
    spot model), Poisson + RON frames, and the true (W)CoG of each frame.

    The estimator is the one a real-time computer applies: the weighted centroid of the noisy
    frame, with the weighting masks the calibration used, normalised by that frame's own
    weighted flux Σ W I, minus the reference centroid, times the calibrated optical gains
    (:meth:`Centroider.slopes_nonlinear`). It is not the frozen-denominator matrix M of the
    sensitivity model (Σ W I0 in the denominator, linear in I), so the loop tests that model
    instead of repeating it.

    A subaperture whose measured weighted flux is ≤ 0 (read-out noise at faint magnitudes) has
    no centroid; it gives a zero slope, as a real-time computer outputs for a rejected
    subaperture (zero is its reference: it pulls nothing). The alternative, holding the
    frozen-denominator value M I for it, would put the linear model back in exactly the regime
    the loop exists to test. Small positive denominators are kept as they are: a ratio whose
    denominator carries Gaussian read-out noise has heavy tails, and near the limiting magnitude
    one frame with Σ W I ≪ Σ W I0 gives slopes many times too large and can throw the loop off
    (the small profile's 4 m loop at m = 12, 34 photons per subaperture, diverges, where the
    frozen denominator kept SR ≈ 0.02): that is what a WCoG without a flux threshold does.

    Parameters
    ----------
    model : SpotModel
        Image model; images are I/N_ph with N_ph the photons on the pupil.
    centroider : Centroider
        The calibrated centroider (reference centroids and optical gains).
    weights : numpy.ndarray or None
        Weighting masks of the calibration, (n_sub, n_pix, n_pix) (ones for CoG); None for a
        matched filter (``centroider`` from :func:`lgswfs.shack_hartmann.matched_filter.matched_filter`),
        which is linear in the frame: its slopes are M I of each frame, I in units of the mean
        flux N_ph the real-time computer knows, with no per-frame normalisation (it has no
        response to the spot's flux). The frames are still diffractive, so the loop tests the
        filter's linearity in the tilt and its noise at every flux, not only at its design flux.
    reference : numpy.ndarray
        Noiseless images I0/N_ph of the calibration, (n_sub, n_pix, n_pix).
    frozen_denominator : bool
        Apply the linear M of the sensitivity model to each frame instead (Σ W I0 in the
        denominator): a diagnostic that separates the per-frame WCoG's non-linearity from the
        optics (:mod:`lgswfs.stages.loop_noise`).
    """

    model: SpotModel
    centroider: Centroider
    weights: np.ndarray | None
    reference: np.ndarray
    frozen_denominator: bool = False

    @property
    def samples(self) -> int:
        return self.model.sensor.pupil_samples

    @property
    def sensor_model(self) -> str:
        source = "lgs_kernels" if self.model.lgs is not None else "point_source"
        return f"shack_hartmann_diffractive_{source}"

    @property
    def estimator(self) -> str:
        if self.weights is None:
            return "matched_filter"
        kind = "cog" if np.all(self.weights == self.weights.flat[0]) else "wcog"
        return f"{kind}_{'frozen' if self.frozen_denominator else 'per_frame'}_denominator"

    def measure(self, phase, n_photons, ron, rng):
        sub = self.model.sensor.subaperture_phases(phase)
        img = self.model.images(sub).astype(np.float64)
        if n_photons is not None:
            img = detector_frame(img * n_photons, ron, rng) / n_photons
        if self.weights is None or self.frozen_denominator:
            return self.centroider.slopes(img)
        return self.centroider.slopes_nonlinear(img, self.weights, self.reference, invalid=0.0)


@dataclass
class DiffractivePyramidSensor:
    """Modulated diffractive pyramid with the NGS: reduced intensity ΔI (paper Eq. 1) of a
    noisy frame. ``n_photons`` are the photons on the pupil; the frame holds
    n_photons × detector_fraction."""

    model: PyramidModel
    sensor_model: ClassVar[str] = "pyramid_diffractive_modulated"
    estimator: ClassVar[str] = "reduced_intensity_least_squares"

    @property
    def samples(self) -> int:
        return self.model.sensor.pupil_samples

    def measure(self, phase, n_photons, ron, rng):
        frame = self.model.frame(phase).astype(np.float64)
        if n_photons is not None:
            scale = n_photons * self.model.detector_fraction
            frame = detector_frame(frame * scale, ron, rng) / scale
        return (self.model.reduced_intensity(frame.astype(np.float32))).astype(np.float64)


@dataclass
class LocalPyramidSensor:
    """Unmodulated pyramid with the LGS in the local model: face intensities of every valid
    pupil pixel from its mean local tilt (non-linear: Gaussian CDFs), Poisson + RON noise, ΔI.

    ``n_photons`` are the photons on the pupil, of which ``photon_fraction`` reach the valid
    pupil pixels (I/N_ph of :class:`LocalPyramid` sums to 1 over them).

    Its frames come from the same local model as the pyramid-LGS sensitivity, so a loop with
    this sensor is a consistency check of the noise model, not an independent test of it.
    """

    model: LocalPyramid
    sensor_model: ClassVar[str] = "pyramid_local_geometric"
    estimator: ClassVar[str] = "reduced_intensity_least_squares"
    _gradient: sp.csr_matrix = field(init=False, repr=False)
    _i0: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._gradient = gradient_operator(self.model.geometry)
        self._i0 = self.model.reference()

    @property
    def samples(self) -> int:
        return self.model.geometry.pupil_samples

    def measure(self, phase, n_photons, ron, rng):
        n = self.model.n_valid
        t = self._gradient @ np.asarray(phase, dtype=float).ravel()
        inten = self.model.intensities(np.stack([t[:n], t[n:]], axis=1))
        if n_photons is not None:
            scale = n_photons * self.model.photon_fraction
            inten = detector_frame(inten * scale, ron, rng) / scale
        return (inten - self._i0).ravel()


@dataclass
class LinearisedLocalPyramidSensor:
    """The local pyramid model linearised about the flat wavefront: ΔI = J · G · φ (J the
    analytic tilt Jacobian of :meth:`LocalPyramid.tilt_jacobian`, G the mean-gradient operator),
    the very map the pyramid-LGS interaction matrix is made of. Noiseless only.

    A diagnostic, not a sensor of the pipeline: a loop with it against a loop with
    :class:`LocalPyramidSensor` on the same screen separates what the non-linearity of the local
    model (its Gaussian CDFs) costs from what its linear response does.
    """

    model: LocalPyramid
    sensor_model: ClassVar[str] = "pyramid_local_geometric_linearised"
    estimator: ClassVar[str] = "reduced_intensity_least_squares"
    _operator: sp.csr_matrix = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._operator = self.model.phase_operator()

    @property
    def samples(self) -> int:
        return self.model.geometry.pupil_samples

    def measure(self, phase, n_photons, ron, rng):
        if n_photons is not None:
            raise ValueError("the linearised local pyramid is noiseless")
        return self._operator @ np.asarray(phase, dtype=float).ravel()


@dataclass
class ExactLGSPyramidSensor:
    """Unmodulated pyramid with the 3D LGS, frames from the exact diffractive model
    (:class:`~lgswfs.pyramid.extended_source.ExtendedSourcePyramid`: every slice and beam sample, by
    the mutual-intensity sum), Poisson + RON noise, reduced intensity ΔI.

    The model's pupil grid is finer than the loop's (it must hold the source's angular extent in
    its focal field, 32 samples per pupil pixel at 8 m): the residual phase, given at
    ``samples`` per pupil pixel, is interpolated bilinearly onto it, after filling the samples
    outside the pupil with their nearest pupil value (so that the pupil edge interpolates
    between pupil values). ``n_photons`` are the photons on the pupil; the frame holds
    n_photons × detector_fraction.

    Its frames share no approximation with the local model: a loop with it tests the noise model
    of any pyramid-LGS interaction matrix independently (of the exact model's own matrix, it
    tests the linear noise propagation through a non-linear sensor and the loop).
    """

    model: ExtendedSourcePyramid
    samples: int
    sensor_model: ClassVar[str] = "pyramid_exact_diffractive_lgs"
    estimator: ClassVar[str] = "reduced_intensity_least_squares"
    _fill: tuple[np.ndarray, np.ndarray] = field(init=False, repr=False)
    _coords: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        pyr = self.model.model.sensor
        n_in = pyr.n_subapertures * self.samples
        grid_in = PupilGrid(pyr.diameter, n_in, pyr.aperture)
        inside = grid_in.mask()
        _, idx = distance_transform_edt(~inside, return_indices=True)
        self._fill = (idx[0], idx[1])
        # fine-grid sample centres in units of coarse-grid samples
        c = (np.arange(pyr.n_pupil) + 0.5) * n_in / pyr.n_pupil - 0.5
        yy, xx = np.meshgrid(c, c, indexing="ij")
        self._coords = np.stack([yy, xx])

    def fine_phase(self, phase: np.ndarray) -> np.ndarray:
        """The residual phase on the model's pupil grid, rad, (n_pup, n_pup)."""
        filled = np.asarray(phase, dtype=float)[self._fill]
        return map_coordinates(filled, self._coords, order=1, mode="nearest")

    def measure(self, phase, n_photons, ron, rng):
        frame = self.model.frame(self.fine_phase(phase))
        if n_photons is not None:
            scale = n_photons * self.model.model.detector_fraction
            frame = detector_frame(frame * scale, ron, rng) / scale
        return self.model.signal(frame)


@dataclass
class InjectedNoiseSensor:
    """A sensor's noiseless measurement plus Gaussian noise with the noise model's covariance,
    C = (σ_RON/N)² C_RON + C_γ/N, N = n_photons × ``photon_fraction`` (paper Eq. 3).

    A diagnostic (:mod:`lgswfs.stages.loop_noise`): the optics still see the loop's residual,
    but the noise is exactly the model's, white and independent of the signal, so the loop's
    noise residual is δ(g·g_i)/g_i² σ²_i per mode with the sensor's optical gains g_i at that
    residual — δ σ²_i where they are 1.

    Parameters
    ----------
    base : LoopSensor
        The sensor, read noiseless.
    ron_factor, photon_factor : scipy.sparse matrix
        L with L Lᵀ = C_RON (RON = 1 e⁻, N = 1) and L Lᵀ = C_γ (N = 1), (n_meas, n_meas), in
        the measurement's units.
    photon_fraction : float
        Share of the pupil's photons the measurement's N counts.
    """

    base: LoopSensor
    ron_factor: sp.spmatrix
    photon_factor: sp.spmatrix
    photon_fraction: float
    estimator: ClassVar[str] = "injected_gaussian_model_covariance"

    @property
    def samples(self) -> int:
        return self.base.samples

    @property
    def sensor_model(self) -> str:
        return self.base.sensor_model

    def measure(self, phase, n_photons, ron, rng):
        y = self.base.measure(phase, None, ron, rng)
        if n_photons is None:
            return y
        n = n_photons * self.photon_fraction
        z = rng.standard_normal((2, y.size))
        return y + (ron / n) * (self.ron_factor @ z[0]) + (self.photon_factor @ z[1]) / np.sqrt(n)


@dataclass(frozen=True)
class Convergence:
    """How many frames a loop runs.

    The first ``settle`` frames are dropped (the transient); then frames are added in blocks of
    ``block`` until the standard error of the mean residual σ̄ (from the block means) is below
    ``relative_tolerance`` × σ̄ or makes an error below ``strehl_tolerance`` on SR = exp(−σ̄) (a
    noise-dominated loop with SR ≈ 0 needs no precise variance), and the first and second halves
    of the blocks agree within 3 standard errors (no drift); at least ``min_blocks``, at most
    ``max_frames``.
    """

    settle: int
    block: int = 20
    min_blocks: int = 5
    max_frames: int = 2000
    relative_tolerance: float = 0.01
    strehl_tolerance: float = 0.001


@dataclass
class LoopResult:
    """Outcome of :func:`run_loop`.

    Attributes
    ----------
    residual : numpy.ndarray
        Residual phase variance of every frame, rad², (n_frames,).
    mean, sem : float
        Converged mean residual variance over the kept frames and its standard error, rad².
    converged : bool
        The stopping rule was met before ``max_frames``.
    diverged : bool
        The loop diverged: after the transient, a block's mean residual exceeded the open-loop
        variance (the loop made the wavefront worse than no correction: an unstable controller,
        a wrong sign, or noise driving a non-linear sensor out of its range), or a residual was
        not finite; ``mean`` is then NaN.
    settle : int
        Frames dropped as transient.
    strehl_frames : numpy.ndarray
        exp(−residual) of the kept frames.
    snapshots : numpy.ndarray or None
        Residual phases the sensor saw (rad, on its own grid), every ``snapshot_every`` kept
        frame, (n_snapshots, n, n); None unless asked for.
    """

    residual: np.ndarray
    mean: float
    sem: float
    converged: bool
    diverged: bool
    settle: int
    strehl_frames: np.ndarray
    snapshots: np.ndarray | None = None


@dataclass
class ClosedLoop:
    """A loop: static screen, mirror, sensor, reconstructor and controller on one science grid.

    Parameters
    ----------
    screen : numpy.ndarray
        Turbulent phase, rad, (n, n) on the science grid (zero outside the pupil).
    pupil : numpy.ndarray
        Boolean (n, n) pupil of the science grid.
    mode_operator : scipy.sparse matrix or callable
        Map from modal coefficients (rad RMS, n_modes) to the mirror phase on the pupil pixels
        (n_pupil_pixels,): F · M2C.
    sensor : LoopSensor
        The WFS; it sees the residual block-averaged to its own sampling.
    science_samples : int
        Science-grid samples per subaperture (a multiple of the sensor's).
    reconstructor : numpy.ndarray
        R, (n_controlled, n_measurements), rad RMS per measurement unit.
    controlled : numpy.ndarray
        Indices (into the modes) that R estimates.
    controller : Integrator
    noiseless_modes : numpy.ndarray, optional
        Indices corrected by the separate noiseless loop (LGS: tip, tilt, focus).
    noiseless_maps : numpy.ndarray, optional
        Their phase maps on the pupil pixels, (n_pupil_pixels, k), for the exact projection.
    bootstrap : callable, optional
        Ideal modal sensor for the start-up: residual on the pupil pixels → coefficients of the
        controlled modes. During the first ``bootstrap_frames`` frames it replaces the WFS, so that
        the WFS takes over a mirror already fitted to the screen (as a real loop is closed on a
        bright star, or with a large modulation, before the science configuration): a modulated
        pyramid started from the open-loop screen (~10² rad²) can otherwise lock on a false
        equilibrium (2 of 20 noiseless 8 m NGS loops did, at 3.2 and 9.1 rad²).
    bootstrap_frames : int
        Frames of the start-up (0: none).
    """

    screen: np.ndarray
    pupil: np.ndarray
    mode_operator: Callable[[np.ndarray], np.ndarray]
    sensor: LoopSensor
    science_samples: int
    reconstructor: np.ndarray
    controlled: np.ndarray
    controller: Integrator
    n_modes: int
    noiseless_modes: np.ndarray | None = None
    noiseless_maps: np.ndarray | None = None
    bootstrap: Callable[[np.ndarray], np.ndarray] | None = None
    bootstrap_frames: int = 0

    def __post_init__(self) -> None:
        if self.science_samples % self.sensor.samples:
            raise ValueError(
                f"science grid ({self.science_samples} samples per subaperture) must be a multiple "
                f"of the sensor's ({self.sensor.samples})"
            )
        self._factor = self.science_samples // self.sensor.samples
        if self.noiseless_maps is not None:
            A = self.noiseless_maps
            self._projector = np.linalg.solve(A.T @ A, A.T)

    def residual_phase(self, commands: np.ndarray) -> np.ndarray:
        """φ − mirror(commands) on the science grid (zero outside the pupil)."""
        e = self.screen.copy()
        e[self.pupil] -= self.mode_operator(commands)
        return e

    def open_loop_variance(self) -> float:
        return float(np.var(self.screen[self.pupil]))

    def run(
        self,
        n_photons: float | None,
        ron: float,
        rng: np.random.Generator,
        convergence: Convergence,
        progress: bool = True,
        desc: str = "closed loop",
        snapshot_every: int = 0,
    ) -> LoopResult:
        """Run the loop until convergence (see :class:`Convergence`; its ``settle`` frames are
        counted after the ``bootstrap_frames``); ``snapshot_every`` > 0 keeps the residual phase
        the sensor sees every that many frames after the transient
        (:attr:`LoopResult.snapshots`)."""
        d = self.controller.delay_frames
        g = self.controller.gain
        u = np.zeros(self.n_modes)
        history = [u.copy() for _ in range(d)]  # u after measurements k−d … k−1
        residual = []
        open_var = self.open_loop_variance()
        cv = convergence
        if self.bootstrap_frames:
            cv = replace(
                cv,
                settle=cv.settle + self.bootstrap_frames,
                max_frames=cv.max_frames + self.bootstrap_frames,
            )
        converged = diverged = False
        snapshots = []
        bar = tqdm(total=cv.max_frames, disable=not progress, desc=desc, leave=False)
        k = 0
        while k < cv.max_frames:
            applied = history[-d]
            e = self.residual_phase(applied)
            var = float(np.var(e[self.pupil]))
            residual.append(var)
            if not np.isfinite(var):
                diverged = True
                break
            if k < self.bootstrap_frames and self.bootstrap is not None:
                y = self.bootstrap(e[self.pupil])
            else:
                phase = e if self._factor == 1 else block_mean(e, self._factor, self.pupil)
                if snapshot_every and k >= cv.settle and (k - cv.settle) % snapshot_every == 0:
                    snapshots.append(phase.copy())
                y = self.reconstructor @ self.sensor.measure(phase, n_photons, ron, rng)
            u = u.copy()
            u[self.controlled] += g * y
            if self.noiseless_modes is not None:
                u[self.noiseless_modes] += g * (self._projector @ e[self.pupil])
            history.append(u)
            history.pop(0)
            k += 1
            bar.update()
            kept = k - cv.settle
            if kept > 0 and kept % cv.block == 0:
                blocks = np.asarray(residual[cv.settle :]).reshape(-1, cv.block).mean(axis=1)
                if blocks[-1] > open_var:  # worse than no correction: the loop lost control
                    diverged = True
                    break
                if blocks.size >= cv.min_blocks and _stopped(
                    blocks, cv.relative_tolerance, cv.strehl_tolerance
                ):
                    converged = True
                    break
        bar.close()
        res = np.asarray(residual)
        kept = res[cv.settle :]
        if diverged or kept.size == 0:
            return LoopResult(res, np.nan, np.nan, False, diverged, cv.settle, np.empty(0))
        blocks = kept[: kept.size // cv.block * cv.block].reshape(-1, cv.block).mean(axis=1)
        sem = float(blocks.std(ddof=1) / np.sqrt(blocks.size)) if blocks.size > 1 else np.nan
        snaps = np.asarray(snapshots) if snapshot_every else None
        return LoopResult(
            res, float(kept.mean()), sem, converged, False, cv.settle, np.exp(-kept), snaps
        )


def _stopped(blocks: np.ndarray, tolerance: float, strehl_tolerance: float) -> bool:
    """Standard error small (relative to the mean, or on the Strehl) and no drift."""
    m = blocks.mean()
    sem = blocks.std(ddof=1) / np.sqrt(blocks.size)
    if sem > tolerance * abs(m) and sem * np.exp(-m) > strehl_tolerance:
        return False
    h = blocks.size // 2
    a, b = blocks[:h], blocks[-h:]
    se = np.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size) if h > 1 else np.inf
    drift = abs(a.mean() - b.mean())
    return bool(drift <= 3 * se or drift <= tolerance * abs(m))
