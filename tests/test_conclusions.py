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
    sums = {
        "sh_lgs": predictions.sensor_noise_sums(
            "sh_lgs", {"calibration": calib, "sensitivity": sens}
        ),
        "pwfs_lgs": predictions.sensor_noise_sums("pwfs_lgs", {"sensitivity": pw_sens}),
    }
    pred = predictions.curves(prediction_slice(cfg, "4m"), sums, fa)
    lt = ltao_slice(cfg)
    pyramid = ltao.pyramid_systems(sums["pwfs_lgs"], pw_sens, pw_ast)
    sums = ltao.systems(pred, calib, sh_ast, pyramid)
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
    also the LGS pyramid's chain (sensitivity, asterism, noise sums, LTAO systems), never the NGS
    pyramid's: those are computed once, in the baseline's folder; the residual noise
    models are the baseline's unless ``predictions.noise_model.variants`` is ``own``, and then
    only those of the sensors the variant changes."""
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
        f"predictions/noise_sums/sh_lgs_{design_sh}.nc",
        f"predictions/{cfg['ltao']['prediction']}.nc",
        "predictions/ltao.nc",
        "tables/tab_SignalVariances.nc",
    }
    pw_lgs_chain = {
        f"sensitivity/pwfs_{design_pw}_lgs.nc",
        f"asterism/pwfs_{design_pw}.nc",
        f"predictions/noise_sums/pwfs_lgs_{design_pw}.nc",
        "predictions/ltao_pyramid.nc",
    }
    assert in_variant("w2") == sh_chain
    assert in_variant("na_thin") == sh_chain | pw_lgs_chain
    # the baseline's datasets the variants read are planned once, at their usual place
    for path in (
        f"sensitivity/pwfs_{design_pw}_ngs.nc",
        f"predictions/noise_sums/pwfs_ngs_{design_pw}.nc",
        "predictions/ltao_pyramid.nc",
    ):
        assert outputs.count(f"results/{path}") == 1
    # the variants' predictions take the baseline sensors' residual noise models ...
    system = cfg["predictions"]["systems"][cfg["ltao"]["prediction"]]
    models = {
        case: f"predictions/noise_model/{case}_{system[family]}.nc"
        for case, family in (
            ("sh_lgs", "shack_hartmann"),
            ("pwfs_lgs", "pyramid"),
            ("pwfs_ngs", "pyramid"),
        )
    }
    assert set(models.values()) <= {o.removeprefix("results/") for o in outputs}
    # ... or, with variants: own, a noise model of each sensor the variant changes
    cfg["predictions"]["noise_model"]["variants"] = "own"
    outputs = _dry_run_outputs(tmp_path, cfg, "results/studies/conclusions.nc")
    assert in_variant("w2") == sh_chain | {models["sh_lgs"]}
    assert in_variant("na_thin") == sh_chain | pw_lgs_chain | {
        models["sh_lgs"],
        models["pwfs_lgs"],
    }


def _ltao_like(limits: dict[str, np.ndarray]) -> xr.Dataset:
    """An LTAO dataset with the study's systems: each limit name → (system, threshold) values."""
    n = len(conclusions.SYSTEMS)
    dims = ("sensor_system", "threshold")
    return xr.Dataset(
        {
            **{k: (dims, v) for k, v in limits.items()},
            "v_ron": ("sensor_system", np.ones(n)),
            "v_photon": ("sensor_system", np.ones(n)),
        },
        coords={"sensor_system": list(conclusions.SYSTEMS), "threshold": [0.5, 0.8]},
        attrs={"diameter_m": 40.0},
    )


def test_study_gives_both_noise_models_conclusions():
    """With the residual noise model's limits beside the linear ones, each conclusion comes in
    both models, each the difference of its own model's limits; the baseline's single-sensor
    limits of each model must be the prediction's."""
    rng = np.random.default_rng(1)
    n = len(conclusions.SYSTEMS)
    lin, res = rng.uniform(8, 12, (n, 2)), rng.uniform(8, 12, (n, 2))
    lt = _ltao_like({"limiting_magnitude": lin, "limiting_magnitude_residual_noise": res})
    table = xr.Dataset(
        {
            "normalised_variance_ron": ("sensor", [1.0, 2.0]),
            "normalised_variance_photon": ("sensor", [1.0, 2.0]),
        },
        coords={"sensor": ["shack_hartmann", "pyramid"]},
    )
    pred = xr.Dataset(
        {
            "limiting_magnitude": (("case", "threshold"), lin[:2]),
            "limiting_magnitude_residual_noise": (("case", "threshold"), res[:2]),
        },
        coords={"case": ["sh_lgs", "pwfs_lgs"], "threshold": [0.5, 0.8]},
    )
    ds = conclusions.study(pred, lt, table, {}, "baseline", 0.5)
    i = {s: k for k, s in enumerate(conclusions.SYSTEMS)}
    for suffix, lim in (("", lin), ("_residual_noise", res)):
        np.testing.assert_allclose(
            ds["scao_pwfs_minus_sh" + suffix].values[0], lim[i["pwfs_single"]] - lim[i["sh_single"]]
        )
        np.testing.assert_allclose(
            ds["ltao_sh_minus_pwfs" + suffix].values[0], lim[i["sh_ltao"]] - lim[i["pwfs_ltao"]]
        )
    bad = pred.copy()
    bad["limiting_magnitude_residual_noise"] = bad["limiting_magnitude_residual_noise"] + 0.1
    with pytest.raises(ValueError, match="limiting_magnitude_residual_noise"):
        conclusions.study(bad, lt, table, {}, "baseline", 0.5)
    # the linear model alone (no residual limits): the conclusions of the linear model only
    only = conclusions.study(
        pred, lt.drop_vars("limiting_magnitude_residual_noise"), table, {}, "b", 0.5
    )
    assert "scao_pwfs_minus_sh" in only and "scao_pwfs_minus_sh_residual_noise" not in only
