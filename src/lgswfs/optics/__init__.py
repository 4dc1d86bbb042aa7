"""The telescope's optics: pupil, deformable mirror, modal basis, photometry.

- :class:`PupilGrid` — square grid of pixel centres over the aperture (:mod:`.pupil`).
- :class:`Aperture` — where the pupil transmits: outer circle, obstruction, spiders, segments
  (:mod:`.aperture`).
- :func:`elt` — the ELT's: 798 hexagonal segments, six spiders.
- :func:`tmt` — TMT's: 492 hexagonal segments, its obstruction and spiders.
- :func:`gmt` — the GMT's: seven circular mirrors and the secondary's truss.
- :func:`aperture_from_config` — a telescope's aperture from its ``pupil`` configuration.
- :func:`zernike` — the Noll-normalised Zernike polynomials the basis starts from (:mod:`.zernike`).
- :class:`DeformableMirror` — Fried-geometry DM with Gaussian influence functions
  (:mod:`.deformable_mirror`).
- :class:`ModalBasis` — tip, tilt, focus + Karhunen-Loève modes on the DM (:mod:`.modal_basis`).
- :func:`kl_basis` — the double diagonalisation that builds a :class:`ModalBasis`.
- :func:`fitting_residuals` — what a basis's modes cannot fit of phase screens (least squares).
- :func:`evaluate_modes` — phase maps of a basis's modes on a pupil grid, rad.
- :func:`residual_coherence` — the long-exposure coherence J(ρ) of residual phases
  (:mod:`.coherence`).
- :class:`ResidualCoherence` — J, its coherent floor and the angular spread it gives a source.
- :func:`photons` — photons per frame of a guide star, ``photometry`` config (:mod:`.photometry`).
- :func:`photons_per_frame` — photons per frame from magnitude, area and frame time.
"""

from .aperture import Aperture, elt, gmt, tmt
from .aperture import from_config as aperture_from_config
from .coherence import ResidualCoherence, residual_coherence
from .deformable_mirror import DeformableMirror
from .modal_basis import ModalBasis, evaluate_modes, fitting_residuals, kl_basis
from .photometry import photons, photons_per_frame
from .pupil import PupilGrid
from .zernike import zernike

__all__ = [
    "Aperture",
    "DeformableMirror",
    "ModalBasis",
    "PupilGrid",
    "ResidualCoherence",
    "aperture_from_config",
    "elt",
    "evaluate_modes",
    "fitting_residuals",
    "gmt",
    "kl_basis",
    "photons",
    "photons_per_frame",
    "residual_coherence",
    "tmt",
    "zernike",
]
