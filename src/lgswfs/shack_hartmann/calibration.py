"""Shack-Hartmann calibration: optical gains, interaction matrices (push-pull and shift shortcut).

Slopes are in arcsec (x-slopes of all valid subapertures, then y-slopes); modes are 1 rad RMS.
"""

from __future__ import annotations

import logging

import numpy as np
import scipy.sparse as sp
from tqdm.auto import tqdm

from ..units import RAD_TO_ARCSEC
from .centroiding import Centroider
from .diffractive import ShackHartmann, SpotModel

log = logging.getLogger(__name__)


def tilt_phases(model: SpotModel, alpha_x_arcsec: float, alpha_y_arcsec: float) -> np.ndarray:
    """Phase of a tilt that moves every spot by (α_x, α_y) arcsec, per valid subaperture.

    φ(x, y) = 2π (α_x x + α_y y) / λ with x, y relative to the subaperture centre (the piston of
    each subaperture does not change its image). Shape (n_valid, p, p), rad.
    """
    sh = model.sensor
    p = sh.pupil_samples
    u = (np.arange(p) - (p - 1) / 2) * sh.pitch / p
    ux, uy = np.meshgrid(u, u, indexing="xy")
    phase = 2 * np.pi / sh.wavelength * (alpha_x_arcsec * ux + alpha_y_arcsec * uy) / RAD_TO_ARCSEC
    return np.broadcast_to(phase.astype(np.float32), (model.n_valid, p, p))


def optical_gains(model: SpotModel, cent: Centroider, amplitude_arcsec: float = 0.05) -> np.ndarray:
    """Per-subaperture, per-axis gains giving a unitary response to a known tilt.

    Push-pull of a tilt of ±``amplitude_arcsec`` along x, then along y, through the diffractive
    model; g = α / (measured response of ``cent`` with its current gains) × current gains.

    Returns
    -------
    numpy.ndarray
        Gains, shape (n_valid, 2), to pass to :meth:`Centroider.with_gains`.
    """
    a = amplitude_arcsec
    n = model.n_valid
    resp = np.empty((n, 2))
    for axis in (0, 1):
        ax, ay = (a, 0.0) if axis == 0 else (0.0, a)
        plus = cent.slopes(model.images(tilt_phases(model, ax, ay)))
        minus = cent.slopes(model.images(tilt_phases(model, -ax, -ay)))
        resp[:, axis] = (plus - minus)[axis * n : (axis + 1) * n] / (2 * a)
    if np.any(np.abs(resp) < 1e-6):
        raise ValueError("a subaperture does not respond to tilt: cannot calibrate its gain")
    return cent.gains / resp


def push_pull(
    model: SpotModel,
    cent: Centroider,
    phases: np.ndarray,
    amplitude: float,
    progress: bool = True,
    desc: str = "push-pull",
) -> np.ndarray:
    """Interaction matrix by push-pull through the diffractive model.

    Parameters
    ----------
    model : SpotModel
        Image model.
    cent : Centroider
        Centroiding (with its optical gains).
    phases : numpy.ndarray
        Per-subaperture phase of each input at unit amplitude, rad, shape
        (n_inputs, n_valid, p, p) (or any sequence of (n_valid, p, p) arrays).
    amplitude : float
        Push amplitude (in the inputs' unit).

    Returns
    -------
    numpy.ndarray
        D, arcsec per unit input, shape (2 n_valid, n_inputs).
    """
    cols = []
    for ph in tqdm(phases, desc=desc, disable=not progress, mininterval=2):
        ph = np.asarray(ph, dtype=np.float32)
        plus = cent.slopes(model.images(amplitude * ph))
        minus = cent.slopes(model.images(-amplitude * ph))
        cols.append((plus - minus) / (2 * amplitude))
    return np.stack(cols, axis=1)


def shift_shortcut(
    response_map: np.ndarray,
    centre_index: tuple[int, int],
    actuator_i: np.ndarray,
    actuator_j: np.ndarray,
    valid: np.ndarray,
    n_subapertures: int,
) -> sp.csc_matrix:
    """Zonal interaction matrix from one actuator's response, shifted (the paper's shortcut, §2.3).

    Parameters
    ----------
    response_map : numpy.ndarray
        Slopes (x, y) of every subaperture to one actuator at lattice index ``centre_index``,
        arcsec per unit command, shape (2, N, N) indexed [axis, row (y), column (x)]; zeros where
        there is no valid subaperture.
    centre_index : tuple of int
        (i, j) lattice index (along x, along y) of the poked actuator.
    actuator_i, actuator_j : numpy.ndarray
        Lattice indices of all valid actuators.
    valid : numpy.ndarray of bool
        Valid subapertures, shape (N²,) row-major.
    n_subapertures : int
        N.

    Returns
    -------
    scipy.sparse.csc_matrix
        D_zonal, shape (2 n_valid, n_actuators), arcsec per unit command: actuator a responds as
        the poked one, translated by its lattice offset; the response is cut to valid subapertures.
    """
    N = n_subapertures
    ci, cj = centre_index
    rows_y, cols_x = np.nonzero(np.any(response_map != 0, axis=0))
    vals_x = response_map[0, rows_y, cols_x]
    vals_y = response_map[1, rows_y, cols_x]
    valid_index = np.full(N * N, -1)
    valid_index[valid] = np.arange(int(valid.sum()))
    n_valid = int(valid.sum())
    r_all, c_all, v_all = [], [], []
    for a, (ia, ja) in enumerate(zip(actuator_i, actuator_j, strict=True)):
        ry, cx = rows_y + (ja - cj), cols_x + (ia - ci)
        ok = (ry >= 0) & (ry < N) & (cx >= 0) & (cx < N)
        k = valid_index[ry[ok] * N + cx[ok]]
        keep = k >= 0
        k = k[keep]
        r_all += [k, k + n_valid]
        c_all += [np.full(k.size, a), np.full(k.size, a)]
        v_all += [vals_x[ok][keep], vals_y[ok][keep]]
    return sp.csc_matrix(
        (np.concatenate(v_all), (np.concatenate(r_all), np.concatenate(c_all))),
        shape=(2 * n_valid, len(actuator_i)),
    )


def gradient_operator(sensor: ShackHartmann) -> sp.csr_matrix:
    """Average phase gradient over each valid subaperture, as spot displacements (G-tilt).

    A (W)CoG with unit optical gains measures, to first order, the mean gradient of the phase
    over the illuminated part of its subaperture: s = λ/(2π) ⟨∇φ⟩ (converted to arcsec). Finite
    differences between neighbouring illuminated pupil samples, averaged per subaperture.

    Returns
    -------
    scipy.sparse.csr_matrix
        Shape (2 n_valid, n²) acting on a phase (rad) on the sensor's pupil grid (C order):
        x-slopes then y-slopes, arcsec.
    """
    grid = sensor.pupil_grid
    n, p, N = grid.n_pixels, sensor.pupil_samples, sensor.n_subapertures
    mask = sensor.pupil_mask()
    idx = np.arange(n * n).reshape(n, n)
    sub = (np.arange(n) // p)[:, None] * N + (np.arange(n) // p)[None, :]  # subaperture of a pixel
    valid_index = np.full(N * N, -1)
    valid_index[sensor.valid()] = np.arange(int(sensor.valid().sum()))
    n_valid = int(sensor.valid().sum())
    scale = sensor.wavelength / (2 * np.pi * grid.pixel_size) * RAD_TO_ARCSEC
    rows, cols, vals = [], [], []
    for axis in (0, 1):  # x: neighbours along columns; y: along rows
        if axis == 0:
            a, b = idx[:, :-1], idx[:, 1:]
            same = sub[:, :-1] == sub[:, 1:]
            ok = mask[:, :-1] & mask[:, 1:] & same
            k = sub[:, :-1]
        else:
            a, b = idx[:-1, :], idx[1:, :]
            same = sub[:-1, :] == sub[1:, :]
            ok = mask[:-1, :] & mask[1:, :] & same
            k = sub[:-1, :]
        kv = valid_index[k[ok]]
        keep = kv >= 0
        kv, aa, bb = kv[keep], a[ok][keep], b[ok][keep]
        count = np.bincount(kv, minlength=n_valid).astype(float)
        w = scale / count[kv]
        r = kv + axis * n_valid
        rows += [r, r]
        cols += [bb, aa]
        vals += [w, -w]
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(2 * n_valid, n * n),
    )
