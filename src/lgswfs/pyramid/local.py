"""Local (geometric) model of a pyramid WFS with an extended or modulated source (DESIGN §3.4).

Each pupil pixel k (at r_k) sees its own image of the source, S_k(α), shifted by its local tilt
t_k = λ/(2π) ⟨∇φ⟩_k; the light it sends to pupil image q is the fraction of S_k(α − t_k) that falls
on face q of the pyramid (the quadrant (s_x α_x > 0, s_y α_y > 0), s = ±1). Light from different
pupil pixels is assumed not to interfere — true when the source's coherence length λ/θ is well below
the pupil pixel (for a 1″ LGS at 589 nm, 12 cm against 50 cm), which the convergence study against
the diffractive reference must check.

Sources are sums of isotropic Gaussians (centre c_j, width σ, weight w_j), so the face fractions
are analytic: P_q = Σ_j w_j Φ(s_x (c_xj + t_x)/σ) Φ(s_y (c_yj + t_y)/σ), with Φ the normal CDF.

- LGS: the slices of :mod:`lgswfs.lgs` seen from r_k (the perspective offset (r_L − r_k)(1/h −
  1/h_ref) contains the slices' defocus across the pupil), σ = the beam's;
- modulated point source: K points on a circle of R λ/D, σ ≈ 0.45 λ/D (the PSF core); for
  R ≫ σ the tilt gain is the geometric 1/(πR) of a modulated pyramid.

The measurement is the reduced intensity (paper Eq. 1): the four intensities of every valid pupil
pixel, normalised by the flux of the pupil, minus their flat-wavefront values I0; order
[face, pixel] with faces (−,−), (+,−), (−,+), (+,+) in (x, y) (the order of
:func:`lgswfs.pyramid.diffractive.pupil_images`). Its response is linear in the tilts
by construction here (the Jacobian is analytic), so D = J · G · F · M2C with G the mean-gradient
operator of :func:`lgswfs.shack_hartmann.calibration.gradient_operator`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.special import ndtr

from ..estimation.sensitivity import diagonal_blocks
from ..lgs.guide_star import LaserGuideStar
from ..optics.aperture import Aperture
from ..shack_hartmann.calibration import gradient_operator
from ..shack_hartmann.diffractive import ShackHartmann
from ..units import FWHM_TO_SIGMA, RAD_TO_ARCSEC

FACES = np.array(
    [(-1, -1), (1, -1), (-1, 1), (1, 1)]
)  # (s_x, s_y), as lgswfs.pyramid.diffractive.pupil_images


@dataclass(frozen=True)
class GaussianSource:
    """A source made of isotropic Gaussians as seen from each pupil pixel.

    Attributes
    ----------
    centres : numpy.ndarray
        Centres, arcsec, shape (n_pixels, n_components, 2) (x, y).
    weights : numpy.ndarray
        Weights summing to 1, shape (n_components,).
    sigma_arcsec : float
        Width σ of every component, arcsec.
    """

    centres: np.ndarray
    weights: np.ndarray
    sigma_arcsec: float


def lgs_source(lgs: LaserGuideStar, x: np.ndarray, y: np.ndarray) -> GaussianSource:
    """The LGS seen from pupil points (x, y) (m): its slices with the beam's width."""
    rho, psi = lgs.baselines(x, y)
    off = rho[:, None] * lgs.offsets_arcsec_per_m[None, :]
    centres = np.stack([off * np.cos(psi)[:, None], off * np.sin(psi)[:, None]], axis=-1)
    return GaussianSource(centres, lgs.weights, lgs.beam_fwhm_arcsec * FWHM_TO_SIGMA)


def modulated_source(
    n_pixels: int,
    radius_lambda_over_d: float,
    n_points: int,
    lambda_over_d_arcsec: float,
    psf_sigma_lambda_over_d: float = 0.45,
) -> GaussianSource:
    """A point source modulated on a circle, the same for every pupil pixel."""
    theta = 2 * np.pi * (np.arange(n_points) + 0.5) / n_points
    r = radius_lambda_over_d * lambda_over_d_arcsec
    ring = np.stack([r * np.cos(theta), r * np.sin(theta)], axis=-1)
    return GaussianSource(
        np.broadcast_to(ring, (n_pixels, n_points, 2)),
        np.full(n_points, 1.0 / n_points),
        psf_sigma_lambda_over_d * lambda_over_d_arcsec,
    )


@dataclass
class LocalPyramid:
    """Local model of a pyramid with ``n_subapertures`` × ``n_subapertures`` pixels per pupil
    image, sensing a phase given on the pupil grid of ``geometry`` (its subapertures are the
    pupil pixels).

    Build with :func:`local_pyramid`.
    """

    geometry: ShackHartmann
    source: GaussianSource
    flux: np.ndarray  # share of the valid pixels' light in each of them, (n_valid,), sums to 1
    photon_fraction: float = 1.0  # share of the pupil's light that falls in the valid pixels

    @property
    def n_valid(self) -> int:
        """Valid pupil pixels per pupil image."""
        return int(self.flux.size)

    def intensities(self, tilts_arcsec: np.ndarray | None = None) -> np.ndarray:
        """Face intensities I/N_ph, shape (4, n_valid), for local tilts (n_valid, 2) arcsec."""
        c = self.source.centres
        if tilts_arcsec is not None:
            c = c + np.asarray(tilts_arcsec)[:, None, :]
        u = c / self.source.sigma_arcsec
        out = np.empty((4, self.n_valid))
        for q, (sx, sy) in enumerate(FACES):
            out[q] = (ndtr(sx * u[..., 0]) * ndtr(sy * u[..., 1])) @ self.source.weights
        return out * self.flux

    def reference(self) -> np.ndarray:
        """I0 (flat wavefront), shape (4, n_valid); sums to 1."""
        return self.intensities()

    def tilt_jacobian(self) -> sp.csr_matrix:
        """∂(I/N_ph)/∂t at t = 0: shape (4 n_valid, 2 n_valid) (per arcsec), slopes ordered x of
        every pixel then y (as :func:`lgswfs.shack_hartmann.calibration.gradient_operator`)."""
        u = self.source.centres / self.source.sigma_arcsec
        pdf = np.exp(-0.5 * u**2) / np.sqrt(2 * np.pi) / self.source.sigma_arcsec
        n = self.n_valid
        k = np.arange(n)
        rows, cols, vals = [], [], []
        for q, (sx, sy) in enumerate(FACES):
            dx = (sx * pdf[..., 0] * ndtr(sy * u[..., 1])) @ self.source.weights * self.flux
            dy = (ndtr(sx * u[..., 0]) * sy * pdf[..., 1]) @ self.source.weights * self.flux
            rows += [q * n + k, q * n + k]
            cols += [k, k + n]
            vals += [dx, dy]
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
            shape=(4 * n, 2 * n),
        )

    def jacobian_blocks(self) -> np.ndarray:
        """The tilt Jacobian of :meth:`tilt_jacobian` pixel by pixel: J_k[q, a] = ∂(I_q/N_ph)/∂t_a
        of pixel k, per arcsec, shape (n_valid, 4, 2) (faces in the order of :data:`FACES`)."""
        J = self.tilt_jacobian().tocsr()
        n = self.n_valid
        k = np.arange(n)
        out = np.empty((n, 4, 2))
        for q in range(4):
            out[:, q, 0] = J[q * n + k, k].A1
            out[:, q, 1] = J[q * n + k, k + n].A1
        return out

    def score_covariances(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-pixel 2 × 2 covariances of the score s_k = J_kᵀ ΔI_k (the right-hand side of the
        least-squares normal equations of the pixel's local tilt from its four intensities), per
        arcsec²: for RON (Σ_RON = 1 e⁻, N_ph = 1) J_kᵀ J_k, which is also the pixel's
        information on its tilt; for photon noise (N_ph = 1) J_kᵀ diag(I0_k) J_k
        (:func:`score_covariances`).

        Returns
        -------
        ron, photon : numpy.ndarray
            Shape (n_valid, 2, 2) each.
        """
        return score_covariances(self.jacobian_blocks(), self.reference())

    def slopes_coefficients(self) -> np.ndarray:
        """Linear slopes of every pupil pixel from the face intensities, in arcsec.

        s_x = g_x (I_+x − I_−x) / T, s_y = g_y (I_+y − I_−y) / T, with T the pixel's flat-wavefront
        total (frozen, as the SH's WCoG denominator) and g the gains making the response to the
        pixel's own tilt unitary.

        Returns
        -------
        numpy.ndarray
            Shape (2, 4, n_valid): coefficient of face q's intensity in the x (0) and y (1)
            slope of each pixel, arcsec (:func:`slopes_matrix` makes the sparse operator).
        """
        total = self.reference().sum(axis=0)
        c = np.stack([FACES[:, 0][:, None] / total, FACES[:, 1][:, None] / total])
        response = (slopes_matrix(c) @ self.tilt_jacobian()).diagonal()
        return c * (1.0 / response).reshape(2, 1, -1)

    def slopes_operator(self) -> sp.csr_matrix:
        """The slopes of :meth:`slopes_coefficients` as a sparse operator, shape
        (2 n_valid, 4 n_valid), x-slopes then y-slopes."""
        return slopes_matrix(self.slopes_coefficients())

    def slope_covariances(self) -> tuple[np.ndarray, np.ndarray]:
        """Per-pixel 2 × 2 covariances of the slopes (arcsec²) for read-out noise (Σ_RON = 1 e⁻,
        N_ph = 1: multiply by Σ_RON²/N_ph²) and photon noise (N_ph = 1: divide by N_ph), the
        pyramid's counterpart of :func:`lgswfs.shack_hartmann.centroiding.covariance_blocks`.

        Returns
        -------
        ron, photon : numpy.ndarray
            Shape (n_valid, 2, 2) each.
        """
        S = self.slopes_operator()
        ron = diagonal_blocks(S @ S.T)
        photon = diagonal_blocks(S @ sp.diags(self.reference().ravel()) @ S.T)
        return ron, photon

    def phase_operator(self) -> sp.csr_matrix:
        """Linear map from a pupil phase (rad, on the geometry's grid, C order) to the reduced
        intensity (4 n_valid): J · G."""
        return (self.tilt_jacobian() @ gradient_operator(self.geometry)).tocsr()


def slopes_matrix(coefficients: np.ndarray) -> sp.csr_matrix:
    """Sparse slopes operator (2 n, 4 n) from per-pixel coefficients (2, 4, n): row a·n + k holds
    coefficient [a, q, k] at column q·n + k (reduced intensities ordered face by face)."""
    _, n_faces, n = coefficients.shape
    k = np.arange(n)
    rows = np.repeat(np.arange(2 * n).reshape(2, 1, n), n_faces, axis=1)
    cols = np.broadcast_to(np.arange(n_faces)[:, None] * n + k, (2, n_faces, n))
    return sp.csr_matrix(
        (coefficients.ravel(), (rows.ravel(), cols.ravel())), shape=(2 * n, n_faces * n)
    )


def score_covariances(jacobian: np.ndarray, i0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Covariances of the per-pixel scores J_kᵀ ΔI_k for RON (𝟙: J_kᵀJ_k) and photon noise
    (diag(I0): J_kᵀ diag(I0_k) J_k).

    Parameters
    ----------
    jacobian : numpy.ndarray
        J_k, reduced intensity per arcsec, shape (n, 4, 2) (:meth:`LocalPyramid.jacobian_blocks`).
    i0 : numpy.ndarray
        Flat-wavefront intensities per photon, shape (4, n).

    Returns
    -------
    ron, photon : numpy.ndarray
        Shape (n, 2, 2), arcsec⁻².
    """
    J = np.asarray(jacobian, dtype=float)
    ron = np.einsum("kqa,kqb->kab", J, J)
    photon = np.einsum("kqa,qk,kqb->kab", J, np.asarray(i0, dtype=float), J)
    return ron, photon


def tilt_estimator(jacobian: np.ndarray) -> np.ndarray:
    """Least-squares local tilt of every pixel from its four intensities, (J_kᵀJ_k)⁻¹J_kᵀ, as
    slopes coefficients (2, 4, n) in arcsec (:func:`slopes_matrix` makes the operator).

    For an interaction matrix of the local model, D = J T with T the local tilts of the modes
    (arcsec per rad RMS, (2n, n_modes)), ``slopes_matrix(tilt_estimator(J)) @ D`` recovers T
    exactly.
    """
    J = np.asarray(jacobian, dtype=float)
    pinv = np.linalg.solve(np.einsum("kqa,kqb->kab", J, J), np.swapaxes(J, 1, 2))  # (n, 2, 4)
    return np.transpose(pinv, (1, 2, 0))


def local_tilts(D: np.ndarray, jacobian: np.ndarray, rtol: float = 1e-6) -> np.ndarray:
    """T, the local tilts of the modes (arcsec per rad RMS, (2 n, n_modes)), from an interaction
    matrix D = J T of the local model (any column scaling included: a corrected model's T c)
    and its tilt Jacobian J (n, 4, 2), by :func:`tilt_estimator`.

    Raises
    ------
    ValueError
        If D is not of that form to ``rtol`` (an exact diffractive model's D).
    """
    J = np.asarray(jacobian, dtype=float)
    T = np.asarray(slopes_matrix(tilt_estimator(J)) @ D)
    n = J.shape[0]
    back = np.einsum("kqa,akm->qkm", J, T.reshape(2, n, -1)).reshape(D.shape)
    err = float(np.linalg.norm(back - D) / np.linalg.norm(D))
    if err > rtol:
        raise ValueError(
            f"the interaction matrix is not J T of the local model (relative residual {err:.2g})"
        )
    return T


def local_pyramid(
    diameter: float,
    n_subapertures: int,
    wavelength: float,
    source: str | LaserGuideStar,
    modulation_lambda_over_d: float = 4.0,
    n_modulation_points: int = 64,
    pupil_samples: int = 4,
    valid_threshold: float = 0.5,
    aperture: Aperture | None = None,
) -> LocalPyramid:
    """Build the local pyramid model.

    Parameters
    ----------
    diameter : float
        Telescope diameter, m.
    n_subapertures : int
        Pupil pixels across each pupil image.
    wavelength : float
        Sensing wavelength, m.
    source : "ngs" or LaserGuideStar
        A modulated point source, or the LGS.
    modulation_lambda_over_d, n_modulation_points : float, int
        Modulation of the point source (ignored for the LGS).
    pupil_samples : int
        Phase samples across a pupil pixel (for the mean gradient).
    valid_threshold : float
        Illuminated fraction for a valid pupil pixel.
    aperture : Aperture, optional
        The telescope's aperture (default the disc): the pixels' illumination, hence which are
        valid, their share of the light and their mean gradients.
    """
    geometry = ShackHartmann(
        diameter, n_subapertures, 1.0, 1.0, wavelength, pupil_samples, valid_threshold, aperture
    )
    ill_all = geometry.illumination()
    ill = ill_all[geometry.valid()]
    flux = ill / ill.sum()
    x, y = geometry.subaperture_centres()
    v = geometry.valid()
    if isinstance(source, LaserGuideStar):
        src = lgs_source(source, x[v], y[v])
    elif source == "ngs":
        lod = wavelength / diameter * RAD_TO_ARCSEC
        src = modulated_source(int(v.sum()), modulation_lambda_over_d, n_modulation_points, lod)
    else:
        raise ValueError(f"unknown source {source!r}")
    return LocalPyramid(geometry, src, flux, float(ill.sum() / ill_all.sum()))
