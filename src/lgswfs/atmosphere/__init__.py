"""The atmosphere: von Kármán statistics of the phase and phase screens drawn from them.

- :func:`r0_at_wavelength` — Fried parameter scaled from one wavelength to another (λ^{6/5}).
- :func:`phase_psd` — von Kármán phase power spectral density, rad² m².
- :func:`phase_variance` — phase variance over an infinite aperture, rad².
- :func:`phase_covariance` — phase covariance at a separation, rad².
- :func:`structure_function` — phase structure function at a separation, rad².
- :func:`phase_screens` — FFT phase screens with subharmonics (:mod:`.phase_screens`).

Modules: :mod:`.turbulence` (statistics), :mod:`.phase_screens` (screens).
"""

from .phase_screens import phase_screens
from .turbulence import (
    phase_covariance,
    phase_psd,
    phase_variance,
    r0_at_wavelength,
    structure_function,
)

__all__ = [
    "phase_covariance",
    "phase_psd",
    "phase_screens",
    "phase_variance",
    "r0_at_wavelength",
    "structure_function",
]
