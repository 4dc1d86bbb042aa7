"""The sodium laser guide star: density profiles and the 3D source seen from the pupil.

- :class:`LaserGuideStar` — slices, return weights, launcher and beam; elongation and kernels
  of each pupil point (:mod:`.guide_star`).
- :func:`from_config` — the LGS of an ``lgs`` config section for a telescope.
- :func:`launch_angles` — position angles of evenly spaced launchers, deg.
- :func:`with_launch_angle` — an ``lgs`` config section with its launcher moved.
- :data:`LGS_NOISELESS_MODES` — tip, tilt, focus: the modes an LGS loop does not control.
- :func:`sodium_density` — a configured sodium profile's density (:mod:`.sodium_profile`).
- :func:`profile_extent_km` — the altitudes a profile spans, km.
- :func:`read_profile` — a tabulated profile from a file (altitudes km, relative density).
- :func:`check_profile` — refuse a tabulated profile that is not one, saying why.
"""

from .guide_star import (
    LGS_NOISELESS_MODES,
    LaserGuideStar,
    from_config,
    launch_angles,
    with_launch_angle,
)
from .sodium_profile import check_profile, profile_extent_km, read_profile, sodium_density

__all__ = [
    "LGS_NOISELESS_MODES",
    "LaserGuideStar",
    "check_profile",
    "from_config",
    "launch_angles",
    "profile_extent_km",
    "read_profile",
    "sodium_density",
    "with_launch_angle",
]
