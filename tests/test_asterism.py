"""Asterism of LGS combined by GLS through the stage functions: a sodium layer too thin to
elongate gives every launcher the round spot's covariance, so N launchers give exactly 1/N; a
real layer elongates the spots and the combination is worse than that."""

import numpy as np
import pytest
from conftest import small_config

from lgswfs.pipeline.config import pyramid_slice, shack_hartmann_slice
from lgswfs.stages import asterism


def config(fwhm_km):
    return small_config(
        lgs={
            "sodium_profile": {
                "kind": "gaussian",
                "altitude_km": 90.0,
                "fwhm_km": fwhm_km,
                "n_altitudes": 5,
            }
        },
        ltao={"n_lgs": 6, "shack_hartmann": "4m", "pyramid": "4m"},
    )


@pytest.mark.parametrize(
    "sensor", [pytest.param("shack_hartmann", marks=pytest.mark.slow), "pyramid"]
)
def test_round_spots_combine_as_one_over_n(sensor):
    cfg = config(1e-4)
    sl = shack_hartmann_slice(cfg, "4m") if sensor == "shack_hartmann" else pyramid_slice(cfg, "4m")
    r = asterism.combined_variances(sensor, sl, 6)
    assert r["ratio_ron"] == pytest.approx(1 / 6, rel=2e-3)
    assert r["ratio_photon"] == pytest.approx(1 / 6, rel=2e-3)
    thick = asterism.combined_variances(sensor, {**sl, "lgs": config(10.0)["lgs"]}, 6)
    assert thick["ratio_photon"] > 1.05 / 6
    assert np.allclose(thick["angles_deg"], (-90 + 60 * np.arange(6)) % 360)


def test_dataset_is_complete():
    from lgswfs.pipeline.datasets import missing_attributes

    cfg = config(10.0)
    ds = asterism.dataset("pyramid", pyramid_slice(cfg, "4m"), 6)
    assert missing_attributes(ds) == []
    assert ds["gls_cov_ron"].shape[1:] == (2, 2) and ds.sizes["lgs"] == 6


def test_threads_share_the_launchers_without_changing_the_result():
    cfg = config(10.0)
    sl = pyramid_slice(cfg, "4m")
    one = asterism.combined_variances("pyramid", sl, 6, workers=1)
    two = asterism.combined_variances("pyramid", sl, 6, workers=2)
    for k in ("single_ron", "single_photon", "gls_ron", "round_blocks_photon"):
        np.testing.assert_array_equal(one[k], two[k])
