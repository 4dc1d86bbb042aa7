"""How the paper's two main conclusions move with the sodium profile and the SH weighting width.

The two conclusions (paper abstract, §3.2, §3.3) are differences of limiting magnitudes at the
LTAO system's telescope (40 m in the paper's configuration):

- ``scao_pwfs_minus_sh``: a single pyramid against a single SH, both with the LGS (paper: ≈ +1);
- ``ltao_sh_minus_pwfs``: 6 SH against 6 pyramids combined by GLS (paper: +0.3).

A *variant* replaces one input of the pipeline's configuration: the sodium profile
(``lgs.sodium_profile``, both sensors) or the FWHM of the Gaussian the SH weighting is convolved
with (``shack_hartmann.<ltao design>.weighting.fwhm_arcsec``, the SH only). :func:`run` then
chains the same stage functions the rules call — SH spots → calibration → sensitivity, pyramid
sensitivity, prediction curves, both asterisms, LTAO curves — on the changed configuration, in
memory. A weighting variant leaves the pyramid unchanged, so it reads the pipeline's pyramid
datasets instead of recomputing them. The baseline is the pipeline's own fig_CL_40m and
fig_CL_LTAO datasets.
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Mapping
from typing import Any

import numpy as np
import xarray as xr

from ..config import ConfigError, ltao_slice, prediction_slice, shack_hartmann_slice
from ..lgs import profile_extent_km, sodium_density
from . import asterism, ltao, predictions
from . import pyramid as pyramid_stage
from . import shack_hartmann as sh_stage

log = logging.getLogger(__name__)

SYSTEMS = (
    "sh_single",
    "pwfs_single",
    "pwfs_single_slopes",
    "sh_ltao",
    "pwfs_ltao",
    "ingot_ltao",
    "pwfs_ltao_subelectron",
)
"""Limiting magnitudes stored per variant (the systems of fig_CL_LTAO)."""

NOISE_SUMS = ("v_ron", "v_photon")
"""Summed modal noise variances (fig_CL_LTAO's) stored per variant."""

CONCLUSIONS = {
    "scao_pwfs_minus_sh": ("pwfs_single", "sh_single", 1.0, "single PWFS − single SH, LGS"),
    "ltao_sh_minus_pwfs": ("sh_ltao", "pwfs_ltao", 0.3, "6 SH − 6 PWFS, GLS (LTAO)"),
}
"""Conclusion → (minuend system, subtrahend system, paper value in mag, label)."""


def variants(study: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """Variant name → the change it makes, from the ``conclusions_study`` config section.

    Sodium profiles become ``na_<name>``, weighting widths ``w<fwhm>`` (e.g. ``w0.25``).
    """
    out: dict[str, dict[str, Any]] = {}
    for name, profile in study.get("sodium_profiles", {}).items():
        out[f"na_{name}"] = {"sodium_profile": dict(profile)}
    for w in study.get("weighting_fwhm_arcsec", []):
        out[f"w{float(w):g}"] = {"weighting_fwhm_arcsec": float(w)}
    return out


def variant_config(config: Mapping[str, Any], change: Mapping[str, Any]) -> dict:
    """A deep copy of the full configuration with one variant's change applied.

    Raises
    ------
    ConfigError
        If a weighting width is asked for an SH design whose weighting has no Gaussian.
    """
    cfg = copy.deepcopy(dict(config))
    if "sodium_profile" in change:
        cfg["lgs"]["sodium_profile"] = dict(change["sodium_profile"])
    if "weighting_fwhm_arcsec" in change:
        design = cfg["ltao"]["shack_hartmann"]
        weighting = cfg["shack_hartmann"][design]["weighting"]
        if weighting.get("kind") != "image_gaussian":
            raise ConfigError(
                "conclusions_study.weighting_fwhm_arcsec",
                f"shack_hartmann.{design}.weighting is '{weighting.get('kind')}'; "
                "a width can only be varied for kind image_gaussian",
            )
        weighting["fwhm_arcsec"] = float(change["weighting_fwhm_arcsec"])
    return cfg


def variant_slice(config: Mapping[str, Any], name: str) -> dict:
    """The config slice of one variant job: the change, and the LTAO, prediction and SH slices
    of the changed configuration."""
    change = variants(config["conclusions_study"])[name]
    cfg = variant_config(config, change)
    lt = cfg["ltao"]
    return {
        "variant": name,
        "change": change,
        "ltao": ltao_slice(cfg),
        "prediction": prediction_slice(cfg, lt["prediction"]),
        "shack_hartmann": shack_hartmann_slice(cfg, lt["shack_hartmann"]),
    }


def run(
    cfg: Mapping[str, Any],
    modes_ds: xr.Dataset,
    fit_alias_ds: xr.Dataset,
    pyramid: tuple[xr.Dataset, xr.Dataset] | None = None,
    correction_ds: xr.Dataset | None = None,
) -> xr.Dataset:
    """Limiting magnitudes of the fig_CL_LTAO systems for one variant.

    Parameters
    ----------
    cfg : mapping
        :func:`variant_slice`.
    modes_ds : xarray.Dataset
        The telescope's modal basis.
    fit_alias_ds : xarray.Dataset
        The ``fit_alias`` dataset the prediction uses.
    pyramid : (xarray.Dataset, xarray.Dataset), optional
        The pyramid's LGS sensitivity and asterism datasets, when the variant does not change
        them (a weighting variant); computed otherwise.
    correction_ds : xarray.Dataset, optional
        The ``pwfs_source_size`` study, for a pyramid computed with the corrected local model:
        its correction was measured with the baseline's sodium profile (the local model's error
        is set by the beam's coherence, nearly the same for a 1″ round spot and the elongated
        LGS: 15.8 % and 14.4 % at 8 m), and is applied to the variant's local model as it is.
    """
    sh_cfg, lt = cfg["shack_hartmann"], cfg["ltao"]
    n_lgs = lt["n_lgs"]
    log.info("variant %s: %s", cfg["variant"], cfg["change"])
    log.info("SH spots, calibration, sensitivity")
    spots = sh_stage.spots(sh_cfg, "lgs")
    calib = sh_stage.calibration(sh_cfg, spots, modes_ds)
    sens = sh_stage.sensitivity(spots, calib)
    if pyramid is None:
        log.info("pyramid LGS sensitivity and asterism")
        pw_sens = pyramid_stage.sensitivity(
            lt["pyramid"], modes_ds, "lgs", correction_ds=correction_ds
        )
        pw_ast = asterism.dataset("pyramid", lt["pyramid"], n_lgs)
    else:
        pw_sens, pw_ast = pyramid
    log.info("single-sensor prediction")
    pred = predictions.curves(
        cfg["prediction"],
        {
            "sh_lgs": {"calibration": calib, "sensitivity": sens},
            "pwfs_lgs": {"sensitivity": pw_sens},
        },
        fit_alias_ds,
    )
    log.info("SH asterism and LTAO curves")
    sh_ast = asterism.dataset("shack_hartmann", sh_cfg, n_lgs)
    sums = ltao.systems(lt, pred, calib, pw_sens, sh_ast, pw_ast)
    lt_ds = ltao.curves(lt, sums, float(fit_alias_ds["fit_alias"]))
    table = asterism.signal_variances_table([sh_ast, pw_ast])
    change = cfg["change"]
    return _variant_dataset(
        lt_ds,
        table,
        variant=cfg["variant"],
        variant_kind="weighting" if "weighting_fwhm_arcsec" in change else "sodium_profile",
        weighting_fwhm_arcsec=float(change.get("weighting_fwhm_arcsec", np.nan)),
        change=_describe(change),
    )


def _variant_dataset(lt_ds: xr.Dataset, table: xr.Dataset, **attrs: Any) -> xr.Dataset:
    """The limiting magnitudes and noise sums of the fig_CL_LTAO systems and the
    tab_SignalVariances of one configuration; ``attrs``: ``variant``, ``variant_kind``,
    ``weighting_fwhm_arcsec`` (NaN: not changed) and ``change`` (its description)."""
    sel = {"system": list(SYSTEMS)}
    return xr.Dataset(
        {
            "limiting_magnitude": (
                ("system",),
                lt_ds["limiting_magnitude"].sel(sel).values,
                {"units": "mag", "long_name": "limiting magnitude (photon + RON)"},
            ),
            **{v: (("system",), lt_ds[v].sel(sel).values, lt_ds[v].attrs) for v in NOISE_SUMS},
            "normalised_variance_ron": (
                ("sensor",),
                table["ron"].values,
                {"units": "1", "long_name": "tab_SignalVariances, RON"},
            ),
            "normalised_variance_photon": (
                ("sensor",),
                table["photon"].values,
                {"units": "1", "long_name": "tab_SignalVariances, photon noise"},
            ),
        },
        coords={
            "system": (
                "system",
                np.array(SYSTEMS, dtype=object),
                {"units": "1", "long_name": "system of fig_CL_LTAO"},
            ),
            "sensor": (
                "sensor",
                table["sensor"].values,
                {"units": "1", "long_name": "sensor"},
            ),
        },
        attrs=attrs,
    )


def _describe(change: Mapping[str, Any]) -> str:
    if "weighting_fwhm_arcsec" in change:
        return f"SH weighting = noiseless image ⊗ {change['weighting_fwhm_arcsec']:g}″ Gaussian"
    p = change["sodium_profile"]
    return "sodium profile " + ", ".join(f"{k}={v}" for k, v in p.items() if k != "n_altitudes")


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
        Variant name → :func:`run` dataset.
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
    per_variant = {  # the variants' attributes become coordinates along "variant"
        "variant": ("configuration variant", "1", object),
        "weighting_fwhm_arcsec": (
            "FWHM of the SH weighting's Gaussian (NaN: that of the baseline)",
            "arcsec",
            float,
        ),
        "variant_kind": ("what the variant changes", "1", object),
        "description": ("the variant's change", "1", object),
    }
    source = {"description": "change"}
    ds = xr.concat(parts, dim="variant", combine_attrs="override")
    ds = ds.assign_coords(
        {
            name: (
                "variant",
                np.array([p.attrs[source.get(name, name)] for p in parts], dtype=dtype),
                {"units": units, "long_name": long_name},
            )
            for name, (long_name, units, dtype) in per_variant.items()
        }
    )
    lim = ds["limiting_magnitude"]
    for c, (a, b, paper, label) in CONCLUSIONS.items():
        ds[c] = (lim.sel(system=a) - lim.sel(system=b)).assign_attrs(
            units="mag", long_name=label, paper_value=paper
        )
    # the single-sensor limiting magnitudes of the baseline must be fig_CL_40m's
    single = baseline_prediction["limiting_magnitude"].sel(case=["sh_lgs", "pwfs_lgs"]).values
    if not np.allclose(single, base["limiting_magnitude"].values[:2], atol=1e-9):
        raise ValueError("fig_CL_LTAO's single-sensor limiting magnitudes differ from fig_CL_40m's")
    ds.attrs = {"diameter_m": float(baseline_ltao.attrs["diameter_m"])}
    return ds


def profile_curves(profiles: Mapping[str, Mapping[str, Any]], n: int = 400) -> dict[str, tuple]:
    """(altitudes km, density km⁻¹) of each named sodium profile, for the study's figure."""
    out = {}
    for name, p in profiles.items():
        lo, hi = profile_extent_km(p)
        h = np.linspace(lo - 2.0, hi + 2.0, n)
        out[name] = (h, sodium_density(p, h))
    return out
