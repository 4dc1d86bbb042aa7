"""Pupil sampling: a square grid of pixel centres over the telescope aperture.

Conventions (DESIGN §2): positions in metres, origin at the pupil centre, x to the right (second
array axis), y up (first array axis, increasing index = increasing y).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PupilGrid:
    """A square grid of ``n_pixels`` × ``n_pixels`` pixel centres spanning ``diameter``.

    Parameters
    ----------
    diameter : float
        Width of the grid, m (the telescope diameter).
    n_pixels : int
        Pixels across the grid.
    central_obstruction : float
        Obstruction diameter as a fraction of ``diameter``.
    """

    diameter: float
    n_pixels: int
    central_obstruction: float = 0.0

    def __post_init__(self) -> None:
        if self.diameter <= 0:
            raise ValueError(f"diameter must be positive, got {self.diameter}")
        if self.n_pixels < 2:
            raise ValueError(f"n_pixels must be at least 2, got {self.n_pixels}")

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

    def mask(self) -> np.ndarray:
        """Boolean pupil, shape (n_pixels, n_pixels): pixel centres inside the annulus."""
        x, y = self.meshgrid()
        r = np.hypot(x, y)
        radius = self.diameter / 2
        return (r <= radius) & (r >= self.central_obstruction * radius)
