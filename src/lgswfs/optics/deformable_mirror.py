"""Deformable mirror in Fried geometry with Gaussian influence functions.

An ``n_subapertures`` × ``n_subapertures`` wavefront sensor has (N+1) × (N+1) actuators at the
corners of its subapertures (Fried geometry); the pitch is D / N. Actuators whose centre lies
within ``margin · pitch`` of the aperture's mirrors are valid: within ``D/2 + margin · pitch``
of the centre for the disc; for an obstructed or segmented aperture
(:mod:`lgswfs.optics.aperture`) also not deeper than that in its obstruction or between its
segments (:meth:`lgswfs.optics.aperture.Aperture.distance`; spiders do not count). Each influence function is a
Gaussian normalised to 1 at its actuator,

    IF(r) = exp(ln(c) · (r / pitch)²),

so that its value at the neighbouring actuator (r = pitch) is the mechanical coupling c. A command
of 1 moves the phase by 1 rad at the actuator (at the sensing wavelength). Influence matrices are
``scipy.sparse`` (the support is truncated where IF < ``threshold``).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .aperture import Aperture, circular


@dataclass(frozen=True)
class DeformableMirror:
    """Geometry and influence-function model of a Fried-geometry DM.

    Parameters
    ----------
    diameter : float
        Pupil diameter, m.
    n_subapertures : int
        Subapertures across the pupil, N; the DM has N+1 actuators across.
    mechanical_coupling : float
        Influence-function value at the neighbouring actuator, 0 < c < 1.
    valid_margin : float
        Valid actuators lie within valid_margin · pitch of the aperture's mirrors (pitch units).
    threshold : float
        Influence values below this are dropped from the sparse support.
    aperture : Aperture, optional
        The telescope's aperture (default, None: the disc of ``diameter``).
    """

    diameter: float
    n_subapertures: int
    mechanical_coupling: float
    valid_margin: float = 0.5
    threshold: float = 1e-4
    aperture: Aperture | None = None

    def __post_init__(self) -> None:
        if not 0.0 < self.mechanical_coupling < 1.0:
            raise ValueError(
                f"mechanical_coupling must be in (0, 1), got {self.mechanical_coupling}"
            )
        if self.n_subapertures < 1:
            raise ValueError(f"n_subapertures must be >= 1, got {self.n_subapertures}")
        if not 0.0 < self.threshold < self.mechanical_coupling:
            raise ValueError("threshold must be in (0, mechanical_coupling)")
        if self.aperture is None:
            object.__setattr__(self, "aperture", circular(self.diameter))

    @property
    def pitch(self) -> float:
        """Actuator pitch, m."""
        return self.diameter / self.n_subapertures

    @property
    def n_actuators_across(self) -> int:
        """Actuators across the full square lattice, N + 1."""
        return self.n_subapertures + 1

    @property
    def support_radius(self) -> float:
        """Radius, m, beyond which an influence function is below ``threshold``."""
        return self.pitch * np.sqrt(np.log(self.threshold) / np.log(self.mechanical_coupling))

    def lattice_indices(self) -> tuple[np.ndarray, np.ndarray]:
        """Lattice indices (i along x, j along y) of the valid actuators, each shape (n_valid,).

        Actuators are ordered row by row (y outer, x inner).
        """
        return self._valid_indices

    @functools.cached_property
    def _valid_indices(self) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`lattice_indices`, computed once (a real aperture's distance map costs ~1 s
        at 40 m)."""
        n = self.n_actuators_across
        j, i = np.divmod(np.arange(n * n), n)
        x = (i - self.n_subapertures / 2) * self.pitch
        y = (j - self.n_subapertures / 2) * self.pitch
        reach = self.valid_margin * self.pitch + 1e-9
        valid = self.aperture.distance(x, y, step=self.pitch / 16) <= reach
        return i[valid], j[valid]

    def actuator_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """Valid actuator positions (x, y), m, each shape (n_valid,)."""
        i, j = self.lattice_indices()
        return (i - self.n_subapertures / 2) * self.pitch, (
            j - self.n_subapertures / 2
        ) * self.pitch

    @property
    def n_valid(self) -> int:
        """Number of valid actuators."""
        return int(self.lattice_indices()[0].size)

    def influence(self, r: np.ndarray) -> np.ndarray:
        """Influence-function value at distance ``r`` (m) from an actuator, dimensionless."""
        return np.exp(np.log(self.mechanical_coupling) * (np.asarray(r) / self.pitch) ** 2)

    def influence_matrix(
        self, coordinates: np.ndarray, mask: np.ndarray | None = None
    ) -> sp.csc_matrix:
        """Sparse influence matrix on a square grid.

        Parameters
        ----------
        coordinates : numpy.ndarray
            Uniformly spaced 1-D pixel-centre coordinates, m, shape (n,), used for both x and y.
        mask : numpy.ndarray of bool, optional
            Shape (n, n), indexed [y, x]. If given, rows are the pixels where ``mask`` is True
            (in C order); otherwise all n² pixels.

        Returns
        -------
        scipy.sparse.csc_matrix
            Shape (n_rows, n_valid): phase (rad) per unit command of each actuator.
        """
        c = np.asarray(coordinates, dtype=float)
        n = c.size
        dx = c[1] - c[0]
        xa, ya = self.actuator_positions()
        half = int(np.ceil(self.support_radius / dx)) + 1
        offsets = np.arange(-half, half + 1)
        # nearest grid index of each actuator, then a fixed window of indices around it
        ia = np.rint((xa - c[0]) / dx).astype(np.int64)
        ja = np.rint((ya - c[0]) / dx).astype(np.int64)
        ix = ia[:, None] + offsets[None, :]  # (n_act, w)
        iy = ja[:, None] + offsets[None, :]
        okx = (ix >= 0) & (ix < n)
        oky = (iy >= 0) & (iy < n)
        ixc, iyc = np.clip(ix, 0, n - 1), np.clip(iy, 0, n - 1)
        dxs = c[ixc] - xa[:, None]  # (n_act, w)
        dys = c[iyc] - ya[:, None]
        r2 = dys[:, :, None] ** 2 + dxs[:, None, :] ** 2  # (n_act, w_y, w_x)
        values = np.exp(np.log(self.mechanical_coupling) * r2 / self.pitch**2)
        keep = (values >= self.threshold) & oky[:, :, None] & okx[:, None, :]
        pix = iyc[:, :, None] * n + ixc[:, None, :]
        act = np.broadcast_to(np.arange(xa.size)[:, None, None], values.shape)
        pix, act, values = pix[keep], act[keep], values[keep]
        if mask is not None:
            mask = np.asarray(mask, dtype=bool)
            if mask.shape != (n, n):
                raise ValueError(f"mask shape {mask.shape} does not match grid ({n}, {n})")
            row_of_pixel = np.full(n * n, -1, dtype=np.int64)
            flat = mask.ravel()
            row_of_pixel[flat] = np.arange(int(flat.sum()))
            rows = row_of_pixel[pix]
            inside = rows >= 0
            rows, act, values = rows[inside], act[inside], values[inside]
            n_rows = int(flat.sum())
        else:
            rows, n_rows = pix, n * n
        return sp.csc_matrix((values, (rows, act)), shape=(n_rows, xa.size))
