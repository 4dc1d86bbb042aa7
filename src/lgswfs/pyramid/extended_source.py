r"""Exact diffractive pyramid with an extended incoherent source: the mutual-intensity sum.

The frame of an incoherent source is linear in its mutual intensity in the pupil. Write the
pyramid of :class:`lgswfs.pyramid.diffractive.PyramidModel` as a circular convolution in the pupil plane,
E_out = h ⊛ e (e the padded pupil field with its phasors, h = ifft(face) ⊗ ifft(face), the
transform of the separable mask, :attr:`PyramidModel.face`). A source made of incoherent points
p with weights w_p, each adding its own pupil phase ψ_p, gives

    I(x) = Σ_p w_p \|(h ⊛ e e^{iψ_p})(x)\|² = Σ_Δ (g_Δ ⊛ f_Δ)(x),
    g_Δ(u) = h(u) h*(u + Δ),   f_Δ(x′) = e(x′) e*(x′ − Δ) J(x′, x′ − Δ),
    J(x′, x″) = Σ_p w_p e^{i(ψ_p(x′) − ψ_p(x″))},

Δ running over the offsets of the pupil grid (an exact rewriting of the sum over points: no
approximation but the truncation of Δ below). For the 3D LGS (DESIGN §3.2, the phases of
:func:`lgswfs.pyramid.reference.slice_phase`), a point is a slice h (weight w_h) and a beam offset β
(a Gaussian of σ rad per axis), ψ = −(k/2) g_h \|r − r_L\|² + k β·(r − r_L), g_h = 1/h − 1/h_ref,
k = 2π/λ, so that

    J(x′, x′ − Δ) = C(Δ) Σ_h w_h exp(−i k g_h [(x′ − r_L)·Δ − \|Δ\|²/2]),
    C(Δ) = exp(−k² σ² \|Δ\|² / 2)   (the beam's coherence factor).

C falls off within the beam's coherence length (λ/θ ≈ 12 cm for a 1″ beam at 589 nm): the sum
keeps the offsets with C(Δ) ≥ ``tolerance`` (\|Δ\| ≤ √(2 ln(1/tol)) / (kσ); every neglected term has
\|J\| < tol), a few tens to a few hundred. The slice factor is separable in x′ and y′ (an outer
product per slice), so J on the pupil is one complex matrix product (n_pup × n_h)(n_h × n_pup)
per offset.

Cost. g_Δ is separable, g_Δ = g¹_{Δx} ⊗ g¹_{Δy}, so its transform is the product of two 1D
transforms, stored as (2R + 1) × n_fft numbers, and the FFT along y commutes with the x factor:

    Î = Σ_{Δy} ĝ¹_{Δy}(k_y) FFT_y[ Σ_{Δx} ĝ¹_{Δx}(k_x) FFT_x f_Δ ].

A frame is one x-FFT of the n_pup rows of f_Δ per offset, one y-FFT per distinct Δy, and one
inverse 2D FFT. f_{−Δ}(x′) = f_Δ(x′ + Δ)* makes the terms of Δ and −Δ complex conjugates, so
only the half plane (Δy > 0, or Δy = 0 and Δx ≥ 0) is summed and I = 2 Re(·), the Δ = 0 term
weighted ½. The exact Jacobian of the frame to a phase mode ψ_i at a flat wavefront is the same
sum with f_Δ replaced by i(ψ_i(x′) − ψ_i(x′ − Δ)) f_Δ(x′): one x-FFT per offset per mode.

Validity. It is the model of :func:`lgswfs.pyramid.reference.reference_frame` (same pyramid, same
pupil grid, same slices), with the beam a continuous Gaussian instead of the reference's grid of
samples truncated at 4σ. What limits it is the pupil grid, which must resolve the slices' defocus
(their light spreads over ±D\|1/h − 1/h_ref\| in the focal plane, and the focal field holds
±n_pup/2 λ/D): :func:`required_pupil_samples` finds the smallest grid. The brute-force sum over
point sources is cheaper when the source is small (coherence length ≳ the pupil):
:func:`choose_method` compares the two costs.
"""

from __future__ import annotations

import logging
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import scipy.fft
from tqdm.auto import tqdm

from ..lgs.guide_star import LaserGuideStar
from ..optics.aperture import Aperture
from ..units import FWHM_TO_SIGMA, RAD_TO_ARCSEC
from .diffractive import Pyramid, PyramidModel, pupil_images, pyramid_model
from .reference import beam_grid, source_extent

log = logging.getLogger(__name__)

STORE_FIELDS_BYTES = 4e9
"""Largest memory the stored flat-wavefront f_Δ may take by default (0.5 GB at 8 m, 13 GB at
16 m)."""

DEFAULT_TOLERANCE = 1e-4
r"""Smallest beam coherence factor C(Δ) kept in the sum (\|Δ\| ≤ 0.195 m for a 1″ beam at 589 nm)."""


def coherence_radius(beam_fwhm_arcsec: float, wavelength: float, tolerance: float) -> float:
    r"""Offset \|Δ\| at which the beam's coherence factor C(Δ) = exp(−k²σ²\|Δ\|²/2) falls to ``tolerance``.

    Parameters
    ----------
    beam_fwhm_arcsec : float
        FWHM of the Gaussian beam, arcsec.
    wavelength : float
        λ, m.
    tolerance : float
        C at the radius, in (0, 1).

    Returns
    -------
    float
        Radius, m.
    """
    if not 0 < tolerance < 1:
        raise ValueError("tolerance must be in (0, 1)")
    sigma = beam_fwhm_arcsec * FWHM_TO_SIGMA / RAD_TO_ARCSEC
    k = 2 * np.pi / wavelength
    return float(np.sqrt(2 * np.log(1 / tolerance)) / (k * sigma))


@dataclass(frozen=True)
class Offsets:
    """Pupil-plane offsets Δ of the mutual-intensity sum (half plane).

    Attributes
    ----------
    dx, dy : numpy.ndarray
        Δ in pupil samples, int (n_offsets,), sorted by dy then dx; dy ≥ 0, dx ≥ 0 where dy = 0.
    weight : numpy.ndarray
        ½ C(0) for Δ = 0, C(Δ) otherwise (the beam coherence factor), float (n_offsets,).
    """

    dx: np.ndarray
    dy: np.ndarray
    weight: np.ndarray

    @property
    def n(self) -> int:
        """Number of offsets in the half plane."""
        return int(self.dx.size)

    @property
    def radius(self) -> int:
        r"""Largest \|Δx\|, \|Δy\|, pupil samples."""
        return int(max(np.abs(self.dx).max(), self.dy.max()))


def offsets(
    pixel_size: float, beam_fwhm_arcsec: float, wavelength: float, tolerance: float
) -> Offsets:
    """The half-plane offsets with C(Δ) ≥ ``tolerance`` on a pupil grid of ``pixel_size`` (m)."""
    sigma = beam_fwhm_arcsec * FWHM_TO_SIGMA / RAD_TO_ARCSEC
    k = 2 * np.pi / wavelength
    r = coherence_radius(beam_fwhm_arcsec, wavelength, tolerance) / pixel_size
    m = int(np.floor(r + 1e-9))
    a, b = np.meshgrid(np.arange(-m, m + 1), np.arange(0, m + 1))
    a, b = a.ravel(), b.ravel()
    keep = (a**2 + b**2 <= r**2 + 1e-9) & ((b > 0) | (a >= 0))
    a, b = a[keep], b[keep]
    order = np.lexsort((a, b))
    a, b = a[order], b[order]
    c = np.exp(-0.5 * (k * sigma * pixel_size) ** 2 * (a**2 + b**2).astype(float))
    c[(a == 0) & (b == 0)] *= 0.5
    return Offsets(a, b, c)


@dataclass
class ExtendedSourcePyramid:
    """Frames and exact Jacobian of an unmodulated pyramid with the 3D LGS (or any source of
    :class:`~lgswfs.lgs.guide_star.LaserGuideStar`), by the mutual-intensity sum of the module docstring.

    Build with :func:`extended_source_pyramid`.

    Parameters
    ----------
    model : PyramidModel
        Diffractive unmodulated pyramid (its grid, mask, valid pixels and normalisation).
    lgs : LaserGuideStar
        The source: slices, weights, launcher, beam FWHM; h_ref is its focus.
    tolerance : float
        Smallest coherence factor C(Δ) kept.
    batch : int
        Offsets per batched x-FFT (memory: batch × n_pup × n_fft × 8 bytes).
    workers : int
        Threads: the offsets are shared between them (see :meth:`_accumulate`).
    store_fields : bool
        Keep the flat-wavefront f_Δ of every offset for :meth:`jacobian` (n_offsets × n_pup² × 8
        bytes; 0.6 GB for the 8 m LGS); otherwise they are recomputed for every mode.

    Attributes
    ----------
    offsets : Offsets
        The offsets summed.
    i0_frame : numpy.ndarray
        Flat-wavefront frame, I / N_det (a point source would sum to 1), (2N, 2N).
    i0 : numpy.ndarray
        I0 on the valid pixels, normalised to sum 1, (4 N_sap,) (order of
        :meth:`PyramidModel.reduced_intensity`).
    valid_flux : float
        Share of the flat-wavefront frame in the valid pixels.
    """

    model: PyramidModel
    lgs: LaserGuideStar
    tolerance: float = DEFAULT_TOLERANCE
    batch: int = 8
    workers: int = 1
    store_fields: bool = True
    offsets: Offsets = field(init=False)
    i0_frame: np.ndarray = field(init=False, repr=False)
    i0: np.ndarray = field(init=False, repr=False)
    valid_flux: float = field(init=False)

    def __post_init__(self) -> None:
        pyr = self.model.sensor
        if pyr.modulation_lambda_over_d != 0:
            raise ValueError("the extended-source pyramid needs an unmodulated Pyramid")
        n, npup = pyr.n_fft, pyr.n_pupil
        dxp = pyr.pupil_grid.pixel_size
        self.offsets = offsets(dxp, self.lgs.beam_fwhm_arcsec, pyr.wavelength, self.tolerance)
        r = self.offsets.radius
        if r >= npup // 2:
            raise ValueError(
                f"the coherence radius ({r} pupil samples) reaches half the pupil: the source is "
                "too small for the mutual-intensity sum, use the point-source sum (choose_method)"
            )
        # transforms of the separable factors g¹_d(u) = h(u) h*(u + d), d = −r … r
        h1 = scipy.fft.ifft(self.model.face.astype(np.complex128))
        d = np.arange(-r, r + 1)
        g1 = h1[None, :] * np.conj(np.stack([np.roll(h1, -int(s)) for s in d]))
        self._g1 = scipy.fft.fft(g1, axis=1).astype(np.complex64)  # (2r + 1, n)
        # slice factors: exp(−i k g_h X Δx) along x (columns), the same along y (rows)
        k = 2 * np.pi / pyr.wavelength
        g = 1.0 / self.lgs.altitudes - 1.0 / self.lgs.h_ref
        w = self.lgs.weights
        keep = w > 0
        self._g, self._w = g[keep], w[keep]
        self._round = is_round(self.lgs)
        c = pyr.pupil_grid.coordinates
        X = c - self.lgs.launch_position[0]
        Y = c - self.lgs.launch_position[1]
        phase_x = -k * self._g[None, :, None] * X[None, None, :] * (d[:, None, None] * dxp)
        phase_y = -k * self._g[None, :, None] * Y[None, None, :] * (d[:, None, None] * dxp)
        self._ax = np.exp(1j * phase_x).astype(np.complex64)  # (2r + 1, n_h, n_pup)
        self._by = np.exp(1j * phase_y).astype(np.complex64)
        self._k = k
        self._dxp = dxp
        self._fields: np.ndarray | None = None
        log.info(
            "extended-source pyramid: %d pupil samples, FFT %d, %d offsets (|Δ| ≤ %.3f m), "
            "%d slices",
            npup,
            n,
            self.offsets.n,
            r * dxp,
            self._g.size,
        )
        e0 = self.model.pupil_field(np.zeros((npup, npup), dtype=np.float32))
        if self.store_fields:
            self._fields = np.zeros((self.offsets.n, npup, npup), dtype=np.complex64)
            for i in range(self.offsets.n):
                self._field(e0, i, self._fields[i])
        self.i0_frame = self.frame()
        v = self.model.valid_pixels
        valid = pupil_images(self.i0_frame)[:, v].ravel()
        self.valid_flux = float(valid.sum() / self.i0_frame.sum())
        self._valid_norm = 1.0 / float(valid.sum())
        self.i0 = valid * self._valid_norm

    @property
    def stores_fields(self) -> bool:
        """Whether the flat-wavefront f_Δ are kept (``store_fields``)."""
        return self._fields is not None

    # -- the pieces of the sum -------------------------------------------------------------
    def _windows(self, i: int) -> tuple[slice, slice, slice, slice]:
        """(rows, cols) of x′ and of x′ − Δ where both lie on the pupil grid, for offset i."""
        npup = self.model.sensor.n_pupil
        a, b = int(self.offsets.dx[i]), int(self.offsets.dy[i])
        rows, rows0 = slice(b, npup), slice(0, npup - b)
        if a >= 0:
            cols, cols0 = slice(a, npup), slice(0, npup - a)
        else:
            cols, cols0 = slice(0, npup + a), slice(-a, npup)
        return rows, cols, rows0, cols0

    def _mutual(self, i: int, rows: slice, cols: slice) -> np.ndarray | complex:
        """Slice factor Σ_h w_h exp(−i k g_h [(x′ − r_L)·Δ − |Δ|²/2]) on a window, (rows, cols)."""
        if self._round:
            return 1.0
        r = self.offsets.radius
        a, b = int(self.offsets.dx[i]), int(self.offsets.dy[i])
        d2 = (a * a + b * b) * self._dxp**2
        c = (self._w * np.exp(0.5j * self._k * self._g * d2)).astype(np.complex64)
        A = self._ax[a + r][:, cols] * c[:, None]  # (n_h, n_cols)
        B = self._by[b + r][:, rows]  # (n_h, n_rows)
        return B.T @ A

    def _field(self, e: np.ndarray, i: int, out: np.ndarray) -> None:
        """Write f_Δ × weight of offset i into ``out`` (n_pup, n_pup), on its window only."""
        rows, cols, rows0, cols0 = self._windows(i)
        f = out[rows, cols]
        np.multiply(e[rows, cols], np.conj(e[rows0, cols0]), out=f)
        f *= self._mutual(i, rows, cols)
        f *= np.float32(self.offsets.weight[i])

    def _accumulate(self, write_field) -> np.ndarray:
        """2 Re of the half-plane sum Σ_Δ g_Δ ⊛ f_Δ, on the output grid, float64 (n_fft, n_fft).

        ``write_field(i, out)`` writes f_Δ of offset i (× its weight) into the zeroed
        (n_pup, n_pup) array ``out``, on the window where x′ and x′ − Δ are both on the grid.
        With ``workers`` > 1 the distinct Δy are shared between as many threads (numpy and
        scipy.fft release the GIL), each summing its own part of Î."""
        n = self.model.sensor.n_fft
        dy = self.offsets.dy
        values, counts = np.unique(dy, return_counts=True)
        parts: list[list[int]] = [[] for _ in range(max(1, self.workers))]
        load = np.zeros(len(parts))
        for b, c in sorted(zip(values.tolist(), counts.tolist(), strict=True), key=lambda t: -t[1]):
            k = int(np.argmin(load))  # longest first onto the least loaded thread
            parts[k].append(b)
            load[k] += c
        if len(parts) == 1:
            acc = self._accumulate_rows(write_field, parts[0])
        else:
            with ThreadPoolExecutor(max_workers=len(parts)) as pool:
                accs = list(pool.map(lambda p: self._accumulate_rows(write_field, p), parts))
            acc = accs[0]
            for other in accs[1:]:
                acc += other
        out = scipy.fft.ifft2(acc, workers=self.workers, overwrite_x=True)
        return 2.0 * out.real.astype(np.float64, copy=False)[:n, :n]

    def _accumulate_rows(self, write_field, dy_values: list[int]) -> np.ndarray:
        """Î of the offsets whose Δy is in ``dy_values``, complex64 (n_fft, n_fft)."""
        pyr = self.model.sensor
        n, npup = pyr.n_fft, pyr.n_pupil
        r = self.offsets.radius
        acc = np.zeros((n, n), dtype=np.complex64)
        buf = np.empty((self.batch, npup, n), dtype=np.complex64)
        T = np.empty((n, n), dtype=np.complex64)
        dy = self.offsets.dy
        for b in dy_values:
            idx = np.nonzero(dy == b)[0]
            T[npup:] = 0
            rows = T[:npup]
            rows.fill(0)
            for s0 in range(0, idx.size, self.batch):
                chunk = idx[s0 : s0 + self.batch]
                F = buf[: chunk.size]
                F.fill(0)
                for j, i in enumerate(chunk):
                    write_field(int(i), F[j, :, :npup])
                F = scipy.fft.fft(F, axis=2, workers=1, overwrite_x=True)
                F *= self._g1[self.offsets.dx[chunk] + r][:, None, :]
                rows += F.sum(axis=0)
            G = scipy.fft.fft(T, axis=0, workers=1, overwrite_x=True)
            G *= self._g1[b + r][:, None]
            acc += G
        return acc

    # -- public API ------------------------------------------------------------------------
    def frame(self, phase: np.ndarray | None = None) -> np.ndarray:
        """Noiseless detector frame of the source through a wavefront.

        Parameters
        ----------
        phase : numpy.ndarray, optional
            Phase, rad, (n_pup, n_pup) indexed [y, x] on the sensor's pupil grid; None: flat.

        Returns
        -------
        numpy.ndarray
            I / N_det (normalised as :meth:`PyramidModel.frame` and
            :func:`~lgswfs.pyramid.reference.reference_frame`: a point source through a flat
            wavefront sums to 1), float64 (2N, 2N) indexed [y, x].
        """
        npup = self.model.sensor.n_pupil
        fields = self._fields
        if phase is None and fields is not None:

            def copy(i: int, out: np.ndarray) -> None:
                rows, cols, _, _ = self._windows(i)
                out[rows, cols] = fields[i][rows, cols]

            return self._detector(self._accumulate(copy))
        ph = np.zeros((npup, npup)) if phase is None else np.asarray(phase)
        if ph.shape != (npup, npup):
            raise ValueError(f"phase must have shape ({npup}, {npup}), got {ph.shape}")
        if fields is None:
            e = self.model.pupil_field(ph)
            return self._detector(self._accumulate(lambda i, out: self._field(e, i, out)))
        # f_Δ = f_Δ(flat) · u(x′) u*(x′ − Δ), u = e^{iφ}: no slice factor to recompute
        u = np.exp(1j * ph.astype(np.float32)).astype(np.complex64)
        uc = np.conj(u)

        def field_of(i: int, out: np.ndarray) -> None:
            rows, cols, rows0, cols0 = self._windows(i)
            f = out[rows, cols]
            np.multiply(u[rows, cols], uc[rows0, cols0], out=f)
            f *= fields[i][rows, cols]

        return self._detector(self._accumulate(field_of))

    def _detector(self, intensity: np.ndarray) -> np.ndarray:
        return self.model.to_detector(intensity) * self.model.normalisation

    def signal(self, frame: np.ndarray) -> np.ndarray:
        """Reduced intensity ΔI = I / N_ph − I0 on the valid pixels (N_ph: the flat-wavefront
        flux of the valid pixels, frozen), (4 N_sap,)."""
        v = self.model.valid_pixels
        return pupil_images(frame)[:, v].ravel() * self._valid_norm - self.i0

    def jacobian(self, mode_phases: np.ndarray, progress: bool = False) -> np.ndarray:
        """Exact linear response of ΔI to each mode at a flat wavefront.

        Parameters
        ----------
        mode_phases : numpy.ndarray
            Phase maps at 1 rad RMS, rad, (n_modes, n_pup, n_pup).
        progress : bool
            Progress bar over the modes.

        Returns
        -------
        numpy.ndarray
            D, ΔI per rad RMS, float64 (4 N_sap, n_modes).
        """
        npup = self.model.sensor.n_pupil
        phases = np.asarray(mode_phases)
        e0 = None
        if self._fields is None:
            e0 = self.model.pupil_field(np.zeros((npup, npup), dtype=np.float32))
        v = self.model.valid_pixels
        D = np.empty((4 * int(v.sum()), phases.shape[0]))
        for m in tqdm(range(phases.shape[0]), disable=not progress, desc="PWFS LGS Jacobian"):
            psi = phases[m].astype(np.float32)

            def dfield(i: int, out: np.ndarray, psi=psi) -> None:
                rows, cols, rows0, cols0 = self._windows(i)
                if self._fields is not None:
                    out[rows, cols] = self._fields[i][rows, cols]
                else:
                    self._field(e0, i, out)
                out[rows, cols] *= 1j * (psi[rows, cols] - psi[rows0, cols0])

            d = self._detector(self._accumulate(dfield))
            D[:, m] = pupil_images(d)[:, v].ravel() * self._valid_norm
        return D


def required_pupil_samples(
    diameter: float,
    n_subapertures: int,
    wavelength: float,
    lgs: LaserGuideStar,
    margin_lambda_over_d: float = 2.0,
    extent_sigma: float = 4.0,
    minimum: int = 4,
) -> int:
    """Smallest pupil samples per detector pixel whose focal field holds the source.

    The farthest light (the slices' perspective offsets from the farthest pupil point plus
    ``extent_sigma`` σ of the beam, :func:`lgswfs.pyramid.reference.source_extent`) must lie within
    ±(n_pup/2 − margin) λ/D of the apex; n_pup = N × samples even.

    Returns
    -------
    int
        Pupil samples per detector pixel (≥ ``minimum``).
    """
    lod_arcsec = wavelength / diameter * RAD_TO_ARCSEC
    sigma = lgs.beam_fwhm_arcsec * FWHM_TO_SIGMA / lod_arcsec
    beam = beam_grid(sigma, step_lambda_over_d=max(sigma / 4, 0.5), extent_sigma=extent_sigma)
    for ps in range(minimum, 400):
        if (n_subapertures * ps) % 2:
            continue
        pyr = Pyramid(diameter, n_subapertures, wavelength, 0.0, pupil_samples=ps)
        ex, ey = source_extent(pyr, lgs, beam)
        if max(ex, ey) <= pyr.n_pupil / 2 - margin_lambda_over_d:
            return ps
    raise ValueError("the source does not fit in any pupil sampling below 400 samples per pixel")


def extended_source_pyramid(
    diameter: float,
    n_subapertures: int,
    wavelength: float,
    lgs: LaserGuideStar,
    pupil_samples: int | None = None,
    padding: float = 2.0,
    valid_pixels: np.ndarray | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    workers: int = 1,
    store_fields: bool | None = None,
    aperture: Aperture | None = None,
) -> ExtendedSourcePyramid:
    """Build the exact extended-source pyramid for an LGS.

    Parameters
    ----------
    diameter, wavelength : float
        D and λ, m.
    n_subapertures : int
        Detector pixels across each pupil image, N.
    lgs : LaserGuideStar
        The source.
    pupil_samples : int, optional
        Pupil samples per pixel; default :func:`required_pupil_samples`.
    padding : float
        Focal samples per λ/D (:class:`~lgswfs.pyramid.diffractive.Pyramid`; 2: the pupil images touch).
    valid_pixels : numpy.ndarray, optional
        Boolean (N, N) valid pixel positions (e.g. those of the local model).
    tolerance : float
        Smallest coherence factor kept.
    workers : int
        scipy.fft threads.
    store_fields : bool, optional
        See :class:`ExtendedSourcePyramid`; None: when they take less than
        :data:`STORE_FIELDS_BYTES`.
    aperture : Aperture, optional
        The telescope's aperture (default the disc).
    """
    ps = pupil_samples or required_pupil_samples(diameter, n_subapertures, wavelength, lgs)
    pyr = Pyramid(
        diameter,
        n_subapertures,
        wavelength,
        0.0,
        pupil_samples=ps,
        padding=padding,
        aperture=aperture,
    )
    model = pyramid_model(pyr, valid_pixels=valid_pixels, workers=workers)
    if store_fields is None:
        n_off = offsets(pyr.pupil_grid.pixel_size, lgs.beam_fwhm_arcsec, wavelength, tolerance).n
        store_fields = n_off * pyr.n_pupil**2 * 8 <= STORE_FIELDS_BYTES
    return ExtendedSourcePyramid(
        model, lgs, tolerance=tolerance, workers=workers, store_fields=store_fields
    )


def is_round(lgs: LaserGuideStar) -> bool:
    """True when the source has no depth (every slice at h_ref): a round Gaussian spot."""
    g = 1.0 / np.asarray(lgs.altitudes) - 1.0 / lgs.h_ref
    return bool(np.all(np.abs(g[np.asarray(lgs.weights) > 0]) < 1e-15))


def round_source_points(
    sensor: Pyramid,
    fwhm_arcsec: float,
    step_lambda_over_d: float = 0.5,
    extent_sigma: float = 4.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Point samples of a round Gaussian source for the brute-force sum.

    The grid of :func:`lgswfs.pyramid.reference.beam_grid`: steps of ``step_lambda_over_d`` (the frame
    of a point source is band-limited to D/λ in its position, so the Gaussian-weighted sum
    converges once the step is below λ/D), truncated at ``extent_sigma`` σ.

    Returns
    -------
    positions, weights : numpy.ndarray
        (K, 2) in λ/D (x, y) and (K,) summing to 1.
    """
    lod_arcsec = sensor.wavelength / sensor.diameter * RAD_TO_ARCSEC
    beam = beam_grid(fwhm_arcsec * FWHM_TO_SIGMA / lod_arcsec, step_lambda_over_d, extent_sigma)
    return beam.points()


def point_sum_pyramid(
    sensor: Pyramid,
    fwhm_arcsec: float,
    valid_pixels: np.ndarray | None = None,
    workers: int = 1,
    batch: int = 16,
) -> PyramidModel:
    """The brute-force diffractive pyramid for a round Gaussian source: a
    :class:`~lgswfs.pyramid.diffractive.PyramidModel` whose incoherent points are the source's samples
    (:func:`round_source_points`); its ``jacobian`` is exact for that sum."""
    pos, w = round_source_points(sensor, fwhm_arcsec)
    return pyramid_model(
        sensor,
        valid_pixels=valid_pixels,
        batch=batch,
        workers=workers,
        source_positions=pos,
        source_weights=w,
    )


def method_costs(
    sensor: Pyramid, lgs: LaserGuideStar, tolerance: float = DEFAULT_TOLERANCE
) -> dict[str, float]:
    """Relative cost of one frame (or one Jacobian column) by each exact method.

    In units of one length-n_fft 1D FFT over n_fft rows (one "pass" of an n_fft² 2D FFT):
    ``mutual_intensity`` ≈ n_offsets × n_pup / n_fft (one x-FFT of the n_pup rows of every f_Δ;
    the y-FFTs, one per distinct Δy, are added); ``point_sum`` ≈ 2 × n_points (an x pass there
    and back per point) — only for a round source (an elongated one needs a propagation per
    slice and beam sample, n_slices × more). Offsets beyond half the pupil make the
    mutual-intensity sum unusable (cost ∞).
    """
    n, npup = sensor.n_fft, sensor.n_pupil
    off = offsets(sensor.pupil_grid.pixel_size, lgs.beam_fwhm_arcsec, sensor.wavelength, tolerance)
    mi = np.inf
    if off.radius < npup // 2:
        mi = off.n * npup / n + 2 * (off.radius + 1)
    pos, _ = round_source_points(sensor, lgs.beam_fwhm_arcsec)
    n_slices = int(np.count_nonzero(lgs.weights))
    ps = 2.0 * pos.shape[0] * (1 if is_round(lgs) else n_slices)
    return {"mutual_intensity": float(mi), "point_sum": float(ps)}


def choose_method(
    sensor: Pyramid, lgs: LaserGuideStar, tolerance: float = DEFAULT_TOLERANCE
) -> str:
    """The cheaper exact method for a source: ``mutual_intensity`` or ``point_sum`` (round
    sources only: the point sum of an elongated LGS is :func:`lgswfs.pyramid.reference.reference_frame`,
    which has no exact Jacobian here)."""
    c = method_costs(sensor, lgs, tolerance)
    if not is_round(lgs) and np.isfinite(c["mutual_intensity"]):
        return "mutual_intensity"
    return min(c, key=c.get)
