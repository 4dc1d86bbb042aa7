"""The claims registry: every headline number of the paper, in the paper's order, as data.

:data:`CLAIMS` holds one :class:`~lgswfs.stages.claim.Claim` per number: where the paper states
it, its words and value, the interval of values that agree with it and the basis of that
interval, and the function that computes the pipeline's value from the datasets
(:class:`~lgswfs.stages.claim.Inputs`). The functions are above the registry; the table and
the verdicts are :mod:`lgswfs.stages.claims`.

The tolerances follow the rules stated in :mod:`lgswfs.stages.claims` (:func:`_plain`: a number
quoted plainly; :func:`_approx`: "about / around / ≈" and "almost the same"), unless an entry
gives its own interval.
"""

from __future__ import annotations

from typing import TypedDict

import numpy as np
import xarray as xr

from ..estimation.performance import limiting_magnitude
from ..estimation.sensitivity import mean_ratio
from ..lgs.guide_star import LGS_NOISELESS_MODES
from ..optics.aperture import circular
from ..optics.photometry import photons
from ..pipeline.paper import TABLE_2
from .claim import Claim, Inputs, NotComputedError

INF = float("inf")


class Interval(TypedDict):
    """Keyword arguments ``low``, ``high``, ``tolerance`` of a :class:`Claim`."""

    low: float
    high: float
    tolerance: str


def _plain(value: float, decimals: int) -> Interval:
    h = 0.5 * 10.0 ** (-decimals)
    return {
        "low": value - h,
        "high": value + h,
        "tolerance": f"quoted plainly: ± half a unit of the last digit ({h:g})",
    }


def _approx(value: float, width: float, words: str) -> Interval:
    return {"low": value - width, "high": value + width, "tolerance": f"'{words}': ± {width:g}"}


# --- the quantities claims read ---------------------------------------------------------------


def _limit(ds: xr.Dataset, variable: str, threshold: float) -> float:
    s = np.nan_to_num(ds[variable].values, nan=0.0)  # a diverged loop has no SR
    return limiting_magnitude(ds["magnitude"].values, s, threshold)


def _cl_limit(
    inp: Inputs,
    d: float,
    case: str,
    variable: str = "model_strehl",
    fraction: float | None = None,
) -> float:
    """Magnitude where a closed-loop system's curve falls to ``fraction`` (default: the
    limiting fraction) of its noise-free value: the model's (``model_strehl``,
    ``model_strehl_photon``) against exp(−σ²_fit+alias), the E2E (``e2e_strehl``) and the model
    with the loop's own noiseless level (``model_strehl_own_noiseless``) against that level."""
    ds = inp.get(f"closed_loop/{inp.named('closed_loop', d)}/{case}")
    own = variable in ("e2e_strehl", "model_strehl_own_noiseless", "model_strehl_residual")
    noise_free = ds.attrs["noiseless_residual" if own else "fit_alias"]
    f = inp.fraction if fraction is None else fraction
    return _limit(ds, variable, f * np.exp(-noise_free))


def _prediction(inp: Inputs, d: float) -> xr.Dataset:
    return inp.get(f"prediction/{inp.named('predictions', d)}")


def _ltao_lim(inp: Inputs, system: str, d: float = 40.0) -> float:
    return inp.limit(inp.on_telescope("ltao", d), sensor_system=system)


def _ratio(inp: Inputs, variable: str, d: float) -> tuple[float, float, str]:
    name = inp.named("sensitivity", d)
    return float(inp.get("ratios")[variable].sel(telescope=name)), 0.0, ""


def _mean_ratio(a: xr.Dataset, b: xr.Dataset, variable: str) -> tuple[float, float, str]:
    """Mean over their common modes 4 … n of the per-mode ratio of ``variable`` of ``a`` to that
    of ``b`` (:func:`lgswfs.estimation.sensitivity.mean_ratio`; tip, tilt and focus are left to the NGS
    loop), as ``ratios.nc``."""
    n = min(a.sizes["mode"], b.sizes["mode"])
    r = mean_ratio(a[variable].values, b[variable].values, LGS_NOISELESS_MODES)
    return r, 0.0, f"mean over modes {LGS_NOISELESS_MODES + 1}–{n} of the per-mode ratio"


def _sensitivity_trend(inp: Inputs, family: str) -> tuple[float, float, str]:
    big = inp.get(f"sensitivity/{family}/{inp.named('sensitivity', 40.0)}")
    small = inp.get(f"sensitivity/{family}/{inp.named('sensitivity', 8.0)}")
    return _mean_ratio(big, small, "s_ron")


def _harmoni(inp: Inputs, variable: str, role: str = "shack_hartmann") -> tuple[float, float, str]:
    """Mean per-mode ratio of ``variable`` of the HARMONI study's ``role`` SH to that of its
    like-for-like reference (``studies.harmoni``: same modes, weighting and IM method)."""
    h, ref = inp.get(f"sensitivity/sh/harmoni_{role}"), inp.get("sensitivity/sh/harmoni_reference")
    return _mean_ratio(h, ref, variable)


LGS_CASES = ("sh_lgs", "pwfs_lgs")


def _delta_e2e(inp: Inputs) -> tuple[float, float]:
    """Inverse-variance mean of the δ measured in the LGS loops (all systems)."""
    t = inp.get("noise_propagation")
    d = t["delta_measured"].sel(case=list(LGS_CASES)).values.ravel()
    e = t["delta_measured_sem"].sel(case=list(LGS_CASES)).values.ravel()
    ok = np.isfinite(d) & np.isfinite(e) & (e > 0)
    if not ok.any():
        raise NotComputedError("no LGS loop measured δ")
    w = 1 / e[ok] ** 2
    return float((w * d[ok]).sum() / w.sum()), float(1 / np.sqrt(w.sum()))


def _loop_tests(inp: Inputs) -> str:
    """Which LGS loops test the noise model independently and which are consistency checks, with
    each one's δ, frame model and estimator, as the loops' datasets name them."""
    t = inp.get("noise_propagation")
    parts = {"independent_test": [], "consistency_check": []}
    for system in t["system"].values:
        for case in LGS_CASES:
            if case not in t["case"].values:
                continue
            row = t.sel(system=system, case=case)
            kind = str(row["validation"].values)
            if kind not in parts:  # the case was not run for this system
                continue
            d, e = float(row["delta_measured"]), float(row["delta_measured_sem"])
            mags = str(row["magnitudes_run"].values) if "magnitudes_run" in row else "?"
            parts[kind].append(
                f"{system} {case} δ = {d:.3f} ± {e:.3f} (m = {mags} and noiseless; frames "
                f"{row['sensor_model'].values}, "
                f"estimator {row['estimator'].values}, sensitivity from "
                f"{str(row['sensitivity_model'].values).split(';')[0]})"
            )
    words = {
        "independent_test": "independent tests",
        "consistency_check": "consistency checks (the loop senses with its sensitivity's model)",
    }
    return "; ".join(f"{words[k]}: " + ", ".join(v) for k, v in parts.items() if v)


def _delta_measured(inp: Inputs) -> tuple[float, float, str]:
    delta, sem = _delta_e2e(inp)
    return delta, sem, f"inverse-variance mean; {_loop_tests(inp)}"


def _strehl(ds: xr.Dataset, variable: str) -> tuple[float, float]:
    """exp(−σ²) of a mean residual variable and its standard error (``<variable>_sem``)."""
    sr = float(np.exp(-ds[variable]))
    return sr, sr * float(ds[f"{variable}_sem"])


def _delta_over_model(inp: Inputs) -> tuple[float, float, str]:
    delta, sem = _delta_e2e(inp)
    model = float(inp.get("noise_propagation").attrs["delta_model"])
    return delta / model, sem / model, _loop_tests(inp)


def _fit_alias_strehl(inp: Inputs, d: float) -> tuple[float, float, str]:
    ds = inp.get(f"fit_alias/{inp.named('closed_loop', d)}")
    return *_strehl(ds, "fit_alias"), f"σ²_fit+alias = {float(ds['fit_alias']):.3f} rad²"


def _e2e_drop(inp: Inputs, d: float) -> tuple[float, float, str]:
    """Linear model − E2E limiting magnitude (the paper's); the note adds the residual noise
    model's, whose drop should be the loops' (issue 21: within 0.1 mag)."""
    model = _cl_limit(inp, d, "pwfs_ngs", "model_strehl_own_noiseless")
    e2e = _cl_limit(inp, d, "pwfs_ngs", "e2e_strehl")
    note = f"model {model:.2f}, E2E {e2e:.2f}"
    ds = inp.get(f"closed_loop/{inp.named('closed_loop', d)}/pwfs_ngs")
    if "model_strehl_residual" in ds and np.isfinite(ds["model_strehl_residual"].values).any():
        residual = _cl_limit(inp, d, "pwfs_ngs", "model_strehl_residual")
        note += f", residual noise model {residual:.2f} ({residual - e2e:+.2f} from the E2E)"
    return model - e2e, 0.0, note + " (log-SR interpolation between integer magnitudes)"


def _scao_gain(inp: Inputs, d: float) -> tuple[float, float, str]:
    p = _prediction(inp, d)
    sh, pw = inp.limit(p, case="sh_lgs"), inp.limit(p, case="pwfs_lgs")
    return pw - sh, 0.0, f"SH {sh:.2f}, PWFS {pw:.2f}"


def _harmoni_limit(inp: Inputs, role: str) -> float:
    name = inp.cfg.get("harmoni", {}).get(role)
    if name is None:
        raise NotComputedError(f"no predictions system uses the studies.harmoni {role} SH design")
    return inp.limit(inp.get(f"prediction/{name}"), case="sh_lgs")


def _harmoni_like_80(inp: Inputs) -> tuple[float, float, str]:
    """HARMONI's SH minus its like-for-like 80×80 SH (limiting magnitude); the note gives the
    paper's comparison too (against fig_CL_40m's SH, which also differs by its weighting,
    modes and IM method)."""
    h, ref = _harmoni_limit(inp, "shack_hartmann"), _harmoni_limit(inp, "reference")
    note = f"HARMONI SH {h:.2f}, 80×80 SH {ref:.2f} (same modes, weighting, IM method)"
    try:
        # like with like: the 40 m SH in the noise model the HARMONI prediction has
        harmoni = inp.get(f"prediction/{inp.cfg['harmoni']['shack_hartmann']}")
        model = None if "limiting_magnitude_residual_noise" in harmoni else "linear"
        cl = inp.limit(_prediction(inp, 40.0), noise_model=model, case="sh_lgs")
        which = "linear model" if model else f"{inp.noise_model} model"
        note += f"; against fig_CL_40m's SH ({cl:.2f}, {which}) {h - cl:+.2f}"
    except NotComputedError:
        pass
    return h - ref, 0.0, note


def _harmoni_cropping(inp: Inputs) -> tuple[float, float, str]:
    """HARMONI's SH with its cropping field minus the same SH with a field that does not crop."""
    c, h = _harmoni_limit(inp, "cropped"), _harmoni_limit(inp, "shack_hartmann")
    r_ron = _harmoni(inp, "s_ron", "cropped")[0] / _harmoni(inp, "s_ron")[0]
    r_g = _harmoni(inp, "s_gamma", "cropped")[0] / _harmoni(inp, "s_gamma")[0]
    return (
        c - h,
        0.0,
        f"cropped {c:.2f}, uncropped {h:.2f}; s_RON × {r_ron:.3f}, s_γ × {r_g:.3f} "
        "(mean per-mode ratios, cropped / uncropped)",
    )


def _ron_loss(inp: Inputs, d: float, case: str) -> float:
    """The limit lost to the RON: photon-only against photon + RON, both of the linear model
    (the residual model has no photon-only curve)."""
    p = _prediction(inp, d)
    photon = inp.limit(p, "limiting_magnitude_photon", case=case)
    return photon - inp.limit(p, noise_model="linear", case=case)


def _best(inp: Inputs, d: float, sh: str, pw: str) -> tuple[float, float, str]:
    """PWFS − SH limiting magnitude of a ``d`` m estimators system with estimators ``sh`` and
    ``pw`` (beyond the paper: lgswfs.stages.estimators); the note gives the paper's pair too."""
    e = inp.get(f"estimators/{inp.named('estimators', d)}")

    def lim(name: str) -> float:
        return inp.limit(e, estimator=name)

    a, b = lim(sh), lim(pw)
    return (
        b - a,
        0.0,
        f"SH {sh} {a:.2f}, PWFS {pw} {b:.2f}; with the paper's estimators (sh_wcog, pwfs) "
        f"{lim('pwfs') - lim('sh_wcog'):.2f}, at the design magnitude "
        f"{e.attrs['design_magnitude']:g}",
    )


def _best_ltao(inp: Inputs, sh: str, pw: str) -> tuple[float, float, str]:
    """SH − PWFS limiting magnitude of the 40 m estimators system's LTAO estimators (the
    paper's sign for LTAO); the note gives the LTAO stage's like-for-like pair too."""
    e = inp.get(f"estimators/{inp.named('estimators', 40.0)}")
    if "ltao_sh_crb" not in e["estimator"].values:
        raise NotComputedError("the 40 m estimators system has no n_lgs (no LTAO estimators)")
    a, b = inp.limit(e, estimator=sh), inp.limit(e, estimator=pw)
    note = f"SH {sh} {a:.2f}, PWFS {pw} {b:.2f} ({e.attrs['ltao_n_lgs']} LGS)"
    try:
        note += f"; with the paper's estimators (LTAO stage) {_ltao_diff(inp, 'sh_ltao', 'pwfs_ltao')[0]:.2f}"
    except NotComputedError:
        pass
    return a - b, 0.0, note


BEYOND = {
    "low": 0.0,
    "high": INF,
    "tolerance": "beyond the paper: the paper's conclusion (the PWFS ahead) survives if > 0",
}

BEYOND_LTAO = {
    "low": 0.0,
    "high": INF,
    "tolerance": "beyond the paper: the paper's conclusion (the SH system ahead) survives if > 0",
}


PAPER_ROUTE = {
    "sh_ltao": "sh_ltao_per_noise",
    "pwfs_ltao": "pwfs_ltao_slopes",
    "ingot_ltao": "ingot_ltao_slopes",
}
"""The LTAO systems in the paper's routes (lgswfs.stages.ltao): each noise with its own GLS
weights; the pyramid in slope space. The single sensors are the same in both."""


def _ltao_diff(inp: Inputs, a: str, b: str) -> tuple[float, float, str]:
    """Limiting magnitude of LTAO system ``a`` minus ``b``, like for like (the same estimator as
    the single sensors); the note gives the paper's routes too."""
    la, lb = _ltao_lim(inp, a), _ltao_lim(inp, b)
    note = f"{a} {la:.2f}, {b} {lb:.2f}"
    pa, pb = PAPER_ROUTE.get(a, a), PAPER_ROUTE.get(b, b)
    systems = inp.on_telescope("ltao", 40.0)["sensor_system"].values
    if (pa, pb) != (a, b) and pa in systems and pb in systems:
        note += (
            f"; in the paper's routes ({pa} − {pb}) {_ltao_lim(inp, pa) - _ltao_lim(inp, pb):.2f}"
        )
    return la - lb, 0.0, note


def _crossing(inp: Inputs) -> tuple[float, float, str]:
    ds = inp.on_telescope("ltao", 40.0)
    note = str(ds["ron_crossing_note"].sel(threshold=inp.fraction).values)
    if "ron_pwfs_overtakes_sh_paper_routes" in ds:
        paper = inp.limit(ds, "ron_pwfs_overtakes_sh_paper_routes")
        note += f"; in the paper's routes {paper:.2f} e⁻" if np.isfinite(paper) else ""
    return inp.limit(ds, "ron_pwfs_overtakes_sh"), 0.0, note


def _subelectron(inp: Inputs) -> tuple[float, float, str]:
    """SH LTAO minus the pyramid LTAO system with a sub-electron RON: the largest difference
    over the configured sub-electron RONs (the claim must hold over the range)."""
    ds = inp.on_telescope("ltao", 40.0)
    sh = _ltao_lim(inp, "sh_ltao")
    rons = ds["sub_electron_ron"].values
    diff = np.array(
        [sh - inp.limit(ds, "limiting_magnitude_subelectron", sub_electron_ron=r) for r in rons]
    )
    k = int(np.nanargmax(np.abs(diff)))
    each = ", ".join(f"{d:+.2f} at {r:g} e⁻" for r, d in zip(rons, diff, strict=True))
    return float(diff[k]), 0.0, f"largest over the sweep: {each}"


def _table2(inp: Inputs, family: str, noise: str) -> tuple[float, float, str]:
    ds = inp.on_telescope(f"asterism/{family}", 40.0)
    return float(ds.attrs[f"ratio_{noise}"]), 0.0, ""


def _gls_fraction_below(inp: Inputs, family: str, noise: str) -> tuple[float, float, str]:
    ds = inp.on_telescope(f"asterism/{family}", 40.0)
    v = np.concatenate([ds[f"normalised_var_{a}_{noise}"].values for a in "xy"])
    r = np.hypot(ds["subaperture_x"].values, ds["subaperture_y"].values)
    inner = np.concatenate([r < ds.attrs["diameter_m"] / 4] * 2)
    return (
        float((v < 1).mean()),
        0.0,
        f"largest {v.max():.2f}, mean {v.mean():.2f}, mean within D/4 of the axis {v[inner].mean():.2f}",
    )


def _fitting_strehl(inp: Inputs, d: float) -> tuple[float, float, str]:
    ds = inp.get(f"fitting/{inp.named('closed_loop', d)}")
    return (
        *_strehl(ds, "fitting"),
        f"σ²_fit = {float(ds['fitting']):.3f} rad², {ds.attrs['n_modes']} modes",
    )


def _weighting_trend(inp: Inputs, variable: str) -> tuple[float, float, str]:
    """Single SH: ``variable`` at the widest weighting of the conclusions study over that at the
    narrowest."""
    ds = inp.get("conclusions")
    w = ds["weighting_fwhm_arcsec"].values
    k = np.flatnonzero(np.isfinite(w))
    if k.size < 2:
        raise NotComputedError("the conclusions study has fewer than two SH weighting widths")
    lo, hi = k[np.argmin(w[k])], k[np.argmax(w[k])]
    v = ds[variable].sel(sensor_system="sh_single").values
    return float(v[hi] / v[lo]), 0.0, f"FWHM {w[hi]:g}″ over {w[lo]:g}″"


# --- the claims --------------------------------------------------------------------------------

PROFILE_NOTE = (
    "the paper's TopHatPeak sodium profile is not public; the pipeline uses a stand-in "
    "(config lgs.sodium_profile), see the conclusions study"
)


_TABLE2_SH_RON, _TABLE2_SH_PHOTON = TABLE_2["shack_hartmann"]
_TABLE2_PWFS_RON, _TABLE2_PWFS_PHOTON = TABLE_2["pyramid"]
_TABLE2_NOTE = "normalised by the same sensor with a non-elongated 1″ spot; " + PROFILE_NOTE
_GLS_NOTE = (
    "the reference is the round spot's variance averaged over subapertures; a mean above 1 "
    "near the axis is the same difference as appC.table2"
)

CLAIMS: tuple[Claim, ...] = (
    # abstract / §3.2 / §3.3: the two main conclusions and their companions
    Claim(
        id="abstract.scao_40m_pwfs_minus_sh",
        section="abstract, §3.2",
        statement="single WFS at 40 m: the PWFS limiting magnitude is around 1 mag higher than "
        "the SH's",
        paper="around 1",
        **_approx(1.0, 0.5, "around 1 magnitude"),
        unit="mag",
        compute=lambda i: _scao_gain(i, 40.0),
        note=PROFILE_NOTE,
    ),
    Claim(
        id="abstract.ltao_sh_minus_pwfs",
        section="abstract, §3.3, conclusions",
        statement="6 LGS + GLS at 40 m: the SH system's limiting magnitude is 0.3 mag higher "
        "than the PWFS system's",
        paper="0.3",
        **_plain(0.3, 1),
        unit="mag",
        compute=lambda i: _ltao_diff(i, "sh_ltao", "pwfs_ltao"),
        note="our SH's GLS RON variance is above the paper's (appC.table2_sh_ron); " + PROFILE_NOTE,
    ),
    Claim(
        id="abstract.ltao_subelectron_same",
        section="abstract, §3.3, conclusions",
        statement="with a sub-electron-RON PWFS the two LTAO systems perform almost identically "
        "(SH − PWFS)",
        paper="almost identical (0)",
        **_approx(0.0, 0.25, "almost identical"),
        unit="mag",
        compute=_subelectron,
        note="follows the 0.3 mag difference above",
    ),
    Claim(
        id="abstract.single_pwfs_beats_sh_8m",
        section="abstract, §3.1",
        statement="single WFS, same number of subapertures, 8 m: the PWFS outperforms the SH "
        "(PWFS − SH limiting magnitude, model)",
        paper="> 0",
        low=0.0,
        high=INF,
        tolerance="sign",
        unit="mag",
        compute=lambda i: (_cl_limit(i, 8.0, "pwfs_lgs") - _cl_limit(i, 8.0, "sh_lgs"), 0.0, ""),
    ),
    Claim(
        id="abstract.single_pwfs_beats_sh_16m",
        section="abstract, §3.1",
        statement="single WFS, same number of subapertures, 16 m: the PWFS outperforms the SH "
        "(PWFS − SH limiting magnitude, model)",
        paper="> 0",
        low=0.0,
        high=INF,
        tolerance="sign",
        unit="mag",
        compute=lambda i: (
            _cl_limit(i, 16.0, "pwfs_lgs") - _cl_limit(i, 16.0, "sh_lgs"),
            0.0,
            "",
        ),
    ),
    # §2.1 noise propagation through the loop
    Claim(
        id="sec2.1.delta",
        section="§2.1",
        statement="noise propagation factor δ of the integrator (gain 0.3, 2 frames)",
        paper="0.33",
        **_plain(0.33, 2),
        unit="1",
        compute=lambda i: (
            float(i.get("noise_propagation")["delta_transfer_function"]),
            0.0,
            "Σ h_k² of the discrete noise transfer function",
        ),
        note="0.33 is not the discrete transfer function's value; the E2E loops confirm the "
        "computed one",
    ),
    Claim(
        id="sec2.1.delta_e2e",
        section="§2.1, §3.1",
        statement="δ measured in the E2E LGS loops (8 and 16 m, SH and PWFS)",
        paper="0.33",
        **_plain(0.33, 2),
        unit="1",
        compute=_delta_measured,
        note="the loops agree with the computed 0.242, not 0.33",
    ),
    # §2.2 photometry
    Claim(
        id="sec2.2.photons_mag10_16m",
        section="§2.2 (Fig. 2 caption)",
        statement="at 1 kHz and magnitude 10, N_ph = 1.8e5 photons on the full 16 m pupil",
        paper="1.8e5",
        low=1.75e5,
        high=1.85e5,
        tolerance="quoted plainly: ± half a unit of the last digit (0.05e5)",
        unit="photon",
        compute=lambda i: (
            float(photons(i.cfg["photometry"], [10.0], circular(16.0))[0]),
            0.0,
            "zero point × area × 1 ms",
        ),
    ),
    # §2.3 sensitivities
    Claim(
        id="sec2.3.ratio_s_ron_8m",
        section="§2.3",
        statement="PWFS/SH sensitivity to RON, 8 m: on average 3 times",
        paper="on average 3",
        **_approx(3.0, 1.0, "on average 3"),
        unit="1",
        compute=lambda i: _ratio(i, "ratio_s_ron", 8.0),
    ),
    Claim(
        id="sec2.3.ratio_s_ron_40m",
        section="§2.3",
        statement="PWFS/SH sensitivity to RON, 40 m: up to 5 times",
        paper="up to 5",
        **_approx(5.0, 1.0, "up to 5"),
        unit="1",
        compute=lambda i: _ratio(i, "ratio_s_ron", 40.0),
        note="the pyramid at 40 m is the local model × the correction measured against the "
        "exact model at 8 m (ours; fig_SH_sRON states its error) against the paper's NGS matrix "
        "× convolutional optical gains (at 8 m within 3 % of the exact model on average for the "
        "LGS, up to 22 % on single modes: fig_pwfs_source_size); " + PROFILE_NOTE,
    ),
    Claim(
        id="sec2.3.ratio_s_gamma_8m",
        section="§2.3, conclusions",
        statement="PWFS/SH sensitivity to photon noise, 8 m: almost the same",
        paper="almost the same (1)",
        **_approx(1.0, 0.1, "almost the same"),
        unit="1",
        compute=lambda i: _ratio(i, "ratio_s_gamma", 8.0),
    ),
    Claim(
        id="sec2.3.ratio_s_gamma_16m",
        section="§2.3",
        statement="PWFS/SH sensitivity to photon noise, 16 m: around 1.2",
        paper="around 1.2",
        **_approx(1.2, 0.1, "around 1.2"),
        unit="1",
        compute=lambda i: _ratio(i, "ratio_s_gamma", 16.0),
    ),
    Claim(
        id="sec2.3.ratio_s_gamma_40m",
        section="§2.3, conclusions",
        statement="PWFS/SH sensitivity to photon noise, 40 m: approximately 1.7",
        paper="approximately 1.7",
        **_approx(1.7, 0.1, "approximately 1.7"),
        unit="1",
        compute=lambda i: _ratio(i, "ratio_s_gamma", 40.0),
        note="as ratio_s_ron_40m",
    ),
    Claim(
        id="sec2.3.sh_s_ron_falls_with_diameter",
        section="§2.3",
        statement="SH: the sensitivity to RON is lower on bigger telescopes (40 m / 8 m)",
        paper="< 1",
        low=0.0,
        high=1.0,
        tolerance="sign",
        unit="1",
        compute=lambda i: _sensitivity_trend(i, "sh"),
    ),
    Claim(
        id="sec2.3.pwfs_s_ron_falls_with_diameter",
        section="§2.3",
        statement="PWFS: the sensitivity to RON is lower on bigger telescopes (40 m / 8 m)",
        paper="< 1",
        low=0.0,
        high=1.0,
        tolerance="sign",
        unit="1",
        compute=lambda i: _sensitivity_trend(i, "pwfs"),
    ),
    Claim(
        id="sec2.3.wcog_wider_more_ron",
        section="§2.3, §3.1",
        statement="SH: a wider weighting mask increases the propagation of RON (V_RON, widest / "
        "narrowest)",
        paper="> 1",
        low=1.0,
        high=INF,
        tolerance="sign",
        unit="1",
        compute=lambda i: _weighting_trend(i, "v_ron"),
    ),
    Claim(
        id="sec2.3.wcog_wider_less_photon",
        section="§2.3, §3.1",
        statement="SH: a wider weighting mask reduces the propagation of photon noise (V_γ, "
        "widest / narrowest)",
        paper="< 1",
        low=0.0,
        high=1.0,
        tolerance="sign",
        unit="1",
        compute=lambda i: _weighting_trend(i, "v_photon"),
    ),
    Claim(
        id="sec2.3.harmoni_s_ron",
        section="§2.3",
        statement="HARMONI's 68×68, 1.15″/pix SH has a higher sensitivity to RON than the 80×80, "
        "0.5″/pix SH",
        paper="> 1",
        low=1.0,
        high=INF,
        tolerance="sign",
        unit="1",
        compute=lambda i: _harmoni(i, "s_ron"),
    ),
    Claim(
        id="sec2.3.harmoni_s_gamma",
        section="§2.3",
        statement="HARMONI's SH has a lower sensitivity to photon noise than the 80×80, "
        "0.5″/pix SH",
        paper="< 1",
        low=0.0,
        high=1.0,
        tolerance="sign",
        unit="1",
        compute=lambda i: _harmoni(i, "s_gamma"),
    ),
    Claim(
        id="sec2.3.harmoni_cropping",
        section="§2.3",
        statement="HARMONI's SH with a field that crops the most elongated spots (studies.harmoni "
        "cropped) against the same SH with a field that does not (limiting magnitude, cropped − "
        "uncropped)",
        paper="not modelled",
        low=float("nan"),
        high=float("nan"),
        tolerance="the paper does not model cropping: reported, no verdict",
        unit="mag",
        compute=_harmoni_cropping,
    ),
    # §3.1 end-to-end
    Claim(
        id="sec3.1.fitting_strehl_8m",
        section="§3.1",
        statement="fitting error alone limits the SR to around 20 % (8 m; the modal basis fitted "
        "to the 20 fit + alias screens)",
        paper="around 20 %",
        **_approx(0.20, 0.05, "around 20 %"),
        unit="1",
        compute=lambda i: _fitting_strehl(i, 8.0),
    ),
    Claim(
        id="sec3.1.fit_alias_strehl_8m",
        section="§3.1",
        statement="fitting + aliasing limit the SR to 10–15 % (8 m, 20 noiseless NGS PWFS loops)",
        paper="10–15 %",
        low=0.095,
        high=0.155,
        tolerance="quoted range ± half a unit of its last digit",
        unit="1",
        compute=lambda i: _fit_alias_strehl(i, 8.0),
    ),
    Claim(
        id="sec3.1.e2e_ngs_drop_8m",
        section="§3.1",
        statement="PWFS-NGS, 8 m: the E2E SR drops around 0.3 mag before the model (model − E2E "
        "limiting magnitude, each with its own noiseless level)",
        paper="around 0.3",
        **_approx(0.3, 0.1, "around 0.3"),
        unit="mag",
        compute=lambda i: _e2e_drop(i, 8.0),
        note="optical gains fall with the residual (non-linearity): its measured δ "
        "(noise_propagation.nc) is above the model's",
    ),
    Claim(
        id="sec3.1.fitting_strehl_16m",
        section="§3.1",
        statement="fitting error alone limits the SR to around 20 % (16 m; the modal basis "
        "fitted to the 20 fit + alias screens)",
        paper="around 20 %",
        **_approx(0.20, 0.05, "around 20 %"),
        unit="1",
        compute=lambda i: _fitting_strehl(i, 16.0),
    ),
    Claim(
        id="sec3.1.fit_alias_strehl_16m",
        section="§3.1",
        statement="fitting + aliasing limit the SR to 10–15 % (16 m, 20 noiseless NGS PWFS loops)",
        paper="10–15 %",
        low=0.095,
        high=0.155,
        tolerance="quoted range ± half a unit of its last digit",
        unit="1",
        compute=lambda i: _fit_alias_strehl(i, 16.0),
    ),
    Claim(
        id="sec3.1.e2e_ngs_drop_16m",
        section="§3.1",
        statement="PWFS-NGS, 16 m: the E2E SR drops around 0.3 mag before the model (model − E2E "
        "limiting magnitude, each with its own noiseless level)",
        paper="around 0.3",
        **_approx(0.3, 0.1, "around 0.3"),
        unit="mag",
        compute=lambda i: _e2e_drop(i, 16.0),
        note="optical gains fall with the residual (non-linearity): its measured δ "
        "(noise_propagation.nc) is above the model's",
    ),
    Claim(
        id="sec3.1.e2e_lgs_agree",
        section="§3.1",
        statement="LGS (SH and PWFS): E2E and model agree — measured δ / model δ",
        paper="good agreement (1)",
        low=1.0,
        high=1.0,
        tolerance="equal within 3 standard errors of the measurement",
        unit="1",
        compute=_delta_over_model,
    ),
    Claim(
        id="sec3.1.ngs_8m_limit",
        section="§3.1",
        statement="PWFS-NGS, 8 m: operates without a significant loss up to magnitude 12 (model "
        "SR at 90 % of its noise-free value)",
        paper="up to 12",
        **_approx(12.0, 0.5, "up to magnitude 12"),
        unit="mag",
        compute=lambda i: (
            _cl_limit(i, 8.0, "pwfs_ngs", fraction=0.9),
            0.0,
            "a 10 % loss taken as significant",
        ),
    ),
    Claim(
        id="sec3.1.ngs_size_independent",
        section="§3.1",
        statement="PWFS-NGS: almost the same evolution with magnitude at 16 m as at 8 m "
        "(16 m − 8 m)",
        paper="almost the same (0)",
        **_approx(0.0, 0.25, "almost the same"),
        unit="mag",
        compute=lambda i: (_cl_limit(i, 16.0, "pwfs_ngs") - _cl_limit(i, 8.0, "pwfs_ngs"), 0.0, ""),
    ),
    Claim(
        id="sec3.1.sh_lgs_16m_shift",
        section="§3.1",
        statement="SH-LGS: the 16 m curves are shifted around 1 mag to the left of the 8 m ones",
        paper="around 1",
        **_approx(1.0, 0.5, "around 1 magnitude"),
        unit="mag",
        compute=lambda i: (_cl_limit(i, 8.0, "sh_lgs") - _cl_limit(i, 16.0, "sh_lgs"), 0.0, ""),
    ),
    Claim(
        id="sec3.1.pwfs_lgs_16m_shift",
        section="§3.1",
        statement="PWFS-LGS: the 16 m curves are shifted around 1 mag to the left of the 8 m ones",
        paper="around 1",
        **_approx(1.0, 0.5, "around 1 magnitude"),
        unit="mag",
        compute=lambda i: (
            _cl_limit(i, 8.0, "pwfs_lgs") - _cl_limit(i, 16.0, "pwfs_lgs"),
            0.0,
            "",
        ),
    ),
    Claim(
        id="sec3.1.lgs_8m_photon_same",
        section="§3.1",
        statement="8 m, LGS: photon-noise-only curves of PWFS and SH nearly on top of each other "
        "(PWFS − SH)",
        paper="nearly on top (0)",
        **_approx(0.0, 0.25, "almost the same"),
        unit="mag",
        compute=lambda i: (
            _cl_limit(i, 8.0, "pwfs_lgs", "model_strehl_photon")
            - _cl_limit(i, 8.0, "sh_lgs", "model_strehl_photon"),
            0.0,
            "",
        ),
    ),
    Claim(
        id="sec3.1.pwfs_lgs_16m_photon_limited",
        section="§3.1",
        statement="16 m PWFS-LGS: photon-noise limited (photon-only − photon + RON limiting "
        "magnitude)",
        paper="almost the same (0)",
        **_approx(0.0, 0.25, "almost the same"),
        unit="mag",
        compute=lambda i: (
            _cl_limit(i, 16.0, "pwfs_lgs", "model_strehl_photon") - _cl_limit(i, 16.0, "pwfs_lgs"),
            0.0,
            "",
        ),
    ),
    # §3.2 40 m prediction
    Claim(
        id="sec3.2.pwfs_photon_limited",
        section="§3.2, conclusions",
        statement="40 m: the PWFS is photon-noise limited (photon-only − photon + RON limiting "
        "magnitude)",
        paper="photon limited (0)",
        **_approx(0.0, 0.25, "almost the same"),
        unit="mag",
        compute=lambda i: (_ron_loss(i, 40.0, "pwfs_lgs"), 0.0, ""),
    ),
    Claim(
        id="sec3.2.sh_ron_matters",
        section="§3.2, conclusions",
        statement="40 m: RON costs the SH more than the PWFS (SH − PWFS loss of limiting "
        "magnitude to RON)",
        paper="> 0",
        low=0.0,
        high=INF,
        tolerance="sign",
        unit="mag",
        compute=lambda i: (_ron_loss(i, 40.0, "sh_lgs") - _ron_loss(i, 40.0, "pwfs_lgs"), 0.0, ""),
    ),
    Claim(
        id="sec3.2.sh_lgs_in_return_band",
        section="§3.2",
        statement="40 m SH-LGS: its performance falls within the expected LGS return (magnitudes "
        "7–9)",
        paper="7–9",
        low=6.5,
        high=9.5,
        tolerance="the band ± 0.5 mag (its edges are not sharp)",
        unit="mag",
        compute=lambda i: (i.limit(_prediction(i, 40.0), case="sh_lgs"), 0.0, ""),
    ),
    Claim(
        id="sec3.2.pwfs_lgs_in_return_band",
        section="§3.2",
        statement="40 m PWFS-LGS: its performance falls within the expected LGS return "
        "(magnitudes 7–9)",
        paper="7–9",
        low=6.5,
        high=9.5,
        tolerance="the band ± 0.5 mag (its edges are not sharp)",
        unit="mag",
        compute=lambda i: (i.limit(_prediction(i, 40.0), case="pwfs_lgs"), 0.0, ""),
    ),
    Claim(
        id="sec3.2.harmoni_like_80x80",
        section="§3.2",
        statement="HARMONI's 68×68, 1.15″/pix SH behaves like the well-sampled 80×80 SH "
        "(HARMONI − 80×80 limiting magnitude)",
        paper="similar (0)",
        **_approx(0.0, 0.5, "a similar way"),
        unit="mag",
        compute=_harmoni_like_80,
    ),
    # §3.3 and App. C: LTAO
    Claim(
        id="appC.table2_sh_ron",
        section="§3.3 Table 2, App. C",
        statement="6 SH + 6 LGS + GLS, 40 m: normalised average signal variance, ron",
        paper=f"{_TABLE2_SH_RON:.2f}",
        **_plain(_TABLE2_SH_RON, 2),
        unit="1",
        compute=lambda i: _table2(i, "sh", "ron"),
        note=_TABLE2_NOTE,
    ),
    Claim(
        id="appC.table2_sh_photon",
        section="§3.3 Table 2, App. C",
        statement="6 SH + 6 LGS + GLS, 40 m: normalised average signal variance, photon",
        paper=f"{_TABLE2_SH_PHOTON:.2f}",
        **_plain(_TABLE2_SH_PHOTON, 2),
        unit="1",
        compute=lambda i: _table2(i, "sh", "photon"),
        note=_TABLE2_NOTE,
    ),
    Claim(
        id="appC.table2_pwfs_ron",
        section="§3.3 Table 2, App. C",
        statement="6 PWFS + 6 LGS + GLS, 40 m: normalised average signal variance, ron",
        paper=f"{_TABLE2_PWFS_RON:.2f}",
        **_plain(_TABLE2_PWFS_RON, 2),
        unit="1",
        compute=lambda i: _table2(i, "pwfs", "ron"),
        note=_TABLE2_NOTE,
    ),
    Claim(
        id="appC.table2_pwfs_photon",
        section="§3.3 Table 2, App. C",
        statement="6 PWFS + 6 LGS + GLS, 40 m: normalised average signal variance, photon",
        paper=f"{_TABLE2_PWFS_PHOTON:.2f}",
        **_plain(_TABLE2_PWFS_PHOTON, 2),
        unit="1",
        compute=lambda i: _table2(i, "pwfs", "photon"),
        note=_TABLE2_NOTE,
    ),
    Claim(
        id="appC.gls_better_than_round_sh_ron",
        section="§3.3, App. C",
        statement="SH, ron: with GLS each subaperture's variance is below that of a 1″ round spot "
        "(share of subapertures × axes below it)",
        paper="every subaperture (1)",
        low=0.995,
        high=1.0,
        tolerance="all, to rounding",
        unit="1",
        compute=lambda i: _gls_fraction_below(i, "sh", "ron"),
        note=_GLS_NOTE,
    ),
    Claim(
        id="appC.gls_better_than_round_sh_photon",
        section="§3.3, App. C",
        statement="SH, photon: with GLS each subaperture's variance is below that of a 1″ round "
        "spot (share of subapertures × axes below it)",
        paper="every subaperture (1)",
        low=0.995,
        high=1.0,
        tolerance="all, to rounding",
        unit="1",
        compute=lambda i: _gls_fraction_below(i, "sh", "photon"),
        note=_GLS_NOTE,
    ),
    Claim(
        id="appC.gls_better_than_round_pwfs_ron",
        section="§3.3, App. C",
        statement="PWFS, ron: with GLS each subaperture's variance is below that of a 1″ round "
        "spot (share of subapertures × axes below it)",
        paper="every subaperture (1)",
        low=0.995,
        high=1.0,
        tolerance="all, to rounding",
        unit="1",
        compute=lambda i: _gls_fraction_below(i, "pwfs", "ron"),
        note=_GLS_NOTE,
    ),
    Claim(
        id="appC.gls_better_than_round_pwfs_photon",
        section="§3.3, App. C",
        statement="PWFS, photon: with GLS each subaperture's variance is below that of a 1″ round "
        "spot (share of subapertures × axes below it)",
        paper="every subaperture (1)",
        low=0.995,
        high=1.0,
        tolerance="all, to rounding",
        unit="1",
        compute=lambda i: _gls_fraction_below(i, "pwfs", "photon"),
        note=_GLS_NOTE,
    ),
    Claim(
        id="sec3.3.sh_ltao_gain",
        section="§3.3, conclusions",
        statement="LTAO gain of the SH: 4.4 mag over the single SH",
        paper="4.4",
        **_plain(4.4, 1),
        unit="mag",
        compute=lambda i: _ltao_diff(i, "sh_ltao", "sh_single"),
        note="as abstract.ltao_sh_minus_pwfs",
    ),
    Claim(
        id="sec3.3.pwfs_ltao_gain",
        section="§3.3, conclusions",
        statement="LTAO gain of the PWFS: 3.2 mag over the single PWFS",
        paper="3.2",
        **_plain(3.2, 1),
        unit="mag",
        compute=lambda i: _ltao_diff(i, "pwfs_ltao", "pwfs_single"),
    ),
    Claim(
        id="sec3.3.sh_photon_saving",
        section="§3.3",
        statement="the SH LTAO system needs about 25 % fewer photons than the PWFS one "
        "(1 − 10^(−0.4 Δm))",
        paper="about 25 %",
        **_approx(0.25, 0.05, "about 25 %"),
        unit="1",
        compute=lambda i: (1 - 10 ** (-0.4 * _ltao_diff(i, "sh_ltao", "pwfs_ltao")[0]), 0.0, ""),
        note="follows abstract.ltao_sh_minus_pwfs",
    ),
    Claim(
        id="sec3.3.ron_crossing",
        section="§3.3",
        statement="the PWFS LTAO system is ahead of the SH one above 7 e⁻/pix/frame",
        paper="7",
        **_plain(7.0, 0),
        unit="e-",
        compute=_crossing,
        note="follows abstract.ltao_sh_minus_pwfs",
    ),
    Claim(
        id="sec3.3.ingot_minus_sh",
        section="§3.3, conclusions",
        statement="6 'Ingot' + GLS outperform the SH system by around 1 mag",
        paper="around 1",
        **_approx(1.0, 0.5, "around 1 magnitude"),
        unit="mag",
        compute=lambda i: _ltao_diff(i, "ingot_ltao", "sh_ltao"),
        note="follows abstract.ltao_sh_minus_pwfs",
    ),
    Claim(
        id="sec3.3.ltao_no_loss_at_return",
        section="§3.3",
        statement="both LTAO systems operate without significant loss at the expected return "
        "(limiting magnitude beyond 9, the band's faint end; the smaller of the two)",
        paper="> 9",
        low=9.0,
        high=INF,
        tolerance="bound",
        unit="mag",
        compute=lambda i: (min(_ltao_lim(i, "sh_ltao"), _ltao_lim(i, "pwfs_ltao")), 0.0, ""),
    ),
    # beyond the paper (results/estimators): each sensor at its best linear estimator
    Claim(
        id="beyond.scao_40m_pwfs_minus_sh_best",
        section="beyond (abstract, §3.2)",
        statement="single WFS at 40 m, each sensor at its best linear estimator of a design flux "
        "(SH: matched filter + noise-weighted modal reconstruction; PWFS: noise-weighted least "
        "squares): PWFS − SH limiting magnitude",
        paper="around 1 (with WCoG and least squares)",
        **BEYOND,
        unit="mag",
        compute=lambda i: _best(i, 40.0, "sh_matched_filter_weighted", "pwfs_weighted"),
    ),
    Claim(
        id="beyond.scao_40m_pwfs_minus_sh_matched_filter",
        section="beyond (abstract, §3.2)",
        statement="single WFS at 40 m, the SH with the matched filter and the pipeline's modal "
        "least squares against the paper's PWFS: PWFS − SH limiting magnitude",
        paper="around 1 (with WCoG)",
        **BEYOND,
        unit="mag",
        compute=lambda i: _best(i, 40.0, "sh_matched_filter", "pwfs"),
    ),
    Claim(
        id="beyond.scao_40m_pwfs_minus_sh_bound",
        section="beyond (abstract, §3.2)",
        statement="single WFS at 40 m, each sensor at the Cramér-Rao bound of its pixels (the SH "
        "in the tilt-only approximation): PWFS − SH limiting magnitude",
        paper="around 1 (with WCoG and least squares)",
        **BEYOND,
        unit="mag",
        compute=lambda i: _best(i, 40.0, "sh_crb", "pwfs_crb"),
    ),
    Claim(
        id="beyond.ltao_sh_minus_pwfs_best",
        section="beyond (abstract, §3.3)",
        statement="6 LGS at 40 m, each sensor at its best linear estimator of a design flux, the "
        "pixels of all the LGS used together (SH: each LGS's matched filter, slopes combined "
        "with their noise weights; PWFS: all intensities, noise-weighted least squares): SH − "
        "PWFS limiting magnitude",
        paper="0.3 (with WCoG + GLS and the pyramid's slopes)",
        **BEYOND_LTAO,
        unit="mag",
        compute=lambda i: _best_ltao(i, "ltao_sh_matched_filter_weighted", "ltao_pwfs_weighted"),
    ),
    Claim(
        id="beyond.ltao_sh_minus_pwfs_bound",
        section="beyond (abstract, §3.3)",
        statement="6 LGS at 40 m, each sensor at the Cramér-Rao bound of the pixels of all its "
        "LGS: SH − PWFS limiting magnitude",
        paper="0.3 (with WCoG + GLS and the pyramid's slopes)",
        **BEYOND_LTAO,
        unit="mag",
        compute=lambda i: _best_ltao(i, "ltao_sh_crb", "ltao_pwfs_crb"),
    ),
)
"""Every claim, in the paper's order; the rows ``beyond.*`` (not in the paper) last."""
