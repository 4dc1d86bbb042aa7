"""The claims table: verdicts from the accepted interval and the statistics, "not computed" with
a reason whenever an input is missing, and claims computed from known inputs."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from conftest import CLAIMS_CONFIG as CFG

from lgswfs.optics.aperture import circular
from lgswfs.optics.photometry import photons
from lgswfs.stages import claims, claims_registry


def test_claim_ids_are_unique_and_intervals_ordered():
    ids = [c.id for c in claims_registry.CLAIMS]
    assert len(ids) == len(set(ids))
    # an interval, or none at all (a reported quantity the paper does not give)
    reported = [c for c in claims_registry.CLAIMS if np.isnan(c.low) and np.isnan(c.high)]
    assert all(c.low <= c.high for c in claims_registry.CLAIMS if c not in reported)
    assert all(claims.verdict(0.0, 0.0, c.low, c.high) == "reported" for c in reported)


@pytest.mark.parametrize(
    ("value", "sem", "expected"),
    [
        (1.0, 0.0, "agrees"),
        (1.6, 0.0, "differs"),
        (1.6, 0.04, "agrees"),  # 3 standard errors reach the interval
        (1.6, 0.03, "differs"),
        (np.nan, 0.0, "differs"),
    ],
)
def test_verdict_uses_three_standard_errors(value, sem, expected):
    assert claims.verdict(value, sem, 0.5, 1.5) == expected


def test_missing_inputs_are_reported_not_computed_with_the_reason():
    ds = claims.table(CFG, {})
    v = dict(zip(ds["claim"].values, ds["verdict"].values, strict=True))
    notes = dict(zip(ds["claim"].values, ds["note"].values, strict=True))
    # only the photometry claim needs no dataset
    assert v.pop("sec2.2.photons_mag10_16m") == "agrees"
    assert set(v.values()) == {"not computed"}
    assert np.isnan(ds["computed"].sel(claim="abstract.ltao_sh_minus_pwfs"))
    assert "ltao was not computed" in notes["abstract.ltao_sh_minus_pwfs"]
    # a configured system of another diameter is named in the reason
    assert "no 40 m predictions system" in notes["abstract.scao_40m_pwfs_minus_sh"]
    assert "big (12 m)" in notes["abstract.scao_40m_pwfs_minus_sh"]
    assert ds.attrs["n_not_computed"] == len(claims_registry.CLAIMS) - 1


def test_photons_at_magnitude_10_on_16_m():
    """8.96e9 ph/s/m² × 10^(−4) × π 8² m² × 1 ms = 1.8015e5 (paper: 1.8e5)."""
    ds = claims.table(CFG, {})
    assert float(ds["computed"].sel(claim="sec2.2.photons_mag10_16m")) == pytest.approx(
        8.96e9 * 1e-4 * np.pi * 64 * 1e-3, rel=1e-12
    )


def test_sensitivity_ratios_are_read_by_diameter():
    ratios = xr.Dataset(
        {"ratio_s_ron": ("telescope", [3.2, 9.0]), "ratio_s_gamma": ("telescope", [1.0, 1.7])},
        coords={"telescope": ["a", "b"]},
    )
    ds = claims.table(CFG, {"ratios": ratios})
    got = ds.sel(
        claim=["sec2.3.ratio_s_ron_8m", "sec2.3.ratio_s_ron_40m", "sec2.3.ratio_s_gamma_40m"]
    )
    np.testing.assert_array_equal(got["computed"].values, [3.2, 9.0, 1.7])
    assert list(got["verdict"].values) == ["agrees", "differs", "agrees"]
    assert "no 16 m sensitivity system" in str(
        ds["note"].sel(claim="sec2.3.ratio_s_gamma_16m").values
    )


def _ltao(limits: list[float], ron_crossing: float, subelectron: float) -> xr.Dataset:
    """A 40 m fig_CL_LTAO dataset with the given limiting magnitudes of single SH, single PWFS,
    SH LTAO, PWFS LTAO and Ingot at both thresholds (the second 0.5 mag brighter), and of the
    PWFS LTAO system at sub-electron RONs 0.1, 0.3, 0.5 e⁻ (the largest difference from the SH
    LTAO system at 0.1 e⁻: ``subelectron``, then 0.4 and 0.6 of it)."""
    systems = ["sh_single", "pwfs_single", "sh_ltao", "pwfs_ltao", "ingot_ltao"]
    lim = np.array(limits)[:, None] - np.array([0.0, 0.5])
    sub = limits[2] - subelectron * np.array([1.0, 0.4, 0.6])[:, None] - np.array([0.0, 0.5])
    thr = ("threshold",)
    return xr.Dataset(
        {
            "limiting_magnitude": (("sensor_system", "threshold"), lim),
            "limiting_magnitude_subelectron": (("sub_electron_ron", "threshold"), sub),
            "ron_pwfs_overtakes_sh": (thr, [ron_crossing, ron_crossing + 1]),
            "ron_crossing_note": (thr, np.array(["", ""], dtype=object)),
        },
        coords={
            "sensor_system": systems,
            "threshold": [0.5, 0.8],
            "sub_electron_ron": [0.1, 0.3, 0.5],
        },
        attrs={"diameter_m": 40.0},
    )


def test_ltao_claims_from_a_synthetic_dataset():
    ltao = _ltao([8.0, 9.0, 12.4, 12.1, 13.4], ron_crossing=7.2, subelectron=-0.2)
    ds = claims.table(CFG, {"ltao": ltao})
    c = ds["computed"]
    assert float(c.sel(claim="sec3.3.sh_ltao_gain")) == pytest.approx(4.4)
    assert float(c.sel(claim="abstract.ltao_sh_minus_pwfs")) == pytest.approx(0.3)
    # 0.3 mag is 24 % fewer photons: N_ph(m + 0.3) / N_ph(m) from the pipeline's photometry
    n = photons(CFG["photometry"], [10.0, 10.3], circular(40.0))
    assert float(c.sel(claim="sec3.3.sh_photon_saving")) == pytest.approx(1 - n[1] / n[0])
    assert str(ds["verdict"].sel(claim="sec3.3.sh_photon_saving").values) == "agrees"
    assert str(ds["verdict"].sel(claim="sec3.3.ron_crossing").values) == "agrees"
    # the sub-electron claim is judged over its sweep: the largest difference, at 0.1 e⁻
    sub = ds.sel(claim="abstract.ltao_subelectron_same")
    assert float(sub["computed"]) == pytest.approx(-0.2)
    assert "-0.20 at 0.1 e⁻" in str(sub["note"].values)
    # each claim at each threshold; the verdict at the first, the note names the others
    crossing = ds["computed_at_threshold"].sel(claim="sec3.3.ron_crossing").values
    np.testing.assert_allclose(crossing, [7.2, 8.2])
    assert "8.2 at SR fraction 0.8" in str(ds["note"].sel(claim="sec3.3.ron_crossing").values)
    gain = ds["computed_at_threshold"].sel(claim="sec3.3.sh_ltao_gain").values
    np.testing.assert_allclose(gain, [4.4, 4.4])  # both 0.5 mag brighter: the same difference
    # an LTAO dataset on another telescope is not taken for the paper's 40 m
    ds12 = claims.table(CFG, {"ltao": ltao.assign_attrs(diameter_m=12.0)})
    assert str(ds12["verdict"].sel(claim="sec3.3.sh_ltao_gain").values) == "not computed"


def test_study_range_only_beside_a_computed_claim():
    """The conclusions study's range is reported for the main conclusions, not for a claim the
    configuration could not compute."""
    study = xr.Dataset(
        {
            "ltao_sh_minus_pwfs": ("variant", [-1.2, -0.9]),
            "scao_pwfs_minus_sh": ("variant", [0.8, 1.3]),
        },
        coords={"weighting_fwhm_arcsec": ("variant", [0.5, np.nan])},
    )
    ltao = _ltao([8.0, 9.0, 11.0, 12.0, 13.0], ron_crossing=0.0, subelectron=-1.5)
    ds = claims.table(CFG, {"conclusions": study, "ltao": ltao})
    row = ds.sel(claim="abstract.ltao_sh_minus_pwfs")
    assert (float(row["study_low"]), float(row["study_high"])) == (-1.2, -0.9)
    assert str(row["study_verdict"].values) == "agrees in 0 of 2 configurations"
    # no 40 m prediction system: not computed, and no range beside it
    assert np.isnan(ds["study_low"].sel(claim="abstract.scao_40m_pwfs_minus_sh"))
    assert "fewer than two SH weighting widths" in str(
        ds["note"].sel(claim="sec2.3.wcog_wider_more_ron").values
    )
    # a study with the residual noise model: its range is the residual model's (the verdicts')
    study["ltao_sh_minus_pwfs_residual_noise"] = ("variant", [-0.2, 0.3])
    row = claims.table(CFG, {"conclusions": study, "ltao": ltao}).sel(
        claim="abstract.ltao_sh_minus_pwfs"
    )
    assert (float(row["study_low"]), float(row["study_high"])) == (-0.2, 0.3)
    assert str(row["study_verdict"].values) == "agrees in 1 of 2 configurations"
    # a variant of another kind (the obstructed pupil) is named with its value
    study = study.assign_coords(
        variant=("variant", ["baseline", "obstructed"]),
        variant_kind=("variant", ["baseline", "override"]),
    )
    row = claims.table(CFG, {"conclusions": study, "ltao": ltao}).sel(
        claim="abstract.ltao_sh_minus_pwfs"
    )
    assert str(row["study_verdict"].values) == ("agrees in 1 of 2 configurations; obstructed: 0.30")


def test_lgs_loop_claims_say_which_loops_test_the_model_independently():
    """sec3.1.e2e_lgs_agree and sec2.1.delta_e2e: the inverse-variance mean of the LGS loops' δ,
    and a note that names, from the loops' own attributes, the independent tests and the
    consistency checks."""
    dims = ("system", "case")
    cases = ["sh_lgs", "pwfs_lgs", "pwfs_ngs"]

    def strings(*row):
        return dims, np.array([row], dtype=object)

    table = xr.Dataset(
        {
            "delta_measured": (dims, [[0.25, 0.23, 0.30]]),
            "delta_measured_sem": (dims, [[0.01, 0.02, 0.05]]),
            "sensor_model": strings(
                "shack_hartmann_diffractive_lgs_kernels",
                "pyramid_local_geometric",
                "pyramid_diffractive_modulated",
            ),
            "estimator": strings(
                "wcog_per_frame_denominator",
                "reduced_intensity_least_squares",
                "reduced_intensity_least_squares",
            ),
            "sensitivity_model": strings("sh_model", "pyramid_local_geometric", "jacobian"),
            "validation": strings("independent_test", "consistency_check", "independent_test"),
            "delta_transfer_function": ((), 0.242),
        },
        coords={"system": ["small"], "case": cases},
        attrs={"delta_model": 0.242},
    )
    ds = claims.table(CFG, {"noise_propagation": table})
    w = np.array([1 / 0.01**2, 1 / 0.02**2])
    mean = float((w * [0.25, 0.23]).sum() / w.sum())
    got = ds.sel(claim=["sec2.1.delta_e2e", "sec3.1.e2e_lgs_agree"])
    np.testing.assert_allclose(got["computed"].values, [mean, mean / 0.242])
    for note in got["note"].values:
        independent, consistency = note.split("; consistency checks")
        assert "independent tests: small sh_lgs δ = 0.250" in independent
        assert "wcog_per_frame_denominator" in independent and "pwfs_lgs" not in independent
        assert "small pwfs_lgs δ = 0.230" in consistency
        assert "frames pyramid_local_geometric" in consistency
        assert "pwfs_ngs" not in note  # the NGS loop is not an LGS claim


def test_prediction_claims_read_the_residual_noise_model_and_report_the_linear_one():
    """A 40 m prediction with the residual noise model: the claim's value (and verdict) is the
    residual model's limiting magnitude, ``computed_linear`` the linear model's; a prediction
    without it gives the linear value in both."""
    cases = ["sh_lgs", "pwfs_lgs", "pwfs_ngs"]
    thresholds = [0.5, 0.8]
    lin = np.array([[8.3, 7.3], [9.3, 8.1], [14.4, 13.6]])
    dims = ("case", "threshold")
    pred = xr.Dataset(
        {
            "limiting_magnitude": (dims, lin),
            "limiting_magnitude_photon": (dims, lin + 0.5),
            "limiting_magnitude_residual_noise": (dims, lin - [[0.2], [0.1], [0.4]]),
        },
        coords={"case": cases, "threshold": thresholds},
        attrs={"diameter_m": 40.0},
    )
    cfg = {**CFG, "predictions": {"p40": 40.0}}
    row = claims.table(cfg, {"prediction/p40": pred}).sel(claim="sec3.2.sh_lgs_in_return_band")
    assert float(row["computed"]) == pytest.approx(8.1)
    assert float(row["computed_linear"]) == pytest.approx(8.3)
    only_linear = pred.drop_vars("limiting_magnitude_residual_noise")
    row = claims.table(cfg, {"prediction/p40": only_linear}).sel(
        claim="sec3.2.pwfs_lgs_in_return_band"
    )
    assert float(row["computed"]) == float(row["computed_linear"]) == pytest.approx(9.3)
