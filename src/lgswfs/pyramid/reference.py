r"""Reference (diffractive) model of the pyramid WFS with the 3D sodium LGS (DESIGN §3.4).

The LGS is an incoherent 3D source (§3.2): sodium slices at ranges h (weights w_h), each spread
by the transverse beam profile (a Gaussian of angular FWHM ``beam_fwhm_arcsec``). The reference
frame is the incoherent sum, over slices and over beam samples β (a square grid of angular
offsets with Gaussian weights), of the diffractive frames of a point source through the
unmodulated pyramid of :class:`lgswfs.pyramid.diffractive.PyramidModel`.

Phase of one source point. A point at lateral position p = r_L + b at range h (r_L: the launcher,
b = h β: the beam offset at that range) sends a spherical wave whose path to pupil point r is
L(r) = √(h² + \|r − p\|²) ≈ h + \|r − p\|²/(2h). The sensor is focused (and pointed) on the
reference point of the beam, (r_L, h_ref), whose wave is flat after the optics:
L_ref(r) ≈ h_ref + \|r − r_L\|²/(2h_ref). With the sign that identifies the image position with
the sky direction (the convention of :mod:`lgswfs.shack_hartmann.diffractive` and :mod:`lgswfs.pyramid.diffractive`: a
phase 2π α·r/λ moves the image by +α), the pupil phase of the point is

    φ(r) = −(2π/λ) [L(r) − L_ref(r)]
         = −(π/λ) g(h) \|r − r_L\|² + (2π/λ) β·(r − r_L) + const,     g(h) = 1/h − 1/h_ref,

a defocus centred on the launcher plus the beam's tilt β (the same for every slice). (With the
physical e^{ikL} the phase is +k(L − L_ref); the imaging optics invert the sky, and the minus
sign is that of the package's convention, image position = sky direction. The next order of the
expansion, −\|r − p\|⁴/(8h³), is < 10⁻⁹ m at 40 m and is dropped.) Its local
tilt, (λ/2π)∇φ = (r_L − r) g(h) + β, is exactly θ(r, h) + b/h of :mod:`lgswfs.lgs` (checked by
``tests/test_pyramid_lgs.py``). Pointing at the on-axis point (0, h_ref) instead would add the
constant tilt r_L/h_ref, which the sensor's pointing removes.

Cost: one frame is n_h × n_β propagations of n_fft² samples (the beam tilt is separable, so the
y half of the transforms is shared by the beam samples of one row). The beam grid has a spacing
of ``beam_step_lambda_over_d`` (≤ 0.5 λ/D by default: the frame of a point source is band-limited
to D/λ in its position, so the Gaussian-weighted sum converges fast once the step is below λ/D)
and spans ±``beam_extent_sigma`` σ, samples outside that circle dropped. Refused configurations:
a source whose farthest sample does not fit in the periodic focal field (n_pup λ/D wide), and a
defocus or tilt that aliases on the pupil grid (> π between neighbouring pupil samples).

Accuracy of the reference (2 m, 8 × 8 pixels, :func:`scaled_lgs`): beam step 0.5 → 0.3 λ/D
changes the frame by 5·10⁻⁴ of its largest pixel (s = 2 and 6 λ/D); truncating the beam at 3σ
instead of 4σ by 0.3–0.6 % (hence 4σ); 4 → 6 pupil samples per pixel (s = 4 λ/D) changes I0 by
1.3 %, the IM columns by 1 %, s_RON and s_γ by < 0.6 %.

Convergence study (:func:`lgswfs.stages.pwfs_lgs_convergence.convergence_study`, tip, tilt, focus and 5 KL modes; local minus
reference over reference): see ``tools/pwfs_lgs_convergence.py``. The local model over-estimates
the sensitivities of the higher modes, by 30–75 % at s = 2 λ/D and ≈ 7–12 % at 10 λ/D with the
touching pupil images of ``padding`` = 2 (tip/tilt: 6–10 % → 1 %); with a gap between the images
(``padding`` = 4) the excess is smaller (s_RON: 0–46 % at 2 λ/D, −2…+7 % at 8 λ/D, tip/tilt
−1.5…−3 %), i.e. part of the difference is the light the pyramid diffracts from one pupil image
into its neighbours. The IM columns still differ by 8–12 % at 8 λ/D (both paddings). I0
differs by 31 % (RMS) at 2 λ/D and 7 % at 10 λ/D: the reference keeps the knife-edge pattern of
the unmodulated pyramid (the flat-wavefront x and y signals reach ±0.2 at the pupil edge at
4 λ/D), which the local model, for a source symmetric about each pixel's direction, sets to 0.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from ..lgs.guide_star import LaserGuideStar
from ..units import FWHM_TO_SIGMA, RAD_TO_ARCSEC
from .diffractive import Pyramid, PyramidModel, pupil_images

log = logging.getLogger(__name__)


def slice_phase(
    model: PyramidModel, lgs: LaserGuideStar, altitude: float, beam_angle: tuple = (0.0, 0.0)
) -> np.ndarray:
    """Pupil phase of one point of the LGS: range ``altitude``, beam offset ``beam_angle``.

    Parameters
    ----------
    model : PyramidModel
        The sensor (its pupil grid).
    lgs : LaserGuideStar
        Launch position r_L and focus range h_ref.
    altitude : float
        Range h of the point, m.
    beam_angle : tuple of float
        Beam offset β = b/h, (x, y), rad.

    Returns
    -------
    numpy.ndarray
        φ(r) = −(π/λ)(1/h − 1/h_ref)|r − r_L|² + (2π/λ) β·(r − r_L), rad, float64
        (n_pup, n_pup) indexed [y, x].
    """
    pyr = model.sensor
    x, y = pyr.pupil_grid.meshgrid()
    dx, dy = x - lgs.launch_position[0], y - lgs.launch_position[1]
    g = 1.0 / altitude - 1.0 / lgs.h_ref
    k = 2 * np.pi / pyr.wavelength
    return -0.5 * k * g * (dx**2 + dy**2) + k * (beam_angle[0] * dx + beam_angle[1] * dy)


@dataclass(frozen=True)
class BeamGrid:
    """Deterministic samples of the Gaussian beam profile.

    Attributes
    ----------
    values : numpy.ndarray
        Grid of offsets along each axis, λ/D, shape (n,).
    weights : numpy.ndarray
        Weights of the (y, x) samples, shape (n, n), summing to 1 (0 outside the circle).
    """

    values: np.ndarray
    weights: np.ndarray

    def points(self) -> tuple[np.ndarray, np.ndarray]:
        """The samples of non-zero weight: positions (x, y), λ/D, (K, 2), and weights (K,)."""
        jy, jx = np.nonzero(self.weights)
        return np.stack([self.values[jx], self.values[jy]], axis=1), self.weights[jy, jx]


def beam_grid(
    sigma_lambda_over_d: float, step_lambda_over_d: float = 0.5, extent_sigma: float = 4.0
) -> BeamGrid:
    """Square grid of beam offsets with Gaussian weights, truncated to a circle.

    Parameters
    ----------
    sigma_lambda_over_d : float
        σ of the beam, λ/D (≤ 0.05 step: a single sample).
    step_lambda_over_d : float
        Grid step, λ/D.
    extent_sigma : float
        Radius of the circle kept, in σ.

    Returns
    -------
    BeamGrid
    """
    if sigma_lambda_over_d <= 0.05 * step_lambda_over_d:
        return BeamGrid(np.zeros(1), np.ones((1, 1)))
    m = int(np.ceil(extent_sigma * sigma_lambda_over_d / step_lambda_over_d - 1e-9))
    v = step_lambda_over_d * np.arange(-m, m + 1)
    r2 = v[None, :] ** 2 + v[:, None] ** 2
    w = np.exp(-0.5 * r2 / sigma_lambda_over_d**2)
    w[r2 > (extent_sigma * sigma_lambda_over_d) ** 2 * (1 + 1e-9)] = 0.0
    return BeamGrid(v, w / w.sum())


def source_extent(pyr: Pyramid, lgs: LaserGuideStar, beam: BeamGrid) -> tuple[float, float]:
    r"""Largest \|θ_x\| + \|β_x\| and \|θ_y\| + \|β_y\| over the pupil points of sensor ``pyr``, slices
    and beam samples, λ/D."""
    x, y = pyr.pupil_grid.meshgrid()
    m = pyr.pupil_mask()
    lod = pyr.wavelength / pyr.diameter
    g = 1.0 / lgs.altitudes - 1.0 / lgs.h_ref
    gmax = np.abs(g).max()
    bmax = float(np.abs(beam.values[np.any(beam.weights > 0, axis=0)]).max())
    ex = gmax * np.abs(lgs.launch_position[0] - x[m]).max() / lod + bmax
    ey = gmax * np.abs(lgs.launch_position[1] - y[m]).max() / lod + bmax
    return float(ex), float(ey)


def check_sampling(
    model: PyramidModel, lgs: LaserGuideStar, beam: BeamGrid, phase: np.ndarray, margin: float
) -> None:
    """Refuse a sampling that cannot hold the source: raise ValueError if the source reaches
    farther than ``margin`` (λ/D) from the edge of the periodic focal field, or if the slices'
    defocus plus ``phase`` and the beam tilt alias on the pupil grid (> π between samples)."""
    pyr = model.sensor
    if pyr.modulation_lambda_over_d != 0:
        raise ValueError("the reference LGS model needs an unmodulated Pyramid (modulation 0)")
    half = pyr.n_pupil / 2
    ex, ey = source_extent(pyr, lgs, beam)
    if max(ex, ey) > half - margin:
        need = int(np.ceil(2 * (max(ex, ey) + margin) / pyr.n_subapertures))
        raise ValueError(
            f"the LGS reaches {max(ex, ey):.1f} λ/D from the apex but the focal field holds "
            f"±{half:.1f} λ/D (n_pup/2) minus a margin of {margin} λ/D: raise pupil_samples to "
            f"≥ {need} (or shrink the source)"
        )
    m = pyr.pupil_mask()
    bmax = float(np.abs(beam.values).max()) * 2 * np.pi / pyr.n_pupil  # rad per pupil sample
    for h in (lgs.altitudes.min(), lgs.altitudes.max()):
        ph = slice_phase(model, lgs, float(h)) + phase
        for axis in (0, 1):
            both = np.logical_and(
                np.take(m, range(1, m.shape[axis]), axis),
                np.take(m, range(m.shape[axis] - 1), axis),
            )
            d = np.abs(np.diff(ph, axis=axis))[both].max() + bmax
            if d > np.pi:
                raise ValueError(
                    f"the LGS defocus (plus wavefront and beam tilt) changes by {d:.2f} rad between "
                    "neighbouring pupil samples (> π, aliased): raise pupil_samples"
                )


def reference_frame(
    model: PyramidModel,
    lgs: LaserGuideStar,
    phase: np.ndarray | None = None,
    beam_step_lambda_over_d: float = 0.5,
    beam_extent_sigma: float = 4.0,
    margin_lambda_over_d: float = 2.0,
    progress: bool = False,
) -> np.ndarray:
    """Detector frame of the pyramid with the 3D LGS: incoherent sum over slices and beam samples.

    Parameters
    ----------
    model : PyramidModel
        Diffractive pyramid, unmodulated (``modulation_lambda_over_d`` = 0).
    lgs : LaserGuideStar
        The source (slices, weights, launcher, beam FWHM, h_ref).
    phase : numpy.ndarray, optional
        Wavefront phase, rad, (n_pup, n_pup) indexed [y, x]; None: flat.
    beam_step_lambda_over_d : float
        Step of the beam grid, λ/D.
    beam_extent_sigma : float
        Radius of the beam grid, in σ of the beam.
    margin_lambda_over_d : float
        Margin kept between the farthest sample and the edge of the focal field, λ/D.
    progress : bool
        Progress bar over the slices.

    Returns
    -------
    numpy.ndarray
        I / N_det (normalised as :meth:`PyramidModel.frame`: a flat wavefront from a point source
        sums to 1), float64, shape (2N, 2N) indexed [y, x].

    Raises
    ------
    ValueError
        Modulated sensor, source beyond the focal field, or aliased defocus.
    """
    pyr = model.sensor
    npup, nn = pyr.n_pupil, pyr.n_subapertures
    lod_arcsec = pyr.wavelength / pyr.diameter * RAD_TO_ARCSEC
    beam = beam_grid(
        lgs.beam_fwhm_arcsec * FWHM_TO_SIGMA / lod_arcsec,
        beam_step_lambda_over_d,
        beam_extent_sigma,
    )
    wf = np.zeros((npup, npup)) if phase is None else np.asarray(phase, dtype=float)
    if wf.shape != (npup, npup):
        raise ValueError(f"phase must have shape ({npup}, {npup}), got {wf.shape}")
    check_sampling(model, lgs, beam, wf, margin_lambda_over_d)
    positions, beam_weights = beam.points()
    acc = np.zeros((2 * nn, 2 * nn))
    for h, wh in tqdm(
        list(zip(lgs.altitudes, lgs.weights, strict=True)), disable=not progress, desc="LGS slices"
    ):
        if wh == 0:
            continue
        e = model.pupil_field(wf + slice_phase(model, lgs, float(h)))
        points = model.source_points(positions, wh * beam_weights)
        acc += model.incoherent_frame(e, points)
    return acc * model.normalisation


def n_propagations(model: PyramidModel, lgs: LaserGuideStar, beam_step: float = 0.5) -> int:
    """Point-source propagations in one :func:`reference_frame` (slices × beam samples)."""
    pyr = model.sensor
    lod_arcsec = pyr.wavelength / pyr.diameter * RAD_TO_ARCSEC
    beam = beam_grid(lgs.beam_fwhm_arcsec * FWHM_TO_SIGMA / lod_arcsec, beam_step)
    return int(np.count_nonzero(lgs.weights) * np.count_nonzero(beam.weights))


def lgs_signal(model: PyramidModel, frame: np.ndarray, i0_frame: np.ndarray) -> np.ndarray:
    """Reduced intensity of an LGS frame: valid pixels / their flat-wavefront LGS flux − I0.

    Parameters
    ----------
    model : PyramidModel
        The sensor (valid pixels).
    frame, i0_frame : numpy.ndarray
        Frame and flat-wavefront frame (:func:`reference_frame`), shape (2N, 2N).

    Returns
    -------
    numpy.ndarray
        ΔI, shape (4 N_sap,), order of :meth:`PyramidModel.reduced_intensity`.
    """
    v = model.valid_pixels
    i0 = pupil_images(i0_frame)[:, v].ravel()
    norm = 1.0 / i0.sum()
    return pupil_images(frame)[:, v].ravel() * norm - i0 * norm


def scaled_lgs(
    diameter: float,
    wavelength: float,
    size_lambda_over_d: float,
    n_slices: int | None = None,
    h_centre: float = 90e3,
) -> LaserGuideStar:
    """A side-launched LGS scaled to a given size in λ/D.

    Top-hat sodium layer around ``h_centre`` with equal slice weights, launcher at (0, −D/2);
    beam FWHM = full elongation seen from the far pupil edge (ρ = D) = ``size_lambda_over_d``.

    Parameters
    ----------
    diameter, wavelength : float
        Telescope diameter D and wavelength λ, m.
    size_lambda_over_d : float
        Source size s, λ/D.
    n_slices : int, optional
        Slices (default 2s + 1: ≤ 0.5 λ/D between slices seen from ρ = D).
    h_centre : float
        Centre of the layer, m.

    Returns
    -------
    LaserGuideStar
    """
    s = float(size_lambda_over_d)
    lod = wavelength / diameter
    n_h = n_slices or int(2 * np.ceil(s) + 1)
    # full elongation ρ (1/h_lo − 1/h_hi) = s λ/D at ρ = D: solve for the layer thickness
    dg = s * lod / diameter
    g0 = 1.0 / h_centre
    inv_h = np.linspace(g0 + dg / 2, g0 - dg / 2, n_h)
    return LaserGuideStar(
        altitudes=1.0 / inv_h,
        weights=np.full(n_h, 1.0 / n_h),
        launch_position=(0.0, -diameter / 2),
        beam_fwhm_arcsec=s * lod * RAD_TO_ARCSEC,
    )
