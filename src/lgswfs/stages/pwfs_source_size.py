"""Study ``pwfs_source_size``: the fast pyramid models with the LGS against the exact one, where
the pipeline uses them (DESIGN §3.4, issue 11 item 2).

One pyramid design of the config (the paper's 8 m: 16 × 16 pixels of 0.5 m, 200 KL modes),
unmodulated, with

- round Gaussian sources of FWHM ``fwhm_arcsec`` (no depth: every slice at h_ref), and
- the configured LGS itself (elongated, side launch),

through

- ``diffractive``: the exact diffractive pyramid (:mod:`lgswfs.pyramid.extended_source`: the
  mutual-intensity sum or, for a small round source, the point sum; exact Jacobian), on the
  smallest pupil grid that holds the source;
- ``local``: the local geometric model of :mod:`lgswfs.pyramid.local` at the design's
  ``pupil_samples`` (what the pipeline's LGS sensitivities come from when
  ``lgs_model: local``).

For each: I0, the interaction matrix on the modes of the telescope's modes dataset, s_RON and
s_γ per mode (least squares on the reduced intensity, paper Eq. 9–10). The errors reported are
those of a noise budget over the modes the LGS loop controls (modes ≥ 4): the mean of the
per-mode ratios (model / diffractive − 1), the error of the summed noise Σ 1/s² (expressed as
an error on the sensitivity, √(Σ 1/s_diffractive² / Σ 1/s_model²) − 1) and the largest per-mode
error. The exact model's own convergence is checked on ``convergence_modes`` modes with a pupil
grid ``convergence_factor`` × finer (IM columns and the sensitivities of that subset).
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..lgs.guide_star import LGS_NOISELESS_MODES, LaserGuideStar
from ..lgs.guide_star import from_config as lgs_from_config
from ..optics.aperture import from_config as aperture_from_config
from ..optics.modal_basis import ModalBasis
from ..pipeline.variables import variable
from ..pyramid.convolutional import (
    full_aperture_image,
    modal_optical_gains,
    reference_intensity,
    source_from_image,
)
from ..pyramid.correction import LocalModelCorrection, fit_correction
from ..pyramid.design import (
    ExactLGSResponse,
    exact_lgs_response,
    local_response,
    mode_frequencies,
    sensitivities_of,
)
from ..pyramid.diffractive import Pyramid, mode_phases, pyramid_model
from .common import modal_basis

log = logging.getLogger(__name__)

MODELS = ("diffractive", "local")
MODEL = "pyramid_exact_diffractive_vs_fast_models"


def convolutional_response(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    lgs: LaserGuideStar,
    ngs: xr.Dataset,
    pupil_samples: int,
    workers: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """The paper's route (§3.1): the modulated NGS interaction matrix of the pipeline (``ngs``,
    the design's ``pwfs_sensitivity`` with the NGS) times modal optical gains of the
    convolutional model (:mod:`lgswfs.pyramid.convolutional`, norm-ratio gains relative to the
    modulation ring) with the full-aperture image of ``lgs`` as weighting function; I0 is the
    convolutional model's own zeroth order on the same valid pixels.

    The gains are computed on a pupil grid of ``pupil_samples`` per pixel that holds the image
    (the exact model's); D_point is the stored NGS matrix, on whatever grid it was computed.

    Returns
    -------
    D, I0 : numpy.ndarray
        (4 N_sap, n_modes) per photon in the valid pixels, and (4, N_sap) summing to 1.
    """
    tel = cfg["telescope_config"]
    D_m, N, wl = tel["diameter_m"], cfg["n_subapertures"], cfg["wavelength_sensing_m"]
    # the NGS dataset's valid pixels, from their centres (pixel k at (k − (N − 1)/2) D/N)
    valid = np.zeros((N, N), dtype=bool)
    ix = np.rint(ngs["pupil_x"].values / (D_m / N) + (N - 1) / 2).astype(int)
    iy = np.rint(ngs["pupil_y"].values / (D_m / N) + (N - 1) / 2).astype(int)
    valid[iy, ix] = True
    pyr = Pyramid(
        D_m,
        N,
        wl,
        float(ngs.attrs["modulation_lambda_over_d"]),
        n_modulation_points=int(ngs.attrs["n_modulation_points"]),
        pupil_samples=pupil_samples,
        aperture=aperture_from_config(tel),
    )
    point = pyramid_model(pyr, valid_pixels=valid, workers=workers)
    image = full_aperture_image(
        lgs, D_m, wl, pyr.n_fft, pyr.samples_per_lambda_over_d, aperture=pyr.aperture
    )
    src = source_from_image(pyr, image, workers)
    maps = mode_phases(modal_basis(modes_ds), pyr)
    gains = modal_optical_gains(point, maps, src, workers=workers)
    i0, f_src = reference_intensity(point, src)
    f_point = float(ngs.attrs["photon_fraction"])
    D = ngs["interaction_matrix"].values * gains[None, :] * (f_point / f_src)
    return D, i0.reshape(4, -1)


def error_summary(s_model: np.ndarray, s_exact: np.ndarray, first: int) -> dict[str, float]:
    r"""Errors of a model's sensitivities against the exact ones over modes ≥ ``first``.

    Returns
    -------
    dict
        ``mean_ratio``: mean over modes of s_model/s_exact − 1; ``noise``: √(Σ 1/s_exact² /
        Σ 1/s_model²) − 1, the error of the sensitivity a summed noise budget sees;
        ``max_abs``: max over modes of \|s_model/s_exact − 1\|.
    """
    a, b = np.asarray(s_model)[first:], np.asarray(s_exact)[first:]
    r = a / b
    return {
        "mean_ratio": float(r.mean() - 1),
        "noise": float(np.sqrt(np.sum(1 / b**2) / np.sum(1 / a**2)) - 1),
        "max_abs": float(np.abs(r - 1).max()),
    }


def sources(cfg: Mapping[str, Any]) -> list[tuple[str, LaserGuideStar]]:
    """The study's sources on the design's telescope: round spots, then the configured LGS."""
    st = cfg["study"]
    out = [(f"round {f:g}″", LaserGuideStar.gaussian_spot(float(f))) for f in st["fwhm_arcsec"]]
    if st["include_lgs"]:
        out.append(
            ("configured LGS", lgs_from_config(cfg["lgs"], cfg["telescope_config"]["diameter_m"]))
        )
    return out


def stored_response(ds: xr.Dataset) -> ExactLGSResponse:
    """The exact response stored in a ``diffractive`` pyramid sensitivity dataset."""
    if ds.attrs.get("lgs_model") != "diffractive":
        raise ValueError("the pyramid LGS dataset was not made with the exact diffractive model")
    a = ds.attrs
    return ExactLGSResponse(
        ds["interaction_matrix"].values,
        ds["reference_intensity"].values,
        float(a["photon_fraction"]),
        str(a["exact_method"]),
        int(a["exact_pupil_samples"]),
        int(a["exact_terms"]),
    )


def correction_ratio(s_exact: tuple, s_local: tuple) -> np.ndarray:
    """Per-mode correction of the local model: √(ratio_RON × ratio_γ) of exact / local (the two
    ratios differ by < 1 %; one factor per IM column scales both)."""
    return np.sqrt((s_exact[0] / s_local[0]) * (s_exact[1] / s_local[1]))


def compute(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    workers: int = 1,
    progress: bool = True,
    transfer: tuple[Mapping[str, Any], xr.Dataset] | None = None,
    lgs_sensitivity: xr.Dataset | None = None,
    ngs_sensitivity: xr.Dataset | None = None,
) -> xr.Dataset:
    """Run the study.

    Parameters
    ----------
    cfg : mapping
        The pyramid design's slice (:func:`lgswfs.pipeline.config.pyramid_slice`) with the study's
        section under ``study`` (``fwhm_arcsec``, ``include_lgs``, ``convergence_modes``,
        ``convergence_factor``).
    modes_ds : xarray.Dataset
        The telescope's modes.
    workers : int
        FFT threads.
    progress : bool
        Progress bars.
    transfer : (mapping, xarray.Dataset), optional
        Slice and modes of a second, smaller design with the same pupil pixel (``transfer_from``):
        the correction of the local model measured there (per source, against the modes'
        spatial frequency) is applied to this design's local model (model ``local_corrected``),
        an out-of-sample test of the correction the pipeline transfers to 16 and 40 m.
    lgs_sensitivity : xarray.Dataset, optional
        The pipeline's sensitivity dataset of this design with the LGS when its ``lgs_model`` is
        ``diffractive``: its interaction matrix and I0 are the exact model's for the configured
        LGS, read instead of computed again.
    ngs_sensitivity : xarray.Dataset, optional
        The design's sensitivity dataset with the (modulated) NGS: with it, the paper's
        convolutional route is added (model ``convolutional``, :func:`convolutional_response`).

    Returns
    -------
    xarray.Dataset
        Dimensions ``model``, ``fwhm_arcsec``, ``mode`` (and ``check_mode``); see the module
        docstring.
    """
    st = cfg["study"]
    n_modes = modes_ds.sizes["mode"]
    basis = modal_basis(modes_ds)
    first = LGS_NOISELESS_MODES
    check = np.unique(np.linspace(first, n_modes - 1, st["convergence_modes"]).round().astype(int))
    srcs = sources(cfg)
    models = MODELS + (("local_corrected",) if transfer is not None else ())
    if ngs_sensitivity is not None:
        models += ("convolutional",)
    freq = mode_frequencies(cfg, basis)
    corrections = None
    if transfer is not None:
        corrections = _transferred_corrections(transfer, srcs, workers, progress)
    values, info = _compare_sources(
        cfg,
        modes_ds,
        basis,
        srcs,
        models,
        check,
        freq,
        corrections,
        lgs_sensitivity=lgs_sensitivity,
        ngs_sensitivity=ngs_sensitivity,
        workers=workers,
        progress=progress,
    )
    return _study_dataset(cfg, modes_ds, models, srcs, check, freq, values, info, transfer)


def _transferred_corrections(
    transfer: tuple[Mapping[str, Any], xr.Dataset],
    srcs: list[tuple[str, LaserGuideStar]],
    workers: int,
    progress: bool,
) -> list[LocalModelCorrection]:
    """The correction of the local model measured on the transfer design, per source: c(f) fitted
    (:func:`~lgswfs.pyramid.correction.fit_correction`) to the per-mode ratios exact / local
    (:func:`correction_ratio`) of the modes ≥ ``LGS_NOISELESS_MODES`` against their spatial
    frequency.

    Parameters
    ----------
    transfer : (mapping, xarray.Dataset)
        Slice and modes of the transfer design.
    srcs : list of (str, LaserGuideStar)
        This design's sources (:func:`sources`), for their labels; the same sources on the
        transfer design's telescope are measured.
    workers : int
        FFT threads.
    progress : bool
        Progress bars.

    Returns
    -------
    list of LocalModelCorrection
        One per source, of the spatial frequency (cycles per pupil pixel).
    """
    first = LGS_NOISELESS_MODES
    t_cfg, t_modes = transfer
    t_basis = modal_basis(t_modes)
    t_freq = mode_frequencies(t_cfg, t_basis)
    t_srcs = sources(t_cfg)
    corrections = []
    for (label, _), (_, src) in zip(srcs, t_srcs, strict=True):
        ex = exact_lgs_response(t_cfg, t_basis, src, workers=workers, progress=progress)
        D_loc, I0_loc = local_response(t_cfg, t_basis, src)
        ratio = correction_ratio(sensitivities_of(ex.D, ex.I0), sensitivities_of(D_loc, I0_loc))
        corrections.append(fit_correction(t_freq[first:], ratio[first:]))
        log.info("%s: correction measured on %s", label, t_cfg["design"])
    return corrections


def _compare_sources(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    basis: ModalBasis,
    srcs: list[tuple[str, LaserGuideStar]],
    models: tuple[str, ...],
    check: np.ndarray,
    freq: np.ndarray,
    corrections: list[LocalModelCorrection] | None,
    *,
    lgs_sensitivity: xr.Dataset | None,
    ngs_sensitivity: xr.Dataset | None,
    workers: int,
    progress: bool,
) -> tuple[dict[str, np.ndarray], dict[str, list]]:
    """Every model against the exact one (:func:`_model_comparison`) and the exact model's
    convergence (:func:`_sampling_convergence`), for each source of ``srcs`` in turn.

    Parameters
    ----------
    cfg, modes_ds, lgs_sensitivity, ngs_sensitivity, workers, progress
        As in :func:`compute`.
    basis : ModalBasis
        The basis of ``modes_ds``.
    srcs : list of (str, LaserGuideStar)
        The sources (:func:`sources`).
    models : tuple of str
        The models' names, the exact one first.
    check : numpy.ndarray
        Indices of the modes of the convergence check, (n_check,).
    freq : numpy.ndarray
        Spatial frequency of each mode, cycles per pupil pixel, (n_modes,).
    corrections : list of LocalModelCorrection, optional
        Per source, the correction of the local model (:func:`_transferred_corrections`).

    Returns
    -------
    values : dict
        ``s_ron``, ``s_gamma`` (per photon, per rad RMS) and ``im_rel`` (relative, unitless),
        (n_models, n_sources, n_modes); ``i0_rel``, (n_models, n_sources); ``conv_im``,
        ``conv_sron``, ``conv_sg`` (relative changes), (n_sources, n_check).
    info : dict
        Lists of n_sources: ``method``, ``samples``, ``samples_fine`` (pupil samples per
        pixel of the exact model and of its check), ``terms``.
    """
    n_src, n_modes = len(srcs), modes_ds.sizes["mode"]
    s_ron = np.full((len(models), n_src, n_modes), np.nan)
    s_gam = np.full_like(s_ron, np.nan)
    i0_rel = np.full((len(models), n_src), np.nan)
    im_rel = np.full((len(models), n_src, n_modes), np.nan)
    conv_im, conv_sron, conv_sg = (np.full((n_src, check.size), np.nan) for _ in range(3))
    info: dict[str, list] = dict(method=[], samples=[], samples_fine=[], terms=[])
    for j, (label, src) in enumerate(srcs):
        if label == "configured LGS" and lgs_sensitivity is not None:
            exact = stored_response(lgs_sensitivity)
        else:
            exact = exact_lgs_response(cfg, basis, src, workers=workers, progress=progress)
        correction = None if corrections is None else corrections[j]
        s_ron[:, j], s_gam[:, j], i0_rel[:, j], im_rel[:, j] = _model_comparison(
            cfg, modes_ds, basis, src, exact, freq, correction, ngs_sensitivity, workers
        )
        ps_fine, conv_im[j], conv_sron[j], conv_sg[j] = _sampling_convergence(
            cfg, basis, src, exact, check, cfg["study"]["convergence_factor"], workers, progress
        )
        info["method"].append(exact.method)
        info["samples"].append(exact.pupil_samples)
        info["samples_fine"].append(ps_fine)
        info["terms"].append(exact.n_terms)
        _log_comparison(label, models, exact, s_ron[:, j], s_gam[:, j], conv_im[j], ps_fine)
    values = dict(
        s_ron=s_ron,
        s_gamma=s_gam,
        i0_rel=i0_rel,
        im_rel=im_rel,
        conv_im=conv_im,
        conv_sron=conv_sron,
        conv_sg=conv_sg,
    )
    return values, info


def _model_comparison(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    basis: ModalBasis,
    src: LaserGuideStar,
    exact: ExactLGSResponse,
    freq: np.ndarray,
    correction: LocalModelCorrection | None,
    ngs_sensitivity: xr.Dataset | None,
    workers: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sensitivities of each model with source ``src`` and its I0 and IM against the exact ones.

    The models, in order: the exact one (``exact``), the local one, the local one times
    ``correction(freq)`` (if ``correction``) and the convolutional route (if
    ``ngs_sensitivity``; not compared pixel by pixel when its valid pixels differ).

    Returns
    -------
    s_ron, s_gamma : numpy.ndarray
        Per mode, per photon and rad RMS, (n_models, n_modes).
    i0_rel : numpy.ndarray
        ‖I0 − I0_exact‖ / ‖I0_exact‖, (n_models,).
    im_rel : numpy.ndarray
        Per IM column, ‖D − D_exact‖ / ‖D_exact‖, (n_models, n_modes).
    """
    D_loc, I0_loc = local_response(cfg, basis, src)
    mats = [(exact.D, exact.I0), (D_loc, I0_loc)]
    if correction is not None:
        mats.append((D_loc * correction(freq)[None, :], I0_loc))
    comparable = [True] * len(mats)
    if ngs_sensitivity is not None:
        mats.append(
            convolutional_response(
                cfg, modes_ds, src, ngs_sensitivity, exact.pupil_samples, workers
            )
        )
        comparable.append(mats[-1][0].shape == exact.D.shape)
    s_ron = np.full((len(mats), exact.D.shape[1]), np.nan)
    s_gam = np.full_like(s_ron, np.nan)
    for m, (D, I0) in enumerate(mats):
        s_ron[m], s_gam[m] = sensitivities_of(D, I0)
    i0_rel = np.full(len(mats), np.nan)
    im_rel = np.full_like(s_ron, np.nan)
    for m, (D, I0) in enumerate(mats):
        if not comparable[m]:  # other valid pixels: no pixel-by-pixel comparison
            continue
        i0_rel[m] = np.linalg.norm(I0 - exact.I0) / np.linalg.norm(exact.I0)
        im_rel[m] = np.linalg.norm(D - exact.D, axis=0) / np.linalg.norm(exact.D, axis=0)
    return s_ron, s_gam, i0_rel, im_rel


def _sampling_convergence(
    cfg: Mapping[str, Any],
    basis: ModalBasis,
    src: LaserGuideStar,
    exact: ExactLGSResponse,
    check: np.ndarray,
    factor: float,
    workers: int,
    progress: bool,
) -> tuple[int, np.ndarray, np.ndarray, np.ndarray]:
    """The exact model's own convergence in pupil sampling: its IM columns and sensitivities of
    the modes ``check`` (n_check,) on a grid ``factor`` × finer than ``exact``'s.

    Returns
    -------
    pupil_samples : int
        Pupil samples per pixel of the finer grid.
    im, s_ron, s_gamma : numpy.ndarray
        Relative changes (unitless), (n_check,): ‖D_fine − D‖ / ‖D‖ per IM column and
        s_fine / s − 1 of s_RON and s_γ.
    """
    ps_fine = int(np.ceil(exact.pupil_samples * factor))
    fine = exact_lgs_response(
        cfg,
        basis,
        src,
        modes=check,
        pupil_samples=ps_fine,
        workers=workers,
        progress=progress,
    )
    sub = exact.D[:, check]
    im = np.linalg.norm(fine.D - sub, axis=0) / np.linalg.norm(sub, axis=0)
    a_ron, a_g = sensitivities_of(sub, exact.I0)
    b_ron, b_g = sensitivities_of(fine.D, fine.I0)
    return fine.pupil_samples, im, b_ron / a_ron - 1, b_g / a_g - 1


def _log_comparison(
    label: str,
    models: tuple[str, ...],
    exact: ExactLGSResponse,
    s_ron: np.ndarray,
    s_gam: np.ndarray,
    conv_im: np.ndarray,
    fine_samples: int,
) -> None:
    """Log each model's errors (:func:`error_summary`) against the exact one for a source, from
    s_RON and s_γ per model and mode (n_models, n_modes), and the exact model's convergence
    (IM column changes, (n_check,), on ``fine_samples`` pupil samples per pixel)."""
    first = LGS_NOISELESS_MODES
    for m in range(1, len(models)):
        e_r = error_summary(s_ron[m], s_ron[0], first)
        e_g = error_summary(s_gam[m], s_gam[0], first)
        log.info(
            "%s: %s vs exact (%s, %d px/pixel): s_RON mean %+.1f %%, noise %+.1f %%, "
            "max %.1f %%; s_γ mean %+.1f %%, noise %+.1f %%, max %.1f %%",
            label,
            models[m],
            exact.method,
            exact.pupil_samples,
            100 * e_r["mean_ratio"],
            100 * e_r["noise"],
            100 * e_r["max_abs"],
            100 * e_g["mean_ratio"],
            100 * e_g["noise"],
            100 * e_g["max_abs"],
        )
    log.info(
        "%s: exact model converged to %.2g (IM columns) with %d px/pixel",
        label,
        float(conv_im.max()),
        fine_samples,
    )


def _model_errors(s_ron: np.ndarray, s_gam: np.ndarray) -> dict[str, np.ndarray]:
    """Each model's errors (:func:`error_summary`) against the exact one (model 0) per source,
    from s_RON and s_γ of shape (n_models, n_sources, n_modes).

    Returns
    -------
    dict
        ``{q}_{kind}`` for q in s_ron, s_gamma and kind in mean_ratio, noise, max_abs: relative
        errors (unitless), (n_models, n_sources).
    """
    first = LGS_NOISELESS_MODES
    n_models, n_src = s_ron.shape[:2]
    return {
        f"{q}_{kind}": np.array(
            [
                [error_summary(s[m, j], s[0, j], first)[kind] for j in range(n_src)]
                for m in range(n_models)
            ]
        )
        for q, s in (("s_ron", s_ron), ("s_gamma", s_gam))
        for kind in ("mean_ratio", "noise", "max_abs")
    }


def _study_dataset(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    models: tuple[str, ...],
    srcs: list[tuple[str, LaserGuideStar]],
    check: np.ndarray,
    freq: np.ndarray,
    values: dict[str, np.ndarray],
    info: dict[str, list],
    transfer: tuple[Mapping[str, Any], xr.Dataset] | None,
) -> xr.Dataset:
    """The study's dataset (:func:`_dataset`) from the values and info of
    :func:`_compare_sources`, with the errors (:func:`_model_errors`), the modes' spatial frequency
    ``freq`` (cycles per pupil pixel, (n_modes,)) and, with the configured LGS, its correction
    of the local model (:func:`correction_ratio`, (n_modes,))."""
    st = cfg["study"]
    fwhms = np.asarray(st["fwhm_arcsec"], dtype=float)
    s_ron, s_gam = values["s_ron"], values["s_gamma"]
    errors = _model_errors(s_ron, s_gam)
    ds = _dataset(cfg, modes_ds, models, srcs, fwhms, {**values, "errors": errors}, check, info)
    ds = ds.assign(mode_frequency=variable("mode_frequency", "mode", freq))
    if st["include_lgs"]:
        ratio = correction_ratio((s_ron[0, -1], s_gam[0, -1]), (s_ron[1, -1], s_gam[1, -1]))
        ds = ds.assign(correction_lgs=variable("correction_lgs", "mode", ratio))
    if transfer is not None:
        ds.attrs["transfer_from"] = transfer[0]["design"]
    return ds


def _dataset(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    models: tuple[str, ...],
    sources: list[tuple[str, LaserGuideStar]],
    fwhms: np.ndarray,
    v: dict[str, Any],
    check: np.ndarray,
    info: dict[str, list],
) -> xr.Dataset:
    """Split the round sources (dim ``fwhm_arcsec``) from the configured LGS (suffix ``_lgs``)."""
    n_round = fwhms.size
    rnd, lgs = slice(0, n_round), slice(n_round, None)
    has_lgs = len(sources) > n_round
    first = LGS_NOISELESS_MODES
    data: dict[str, tuple] = {}

    def put(name, arr, dims_round, src_axis):
        idx_r = [slice(None)] * arr.ndim
        idx_r[src_axis] = rnd
        data[name] = variable(name, dims_round, arr[tuple(idx_r)])
        if has_lgs:
            idx_l = [slice(None)] * arr.ndim
            idx_l[src_axis] = n_round
            dims_l = tuple(d for d in dims_round if d != "fwhm_arcsec")
            data[f"{name}_lgs"] = variable(f"{name}_lgs", dims_l, arr[tuple(idx_l)])

    mf = ("model", "fwhm_arcsec")
    put("s_ron", v["s_ron"], mf + ("mode",), 1)
    put("s_gamma", v["s_gamma"], mf + ("mode",), 1)
    put("i0_rel_diff", v["i0_rel"], mf, 1)
    put("im_rel_diff", v["im_rel"], mf + ("mode",), 1)
    for key in ("mean_ratio", "noise", "max_abs"):
        for q in ("s_ron", "s_gamma"):
            put(f"{q}_error_{key}", v["errors"][f"{q}_{key}"], mf, 1)
    fc = ("fwhm_arcsec", "check_mode")
    put("exact_im_sampling_change", v["conv_im"], fc, 0)
    put("exact_s_ron_sampling_change", v["conv_sron"], fc, 0)
    put("exact_s_gamma_sampling_change", v["conv_sg"], fc, 0)
    arr = {
        "exact_pupil_samples": np.array(info["samples"]),
        "exact_pupil_samples_check": np.array(info["samples_fine"]),
        "exact_terms": np.array(info["terms"]),
        "exact_method": np.array(info["method"], dtype=object),
    }
    for name, a in arr.items():
        data[name] = variable(name, ("fwhm_arcsec",), a[rnd])
        if has_lgs:
            data[f"{name}_lgs"] = variable(f"{name}_lgs", (), a[lgs][0])
    tel = cfg["telescope_config"]
    lod = cfg["wavelength_sensing_m"] / (tel["diameter_m"] / cfg["n_subapertures"]) * 206264.806
    kinds = modes_ds["mode_kind"].values if "mode_kind" in modes_ds else None
    coords = {
        "model": variable("model", ("model",), np.array(models, dtype=object)),
        "fwhm_arcsec": variable("fwhm_arcsec", ("fwhm_arcsec",), fwhms, gaussian="round source"),
        "mode": ("mode", modes_ds["mode"].values, modes_ds["mode"].attrs),
        "check_mode": variable("check_mode", "check_mode", modes_ds["mode"].values[check]),
        "fwhm_lambda_over_pixel": variable("fwhm_lambda_over_pixel", ("fwhm_arcsec",), fwhms / lod),
    }
    if kinds is not None:
        coords["mode_kind"] = ("mode", kinds, modes_ds["mode_kind"].attrs)
    return xr.Dataset(
        data,
        coords=coords,
        attrs={
            "design": cfg["design"],
            "diameter_m": tel["diameter_m"],
            "n_subapertures": cfg["n_subapertures"],
            "local_pupil_samples": cfg["pupil_samples"],
            "first_controlled_mode": first + 1,
            "lgs_beam_fwhm_arcsec": cfg["lgs"]["beam_fwhm_arcsec"],
            "lambda_over_pixel_arcsec": lod,
            "exact_model": "lgswfs.pyramid.extended_source (exact diffractive, unmodulated, padding 2)",
            "local_model": "lgswfs.pyramid.local (geometric)",
        },
    )
