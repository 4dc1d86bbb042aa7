r"""Convolutional model of the pyramid WFS with an extended source: the paper's route (§2.3, §3.1).

The paper computes the LGS interaction matrix of the pyramid from the point-source (NGS) matrix,
corrected mode by mode by optical gains from a convolutional model (Fauvarque et al. 2019, JOSAA
36, 1241; Chambouleyron et al. 2020, A&A 644, A6; 2021, A&A 649, A70), with the LGS image as the
weighting function. This module implements that route in the conventions of
:mod:`lgswfs.pyramid.diffractive` (same pupil grid, mask, focal sampling, detector layout and valid pixels).

Equations
---------
1. Frame of an incoherent source (Fauvarque et al. 2019, §2). A source of intensity ω(u) on the
   focal mask m (u: focal position) is a set of mutually incoherent tilts; through a
   Fourier-filtering sensor the frame is I = Σ_u ω(u) \|F⁻¹[m · F[ψ t_u]]\|², ψ = P e^{iφ} the
   pupil field, t_u the tilt that puts the PSF at u.
2. Convolutional (linear) model (ibid. §3; Chambouleyron et al. 2020, Eq. 5–8). With an infinite
   pupil (P = 1) and a small phase, I ≈ I_c + IR_ω ⋆ φ, with the impulse response and the
   transfer function

       IR_ω = 2 Im(conj(m̂) · (m̂ ⋆ ω̂)) = 2 Im(conj(m̂) · F⁻¹[m ω]),      m̂ = F⁻¹[m],
       TF_ω(f) = F[IR_ω](f) = i [A(f) − conj(A(−f))],   A(f) = Σ_u ω(u) conj(m(u)) m(u + f),

   f the spatial frequency of the phase. On the model's periodic grid (n_fft samples, focal
   samples u at half-integer positions, f integer, u + f taken modulo n_fft) this is the exact
   linearisation of the sensor of :mod:`lgswfs.pyramid.diffractive` for a pupil field that fills the whole
   grid (checked to 10⁻⁷ of the largest response by ``tests/test_pyramid_convolutional.py``).
   IR_ω and TF_ω are linear in
   ω: a source is the ω-weighted sum of the responses of its points.
3. The pyramid mask of :mod:`lgswfs.pyramid.diffractive`, m(u) = exp(−2iπ s (\|u_x\| + \|u_y\|)/n_fft) (u in
   focal samples, s = n_fft/4): each face moves its light by (±s, ±s) pupil samples, so IR_ω has
   four lobes and IR_ω ⋆ φ, cut like a frame (:func:`lgswfs.pyramid.diffractive.pupil_images`) and binned to
   detector pixels, is the response of the four pupil images. The response is taken per photon
   entering the pupil (the flat intensity of the infinite pupil is that of one pupil sample).
4. Modal optical gains (:func:`modal_optical_gains`). With d_ω,i = B(IR_ω ⋆ φ_i) the
   convolutional response of mode i on the valid pixels (B: binning and valid-pixel selection)
   and d_ref,i that of the point source the interaction matrix was computed for (ω = δ at the
   apex — the four focal samples around it, ¼ each — for the unmodulated pyramid, the
   modulation ring for a modulated one, :func:`model_source`),

       g_i = ‖d_ω,i‖ / ‖d_ref,i‖                              (``method="norm"``, the default)
       g_i = ⟨d_ω,i, d_ref,i⟩ / ‖d_ref,i‖²                  (``method="projection"``)

   with ⟨·,·⟩ and ‖·‖ the Euclidean product and norm over the 4 N_sap valid pixels. The
   projection is the optical gain of Chambouleyron et al.: the scalar that best maps the
   calibration response on the actual one, i.e. what a reconstructor built on d_ref reads when
   the sensor sees ω. It is meaningful when both responses have the same shape (a modulated
   pyramid with and without residual turbulence). An unmodulated point source (the phase regime:
   flat TF) and an extended source (the slope regime: TF ∝ f at low f) answer the same mode with
   nearly orthogonal patterns: the projections come out 2–10× below the norm ratio and negative
   for some modes (measured, 2 m and 8 m), which is no model of the LGS sensor. The noise
   sensitivities depend on the size of the response, ‖D_i‖ for nearly orthogonal columns, which
   the norm ratio carries: it is the default. Both give g = 1 for ω = the reference source.
5. The paper's interaction matrix (:func:`convolutional_interaction_matrix`):

       D_ω = D_point · diag(g) · f_point / f_ω,

   D_point the exact diffractive point-source matrix (:meth:`lgswfs.pyramid.diffractive.PyramidModel.jacobian`,
   reduced intensity per photon in the valid pixels), f_point the share of the pupil's light that
   the point source puts in the valid pixels (``(1 − outside_valid_fraction) ×
   detector_fraction``: 0.70–0.73 without modulation, the rest diffracted out of the pupil
   images) and f_ω the same share for the extended source (below). The gains are ratios of
   responses per pupil photon; the factor puts D_ω per photon in the valid pixels, as the
   reduced intensity is defined (paper Eq. 1). Without it, the 8 m matrix would be 27 % too
   large.
6. I0 for photon noise (:func:`reference_intensity`). The point source's I0 is that of a
   diffraction-limited spot on the apex (light pushed to the pupil edges and out of the images);
   an extended source illuminates the pupil images evenly. The convolutional model's own
   zeroth order is I_c: geometrically, each pupil pixel sends to image q the fraction of ω on
   face q, I0[q, k] ∝ w_q · illumination_k, and f_ω = Σ_valid illumination / Σ illumination (0.97
   on 8 × 8 pixels, 0.99 on 16 × 16). For a round source it is also the local model's I0
   (:mod:`lgswfs.pyramid.local`); for an elongated LGS the local model's I0, in which each pupil
   pixel splits its own perspective of the spot, is the better choice (same valid pixels, same
   order). The noise budget must take N_ph = f_ω × the photons entering the pupil: the RON noise
   is then independent of f_ω, the photon noise proportional to it.

Approximations and where they hold
----------------------------------
- Infinite pupil. The linear response of a finite pupil is
  i Σ_{y,y'} K(x−y) K*(x−y') J(y−y') P(y) P(y') (φ(y) − φ(y')), J = ω̂ the source's mutual
  intensity; the model sets P(y') = 1, i.e. keeps light from outside the pupil to interfere with
  the light of the pupil, and answers to the step of the phase at the pupil edge (a piston of
  the pupil gives a signal). The missing partners y' are those within the source's coherence
  length λ/θ of the edge (through the pyramid's long-tailed kernel K they still reach the whole
  pupil image): a thin band for an extended source, the whole pupil for a point source (J ≡ 1),
  hence ``d_ref`` is the least accurate part of the route with the unmodulated calibration, and
  a modulation ring (J a slowly decaying Bessel function) is a hard case.
- Linearity around a flat wavefront: no residual turbulence (its PSF could be convolved into ω,
  which is how Chambouleyron et al. track optical gains in closed loop).
- The 3D LGS is replaced by its 2D full-aperture image (:func:`full_aperture_image`): a slice's
  defocus becomes an incoherent spread of tilts seen by the whole pupil, losing the correlation
  between pupil position and viewing direction that the local model keeps.
- A scalar per mode: D_ω has the column shapes of the point source's matrix.
- The source must fit in the periodic focal field (n_pup λ/D wide): its weight outside is
  refused above ``max_lost_fraction``, which sets ``pupil_samples`` (1″ at 8 m: 13; 14 keeps
  the pupil images touching, as ``padding`` = 2 does at lower sampling).

Measured accuracy
-----------------
(``tests/test_pyramid_convolutional.py``, and off-line runs of the same reference for 0.2″ and
0.5″; sensitivities per photon entering the pupil, route / independent diffractive result, mean
over modes 4…n)

- Brute-force LGS reference (:func:`lgswfs.pyramid.reference.reference_frame`), round Gaussians,
  calibration on the unmodulated point source, norm gains: 2 m, 8 × 8, 8 modes: 0.90, 0.93,
  0.96 at 2, 4, 8 λ/D FWHM; 8 m, 16 × 16, 200 modes: 0.82 at 0.1″ (6.6 λ/D) and 0.2″ (13 λ/D);
  the column norms 0.84–0.86 of the reference from 0.1″ to 0.5″ (every 10th mode). The
  deficit is the point source's own convolutional response, ≈ 15 % too large against the
  diffractive one (J ≡ 1, the worst case of the infinite pupil): with ‖D_point,i‖ in the
  denominator instead, 0.95. Projection gains: 0.1–0.4. (The reference's valid fraction is
  0.94, 0.96 at 0.1″, 0.2″ against the geometric 0.99: the raw sensitivities are 0.77–0.80.)
- Calibrated instead on the modulated NGS pyramid (R = 4 λ/D, the pipeline's NGS design, whose
  ring is in the slope regime like the LGS): 8 m, 0.96 (0.1″), 0.98 (0.2″); column norms 0.97,
  0.99, 1.00 at 0.1″, 0.2″, 0.5″; projection gains 0.93–0.95. This is the more accurate form of
  the paper's route ("the interaction matrix for an NGS", whose pyramid is modulated).
- Modulated diffractive pyramid (ω = its ring) from the unmodulated matrix: 8 m, 16 × 16,
  60 modes: 0.88–0.95 at R = 2…6 λ/D, tip and tilt 1.4–2.1 × too sensitive.
- The I0 choice: the reference's s_γ with I_c instead of its own I0 changes by ≤ 2.6 % per mode
  (≤ 0.3 % on average at 8 m), although the two I0 differ by 9–33 % RMS.

Sampling conventions: focal samples are the model's, at u_k = (k + ½ − n_fft/2) /
(samples per λ/D) λ/D, images indexed [y, x]; spatial frequencies in FFT order, integer cycles
per n_fft pupil samples; responses in the order of :meth:`lgswfs.pyramid.diffractive.PyramidModel.reduced_intensity`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.fft
from scipy.special import ndtr

from ..lgs.guide_star import LaserGuideStar
from ..optics.aperture import Aperture
from ..optics.coherence import ResidualCoherence
from ..optics.pupil import PupilGrid
from ..units import RAD_TO_ARCSEC
from .diffractive import Pyramid, PyramidModel, pupil_images
from .local import lgs_source

MODES_PER_BATCH = 16
"""Mode maps transformed per batched FFT in :func:`convolutional_response`."""


@dataclass(frozen=True)
class ConvolutionalSource:
    """A source as the convolutional model sees it: its transfer function and face fractions.

    Build it with :func:`source_from_image` or :func:`source_from_points`.

    Attributes
    ----------
    transfer_function : numpy.ndarray
        TF_ω(f), complex128 (n_fft, n_fft), FFT order, indexed [f_y, f_x] (integer frequencies,
        cycles per n_fft pupil samples); TF(−f) = conj(TF(f)).
    face_fractions : numpy.ndarray
        Share of ω on each face, (4,), order of :func:`lgswfs.pyramid.diffractive.pupil_images`
        ((−x, −y), (+x, −y), (−x, +y), (+x, +y)); sums to 1.
    """

    transfer_function: np.ndarray
    face_fractions: np.ndarray


def focal_positions(sensor: Pyramid) -> np.ndarray:
    """Centres of the focal samples of the sensor's model along x (or y).

    Parameters
    ----------
    sensor : Pyramid
        The sensor.

    Returns
    -------
    numpy.ndarray
        u_k = (k + ½ − n_fft/2) / (samples per λ/D), λ/D, shape (n_fft,): the apex lies between
        the two central samples.
    """
    n = sensor.n_fft
    return (np.arange(n) + 0.5 - n / 2) / sensor.samples_per_lambda_over_d


def _mask_1d(sensor: Pyramid, u_samples: np.ndarray) -> np.ndarray:
    """One axis of the separable pyramid, p(u) = exp(−2iπ s |u| / n_fft), u in focal samples
    (any real value, wrapped to one period [−n_fft/2, n_fft/2))."""
    n, s = sensor.n_fft, sensor.face_shift
    u = np.mod(np.asarray(u_samples, dtype=float) + n / 2, n) - n / 2
    return np.exp(-2j * np.pi * s * np.abs(u) / n)


def _tf_from_correlation(a: np.ndarray) -> np.ndarray:
    """TF(f) = i [A(f) − conj(A(−f))] for A on the FFT-ordered frequency grid."""
    a_minus = np.roll(a[::-1, ::-1], 1, axis=(0, 1))
    return 1j * (a - np.conj(a_minus))


def point_source_image(sensor: Pyramid) -> np.ndarray:
    """ω = δ at the apex on the focal grid: ¼ on each of the four samples around it.

    Parameters
    ----------
    sensor : Pyramid
        The sensor.

    Returns
    -------
    numpy.ndarray
        float64 (n_fft, n_fft), indexed [y, x], sums to 1.
    """
    n = sensor.n_fft
    image = np.zeros((n, n))
    image[n // 2 - 1 : n // 2 + 1, n // 2 - 1 : n // 2 + 1] = 0.25
    return image


def transfer_function(sensor: Pyramid, image: np.ndarray, workers: int = 1) -> np.ndarray:
    """Transfer function TF_ω of a source image sampled on the model's focal grid.

    A(f) = Σ_u ω(u) conj(m(u)) m(u + f) is a circular cross-correlation on the n_fft × n_fft
    grid (three FFTs); TF(f) = i [A(f) − conj(A(−f))] (module docstring, Eq. 2).

    Parameters
    ----------
    sensor : Pyramid
        The sensor (its focal grid and mask).
    image : numpy.ndarray
        ω on the focal samples (:func:`focal_positions`), shape (n_fft, n_fft) indexed [y, x],
        normalised to unit sum.
    workers : int
        scipy.fft threads.

    Returns
    -------
    numpy.ndarray
        TF, complex128 (n_fft, n_fft), FFT order, indexed [f_y, f_x].
    """
    n = sensor.n_fft
    w = np.asarray(image, dtype=float)
    if w.shape != (n, n):
        raise ValueError(f"the image must be sampled on the focal grid ({n}, {n}), got {w.shape}")
    p = _mask_1d(sensor, np.arange(n) + 0.5 - n / 2)
    mask = np.outer(p, p)
    # A(f) = Σ_u conj(x(u)) m(u + f) with x = conj(ω m*) = ω m: ifft(conj(fft(x)) · fft(m))
    fx = scipy.fft.fft2(w * mask, workers=workers)
    fm = scipy.fft.fft2(mask, workers=workers)
    a = scipy.fft.ifft2(np.conj(fx) * fm, workers=workers)
    return _tf_from_correlation(a)


def transfer_function_points(
    sensor: Pyramid, positions_lambda_over_d: np.ndarray, weights: np.ndarray | None = None
) -> np.ndarray:
    """Transfer function of incoherent point sources anywhere on the mask (e.g. a modulation ring).

    A(f) = Σ_k w_k conj(m(u_k)) m(u_k + f), with the mask evaluated at the exact positions (the
    separable mask makes it a product of an x and a y factor per point). For points on the focal
    samples it equals :func:`transfer_function` of the corresponding image.

    Parameters
    ----------
    sensor : Pyramid
        The sensor.
    positions_lambda_over_d : numpy.ndarray
        (x, y) of the points, λ/D, shape (K, 2).
    weights : numpy.ndarray, optional
        Relative intensities, shape (K,), summing to 1 (None: 1/K each).

    Returns
    -------
    numpy.ndarray
        TF, complex128 (n_fft, n_fft), FFT order, indexed [f_y, f_x].
    """
    pos = np.atleast_2d(np.asarray(positions_lambda_over_d, dtype=float))
    if pos.shape[1] != 2:
        raise ValueError("positions must have shape (K, 2)")
    k = pos.shape[0]
    w = np.full(k, 1.0 / k) if weights is None else np.asarray(weights, dtype=float)
    t = pos * sensor.samples_per_lambda_over_d
    f = np.fft.fftfreq(sensor.n_fft, 1.0 / sensor.n_fft)
    ax = np.conj(_mask_1d(sensor, t[:, 0]))[:, None] * _mask_1d(sensor, t[:, 0, None] + f)
    ay = np.conj(_mask_1d(sensor, t[:, 1]))[:, None] * _mask_1d(sensor, t[:, 1, None] + f)
    return _tf_from_correlation((ay * w[:, None]).T @ ax)


def impulse_response(tf: np.ndarray, workers: int = 1) -> np.ndarray:
    """Impulse response IR_ω = F⁻¹[TF_ω] as a map of offsets.

    Parameters
    ----------
    tf : numpy.ndarray
        A transfer function, (n_fft, n_fft) in FFT order.
    workers : int
        scipy.fft threads.

    Returns
    -------
    numpy.ndarray
        IR, float64 (n_fft, n_fft): element [n_fft/2 + Δ_y, n_fft/2 + Δ_x] is the response, in
        units of the flat intensity, of the output sample at offset Δ (pupil samples, from the
        centre of the output grid) to a phase of 1 rad on one pupil sample at the pupil centre
        (the output at x is Σ_y IR(x − y) φ(y)). Its four lobes lie at Δ = (±s, ±s).
    """
    return scipy.fft.fftshift(scipy.fft.ifft2(tf, workers=workers).real)


def _quadrant_fractions(image: np.ndarray) -> np.ndarray:
    n = image.shape[0] // 2
    return np.array(
        [image[:n, :n].sum(), image[:n, n:].sum(), image[n:, :n].sum(), image[n:, n:].sum()]
    )


def source_from_image(sensor: Pyramid, image: np.ndarray, workers: int = 1) -> ConvolutionalSource:
    """The convolutional source of an image on the focal grid (:func:`transfer_function`).

    Parameters
    ----------
    sensor : Pyramid
        The sensor.
    image : numpy.ndarray
        ω, (n_fft, n_fft) indexed [y, x], unit sum.
    workers : int
        scipy.fft threads.

    Returns
    -------
    ConvolutionalSource
    """
    w = np.asarray(image, dtype=float)
    return ConvolutionalSource(
        transfer_function(sensor, w, workers), _quadrant_fractions(w) / w.sum()
    )


def source_from_points(
    sensor: Pyramid, positions_lambda_over_d: np.ndarray, weights: np.ndarray | None = None
) -> ConvolutionalSource:
    """The convolutional source of point sources at arbitrary positions
    (:func:`transfer_function_points`); a point on a face edge counts half on each side.

    Parameters
    ----------
    sensor : Pyramid
        The sensor.
    positions_lambda_over_d : numpy.ndarray
        (x, y), λ/D, shape (K, 2).
    weights : numpy.ndarray, optional
        Relative intensities, shape (K,) (None: 1/K each).

    Returns
    -------
    ConvolutionalSource
    """
    pos = np.atleast_2d(np.asarray(positions_lambda_over_d, dtype=float))
    k = pos.shape[0]
    w = np.full(k, 1.0 / k) if weights is None else np.asarray(weights, dtype=float)
    # side of the apex (½ on an edge, to rounding: cos(π/2) is not 0 in floating point)
    side = 0.5 * (1 + np.sign(np.where(np.abs(pos) < 1e-9, 0.0, pos)))
    hx, hy = side[:, 0], side[:, 1]
    fractions = np.array(
        [w @ ((1 - hx) * (1 - hy)), w @ (hx * (1 - hy)), w @ ((1 - hx) * hy), w @ (hx * hy)]
    )
    return ConvolutionalSource(
        transfer_function_points(sensor, pos, w), fractions / fractions.sum()
    )


def model_source(model: PyramidModel, workers: int = 1) -> ConvolutionalSource:
    """The source a diffractive model's interaction matrix is computed for: δ at the apex
    without modulation (:func:`point_source_image`), its modulation ring otherwise.

    Parameters
    ----------
    model : PyramidModel
        The point-source model.
    workers : int
        scipy.fft threads.

    Returns
    -------
    ConvolutionalSource
    """
    pyr = model.sensor
    if pyr.modulation_lambda_over_d == 0:
        return source_from_image(pyr, point_source_image(pyr), workers)
    return source_from_points(pyr, pyr.modulation_points())


def rasterised_points(
    sensor: Pyramid, positions_lambda_over_d: np.ndarray, weights: np.ndarray | None = None
) -> np.ndarray:
    """Point sources deposited on the focal grid, bilinearly (periodic grid).

    Parameters
    ----------
    sensor : Pyramid
        The sensor (its focal sampling, :func:`focal_positions`).
    positions_lambda_over_d : numpy.ndarray
        (x, y) of the points, λ/D, shape (K, 2).
    weights : numpy.ndarray, optional
        Relative intensities, (K,) (None: 1/K each).

    Returns
    -------
    numpy.ndarray
        ω, float64 (n_fft, n_fft) indexed [y, x], summing to Σ weights.
    """
    pos = np.atleast_2d(np.asarray(positions_lambda_over_d, dtype=float))
    n = sensor.n_fft
    w = np.full(pos.shape[0], 1.0 / pos.shape[0]) if weights is None else np.asarray(weights)
    # fractional index of each point: u_k = k + ½ − n/2 focal samples from the apex
    k = pos * sensor.samples_per_lambda_over_d + n / 2 - 0.5
    k0 = np.floor(k).astype(int)
    t = k - k0
    image = np.zeros((n, n))
    for dy in (0, 1):
        for dx in (0, 1):
            wy = t[:, 1] if dy else 1 - t[:, 1]
            wx = t[:, 0] if dx else 1 - t[:, 0]
            np.add.at(image, ((k0[:, 1] + dy) % n, (k0[:, 0] + dx) % n), w * wy * wx)
    return image


def _convolve_offsets(image: np.ndarray, kernel: np.ndarray, workers: int) -> np.ndarray:
    """Circular convolution of a focal image with a kernel of offsets (FFT order)."""
    spec = scipy.fft.fft2(image, workers=workers) * scipy.fft.fft2(kernel, workers=workers)
    return scipy.fft.ifft2(spec, workers=workers).real


def residual_source(
    model: PyramidModel, coherence: ResidualCoherence, workers: int = 1
) -> ConvolutionalSource:
    """The model's own source (:func:`model_source`) seen through a residual: ω ⊛ Ψ, Ψ the
    residual's angular spread (:class:`lgswfs.optics.coherence.ResidualCoherence`).

    Ψ = floor·δ + halo. The coherent part keeps the source's exact transfer function (the
    modulation ring's points where they are); the halo is convolved with the source placed on
    the focal grid (the ring deposited bilinearly, :func:`rasterised_points`), on the model's
    periodic focal field, as the diffractive model's own focal plane is. With no residual
    (floor 1) the source is :func:`model_source` exactly.

    Parameters
    ----------
    model : PyramidModel
        The point-source model (its modulation; the coherence on its n_fft grid).
    coherence : ResidualCoherence
        J of the residual on the sensor's pupil grid padded to n_fft.
    workers : int
        scipy.fft threads.

    Returns
    -------
    ConvolutionalSource
    """
    pyr = model.sensor
    if coherence.coherence.shape != (pyr.n_fft, pyr.n_fft):
        raise ValueError(
            f"the coherence is on a {coherence.coherence.shape} grid, the sensor's is n_fft = "
            f"{pyr.n_fft}"
        )
    halo = coherence.halo()
    if pyr.modulation_lambda_over_d == 0:
        return source_from_image(
            pyr, _convolve_offsets(point_source_image(pyr), coherence.spread(), workers), workers
        )
    points = pyr.modulation_points()
    core = source_from_points(pyr, points)
    spread = _convolve_offsets(rasterised_points(pyr, points), halo, workers)
    tf = coherence.floor * core.transfer_function + transfer_function(pyr, spread, workers)
    fractions = coherence.floor * core.face_fractions + _quadrant_fractions(spread)
    return ConvolutionalSource(tf, fractions / fractions.sum())


def _cell_fractions(edges: np.ndarray, centres: np.ndarray, sigma: float) -> np.ndarray:
    """Share of unit Gaussians N(c, σ²) in each cell [e_k, e_k+1): shape (len(centres), n)."""
    z = edges[None, :] - centres[:, None]
    cdf = ndtr(z / sigma) if sigma > 0 else np.heaviside(z, 0.5)
    return np.diff(cdf, axis=1)


def full_aperture_image(
    lgs: LaserGuideStar,
    diameter: float,
    wavelength: float,
    n_fft: int,
    samples_per_lambda_over_d: float,
    n_pupil_points: int | None = None,
    aperture: Aperture | None = None,
    max_lost_fraction: float = 1e-3,
    chunk: int = 4096,
) -> np.ndarray:
    """The LGS image ω the full aperture forms on the pyramid, on the model's focal grid.

    Each pupil point r sees the kernel of :mod:`lgswfs.lgs` — slices at θ(r, h) = (r_L − r)
    (1/h − 1/h_ref), each a Gaussian of the beam's width (:func:`lgswfs.pyramid.local.lgs_source`);
    the geometric image of the full aperture is their average over the pupil (a defocused slice
    becomes a disc of tilts). Each Gaussian is integrated exactly over the focal cells (so a
    source narrower than a sample is not aliased), and the sum normalised to 1. For
    :meth:`LaserGuideStar.gaussian_spot` every point sees the same round Gaussian.

    Parameters
    ----------
    lgs : LaserGuideStar
        The source.
    diameter, wavelength : float
        Telescope diameter D and sensing wavelength λ, m.
    n_fft : int
        Focal samples across (:attr:`lgswfs.pyramid.diffractive.Pyramid.n_fft`).
    samples_per_lambda_over_d : float
        Focal samples per λ/D (:attr:`lgswfs.pyramid.diffractive.Pyramid.samples_per_lambda_over_d`).
    n_pupil_points : int, optional
        Pupil points across the aperture for the average (default: enough that the kernels of
        neighbouring points are ≤ σ_beam/2 apart, at least 16, at most 256).
    aperture : Aperture, optional
        The telescope's aperture (default the disc of ``diameter``): the pupil points averaged.
    max_lost_fraction : float
        Largest share of the source allowed outside the focal field (n_fft / samples per λ/D
        wide; the model's grid is periodic and would fold it back onto other faces).
    chunk : int
        Gaussian components per batch.

    Returns
    -------
    numpy.ndarray
        ω, float64 (n_fft, n_fft) indexed [y, x] (:func:`focal_positions`), sums to 1.

    Raises
    ------
    ValueError
        More than ``max_lost_fraction`` of the source outside the focal field.
    """
    lod_arcsec = wavelength / diameter * RAD_TO_ARCSEC
    edges = (np.arange(n_fft + 1) - n_fft / 2) / samples_per_lambda_over_d * lod_arcsec
    sigma = lgs.beam_fwhm_arcsec / (2 * np.sqrt(2 * np.log(2)))
    if n_pupil_points is None:
        reach = diameter * float(np.abs(lgs.offsets_arcsec_per_m).max())  # arcsec across D
        n_pupil_points = int(np.clip(np.ceil(2 * reach / max(sigma, 1e-12)), 16, 256))
    grid = PupilGrid(diameter, n_pupil_points, aperture)
    x, y = grid.meshgrid()
    inside = grid.mask()
    src = lgs_source(lgs, x[inside], y[inside])
    cx, cy = src.centres[..., 0].ravel(), src.centres[..., 1].ravel()
    w = np.broadcast_to(src.weights, src.centres.shape[:2]).ravel() / inside.sum()
    image = np.zeros((n_fft, n_fft))
    for s0 in range(0, cx.size, chunk):
        e = slice(s0, s0 + chunk)
        fx = _cell_fractions(edges, cx[e], src.sigma_arcsec)
        fy = _cell_fractions(edges, cy[e], src.sigma_arcsec)
        image += (fy * w[e, None]).T @ fx
    lost = 1.0 - image.sum()
    if lost > max_lost_fraction:
        half = n_fft / samples_per_lambda_over_d / 2
        raise ValueError(
            f"{lost:.2e} of the source lies outside the focal field (±{half:.1f} λ/D): raise "
            "pupil_samples (the field is n_pup λ/D wide)"
        )
    return image / image.sum()


def _to_detector(sensor: Pyramid, planes: np.ndarray) -> np.ndarray:
    """Crop output planes (…, n_fft, n_fft) to the pupil images and bin to (…, 2N, 2N)."""
    nn, p, npup = sensor.n_subapertures, sensor.pupil_samples, sensor.n_pupil
    lo, hi = sensor.image_origins()
    idx = np.concatenate([lo + np.arange(npup), hi + np.arange(npup)])
    det = planes[..., idx[:, None], idx[None, :]]
    return det.reshape(planes.shape[:-2] + (2 * nn, p, 2 * nn, p)).sum(axis=(-3, -1))


def convolutional_response(
    model: PyramidModel,
    source: ConvolutionalSource,
    mode_phases: np.ndarray,
    workers: int = 1,
) -> np.ndarray:
    """Convolutional response B(IR_ω ⋆ φ_i) of the valid pixels to each mode.

    Each mode (zero outside the pupil) is placed on the n_fft grid, transformed, multiplied by
    TF_ω and transformed back; the output plane is cut into the four pupil images and binned
    like a frame (:meth:`lgswfs.pyramid.diffractive.PyramidModel.frame`).

    Parameters
    ----------
    model : PyramidModel
        Geometry, sampling and valid pixels.
    source : ConvolutionalSource
        ω (:func:`source_from_image`, :func:`source_from_points`).
    mode_phases : numpy.ndarray
        Mode maps, rad, shape (n_modes, n_pup, n_pup) on the sensor's pupil grid.
    workers : int
        scipy.fft threads.

    Returns
    -------
    numpy.ndarray
        δI per rad of each mode per photon entering the pupil, float64 (4 N_sap, n_modes), the
        order of :meth:`lgswfs.pyramid.diffractive.PyramidModel.reduced_intensity`.
    """
    pyr = model.sensor
    n, npup = pyr.n_fft, pyr.n_pupil
    mask = pyr.pupil_mask()
    phases = np.asarray(mode_phases, dtype=float)
    if phases.ndim != 3 or phases.shape[1:] != (npup, npup):
        raise ValueError(f"mode_phases must have shape (n_modes, {npup}, {npup})")
    half_tf = source.transfer_function[:, : n // 2 + 1]
    # pupil sample j sits at output index j + (n − n_pup)/2 (before the faces' shifts)
    shift = (n - npup) // 2
    out = np.empty((model.n_valid, phases.shape[0]))
    pad = np.zeros((min(MODES_PER_BATCH, phases.shape[0]), n, n))
    for s0 in range(0, phases.shape[0], pad.shape[0]):
        e = slice(s0, min(s0 + pad.shape[0], phases.shape[0]))
        b = pad[: e.stop - s0]
        b[:, :npup, :npup] = phases[e] * mask
        spec = scipy.fft.rfft2(b, workers=workers) * half_tf
        rho = scipy.fft.irfft2(spec, s=(n, n), workers=workers)
        rho = np.roll(rho, (shift, shift), axis=(1, 2))
        det = pupil_images(_to_detector(pyr, rho))  # (b, 4, N, N)
        out[:, e] = det[:, :, model.valid_pixels].reshape(b.shape[0], -1).T
    return out / float(mask.sum())


def modal_optical_gains(
    model: PyramidModel,
    mode_phases: np.ndarray,
    source: ConvolutionalSource,
    reference: ConvolutionalSource | None = None,
    method: Literal["norm", "projection"] = "norm",
    workers: int = 1,
) -> np.ndarray:
    """Modal optical gains of a source relative to the model's own point source.

    Parameters
    ----------
    model : PyramidModel
        The point-source model (geometry, valid pixels; its source is the default reference).
    mode_phases : numpy.ndarray
        Mode maps, rad, (n_modes, n_pup, n_pup).
    source : ConvolutionalSource
        The extended source ω.
    reference : ConvolutionalSource, optional
        The calibration source (default :func:`model_source`).
    method : {"norm", "projection"}
        g_i = ‖d_ω,i‖ / ‖d_ref,i‖, or ⟨d_ω,i, d_ref,i⟩ / ‖d_ref,i‖² (module docstring, Eq. 4;
        the projection is meaningful only when both responses have the same shape).
    workers : int
        scipy.fft threads.

    Returns
    -------
    numpy.ndarray
        g, float64 (n_modes,), dimensionless.
    """
    ref = model_source(model, workers) if reference is None else reference
    d_src = convolutional_response(model, source, mode_phases, workers)
    d_ref = convolutional_response(model, ref, mode_phases, workers)
    if method == "norm":
        return np.linalg.norm(d_src, axis=0) / np.linalg.norm(d_ref, axis=0)
    if method == "projection":
        return np.einsum("ij,ij->j", d_src, d_ref) / np.einsum("ij,ij->j", d_ref, d_ref)
    raise ValueError(f"unknown method {method!r}: 'norm' or 'projection'")


class ResidualOpticalGains:
    """Modal optical gains of a modulated (or point-source) pyramid about a residual, from the
    convolutional model (Chambouleyron et al. 2020), read through the loop's reconstructor.

    With d_res,i the convolutional response of mode i to the source seen through the residual
    (:func:`residual_source`), d_ref,i its response to the calibration source
    (:func:`model_source`, computed once) and R the reconstructor the loop uses (built on the
    diffractive interaction matrix),

        g_i = (R d_res,i)_i / (R d_ref,i)_i,

    what the loop's reconstructor reads of mode i about the residual relative to what it reads
    on the flat wavefront, both in the convolutional model, so that the model's own error (its
    infinite pupil, whose ring response of tip, tilt and focus has a cosine of only 0.54 with
    the diffractive one at 4 m) is common to both. Measured against diffractive push-pull about
    the same residual screens (4 m, 8 × 8, 40 modes, modulation 3 λ/D, SR 0.06): 4 % mean
    deviation over the modes, tip and tilt 2 % low; the projection on d_ref instead, 6 %, tip
    and tilt 16 % low.

    Parameters
    ----------
    model : PyramidModel
        The point-source model the interaction matrix was computed with.
    mode_phases : numpy.ndarray
        Maps of the controlled modes, rad (1 rad RMS), (n_controlled, n_pup, n_pup).
    reconstructor : numpy.ndarray
        R, (n_controlled, 4 N_sap), rows in the order of ``mode_phases``.
    workers : int
        scipy.fft threads.
    """

    def __init__(
        self,
        model: PyramidModel,
        mode_phases: np.ndarray,
        reconstructor: np.ndarray,
        workers: int = 1,
    ) -> None:
        self.model = model
        self.mode_phases = np.asarray(mode_phases, dtype=float)
        self.reconstructor = np.asarray(reconstructor, dtype=float)
        if self.reconstructor.shape[0] != self.mode_phases.shape[0]:
            raise ValueError(
                f"{self.reconstructor.shape[0]} reconstructor rows for "
                f"{self.mode_phases.shape[0]} modes"
            )
        self.workers = workers
        self._reference = self._read(model_source(model, workers))

    def _read(self, source: ConvolutionalSource) -> np.ndarray:
        """(R d_i)_i of every mode for a source, (n_controlled,)."""
        d = convolutional_response(self.model, source, self.mode_phases, self.workers)
        return np.einsum("ij,ji->i", self.reconstructor, d)

    def __call__(self, coherence: ResidualCoherence) -> np.ndarray:
        """g_i about a residual of coherence J, float64 (n_controlled,); 1 for J ≡ 1."""
        return self._read(residual_source(self.model, coherence, self.workers)) / self._reference


def reference_intensity(
    model: PyramidModel, source: ConvolutionalSource
) -> tuple[np.ndarray, float]:
    """I0 of an extended source in the convolutional model (its zeroth order, geometric).

    Parameters
    ----------
    model : PyramidModel
        Geometry and valid pixels.
    source : ConvolutionalSource
        ω (its face fractions w_q).

    Returns
    -------
    i0 : numpy.ndarray
        I0[q, k] ∝ w_q · illumination_k on the valid pixels, float64 (4 N_sap,) in the order of
        :meth:`lgswfs.pyramid.diffractive.PyramidModel.reduced_intensity`, sums to 1.
    valid_fraction : float
        f_ω: share of the light entering the pupil that falls in the valid pixels
        (Σ_valid illumination / Σ illumination); N_ph of the noise budget is f_ω × the photons
        entering the pupil.
    """
    ill = model.illumination
    v = model.valid_pixels
    i0 = source.face_fractions[:, None] * ill[v][None, :]
    return (i0 / i0.sum()).ravel(), float(ill[v].sum() / ill.sum())


def convolutional_interaction_matrix(
    point_model: PyramidModel,
    mode_phases: np.ndarray,
    source_image: np.ndarray | ConvolutionalSource,
    method: Literal["norm", "projection"] = "norm",
    point_matrix: np.ndarray | None = None,
    workers: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's LGS interaction matrix: the point-source matrix times convolutional gains.

    D_ω = D_point · diag(g) · f_point / f_ω (module docstring, Eq. 5). Use it with the I0 of
    :func:`reference_intensity` (or the local model's, for an elongated LGS) and
    N_ph = f_ω × the photons entering the pupil.

    Parameters
    ----------
    point_model : PyramidModel
        The diffractive point-source pyramid: unmodulated (``modulation_lambda_over_d`` = 0,
        gains relative to δ at the apex), or modulated (gains relative to its ring; measured
        more accurate for the LGS, module docstring).
    mode_phases : numpy.ndarray
        Mode maps at 1 rad RMS, rad, (n_modes, n_pup, n_pup) on its pupil grid.
    source_image : numpy.ndarray or ConvolutionalSource
        ω on its focal grid, (n_fft, n_fft) indexed [y, x] (:func:`full_aperture_image`), or a
        source already transformed.
    method : {"norm", "projection"}
        Definition of the gains (:func:`modal_optical_gains`).
    point_matrix : numpy.ndarray, optional
        D_point if already computed, (4 N_sap, n_modes) (default: ``point_model.jacobian``).
    workers : int
        scipy.fft threads for the convolutional part.

    Returns
    -------
    D : numpy.ndarray
        Reduced intensity per rad RMS of each mode, per photon in the valid pixels, float64
        (4 N_sap, n_modes).
    gains : numpy.ndarray
        g, (n_modes,).
    """
    pyr = point_model.sensor
    src = (
        source_image
        if isinstance(source_image, ConvolutionalSource)
        else source_from_image(pyr, source_image, workers)
    )
    D_point = point_model.jacobian(mode_phases) if point_matrix is None else point_matrix
    gains = modal_optical_gains(point_model, mode_phases, src, method=method, workers=workers)
    f_point = (1.0 - point_model.outside_valid_fraction) * point_model.detector_fraction
    _, f_src = reference_intensity(point_model, src)
    return D_point * gains[None, :] * (f_point / f_src), gains
