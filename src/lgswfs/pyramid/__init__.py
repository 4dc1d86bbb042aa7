"""The pyramid sensor: diffractive (NGS), exact extended source, brute-force LGS reference,
local geometric model, its correction, convolutional model, and the configured design.

- :class:`Pyramid` — geometry of a modulated four-sided pyramid (:mod:`.diffractive`).
- :func:`pyramid_model` — build its diffractive model for a point source.
- :class:`PyramidModel` — noiseless frames, reduced intensity and calibration of that model.
- :func:`mode_phases` — a modal basis's phase maps on the pyramid's pupil.
- :func:`extended_source_pyramid` — exact frames of an extended incoherent source
  (:mod:`.extended_source`: the mutual-intensity sum).
- :func:`reference_frame` — brute-force frame of the 3D sodium LGS (:mod:`.reference`).
- :func:`local_pyramid` — build the local geometric model with an LGS or modulation (:mod:`.local`).
- :class:`LocalPyramid` — that model: each pupil pixel sees its own image of the source.
- :class:`LocalModelCorrection` — measured correction of the local model (:mod:`.correction`).
- :func:`convolutional_interaction_matrix` — the paper's convolutional route
  (:mod:`.convolutional`).
- :func:`modal_optical_gains` — the convolutional model's optical gains of each mode.
- :class:`ResidualOpticalGains` — those gains about a closed-loop residual (its coherence).
- :func:`local_model` — the configured design's local model (:mod:`.design`).
- :func:`exact_lgs_response` — the configured design's exact LGS interaction matrix.
"""

from .convolutional import (
    ResidualOpticalGains,
    convolutional_interaction_matrix,
    modal_optical_gains,
)
from .correction import LocalModelCorrection
from .design import exact_lgs_response, local_model
from .diffractive import Pyramid, PyramidModel, mode_phases, pyramid_model
from .extended_source import extended_source_pyramid
from .local import LocalPyramid, local_pyramid
from .reference import reference_frame

__all__ = [
    "ResidualOpticalGains",
    "LocalModelCorrection",
    "LocalPyramid",
    "Pyramid",
    "PyramidModel",
    "convolutional_interaction_matrix",
    "exact_lgs_response",
    "extended_source_pyramid",
    "local_model",
    "local_pyramid",
    "modal_optical_gains",
    "mode_phases",
    "pyramid_model",
    "reference_frame",
]
