"""The local-model correction: the spatial frequency of a mode, the fit c(f), the column scaling
it is applied as, the stage's corrected dataset, and the exact sensor of the E2E loop."""

import numpy as np
import pytest

from lgswfs.optics.pupil import PupilGrid
from lgswfs.pyramid.correction import LocalModelCorrection, fit_correction, spatial_frequency
from lgswfs.pyramid.design import sensitivities_of
from lgswfs.stages.common import modal_basis


def test_spatial_frequency_of_a_cosine():
    """cos(2π k x) has RMS|∇φ| / (2π RMS φ) = k: k cycles per metre × a 0.5 m pixel (on a
    square aperture holding whole periods, where ⟨cos²⟩ = ⟨sin²⟩)."""
    grid = PupilGrid(8.0, 256)
    x, y = grid.meshgrid()
    mask = np.ones(x.shape, dtype=bool)
    for k in (0.25, 0.5, 1.0):
        phase = np.cos(2 * np.pi * k * x)[None]
        f = spatial_frequency(phase, mask, grid.pixel_size, 0.5)
        # central differences: sin(2π k dx)/(2π k dx) of the true gradient
        arg = 2 * np.pi * k * grid.pixel_size
        assert f[0] == pytest.approx(0.5 * k * np.sin(arg) / arg, rel=5e-3)


def test_fit_correction_is_the_binned_median_and_flat_outside():
    f = np.linspace(0.05, 0.8, 400)
    ratio = 1 - 0.3 * f**2
    c = fit_correction(f, ratio, n_bins=20)
    inside = np.linspace(0.1, 0.75, 50)
    np.testing.assert_allclose(c(inside), 1 - 0.3 * inside**2, atol=2e-3)
    assert c(0.0) == pytest.approx(c.factor[0]) and c(2.0) == pytest.approx(c.factor[-1])
    assert isinstance(c, LocalModelCorrection)


def test_scaling_columns_scales_the_sensitivities_exactly():
    """D diag(c) has pseudo-inverse diag(1/c) D⁺: s_RON and s_γ of mode i scale by c_i."""
    rng = np.random.default_rng(1)
    D = rng.normal(size=(4 * 30, 12))
    I0 = rng.uniform(0.5, 1.5, size=(4, 30))
    I0 /= I0.sum()
    c = rng.uniform(0.7, 1.0, size=12)
    a_ron, a_g = sensitivities_of(D, I0)
    b_ron, b_g = sensitivities_of(D * c, I0)
    np.testing.assert_allclose(b_ron / a_ron, c, rtol=1e-10)
    np.testing.assert_allclose(b_g / a_g, c, rtol=1e-10)


@pytest.fixture(scope="module")
def small_study():
    """The source-size study of a 4 m design (round 1″ and the configured LGS, 12 modes)."""
    from conftest import small_config

    from lgswfs.pipeline.config import pyramid_slice, telescope_slice
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import pwfs_source_size

    cfg = small_config(
        studies={
            "pwfs_source_size": {"pyramid": "4m", "fwhm_arcsec": [1.0], "convergence_modes": 3}
        }
    )
    cfg["telescopes"]["4m"]["n_modes"] = 12
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    c = {**pyramid_slice(cfg, "4m"), "study": cfg["studies"]["pwfs_source_size"]}
    ds = pwfs_source_size.compute(c, modes, progress=False)
    return cfg, c, modes, ds


@pytest.mark.slow
def test_study_measures_the_local_model_above_the_exact(small_study):
    """The local model over-estimates the pyramid's sensitivity with a 1″ source (15 % at 8 m);
    the exact model converges in its pupil sampling to < 3 % on the IM columns."""
    _, _, _, ds = small_study
    err = ds["s_ron_error_mean_ratio"].sel(model="local").values
    assert np.all(err > 0.02)
    assert float(ds["s_ron_error_mean_ratio_lgs"].sel(model="local")) > 0.02
    assert np.abs(ds["exact_im_sampling_change_lgs"].values).max() < 0.03
    assert ds["correction_lgs"].dims == ("mode",)
    assert np.all(ds["correction_lgs"].values[3:] < 1.0)


@pytest.mark.slow
def test_corrected_sensitivity_applies_the_study(small_study):
    """lgs_model local_corrected: the local model's s × c(f) of the study, and the factor and the
    loop's own (uncorrected) matrix stored."""
    from lgswfs.stages import pyramid as pyramid_stage
    from lgswfs.stages.common import loop_matrix

    cfg, c, modes, ds = small_study
    local = pyramid_stage.sensitivity({**c, "lgs_model": "local"}, modes, "lgs")
    corr = pyramid_stage.sensitivity({**c, "lgs_model": "local_corrected"}, modes, "lgs", ds)
    factor = corr["correction_factor"].values
    np.testing.assert_allclose(corr["s_ron"].values / local["s_ron"].values, factor, rtol=1e-8)
    np.testing.assert_allclose(loop_matrix(corr), local["interaction_matrix"].values, rtol=1e-10)
    assert corr.attrs["lgs_model"] == "local_corrected" and corr.attrs["correction_from"] == "4m"
    with pytest.raises(ValueError, match="needs the pwfs_source_size study"):
        pyramid_stage.sensitivity({**c, "lgs_model": "local_corrected"}, modes, "lgs")


@pytest.mark.slow
def test_exact_loop_sensor_reads_the_residual_on_its_finer_grid(small_study):
    """The E2E sensor interpolates the loop's phase onto the exact model's grid: a tilt stays the
    same tilt inside the pupil, and its noiseless measurement is the exact model's signal of it
    to ≤ 2 % of the signal."""
    from lgswfs.loop.end_to_end import ExactLGSPyramidSensor
    from lgswfs.pyramid import design as pyramid_design

    _, c, modes, _ = small_study
    exact = pyramid_design.exact_lgs_response(
        c, modal_basis(modes), modes=np.arange(2), progress=False
    )
    model = pyramid_design.exact_lgs_sensor(c, exact.pupil_samples)
    sensor = ExactLGSPyramidSensor(model, samples=8)
    coarse = PupilGrid(4.0, 8 * 8)
    x, _ = coarse.meshgrid()
    alpha = 0.05 / 206265
    tilt = 2 * np.pi * alpha * x / 589e-9 * coarse.mask()
    fine = sensor.fine_phase(tilt)
    xf, _ = model.model.sensor.pupil_grid.meshgrid()
    inside = model.model.sensor.pupil_grid.mask()
    ref = 2 * np.pi * alpha * xf / 589e-9
    # exact where the four coarse neighbours are in the pupil; near the edge the nearest-value
    # fill flattens it over less than one coarse sample (≤ 3 % of the tilt's range there)
    err = (fine - ref)[inside]
    assert np.sqrt(np.mean(err**2)) < 0.005 * np.sqrt(np.mean(ref[inside] ** 2))
    assert np.abs(err).max() < 0.03 * np.abs(ref[inside]).max()
    y = sensor.measure(tilt, None, 0.0, np.random.default_rng(0))
    direct = model.signal(model.frame(ref * inside))
    assert np.linalg.norm(y - direct) < 0.02 * np.linalg.norm(direct)
    assert sensor.sensor_model == "pyramid_exact_diffractive_lgs"
