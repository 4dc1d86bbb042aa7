"""Stage ``estimators`` (beyond the paper, issue 14): each sensor with the LGS at its best linear
estimator, and the Cramér-Rao bound of its pixels.

Per system (a telescope with a SH and a pyramid design), model SR curves as in
:mod:`lgswfs.stages.predictions` (fit + alias, δ, the same photometry and controlled modes) for

- ``sh_wcog``: the paper's SH, weighted centre of gravity;
- ``sh_matched_filter``: the same sensor with the matched filter of its design flux
  (``centroiding: matched_filter``, :mod:`lgswfs.matched_filter`);
- ``sh_matched_filter_weighted``: its slopes reconstructed by least squares weighted by their
  noise at the design flux (the 2 × 2 covariance of each subaperture's slopes) instead of D⁺:
  the SH's counterpart of ``pwfs_weighted`` (elongation makes the subapertures' noise unequal, so
  D⁺ of even optimal slopes is not the best modal estimate);
- ``sh_crb``: the Cramér-Rao bound of its pixels in the tilt-only approximation, Tᵀ F(N) T with
  F the per-subaperture tilt information (:func:`lgswfs.matched_filter.tilt_information`) and T
  the matched filter's interaction matrix (its slopes have unit response to a pure tilt by
  construction, so its D is the local tilts of the modes);
- ``pwfs``: the pyramid's least squares on its reduced intensities (the paper);
- ``pwfs_weighted``: the least squares weighted by the pixels' noise at the matched filter's
  design flux (:func:`lgswfs.estimators.weighted_noise_sums`);
- ``pwfs_crb``: the Cramér-Rao bound of its pixels, (Dᵀ C(N)⁻¹ D)⁻¹
  (:func:`lgswfs.estimators.fisher_bound_sum`).

The linear estimators' noise is V_RON σ²/N² + V_γ/N at every magnitude; the bounds are not of
that form and are computed on a coarse grid (``bound_magnitudes`` and the design magnitude),
interpolated by a spline of their logarithm (0.2 % from the exact curve at a 1 mag step, for a
two-term curve: ``tests/test_estimators.py``). At the design magnitude, where each weighted estimator is the one the bound is
attained by, ``pwfs_weighted`` = ``pwfs_crb`` is checked, and ``sh_matched_filter_weighted`` ≥
``sh_crb`` (equal but for the part of the tilt's information the matched filter's flux
constraint gives up, which is zero unless the field crops the spots); the ratios are stored.

Also the centroiders' linear range: the tilt at which the noiseless diffractive response departs
10 % from linear, per subaperture and axis, for the WCoG (its per-frame denominator, as the
loops apply it) and the matched filter (linear in the pixels).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr
from tqdm.auto import tqdm

from ..centroiding import Centroider, covariance_blocks
from ..control import noise_propagation_factor
from ..estimators import (
    block_fisher_bound_sum,
    fisher_bound_sum,
    interpolate_log,
    jacobian_gram,
    pixel_variances,
    weighted_noise_sums,
)
from ..lgs import from_config as lgs_from_config
from ..lgs import launch_angles, with_launch_angle
from ..matched_filter import derivative_images, tilt_information
from ..performance import limiting_magnitudes, noise_variances, score_noise_sums
from ..photometry import photons
from ..pyramid_design import local_model
from ..pyramid_local import local_tilts
from ..sh_design import design_centroider, model_of
from ..sh_design import sensor as sh_sensor
from ..shack_hartmann import SpotModel, spot_model
from ..variables import variable
from .common import centroider_from_calibration, noise_sums

log = logging.getLogger(__name__)

ESTIMATORS = (
    "sh_wcog",
    "sh_matched_filter",
    "sh_matched_filter_weighted",
    "sh_crb",
    "pwfs",
    "pwfs_weighted",
    "pwfs_crb",
)
"""The estimators of a system, SH first."""

LINEARITY_TOLERANCE = 0.1
"""The response departs from linear when |s(α) − α| > 0.1 |α| (its small-signal slope is 1)."""


def linear_range(tilts: np.ndarray, response: np.ndarray) -> np.ndarray:
    """The first tilt at which |s(α) − α| exceeds :data:`LINEARITY_TOLERANCE` × α, by linear
    interpolation between samples; NaN if it never does over ``tilts``.

    Parameters
    ----------
    tilts : numpy.ndarray
        Increasing tilts α > 0, arcsec, (n_tilt,).
    response : numpy.ndarray
        Slopes s(α), arcsec, (..., n_tilt).

    Returns
    -------
    numpy.ndarray
        Shape ``response.shape[:-1]``, arcsec.
    """
    a = np.asarray(tilts, dtype=float)
    excess = np.abs(np.asarray(response, dtype=float) - a) - LINEARITY_TOLERANCE * a
    over = excess > 0
    first = np.argmax(over, axis=-1)
    found = over.any(axis=-1)
    k = np.clip(first, 1, a.size - 1)
    e0 = np.take_along_axis(excess, (k - 1)[..., None], -1)[..., 0]
    e1 = np.take_along_axis(excess, k[..., None], -1)[..., 0]
    t = np.where(e1 != e0, -e0 / np.where(e1 != e0, e1 - e0, 1.0), 0.0)
    out = a[k - 1] + t * (a[k] - a[k - 1])
    out = np.where(first == 0, a[0], out)
    return np.where(found, out, np.nan)


def responses(
    model: SpotModel,
    centroiders: Mapping[str, tuple[Centroider, np.ndarray | None]],
    reference: np.ndarray,
    tilts: np.ndarray,
    progress: bool = True,
) -> dict[str, np.ndarray]:
    """Noiseless slopes of each centroider for tilts along x and along y: the model's images
    moved by each tilt (:meth:`SpotModel.images` ``shift_arcsec``, exact for a pure tilt and
    free of the tilt phase's aliasing beyond pupil_samples λ/(2d); build ``model`` with a
    ``margin_arcsec`` of at least the largest tilt).

    Parameters
    ----------
    centroiders : mapping
        Name → (centroider, weights): weights for a WCoG (applied with its per-frame
        denominator, :meth:`Centroider.slopes_nonlinear`), None for a matched filter (M I).
    reference : numpy.ndarray
        I0/N_ph, (n_sub, n_pix, n_pix).

    Returns
    -------
    dict
        Name → slopes along the tilt's own axis, arcsec, (n_sub, 2, n_tilt).
    """
    n = model.n_valid
    out = {k: np.empty((n, 2, len(tilts))) for k in centroiders}
    steps = [(axis, j, a) for axis in (0, 1) for j, a in enumerate(tilts)]
    for axis, j, a in tqdm(steps, desc="linear range (tilts)", disable=not progress):
        img = model.images(shift_arcsec=(a, 0.0) if axis == 0 else (0.0, a)).astype(float)
        for name, (cent, weights) in centroiders.items():
            if weights is None:
                s = cent.slopes(img)
            else:
                s = cent.slopes_nonlinear(img, weights, reference)
            out[name][:, axis, j] = s[axis * n : (axis + 1) * n]
    return out


LTAO_ESTIMATORS = (
    "ltao_sh_matched_filter_weighted",
    "ltao_sh_crb",
    "ltao_pwfs",
    "ltao_pwfs_weighted",
    "ltao_pwfs_crb",
)
"""The estimators of the LTAO system (``n_lgs`` LGS around the pupil, the same turbulence)."""


def ltao(
    cfg: Mapping[str, Any],
    T_sh: np.ndarray,
    pwfs: xr.Dataset,
    design_photons: float,
    bound_photons: np.ndarray,
    progress: bool = True,
) -> tuple[dict[str, tuple[float, float, float]], np.ndarray, dict[str, Any]]:
    """The estimators of an asterism of ``cfg["n_lgs"]`` LGS, each sensor's pixels of every LGS
    used together (LTAO's approximation of :mod:`lgswfs.stages.ltao`: every LGS sees the same
    phase).

    - SH: each LGS's matched filter (its own spots), the slopes of all LGS combined by least
      squares weighted by their noise at the design flux (per subaperture Σ_i Σ_i⁻¹, scores
      Σ_i Σ_i⁻¹ t̂_i); the bound Tᵀ (Σ_i F_i(N)) T.
    - pyramid: least squares on all the LGS's intensities (``ltao_pwfs``: the LTAO stage's
      ``pwfs_ltao``), the same weighted by the pixels' noise at the design flux, and the bound
      Tᵀ (Σ_i Σ_q J_iqᵀ J_iq / c_iq(N)) T, with T the local tilts of the pyramid's D (which holds
      the measured correction of a ``local_corrected`` model).

    The first launcher is the configured one: with it alone the routes give the single sensors'
    values, which the caller checks.

    Returns
    -------
    sums : dict
        Estimator → (V_RON, V_γ, photon fraction) of the linear ones, and of the first
        launcher alone (keys ``first_*``).
    bounds : numpy.ndarray
        (2, n_bound): the SH and pyramid bounds at ``bound_photons``, rad².
    attrs : dict
        Launch angles.
    """
    mf_cfg, pw_cfg = cfg["matched_filter_config"], cfg["pyramid_config"]
    n_lgs = int(cfg["n_lgs"])
    ron = float(cfg["ron_electrons"])
    nd = float(design_photons)
    lgs_cfg = mf_cfg["lgs"]
    diameter = mf_cfg["telescope_config"]["diameter_m"]
    angles = launch_angles(lgs_cfg.get("launch", {}).get("position_angle_deg", -90.0), n_lgs)
    sensor = sh_sensor(mf_cfg)
    step = mf_cfg["matched_filter"]["derivative_arcsec"]
    T_pw = local_tilts(pwfs["interaction_matrix"].values, pwfs["tilt_jacobian"].values)
    fraction = float(pwfs.attrs["photon_fraction"])
    nb = len(bound_photons)
    acc: dict[str, np.ndarray] = {}
    out: dict[str, tuple[float, float, float]] = {}
    bounds = np.zeros((2, nb))

    def add(name: str, value: np.ndarray) -> None:
        acc[name] = acc.get(name, 0.0) + value

    for i, angle in enumerate(tqdm(angles, desc="LTAO launchers", disable=not progress)):
        lgs = lgs_from_config(with_launch_angle(lgs_cfg, angle), diameter)
        model = spot_model(sensor, lgs)
        ref = model.images().astype(float)
        gx, gy = derivative_images(model, step)
        cent = design_centroider(mf_cfg, model, ref, derivatives=(gx, gy))
        b_ron, b_ph = covariance_blocks(cent), covariance_blocks(cent, ref)
        W = np.linalg.inv(b_ron * (ron / nd) ** 2 + b_ph / nd)
        add("sh_w", W)
        add("sh_ron", W @ b_ron @ W)
        add("sh_ph", W @ b_ph @ W)
        add("sh_info", tilt_information(ref, gx, gy, np.asarray(bound_photons), ron))
        lp = local_model(pw_cfg, lgs)
        J, i0 = lp.jacobian_blocks(), lp.reference()
        cd = pixel_variances(i0, nd * fraction, ron)
        add("pw_ls", jacobian_gram(J, np.ones_like(i0)))
        add("pw_ls_ph", jacobian_gram(J, i0))
        add("pw_w", jacobian_gram(J, 1.0 / cd))
        add("pw_ron", jacobian_gram(J, 1.0 / cd**2))
        add("pw_ph", jacobian_gram(J, i0 / cd**2))
        add(
            "pw_info",
            np.stack(
                [
                    jacobian_gram(J, 1.0 / pixel_variances(i0, float(n) * fraction, ron))
                    for n in bound_photons
                ]
            ),
        )
        if i == 0:  # the configured launcher alone: the single sensors, to check the routes
            out["first_sh_matched_filter_weighted"] = (
                *score_noise_sums(T_sh, acc["sh_w"], acc["sh_ron"], acc["sh_ph"]),
                1.0,
            )
            out["first_pwfs_weighted"] = (
                *score_noise_sums(T_pw, acc["pw_w"], acc["pw_ron"], acc["pw_ph"]),
                fraction,
            )
    for j in tqdm(range(nb), desc="LTAO Cramer-Rao bounds", disable=not progress):
        bounds[0, j] = block_fisher_bound_sum(T_sh, acc["sh_info"][j])
        bounds[1, j] = block_fisher_bound_sum(T_pw, acc["pw_info"][j])
    out["ltao_sh_matched_filter_weighted"] = (
        *score_noise_sums(T_sh, acc["sh_w"], acc["sh_ron"], acc["sh_ph"]),
        1.0,
    )
    out["ltao_pwfs"] = (
        *score_noise_sums(T_pw, acc["pw_ls"], acc["pw_ls"], acc["pw_ls_ph"]),
        fraction,
    )
    out["ltao_pwfs_weighted"] = (
        *score_noise_sums(T_pw, acc["pw_w"], acc["pw_ron"], acc["pw_ph"]),
        fraction,
    )
    return out, bounds, {"ltao_launch_angles_deg": angles}


def curves(
    cfg: Mapping[str, Any],
    sh_wcog: Mapping[str, xr.Dataset],
    sh_mf: Mapping[str, xr.Dataset],
    pwfs: xr.Dataset,
    fit_alias_ds: xr.Dataset,
    progress: bool = True,
) -> xr.Dataset:
    """SR curves, limiting magnitudes and linear ranges of the estimators of one system.

    Parameters
    ----------
    cfg : mapping
        The system's slice (:func:`lgswfs.config.estimators_slice`): ``magnitudes``,
        ``bound_magnitudes``, ``limiting_fractions``, ``ron_electrons``, ``photometry``,
        ``loop``, ``diameter_m``, the two SH designs' slices (``shack_hartmann_config``,
        ``matched_filter_config``) and ``linear_range_tilts``.
    sh_wcog, sh_mf : mapping
        ``spots``, ``calibration`` and ``sensitivity`` datasets of the WCoG and of the matched
        filter design.
    pwfs : xarray.Dataset
        The pyramid's LGS sensitivity dataset.
    fit_alias_ds : xarray.Dataset
        A ``fit_alias`` dataset.
    """
    if sh_mf["calibration"].attrs.get("centroiding") != "matched_filter":
        raise ValueError(
            f"{cfg['matched_filter']}: its calibration is not a matched filter "
            f"(centroiding {sh_mf['calibration'].attrs.get('centroiding')!r})"
        )
    mags = np.asarray(cfg["magnitudes"], dtype=float)
    mf_attrs = sh_mf["calibration"].attrs
    design_mag = float(mf_attrs["design_magnitude"])
    design_ph = float(mf_attrs["design_photons"])
    # the design magnitude joins the bounds' grid: the identities below are checked there
    bmags = np.union1d(np.asarray(cfg["bound_magnitudes"], dtype=float), [design_mag])
    diameter = cfg["diameter_m"]
    n_ph, n_ph_b = (
        photons(cfg["photometry"], mags, diameter),
        photons(cfg["photometry"], bmags, diameter),
    )
    ron = float(cfg["ron_electrons"])
    lp = cfg["loop"]
    delta = noise_propagation_factor(lp["gain"], lp["delay_frames"], lp["noise_propagation"])
    fa = float(fit_alias_ds["fit_alias"])

    # the linear estimators: (V_RON, V_γ, photon fraction)
    sums: dict[str, tuple[float, float, float]] = {
        "sh_wcog": noise_sums("sh_lgs", sh_wcog),
        "sh_matched_filter": noise_sums("sh_lgs", sh_mf),
    }
    D_pw = pwfs["interaction_matrix"].values
    i0 = pwfs["reference_intensity"].values.ravel().astype(float)
    fraction = float(pwfs.attrs["photon_fraction"])
    # the paper's least squares whatever the design's estimator
    sums["pwfs"] = (*weighted_noise_sums(D_pw, np.ones_like(i0), [np.ones_like(i0), i0]), fraction)
    w_design = 1.0 / pixel_variances(i0, design_ph * fraction, ron)
    log.info("pwfs_weighted: least squares weighted at magnitude %g", design_mag)
    sums["pwfs_weighted"] = (
        *weighted_noise_sums(D_pw, w_design, [np.ones_like(i0), i0]),
        fraction,
    )

    T = sh_mf["calibration"]["interaction_matrix"].values
    b_ron = sh_mf["sensitivity"]["centroid_cov_ron"].values
    b_ph = sh_mf["sensitivity"]["centroid_cov_photon"].values
    W = np.linalg.inv(b_ron * (ron / design_ph) ** 2 + b_ph / design_ph)
    log.info("sh_matched_filter_weighted: slopes weighted at magnitude %g", design_mag)
    sums["sh_matched_filter_weighted"] = (*score_noise_sums(T, W, W @ b_ron @ W, W @ b_ph @ W), 1.0)

    # the bounds on the coarse grid
    model = model_of(cfg["matched_filter_config"], "lgs")
    ref = sh_mf["spots"]["reference_image"].values.astype(float)
    if not np.allclose(model.images(), ref, rtol=1e-4, atol=1e-7 * ref.max()):
        raise ValueError(f"the spots of {cfg['matched_filter']} were made for another sensor")
    gx, gy = derivative_images(
        model, cfg["matched_filter_config"]["matched_filter"]["derivative_arcsec"]
    )
    bounds: dict[str, np.ndarray] = {b: np.empty(bmags.size) for b in ("sh_crb", "pwfs_crb")}
    info = tilt_information(ref, gx, gy, n_ph_b, ron)
    for j in tqdm(range(bmags.size), desc="Cramer-Rao bounds (magnitudes)", disable=not progress):
        bounds["sh_crb"][j] = block_fisher_bound_sum(T, info[j])
        bounds["pwfs_crb"][j] = fisher_bound_sum(
            D_pw, pixel_variances(i0, n_ph_b[j] * fraction, ron)
        )
    estimators = ESTIMATORS
    attrs: dict[str, Any] = {}
    if cfg.get("n_lgs"):
        lt_sums, lt_bounds, attrs = ltao(cfg, T, pwfs, design_ph, n_ph_b, progress)
        for est in ("sh_matched_filter_weighted", "pwfs_weighted"):
            got, want = np.array(lt_sums.pop(f"first_{est}")[:2]), np.array(sums[est][:2])
            if not np.allclose(got, want, rtol=1e-6, atol=0):
                raise AssertionError(
                    f"{est}: the LTAO route with the configured launcher alone gives V_RON, V_γ "
                    f"= {got}, the single sensor {want}"
                )
        sums.update(lt_sums)
        bounds["ltao_sh_crb"], bounds["ltao_pwfs_crb"] = lt_bounds
        estimators = ESTIMATORS + LTAO_ESTIMATORS
        attrs["ltao_n_lgs"] = int(cfg["n_lgs"])

    noise = np.empty((len(estimators), mags.size))
    v_ron = np.full(len(estimators), np.nan)
    v_ph = np.full(len(estimators), np.nan)
    for i, name in enumerate(estimators):
        if name in bounds:
            noise[i] = interpolate_log(bmags, bounds[name], mags)
            continue
        r, p = noise_variances(sums[name], n_ph, ron)
        noise[i] = r + p
        v_ron[i], v_ph[i] = sums[name][:2]

    # the identities at the design magnitude (on the bounds' grid)
    j = int(np.flatnonzero(np.isclose(bmags, design_mag))[0])
    checks: dict[str, float] = {}
    for est, b in (
        ("pwfs_weighted", "pwfs_crb"),
        ("sh_matched_filter", "sh_crb"),
        ("sh_matched_filter_weighted", "sh_crb"),
        ("ltao_pwfs_weighted", "ltao_pwfs_crb"),
        ("ltao_sh_matched_filter_weighted", "ltao_sh_crb"),
    ):
        if est in sums:
            r, p = noise_variances(sums[est], n_ph_b[j : j + 1], ron)
            checks[f"{est}_over_bound_at_design"] = float((r + p)[0] / bounds[b][j])
    log.info("at the design magnitude, estimator / bound: %s", checks)
    for est, ratio in checks.items():
        if "pwfs_weighted" in est and abs(ratio - 1) > 1e-6:
            raise AssertionError(
                f"the weighted pyramid at its design flux must reach its Cramér-Rao bound: {est} "
                f"{ratio}"
            )
        if ratio < 1 - 1e-6:
            raise AssertionError(f"{est} beats the Cramér-Rao bound of its pixels")

    sr = np.exp(-fa - delta * noise)
    fractions = np.asarray(cfg["limiting_fractions"], dtype=float)
    lim = np.array([limiting_magnitudes(mags, s, fractions * np.exp(-fa)) for s in sr])

    # linear ranges
    cw = centroider_from_calibration(sh_wcog["calibration"])
    cm = centroider_from_calibration(sh_mf["calibration"])
    weights = sh_wcog["spots"]["weight"].values.astype(float)
    tilts = np.asarray(cfg["linear_range_tilts"], dtype=float)
    roomy = spot_model(model.sensor, model.lgs, margin_arcsec=float(tilts.max()))
    resp = responses(
        roomy, {"wcog": (cw, weights), "matched_filter": (cm, None)}, ref, tilts, progress
    )
    ranges = np.stack([linear_range(tilts, resp[k]) for k in ("wcog", "matched_filter")])
    elong = sh_wcog["spots"]["elongation_length"].values
    k_el = int(np.argmax(elong))
    for name, r in zip(("wcog", "matched_filter"), ranges, strict=True):
        log.info(
            "linear range of the %s (x, y): median %.3g, %.3g arcsec; most elongated "
            "subaperture %.3g, %.3g arcsec",
            name,
            *np.median(np.where(np.isnan(r), np.inf, r), axis=0),  # NaN: beyond the tilts
            *r[k_el],
        )

    sensor = np.array(["shack_hartmann" if "sh_" in e else "pyramid" for e in estimators])
    n_lgs = np.array([int(cfg["n_lgs"]) if e.startswith("ltao_") else 1 for e in estimators])
    cal = sh_wcog["calibration"]
    return xr.Dataset(
        {
            "strehl": variable("strehl", ("estimator", "magnitude"), sr),
            "modal_noise": variable("modal_noise", ("estimator", "magnitude"), noise),
            "limiting_magnitude": variable("limiting_magnitude", ("estimator", "threshold"), lim),
            "v_ron": variable("v_ron", ("estimator",), v_ron),
            "v_photon": variable("v_photon", ("estimator",), v_ph),
            "bound_modal_noise": variable(
                "bound_modal_noise", ("bound", "bound_magnitude"), np.stack(list(bounds.values()))
            ),
            "n_photons": variable("n_photons", ("magnitude",), n_ph),
            "linear_range": variable("linear_range", ("centroider", "subaperture", "axis"), ranges),
            "response": variable(
                "response",
                ("centroider", "axis", "tilt"),
                np.stack([resp[k][k_el] for k in ("wcog", "matched_filter")]),
            ),
        },
        coords={
            "estimator": variable("estimator", "estimator", np.array(estimators, dtype=object)),
            "sensor": variable("sensor", "estimator", sensor.astype(object)),
            "bound": variable("bound", "bound", np.array(list(bounds), dtype=object)),
            "n_lgs": variable("n_lgs", "estimator", n_lgs),
            "magnitude": variable("magnitude", "magnitude", mags),
            "bound_magnitude": variable("bound_magnitude", "bound_magnitude", bmags),
            "threshold": variable("threshold", "threshold", fractions),
            "centroider": variable(
                "centroider", "centroider", np.array(["wcog", "matched_filter"], dtype=object)
            ),
            "subaperture": cal["subaperture"],
            "subaperture_x": cal["subaperture_x"],
            "subaperture_y": cal["subaperture_y"],
            "axis": cal["axis"],
            "tilt": variable("tilt", "tilt", tilts),
        },
        attrs={
            "system": cfg["system"],
            "shack_hartmann": cfg["shack_hartmann"],
            "matched_filter": cfg["matched_filter"],
            "pyramid": cfg["pyramid"],
            "pyramid_lgs_model": str(pwfs.attrs.get("lgs_model", "")),
            "diameter_m": diameter,
            "fit_alias": fa,
            "delta": delta,
            "ron_electrons": ron,
            "design_magnitude": design_mag,
            "design_photons": design_ph,
            "response_subaperture": k_el,
            "response_subaperture_elongation_arcsec": float(elong[k_el]),
            "sh_crb_approximation": "tilt-only: each subaperture's pixels see its tilt",
            **checks,
            **attrs,
        },
    )
