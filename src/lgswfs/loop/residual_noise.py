"""The noise of a loop's measurement about the residual the loop runs at, before the controller
(issue 21): what each estimator's noise becomes when the images are the residual's rather than
the flat wavefront's, to second order for the per-frame WCoG.

The noise model's covariance C = (σ_RON/N)² C_RON + C_γ/N of a measurement is given as factors
L (L Lᵀ = C_RON, C_γ), as :class:`~lgswfs.loop.end_to_end.InjectedNoiseSensor` takes them; a
mode's noise is diag(R C Rᵀ) for the loop's reconstructor R (rad², per frame).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ..shack_hartmann.centroiding import frozen_variance, per_frame_variance
from .end_to_end import ClosedLoop, LoopSensor, ShackHartmannSensor


def _modal_diagonal(reconstructor: np.ndarray, covariance: sp.spmatrix) -> np.ndarray:
    """diag(R C Rᵀ), rad², (n_controlled,)."""
    return np.einsum("ij,ij->i", (covariance @ reconstructor.T).T, reconstructor)


def modal_variances(reconstructor: np.ndarray, factors: tuple) -> tuple[np.ndarray, np.ndarray]:
    """diag(R C Rᵀ) per controlled mode for C = L Lᵀ of the RON and photon factors
    ``factors[:2]``, rad² (RON = 1 e⁻, N = 1; photon noise, N = 1)."""
    return tuple(_modal_diagonal(reconstructor, L @ L.T) for L in factors[:2])


def sh_slope_variances(
    base: ShackHartmannSensor, snapshots: np.ndarray, n_photons: float, ron: float
) -> dict[str, np.ndarray]:
    """Per-slope noise variance (arcsec², (n_sub, 2)) of the SH estimators about the loop's
    residuals: the frozen M on the residuals' mean image, and the per-frame WCoG to second
    order (:func:`per_frame_variance`) with the residual slopes."""
    sh = base.model.sensor
    frames = [base.model.images(sh.subaperture_phases(e)).astype(np.float64) for e in snapshots]
    images = np.mean(frames, axis=0)
    cent = base.centroider
    out = {"frozen": frozen_variance(cent, images, n_photons, ron)}
    if base.weights is None:  # the matched filter is linear in the frame: frozen is full
        out["full"] = out["frozen"]
        return out
    n = cent.n_subapertures
    # the noiseless per-frame slopes of those images (what base.measure returns without noise)
    s0 = np.array(
        [cent.slopes_nonlinear(f, base.weights, base.reference, invalid=0.0) for f in frames]
    )  # (n_snap, 2 n_sub)
    s0 = np.stack([s0[:, :n], s0[:, n:]], axis=2)  # (n_snap, n_sub, 2)
    out["full"] = per_frame_variance(
        cent, base.weights, base.reference, n_photons, ron, images, s0.mean(0), (s0**2).mean(0)
    )
    return out


def predicted_mode_noise(
    loop: ClosedLoop,
    base: LoopSensor,
    factors: tuple,
    snapshots: np.ndarray,
    n_photons: float,
    ron: float,
) -> dict[str, np.ndarray]:
    """Per-mode noise variance (rad², (n_controlled,)) of each variant's measurement about the
    loop's residuals, before the controller: ``injected`` the model's covariance; ``frozen`` the
    linear estimator on the residuals' mean image (its photon noise); ``full`` the per-frame
    WCoG to second order (SH), or as ``frozen`` for a linear estimator (the pyramid's reduced
    intensity, the matched filter)."""
    L_ron, L_ph, fraction = factors
    n = n_photons * fraction
    R = loop.reconstructor
    model = (ron / n) ** 2 * (L_ron @ L_ron.T) + (L_ph @ L_ph.T) / n
    out = {"injected": _modal_diagonal(R, model)}
    if isinstance(base, ShackHartmannSensor):
        var = sh_slope_variances(base, snapshots, n, ron)
        ref = model.diagonal()  # the model's slope variances, x of every subaperture then y
        for name in ("frozen", "full"):
            d = np.sqrt(np.concatenate([var[name][:, 0], var[name][:, 1]]) / ref)
            out[name] = _modal_diagonal(R, sp.diags(d) @ model @ sp.diags(d))
        return out
    i0 = L_ph.diagonal() ** 2
    mean = i0 + np.mean([base.measure(e, None, 0.0, None) for e in snapshots], axis=0)
    v = np.clip(mean, 0.0, None) / n + (ron / n) ** 2 * (L_ron @ L_ron.T).diagonal()
    out["frozen"] = out["full"] = _modal_diagonal(R, sp.diags(v))
    return out
