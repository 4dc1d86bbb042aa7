"""Modal basis on the DM: tip, tilt, focus, then Karhunen-Loève modes of von Kármán turbulence.

Method ("double diagonalisation", e.g. Gendron 1995; Ferreira et al. 2018):

1. Influence matrix F on the pupil pixels (n_p × n_a, sparse) and the geometric covariance
   G = Fᵀ F / n_p; the pupil inner product of two command vectors is ⟨c₁, c₂⟩ = c₁ᵀ G c₂.
2. An orthonormal basis of the DM space, M = U S^(−1/2) from G = U S Uᵀ (Mᵀ G M = I).
3. The turbulence covariance of the influence-function projections, C = Cov(Fᵀ φ / n_p), computed
   in Fourier space: C[:, i] = Fᵀ (B ⊛ W_i) / n_p² with W_i the i-th influence function on the
   pupil and B the von Kármán covariance function; the convolution is a zero-padded FFT, batched
   over actuators, so the cost is n_a FFTs and memory stays O(n_a²) (no pixels × pixels matrix).
4. The constant (piston) and Zernike tip, tilt and focus projected onto the DM space, orthonormalised
   (Gram-Schmidt in that order): tip, tilt and focus are modes 1-3.
5. KL modes: eigenvectors of the turbulence covariance Mᵀ C M in the complement of those four
   directions, by decreasing variance.

Every mode is orthonormal on the pupil (1 rad RMS, zero mean) to rounding, whatever the accuracy of
C, because orthonormality comes from G. Phase in rad at the wavelength of r0 passed in.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.sparse as sp
from tqdm.auto import tqdm

from ..atmosphere.turbulence import phase_covariance, phase_variance, r0_at_wavelength
from .aperture import Aperture
from .aperture import from_config as aperture_from_config
from .deformable_mirror import DeformableMirror
from .pupil import PupilGrid
from .zernike import zernike

log = logging.getLogger(__name__)


def influence_covariance(
    F: sp.spmatrix,
    mask: np.ndarray,
    pixel_size: float,
    r0: float,
    L0: float,
    chunk: int = 32,
    workers: int | None = None,
    progress: bool = True,
) -> np.ndarray:
    """Turbulence covariance of the influence-function projections, C = Cov(Fᵀ φ / n_p).

    The covariance kernel used is B(r) − B(0) = −D(r)/2: it differs from B by a constant, which
    changes C only along the piston direction (removed from every mode) and keeps the FFT
    convolution well conditioned.

    Parameters
    ----------
    F : scipy.sparse matrix
        Influence functions on the pupil pixels, shape (n_p, n_a), rows in C order of ``mask``.
    mask : numpy.ndarray of bool
        Pupil, shape (n, n).
    pixel_size : float
        Pupil pixel, m.
    r0, L0 : float
        Fried parameter and outer scale, m.
    chunk : int
        Actuators per FFT batch.
    workers : int, optional
        FFT threads.
    progress : bool
        Show a progress bar.

    Returns
    -------
    numpy.ndarray
        C, rad², shape (n_a, n_a), symmetric.
    """
    n = mask.shape[0]
    n_p = int(mask.sum())
    n_a = F.shape[1]
    N2 = 2 * n
    lag = np.minimum(np.arange(N2), N2 - np.arange(N2)) * pixel_size
    kernel = phase_covariance(np.hypot(lag[:, None], lag[None, :]), r0, L0) - phase_variance(r0, L0)
    kernel_ft = scipy.fft.rfft2(kernel, workers=workers)
    rows = np.flatnonzero(mask.ravel())
    F = sp.csc_matrix(F)
    FT = F.T.tocsr()
    C = np.empty((n_a, n_a))
    starts = range(0, n_a, chunk)
    for start in tqdm(starts, desc="influence covariance", disable=not progress, mininterval=2):
        stop = min(start + chunk, n_a)
        block = np.zeros((stop - start, n * n))
        block[:, rows] = F[:, start:stop].toarray().T
        spec = scipy.fft.rfft2(block.reshape(-1, n, n), s=(N2, N2), workers=workers)
        spec *= kernel_ft
        conv = scipy.fft.irfft2(spec, s=(N2, N2), workers=workers)[:, :n, :n]
        C[:, start:stop] = FT @ conv.reshape(stop - start, -1)[:, rows].T
    C /= n_p**2
    return 0.5 * (C + C.T)


def kl_basis(
    dm: DeformableMirror,
    grid: PupilGrid,
    r0: float,
    L0: float,
    n_modes: int,
    rcond: float = 1e-9,
    workers: int | None = None,
    progress: bool = True,
) -> ModalBasis:
    """Tip, tilt, focus and von Kármán KL modes on ``dm``, orthonormal on ``grid``'s pupil.

    Parameters
    ----------
    dm : DeformableMirror
        The mirror.
    grid : PupilGrid
        Pupil sampling on which the modes are orthonormal.
    r0, L0 : float
        Fried parameter and outer scale, m, at the wavelength of the phase.
    n_modes : int
        Number of modes including tip, tilt and focus (≤ valid actuators − 1).
    rcond : float
        DM-space directions with G eigenvalue below rcond · max are discarded (invisible in
        the pupil).
    workers : int, optional
        FFT threads.
    progress : bool
        Show progress bars.

    Returns
    -------
    ModalBasis
        Commands, variances (rad²) and kinds of the modes.
    """
    mask = grid.mask()
    n_p = int(mask.sum())
    F = dm.influence_matrix(grid.coordinates, mask)
    n_a = F.shape[1]
    if not 4 <= n_modes <= n_a - 1:
        raise ValueError(
            f"n_modes = {n_modes} must be between 4 and valid actuators − 1 = {n_a - 1}"
        )
    log.info("KL basis: %d valid actuators, %d pupil pixels, %d modes", n_a, n_p, n_modes)

    M, rank = _pupil_orthonormal_commands(F, n_p, rcond)
    if n_modes > rank - 1:
        raise ValueError(f"n_modes = {n_modes} exceeds the DM rank seen by the pupil ({rank}) − 1")
    Qo = _zernike_directions(grid, mask, F, M)

    log.info("turbulence covariance of the influence functions (Fourier space)")
    C = influence_covariance(F, mask, grid.pixel_size, r0, L0, workers=workers, progress=progress)
    Cb = M.T @ (C @ M)
    del C
    n_kl = n_modes - 3
    log.info("KL diagonalisation (%d × %d)", rank, rank)
    lam, V = _kl_diagonalisation(Cb, Qo, n_kl)

    ttf = Qo[:, 1:4]
    m2c = M @ np.concatenate([ttf, V], axis=1)
    # deterministic signs for KL modes: the largest command is positive
    big = np.argmax(np.abs(m2c[:, 3:]), axis=0)
    m2c[:, 3:] *= np.sign(m2c[big, np.arange(3, n_modes)])
    variance = np.concatenate([np.einsum("ik,ij,jk->k", ttf, Cb, ttf), lam])
    kind = ["tip", "tilt", "focus"] + ["KL"] * n_kl
    return ModalBasis(
        m2c=m2c,
        mirror=dm,
        aperture=grid.aperture,
        pixels_per_subaperture=grid.n_pixels // dm.n_subapertures,
        variance=variance,
        kind=kind,
    )


def _pupil_orthonormal_commands(
    F: sp.spmatrix, n_pixels: int, rcond: float
) -> tuple[np.ndarray, int]:
    """First diagonalisation: commands M (n_actuators, rank) whose pupil phases are
    orthonormal (Mᵀ G M = 𝟙, G = FᵀF / n_pixels the influence functions' Gram matrix), with
    the directions of G below ``rcond`` · max dropped; and that rank."""
    G = (F.T @ F).toarray() / n_pixels
    s, U = scipy.linalg.eigh(G, driver="evd")
    keep = s > rcond * s.max()
    M = U[:, keep] / np.sqrt(s[keep])  # Mᵀ G M = I
    return M, int(keep.sum())


def _zernike_directions(
    grid: PupilGrid, mask: np.ndarray, F: sp.spmatrix, M: np.ndarray
) -> np.ndarray:
    """Piston, tip, tilt and focus in the orthonormal command space of M: an orthonormal
    (rank, 4) basis of their projections, each signed to correlate positively with its
    Zernike polynomial."""
    x, y = grid.meshgrid()
    n_p = int(mask.sum())
    radius = grid.diameter / 2
    Z = np.stack([zernike(j, x[mask], y[mask], radius) for j in (1, 2, 3, 4)], axis=1)
    Q = M.T @ (F.T @ Z) / n_p  # projections of piston/tip/tilt/focus on the orthonormal basis
    Qo, R = np.linalg.qr(Q)
    Qo *= np.sign(np.diag(R))  # positive correlation with the Zernike polynomial
    return Qo


def _kl_diagonalisation(Cb: np.ndarray, Qo: np.ndarray, n_kl: int) -> tuple[np.ndarray, ...]:
    """Second diagonalisation: the ``n_kl`` largest eigenvalues (rad²) and eigenvectors of the
    turbulence covariance ``Cb`` in the orthonormal command space, restricted to the complement
    of piston/tip/tilt/focus (``Qo``)."""
    # (I − QQᵀ) Cb (I − QQᵀ) by rank-4 updates, O(n²) instead of two O(n³) products
    CQ = Cb @ Qo
    Cp = Cb - CQ @ Qo.T - Qo @ CQ.T + Qo @ (Qo.T @ CQ) @ Qo.T
    lam, V = scipy.linalg.eigh(Cp, driver="evd", overwrite_a=True)  # evd: much faster than a subset
    return lam[::-1][:n_kl], V[:, ::-1][:, :n_kl]


def evaluate_modes(
    m2c: np.ndarray, dm: DeformableMirror, grid: PupilGrid, modes: slice | np.ndarray = slice(None)
) -> np.ndarray:
    """Phase of selected modes on a pupil grid.

    Parameters
    ----------
    m2c : numpy.ndarray
        Modal-to-command matrix, shape (n_actuators, n_modes).
    dm : DeformableMirror
        The mirror the commands drive.
    grid : PupilGrid
        Where to evaluate (any sampling).
    modes : slice or index array
        Which modes.

    Returns
    -------
    numpy.ndarray
        Phase, rad, shape (n_selected, n, n), zero outside the pupil.
    """
    mask = grid.mask()
    F = dm.influence_matrix(grid.coordinates, mask)
    phase_pupil = F @ m2c[:, modes]
    out = np.zeros((phase_pupil.shape[1], grid.n_pixels, grid.n_pixels))
    out[:, mask] = phase_pupil.T
    return out


def fitting_residuals(screens: np.ndarray, influence: sp.spmatrix, m2c: np.ndarray) -> np.ndarray:
    """What the modes cannot fit of phase screens: φ − φ̄ − B c, c the least-squares fit of the
    mode maps B = F M2C over the pupil with piston free.

    With B̃ the piston-removed maps, c = (B̃ᵀB̃)⁻¹ B̃ᵀ φ and B̃ᵀB̃ = M2Cᵀ (FᵀF) M2C − n b̄ b̄ᵀ (b̄
    the maps' pupil means, n the pupil's pixels): no dense pixels × modes matrix is formed.

    Parameters
    ----------
    screens : numpy.ndarray
        Phases on the pupil's pixels, rad, (n_screens, n_pixels).
    influence : scipy.sparse matrix
        F, the mirror's influence functions on those pixels, (n_pixels, n_actuators).
    m2c : numpy.ndarray
        Commands of the modes, (n_actuators, n_modes).

    Returns
    -------
    numpy.ndarray
        The residuals, rad, (n_screens, n_pixels), pupil mean zero.
    """
    F = influence.tocsr()
    n_px = F.shape[0]
    mean_map = m2c.T @ np.asarray(F.sum(axis=0)).ravel() / n_px
    gram = m2c.T @ ((F.T @ F) @ m2c) - n_px * np.outer(mean_map, mean_map)  # FᵀF stays sparse
    phi = np.atleast_2d(np.asarray(screens, dtype=float))
    phi = phi - phi.mean(axis=1, keepdims=True)
    c = np.linalg.solve(gram, m2c.T @ (F.T @ phi.T))
    return phi - (F @ (m2c @ c)).T


@dataclass(frozen=True)
class ModalBasis:
    """A modal basis as the sensors use it: the commands of each mode on its mirror, and the
    pupil it is orthonormal on.

    The physics reads a basis through this object (:meth:`maps`, :attr:`mirror`,
    :meth:`pupil_grid`); the ``modes`` dataset is its stored form
    (:func:`lgswfs.stages.modes.basis_dataset`, read back by
    :func:`lgswfs.stages.common.modal_basis`).

    Attributes
    ----------
    m2c : numpy.ndarray
        Modal-to-command matrix, shape (n_actuators, n_modes): commands (rad of peak influence)
        producing each mode at 1 rad RMS on the pupil.
    mirror : DeformableMirror
        The mirror the commands drive.
    aperture : Aperture
        The telescope's aperture (:mod:`lgswfs.optics.aperture`).
    pixels_per_subaperture : int
        Sampling of the pupil the basis is orthonormal on.
    variance : numpy.ndarray
        Turbulence variance of each mode's coefficient, rad², shape (n_modes,).
    kind : list of str
        "tip", "tilt", "focus" then "KL" for every other mode.
    """

    m2c: np.ndarray
    mirror: DeformableMirror
    aperture: Aperture
    pixels_per_subaperture: int
    variance: np.ndarray
    kind: list[str]

    @property
    def n_modes(self) -> int:
        """Number of modes."""
        return int(self.m2c.shape[1])

    @property
    def diameter(self) -> float:
        """Pupil diameter, m."""
        return float(self.mirror.diameter)

    @property
    def n_subapertures(self) -> int:
        """Actuator pitches across the pupil."""
        return int(self.mirror.n_subapertures)

    def pupil_grid(self, pixels_per_subaperture: int | None = None) -> PupilGrid:
        """A pupil grid of the basis's telescope (by default the one it is orthonormal on)."""
        p = int(pixels_per_subaperture or self.pixels_per_subaperture)
        return PupilGrid(self.diameter, self.n_subapertures * p, self.aperture)

    def maps(
        self, modes: slice | np.ndarray = slice(None), pixels_per_subaperture: int | None = None
    ) -> np.ndarray:
        """Phase maps of selected modes, rad, (n_selected, n, n) indexed [mode, y, x]."""
        return evaluate_modes(self.m2c, self.mirror, self.pupil_grid(pixels_per_subaperture), modes)


def from_config(
    cfg: Mapping[str, Any], workers: int | None = None, progress: bool = True
) -> ModalBasis:
    """The basis of a telescope's config slice (:func:`lgswfs.pipeline.config.telescope_slice`: diameter_m,
    central_obstruction, pupil, n_subapertures, mechanical_coupling, valid_actuator_margin,
    n_modes, pixels_per_subaperture, atmosphere {r0_m, r0_wavelength_m, L0_m},
    wavelength_sensing_m): :func:`kl_basis` on its mirror and aperture
    (:func:`lgswfs.optics.aperture.from_config`), r0 scaled to the sensing wavelength."""
    aperture = aperture_from_config(cfg)
    dm = DeformableMirror(
        cfg["diameter_m"],
        cfg["n_subapertures"],
        cfg["mechanical_coupling"],
        cfg["valid_actuator_margin"],
        aperture=aperture,
    )
    grid = PupilGrid(
        cfg["diameter_m"], cfg["n_subapertures"] * cfg["pixels_per_subaperture"], aperture
    )
    atm = cfg["atmosphere"]
    r0 = r0_at_wavelength(atm["r0_m"], atm["r0_wavelength_m"], cfg["wavelength_sensing_m"])
    return kl_basis(dm, grid, r0, atm["L0_m"], cfg["n_modes"], workers=workers, progress=progress)
