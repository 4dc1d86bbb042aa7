r"""Integrator controller of the AO loop and its noise propagation factor δ (DESIGN §3.5).

Discrete-time loop, one step per WFS frame k. The residual of frame k is e_k = φ − m_k; the WFS
measures y_k = e_k + w_k (w: noise); the integrator accumulates u_k = u_{k−1} + g y_k, and the
mirror applies it ``delay_frames`` = d frames later, m_k = u_{k−d}. In z-transform,

    E(z) = Φ(z) / (1 + L(z)) − L(z) / (1 + L(z)) · W(z),   L(z) = g z^{−d} / (1 − z^{−1}),

so white measurement noise of variance σ²_w reaches the residual with variance δ σ²_w,

    δ = (1/2π) ∫ \|L / (1 + L)\|² dω = Σ_k h_k²,

h the impulse response of the noise transfer function. For g = 0.3, d = 2, δ = 0.2422 (the paper
uses 0.33). The loop is stable when the roots of z^d − z^{d−1} + g = 0 are inside the unit circle
(d = 2: g < 1).

A sensor whose response at the loop's residual is g_i times the one it was calibrated with (its
optical gain, Korkiakoski et al. 2008) makes the measurement y = g_i (e + w/g_i): the loop of
mode i runs at the effective gain g·g_i on a noise w/g_i, and its residual noise variance is

    δ_i = δ(g·g_i) / g_i²   per unit variance of w                       (:func:`modal_noise_factor`)

(at g = 0.3, d = 2: 5.5 % above δ(g) for g_i = 0.9, 13 % for 0.8, 56 % for 0.5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

PAPER_NOISE_PROPAGATION = 0.33
"""δ the paper uses (§2.1)."""


class UnstableLoopError(ValueError):
    """The loop with this gain and sensor response has a closed-loop pole on or outside the
    unit circle."""


@dataclass(frozen=True)
class Integrator:
    """Pure integrator with gain g and a delay of d frames.

    Parameters
    ----------
    gain : float
        Loop gain g (> 0).
    delay_frames : int
        Frames between a measurement and the mirror correcting it (≥ 1).
    """

    gain: float
    delay_frames: int

    def __post_init__(self) -> None:
        if self.gain <= 0:
            raise ValueError("the loop gain must be positive")
        if self.delay_frames < 1:
            raise ValueError(
                "delay_frames must be ≥ 1 (a measurement cannot correct its own frame)"
            )

    def poles(self, optical_gain: float = 1.0) -> np.ndarray:
        """Closed-loop poles, roots of z^d − z^{d−1} + g·og = 0.

        Parameters
        ----------
        optical_gain : float
            Sensor gain relative to its calibration (scales g).
        """
        d = self.delay_frames
        coeffs = np.zeros(d + 1)
        coeffs[0], coeffs[1] = 1.0, -1.0
        coeffs[d] += self.gain * optical_gain
        return np.roots(coeffs)

    def is_stable(self, optical_gain: float = 1.0) -> bool:
        """All closed-loop poles strictly inside the unit circle."""
        return bool(np.all(np.abs(self.poles(optical_gain)) < 1.0))

    def settling_frames(self, tolerance: float = 1e-3, optical_gain: float = 1.0) -> int:
        """Frames for a transient to decay to ``tolerance`` of its initial value (slowest pole)."""
        r = float(np.abs(self.poles(optical_gain)).max())
        if r >= 1.0:
            raise UnstableLoopError(
                f"unstable loop (gain {self.gain} × optical gain {optical_gain})"
            )
        if r < 1e-12:  # dead-beat: the transient is gone once the delay has passed
            return self.delay_frames + 1
        return int(np.ceil(np.log(tolerance) / np.log(r))) + self.delay_frames

    def noise_impulse_response(self, n: int | None = None, optical_gain: float = 1.0) -> np.ndarray:
        """Response h_k of the residual to a unit noise impulse at k = 0 (the NTF's h), for a
        sensor of gain ``optical_gain`` relative to its calibration (the loop gain becomes
        g·optical_gain; the noise enters the measurement as it is)."""
        if not self.is_stable(optical_gain):
            raise UnstableLoopError(
                f"unstable loop: gain {self.gain} × optical gain {optical_gain} with "
                f"{self.delay_frames} frames of delay"
            )
        if n is None:
            n = max(64, 40 * self.settling_frames(1e-12, optical_gain))
        g, d = self.gain, self.delay_frames
        e = np.zeros(n)
        u = 0.0
        w0 = 1.0
        for k in range(n):
            if k >= d:  # the mirror applies u_{k−d}: measurement k−d = og e_{k−d} + w_{k−d}
                u += g * (optical_gain * e[k - d] + (w0 if k == d else 0.0))
            e[k] = -u
        return e

    def noise_propagation(self, optical_gain: float = 1.0) -> float:
        """δ = Σ h_k²: the residual variance per unit variance of white measurement noise (for a
        sensor of gain ``optical_gain`` relative to its calibration: δ(g·og)/og²)."""
        h = self.noise_impulse_response(optical_gain=optical_gain)
        return float(np.sum(h**2))

    def noise_propagations(self, optical_gains: np.ndarray, chunk: int = 256) -> np.ndarray:
        """:meth:`noise_propagation` of each of ``optical_gains`` (1-D), the same numbers: the
        impulse responses' recursion runs for many gains at once (in chunks of ``chunk`` gains
        of similar length n, each summed over its own n terms).

        Raises
        ------
        UnstableLoopError
            If any gain makes the loop unstable.
        """
        og = np.asarray(optical_gains, dtype=float).ravel()
        # each gain's length as noise_impulse_response takes it (settling_frames refuses an
        # unstable gain)
        n = np.array([max(64, 40 * self.settling_frames(1e-12, v)) for v in og])
        order = np.argsort(n, kind="stable")
        out = np.empty(og.size)
        g, d = self.gain, self.delay_frames
        start = 0
        while start < og.size:
            # a chunk of gains whose lengths differ by at most 25 % (no long tail for short ones)
            stop = start + 1
            while stop < min(start + chunk, og.size) and n[order[stop]] <= 1.25 * n[order[start]]:
                stop += 1
            idx = order[start:stop]
            v, lengths = og[idx], n[idx]
            e = np.zeros((idx.size, int(lengths.max())))
            u = np.zeros(idx.size)
            for k in range(e.shape[1]):
                if k >= d:  # as noise_impulse_response, element by element
                    u += g * (v * e[:, k - d] + (1.0 if k == d else 0.0))
                e[:, k] = -u
            out[idx] = [np.sum(e[i, : lengths[i]] ** 2) for i in range(idx.size)]
            start = stop
        return out


def noise_propagation_factor(gain: float, delay_frames: int, setting: str | float) -> float:
    """δ of the config: ``"transfer_function"`` (from gain and delay) or a fixed number."""
    if setting == "transfer_function":
        return Integrator(gain, delay_frames).noise_propagation()
    return float(setting)


def modal_noise_factor(
    gain: float, delay_frames: int, optical_gains: np.ndarray | float
) -> np.ndarray:
    """δ_i = δ(g·g_i) / g_i² of each mode: residual noise variance per unit variance of its
    measurement noise when the sensor's gain for it is g_i times its calibration.

    Parameters
    ----------
    gain : float
        Loop gain g.
    delay_frames : int
        Frames of delay d.
    optical_gains : array_like
        g_i (> 0), any shape.

    Returns
    -------
    numpy.ndarray
        δ_i, the shape of ``optical_gains``.

    Raises
    ------
    ValueError
        If a mode's loop is unstable (g·g_i beyond the stability limit) or g_i ≤ 0.
    """
    og = np.asarray(optical_gains, dtype=float)
    if np.any(og <= 0):
        raise ValueError("optical gains must be positive")
    loop = Integrator(gain, delay_frames)
    # δ depends on g·g_i only: tabulate on the distinct values (modes share few, rounded to 1e-6)
    values, inverse = np.unique(np.round(og, 6), return_inverse=True)
    table = loop.noise_propagations(values)
    return table[inverse].reshape(og.shape)


def simulate_scalar_loop(
    integrator: Integrator,
    n_frames: int,
    rng: np.random.Generator,
    noise_rms: float = 1.0,
    optical_gain: float = 1.0,
) -> np.ndarray:
    """Residual of a scalar loop on a zero disturbance with white Gaussian measurement noise,
    the sensor measuring ``optical_gain`` × the residual.

    An independent check of :meth:`Integrator.noise_propagation`: var(residual) / noise_rms² → δ
    (δ(g·og)/og² with an optical gain).

    Returns
    -------
    numpy.ndarray
        e_k, shape (n_frames,).
    """
    g, d = integrator.gain, integrator.delay_frames
    w = rng.normal(0.0, noise_rms, n_frames)
    e = np.zeros(n_frames)
    u = np.zeros(n_frames)  # u_k after measurement k
    for k in range(n_frames):
        e[k] = -(u[k - d] if k >= d else 0.0)
        u[k] = (u[k - 1] if k else 0.0) + g * (optical_gain * e[k] + w[k])
    return e


def matrix_noise_covariance(
    gain: float, delay_frames: int, response: np.ndarray, noise_covariance: np.ndarray
) -> np.ndarray:
    """Covariance of the residual's modal coefficients driven by measurement noise when the
    sensor's modal response about the residual is a matrix G (optical gains with cross-talk).

    The loop of all controlled modes at once: u_k = u_{k−1} + g (G e_k + w_k), e_k = −u_{k−d}
    (the noise part of the residual; the static screen's is rejected), w white with covariance
    Σ. With G = V Λ V⁻¹ the loop falls apart into scalar loops of complex gain g λ_j driven by
    ν = V⁻¹ w, of covariance S = V⁻¹ Σ V⁻ᴴ; the impulse response h_j of loop j (state
    s = (u_k, …, u_{k−d+1}), companion matrix A_j) gives

        Cov(e) = V (g² S ∘ H) Vᴴ,   H_jk = Σ_t h_j(t) h_k(t)* = X_jk[0, 0],

    summed in blocks of frames until the slowest pole has decayed to 10⁻⁸ (10⁻¹⁶ in
    variance). For a diagonal G it is δ(g·g_i)/g_i² Σ_ii on the diagonal
    (:func:`modal_noise_factor`); it is the stationary solution of the discrete Lyapunov
    equation of the stacked loop, in O(n² T) instead of O((d n)³).

    Parameters
    ----------
    gain : float
        Loop gain g.
    delay_frames : int
        Frames of delay d (≥ 1).
    response : numpy.ndarray
        G, (n, n): reconstructed coefficient of mode i per unit of mode j about the residual.
    noise_covariance : numpy.ndarray
        Σ, (n, n), rad²: the reconstructed measurement noise.

    Returns
    -------
    numpy.ndarray
        Residual covariance, rad², float64 (n, n).

    Raises
    ------
    ValueError
        If the loop with this response is unstable.
    """
    G = np.asarray(response, dtype=float)
    d = int(delay_frames)
    lam, V = np.linalg.eig(G)
    radius = _pole_radius(gain * lam, d)
    if radius >= 1:
        raise UnstableLoopError(
            "unstable loop: the response puts a closed-loop pole outside the unit circle"
        )
    Vinv = np.linalg.inv(V)
    S = Vinv @ np.asarray(noise_covariance, dtype=float) @ Vinv.conj().T
    H = _impulse_gram(gain * lam, d, radius)
    P = V @ (gain**2 * S * H) @ V.conj().T
    return P.real


def _pole_radius(loop_gains: np.ndarray, d: int) -> float:
    """Largest |z| of the roots of z^d − z^{d−1} + γ = 0 over the γ, from the companion
    matrices of u_k = u_{k−1} − γ u_{k−d}."""
    A = np.zeros((loop_gains.size, d, d), dtype=complex)
    A[:, 0, 0] = 1.0
    A[:, 0, d - 1] -= loop_gains
    for b in range(1, d):
        A[:, b, b - 1] = 1.0
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _impulse_gram(loop_gains: np.ndarray, d: int, radius: float, block: int = 256) -> np.ndarray:
    """H_jk = Σ_t h_j(t) h_k(t)* of the loops u_k = u_{k−1} − γ_j u_{k−d} + x_k (h: the
    response to x = δ_k), complex (n, n), summed ``block`` frames at a time until radius^t
    < 10⁻⁸."""
    n = loop_gains.size
    frames = d + 1 if radius < 1e-8 else int(np.ceil(np.log(1e-8) / np.log(radius))) + d + 1
    H = np.zeros((n, n), dtype=complex)
    buf = np.zeros((d + block, n), dtype=complex)  # d rows of history, then the block's frames
    for t0 in range(0, frames, block):
        b = min(block, frames - t0)
        for r in range(d, d + b):
            buf[r] = buf[r - 1] - loop_gains * buf[r - d]
            if t0 == 0 and r == d:
                buf[r] += 1.0  # the impulse at t = 0
        H += buf[d : d + b].T @ buf[d : d + b].conj()
        buf[:d] = buf[b : b + d]
    return H
