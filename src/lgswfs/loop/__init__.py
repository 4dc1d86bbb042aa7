"""The AO loop: the integrator and its noise propagation, and the end-to-end closed loop.

- :class:`Integrator` — pure integrator with gain and delay (:mod:`.controller`).
- :func:`noise_propagation_factor` — δ: measurement noise to residual variance.
- :class:`ClosedLoop` — end-to-end loop on a static screen with any sensor (:mod:`.end_to_end`).
- :class:`LoopSensor` — what a sensor gives the loop: a frame's measurement and its noise.
"""

from .controller import Integrator, noise_propagation_factor
from .end_to_end import ClosedLoop, LoopSensor

__all__ = ["ClosedLoop", "Integrator", "LoopSensor", "noise_propagation_factor"]
