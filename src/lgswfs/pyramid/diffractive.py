r"""Diffractive pyramid wavefront sensor for a point source (NGS), with circular modulation.

Model (DESIGN §3.4, paper §2.1). The pupil is sampled with n_pup = N · ``pupil_samples`` pixels
across (:class:`~lgswfs.optics.pupil.PupilGrid` conventions: x along the second array axis, y along the
first, increasing index = increasing coordinate). For each of the K modulation points:

1. the pupil field A e^{iφ} is multiplied by the modulation tilt, which moves the PSF to
   R (cos θ_k, sin θ_k) λ/D on the pyramid (θ_k = 2πk/K, equal weights), zero-padded to
   n_fft × n_fft samples and Fourier transformed: the focal field is sampled at
   n_fft / n_pup ≥ max(``padding``, 2) samples per λ/D over one period of n_pup λ/D. The focal
   samples sit at half-integer positions, so that the pyramid's apex falls between four samples
   and the four faces see exactly mirror-symmetric parts of an unmodulated PSF;
2. the focal field is multiplied by the pyramid, a pure phase mask whose four faces are tilts,

       P(u) = exp(−2iπ s (\|u_x\| + \|u_y\|) / n_fft),   s = n_fft / 4 pupil pixels

   (u in focal samples): the light on the face (sgn u_x, sgn u_y) leaves shifted by
   (sgn u_x · s, sgn u_y · s) pupil pixels, so that each pupil image is centred in its own
   quadrant of the output grid. n_fft = 2 n_pup + 4g, where g ≥ 0 extra pixels (from
   ``padding``) open a gap of 2g pupil pixels between the images: with the default
   ``padding`` = 2, g = 0 and the n_pup × n_pup squares holding the four images tile the grid
   (the round pupil images touch only at the midpoints of the squares' sides), the smallest grid
   on which they do not overlap. Light diffracted outside a pupil image lands on its neighbours
   (and wraps around the periodic grid), where it interferes with their light;
3. the field is transformed back to the pupil plane, and the intensity, averaged over the
   modulation points, is binned to N × N detector pixels of ``pupil_samples`` ×
   ``pupil_samples`` pupil pixels in each of the four pupil images.

The tilt and the mask are separable in x and y, so steps 1–3 factorise into a y part, which
depends only on the point's t_y and is shared by the points with the same t_y (K/2 + 1 distinct
values on a ring of K points), and an x part done for every point; see :class:`PyramidModel`.
(Modulating by shifting the mask instead of tilting the wavefront would need one pupil transform
per frame only, but on the periodic grid a sub-sample shift of the mask changes, from point to
point, the phase with which the light wrapped around the grid interferes: that averages out only
with K ≳ 8 R · samples per λ/D points, 4× the default here. At K = 20, R = 3 λ/D it put the tip
sensitivity 56 % off, so the tilt is applied to the wavefront.)

Detector frames are (2N, 2N) arrays indexed [y, x]: the images behind the −y faces are in the
rows 0…N−1, those behind the −x faces in the columns 0…N−1, and each image has the orientation of
the pupil (the detector is indexed like the pupil, no image inversion). Sign convention (pinned
by ``tests/test_pyramid.py``): a positive x-tilt φ = 2π α x / λ (α > 0) moves the PSF towards +x
(as for the Shack-Hartmann, :mod:`lgswfs.shack_hartmann.diffractive`), onto the +x faces, so that light moves
from the two left pupil images (columns < N) to the two right ones; a positive y-tilt likewise
moves light from the two bottom images (rows < N) to the two top ones.

Normalisation. :meth:`PyramidModel.frame` returns I / N_det, with N_det the flux a flat wavefront
puts on the four N × N images (a frame sums to 1 for a flat wavefront; with ``padding`` = 2 the
images tile the whole grid, so N_det is the flux entering the pupil and any frame sums to 1). The
signal is read on the valid pixels — the same positions in the four images: pixels at least half
inside the pupil (``valid_threshold``) whose flat-wavefront flux is not negligible
(``flux_threshold``) — and renormalised so that I0 sums to 1 over them:
ΔI(φ) = I(φ)/N_ph − I0 (paper Eq. 1), with N_ph the photons a flat wavefront puts in the valid
pixels. The rest of the light, diffracted by the pyramid's edges outside the geometric pupil
images or falling on partly illuminated edge pixels, is
:attr:`PyramidModel.outside_valid_fraction`: 4–5 % with 4 λ/D of modulation, 5–6 % with 3 λ/D,
27–31 % without modulation (N = 16…80, ``pupil_samples`` = 2). A noise budget (paper Eq. 3) with
these sensitivities therefore takes N_ph = (1 − outside_valid_fraction) × the photons reaching
the detector.

Convergence (``tests/test_pyramid.py``, 16 × 16 pixels, ``pupil_samples`` = 2): with the default
K = max(8, 4⌈πR⌉) (two points per λ/D of the modulation circle) the sensitivities change by
< 10⁻⁴ relative when K is doubled; tip and tilt are the slowest to converge (< 1 % from about
1.3 points per λ/D; K = 20 at R = 3 λ/D is 3.3 % off). Going from 2 to 4 pupil samples per pixel
changes tip, tilt and focus by < 0.6 %, the first 60 KL modes by < 3 % and a pure cosine at the
pixel scale (0.4 N cycles per pupil) by ≈ 5 %. The padding matters more: opening a gap between
the images (``padding`` 2 → 4) raises the 4 λ/D pyramid's sensitivities by 2 % (tip) to
4–5 % (focus and the KL modes), and changes the unmodulated pyramid by tens of per cent (its
light spreads far outside the pupil images and interferes with the neighbouring ones): the
result depends on the pupil separation of the sensor being modelled, as it would on a real one.
Tip sensitivity against modulation: s_γ(tip) = 1.44 (R = 0), 0.134 (3 λ/D), 0.099 (4 λ/D),
0.066 (6 λ/D), within +3…+8 % of the geometric-optics 4/(π² R) for R ≥ 3 (KL tip, 16 × 16).
"""

from __future__ import annotations

import logging
from collections.abc import Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.fft
import scipy.sparse as sp
from tqdm.auto import tqdm

from ..estimation import sensitivity as _sensitivity
from ..optics.aperture import Aperture
from ..optics.modal_basis import ModalBasis
from ..optics.pupil import PupilGrid

log = logging.getLogger(__name__)


MODULATION_MARGIN_LAMBDA_OVER_D = 3.0
"""Room kept between the modulation circle and the edge of the focal field, λ/D."""


def default_modulation_points(modulation_lambda_over_d: float) -> int:
    """Default number K of modulation points on a ring of radius R λ/D.

    K = max(8, 4 ⌈πR⌉): about two points per λ/D of circumference (2πR λ/D), a multiple of 4 so
    that the ring keeps the symmetries of the pyramid (x → −x, y → −y, x ↔ y); 1 without
    modulation. ``tests/test_pyramid.py`` shows that doubling K changes the tip sensitivity by
    well under 1 %.

    Parameters
    ----------
    modulation_lambda_over_d : float
        Modulation radius R, λ/D.

    Returns
    -------
    int
        K.
    """
    if modulation_lambda_over_d <= 0:
        return 1
    return max(8, 4 * int(np.ceil(np.pi * modulation_lambda_over_d - 1e-9)))


@dataclass(frozen=True)
class Pyramid:
    """Geometry and sampling of a modulated four-sided pyramid wavefront sensor.

    Parameters
    ----------
    diameter : float
        Telescope diameter D, m.
    n_subapertures : int
        Detector pixels across each pupil image, N.
    wavelength : float
        Sensing wavelength λ, m.
    modulation_lambda_over_d : float
        Radius R of the circular modulation, λ/D (0: no modulation).
    n_modulation_points : int, optional
        Points K on the modulation ring (default :func:`default_modulation_points`).
    pupil_samples : int
        Pupil pixels across one detector pixel (N · pupil_samples must be even).
    padding : float
        Minimum focal-plane samples per λ/D. The four pupil images need at least 2 (the grid
        holding them is twice the pupil), so values below 2 change nothing.
    aperture : Aperture, optional
        The telescope's aperture (default the disc of ``diameter``).
    """

    diameter: float
    n_subapertures: int
    wavelength: float
    modulation_lambda_over_d: float = 4.0
    n_modulation_points: int | None = None
    pupil_samples: int = 2
    padding: float = 2.0
    aperture: Aperture | None = None

    def __post_init__(self) -> None:
        if self.n_subapertures < 1 or self.pupil_samples < 1:
            raise ValueError("n_subapertures and pupil_samples must be positive")
        if (self.n_subapertures * self.pupil_samples) % 2:
            raise ValueError("n_subapertures × pupil_samples must be even (a centred pupil)")
        if self.modulation_lambda_over_d < 0:
            raise ValueError("the modulation radius must be ≥ 0")
        if self.n_modulation_points is not None and self.n_modulation_points < 1:
            raise ValueError("n_modulation_points must be ≥ 1")
        if self.padding <= 0:
            raise ValueError("padding must be positive")
        # the focal field spans n_pup λ/D (one period of the pupil sampling): the modulated PSF
        # and its first rings must stay inside it, or its light wraps onto the other faces
        half_field = self.n_pupil / 2
        reach = self.modulation_lambda_over_d + MODULATION_MARGIN_LAMBDA_OVER_D
        if reach > half_field:
            need = int(np.ceil(2 * reach / self.n_subapertures))
            need += (self.n_subapertures * need) % 2
            raise ValueError(
                f"modulation radius {self.modulation_lambda_over_d:g} λ/D (+ {MODULATION_MARGIN_LAMBDA_OVER_D:g} "
                f"λ/D margin) does not fit in the focal field of ±{half_field:g} λ/D: raise "
                f"pupil_samples to ≥ {need}"
            )

    @property
    def pitch(self) -> float:
        """Size of a detector pixel projected on the pupil, D / N, m."""
        return self.diameter / self.n_subapertures

    @property
    def n_pupil(self) -> int:
        """Pupil pixels across the pupil, n_pup = N · pupil_samples."""
        return self.n_subapertures * self.pupil_samples

    @property
    def pupil_grid(self) -> PupilGrid:
        """Pupil sampling of the sensor (n_pup pixels across)."""
        return PupilGrid(self.diameter, self.n_pupil, self.aperture)

    def pupil_mask(self) -> np.ndarray:
        """Telescope pupil on the sensor's pupil grid, boolean (n_pup, n_pup)."""
        return self.pupil_grid.mask()

    @property
    def gap(self) -> int:
        """Extra pupil pixels g of the grid, n_fft = 2 n_pup + 4g (smallest g meeting
        ``padding``, then grown to a fast FFT length when that costs at most 8 % more)."""
        n0 = 2 * self.n_pupil
        g = max(0, int(np.ceil((self.padding * self.n_pupil - n0) / 4 - 1e-9)))
        for extra in range(0, max(1, (n0 + 4 * g) // 50) + 1):
            n = n0 + 4 * (g + extra)
            if scipy.fft.next_fast_len(n) == n:
                return g + extra
        return g

    @property
    def n_fft(self) -> int:
        """Samples across the padded pupil and focal grids, n_fft = 2 n_pup + 4g."""
        return 2 * self.n_pupil + 4 * self.gap

    @property
    def samples_per_lambda_over_d(self) -> float:
        """Focal-plane samples per λ/D, n_fft / n_pup."""
        return self.n_fft / self.n_pupil

    @property
    def face_shift(self) -> int:
        """Shift s, pupil pixels, given by each face to its light along x and y (n_fft / 4)."""
        return self.n_fft // 4

    @property
    def n_points(self) -> int:
        """Modulation points K actually used (1 without modulation)."""
        if self.n_modulation_points is not None:
            return 1 if self.modulation_lambda_over_d == 0 else self.n_modulation_points
        return default_modulation_points(self.modulation_lambda_over_d)

    def modulation_points(self) -> np.ndarray:
        """Positions of the PSF on the pyramid during modulation, λ/D, shape (K, 2) as (x, y).

        Angles 2πk/K, k = 0…K−1, starting on the +x axis.
        """
        k = self.n_points
        if self.modulation_lambda_over_d == 0:
            return np.zeros((1, 2))
        theta = 2 * np.pi * np.arange(k) / k
        r = self.modulation_lambda_over_d
        return np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)

    @property
    def detector_shape(self) -> tuple[int, int]:
        """Shape of a detector frame, (2N, 2N)."""
        return (2 * self.n_subapertures, 2 * self.n_subapertures)

    def image_origins(self) -> tuple[int, int]:
        """First output-grid index of the pupil images on the − and + sides (same along y and x).

        The pupil occupies local indices 0…n_pup−1; on the output grid its image behind the −
        faces starts at g, behind the + faces at n_pup + 3g.
        """
        return self.gap, self.n_pupil + 3 * self.gap


def pupil_images(frame: np.ndarray) -> np.ndarray:
    """Split detector frames into their four pupil images.

    Parameters
    ----------
    frame : numpy.ndarray
        Frames, shape (…, 2N, 2N), indexed [y, x].

    Returns
    -------
    numpy.ndarray
        Shape (…, 4, N, N): images behind the faces (−x, −y), (+x, −y), (−x, +y), (+x, +y), in
        that order (row-major in the detector, y outer), each indexed [y, x].
    """
    f = np.asarray(frame)
    n = f.shape[-1] // 2
    a = f.reshape(f.shape[:-2] + (2, n, 2, n))
    return np.swapaxes(a, -3, -2).reshape(f.shape[:-2] + (4, n, n))


@dataclass(frozen=True)
class SourcePoints:
    """Incoherent point sources for :meth:`PyramidModel.incoherent_frame`: precomputed tilts.

    Attributes
    ----------
    tilt_x : numpy.ndarray
        Tilt phasor along x of each point, complex64 (K, n_pup).
    tilt_y : numpy.ndarray
        Tilt phasors along y of the distinct t_y values, complex64 (n_ty, n_pup).
    group : numpy.ndarray
        Index into ``tilt_y`` of each point, (K,).
    weights : numpy.ndarray
        Relative intensity of each point, float32 (K,).
    """

    tilt_x: np.ndarray
    tilt_y: np.ndarray
    group: np.ndarray
    weights: np.ndarray

    @property
    def n_points(self) -> int:
        """Number of points K."""
        return int(self.tilt_x.shape[0])


@dataclass
class PyramidModel:
    r"""A pyramid sensor with a point source: noiseless frames, reduced intensity, calibration.

    Build it with :func:`pyramid_model`. Everything that does not depend on the phase is
    precomputed: the pupil amplitude with its half-sample phasor, the modulation tilt phasors
    (separable: one along x and one along y per point), the separable pyramid mask with the
    phasors that centre the focal and output grids folded in, the flat-wavefront frame, the valid
    pixels and I0. scipy.fft keeps the FFT plans in its own cache after the first call.

    Computation of a frame: the modulation tilt is applied to the pupil field (the PSF moves on
    the fixed pyramid). Since the tilt and the mask are separable, the propagation
    pupil → focal plane → pupil images factorises into a y part and an x part. The y part (FFT
    along y, mask, inverse FFT along y) depends only on the tilt's t_y and is done once per
    distinct t_y (K/2 + 1 of them on a ring of K points), on the n_pup pupil columns only; the
    x part (FFT, mask, inverse FFT along the contiguous axis) is done for every point, batched.
    All transforms are complex64 and threaded (``workers``); \|E\|² is accumulated in float32.
    The cost of a frame is that of ≈ K + (K/2 + 1)/2 two-dimensional n_fft² FFTs (25.5 for the
    benchmark's K = 20). Work buffers are reused from frame to frame: a model is not
    thread-safe.

    Parameters
    ----------
    sensor : Pyramid
        The sensor.
    valid_threshold : float
        A pixel position is valid when at least this fraction of its area is inside the pupil
        (as for the Shack-Hartmann's subapertures; it is also what a flux threshold on the I0 of
        a strongly modulated, geometric-optics pyramid selects) …
    flux_threshold : float
        … and when the flat-wavefront flux of its four images is at least this fraction of the
        flux the pupil sends through its area (``valid_flux_ratio``; ≈ 1 inside a modulated
        pupil image, 0.45–2.5 without modulation, which pushes light to the pupil edges).
    valid_pixels : numpy.ndarray, optional
        Boolean (N, N): impose the valid pixel positions instead (e.g. the same detector
        mask for two samplings).
    batch : int
        Modulation points per batched FFT call (memory: batch × n_fft² × 8 bytes).
    workers : int
        Threads: of scipy.fft in frames, and sharing the modes in :meth:`jacobian`.
    source_positions : numpy.ndarray, optional
        An incoherent source of point samples instead of the modulation ring (unmodulated
        sensor only): positions (x, y) on the pyramid, λ/D, shape (K, 2) …
    source_weights : numpy.ndarray, optional
        … and their relative intensities, shape (K,), summing to 1 (None: equal). Frames,
        I0 and :meth:`jacobian` are then those of that source (the brute-force sum over points).

    Attributes
    ----------
    flat_frame : numpy.ndarray
        Frame of a flat wavefront, I / N_det, float32 (2N, 2N).
    valid_pixels : numpy.ndarray
        Boolean (N, N), the valid pixel positions (the same in the four images).
    valid_flux_ratio : numpy.ndarray
        (N, N): flat-wavefront flux of the four images at each position over the flux the pupil
        sends through that area.
    illumination : numpy.ndarray
        (N, N): fraction of each pixel's area inside the pupil.
    i0 : numpy.ndarray
        I0 on the valid pixels, float32 (4 N_sap,), sums to 1.
    detector_fraction : float
        Flux reaching the four N × N images over the flux entering the pupil (1 with
        ``padding`` = 2, where the images tile the whole propagation grid).
    outside_valid_fraction : float
        Share of the detector flux of a flat wavefront that falls outside the valid pixels.
    """

    sensor: Pyramid
    valid_threshold: float = 0.5
    flux_threshold: float = 0.1
    valid_pixels: np.ndarray | None = field(default=None, repr=False)
    batch: int = 4
    workers: int = 1
    source_positions: np.ndarray | None = field(default=None, repr=False)
    source_weights: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        pyr = self.sensor
        n, npup, s = pyr.n_fft, pyr.n_pupil, pyr.face_shift
        nn, p = pyr.n_subapertures, pyr.pupil_samples
        self._mask = pyr.pupil_mask()
        # Forward transform on half-integer focal positions u_k = k + 1/2 − n/2 (samples of
        # λ/D / samples_per_lambda_over_d), about the pupil centre j_c = (n_pup − 1)/2:
        # F(u) = Σ_j E_j e^{−2iπ (j − j_c) u / n}. The factor e^{iπ j (n−1)/n} on the pupil makes a
        # plain FFT return F(u_k) at index k; e^{2iπ j_c u/n} is folded into the mask.
        j = np.arange(npup)
        pre = np.exp(1j * np.pi * j * (n - 1) / n)
        self._field0 = (np.outer(pre, pre) * self._mask).astype(np.complex64)
        # Output on half-integer positions x_m = m − n/2 + 1/2 (aligned with the pupil samples):
        # Σ_k G_k e^{2iπ x_m u_k / n} = phase(m) × n · ifft(G_k e^{iπ k (1−n)/n})[m].
        k = np.arange(n)
        u = k + 0.5 - n / 2
        about_pupil_centre = np.exp(2j * np.pi * (npup - 1) / 2 * u / n)
        centring = about_pupil_centre * np.exp(1j * np.pi * k * (1 - n) / n)
        # one face of the separable pyramid: a tilt of ∓s pixels on either side of the apex
        self._face = (np.exp(-2j * np.pi * s * np.abs(u) / n) * centring).astype(np.complex64)
        # modulation: K points of equal weight on the circle (tilt phasors, cached), or the
        # point samples of an extended incoherent source on an unmodulated pyramid
        if self.source_positions is not None:
            if pyr.modulation_lambda_over_d != 0:
                raise ValueError("source points need an unmodulated Pyramid (modulation 0)")
            self._modulation = self.source_points(self.source_positions, self.source_weights)
        else:
            self._modulation = self.source_points(pyr.modulation_points())
        self._buffers: dict[tuple, np.ndarray] = {}
        self._reference_fields: np.ndarray | None = None
        # detector binning: rows/columns of the output grid that belong to pupil images
        lo, hi = pyr.image_origins()
        idx = np.concatenate([lo + np.arange(npup), hi + np.arange(npup)])
        self._rows = idx
        self._full = bool(idx.size == n)
        # flat-wavefront frame, normalisation and valid pixels
        raw = self._raw_frame(np.zeros((npup, npup), dtype=np.float32))
        input_flux = float(self._mask.sum())
        self._norm = 1.0 / float(raw.sum(dtype=np.float64))
        self.detector_fraction = float(raw.sum(dtype=np.float64)) / input_flux
        self.flat_frame = raw * np.float32(self._norm)
        images = pupil_images(self.flat_frame)
        per_area = p * p / input_flux / self.detector_fraction  # input flux of one area, I/N_det
        self.valid_flux_ratio = images.sum(axis=0) / per_area
        self.illumination = self._mask.reshape(nn, p, nn, p).mean(axis=(1, 3))
        if self.valid_pixels is None:
            self.valid_pixels = (self.illumination >= self.valid_threshold - 1e-12) & (
                self.valid_flux_ratio >= self.flux_threshold
            )
        else:
            self.valid_pixels = np.asarray(self.valid_pixels, dtype=bool)
            if self.valid_pixels.shape != (nn, nn):
                raise ValueError(f"valid_pixels must have shape ({nn}, {nn})")
        if not self.valid_pixels.any():
            raise ValueError("no valid pixel: lower valid_threshold or flux_threshold")
        valid_flux = float(images[:, self.valid_pixels].sum(dtype=np.float64))
        self.outside_valid_fraction = 1.0 - valid_flux
        self._valid_norm = np.float32(1.0 / valid_flux)
        self.i0 = self._signal(self.flat_frame)
        log.info(
            "pyramid: N = %d, %d pupil px, FFT %d (%.2f samples per λ/D), R = %g λ/D, K = %d, "
            "%d valid pixels per image, %.2f %% of the light outside them",
            pyr.n_subapertures,
            npup,
            n,
            pyr.samples_per_lambda_over_d,
            pyr.modulation_lambda_over_d,
            self._modulation.n_points,
            self.n_sap,
            100 * self.outside_valid_fraction,
        )

    @property
    def n_sap(self) -> int:
        """N_sap of the noise formulas (paper Eq. 3, 9): valid pixels per pupil image.

        The paper's N_sap is the number of subapertures; for the pyramid it is taken as the
        number of valid pixel positions, i.e. the valid pixels of the four images / 4.
        """
        return int(self.valid_pixels.sum())

    @property
    def n_valid(self) -> int:
        """Valid detector pixels of the four images, the length of the signal, 4 N_sap."""
        return 4 * self.n_sap

    def source_points(
        self, positions: np.ndarray, weights: np.ndarray | None = None
    ) -> SourcePoints:
        """Precompute the tilts that put incoherent point sources at given focal positions.

        Parameters
        ----------
        positions : numpy.ndarray
            Positions (x, y) of the points on the pyramid, λ/D, shape (K, 2).
        weights : numpy.ndarray, optional
            Relative intensity of each point, shape (K,); None: equal weights 1/K.

        Returns
        -------
        SourcePoints
        """
        pyr = self.sensor
        n, npup = pyr.n_fft, pyr.n_pupil
        t = np.atleast_2d(np.asarray(positions, dtype=float)) * pyr.samples_per_lambda_over_d
        if t.shape[1] != 2:
            raise ValueError("positions must have shape (K, 2)")
        k = t.shape[0]
        w = np.full(k, 1.0 / k) if weights is None else np.asarray(weights, dtype=float)
        if w.shape != (k,):
            raise ValueError("weights must have one value per position")
        # the tilt e^{2iπ t (j − j_c) / n} moves the PSF by t focal samples
        jc = np.arange(npup) - (npup - 1) / 2
        ty_values, group = np.unique(np.round(t[:, 1], 9), return_inverse=True)
        return SourcePoints(
            tilt_x=np.exp(2j * np.pi * np.outer(t[:, 0], jc) / n).astype(np.complex64),
            tilt_y=np.exp(2j * np.pi * np.outer(ty_values, jc) / n).astype(np.complex64),
            group=group.ravel(),
            weights=w.astype(np.float32),
        )

    def pupil_field(self, phase: np.ndarray) -> np.ndarray:
        """Complex pupil field A e^{iφ} with the half-sample phasor, complex64 (n_pup, n_pup)."""
        ph = np.asarray(phase, dtype=np.float32)
        e = np.empty(ph.shape, dtype=np.complex64)
        e.real, e.imag = np.cos(ph), np.sin(ph)
        e *= self._field0
        return e

    def _buffer(self, shape: tuple[int, ...], buffers: dict | None = None) -> np.ndarray:
        buffers = self._buffers if buffers is None else buffers
        buf = buffers.get(shape)
        if buf is None:
            buf = buffers[shape] = np.empty(shape, dtype=np.complex64)
        return buf

    def _output_fields(
        self,
        e: np.ndarray,
        points: SourcePoints,
        buffers: dict | None = None,
        workers: int | None = None,
    ):
        """Yield (slice of points, output-plane fields) in batches, for a pupil field ``e``.

        The fields, complex64 (b, n_fft, n_fft), live in a reused buffer (of ``buffers``, the
        model's own by default): consume (or copy) each batch before asking for the next.
        ``workers``: threads of the FFTs (default: the model's).
        """
        pyr = self.sensor
        n, npup = pyr.n_fft, pyr.n_pupil
        w, face = (self.workers if workers is None else workers), self._face
        # y part, once per distinct t_y, on the n_pup pupil columns: (n_ty, n, n_pup)
        cy = self._buffer((points.tilt_y.shape[0], n, npup), buffers)
        np.multiply(e[None], points.tilt_y[:, :, None], out=cy[:, :npup])
        cy[:, npup:] = 0
        cy = scipy.fft.fft(cy, axis=1, workers=w, overwrite_x=True)
        cy *= face[None, :, None]
        cy = scipy.fft.ifft(cy, axis=1, workers=w, overwrite_x=True)
        # x part, for every point, batched along the contiguous axis (padded buffer reused)
        k_all = points.n_points
        xbuf = self._buffer((min(self.batch, k_all), n, n), buffers)
        for s0 in range(0, k_all, xbuf.shape[0]):
            idx = slice(s0, min(s0 + xbuf.shape[0], k_all))
            g = xbuf[: idx.stop - s0]
            g[:, :, npup:] = 0
            for i, k in enumerate(range(idx.start, idx.stop)):
                np.multiply(cy[points.group[k]], points.tilt_x[k], out=g[i, :, :npup])
            g = scipy.fft.fft(g, axis=2, workers=w, overwrite_x=True)
            g *= face
            g = scipy.fft.ifft(g, axis=2, workers=w, overwrite_x=True)
            yield idx, g

    @property
    def face(self) -> np.ndarray:
        """One axis of the separable pyramid mask with its centring phasors, complex64 (n_fft,):
        the output field is ifft(face · fft(e)) along each axis of the padded pupil field e, i.e.
        the circular convolution of e with h = ifft(face) ⊗ ifft(face)."""
        return self._face

    def to_detector(self, intensity: np.ndarray) -> np.ndarray:
        """Crop an output-plane intensity (n_fft, n_fft) to the pupil images and bin it to
        detector pixels, (2N, 2N) indexed [y, x]."""
        return self._to_detector(intensity)

    def _to_detector(self, intensity: np.ndarray) -> np.ndarray:
        """Crop the output grid to the pupil images and bin to detector pixels, (2N, 2N)."""
        nn, p = self.sensor.n_subapertures, self.sensor.pupil_samples
        if not self._full:
            intensity = intensity[np.ix_(self._rows, self._rows)]
        return intensity.reshape(2 * nn, p, 2 * nn, p).sum(axis=(1, 3))

    def incoherent_frame(self, e: np.ndarray, points: SourcePoints) -> np.ndarray:
        r"""Intensity of incoherent point sources seen through one pupil field, on the detector.

        Parameters
        ----------
        e : numpy.ndarray
            Pupil field (:meth:`pupil_field`), complex64 (n_pup, n_pup).
        points : SourcePoints
            Source positions and weights (:meth:`source_points`).

        Returns
        -------
        numpy.ndarray
            Σ_k w_k \|E_k\|² binned to the detector, float32 (2N, 2N), in units of the flux of one
            pupil pixel of amplitude 1 (multiply by the model's normalisation to get
            I / N_det, as :meth:`frame` does).
        """
        n = self.sensor.n_fft
        w = points.weights
        uniform = bool(np.all(w == w[0]))
        acc = np.zeros((n, 2 * n), dtype=np.float32)
        for idx, g in self._output_fields(e, points):
            v = g.view(np.float32)
            if uniform:
                acc += np.einsum("kij,kij->ij", v, v)
            else:
                acc += np.einsum("k,kij,kij->ij", w[idx], v, v)
        if uniform:
            acc *= w[0]
        return self._to_detector(acc[:, 0::2] + acc[:, 1::2])

    def _weighted_fields(self, e: np.ndarray) -> np.ndarray:
        """w_k E_k of every modulation point for a pupil field, complex64 (K, n_fft, n_fft)."""
        pts = self._modulation
        n = self.sensor.n_fft
        out = np.empty((pts.n_points, n, n), dtype=np.complex64)
        for idx, g in self._output_fields(e, pts):
            out[idx] = g * pts.weights[idx, None, None]
        return out

    @property
    def normalisation(self) -> float:
        """Factor from :meth:`incoherent_frame` units to I / N_det (one over the flux a flat
        wavefront from a point source puts on the detector)."""
        return self._norm

    def _raw_frame(self, phase: np.ndarray) -> np.ndarray:
        """Intensity averaged over the modulation, binned to the detector, float32 (2N, 2N), in
        units of the flux of one pupil pixel of amplitude 1."""
        return self.incoherent_frame(self.pupil_field(phase), self._modulation)

    def frame(self, phase: np.ndarray | None = None) -> np.ndarray:
        """Noiseless detector frame for a phase on the pupil grid.

        Parameters
        ----------
        phase : numpy.ndarray, optional
            Phase, rad, shape (n_pup, n_pup) indexed [y, x] (:attr:`Pyramid.pupil_grid`);
            values outside the pupil are ignored. None: a flat wavefront.

        Returns
        -------
        numpy.ndarray
            I / N_det, float32, shape (2N, 2N) indexed [y, x] (:func:`pupil_images` splits it);
            it sums to 1 for a flat wavefront.
        """
        npup = self.sensor.n_pupil
        if phase is None:
            phase = np.zeros((npup, npup), dtype=np.float32)
        phase = np.asarray(phase)
        if phase.shape != (npup, npup):
            raise ValueError(f"phase must have shape ({npup}, {npup}), got {phase.shape}")
        return self._raw_frame(phase) * np.float32(self._norm)

    def _signal(self, frame: np.ndarray) -> np.ndarray:
        """Valid pixels of a frame, renormalised: I / N_ph, float32 (…, 4 N_sap)."""
        return (
            pupil_images(frame)[..., self.valid_pixels].reshape(frame.shape[:-2] + (-1,))
            * self._valid_norm
        )

    def reduced_intensity(self, frame: np.ndarray) -> np.ndarray:
        """ΔI = I / N_ph − I0 on the valid pixels (paper Eq. 1).

        Parameters
        ----------
        frame : numpy.ndarray
            Frames from :meth:`frame` (I / N_det), shape (…, 2N, 2N).

        Returns
        -------
        numpy.ndarray
            float32, shape (…, 4 N_sap): the valid pixels of the four images (image order of
            :func:`pupil_images`, pixels row-major within an image), normalised so that I0 sums
            to 1 over them.
        """
        return self._signal(np.asarray(frame, dtype=np.float32)) - self.i0

    def signal(self, phase: np.ndarray | None = None) -> np.ndarray:
        """ΔI of a phase on the pupil grid (:meth:`frame` then :meth:`reduced_intensity`).

        Parameters
        ----------
        phase : numpy.ndarray, optional
            Phase, rad, shape (n_pup, n_pup).

        Returns
        -------
        numpy.ndarray
            float32, shape (4 N_sap,).
        """
        return self.reduced_intensity(self.frame(phase))

    def jacobian(
        self, mode_phases: np.ndarray, progress: bool = False, about: np.ndarray | None = None
    ) -> np.ndarray:
        """Exact linear response of the reduced intensity to each mode, at a flat wavefront or
        about a phase.

        With E_k the output field of modulation point k for the pupil field A e^{iφ} (φ =
        ``about``, 0 by default) and E'_k that of i ψ A e^{iφ} (the derivative of
        A e^{i(φ + ψ a)} at a = 0), the frame's derivative is Σ_k w_k 2 Re(E_k* E'_k): one
        propagation per mode instead of push-pull's two, and no difference of nearly equal
        float32 frames. About a residual φ it is the sensor's response there (its optical gains
        and cross-talk, :func:`lgswfs.loop.optical_gains.push_pull_matrix` without the O(a²)).

        Parameters
        ----------
        mode_phases : numpy.ndarray
            Mode phase maps at 1 rad RMS, rad, shape (n_modes, n_pup, n_pup).
        progress : bool
            Show a progress bar.
        about : numpy.ndarray, optional
            Phase about which to linearise, rad, (n_pup, n_pup); None: the flat wavefront (whose
            reference fields are kept for the next call).

        Returns
        -------
        numpy.ndarray
            D, ΔI per rad RMS, float64, shape (4 N_sap, n_modes).
        """
        if about is None:
            if self._reference_fields is None:
                # w_k E_k of the flat wavefront, kept for the next call (the pipeline calls
                # this in chunks of modes): K n_fft² × 8 bytes (170 MB at 40 m)
                self._reference_fields = self._weighted_fields(self._field0)
            base, reference = self._field0, self._reference_fields
        else:
            base = self.pupil_field(about)
            reference = self._weighted_fields(base)
        phases = np.asarray(mode_phases)
        D = np.empty((self.n_valid, phases.shape[0]))
        bar = tqdm(total=phases.shape[0], disable=not progress, desc="PWFS Jacobian")
        n_threads = max(1, min(self.workers, phases.shape[0]))
        fields = (base, reference)
        if n_threads == 1:
            self._jacobian_columns(phases, D, range(phases.shape[0]), fields, self._buffers, bar)
        else:
            # the modes are shared between threads, each with its own buffers and one-thread
            # FFTs: numpy and scipy.fft release the GIL, so the cores stay busy (threaded FFTs
            # of one field at a time leave most of a frame's work on one core)
            with ThreadPoolExecutor(max_workers=n_threads) as pool:
                jobs = [
                    pool.submit(
                        self._jacobian_columns,
                        phases,
                        D,
                        range(t, phases.shape[0], n_threads),
                        fields,
                        {},
                        bar,
                        1,
                    )
                    for t in range(n_threads)
                ]
                for job in jobs:
                    job.result()
        bar.close()
        return D

    def _jacobian_columns(
        self,
        phases: np.ndarray,
        D: np.ndarray,
        columns: Iterable[int],
        fields: tuple[np.ndarray, np.ndarray],
        buffers: dict,
        bar: tqdm,
        workers: int | None = None,
    ) -> None:
        """Fill the columns ``columns`` of D (:meth:`jacobian`) from the pupil field linearised
        about and its weighted output fields (``fields``), using ``buffers`` for the work
        arrays."""
        pts = self._modulation
        n = self.sensor.n_fft
        base, reference = fields
        ref = reference.view(np.float32)
        scale = np.float32(2 * self._norm * self._valid_norm)
        for i in columns:
            e1 = (1j * phases[i].astype(np.float32) * base).astype(np.complex64)
            acc = np.zeros((n, 2 * n), dtype=np.float32)
            for idx, g in self._output_fields(e1, pts, buffers, workers):
                acc += np.einsum("kij,kij->ij", ref[idx], g.view(np.float32))
            d = self._to_detector(acc[:, 0::2] + acc[:, 1::2])
            D[:, i] = pupil_images(d)[:, self.valid_pixels].ravel() * scale
            bar.update()

    def interaction_matrix(
        self,
        mode_phases: np.ndarray,
        amplitude: float = 0.01,
        progress: bool = False,
        method: str = "jacobian",
    ) -> np.ndarray:
        """Interaction matrix: exact linear response, or push-pull.

        Parameters
        ----------
        mode_phases : numpy.ndarray
            Mode phase maps at 1 rad RMS on the sensor's pupil grid, rad, shape
            (n_modes, n_pup, n_pup) (:func:`mode_phases`).
        amplitude : float
            Push amplitude a, rad RMS (push-pull only).
        progress : bool
            Show a progress bar.
        method : {"jacobian", "push_pull"}
            ``jacobian`` (:meth:`jacobian`, half the cost) or push-pull,
            D_i = (ΔI(+a φ_i) − ΔI(−a φ_i)) / (2a); they agree to O(a²).

        Returns
        -------
        numpy.ndarray
            D, ΔI per rad RMS, float64, shape (4 N_sap, n_modes).
        """
        if method == "jacobian":
            return self.jacobian(mode_phases, progress=progress)
        if method != "push_pull":
            raise ValueError(f"unknown method {method!r}: 'jacobian' or 'push_pull'")
        phases = np.asarray(mode_phases)
        D = np.empty((self.n_valid, phases.shape[0]))
        for i in tqdm(range(phases.shape[0]), disable=not progress, desc="PWFS push-pull"):
            ph = phases[i].astype(np.float32)
            plus = self.signal(amplitude * ph).astype(np.float64)
            minus = self.signal(-amplitude * ph).astype(np.float64)
            D[:, i] = (plus - minus) / (2 * amplitude)
        return D

    def noise_covariances(self) -> tuple[sp.csr_matrix, sp.csr_matrix]:
        """Covariances of the signal per unit noise (paper Eq. 9, 10 with G⁺ = D⁺).

        Returns
        -------
        ron_cov, photon_cov : scipy.sparse.csr_matrix
            Shape (4 N_sap, 4 N_sap): the identity (RON of 1 e⁻ with N_ph = 1) and diag(I0)
            (photon noise with N_ph = 1).
        """
        return (
            sp.identity(self.n_valid, format="csr"),
            sp.diags(self.i0.astype(np.float64), format="csr"),
        )

    def sensitivities(self, D: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """RON and photon-noise sensitivities per mode (paper Eq. 9, 10 with G⁺ = D⁺).

        The pyramid's measurement is the reduced intensity itself, so G⁺ = D⁺ (pseudo-inverse),
        ⟨nnᵀ⟩ = 𝟙 for RON and diag(I0) for photon noise, and N_sap = :attr:`n_sap` (valid pixels
        per pupil image).

        Parameters
        ----------
        D : numpy.ndarray
            Interaction matrix, shape (4 N_sap, n_modes) (:meth:`interaction_matrix`).

        Returns
        -------
        s_ron, s_gamma : numpy.ndarray
            Shape (n_modes,), dimensionless.
        """
        ron_cov, photon_cov = self.noise_covariances()
        return _sensitivity.sensitivities(
            _sensitivity.least_squares_reconstructor(D), ron_cov, photon_cov, self.n_sap
        )


def pyramid_model(
    sensor: Pyramid,
    valid_threshold: float = 0.5,
    flux_threshold: float = 0.1,
    valid_pixels: np.ndarray | None = None,
    batch: int = 4,
    workers: int = 1,
    source_positions: np.ndarray | None = None,
    source_weights: np.ndarray | None = None,
) -> PyramidModel:
    """Build the diffractive model of a pyramid sensor with a point source at infinity.

    Parameters
    ----------
    sensor : Pyramid
        Geometry and sampling.
    valid_threshold : float
        Valid pixels: at least this fraction of their area inside the pupil …
    flux_threshold : float
        … and a flat-wavefront flux ≥ this fraction of the flux the pupil sends through their
        area.
    valid_pixels : numpy.ndarray, optional
        Boolean (N, N): impose the valid pixel positions instead.
    batch : int
        Modulation points per batched FFT.
    workers : int
        Threads (scipy.fft, and the modes shared in :meth:`PyramidModel.jacobian`).
    source_positions, source_weights : numpy.ndarray, optional
        Point samples (λ/D, (K, 2)) and weights ((K,)) of an extended incoherent source seen by
        an unmodulated sensor, instead of the modulation ring (:class:`PyramidModel`).

    Returns
    -------
    PyramidModel
    """
    return PyramidModel(
        sensor,
        valid_threshold=valid_threshold,
        flux_threshold=flux_threshold,
        valid_pixels=valid_pixels,
        batch=batch,
        workers=workers,
        source_positions=source_positions,
        source_weights=source_weights,
    )


def mode_phases(
    basis: ModalBasis, sensor: Pyramid, modes: slice | np.ndarray = slice(None)
) -> np.ndarray:
    """Mode phase maps of a modal basis on the sensor's pupil grid.

    Parameters
    ----------
    basis : ModalBasis
        The basis (of a ``modes`` dataset: :func:`lgswfs.stages.common.modal_basis`), with the sensor's
        diameter and number of subapertures.
    sensor : Pyramid
        The sensor (its ``pupil_samples`` sets the sampling).
    modes : slice or index array
        Which modes.

    Returns
    -------
    numpy.ndarray
        Phase, rad (1 rad RMS per mode), shape (n_selected, n_pup, n_pup), indexed [mode, y, x].
    """
    if basis.n_subapertures != sensor.n_subapertures or not np.isclose(
        basis.diameter, sensor.diameter
    ):
        raise ValueError("the modes dataset is for another telescope or number of subapertures")
    return basis.maps(modes, sensor.pupil_samples)
