"""lgswfs: noise propagation of Shack-Hartmann and pyramid wavefront sensors with a laser guide star.

The physics is in topic packages, each importing only those listed before it:

- :mod:`lgswfs.units` — unit conversions;
- :mod:`lgswfs.atmosphere` — von Kármán statistics and phase screens;
- :mod:`lgswfs.optics` — pupil, Zernike, deformable mirror, modal (KL) basis, photometry;
- :mod:`lgswfs.lgs` — sodium profiles and the 3D laser guide star;
- :mod:`lgswfs.estimation` — sensitivities, GLS, best estimators, limiting magnitudes;
- :mod:`lgswfs.shack_hartmann` — spots, centroiding, calibration, matched filter, CoG theory;
- :mod:`lgswfs.pyramid` — diffractive, exact extended-source, reference, local, convolutional;
- :mod:`lgswfs.loop` — the controller and the end-to-end closed loop.

The pipeline is above them: :mod:`lgswfs.pipeline` (config, datasets — the one place that
writes NetCDF —, the variable catalogue, runtime), :mod:`lgswfs.stages` (a config slice and
datasets in, a dataset out), :mod:`lgswfs.figures` (datasets in, a figure out), and the
command line :mod:`lgswfs.cli`. The contracts are in ``pyproject.toml`` (``lint-imports``).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("lgswfs")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

__all__ = ["__version__"]
