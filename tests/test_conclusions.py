"""Variants and the conclusions study: a variant is a named override that changes exactly what it
names; the stage chain the rules run on a variant's configuration propagates a known change to
the LTAO noise (a sodium layer too thin to elongate); the rules place a variant's datasets in its
own folder only for the stages it changes and those downstream."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml
from conftest import small_config

from lgswfs.pipeline.config import (
    ConfigError,
    ltao_slice,
    prediction_slice,
    pyramid_slice,
    shack_hartmann_slice,
    telescope_slice,
    variant_configs,
    variant_overrides,
    with_override,
)
from lgswfs.stages import asterism, conclusions, ltao, predictions
from lgswfs.stages import modes as modes_stage
from lgswfs.stages import pyramid as pyramid_stage
from lgswfs.stages import shack_hartmann as sh_stage

ROOT = Path(__file__).resolve().parents[1]


def _config(study: dict, **sections) -> dict:
    return small_config(
        shack_hartmann={
            "4m": {
                "telescope": "4m",
                "n_subapertures": 8,
                "pixel_scale_arcsec": 0.5,
                "fov_arcsec": 4.0,
            },
            "4m_image": {
                "telescope": "4m",
                "n_subapertures": 8,
                "pixel_scale_arcsec": 0.5,
                "fov_arcsec": 4.0,
                "weighting": {"kind": "image"},
            },
        },
        closed_loop={"systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}}},
        predictions={
            "systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m", "fit_alias_from": "4m"}}
        },
        ltao={"shack_hartmann": "4m", "pyramid": "4m", "prediction": "4m"},
        conclusions_study=study,
        **sections,
    )


THIN = {"kind": "gaussian", "altitude_km": 90.0, "fwhm_km": 0.01, "n_altitudes": 3}


def test_variants_change_one_input_each():
    cfg = _config({"sodium_profiles": {"thin": THIN}, "weighting_fwhm_arcsec": [0.25, 2]})
    assert list(variant_overrides(cfg)) == ["na_thin", "w0.25", "w2"]
    v = variant_configs(cfg)
    # a sodium profile (another kind: replaced whole) reaches both sensors
    na_sh, na_pw = shack_hartmann_slice(v["na_thin"], "4m"), pyramid_slice(v["na_thin"], "4m")
    assert na_sh["lgs"]["sodium_profile"] == {**THIN, "n_altitudes": 3}
    assert na_pw["lgs"]["sodium_profile"] == na_sh["lgs"]["sodium_profile"]
    # a weighting width reaches the LTAO SH design only, and leaves the caller's config alone
    w = v["w2"]
    assert w["shack_hartmann"]["4m"]["weighting"]["fwhm_arcsec"] == 2.0
    assert w["shack_hartmann"]["4m"]["weighting"]["kind"] == "image_gaussian"
    assert pyramid_slice(w, "4m") == pyramid_slice(cfg, "4m")
    assert shack_hartmann_slice(w, "4m_image") == shack_hartmann_slice(cfg, "4m_image")
    assert cfg["shack_hartmann"]["4m"]["weighting"]["fwhm_arcsec"] == 1.0
    assert conclusions.variant_kind(variant_overrides(cfg)["w2"]) == "weighting"
    assert conclusions.weighting_fwhm(variant_overrides(cfg)["w2"]) == 2.0
    assert conclusions.variant_kind(variant_overrides(cfg)["na_thin"]) == "sodium_profile"


def test_override_merges_mappings_and_replaces_another_kind():
    base = {"a": {"kind": "x", "p": 1, "q": 2}, "b": {"c": 1, "d": 2}}
    out = with_override(base, {"a": {"p": 5}, "b": {"d": 3}})
    assert out == {"a": {"kind": "x", "p": 5, "q": 2}, "b": {"c": 1, "d": 3}}
    assert with_override(base, {"a": {"kind": "y", "r": 0}})["a"] == {"kind": "y", "r": 0}
    assert base["a"]["p"] == 1  # not modified


def test_weighting_width_of_a_design_without_gaussian_is_refused():
    cfg = _config({"weighting_fwhm_arcsec": [2.0]})
    cfg["ltao"]["shack_hartmann"] = "4m_image"
    with pytest.raises(ConfigError, match="conclusions_study.weighting_fwhm_arcsec"):
        variant_overrides(cfg)


def test_invalid_variant_names_its_key():
    cfg = _config({}, variants={"wide": {"lgs": {"beam_fwhm_arcsec": -1.0}}})
    with pytest.raises(ConfigError, match=r"variants\.wide\.lgs\.beam_fwhm_arcsec"):
        variant_configs(cfg)
    cfg = _config({}, variants={"more": {"pyramid": {"new": {"telescope": "4m"}}}})
    with pytest.raises(ConfigError, match=r"variants\.more\.pyramid"):
        variant_configs(cfg)
    # the fit + alias loops are the baseline's: a variant may not change what they depend on
    cfg = _config({}, variants={"seeing": {"atmosphere": {"r0_m": 0.1}}})
    with pytest.raises(ConfigError, match="fit \\+ alias"):
        variant_configs(cfg)


def _chain(cfg: dict, modes: xr.Dataset, fa: xr.Dataset) -> tuple[xr.Dataset, xr.Dataset]:
    """The LTAO chain as the rules run it: SH spots → calibration → sensitivity, pyramid
    sensitivity, asterisms (first launcher read from the sensitivities), prediction, LTAO."""
    sh_cfg = shack_hartmann_slice(cfg, "4m")
    spots = sh_stage.spots(sh_cfg, "lgs")
    calib = sh_stage.calibration(sh_cfg, spots, modes, progress=False)
    sens = sh_stage.sensitivity(spots, calib)
    pw_cfg = pyramid_slice(cfg, "4m")
    pw_sens = pyramid_stage.sensitivity(pw_cfg, modes, "lgs", progress=False)
    sh_ast = asterism.dataset("shack_hartmann", {**sh_cfg}, 6, sens)
    pw_ast = asterism.dataset("pyramid", pw_cfg, 6, pw_sens)
    pred = predictions.curves(
        prediction_slice(cfg, "4m"),
        {
            "sh_lgs": {"calibration": calib, "sensitivity": sens},
            "pwfs_lgs": {"sensitivity": pw_sens},
        },
        fa,
    )
    lt = ltao_slice(cfg)
    sums = ltao.systems(lt, pred, calib, pw_sens, sh_ast, pw_ast)
    return ltao.curves(lt, sums, float(fa["fit_alias"])), asterism.signal_variances_table(
        [sh_ast, pw_ast]
    )


@pytest.mark.slow
def test_thin_sodium_layer_gives_the_sixfold_gls_gain_through_the_chain():
    """Without elongation the 6 LGS see the same round spot: the combination divides both noise
    sums by 6 exactly, for both sensors in both routes (each LTAO system against the single
    sensor with the same estimator), after spots → calibration → sensitivity → prediction →
    LTAO."""
    cfg = _config({"sodium_profiles": {"thin": THIN}})
    vcfg = variant_configs(cfg)["na_thin"]
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    fa = xr.Dataset({"fit_alias": ((), 1.0, {"units": "rad2", "long_name": "fit + alias"})})
    lt_ds, table = _chain(vcfg, modes, fa)
    ds = conclusions.variant("na_thin", variant_overrides(cfg)["na_thin"], lt_ds, table)
    pairs = [
        ("sh_single", "sh_ltao"),
        ("sh_single", "sh_ltao_per_noise"),
        ("pwfs_single", "pwfs_ltao"),  # the single pyramid's estimator
        ("pwfs_single_slopes", "pwfs_ltao_slopes"),  # the paper's slopes route
    ]
    for one, six in pairs:
        for v in ("v_ron", "v_photon"):
            ratio = float(ds[v].sel(sensor_system=six) / ds[v].sel(sensor_system=one))
            assert ratio == pytest.approx(1 / 6, rel=1e-5), (six, v)
    # and the limiting magnitude moves by what the noise budget says: between 2.5 log10 √6
    # (RON-limited, σ² ∝ N⁻²) and 2.5 log10 6 (photon-limited, σ² ∝ N⁻¹), at every threshold
    lim = ds["limiting_magnitude"]
    for one, six in pairs:
        gain = (lim.sel(sensor_system=six) - lim.sel(sensor_system=one)).values
        assert np.all(2.5 * np.log10(np.sqrt(6)) - 0.01 < gain), (six, gain)
        assert np.all(gain < 2.5 * np.log10(6) + 0.01), (six, gain)
    assert ds.attrs["variant_kind"] == "sodium_profile"


def _dry_run_outputs(tmp_path: Path, config: dict, target: str) -> list[str]:
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(config))
    out = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "--cores", "1", "--configfile", str(path)]
        + ["-d", str(tmp_path / "run"), target],
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    return re.findall(r"^\s+output: (.*)$", out, flags=re.M)


@pytest.mark.slow
def test_rules_rerun_only_what_a_variant_changes(tmp_path):
    """In a dry run of the small profile's conclusions study, a weighting variant's folder holds
    the SH chain and what reads it (never the pyramid, the modes or the loops); a sodium variant's
    also the pyramid's LGS sensitivity and asterism, never its NGS one."""
    cfg = yaml.safe_load((ROOT / "config" / "quick.yaml").read_text())
    cfg["conclusions_study"] = {
        "sodium_profiles": {"thin": THIN},
        "weighting_fwhm_arcsec": [2.0],
    }
    outputs = _dry_run_outputs(tmp_path, cfg, "results/studies/conclusions.nc")
    design_sh, design_pw = cfg["ltao"]["shack_hartmann"], cfg["ltao"]["pyramid"]

    def in_variant(name: str) -> set[str]:
        prefix = f"results/variants/{name}/"
        return {o[len(prefix) :] for o in outputs if o.startswith(prefix)}

    sh_chain = {
        f"spots/sh_{design_sh}_lgs.nc",
        f"calibration/sh_{design_sh}_lgs.nc",
        f"sensitivity/sh_{design_sh}_lgs.nc",
        f"asterism/sh_{design_sh}.nc",
        f"predictions/{cfg['ltao']['prediction']}.nc",
        "predictions/ltao.nc",
        "tables/tab_SignalVariances.nc",
    }
    assert in_variant("w2") == sh_chain
    assert in_variant("na_thin") == sh_chain | {
        f"sensitivity/pwfs_{design_pw}_lgs.nc",
        f"asterism/pwfs_{design_pw}.nc",
    }
    # the baseline's datasets the variants read are planned once, at their usual place
    assert outputs.count(f"results/sensitivity/pwfs_{design_pw}_ngs.nc") == 1
