"""Limiting magnitude against an analytic Strehl curve (the model curves themselves run in the
CI's small-profile pipeline)."""

import numpy as np
import pytest

from lgswfs.estimation.performance import limiting_magnitude
from lgswfs.optics.aperture import circular
from lgswfs.optics.photometry import photons


def test_limiting_magnitude_of_an_analytic_curve():
    """SR = exp(−a − b 10^{0.4 m}) (photon noise ∝ 1/N_ph) falls to half of exp(−a) where
    b 10^{0.4 m} = ln 2."""
    a, b = 1.8, 1e-4
    m = np.linspace(3, 15, 1201)
    sr = np.exp(-a - b * 10 ** (0.4 * m))
    expected = 2.5 * np.log10(np.log(2) / b)
    assert limiting_magnitude(m, sr, 0.5 * np.exp(-a)) == pytest.approx(expected, abs=1e-4)
    assert np.isnan(limiting_magnitude(m, sr, 1e-300))


LTAO_CFG = {
    "magnitudes": list(np.arange(3, 16, 0.01)),
    "diameter_m": 40.0,
    "photometry": {
        "frame_rate_hz": 1000.0,
        "zero_point_photons_per_s_per_m2": 8.96e9,
        "throughput": 1.0,
    },
    "loop": {"gain": 0.3, "delay_frames": 2, "noise_propagation": "transfer_function"},
    "limiting_fractions": [0.5, 0.8],
    "ron_electrons": 2.0,
    "sub_electron_ron": [0.2, 0.5],
    "ron_sweep_electrons": list(np.arange(0, 12.01, 0.25)),
}
LTAO_SUMS = {
    "sh_single": (1e12, 1e7, 1.0),
    "sh_ltao": (4e10, 2e5, 1.0),
    "pwfs_single": (1e11, 5e6, 1.0),
    "pwfs_ltao": (1e10, 4e5, 1.0),
    "ingot_ltao": (5e9, 2e5, 1.0),
}
"""An LTAO configuration and its systems' sums (V_RON, V_γ, photon fraction) for
:func:`lgswfs.stages.ltao.curves`."""


def test_ron_crossing_of_the_ltao_systems():
    """Two systems with known V_RON, V_γ: the pyramid (less RON-sensitive, more photon-sensitive)
    overtakes the SH at the RON where both reach half their noise-free SR at the same flux."""
    from lgswfs.stages.ltao import curves

    cfg, sums = LTAO_CFG, LTAO_SUMS
    ds = curves(cfg, sums, 1.9)
    # at the limiting magnitude δ σ² = ln 2 for both: V_RON,i a + V_γ,i b = ln 2 / δ with
    # a = r²/N², b = 1/N, solved for the common (r, N)
    (A1, B1, _), (A2, B2, _) = sums["sh_ltao"], sums["pwfs_ltao"]
    c = np.log(2) / ds.attrs["delta"]
    det = A1 * B2 - A2 * B1
    a, b = c * (B2 - B1) / det, c * (A1 - A2) / det
    cross = ds["ron_pwfs_overtakes_sh"].sel(threshold=0.5)
    assert float(cross) == pytest.approx(np.sqrt(a) / b, abs=0.03)
    assert str(ds["ron_crossing_note"].sel(threshold=0.5).values).startswith("RON above")
    # at 0.8 of the noise-free SR: δ σ² = ln(1/0.8)
    c = np.log(1 / 0.8) / ds.attrs["delta"]
    a, b = c * (B2 - B1) / det, c * (A1 - A2) / det
    assert float(ds["ron_pwfs_overtakes_sh"].sel(threshold=0.8)) == pytest.approx(
        np.sqrt(a) / b, abs=0.03
    )
    # the sub-electron pyramid system is pwfs_ltao at those RONs
    v_ron, v_ph, _ = sums["pwfs_ltao"]
    n = photons(cfg["photometry"], ds["magnitude"].values, circular(40.0))
    expected = np.exp(-1.9 - ds.attrs["delta"] * (v_ron * 0.2**2 / n**2 + v_ph / n))
    np.testing.assert_allclose(
        ds["model_strehl_subelectron"].sel(sub_electron_ron=0.2), expected, rtol=1e-12
    )
    # less RON, fainter limit
    lim = ds["limiting_magnitude_subelectron"].sel(threshold=0.5).values
    assert lim[0] > lim[1]


def _noise_model_ds(mags, ratio, linear, converged):
    """A prediction's residual noise-model dataset with a given ratio to the linear noise."""
    import xarray as xr

    from lgswfs.stages.common import CASES

    res = np.where(np.asarray(converged) >= 0, ratio * linear, np.nan)
    dims = ("case", "magnitude")
    n = len(CASES)
    return xr.Dataset(
        {
            "model_noise_residual": (dims, np.tile(res, (n, 1))),
            "model_noise_linear": (dims, np.tile(linear, (n, 1))),
            "model_converged": (dims, np.tile(np.asarray(converged, np.int8), (n, 1))),
        },
        coords={"case": list(CASES), "magnitude": mags},
    )


def test_residual_noise_interpolates_the_ratio_and_holds_it_outside_the_solved_magnitudes():
    """The ratio of the two models is linear in magnitude between converged points, constant
    beyond them (up to the first lost magnitude), and the loop is lost (infinite noise) from the
    first lost magnitude on."""
    from lgswfs.stages.common import noise_ratio

    coarse = np.array([6.0, 7.0, 8.0, 9.0, 10.0])
    linear = 10 ** (0.8 * (coarse - 9))
    # not solved at 6 (-1); ratio 1.2 at 7, 1.4 at 8, lost at 10 (no ratio there)
    ratio = np.array([np.nan, 1.2, 1.4, 1.6, np.nan])
    nm = _noise_model_ds(coarse, ratio, linear, [-1, 1, 1, 1, 0])
    fine = np.array([5.0, 7.0, 7.5, 8.25, 9.0, 9.5, 10.0, 11.0])
    out = noise_ratio(nm, "sh_lgs", fine)
    np.testing.assert_allclose(out[:6], [1.2, 1.2, 1.3, 1.45, 1.6, 1.6])
    assert np.all(np.isinf(out[6:]))


def test_a_constant_noise_ratio_moves_a_ron_limited_limit_by_its_log():
    """RON-limited noise ∝ 10^{0.8 m}: a residual model with κ times the linear noise reaches
    the same noise 2.5 log10(κ) / 2 mag brighter, so the limiting magnitude moves by that."""
    import xarray as xr

    from lgswfs.stages.predictions import curves

    kappa = 1.5
    cfg = {
        "magnitudes": list(np.round(np.arange(3, 16, 0.01), 6)),
        "limiting_fractions": [0.5],
        "ron_electrons": 2.0,
        "photometry": {
            "frame_rate_hz": 1000.0,
            "zero_point_photons_per_s_per_m2": 8.96e9,
            "throughput": 1.0,
        },
        "loop": {"gain": 0.3, "delay_frames": 2, "noise_propagation": "transfer_function"},
        "diameter_m": 40.0,
    }

    coarse = np.arange(3.0, 16.0, 1.0)
    ones = np.ones(coarse.size)
    nm = _noise_model_ds(coarse, kappa * ones, ones, ones)
    # V_RON only (no photon noise)
    sums = xr.Dataset({"v_ron": 1e12, "v_photon": 0.0, "photon_fraction": 1.0})
    ds = curves(cfg, {"sh_lgs": sums}, xr.Dataset({"fit_alias": 1.9}), nm)
    lin = float(ds["limiting_magnitude"].sel(case="sh_lgs", threshold=0.5))
    res = float(ds["limiting_magnitude_residual_noise"].sel(case="sh_lgs", threshold=0.5))
    assert lin - res == pytest.approx(2.5 * np.log10(kappa) / 2, abs=2e-3)
    with np.errstate(divide="ignore"):  # SR underflows to 0 at the faint end
        linear = -np.log(ds["model_strehl"].sel(case="sh_lgs").values) - 1.9
    ok = (linear > 1e-3) & (linear < 100)  # where log(SR) keeps the linear noise's digits
    np.testing.assert_allclose(
        ds["model_noise_residual"].sel(case="sh_lgs").values[ok], kappa * linear[ok], rtol=1e-9
    )


def test_the_noise_model_is_solved_only_where_the_linear_noise_is_in_its_range(monkeypatch):
    """prediction() solves the fixed point at the grid's magnitudes whose linear noise lies in
    noise_range_rad2 and marks the others not solved (-1, NaN)."""
    import xarray as xr

    from lgswfs.stages import noise_model

    mags = np.arange(5.0, 12.0)
    linear = 0.01 * 3.0 ** (mags - 5)  # 0.01 ... 7.3 rad²
    monkeypatch.setattr(noise_model, "linear_noise", lambda *a: linear)
    solved = []

    def compute(case, cfg, *a, **k):
        m = np.asarray(cfg["magnitudes"])
        solved.append(m)
        n = m.size
        return xr.Dataset(
            {
                "model_noise_residual": ("magnitude", 1.2 * linear[np.isin(mags, m)]),
                "residual_optical_gain": (("magnitude", "controlled_mode"), np.full((n, 3), 0.9)),
                "model_residual_variance": ("magnitude", np.ones(n)),
                "model_converged": ("magnitude", np.ones(n, np.int8)),
            }
        )

    monkeypatch.setattr(noise_model, "compute", compute)
    cfg = {
        "system": "s",
        "magnitudes": list(mags),
        "noise_model": {"noise_range_rad2": [0.02, 3.0]},
    }
    modes = xr.Dataset(attrs={"diameter_m": 40.0})
    ds = noise_model.prediction("sh_lgs", cfg, modes, {})
    inside = (linear >= 0.02) & (linear <= 3.0)
    np.testing.assert_array_equal(solved[0], mags[inside])
    conv = ds["model_converged"].sel(case="sh_lgs").values
    np.testing.assert_array_equal(conv, np.where(inside, 1, -1))
    ratio = (ds["model_noise_residual"] / ds["model_noise_linear"]).sel(case="sh_lgs").values
    np.testing.assert_allclose(ratio[inside], 1.2)
    assert np.all(np.isnan(ratio[~inside]))


def test_the_noise_model_reads_the_noise_sums_rule_s_dataset(sh_system, tmp_path):
    """The residual noise model's linear noise from the ``noise_sums`` rule's dataset (through
    its file) is the one it computes from the sensor itself, to the last digit; the sums of a
    corrected local pyramid model, which are not its loop's, are refused."""
    import xarray as xr
    from conftest import _through_file

    from lgswfs.stages import noise_model
    from lgswfs.stages.common import aperture_of
    from lgswfs.stages.predictions import sensor_noise_sums

    cfg, modes, sensor = sh_system
    mags = np.array([6.0, 9.0, 12.0])
    sums = _through_file(
        sensor_noise_sums("sh_lgs", sensor), tmp_path / "sums.nc", "noise_sums", {}, "sums"
    )
    own = noise_model.linear_noise("sh_lgs", cfg, sensor, mags, aperture_of(modes))
    read = noise_model.linear_noise(
        "sh_lgs", cfg, {**sensor, "sums": sums}, mags, aperture_of(modes)
    )
    np.testing.assert_array_equal(read, own)
    corrected = xr.Dataset({"correction_factor": ("mode", np.ones(3))})
    with pytest.raises(ValueError, match="corrected local pyramid"):
        noise_model.linear_noise(
            "pwfs_lgs", cfg, {"sensitivity": corrected, "sums": sums}, mags, aperture_of(modes)
        )


def test_ltao_systems_take_their_single_sensor_s_noise_ratio():
    """With a prediction's residual-model ratio κ(m) per sensor, every LTAO system's residual
    curve is exp(−σ²_fit+alias − κ δσ²) of its own linear noise, the SH systems with the SH's κ
    and the pyramid ones with the pyramid's; κ = 1 gives the linear limits back."""
    import xarray as xr

    from lgswfs.stages.ltao import curves

    mags = np.asarray(LTAO_CFG["magnitudes"])
    kappa = {"sh_lgs": 1.0 + 0.02 * (mags - 3), "pwfs_lgs": np.ones(mags.size)}
    pred = xr.Dataset(
        {"noise_ratio_residual": (("case", "magnitude"), np.array(list(kappa.values())))},
        coords={"case": list(kappa), "magnitude": mags},
    )
    ds = curves(LTAO_CFG, LTAO_SUMS, 1.9, pred)
    lin = ds["limiting_magnitude"].sel(threshold=0.5)
    res = ds["limiting_magnitude_residual_noise"].sel(threshold=0.5)
    for system in ("pwfs_single", "pwfs_ltao", "ingot_ltao"):
        assert float(res.sel(sensor_system=system)) == pytest.approx(
            float(lin.sel(sensor_system=system)), abs=1e-9
        )
    np.testing.assert_allclose(
        ds["limiting_magnitude_subelectron_residual_noise"], ds["limiting_magnitude_subelectron"]
    )
    for system in ("sh_single", "sh_ltao"):
        assert float(res.sel(sensor_system=system)) < float(lin.sel(sensor_system=system))
        with np.errstate(divide="ignore"):
            noise = -np.log(ds["model_strehl"].sel(sensor_system=system).values) - 1.9
        ok = (noise > 1e-3) & (noise < 50)
        np.testing.assert_allclose(
            ds["model_strehl_residual_noise"].sel(sensor_system=system).values[ok],
            np.exp(-1.9 - kappa["sh_lgs"][ok] * noise[ok]),
            rtol=1e-9,
        )
