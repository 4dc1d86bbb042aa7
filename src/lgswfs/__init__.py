"""lgswfs: noise propagation of Shack-Hartmann and pyramid wavefront sensors with a laser guide star.

The physics lives in small modules named for what they model (``photometry``, ``pupil``,
``deformable_mirror``, ``turbulence``, ``phase_screens``, ``kl_basis``); the pipeline stages that
turn a config slice into a dataset live in :mod:`lgswfs.stages`; :mod:`lgswfs.datasets` is the one
place that writes NetCDF.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("lgswfs")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
