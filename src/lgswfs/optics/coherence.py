"""The long-exposure coherence of a residual phase: what a partly corrected wavefront makes of a
sensor's point source (issue 21).

A residual phase φ that changes from frame to frame spreads a point source into an incoherent
set of tilts. Averaged over the frames, the field's mutual coherence between two pupil points a
separation ρ apart is

    J(ρ) = ⟨e^{i[φ(x + ρ) − φ(x)]}⟩,        = exp(−D_φ(ρ)/2) for a Gaussian φ,

D_φ the residual's structure function, and the sensor sees its source convolved with the
residual's angular spread Ψ = F[J] (the long-exposure PSF without the telescope's diffraction;
the spread of a source seen through the infinite pupil of a convolutional model). For
uncorrelated points J tends to the coherent floor e^{−σ²} (σ² the residual's pupil variance),
so Ψ = e^{−σ²} δ + halo: the Strehl ratio's share of the light stays where it was, the rest is
spread over the halo, out to the spatial frequencies the residual contains. This is how
Chambouleyron et al. (2020, A&A 644, A6) carry the closed-loop residual into the pyramid's
convolutional model (:func:`lgswfs.pyramid.convolutional.residual_source`).

Estimator
---------
J is measured on residual screens on the sensor's pupil grid, padded to the sensor's FFT size
n_fft: the mean autocorrelation of ψ = P e^{iφ} over that of the pupil P,

    J(ρ) = Σ_s Σ_x ψ_s(x + ρ) ψ_s*(x) / (S · Σ_x P(x + ρ) P(x)),

both by FFT, at the separations where the pupil overlaps itself by at least ``min_overlap`` of
its area. Beyond, fewer pupil pairs remain than the estimate needs and J is set to the floor.
Conventions: separations in pupil samples, FFT order (index 0 is ρ = 0), indexed [ρ_y, ρ_x];
the focal plane is the forward transform of the pupil (as in :mod:`lgswfs.pyramid.diffractive`),
so Ψ(u) = Σ_ρ J(ρ) e^{−2iπ u·ρ/n_fft} / n_fft² puts a tilt e^{2iπ u₀·x/n_fft} at u₀.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft


@dataclass(frozen=True)
class ResidualCoherence:
    """The mean mutual coherence of a set of residual phases.

    Attributes
    ----------
    coherence : numpy.ndarray
        J(ρ), complex128 (n_fft, n_fft), FFT order, indexed [ρ_y, ρ_x] (pupil samples);
        J(0) = 1, J(−ρ) = J(ρ)*; the floor where the pupil overlaps itself too little.
    floor : float
        e^{−σ²}, σ² the residuals' mean pupil variance (rad², piston removed): the coherent
        share of the light.
    variance : float
        σ², rad².
    """

    coherence: np.ndarray
    floor: float
    variance: float

    def halo(self) -> np.ndarray:
        """The incoherent part of the angular spread, Ψ − floor·δ = F[J − floor] / n_fft², on
        the focal grid of offsets (FFT order, index 0 the zero offset), float64 (n_fft, n_fft),
        summing to 1 − floor (it may dip below zero by the truncation of J)."""
        n = self.coherence.shape[0]
        return scipy.fft.fft2(self.coherence - self.floor).real / n**2

    def spread(self) -> np.ndarray:
        """Ψ = floor·δ + :meth:`halo`, float64 (n_fft, n_fft), FFT order, sums to 1."""
        psi = self.halo()
        psi[0, 0] += self.floor
        return psi


def residual_coherence(
    residuals: np.ndarray, pupil: np.ndarray, n_fft: int, min_overlap: float = 0.25
) -> ResidualCoherence:
    """J(ρ) of residual screens (module docstring).

    Parameters
    ----------
    residuals : numpy.ndarray
        Residual phases on the sensor's pupil grid, rad, (n_screens, n_pup, n_pup); values
        outside ``pupil`` are ignored.
    pupil : numpy.ndarray
        Boolean pupil, (n_pup, n_pup).
    n_fft : int
        Size of the padded grid (≥ 2 n_pup, so that the autocorrelations do not wrap).
    min_overlap : float
        Fraction of the pupil's area that the pupil and its copy shifted by ρ must share for
        J(ρ) to be measured there.

    Returns
    -------
    ResidualCoherence
    """
    res = np.asarray(residuals, dtype=float)
    if res.ndim == 2:
        res = res[None]
    p = np.asarray(pupil, dtype=bool)
    npup = p.shape[0]
    if res.shape[1:] != p.shape:
        raise ValueError(f"residuals of shape {res.shape[1:]} on a pupil of shape {p.shape}")
    if n_fft < 2 * npup:
        raise ValueError(f"n_fft = {n_fft} < 2 n_pup = {2 * npup}: the autocorrelation wraps")
    pix = res[:, p]
    pix = pix - pix.mean(axis=1, keepdims=True)
    variance = float(np.mean(np.var(pix, axis=1)))
    field = np.zeros((res.shape[0], n_fft, n_fft), dtype=complex)
    field[:, :npup, :npup][:, p] = np.exp(1j * pix)
    # Σ_x ψ(x + ρ) ψ*(x) = ifft(|fft ψ|²) for the forward transform of the module docstring
    corr = scipy.fft.ifft2(np.abs(scipy.fft.fft2(field)) ** 2).mean(axis=0)
    window = np.zeros((n_fft, n_fft))
    window[:npup, :npup] = p
    overlap = scipy.fft.ifft2(np.abs(scipy.fft.fft2(window)) ** 2).real
    measured = overlap >= min_overlap * p.sum()
    j = np.zeros((n_fft, n_fft), dtype=complex)
    j[measured] = corr[measured] / overlap[measured]
    # the floor: J on the rim of the measured separations (overlap within 2× the threshold)
    rim = measured & (overlap < 2 * min_overlap * p.sum())
    floor = float(np.mean(j[rim].real))
    j[~measured] = floor
    return ResidualCoherence(coherence=j, floor=floor, variance=variance)
