"""Pupil sampling: a square grid of pixel centres over the telescope aperture.

Conventions (DESIGN §2): positions in metres, origin at the pupil centre, x to the right (second
array axis), y up (first array axis, increasing index = increasing y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .aperture import Aperture, circular


@dataclass(frozen=True)
class PupilGrid:
    """A square grid of ``n_pixels`` × ``n_pixels`` pixel centres spanning ``diameter``.

    Parameters
    ----------
    diameter : float
        Width of the grid, m (the telescope diameter).
    n_pixels : int
        Pixels across the grid.
    aperture : Aperture, optional
        The telescope's aperture (:mod:`lgswfs.optics.aperture`); default (None) the disc of
        ``diameter``.
    """

    diameter: float
    n_pixels: int
    aperture: Aperture | None = None

    def __post_init__(self) -> None:
        if self.diameter <= 0:
            raise ValueError(f"diameter must be positive, got {self.diameter}")
        if self.n_pixels < 2:
            raise ValueError(f"n_pixels must be at least 2, got {self.n_pixels}")
        if self.aperture is None:
            object.__setattr__(self, "aperture", circular(self.diameter))

    @property
    def pixel_size(self) -> float:
        """Pixel pitch, m."""
        return self.diameter / self.n_pixels

    @property
    def coordinates(self) -> np.ndarray:
        """1-D pixel-centre coordinates, m, shape (n_pixels,), symmetric about 0."""
        return (np.arange(self.n_pixels) + 0.5 - self.n_pixels / 2) * self.pixel_size

    def meshgrid(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, y) pixel-centre coordinates, m, each of shape (n_pixels, n_pixels), indexed [y, x]."""
        c = self.coordinates
        x, y = np.meshgrid(c, c, indexing="xy")
        return x, y

    @property
    def central_obstruction(self) -> float:
        """The aperture's central obstruction, fraction of ``diameter``."""
        return self.aperture.obstruction / self.diameter

    def mask(self) -> np.ndarray:
        """Boolean pupil, shape (n_pixels, n_pixels): the pixel centres the aperture
        transmits."""
        x, y = self.meshgrid()
        return self.aperture.transmits(x, y)
