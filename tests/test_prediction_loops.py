"""The E2E loops on a prediction's own telescope (stages.prediction_loops): the loops, their
summary against the prediction's noise models, the loops' limiting magnitude."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from conftest import small_config

from lgswfs.pipeline.config import ConfigError, prediction_loops_slice
from lgswfs.pipeline.datasets import missing_attributes
from lgswfs.stages import prediction_loops as pl
from lgswfs.stages.loops import build_loop, fixed_frames


def loops_config(**loops):
    """The small 4 m telescope as a prediction system with its loops."""
    return small_config(
        closed_loop={
            "systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}},
            "fit_alias_runs": 2,
            "convergence": {"max_frames": 300},
        },
        predictions={
            "systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m", "fit_alias_from": "4m"}},
            "loops": {
                "systems": ["4m"],
                "cases": {
                    "pwfs_ngs": {
                        "magnitudes": [11.0, 13.0],
                        "screens": 2,
                        "settle_frames": 20,
                        "frames": 100,
                    }
                },
                **loops,
            },
        },
    )


def test_screen_runs_are_the_systems_loops_on_its_fit_alias_screens():
    """Screen 1 is the closed-loop system's fit + alias screen 1; the noiseless loop is the
    loop of that screen to the last digit, above the screen's fitting error; every loop runs the
    same frames; a fainter star adds more noise."""
    from lgswfs.pipeline.config import closed_loop_slice, telescope_slice
    from lgswfs.stages import closed_loop as cl
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import pyramid as pyramid_stage

    cfg = loops_config()
    c = prediction_loops_slice(cfg, "4m", "pwfs_ngs")
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    sens = pyramid_stage.sensitivity(c["pyramid"], modes, "ngs")
    ds = pl.screen_runs("pwfs_ngs", c, modes, {"sensitivity": sens}, 1, progress=False)
    loop, _ = build_loop("pwfs_ngs", c, modes, {"sensitivity": sens}, screen_index=1)
    cv = fixed_frames(c, c["frames"], c["settle_frames"])
    res = loop.run(None, 0.0, np.random.default_rng(0), cv, progress=False)
    assert float(ds["noiseless_residual"]) == res.mean
    assert ds.attrs["noiseless_frames"] == loop.bootstrap_frames + 120
    assert list(ds["n_frames"].values) == [loop.bootstrap_frames + 120] * 2
    # the screen of the closed-loop system's fit + alias loop 1
    same, _ = build_loop("pwfs_ngs", closed_loop_slice(cfg, "4m"), modes, {"sensitivity": sens}, 1)
    assert np.array_equal(loop.screen, same.screen)
    noise = ds["e2e_residual"].values - float(ds["noiseless_residual"])
    assert list(ds["e2e_status"].values) == ["max_frames", "max_frames"]
    assert 0 < noise[0] < noise[1]
    # no loop does better than the least-squares fit of the modes to its screen (without a
    # sensor), and it corrects most of the screen
    fit = cl.fitting_error(closed_loop_slice(cfg, "4m"), modes)["fitting_residual"].values[0]
    assert fit < float(ds["noiseless_residual"]) < 0.2 * loop.open_loop_variance()
    assert ds.attrs["sensor_model"] == "pyramid_diffractive_modulated" and ds.attrs["screen"] == 1
    assert missing_attributes(ds) == []
    with pytest.raises(ValueError, match="pwfs_lgs"):
        pl.screen_runs("pwfs_lgs", c, modes, {"sensitivity": sens}, 1, progress=False)


def synthetic_prediction(mags: np.ndarray, linear: np.ndarray, residual: np.ndarray) -> xr.Dataset:
    """A prediction of one case (pwfs_ngs) with the given noise of its two models, rad²."""
    fa = 2.0
    return xr.Dataset(
        {
            "model_strehl": (("case", "magnitude"), np.exp(-fa - linear)[None]),
            "model_noise_residual": (("case", "magnitude"), residual[None]),
            "limiting_magnitude": (("case", "threshold"), [[14.3]]),
            "limiting_magnitude_residual_noise": (("case", "threshold"), [[14.1]]),
        },
        coords={"case": ["pwfs_ngs"], "magnitude": mags, "threshold": [0.5]},
        attrs={"fit_alias": fa, "fit_alias_system": "16m"},
    )


def synthetic_screen(
    index: int, mags, noise, noise_sem, base: float = 2.0, status=None
) -> xr.Dataset:
    """A :func:`screen_runs` dataset with the given loop noise and errors."""
    status = status or ["converged"] * len(mags)
    return xr.Dataset(
        {
            "noiseless_residual": ((), base),
            "noiseless_residual_sem": ((), 0.0),
            "e2e_residual": (("magnitude",), base + np.asarray(noise, float)),
            "e2e_residual_sem": (("magnitude",), np.asarray(noise_sem, float)),
            "e2e_status": (("magnitude",), np.array(status, dtype=object)),
        },
        coords={"magnitude": np.asarray(mags, float)},
        attrs={
            "system": "40m",
            "case": "pwfs_ngs",
            "screen": index,
            "diameter_m": 40.0,
            "sensor_model": "pyramid_diffractive",
            "estimator": "reduced_intensity_least_squares",
        },
    )


def test_summary_against_the_noise_models():
    """Means over the converged screens, the larger of scatter and propagated errors, ratios
    to each model, pooled where every screen converged; runs at other magnitudes refused."""
    mags = [13.0, 14.0]
    grid = np.round(np.arange(12.0, 15.01, 0.5), 6)
    linear = 0.1 * 4.0 ** (grid - 13)
    pred = synthetic_prediction(grid, linear, 1.5 * linear)
    runs = [
        synthetic_screen(1, mags, [0.15, 0.62], [0.01, 0.01]),
        synthetic_screen(2, mags, [0.15, 0.58], [0.01, 0.01]),
        synthetic_screen(3, mags, [0.15, np.nan], [0.01, np.nan], status=["converged", "diverged"]),
    ]
    s = pl.summary("pwfs_ngs", runs, pred)
    np.testing.assert_allclose(s["e2e_noise_mean"], [0.15, 0.60])
    assert list(s["n_converged"].values) == [3, 2]
    # m = 13: no scatter, the loops' own errors propagated; m = 14: the scatter is larger
    np.testing.assert_allclose(s["e2e_noise_sem"], [np.sqrt(3) * 0.01 / 3, 0.04 / 2])
    np.testing.assert_allclose(s["model_noise_residual"].sel(noise_model="linear"), [0.1, 0.4])
    np.testing.assert_allclose(s["e2e_over_model"].sel(noise_model="residual"), [1.0, 1.0])
    # pooled over m = 13 only (a screen diverged at 14)
    np.testing.assert_allclose(s["e2e_over_model_pooled"].sel(noise_model="linear"), 1.5)
    np.testing.assert_allclose(s["model_limiting_magnitude"], [14.3, 14.1])
    assert s.attrs["prediction_fit_alias"] == 2.0
    with pytest.raises(ValueError, match="rerun"):
        pl.summary("pwfs_ngs", [runs[0], synthetic_screen(2, [13.0, 14.5], [0.1, 1], [0, 0])], pred)
    off_grid = [synthetic_screen(i, [13.2, 14.0], [0.1, 0.5], [0.01, 0.01]) for i in (1, 2)]
    with pytest.raises(ValueError, match="grid"):
        pl.summary("pwfs_ngs", off_grid, pred)


def test_limiting_magnitude_is_exact_for_an_exponential_noise():
    """Noise c·exp(b m) reaches ln 2 at m = ln(ln 2 / c) / b, whichever bracket it falls in."""
    mags = np.array([12.0, 13.0, 13.5, 15.0])
    b, c = 1.3, 1e-8
    noise = c * np.exp(b * mags)
    limit, _ = pl.limiting_magnitude(mags, noise, 0.05 * noise, np.log(2))
    assert limit == pytest.approx(np.log(np.log(2) / c) / b, abs=1e-12)
    assert np.isnan(pl.limiting_magnitude(mags, noise / 1e6, noise, np.log(2))[0])


def test_limiting_magnitudes_error_against_monte_carlo():
    """The first-order error is the spread of the limits of noisy points (5 % errors, 4000
    draws: the spread's own relative error is 1.1 %, so 5 % tolerance)."""
    rng = np.random.default_rng(3)
    mags = np.array([13.0, 14.0])
    noise = np.array([0.3, 1.5])
    sem = 0.05 * noise
    limit, err = pl.limiting_magnitude(mags, noise, sem, np.log(2))
    draws = [
        pl.limiting_magnitude(mags, noise + sem * rng.standard_normal(2), sem, np.log(2))[0]
        for _ in range(4000)
    ]
    assert np.std(draws) == pytest.approx(err, rel=0.05)
    assert np.mean(draws) == pytest.approx(limit, abs=4 * err / np.sqrt(4000) + 0.01 * err)


def test_config_refuses_loops_off_the_grid_or_of_no_prediction():
    with pytest.raises(ConfigError, match=r"predictions\.loops\.cases\.pwfs_ngs\.magnitudes\[1\]"):
        loops_config(cases={"pwfs_ngs": {"magnitudes": [12.0, 12.33]}})
    with pytest.raises(ConfigError, match=r"predictions\.loops\.systems\[0\]"):
        loops_config(systems=["40m"])
    with pytest.raises(ConfigError, match=r"predictions\.loops\.cases"):
        loops_config(cases={"pwfs_lgs": {"magnitudes": [12.0, 13.0]}})
