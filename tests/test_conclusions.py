"""The conclusions study: variants change exactly one input, and the in-memory chain they run
propagates a known change to the LTAO noise (a sodium layer too thin to elongate)."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from conftest import small_config

from lgswfs.config import ConfigError, pyramid_slice
from lgswfs.stages import conclusions


def _config(study: dict) -> dict:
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
        lgs={"n_samples": 200},
        closed_loop={"systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}}},
        predictions={
            "systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m", "fit_alias_from": "4m"}}
        },
        ltao={"shack_hartmann": "4m", "pyramid": "4m", "prediction": "4m"},
        conclusions_study=study,
    )


THIN = {"kind": "gaussian", "altitude_km": 90.0, "fwhm_km": 0.01, "n_altitudes": 3}


def test_variants_change_one_input_each():
    cfg = _config({"sodium_profiles": {"thin": THIN}, "weighting_fwhm_arcsec": [0.25, 2]})
    assert list(conclusions.variants(cfg["conclusions_study"])) == ["na_thin", "w0.25", "w2"]
    base_pw = pyramid_slice(cfg, "4m")
    na = conclusions.variant_slice(cfg, "na_thin")
    w = conclusions.variant_slice(cfg, "w2")
    # a sodium profile reaches both sensors
    assert na["shack_hartmann"]["lgs"]["sodium_profile"]["fwhm_km"] == 0.01
    assert na["ltao"]["pyramid"]["lgs"]["sodium_profile"]["fwhm_km"] == 0.01
    # a weighting width reaches the SH only, and leaves the caller's config alone
    assert w["shack_hartmann"]["weighting"]["fwhm_arcsec"] == 2.0
    assert w["ltao"]["pyramid"] == base_pw
    assert cfg["shack_hartmann"]["4m"]["weighting"]["fwhm_arcsec"] == 1.0


def test_weighting_width_of_a_design_without_gaussian_is_refused():
    cfg = _config({"weighting_fwhm_arcsec": [2.0]})
    cfg["ltao"]["shack_hartmann"] = "4m_image"
    with pytest.raises(ConfigError, match="conclusions_study.weighting_fwhm_arcsec"):
        conclusions.variant_slice(cfg, "w2")


@pytest.mark.slow
def test_thin_sodium_layer_gives_the_sixfold_gls_gain_through_the_chain():
    """Without elongation the 6 LGS see the same round spot: GLS divides both noise sums by 6
    exactly, for both sensors (the pyramid against its single sensor in the same slopes route),
    after spots → calibration → sensitivity → prediction → LTAO."""
    from lgswfs.config import telescope_slice
    from lgswfs.stages import modes as modes_stage

    cfg = _config({"sodium_profiles": {"thin": THIN}})
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    fa = xr.Dataset({"fit_alias": ((), 1.0, {"units": "rad2", "long_name": "fit + alias"})})
    ds = conclusions.run(conclusions.variant_slice(cfg, "na_thin"), modes, fa)
    single = {"sh": "sh_single", "pwfs": "pwfs_single_slopes"}
    for sensor in ("sh", "pwfs"):
        for v in ("v_ron", "v_photon"):
            ratio = float(ds[v].sel(system=f"{sensor}_ltao") / ds[v].sel(system=single[sensor]))
            assert ratio == pytest.approx(1 / 6, rel=1e-6), (sensor, v)
    # and the limiting magnitude moves by what the noise budget says: between 2.5 log10 √6
    # (RON-limited, σ² ∝ N⁻²) and 2.5 log10 6 (photon-limited, σ² ∝ N⁻¹)
    lim = ds["limiting_magnitude"]
    for sensor in ("sh", "pwfs"):
        gain = float(lim.sel(system=f"{sensor}_ltao") - lim.sel(system=single[sensor]))
        assert 2.5 * np.log10(np.sqrt(6)) - 0.01 < gain < 2.5 * np.log10(6) + 0.01
