"""How the paper's two main conclusions move with the sodium profile and the SH weighting width.

The two conclusions (paper abstract, §3.2, §3.3) are differences of limiting magnitudes at the
LTAO system's telescope (40 m in the paper's configuration):

- ``scao_pwfs_minus_sh``: a single pyramid against a single SH, both with the LGS (paper: ≈ +1);
- ``ltao_sh_minus_pwfs``: 6 SH against 6 pyramids combined by GLS (paper: +0.3), each with the
  single sensor's estimator (:mod:`lgswfs.stages.ltao`).

Both at each limiting-magnitude threshold (``threshold``).

A *variant* is a named override of the configuration (:func:`lgswfs.pipeline.config.variant_overrides`):
the ``conclusions_study`` section makes one per sodium profile (``lgs.sodium_profile``, both
sensors) and per FWHM of the Gaussian the SH weighting is convolved with
(``shack_hartmann.<ltao design>.weighting.fwhm_arcsec``, the SH only); the ``variants`` section
adds any other. The pipeline's own rules compute each variant's datasets under
``results/variants/<name>/`` — only the stages the override changes and those downstream of them;
the others are the baseline's — and this stage only reads the variants' LTAO and
tab_SignalVariances datasets. The baseline is the pipeline's own fig_CL_40m and fig_CL_LTAO
datasets.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..lgs.sodium_profile import profile_extent_km, sodium_density
from ..pipeline.variables import variable

SYSTEMS = (
    "sh_single",
    "pwfs_single",
    "sh_ltao",
    "pwfs_ltao",
    "ingot_ltao",
    "sh_ltao_per_noise",
    "pwfs_single_slopes",
    "pwfs_ltao_slopes",
    "ingot_ltao_slopes",
)
"""Limiting magnitudes stored per variant (the systems of fig_CL_LTAO)."""

NOISE_SUMS = ("v_ron", "v_photon")
"""Summed modal noise variances (fig_CL_LTAO's) stored per variant."""

LIMITS = ("limiting_magnitude", "limiting_magnitude_residual_noise")
"""The limiting magnitudes stored per variant: the linear noise model's and, where the LTAO
datasets have it, the residual noise model's (:mod:`lgswfs.stages.ltao`)."""

CONCLUSIONS = {
    "scao_pwfs_minus_sh": ("pwfs_single", "sh_single", 1.0),
    "ltao_sh_minus_pwfs": ("sh_ltao", "pwfs_ltao", 0.3),
}
"""Conclusion → (minuend system, subtrahend system, paper value in mag); their labels are the
catalogue's long_names."""


def variant_kind(override: Mapping[str, Any]) -> str:
    """What an override changes: ``sodium_profile`` (``lgs.sodium_profile`` only), ``weighting``
    (the FWHM of one SH design's weighting Gaussian only) or ``override`` (anything else)."""
    if set(override) == {"lgs"} and set(override["lgs"]) == {"sodium_profile"}:
        return "sodium_profile"
    sh = override.get("shack_hartmann", {})
    if (
        set(override) == {"shack_hartmann"}
        and len(sh) == 1
        and list(next(iter(sh.values()))) == ["weighting"]
        and list(next(iter(sh.values()))["weighting"]) == ["fwhm_arcsec"]
    ):
        return "weighting"
    return "override"


def weighting_fwhm(override: Mapping[str, Any]) -> float:
    """The SH weighting FWHM (arcsec) a ``weighting`` override sets; NaN for other kinds."""
    if variant_kind(override) != "weighting":
        return float("nan")
    return float(next(iter(override["shack_hartmann"].values()))["weighting"]["fwhm_arcsec"])


def describe(override: Mapping[str, Any]) -> str:
    """One line saying what an override changes."""
    kind = variant_kind(override)
    if kind == "weighting":
        return f"SH weighting = noiseless image ⊗ {weighting_fwhm(override):g}″ Gaussian"
    if kind == "sodium_profile":
        p = override["lgs"]["sodium_profile"]
        return "sodium profile " + ", ".join(f"{k}={v}" for k, v in p.items() if k != "n_altitudes")

    def flat(m: Mapping[str, Any], prefix: str = "") -> list[str]:
        out = []
        for k, v in m.items():
            if isinstance(v, Mapping) and "kind" not in v:
                out += flat(v, f"{prefix}{k}.")
            else:
                out.append(f"{prefix}{k}={v}")
        return out

    return ", ".join(flat(override))


def variant(
    name: str, override: Mapping[str, Any], ltao_ds: xr.Dataset, table: xr.Dataset
) -> xr.Dataset:
    """One variant's limiting magnitudes, noise sums and tab_SignalVariances, from the LTAO and
    tab_SignalVariances datasets the pipeline computed for it (``results/variants/<name>/``)."""
    return _variant_dataset(
        ltao_ds,
        table,
        variant=name,
        variant_kind=variant_kind(override),
        weighting_fwhm_arcsec=weighting_fwhm(override),
        change=describe(override),
    )


def _variant_dataset(lt_ds: xr.Dataset, table: xr.Dataset, **attrs: Any) -> xr.Dataset:
    """The limiting magnitudes and noise sums of the fig_CL_LTAO systems and the
    tab_SignalVariances of one configuration; ``attrs``: ``variant``, ``variant_kind``,
    ``weighting_fwhm_arcsec`` (NaN: not changed) and ``change`` (its description)."""
    sel = {"sensor_system": list(SYSTEMS)}
    return xr.Dataset(
        {
            **{
                v: variable(v, ("sensor_system", "threshold"), lt_ds[v].sel(sel).values)
                for v in LIMITS
                if v in lt_ds
            },
            **{
                v: (("sensor_system",), lt_ds[v].sel(sel).values, lt_ds[v].attrs)
                for v in NOISE_SUMS
            },
            "normalised_variance_ron": variable(
                "normalised_variance_ron", ("sensor",), table["normalised_variance_ron"].values
            ),
            "normalised_variance_photon": variable(
                "normalised_variance_photon",
                ("sensor",),
                table["normalised_variance_photon"].values,
            ),
        },
        coords={
            "sensor_system": variable(
                "sensor_system", "sensor_system", np.array(SYSTEMS, dtype=object)
            ),
            "sensor": variable("sensor", "sensor", table["sensor"].values),
            "threshold": variable("threshold", "threshold", lt_ds["threshold"].values),
        },
        attrs=attrs,
    )


def study(
    baseline_prediction: xr.Dataset,
    baseline_ltao: xr.Dataset,
    baseline_table: xr.Dataset,
    runs: Mapping[str, xr.Dataset],
    baseline_label: str,
    baseline_fwhm: float | None,
) -> xr.Dataset:
    """The baseline (the pipeline's own datasets) and every variant, with the two conclusions.

    Parameters
    ----------
    baseline_prediction, baseline_ltao, baseline_table : xarray.Dataset
        The prediction (fig_CL_40m), LTAO (fig_CL_LTAO) and tab_SignalVariances datasets.
    runs : mapping
        Variant name → :func:`variant` dataset.
    baseline_label : str
        What the baseline is (its sodium profile and weighting).
    baseline_fwhm : float or None
        FWHM (arcsec) of the baseline SH weighting's Gaussian; None if it has none.
    """
    base = _variant_dataset(
        baseline_ltao,
        baseline_table,
        variant="baseline",
        variant_kind="baseline",
        weighting_fwhm_arcsec=np.nan if baseline_fwhm is None else float(baseline_fwhm),
        change=baseline_label,
    )
    parts = [base, *runs.values()]
    # the variants' attributes become coordinates along "variant"
    per_variant = {"variant": object, "weighting_fwhm_arcsec": float, "variant_kind": object}
    ds = xr.concat(parts, dim="variant", combine_attrs="override")
    ds = ds.assign_coords(
        {
            name: variable(name, "variant", np.array([p.attrs[name] for p in parts], dtype=dtype))
            for name, dtype in per_variant.items()
        }
        | {
            "description": variable(
                "description", "variant", np.array([p.attrs["change"] for p in parts], dtype=object)
            )
        }
    )
    for limit in (v for v in LIMITS if v in ds):
        _check_single_sensor(baseline_prediction, base, limit)
        lim = ds[limit]
        suffix = limit.removeprefix("limiting_magnitude")
        for c, (a, b, paper) in CONCLUSIONS.items():
            diff = (lim.sel(sensor_system=a) - lim.sel(sensor_system=b)).values
            ds[c + suffix] = variable(c + suffix, ("variant", "threshold"), diff, paper_value=paper)
    ds.attrs = {"diameter_m": float(baseline_ltao.attrs["diameter_m"])}
    return ds


def _check_single_sensor(prediction: xr.Dataset, base: xr.Dataset, limit: str) -> None:
    """The baseline's single-sensor limiting magnitudes (``limit``) must be fig_CL_40m's."""
    single = prediction[limit].sel(case=["sh_lgs", "pwfs_lgs"]).values
    if not np.allclose(single, base[limit].values[:2], atol=1e-9, equal_nan=True):
        raise ValueError(f"fig_CL_LTAO's single-sensor {limit} differ from fig_CL_40m's")


def profile_curves(profiles: Mapping[str, Mapping[str, Any]], n: int = 400) -> dict[str, tuple]:
    """(altitudes km, density km⁻¹) of each named sodium profile, for the study's figure."""
    out = {}
    for name, p in profiles.items():
        lo, hi = profile_extent_km(p)
        h = np.linspace(lo - 2.0, hi + 2.0, n)
        out[name] = (h, sodium_density(p, h))
    return out
