"""The claims table: every headline number of the paper next to the value the pipeline computed.

Each :class:`Claim` quotes the paper (abstract, §2.1–2.3, §3.1–3.3, conclusions, App. C), states
the interval of values that agree with it (the quoted value widened by a tolerance whose basis is
written in the row), and computes its value from the pipeline's datasets. The verdict is

- ``agrees`` when the computed value, widened by 3 of its standard errors (E2E quantities only),
  meets the interval;
- ``differs`` otherwise (the row's note gives the known cause);
- ``not computed`` when an input is missing — the configuration has no telescope of the claim's
  diameter, or a dataset was not made — with the reason; never a placeholder.

Tolerances, unless a row says otherwise: a number quoted plainly agrees within half a unit of its
last digit; "about / around / ≈" within the stated width; "almost the same" within 0.25 mag.

Claims find their systems by telescope diameter, not by name, so a configuration with other
names (or the quick profile, whose telescopes are 4 and 12 m) reports what it can compute.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import xarray as xr

from ..performance import limiting_magnitude
from ..photometry import photons
from . import asterism

INF = float("inf")
FAMILY_SENSOR = {"sh": "shack_hartmann", "pwfs": "pyramid"}


class NotComputedError(Exception):
    """An input of a claim is missing; the message is the reason."""


@dataclass(frozen=True)
class Claim:
    """One headline number of the paper.

    Parameters
    ----------
    id : str
        Stable identifier, ``<section>.<what>``.
    section : str
        Where the paper states it.
    statement : str
        The claim, in the paper's words where possible.
    paper : str
        The value as quoted.
    low, high : float
        Interval of agreeing values (the quoted value and its tolerance).
    tolerance : str
        Basis of ``low``/``high``.
    unit : str
        Unit of the value.
    compute : callable
        ``compute(inputs) -> (value, standard error, note)``; raises :class:`NotComputedError`.
    note : str
        Known cause of a difference.
    """

    id: str
    section: str
    statement: str
    paper: str
    low: float
    high: float
    tolerance: str
    unit: str
    compute: Callable[[Inputs], tuple[float, float, str]]
    note: str = ""


class Inputs:
    """The datasets and the config slice a claim reads, with lookups that raise
    :class:`NotComputedError` with the reason."""

    def __init__(self, cfg: Mapping[str, Any], datasets: Mapping[str, xr.Dataset]) -> None:
        self.cfg = cfg
        self.datasets = datasets

    def get(self, key: str) -> xr.Dataset:
        """The dataset ``key`` (e.g. ``closed_loop/8m/sh_lgs``)."""
        if key not in self.datasets:
            raise NotComputedError(f"{key} was not computed in this configuration")
        return self.datasets[key]

    def on_telescope(self, key: str, diameter: float) -> xr.Dataset:
        """The dataset ``key``, which must be of a ``diameter`` m telescope (attribute
        ``diameter_m``)."""
        ds = self.get(key)
        if abs(ds.attrs["diameter_m"] - diameter) > 1e-6:
            raise NotComputedError(
                f"{key} is on a {ds.attrs['diameter_m']:g} m telescope, not {diameter:g} m"
            )
        return ds

    def named(self, kind: str, diameter: float) -> str:
        """The name of the configured ``kind`` (``closed_loop``, ``predictions``,
        ``sensitivity``) system on a telescope of ``diameter`` m."""
        for name, d in self.cfg[kind].items():
            if abs(d - diameter) < 1e-6:
                return name
        have = ", ".join(f"{n} ({d:g} m)" for n, d in self.cfg[kind].items()) or "none"
        raise NotComputedError(
            f"no {diameter:g} m {kind} system in this configuration (configured: {have})"
        )


def _plain(value: float, decimals: int) -> tuple[float, float, str]:
    h = 0.5 * 10.0 ** (-decimals)
    return value - h, value + h, f"quoted plainly: ± half a unit of the last digit ({h:g})"


def _approx(value: float, width: float, words: str) -> tuple[float, float, str]:
    return value - width, value + width, f"'{words}': ± {width:g}"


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
    own = variable in ("e2e_strehl", "model_strehl_own_noiseless")
    noise_free = ds.attrs["noiseless_residual" if own else "fit_alias"]
    f = inp.cfg["limiting_fraction"] if fraction is None else fraction
    return _limit(ds, variable, f * np.exp(-noise_free))


def _prediction(inp: Inputs, d: float) -> xr.Dataset:
    return inp.get(f"prediction/{inp.named('predictions', d)}")


def _ltao_lim(inp: Inputs, system: str, d: float = 40.0) -> float:
    return float(inp.on_telescope("ltao", d)["limiting_magnitude"].sel(system=system))


def _ratio(inp: Inputs, variable: str, d: float) -> tuple[float, float, str]:
    name = inp.named("sensitivity", d)
    return float(inp.get("ratios")[variable].sel(telescope=name)), 0.0, ""


def _mean_ratio(a: xr.Dataset, b: xr.Dataset, variable: str) -> tuple[float, float, str]:
    """Mean ``variable`` of ``a`` over that of ``b``, over their common modes 4 … n (tip, tilt
    and focus are left to the NGS loop)."""
    n = min(a.sizes["mode"], b.sizes["mode"])
    r = float(a[variable].values[3:n].mean() / b[variable].values[3:n].mean())
    return r, 0.0, f"mean over modes 4–{n}"


def _sensitivity_trend(inp: Inputs, family: str) -> tuple[float, float, str]:
    big = inp.get(f"sensitivity/{family}/{inp.named('sensitivity', 40.0)}")
    small = inp.get(f"sensitivity/{family}/{inp.named('sensitivity', 8.0)}")
    return _mean_ratio(big, small, "s_ron")


def _harmoni(inp: Inputs, variable: str) -> tuple[float, float, str]:
    h, ref = inp.get("sensitivity/sh/harmoni"), inp.get("sensitivity/sh/harmoni_reference")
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
    model = _cl_limit(inp, d, "pwfs_ngs", "model_strehl_own_noiseless")
    e2e = _cl_limit(inp, d, "pwfs_ngs", "e2e_strehl")
    return (
        model - e2e,
        0.0,
        f"model {model:.2f}, E2E {e2e:.2f} (log-SR interpolation between integer magnitudes)",
    )


def _scao_gain(inp: Inputs, d: float) -> tuple[float, float, str]:
    lim = _prediction(inp, d)["limiting_magnitude"]
    sh, pw = float(lim.sel(case="sh_lgs")), float(lim.sel(case="pwfs_lgs"))
    return pw - sh, 0.0, f"SH {sh:.2f}, PWFS {pw:.2f}"


def _harmoni_like_80(inp: Inputs) -> tuple[float, float, str]:
    name = inp.cfg.get("harmoni_prediction")
    if name is None:
        raise NotComputedError("no predictions system uses the 'harmoni' SH design")
    h = float(inp.get(f"prediction/{name}")["limiting_magnitude"].sel(case="sh_lgs"))
    ref = float(_prediction(inp, 40.0)["limiting_magnitude"].sel(case="sh_lgs"))
    return h - ref, 0.0, f"HARMONI SH {h:.2f}, 80×80 SH {ref:.2f}"


def _ron_loss(inp: Inputs, d: float, case: str) -> float:
    p = _prediction(inp, d)
    return float(
        p["limiting_magnitude_photon"].sel(case=case) - p["limiting_magnitude"].sel(case=case)
    )


def _ltao_diff(inp: Inputs, a: str, b: str) -> tuple[float, float, str]:
    la, lb = _ltao_lim(inp, a), _ltao_lim(inp, b)
    return la - lb, 0.0, f"{a} {la:.2f}, {b} {lb:.2f}"


def _crossing(inp: Inputs) -> tuple[float, float, str]:
    ds = inp.on_telescope("ltao", 40.0)
    return float(ds.attrs["ron_pwfs_overtakes_sh"]), 0.0, str(ds.attrs.get("ron_crossing_note", ""))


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
    v = ds[variable].sel(system="sh_single").values
    return float(v[hi] / v[lo]), 0.0, f"FWHM {w[hi]:g}″ over {w[lo]:g}″"


# --- the claims --------------------------------------------------------------------------------

PROFILE_NOTE = (
    "the paper's TopHatPeak sodium profile is not public; the pipeline uses a stand-in "
    "(config lgs.sodium_profile), see the conclusions study"
)


def _claims() -> list[Claim]:
    c: list[Claim] = []

    def add(id_, section, statement, paper, interval, unit, compute, note=""):
        c.append(Claim(id_, section, statement, paper, *interval, unit, compute, note))

    def const(v):
        return lambda inp: (v, 0.0, "")

    # abstract / §3.2 / §3.3: the two main conclusions and their companions
    add(
        "abstract.scao_40m_pwfs_minus_sh",
        "abstract, §3.2",
        "single WFS at 40 m: the PWFS limiting magnitude is around 1 mag higher than the SH's",
        "around 1",
        _approx(1.0, 0.5, "around 1 magnitude"),
        "mag",
        lambda i: _scao_gain(i, 40.0),
        PROFILE_NOTE,
    )
    add(
        "abstract.ltao_sh_minus_pwfs",
        "abstract, §3.3, conclusions",
        "6 LGS + GLS at 40 m: the SH system's limiting magnitude is 0.3 mag higher than the PWFS system's",
        "0.3",
        _plain(0.3, 1),
        "mag",
        lambda i: _ltao_diff(i, "sh_ltao", "pwfs_ltao"),
        "our SH's GLS RON variance is above the paper's (appC.table2_sh_ron); " + PROFILE_NOTE,
    )
    add(
        "abstract.ltao_subelectron_same",
        "abstract, §3.3, conclusions",
        "with a sub-electron-RON PWFS the two LTAO systems perform almost identically (SH − PWFS)",
        "almost identical (0)",
        _approx(0.0, 0.25, "almost identical"),
        "mag",
        lambda i: _ltao_diff(i, "sh_ltao", "pwfs_ltao_subelectron"),
        "follows the 0.3 mag difference above",
    )
    for d in (8.0, 16.0):
        add(
            f"abstract.single_pwfs_beats_sh_{d:g}m",
            "abstract, §3.1",
            f"single WFS, same number of subapertures, {d:g} m: the PWFS outperforms the SH "
            "(PWFS − SH limiting magnitude, model)",
            "> 0",
            (0.0, INF, "sign"),
            "mag",
            lambda i, d=d: (_cl_limit(i, d, "pwfs_lgs") - _cl_limit(i, d, "sh_lgs"), 0.0, ""),
        )

    # §2.1 noise propagation through the loop
    add(
        "sec2.1.delta",
        "§2.1",
        "noise propagation factor δ of the integrator (gain 0.3, 2 frames)",
        "0.33",
        _plain(0.33, 2),
        "1",
        lambda i: (
            float(i.get("noise_propagation")["delta_transfer_function"]),
            0.0,
            "Σ h_k² of the discrete noise transfer function",
        ),
        "0.33 is not the discrete transfer function's value; the E2E loops confirm the computed one",
    )
    add(
        "sec2.1.delta_e2e",
        "§2.1, §3.1",
        "δ measured in the E2E LGS loops (8 and 16 m, SH and PWFS)",
        "0.33",
        _plain(0.33, 2),
        "1",
        _delta_measured,
        "the loops agree with the computed 0.242, not 0.33",
    )

    # §2.2 photometry
    add(
        "sec2.2.photons_mag10_16m",
        "§2.2 (Fig. 2 caption)",
        "at 1 kHz and magnitude 10, N_ph = 1.8e5 photons on the full 16 m pupil",
        "1.8e5",
        (1.75e5, 1.85e5, "quoted plainly: ± half a unit of the last digit (0.05e5)"),
        "photon",
        lambda i: (
            float(photons(i.cfg["photometry"], [10.0], 16.0)[0]),
            0.0,
            "zero point × area × 1 ms",
        ),
    )

    # §2.3 sensitivities
    add(
        "sec2.3.ratio_s_ron_8m",
        "§2.3",
        "PWFS/SH sensitivity to RON, 8 m: on average 3 times",
        "on average 3",
        _approx(3.0, 1.0, "on average 3"),
        "1",
        lambda i: _ratio(i, "ratio_s_ron", 8.0),
    )
    add(
        "sec2.3.ratio_s_ron_40m",
        "§2.3",
        "PWFS/SH sensitivity to RON, 40 m: up to 5 times",
        "up to 5",
        _approx(5.0, 1.0, "up to 5"),
        "1",
        lambda i: _ratio(i, "ratio_s_ron", 40.0),
        "the pyramid at 40 m is the local model × the correction measured against the exact "
        "model at 8 m (ours; fig_SH_sRON states its error) against the paper's NGS matrix × "
        "convolutional optical gains (at 8 m within 3 % of the exact model on average for the "
        "LGS, up to 22 % on single modes: fig_pwfs_source_size); " + PROFILE_NOTE,
    )
    add(
        "sec2.3.ratio_s_gamma_8m",
        "§2.3, conclusions",
        "PWFS/SH sensitivity to photon noise, 8 m: almost the same",
        "almost the same (1)",
        _approx(1.0, 0.1, "almost the same"),
        "1",
        lambda i: _ratio(i, "ratio_s_gamma", 8.0),
    )
    add(
        "sec2.3.ratio_s_gamma_16m",
        "§2.3",
        "PWFS/SH sensitivity to photon noise, 16 m: around 1.2",
        "around 1.2",
        _approx(1.2, 0.1, "around 1.2"),
        "1",
        lambda i: _ratio(i, "ratio_s_gamma", 16.0),
    )
    add(
        "sec2.3.ratio_s_gamma_40m",
        "§2.3, conclusions",
        "PWFS/SH sensitivity to photon noise, 40 m: approximately 1.7",
        "approximately 1.7",
        _approx(1.7, 0.1, "approximately 1.7"),
        "1",
        lambda i: _ratio(i, "ratio_s_gamma", 40.0),
        "as ratio_s_ron_40m",
    )
    for fam, label in (("sh", "SH"), ("pwfs", "PWFS")):
        add(
            f"sec2.3.{fam}_s_ron_falls_with_diameter",
            "§2.3",
            f"{label}: the sensitivity to RON is lower on bigger telescopes (40 m / 8 m)",
            "< 1",
            (0.0, 1.0, "sign"),
            "1",
            lambda i, fam=fam: _sensitivity_trend(i, fam),
        )
    add(
        "sec2.3.wcog_wider_more_ron",
        "§2.3, §3.1",
        "SH: a wider weighting mask increases the propagation of RON (V_RON, widest / narrowest)",
        "> 1",
        (1.0, INF, "sign"),
        "1",
        lambda i: _weighting_trend(i, "v_ron"),
    )
    add(
        "sec2.3.wcog_wider_less_photon",
        "§2.3, §3.1",
        "SH: a wider weighting mask reduces the propagation of photon noise (V_γ, widest / narrowest)",
        "< 1",
        (0.0, 1.0, "sign"),
        "1",
        lambda i: _weighting_trend(i, "v_photon"),
    )
    add(
        "sec2.3.harmoni_s_ron",
        "§2.3",
        "HARMONI's 68×68, 1.15″/pix SH has a higher sensitivity to RON than the 80×80, 0.5″/pix SH",
        "> 1",
        (1.0, INF, "sign"),
        "1",
        lambda i: _harmoni(i, "s_ron"),
    )
    add(
        "sec2.3.harmoni_s_gamma",
        "§2.3",
        "HARMONI's SH has a lower sensitivity to photon noise than the 80×80, 0.5″/pix SH",
        "< 1",
        (0.0, 1.0, "sign"),
        "1",
        lambda i: _harmoni(i, "s_gamma"),
    )

    # §3.1 end-to-end
    for d in (8.0, 16.0):
        add(
            f"sec3.1.fitting_strehl_{d:g}m",
            "§3.1",
            f"fitting error alone limits the SR to around 20 % ({d:g} m; the modal basis fitted to "
            "the 20 fit + alias screens)",
            "around 20 %",
            _approx(0.20, 0.05, "around 20 %"),
            "1",
            lambda i, d=d: _fitting_strehl(i, d),
        )
        add(
            f"sec3.1.fit_alias_strehl_{d:g}m",
            "§3.1",
            f"fitting + aliasing limit the SR to 10–15 % ({d:g} m, 20 noiseless NGS PWFS loops)",
            "10–15 %",
            (0.095, 0.155, "quoted range ± half a unit of its last digit"),
            "1",
            lambda i, d=d: _fit_alias_strehl(i, d),
        )
        add(
            f"sec3.1.e2e_ngs_drop_{d:g}m",
            "§3.1",
            f"PWFS-NGS, {d:g} m: the E2E SR drops around 0.3 mag before the model "
            "(model − E2E limiting magnitude, each with its own noiseless level)",
            "around 0.3",
            _approx(0.3, 0.1, "around 0.3"),
            "mag",
            lambda i, d=d: _e2e_drop(i, d),
            "optical gains fall with the residual (non-linearity): its measured δ "
            "(noise_propagation.nc) is above the model's",
        )
    add(
        "sec3.1.e2e_lgs_agree",
        "§3.1",
        "LGS (SH and PWFS): E2E and model agree — measured δ / model δ",
        "good agreement (1)",
        (1.0, 1.0, "equal within 3 standard errors of the measurement"),
        "1",
        _delta_over_model,
    )
    add(
        "sec3.1.ngs_8m_limit",
        "§3.1",
        "PWFS-NGS, 8 m: operates without a significant loss up to magnitude 12 (model SR at 90 % "
        "of its noise-free value)",
        "up to 12",
        _approx(12.0, 0.5, "up to magnitude 12"),
        "mag",
        lambda i: (
            _cl_limit(i, 8.0, "pwfs_ngs", fraction=0.9),
            0.0,
            "a 10 % loss taken as significant",
        ),
    )
    add(
        "sec3.1.ngs_size_independent",
        "§3.1",
        "PWFS-NGS: almost the same evolution with magnitude at 16 m as at 8 m (16 m − 8 m)",
        "almost the same (0)",
        _approx(0.0, 0.25, "almost the same"),
        "mag",
        lambda i: (_cl_limit(i, 16.0, "pwfs_ngs") - _cl_limit(i, 8.0, "pwfs_ngs"), 0.0, ""),
    )
    for case, label in (("sh_lgs", "SH"), ("pwfs_lgs", "PWFS")):
        add(
            f"sec3.1.{case}_16m_shift",
            "§3.1",
            f"{label}-LGS: the 16 m curves are shifted around 1 mag to the left of the 8 m ones",
            "around 1",
            _approx(1.0, 0.5, "around 1 magnitude"),
            "mag",
            lambda i, case=case: (_cl_limit(i, 8.0, case) - _cl_limit(i, 16.0, case), 0.0, ""),
        )
    add(
        "sec3.1.lgs_8m_photon_same",
        "§3.1",
        "8 m, LGS: photon-noise-only curves of PWFS and SH nearly on top of each other (PWFS − SH)",
        "nearly on top (0)",
        _approx(0.0, 0.25, "almost the same"),
        "mag",
        lambda i: (
            _cl_limit(i, 8.0, "pwfs_lgs", "model_strehl_photon")
            - _cl_limit(i, 8.0, "sh_lgs", "model_strehl_photon"),
            0.0,
            "",
        ),
    )
    add(
        "sec3.1.pwfs_lgs_16m_photon_limited",
        "§3.1",
        "16 m PWFS-LGS: photon-noise limited (photon-only − photon + RON limiting magnitude)",
        "almost the same (0)",
        _approx(0.0, 0.25, "almost the same"),
        "mag",
        lambda i: (
            _cl_limit(i, 16.0, "pwfs_lgs", "model_strehl_photon") - _cl_limit(i, 16.0, "pwfs_lgs"),
            0.0,
            "",
        ),
    )

    # §3.2 40 m prediction
    add(
        "sec3.2.pwfs_photon_limited",
        "§3.2, conclusions",
        "40 m: the PWFS is photon-noise limited (photon-only − photon + RON limiting magnitude)",
        "photon limited (0)",
        _approx(0.0, 0.25, "almost the same"),
        "mag",
        lambda i: (_ron_loss(i, 40.0, "pwfs_lgs"), 0.0, ""),
    )
    add(
        "sec3.2.sh_ron_matters",
        "§3.2, conclusions",
        "40 m: RON costs the SH more than the PWFS (SH − PWFS loss of limiting magnitude to RON)",
        "> 0",
        (0.0, INF, "sign"),
        "mag",
        lambda i: (_ron_loss(i, 40.0, "sh_lgs") - _ron_loss(i, 40.0, "pwfs_lgs"), 0.0, ""),
    )
    for case, label in (("sh_lgs", "SH"), ("pwfs_lgs", "PWFS")):
        add(
            f"sec3.2.{case}_in_return_band",
            "§3.2",
            f"40 m {label}-LGS: its performance falls within the expected LGS return (magnitudes 7–9)",
            "7–9",
            (6.5, 9.5, "the band ± 0.5 mag (its edges are not sharp)"),
            "mag",
            lambda i, case=case: (
                float(_prediction(i, 40.0)["limiting_magnitude"].sel(case=case)),
                0.0,
                "",
            ),
        )

    add(
        "sec3.2.harmoni_like_80x80",
        "§3.2",
        "HARMONI's 68×68, 1.15″/pix SH behaves like the well-sampled 80×80 SH (HARMONI − 80×80 "
        "limiting magnitude)",
        "similar (0)",
        _approx(0.0, 0.5, "a similar way"),
        "mag",
        _harmoni_like_80,
    )
    # §3.3 and App. C: LTAO
    for fam, label in (("sh", "SH"), ("pwfs", "PWFS")):
        for noise in ("ron", "photon"):
            v = asterism.PAPER_TABLE_2[FAMILY_SENSOR[fam]][noise == "photon"]
            add(
                f"appC.table2_{fam}_{noise}",
                "§3.3 Table 2, App. C",
                f"6 {label} + 6 LGS + GLS, 40 m: normalised average signal variance, {noise}",
                f"{v:.2f}",
                _plain(v, 2),
                "1",
                lambda i, fam=fam, noise=noise: _table2(i, fam, noise),
                "normalised by the same sensor with a non-elongated 1″ spot; " + PROFILE_NOTE,
            )
    for fam, label in (("sh", "SH"), ("pwfs", "PWFS")):
        for noise in ("ron", "photon"):
            add(
                f"appC.gls_better_than_round_{fam}_{noise}",
                "§3.3, App. C",
                f"{label}, {noise}: with GLS each subaperture's variance is below that of a 1″ "
                "round spot (share of subapertures × axes below it)",
                "every subaperture (1)",
                (0.995, 1.0, "all, to rounding"),
                "1",
                lambda i, fam=fam, noise=noise: _gls_fraction_below(i, fam, noise),
                "the reference is the round spot's variance averaged over subapertures, so "
                "partially lit edge subapertures exceed it; a mean above 1 near the axis is the "
                "same difference as appC.table2",
            )
    add(
        "sec3.3.sh_ltao_gain",
        "§3.3, conclusions",
        "LTAO gain of the SH: 4.4 mag over the single SH",
        "4.4",
        _plain(4.4, 1),
        "mag",
        lambda i: _ltao_diff(i, "sh_ltao", "sh_single"),
        "as abstract.ltao_sh_minus_pwfs",
    )
    add(
        "sec3.3.pwfs_ltao_gain",
        "§3.3, conclusions",
        "LTAO gain of the PWFS: 3.2 mag over the single PWFS",
        "3.2",
        _plain(3.2, 1),
        "mag",
        lambda i: _ltao_diff(i, "pwfs_ltao", "pwfs_single"),
    )
    add(
        "sec3.3.sh_photon_saving",
        "§3.3",
        "the SH LTAO system needs about 25 % fewer photons than the PWFS one (1 − 10^(−0.4 Δm))",
        "about 25 %",
        _approx(0.25, 0.05, "about 25 %"),
        "1",
        lambda i: (1 - 10 ** (-0.4 * _ltao_diff(i, "sh_ltao", "pwfs_ltao")[0]), 0.0, ""),
        "follows abstract.ltao_sh_minus_pwfs",
    )
    add(
        "sec3.3.ron_crossing",
        "§3.3",
        "the PWFS LTAO system is ahead of the SH one above 7 e⁻/pix/frame",
        "7",
        _plain(7.0, 0),
        "e-",
        _crossing,
        "follows abstract.ltao_sh_minus_pwfs",
    )
    add(
        "sec3.3.ingot_minus_sh",
        "§3.3, conclusions",
        "6 'Ingot' + GLS outperform the SH system by around 1 mag",
        "around 1",
        _approx(1.0, 0.5, "around 1 magnitude"),
        "mag",
        lambda i: _ltao_diff(i, "ingot_ltao", "sh_ltao"),
        "follows abstract.ltao_sh_minus_pwfs",
    )
    add(
        "sec3.3.ltao_no_loss_at_return",
        "§3.3",
        "both LTAO systems operate without significant loss at the expected return (limiting "
        "magnitude beyond 9, the band's faint end; the smaller of the two)",
        "> 9",
        (9.0, INF, "bound"),
        "mag",
        lambda i: (min(_ltao_lim(i, "sh_ltao"), _ltao_lim(i, "pwfs_ltao")), 0.0, ""),
    )
    return c


CLAIMS = _claims()
"""Every claim, in the paper's order."""

STUDY_ROWS = {
    "abstract.scao_40m_pwfs_minus_sh": "scao_pwfs_minus_sh",
    "abstract.ltao_sh_minus_pwfs": "ltao_sh_minus_pwfs",
}
"""Claims whose spread over the conclusions study is reported (claim id → study variable)."""


def verdict(value: float, sem: float, low: float, high: float) -> str:
    """``agrees`` if [value − 3 sem, value + 3 sem] meets [low, high], else ``differs``."""
    if not np.isfinite(value):
        return "differs"
    return "agrees" if value + 3 * sem >= low and value - 3 * sem <= high else "differs"


def table(cfg: Mapping[str, Any], datasets: Mapping[str, xr.Dataset]) -> xr.Dataset:
    """The claims table as a dataset with one row per claim.

    Parameters
    ----------
    cfg : mapping
        :func:`lgswfs.config.claims_slice`: names → diameters of the ``sensitivity``,
        ``closed_loop`` and ``predictions`` systems; ``photometry``; ``limiting_fraction``.
    datasets : mapping
        Key → dataset, for whatever this configuration computed: ``ratios``,
        ``sensitivity/{sh,pwfs}/<design>``, ``sensitivity/sh/harmoni``,
        ``sensitivity/sh/harmoni_reference``, ``closed_loop/<system>/<case>``,
        ``fit_alias/<system>``, ``fitting/<system>``, ``noise_propagation``, ``prediction/<system>``,
        ``ltao``, ``asterism/{sh,pwfs}``, ``conclusions``.
    """
    inp = Inputs(cfg, datasets)
    rows = []
    for cl in CLAIMS:
        try:
            value, sem, detail = cl.compute(inp)
            v = verdict(value, sem, cl.low, cl.high)
            note = "; ".join(x for x in (detail, cl.note if v == "differs" else "") if x)
        except NotComputedError as err:
            value, sem, v, note = np.nan, np.nan, "not computed", str(err)
        lo = hi = np.nan
        study_verdict = ""
        if cl.id in STUDY_ROWS and "conclusions" in datasets and v != "not computed":
            y = datasets["conclusions"][STUDY_ROWS[cl.id]].values
            lo, hi = float(np.nanmin(y)), float(np.nanmax(y))
            n_agree = sum(verdict(float(x), 0.0, cl.low, cl.high) == "agrees" for x in y)
            study_verdict = f"agrees in {n_agree} of {y.size} configurations"
        rows.append((cl, value, sem, v, note, lo, hi, study_verdict))
    n = len(rows)

    def col(values, long_name, units="1"):
        return (
            "claim",
            np.asarray(values, dtype=object if isinstance(values[0], str) else float),
            {"units": units, "long_name": long_name},
        )

    return xr.Dataset(
        {
            "section": col([r[0].section for r in rows], "where the paper states it"),
            "statement": col([r[0].statement for r in rows], "the claim"),
            "paper_value": col([r[0].paper for r in rows], "the value as the paper quotes it"),
            "accepted_low": col(
                [r[0].low for r in rows], "lowest value that agrees with the paper"
            ),
            "accepted_high": col(
                [r[0].high for r in rows], "highest value that agrees with the paper"
            ),
            "tolerance": col([r[0].tolerance for r in rows], "basis of the accepted interval"),
            "computed": col([r[1] for r in rows], "value computed by the pipeline"),
            "computed_sem": col(
                [r[2] for r in rows],
                "standard error of the computed value (E2E only; 0 for model values)",
            ),
            "unit": col([r[0].unit for r in rows], "unit of paper and computed values"),
            "verdict": col([r[3] for r in rows], "agrees / differs / not computed"),
            "note": col(
                [r[4] for r in rows],
                "detail, the reason it was not computed, or the known cause of a difference",
            ),
            "study_low": col(
                [r[5] for r in rows], "lowest value over the conclusions study's configurations"
            ),
            "study_high": col(
                [r[6] for r in rows], "highest value over the conclusions study's configurations"
            ),
            "study_verdict": col(
                [r[7] for r in rows], "in how many of the study's configurations the claim holds"
            ),
        },
        coords={
            "claim": (
                "claim",
                np.array([r[0].id for r in rows], dtype=object),
                {"units": "1", "long_name": "claim identifier"},
            ),
        },
        attrs={
            "n_claims": n,
            "n_agree": sum(r[3] == "agrees" for r in rows),
            "n_differ": sum(r[3] == "differs" for r in rows),
            "n_not_computed": sum(r[3] == "not computed" for r in rows),
        },
    )
