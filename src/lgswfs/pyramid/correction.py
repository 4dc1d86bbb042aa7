"""A measured correction of the local pyramid model with the LGS, transferable between diameters.

The local geometric model (:mod:`lgswfs.pyramid.local`) over-estimates the pyramid's
sensitivity with the LGS, more for finer modes (``fig_pwfs_source_size``). Its premise — light
from different pupil pixels does not interfere — misses that the pyramid compares the phase at
pupil points up to the source's coherence length λ/θ apart, not its local gradient: a phase of
spatial frequency k is seen through 2 sin(k·Δ/2) rather than k·Δ, Δ ≲ λ/θ. Both the coherence
length in pupil pixels (the source size in λ/d_pix) and the mode's spatial frequency in cycles
per pupil pixel are the same on 8, 16 and 40 m telescopes with 0.5 m pupil pixels and a 1″
beam, so the ratio exact / local measured per mode where the exact model runs, as a function of
that frequency, carries over to the larger telescopes (DESIGN §3.4).

The correction multiplies the local model's interaction-matrix columns, D_i → c(f_i) D_i, which
scales s_RON and s_γ of mode i by exactly c(f_i) (D⁺ of D diag(c) is diag(1/c) D⁺) and every
noise sum computed from D consistently.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def spatial_frequency(
    mode_maps: np.ndarray, mask: np.ndarray, sample_m: float, pupil_pixel_m: float
) -> np.ndarray:
    """RMS spatial frequency of phase maps, cycles per pupil pixel.

    f = RMS|∇φ| / (2π RMS φ) over the pupil (for a cosine of k cycles per metre, f = k × the
    pupil pixel), with the gradients by central differences between pupil samples.

    Parameters
    ----------
    mode_maps : numpy.ndarray
        Phases, rad, (n_modes, n, n) indexed [mode, y, x].
    mask : numpy.ndarray
        Boolean pupil (n, n).
    sample_m : float
        Spacing of the samples, m.
    pupil_pixel_m : float
        Pupil pixel (detector pixel projected on the pupil), m.

    Returns
    -------
    numpy.ndarray
        (n_modes,), cycles per pupil pixel.
    """
    m = np.asarray(mask, dtype=bool)
    phases = np.asarray(mode_maps, dtype=float)
    inner_x = m[:, 2:] & m[:, :-2]
    inner_y = m[2:, :] & m[:-2, :]
    out = np.empty(phases.shape[0])
    for i, ph in enumerate(phases):
        gx = (ph[:, 2:] - ph[:, :-2])[inner_x] / (2 * sample_m)
        gy = (ph[2:, :] - ph[:-2, :])[inner_y] / (2 * sample_m)
        grad2 = np.mean(gx**2) + np.mean(gy**2)
        var = np.var(ph[m])
        out[i] = np.sqrt(grad2 / var) / (2 * np.pi) * pupil_pixel_m
    return out


@dataclass(frozen=True)
class LocalModelCorrection:
    """c(f): exact / local sensitivity against the mode's spatial frequency.

    Built by :func:`fit_correction`; a piecewise-linear interpolation through the medians of
    ``n_bins`` bins of equal mode count, constant beyond the measured range.

    Attributes
    ----------
    frequency : numpy.ndarray
        Bin centres (median frequency), cycles per pupil pixel, increasing.
    factor : numpy.ndarray
        Median ratio in each bin.
    """

    frequency: np.ndarray
    factor: np.ndarray

    def __call__(self, f: np.ndarray) -> np.ndarray:
        """c at frequencies ``f`` (cycles per pupil pixel)."""
        return np.interp(np.asarray(f, dtype=float), self.frequency, self.factor)


def fit_correction(
    frequency: np.ndarray, ratio: np.ndarray, n_bins: int = 12
) -> LocalModelCorrection:
    """Fit c(f) to per-mode ratios exact / local.

    Parameters
    ----------
    frequency : numpy.ndarray
        Spatial frequency of each mode, cycles per pupil pixel, (n,).
    ratio : numpy.ndarray
        s_exact / s_local of each mode, (n,).
    n_bins : int
        Bins of (about) equal numbers of modes.

    Returns
    -------
    LocalModelCorrection
    """
    f = np.asarray(frequency, dtype=float)
    r = np.asarray(ratio, dtype=float)
    order = np.argsort(f)
    groups = np.array_split(order, min(n_bins, f.size))
    fc = np.array([np.median(f[g]) for g in groups])
    rc = np.array([np.median(r[g]) for g in groups])
    return LocalModelCorrection(fc, rc)
