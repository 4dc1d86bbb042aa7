"""The AO loop: the integrator and its noise propagation, and the end-to-end closed loop.

- :class:`Integrator` — pure integrator with gain and delay (:mod:`.controller`).
- :func:`noise_propagation_factor` — δ: measurement noise to residual variance.
- :class:`UnstableLoopError` — a gain and response with a closed-loop pole outside the unit
  circle.
- :class:`ClosedLoop` — end-to-end loop on a static screen with any sensor (:mod:`.end_to_end`).
- :class:`LoopSensor` — what a sensor gives the loop: a frame's measurement and its noise.
- :class:`InjectedNoiseSensor` — a sensor's noiseless measurement plus the model's noise.
- :func:`modal_noise_factor` — δ(g·g_i)/g_i²: the noise a mode's loop propagates at gain g_i.
- :func:`matrix_noise_covariance` — the same for a response matrix with cross-talk.
- :func:`push_pull_gains` — modal optical gains about residual phases (:mod:`.optical_gains`).
- :func:`push_pull_matrix` — the full modal response about residual phases.
- :func:`predicted_mode_noise` — each estimator's modal noise about the loop's residuals
  (:mod:`.residual_noise`).
- :class:`ResidualNoiseModel` — the noise model at the residual, solved as a fixed point without
  a loop (:mod:`.residual_model`).
- :class:`PyramidNoise` — a pyramid's optical gains and measurement noise about residuals.
- :class:`ShackHartmannNoise` — the same for a Shack-Hartmann.
- :class:`CrossTalk` — a sensor's full modal response about each screen's residual, and the
  loop's noise with it.
"""

from .controller import (
    Integrator,
    UnstableLoopError,
    matrix_noise_covariance,
    modal_noise_factor,
    noise_propagation_factor,
)
from .end_to_end import ClosedLoop, InjectedNoiseSensor, LoopSensor
from .optical_gains import push_pull_gains, push_pull_matrix
from .residual_model import CrossTalk, PyramidNoise, ResidualNoiseModel, ShackHartmannNoise
from .residual_noise import predicted_mode_noise

__all__ = [
    "ClosedLoop",
    "CrossTalk",
    "InjectedNoiseSensor",
    "Integrator",
    "LoopSensor",
    "PyramidNoise",
    "ResidualNoiseModel",
    "ShackHartmannNoise",
    "UnstableLoopError",
    "matrix_noise_covariance",
    "modal_noise_factor",
    "noise_propagation_factor",
    "predicted_mode_noise",
    "push_pull_gains",
    "push_pull_matrix",
]
