"""Diffractive Shack-Hartmann sensor with extended (LGS) spots.

Model (DESIGN §3.3). The pupil is sampled with ``pupil_samples`` points across each of the
N × N subapertures (pitch d = D/N). For each valid subaperture:

1. the far field of its complex amplitude is computed by a matrix Fourier transform on a focal
   grid of step Δθ = pixel / m, with m the smallest integer making Δθ ≤ λ/(2d) (Nyquist), so that
   detector pixels are exact blocks of m × m samples. The sampled pupil has a far field periodic
   in ``pupil_samples`` λ/d: the PSF is computed over one period (its wings beyond are folded in,
   as in any FFT model; raise ``pupil_samples`` to push the period out);
2. the PSF is embedded in a focal grid wide enough to hold the whole LGS spot (the grid is sized
   from the kernel's reach, so the circular convolution never wraps light into the field of
   view) and convolved with the subaperture's kernel (:mod:`lgswfs.lgs`, analytic transform);
3. the field of view (``n_pixels`` × ``n_pixels`` detector pixels) is cropped and integrated over
   pixels exactly (the pixel's transfer function is applied in Fourier space); the flux that falls
   outside it is reported per subaperture.

Images are normalised by the flux of the whole pupil (I / N_ph; they sum to one minus the cropped
flux). Detector positions in arcsec, origin at the subaperture's optical axis, x along the second
array axis. A phase tilt φ = 2π α x / λ moves the spot by +α along x (sign test in the tests).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.fft

from ..lgs.guide_star import LaserGuideStar
from ..optics.aperture import Aperture
from ..optics.pupil import PupilGrid
from ..units import FWHM_TO_SIGMA, RAD_TO_ARCSEC

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ShackHartmann:
    """Geometry and sampling of a Shack-Hartmann sensor.

    Parameters
    ----------
    diameter : float
        Telescope diameter, m.
    n_subapertures : int
        Subapertures across the pupil, N.
    pixel_scale_arcsec : float
        Detector pixel, arcsec.
    fov_arcsec : float
        Field of view of a subaperture, arcsec (rounded to a whole number of pixels).
    wavelength : float
        Sensing wavelength, m.
    pupil_samples : int
        Pupil samples across one subaperture.
    valid_threshold : float
        A subaperture is valid when at least this fraction of it is illuminated.
    aperture : Aperture, optional
        The telescope's aperture (default the disc of ``diameter``).
    square_pupil : bool
        A square pupil of side D that fills every subaperture (for single-subaperture studies).
    """

    diameter: float
    n_subapertures: int
    pixel_scale_arcsec: float
    fov_arcsec: float
    wavelength: float
    pupil_samples: int = 8
    valid_threshold: float = 0.5
    aperture: Aperture | None = None
    square_pupil: bool = False

    def __post_init__(self) -> None:
        if self.fov_arcsec < self.pixel_scale_arcsec:
            raise ValueError("the field of view is smaller than one pixel")

    @property
    def pitch(self) -> float:
        """Subaperture size d, m."""
        return self.diameter / self.n_subapertures

    @property
    def lambda_over_d_arcsec(self) -> float:
        """λ/d of a subaperture, arcsec."""
        return self.wavelength / self.pitch * RAD_TO_ARCSEC

    @property
    def n_pixels(self) -> int:
        """Detector pixels across a subaperture's field of view."""
        return max(int(round(self.fov_arcsec / self.pixel_scale_arcsec)), 1)

    @property
    def oversampling(self) -> int:
        """Focal samples per pixel m (Δθ = pixel / m ≤ λ/(2d))."""
        return int(np.ceil(self.pixel_scale_arcsec / (0.5 * self.lambda_over_d_arcsec) - 1e-9))

    @property
    def focal_step_arcsec(self) -> float:
        """Focal-plane sample Δθ, arcsec."""
        return self.pixel_scale_arcsec / self.oversampling

    @property
    def pupil_grid(self) -> PupilGrid:
        """Pupil sampling of the sensor (N · pupil_samples pixels across)."""
        return PupilGrid(self.diameter, self.n_subapertures * self.pupil_samples, self.aperture)

    def pixel_coordinates(self) -> np.ndarray:
        """Centres of the detector pixels of a subaperture, arcsec, shape (n_pixels,)."""
        return (np.arange(self.n_pixels) - (self.n_pixels - 1) / 2) * self.pixel_scale_arcsec

    def pupil_mask(self) -> np.ndarray:
        """Telescope pupil on the sensor's pupil grid, boolean (N p, N p)."""
        grid = self.pupil_grid
        if self.square_pupil:
            return np.ones((grid.n_pixels, grid.n_pixels), dtype=bool)
        return grid.mask()

    def _split(self, pupil_array: np.ndarray) -> np.ndarray:
        """(…, N p, N p) pupil array → (…, N², p, p) subaperture blocks (row-major, y outer)."""
        n, p = self.n_subapertures, self.pupil_samples
        a = pupil_array.reshape(pupil_array.shape[:-2] + (n, p, n, p))
        return np.moveaxis(a, -3, -2).reshape(pupil_array.shape[:-2] + (n * n, p, p))

    def illumination(self) -> np.ndarray:
        """Illuminated fraction of every subaperture, shape (N²,)."""
        return self._split(self.pupil_mask().astype(float)).mean(axis=(-1, -2))

    def valid(self) -> np.ndarray:
        """Boolean, shape (N²,): subapertures with illumination ≥ ``valid_threshold`` (read-only:
        computed once, since every frame's :meth:`subaperture_phases` asks for it)."""
        return self._valid

    @cached_property
    def _valid(self) -> np.ndarray:
        v = self.illumination() >= self.valid_threshold - 1e-12
        v.setflags(write=False)
        return v

    def subaperture_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Centres (x, y), m, of all N² subapertures (row-major, y outer)."""
        c = (np.arange(self.n_subapertures) + 0.5 - self.n_subapertures / 2) * self.pitch
        x, y = np.meshgrid(c, c, indexing="xy")
        return x.ravel(), y.ravel()

    def subaperture_phases(self, phase: np.ndarray) -> np.ndarray:
        """Cut a pupil phase (…, N p, N p) into the valid subapertures (…, n_valid, p, p)."""
        return self._split(np.asarray(phase))[..., self.valid(), :, :]


@dataclass
class SpotModel:
    r"""A Shack-Hartmann sensor with its guide star: computes noiseless detector images.

    Build it with :func:`spot_model`. The convolution with the kernel is done in Fourier space
    on the band of the subaperture OTF only (\|f\| ≤ d/λ; the image spectrum is zero beyond), with
    matrix Fourier transforms that go straight from the PSF samples to the spectrum and from the
    spectrum to the binned detector pixels of the field of view. Mathematically this is the
    circular convolution on a periodic focal grid of ``n_focal`` samples, sized so that nothing
    wraps into the field of view. With an LGS the band stops where the beam's Gaussian transfer
    function falls below ``band_tolerance`` (an image error of that order). Kernel transforms are
    cached when they fit in ``cache_limit_bytes``, otherwise recomputed per batch.
    """

    sensor: ShackHartmann
    lgs: LaserGuideStar | None
    n_focal: int
    psf_samples: int
    reach_arcsec: float
    batch: int = 512
    cache_limit_bytes: float = 2e9
    band_tolerance: float = 1e-8
    _kernel_cache: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        sh = self.sensor
        p, dth, nf, ns = sh.pupil_samples, sh.focal_step_arcsec, self.n_focal, self.psf_samples
        npx, m = sh.n_pixels, sh.oversampling
        x_pup = (np.arange(p) - (p - 1) / 2) * sh.pitch / p  # m, from the subaperture centre
        theta_psf = (np.arange(ns) - (ns - 1) / 2) * dth  # arcsec
        # E(θ) = Σ_x A(x) exp(−2iπ x θ / λ): (ns, p)
        self._mft = np.exp(
            -2j * np.pi * np.outer(theta_psf / RAD_TO_ARCSEC, x_pup) / sh.wavelength
        ).astype(np.complex64)
        amp = sh._split(sh.pupil_mask().astype(np.float32))[sh.valid()]
        self._amplitude = amp
        # spectral band: the OTF of a subaperture vanishes beyond d/λ; with an LGS the beam's
        # Gaussian transfer exp(−2π²σ²f²) falls below band_tolerance sooner
        df = 1.0 / (nf * dth)
        fmax = 1.0 / sh.lambda_over_d_arcsec
        if self.lgs is not None:
            sigma = self.lgs.beam_fwhm_arcsec * FWHM_TO_SIGMA
            fmax = min(fmax, np.sqrt(np.log(1.0 / self.band_tolerance) / (2 * np.pi**2 * sigma**2)))
        kmax = min(int(np.ceil(fmax / df)) + 1, (nf - 1) // 2)
        ky = np.arange(-kmax, kmax + 1)
        kx = np.arange(0, kmax + 1)
        fy, fx = ky * df, kx * df
        # forward: X(f) = Σ_i PSF(θ_i) e^{−2iπ f θ_i}
        self._fwd_y = np.exp(-2j * np.pi * np.outer(fy, theta_psf)).astype(np.complex64)
        self._fwd_x = np.exp(-2j * np.pi * np.outer(fx, theta_psf)).astype(np.complex64)
        # inverse of the periodic DFT (1/nf² and Hermitian weights of the half spectrum in x),
        # times the transfer function of a Δθ × Δθ box (each sample becomes the integral over its
        # cell), summed over the m × m cells of each detector pixel of the field of view: the
        # exact pixel integral of the band-limited image
        theta_fov = (np.arange(npx * m) - (npx * m - 1) / 2) * dth
        bin_ = np.kron(np.eye(npx), np.ones((1, m)))  # (npx, npx m)
        box_y, box_x = np.sinc(fy * dth), np.sinc(fx * dth)
        inv_y = bin_ @ (np.exp(2j * np.pi * np.outer(theta_fov, fy)) * box_y) / nf
        wx = np.where(kx == 0, 1.0, 2.0)
        inv_x = bin_ @ (np.exp(2j * np.pi * np.outer(theta_fov, fx)) * wx * box_x) / nf
        self._inv_y, self._inv_x = inv_y.astype(np.complex64), inv_x.astype(np.complex64)
        self._fy, self._fx = np.meshgrid(fy, fx, indexing="ij")
        # normalise: a flat wavefront gives PSFs summing to 1 over the pupil
        self._psf_norm = np.float32(1.0)
        self._psf_norm = np.float32(1.0 / self._psf(np.zeros_like(amp)).sum())
        xs, ys = sh.subaperture_centres()
        v = sh.valid()
        self.centres = (xs[v], ys[v])
        self._fwd_x_split = (
            np.ascontiguousarray(self._fwd_x.real.T),
            np.ascontiguousarray(self._fwd_x.imag.T),
        )
        if self.lgs is not None and v.sum() * self._fx.size * 8 <= self.cache_limit_bytes:
            k = self.lgs.kernel_transform(self._fx, self._fy, *self.centres)
            self._kernel_cache = np.ascontiguousarray(k.transpose(1, 0, 2))

    @property
    def n_valid(self) -> int:
        """Number of valid subapertures."""
        return int(self._amplitude.shape[0])

    def _psf(self, phases: np.ndarray, sl: slice = slice(None)) -> np.ndarray:
        """Normalised |MFT(A e^{iφ})|², shape (n, psf_samples, psf_samples), float32."""
        field_ = self._amplitude[sl] * np.exp(1j * np.asarray(phases, dtype=np.float32))
        e = self._mft @ field_ @ self._mft.T
        return (e.real**2 + e.imag**2) * self._psf_norm

    def _kernels(self, sl: slice) -> np.ndarray | None:
        """Kernel transforms of a batch, laid out (n_fy, batch, n_fx)."""
        if self.lgs is None:
            return None
        if self._kernel_cache is not None:
            return self._kernel_cache[:, sl]
        xs, ys = self.centres
        k = self.lgs.kernel_transform(self._fx, self._fy, xs[sl], ys[sl])
        return k.transpose(1, 0, 2)

    def images(
        self,
        subaperture_phases: np.ndarray | None = None,
        return_cropped: bool = False,
        shift_arcsec: tuple[float, float] | None = None,
    ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Noiseless detector images of the valid subapertures.

        Parameters
        ----------
        subaperture_phases : numpy.ndarray, optional
            Phase, rad, shape (n_valid, p, p) (:meth:`ShackHartmann.subaperture_phases`);
            None for a flat wavefront.
        return_cropped : bool
            Also return the fraction of each subaperture's light outside its field of view.
        shift_arcsec : (float, float), optional
            Move every image by (α_x, α_y) arcsec, as a tilt of that many arcsec does, by the
            shift theorem on the image's spectrum. Unlike a tilt phase it does not alias beyond
            pupil_samples λ/(2d) (the period of the sampled PSF); the light it moves further than
            the model's reach wraps around the focal grid (build the model with
            :func:`spot_model`'s ``margin_arcsec`` ≥ the largest shift).

        Returns
        -------
        images : numpy.ndarray
            I / N_ph, float32, shape (n_valid, n_pixels, n_pixels), indexed [subaperture, y, x].
        cropped : numpy.ndarray
            Shape (n_valid,), if ``return_cropped``.
        """
        n, npx = self.n_valid, self.sensor.n_pixels
        if subaperture_phases is None:
            subaperture_phases = np.zeros(self._amplitude.shape, dtype=np.float32)
        out = np.empty((n, npx, npx), dtype=np.float32)
        cropped = np.empty(n)
        ny, nx = self._fwd_y.shape[0], self._fwd_x.shape[0]
        fx_re, fx_im = self._fwd_x_split
        for s in range(0, n, self.batch):
            sl = slice(s, min(s + self.batch, n))
            psf = self._psf(subaperture_phases[sl], sl)
            b, ns = psf.shape[0], psf.shape[1]
            # Every step is one large GEMM; spectra are laid out (n_fy, batch, n_fx).
            flat = psf.reshape(b * ns, ns)
            t = np.empty((b * ns, nx), dtype=np.complex64)
            t.real, t.imag = flat @ fx_re, flat @ fx_im  # real PSF: two real GEMMs along x
            t = t.reshape(b, ns, nx).transpose(1, 0, 2).reshape(ns, b * nx)
            spec = (self._fwd_y @ t).reshape(ny, b, nx)
            total = spec[ny // 2, :, 0].real.copy()
            k = self._kernels(sl)
            if k is not None:
                spec *= k
            if shift_arcsec is not None:
                sx, sy = shift_arcsec
                ramp = np.exp(-2j * np.pi * (self._fx * sx + self._fy * sy))  # (n_fy, n_fx)
                spec *= ramp.astype(np.complex64)[:, None, :]
            u = (self._inv_y @ spec.reshape(ny, b * nx)).reshape(npx * b, nx)
            img = (u @ self._inv_x.T).real.reshape(npx, b, npx).transpose(1, 0, 2)
            out[sl] = img
            cropped[sl] = 1.0 - img.sum(axis=(1, 2)) / np.where(total > 0, total, 1.0)
        if return_cropped:
            return out, cropped
        return out


def spot_model(
    sensor: ShackHartmann,
    lgs: LaserGuideStar | None = None,
    batch: int = 512,
    margin_arcsec: float = 0.0,
) -> SpotModel:
    """Build the image model of ``sensor`` with an LGS (None: a point source at infinity).

    The focal grid holds the field of view plus the reach of the widest spot (kernel extent +
    3σ of the beam + half the PSF period) plus ``margin_arcsec`` (room for images moved by
    ``SpotModel.images(shift_arcsec=…)``) so that the FFT convolution cannot wrap light into the
    field of view.
    """
    dth = sensor.focal_step_arcsec
    m, npx = sensor.oversampling, sensor.n_pixels
    psf_n = int(np.floor(sensor.pupil_samples * sensor.lambda_over_d_arcsec / dth))
    fov = npx * sensor.pixel_scale_arcsec
    reach = psf_n * dth / 2
    if lgs is not None:
        xs, ys = sensor.subaperture_centres()
        v = sensor.valid()
        rho, _ = lgs.baselines(xs[v], ys[v])
        ell = np.abs(lgs.offsets_arcsec_per_m).max()
        reach += rho.max() * ell + 3 * lgs.beam_fwhm_arcsec * FWHM_TO_SIGMA
    size = max(fov / 2 + reach + margin_arcsec, fov, psf_n * dth) / dth
    nf = scipy.fft.next_fast_len(int(np.ceil(size)) + 2)
    if (nf - npx * m) % 2:
        nf += 1
    if (nf - psf_n) % 2:
        psf_n -= 1
    log.info(
        "SH spot model: %d px of %.3g″ (m = %d, Δθ = %.3g″), PSF %d samples, focal grid %d "
        "(%.1f″), spot reach %.1f″",
        npx,
        sensor.pixel_scale_arcsec,
        m,
        dth,
        psf_n,
        nf,
        nf * dth,
        reach,
    )
    return SpotModel(sensor, lgs, n_focal=nf, psf_samples=psf_n, reach_arcsec=reach, batch=batch)


def detector_frame(
    expected_photons: np.ndarray, ron_electrons: float, rng: np.random.Generator
) -> np.ndarray:
    """A noisy detector frame: Poisson photon noise on the expected counts plus Gaussian RON.

    Parameters
    ----------
    expected_photons : numpy.ndarray
        Expected photo-electrons per pixel, any shape.
    ron_electrons : float
        Read-out noise σ, e⁻/pixel/frame.
    rng : numpy.random.Generator
        Random generator (seeded from the config).

    Returns
    -------
    numpy.ndarray
        Electrons per pixel (float), same shape.
    """
    frame = rng.poisson(np.clip(expected_photons, 0, None)).astype(np.float64)
    if ron_electrons > 0:
        frame += rng.normal(0.0, ron_electrons, size=frame.shape)
    return frame
