r"""The sodium laser guide star seen from the pupil: slices, perspective elongation, kernels.

Geometry (DESIGN §3.2). The laser is launched from ``r_L`` in the pupil plane, parallel to the
telescope axis; the sensor is focused at ``h_ref``. A sodium slice at altitude h seen from pupil
point r appears at the angle

    θ(r, h) = (r_L − r) (1/h − 1/h_ref)                                          [rad]

relative to the h_ref point: along the subaperture→launcher direction u = (r_L − r)/\|r_L − r\|,
at the signed offset ρ g(h) with ρ = \|r_L − r\| and g(h) = 1/h − 1/h_ref. The full elongation is
ρ (1/h_bottom − 1/h_top) = ρ Δh / (h_bottom h_top) ≈ ρ Δh / h_ref². Each slice is spread by the
transverse beam profile, a Gaussian of FWHM ``beam_fwhm_arcsec``. Slice weights follow the sodium
density (times 1/h² when ``return_inverse_square``). ``h_ref`` is chosen so that the spot's
centroid is the reference direction: 1/h_ref = Σ w(h)/h (the return-weighted mean of 1/h). At a
zenith angle z altitudes become ranges h / cos z. The defocus of out-of-focus slices across one
subaperture (d \|g(h)\|, ≈0.1″ for 0.5 m) is neglected in the SH kernels.

Because every subaperture sees the same profile scaled by its own ρ, the Fourier transform of the
kernel of subaperture k factorises,

    K̂_k(f) = exp(−2π² σ_b² \|f\|²) · P̂(ρ_k f·u_k),    P̂(t) = Σ_h w_h exp(−2iπ t ℓ(h)),

with ℓ(h) = g(h) in arcsec per metre of baseline: P̂ is tabulated once, finely, and interpolated.
Angles are arcsec, spatial frequencies cycles/arcsec. The density profiles are
:mod:`lgswfs.lgs.sodium_profile`.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..units import FWHM_TO_SIGMA, RAD_TO_ARCSEC
from .sodium_profile import profile_extent_km, sodium_density

LGS_NOISELESS_MODES = 3
"""Modes 1–3 (tip, tilt, focus): with the LGS they are corrected by a separate noiseless loop
(paper §3.1), so the LGS loop controls modes ≥ 4 (zero-based indices ≥ 3)."""


@dataclass(frozen=True)
class LaserGuideStar:
    """A sodium LGS: slice altitudes and return weights, launch position and beam width.

    Parameters
    ----------
    altitudes : numpy.ndarray
        Slice ranges along the line of sight, m, shape (n_h,).
    weights : numpy.ndarray
        Fraction of the return from each slice (sums to 1), shape (n_h,).
    launch_position : tuple of float
        (x, y) of the launch telescope in the pupil plane, m.
    beam_fwhm_arcsec : float
        FWHM of the transverse beam profile (Gaussian), arcsec.
    """

    altitudes: np.ndarray
    weights: np.ndarray
    launch_position: tuple[float, float]
    beam_fwhm_arcsec: float

    @property
    def h_ref(self) -> float:
        """Focus range of the sensor, m: 1/h_ref = Σ w/h (the spot centroid is on axis)."""
        return float(1.0 / np.sum(self.weights / self.altitudes))

    @property
    def offsets_arcsec_per_m(self) -> np.ndarray:
        """ℓ(h) = (1/h − 1/h_ref) in arcsec per metre of baseline, shape (n_h,)."""
        return (1.0 / self.altitudes - 1.0 / self.h_ref) * RAD_TO_ARCSEC

    @classmethod
    def gaussian_spot(cls, fwhm_arcsec: float) -> LaserGuideStar:
        """A non-elongated Gaussian spot of ``fwhm_arcsec`` (one slice, launched on axis of the
        subaperture at the origin): the kernel of a Gaussian object."""
        return cls(np.array([90e3]), np.array([1.0]), (0.0, 0.0), float(fwhm_arcsec))

    def baselines(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Distance ρ (m) and direction angle ψ (rad, from +x) of r_L − r for pupil points (x, y)."""
        dx = self.launch_position[0] - np.asarray(x, dtype=float)
        dy = self.launch_position[1] - np.asarray(y, dtype=float)
        return np.hypot(dx, dy), np.arctan2(dy, dx)

    def elongation(self, x: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
        """Elongation of the spot seen from pupil points (x, y) (m).

        Returns
        -------
        dict
            ``length_arcsec``: full extent ρ (1/h_min − 1/h_max); ``rms_arcsec``: RMS extent of
            the return-weighted profile along the elongation; ``angle_deg``: direction of the
            elongation (from the subaperture towards the launcher; the spot extends both ways),
            degrees from +x; all of the shape of ``x``.
        """
        rho, psi = self.baselines(x, y)
        ell = self.offsets_arcsec_per_m
        span = ell.max() - ell.min()
        rms = np.sqrt(np.sum(self.weights * ell**2))
        return {
            "length_arcsec": rho * span,
            "rms_arcsec": rho * rms,
            "angle_deg": np.degrees(psi),
        }

    def profile_transform(self, t: np.ndarray) -> np.ndarray:
        """P̂(t) = Σ_h w_h exp(−2iπ t ℓ(h)), t in (cycles/arcsec)·m, any shape."""
        t = np.asarray(t, dtype=float)
        return np.exp(-2j * np.pi * t[..., None] * self.offsets_arcsec_per_m) @ self.weights

    def kernel_transform(
        self,
        fx: np.ndarray,
        fy: np.ndarray,
        x: np.ndarray,
        y: np.ndarray,
        chunk: int = 64,
    ) -> np.ndarray:
        """Fourier transforms of the kernels seen from pupil points (x, y).

        Parameters
        ----------
        fx, fy : numpy.ndarray
            Spatial frequencies, cycles/arcsec, same shape F (e.g. an rfft2 grid).
        x, y : numpy.ndarray
            Subaperture centres, m, shape (n,).
        chunk : int
            Subapertures per batch.

        Returns
        -------
        numpy.ndarray
            K̂, complex64, shape (n,) + F; K̂(0) = 1. P̂ is tabulated at a step of 1/(256 · span of
            ℓ) and linearly interpolated (relative error < 1e-4).
        """
        rho, psi = self.baselines(x, y)
        ell = self.offsets_arcsec_per_m
        span = max(ell.max() - ell.min(), 1e-30)
        fmax = float(np.sqrt(np.max(fx**2 + fy**2)))
        tmax = float(rho.max() * fmax) * 1.001 + 1e-12
        step = 1.0 / (256 * span)
        n_step = max(int(np.ceil(tmax / step)), 1)
        table_t = step * np.arange(-n_step, n_step + 1)  # symmetric, holds t = 0 exactly
        table = self.profile_transform(table_t)
        sigma = self.beam_fwhm_arcsec * FWHM_TO_SIGMA
        beam = np.exp(-2 * np.pi**2 * sigma**2 * (fx**2 + fy**2))
        out = np.empty((rho.size,) + np.shape(fx), dtype=np.complex64)
        for s in range(0, rho.size, chunk):
            e = slice(s, s + chunk)
            ux, uy = np.cos(psi[e]), np.sin(psi[e])
            t = rho[e, None, None] * (fx[None] * ux[:, None, None] + fy[None] * uy[:, None, None])
            p = np.interp(t, table_t, table.real) + 1j * np.interp(t, table_t, table.imag)
            out[e] = p * beam
        return out

    def kernel_image(
        self, x: float, y: float, theta_x: np.ndarray, theta_y: np.ndarray
    ) -> np.ndarray:
        """The kernel seen from pupil point (x, y), sampled at angles (arcsec), normalised to
        unit integral (per arcsec²), by direct summation of the slices (for plots and tests)."""
        rho, psi = self.baselines(x, y)
        ell = self.offsets_arcsec_per_m * rho
        cx, cy = ell * np.cos(psi), ell * np.sin(psi)
        s = self.beam_fwhm_arcsec * FWHM_TO_SIGMA
        tx, ty = np.asarray(theta_x)[..., None], np.asarray(theta_y)[..., None]
        g = np.exp(-0.5 * ((tx - cx) ** 2 + (ty - cy) ** 2) / s**2) / (2 * np.pi * s**2)
        return g @ self.weights


def from_config(
    lgs: Mapping[str, Any], diameter: float, n_slices: int | None = None
) -> LaserGuideStar:
    """Build the LGS of the ``lgs`` config section for a telescope of ``diameter`` (m).

    Slices sample the profile's extent uniformly with ``n_slices`` points (default: the
    profile's ``n_altitudes``); each weight is the density integrated over its slice (so a
    narrow peak keeps its return whatever the sampling), times 1/h² if configured.
    """
    prof = lgs["sodium_profile"]
    n = int(n_slices or prof.get("n_altitudes", 41))
    lo, hi = profile_extent_km(prof)
    edges = np.linspace(lo, hi, n + 1)
    fine = np.linspace(lo, hi, 64 * n + 1)
    dens = sodium_density(prof, fine)
    # integrate the density over each slice (trapezoid on a 64× finer grid)
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (dens[1:] + dens[:-1]) * np.diff(fine))])
    w = np.diff(np.interp(edges, fine, cum))
    h_km = 0.5 * (edges[1:] + edges[:-1])
    if lgs.get("return_inverse_square", True):
        w = w / h_km**2
    keep = w > 0
    h_km, w = h_km[keep], w[keep]
    if w.sum() <= 0:
        raise ValueError("the sodium profile has no return")
    cosz = np.cos(np.radians(lgs.get("zenith_angle_deg", 0.0)))
    launch = lgs.get("launch", {})
    radius = diameter / 2 * launch.get("radius_fraction", 1.0)
    pa = np.radians(launch.get("position_angle_deg", -90.0))
    return LaserGuideStar(
        altitudes=h_km * 1e3 / cosz,
        weights=w / w.sum(),
        launch_position=(float(radius * np.cos(pa)), float(radius * np.sin(pa))),
        beam_fwhm_arcsec=float(lgs["beam_fwhm_arcsec"]),
    )


def launch_angles(first_deg: float, n_lgs: int) -> np.ndarray:
    """Position angles of ``n_lgs`` launchers evenly spaced from ``first_deg``, deg."""
    return (first_deg + 360.0 / n_lgs * np.arange(n_lgs)) % 360.0


def with_launch_angle(lgs_cfg: Mapping[str, Any], angle_deg: float) -> dict:
    """The ``lgs`` config section with the launcher moved to position angle ``angle_deg``."""
    out = copy.deepcopy(dict(lgs_cfg))
    out.setdefault("launch", {})["position_angle_deg"] = float(angle_deg)
    return out
