"""Modal optical gains of a sensor about a residual phase, measured by push-pull.

A sensor calibrated on a flat wavefront (its interaction matrix D, reconstructor R) responds to
mode i about a residual e with the slope of R·y(e + a z_i) along a: its optical gain

    g_i(e) = [R y(e + a z_i) − R y(e − a z_i)]_i / (2a),

1 at e = 0 by construction of R (up to the calibration's own push-pull amplitude), below 1 for a
pyramid or a weighted-CoG SH when the loop leaves a residual of SR 0.1–0.5 (Korkiakoski et al.
2008; Deo et al. 2019; Chambouleyron et al. 2020). Averaged over the residuals the loop runs at,
it is what sets the loop's effective gain and noise per mode
(:func:`lgswfs.loop.controller.modal_noise_factor`). The central difference has an error
O(a²) in the curvature of the response; the sensor is read without noise.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from tqdm.auto import tqdm


def push_pull_gains(
    response: Callable[[np.ndarray], np.ndarray],
    snapshots: np.ndarray,
    mode_maps: np.ndarray,
    modes: np.ndarray,
    amplitude: float,
    progress: bool = False,
) -> np.ndarray:
    """g_i about each residual of ``snapshots``, for the selected modes.

    Parameters
    ----------
    response : callable
        Phase on the sensor's grid (rad, (n, n)) → reconstructed coefficients of the controlled
        modes (rad RMS, (n_controlled,)), noiseless: R · y(phase).
    snapshots : numpy.ndarray
        Residual phases about which to measure, rad, (n_snapshots, n, n) (zeros: the flat
        wavefront, where g_i = 1 by calibration).
    mode_maps : numpy.ndarray
        Phase of each selected mode at 1 rad RMS on the same grid, rad, (n_selected, n, n).
    modes : numpy.ndarray
        Index of each selected mode in the reconstructor's output, (n_selected,).
    amplitude : float
        Push-pull amplitude a, rad RMS.
    progress : bool
        Progress bar over the snapshots.

    Returns
    -------
    numpy.ndarray
        g_i, (n_snapshots, n_selected).
    """
    snapshots = np.asarray(snapshots, dtype=float)
    maps = np.asarray(mode_maps, dtype=float)
    modes = np.asarray(modes, dtype=int)
    if maps.shape[0] != modes.size:
        raise ValueError(f"{maps.shape[0]} mode maps for {modes.size} mode indices")
    if amplitude <= 0:
        raise ValueError("the push-pull amplitude must be positive")
    out = np.empty((snapshots.shape[0], modes.size))
    for s, e in enumerate(tqdm(snapshots, disable=not progress, desc="optical gains")):
        for j, (i, z) in enumerate(zip(modes, maps, strict=True)):
            out[s, j] = _central_difference(response, e, z, amplitude)[i]
    return out


def _central_difference(
    response: Callable[[np.ndarray], np.ndarray], e: np.ndarray, z: np.ndarray, a: float
) -> np.ndarray:
    """[r(e + a z) − r(e − a z)] / 2a: the response's derivative along z about e."""
    return (response(e + a * z) - response(e - a * z)) / (2 * a)


def push_pull_matrix(
    response: Callable[[np.ndarray], np.ndarray],
    snapshots: np.ndarray,
    mode_maps: np.ndarray,
    amplitude: float,
    progress: bool = False,
) -> np.ndarray:
    """The sensor's full modal response about the residuals, G_ij = ∂(R y)_i / ∂a_j by
    push-pull of each mapped mode j, averaged over the snapshots: the optical gains on its
    diagonal (where the mapped modes are the reconstructed ones, in order) and the cross-talk
    off it.

    Parameters
    ----------
    response, snapshots, mode_maps, amplitude, progress
        As :func:`push_pull_gains`.

    Returns
    -------
    numpy.ndarray
        G, (n_controlled, n_mapped).
    """
    snapshots = np.asarray(snapshots, dtype=float)
    maps = np.asarray(mode_maps, dtype=float)
    if amplitude <= 0:
        raise ValueError("the push-pull amplitude must be positive")
    cols = [
        np.mean([_central_difference(response, e, z, amplitude) for e in snapshots], axis=0)
        for z in tqdm(maps, disable=not progress, desc="response matrix")
    ]
    return np.stack(cols, axis=1)


def interpolated_gains(
    response: Callable[[np.ndarray], np.ndarray],
    snapshots: np.ndarray,
    mode_maps: np.ndarray,
    modes: np.ndarray,
    n_controlled: int,
    amplitude: float,
) -> np.ndarray:
    """Push-pull gains of selected modes about the snapshots (:func:`push_pull_gains`),
    averaged over them and interpolated linearly in mode index onto all controlled modes:
    what a sensor too slow to push every mode gives a noise model.

    Returns
    -------
    numpy.ndarray
        g_i, (n_controlled,); outside the selected range the end values.
    """
    g = push_pull_gains(response, snapshots, mode_maps, modes, amplitude).mean(axis=0)
    return np.interp(np.arange(n_controlled), np.asarray(modes, dtype=float), g)


@dataclass(frozen=True)
class SelectedModeGains:
    """Optical gains computed for selected modes only and interpolated linearly in mode index
    onto all controlled modes (outside the selected range: the end values), for a gain model
    too slow to run on every mode (the convolutional pyramid's at 40 m).

    Parameters
    ----------
    gains : callable
        Any arguments → g of the selected modes, (n_selected,).
    modes : numpy.ndarray
        The selected controlled modes' indices, ascending (:func:`geometric_modes`).
    n_controlled : int
        Controlled modes.
    """

    gains: Callable[..., np.ndarray]
    modes: np.ndarray
    n_controlled: int

    def __call__(self, *args: Any) -> np.ndarray:
        g = self.gains(*args)
        return np.interp(np.arange(self.n_controlled), np.asarray(self.modes, dtype=float), g)


def geometric_modes(n_controlled: int, n_selected: int) -> np.ndarray:
    """Indices of controlled modes geometrically spaced from the first to the last (the low
    orders, where the gains change fastest, sampled densely), unique, ascending."""
    return np.unique(np.round(np.geomspace(1, n_controlled, n_selected)).astype(int) - 1)
