"""End-to-end loop mechanics against exact results: the fitting error of a perfect modal sensor,
the integrator's transient with its delay, δ of white measurement noise, divergence; the SH
loop sensor's per-frame WCoG against a direct computation; and small SH- and pyramid-LGS systems
through the stage functions, with the names of their frame models and estimators."""

from dataclasses import dataclass

import numpy as np
import pytest
import xarray as xr
from conftest import direct_wcog, small_config

from lgswfs.loop.controller import Integrator
from lgswfs.loop.end_to_end import ClosedLoop, Convergence
from lgswfs.optics.aperture import circular
from lgswfs.pipeline.datasets import missing_attributes
from lgswfs.stages import loops
from lgswfs.stages.common import modal_basis

N = 32


@dataclass
class ModalSensor:
    """Measures the least-squares modal coefficients of the phase exactly, plus white noise of
    ``noise_rms`` per mode when ``n_photons`` is given."""

    maps: np.ndarray  # (n_pupil_pixels, n_modes)
    pupil: np.ndarray
    noise_rms: float = 0.0
    samples: int = 1

    def measure(self, phase, n_photons, ron, rng):
        a = np.linalg.lstsq(self.maps, phase[self.pupil], rcond=None)[0]
        if n_photons is not None:
            a = a + rng.normal(0.0, self.noise_rms, a.size)
        return a


def toy_loop(gain=0.3, delay=2, noise_rms=0.0, n_modes=6, sign=1.0, seed=0):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[:N, :N] - (N - 1) / 2
    pupil = x**2 + y**2 <= (N / 2) ** 2
    maps = rng.normal(size=(int(pupil.sum()), n_modes))
    screen = np.zeros((N, N))
    screen[pupil] = maps @ rng.normal(0, 1.0, n_modes) + rng.normal(0, 0.3, int(pupil.sum()))
    loop = ClosedLoop(
        screen=screen,
        pupil=pupil,
        mode_operator=lambda u: maps @ u,
        sensor=ModalSensor(maps, pupil, noise_rms),
        science_samples=1,
        reconstructor=sign * np.eye(n_modes),
        controlled=np.arange(n_modes),
        controller=Integrator(gain, delay),
        n_modes=n_modes,
    )
    return loop, maps, screen, pupil


def test_noiseless_loop_converges_to_the_fitting_error():
    """A perfect modal sensor leaves exactly the part of the screen the modes cannot fit."""
    loop, maps, screen, pupil = toy_loop()
    coef = np.linalg.lstsq(maps, screen[pupil], rcond=None)[0]
    fit = np.var(screen[pupil] - maps @ coef)
    res = loop.run(None, 0.0, np.random.default_rng(1), Convergence(settle=60), progress=False)
    assert res.converged and not res.diverged
    assert res.mean == pytest.approx(fit, rel=1e-6)


def test_transient_follows_the_integrator_with_its_delay():
    """One mode, exact sensing: e_k = e_{k−1} − g e_{k−d}, with the first d frames uncorrected."""
    g, d = 0.3, 2
    loop, maps, screen, pupil = toy_loop(gain=g, delay=d, n_modes=1)
    coef = np.linalg.lstsq(maps, screen[pupil], rcond=None)[0][0]
    fit = np.var(screen[pupil] - maps[:, 0] * coef)
    res = loop.run(None, 0.0, np.random.default_rng(1), Convergence(settle=40), progress=False)
    e = [coef] * d
    for _ in range(20):
        e.append(e[-1] - g * e[-d])
    # residual variance = fitting + (mode coefficient)² × var of the (non-zero-mean) map
    m = maps[:, 0]
    expected = [np.var(screen[pupil] - m * (coef - ek)) for ek in e[:20]]
    assert np.allclose(res.residual[:20], expected, rtol=1e-9)
    assert res.residual[-1] == pytest.approx(fit, rel=1e-6)


def test_white_measurement_noise_is_propagated_by_delta():
    """Excess residual = δ Σ σ_w² (δ = 0.2422 for g = 0.3, d = 2) within the loop's own
    standard error (batch means)."""
    n_modes, sigma = 6, 0.05
    loop, maps, screen, pupil = toy_loop(noise_rms=sigma, n_modes=n_modes)
    clean = loop.run(None, 0.0, np.random.default_rng(1), Convergence(settle=60), progress=False)
    cv = Convergence(settle=60, block=40, min_blocks=100, max_frames=6000, relative_tolerance=1e-4)
    noisy = loop.run(1.0, 0.0, np.random.default_rng(2), cv, progress=False)
    # the maps are not orthonormal: the variance on the pupil of a coefficient error ε is
    # εᵀ (MᵀM / n − m̄ m̄ᵀ) ε; for white ε of variance δσ² its mean is δσ² tr(C)
    n = maps.shape[0]
    C = maps.T @ maps / n - np.outer(maps.mean(0), maps.mean(0))
    delta = Integrator(0.3, 2).noise_propagation()
    expected = delta * sigma**2 * np.trace(C)
    assert abs((noisy.mean - clean.mean) - expected) < 4 * noisy.sem


@pytest.mark.parametrize(("gain", "sign"), [(1.5, 1.0), (0.3, -1.0)])
def test_unstable_or_wrong_sign_loop_is_reported_as_diverged(gain, sign):
    loop, *_ = toy_loop(gain=gain, sign=sign)
    res = loop.run(None, 0.0, np.random.default_rng(1), Convergence(settle=20), progress=False)
    assert res.diverged and not res.converged and np.isnan(res.mean)


def test_pyramid_lgs_system_through_the_stages():
    """A 4 m, 8 × 8 pyramid with the LGS: the noiseless loop corrects most of the screen, a
    faint star adds noise, the dataset is complete."""
    from lgswfs.pipeline.config import closed_loop_slice, telescope_slice
    from lgswfs.stages import closed_loop as cl
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import pyramid as pyramid_stage

    cfg = small_config(
        closed_loop={"systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}}},
    )
    c = closed_loop_slice(cfg, "4m")
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    sens = pyramid_stage.sensitivity(c["pyramid"], modes, "lgs")
    clean = cl.run("pwfs_lgs", None, c, modes, {"sensitivity": sens}, progress=False)
    faint = cl.run("pwfs_lgs", 12.0, c, modes, {"sensitivity": sens}, progress=False)
    assert missing_attributes(clean) == [] and clean.attrs["status"] == "converged"
    assert clean["e2e_residual"].item() < 0.05 * clean["open_loop_variance"].item()
    assert faint["e2e_residual"].item() > clean["e2e_residual"].item()
    # the local model senses and the local model gave the sensitivity: a consistency check
    for ds in (clean, faint):
        assert ds.attrs["sensor_model"] == "pyramid_local_geometric"
        assert ds.attrs["estimator"] == "reduced_intensity_least_squares"
    sens.attrs["lgswfs_model"] = pyramid_stage.model_name(c["pyramid"], "lgs")  # as written
    summary = cl.summary(
        "pwfs_lgs", c, [faint], clean, synthetic_fit_alias(), {"sensitivity": sens}
    )
    assert summary.attrs["validation"] == "consistency_check"
    assert summary.attrs["sensor_model"] == "pyramid_local_geometric"


def test_bootstrap_hands_a_fitted_mirror_to_the_sensor():
    """During the start-up the ideal modal sensor drives the loop and the WFS is not read; the
    loop then converges to the same fitting error, after the start-up and the transient."""
    loop, maps, screen, pupil = toy_loop()
    calls = []
    measure = loop.sensor.measure
    loop.sensor.measure = lambda *a: calls.append(1) or measure(*a)
    loop.bootstrap = lambda e: np.linalg.lstsq(maps, e, rcond=None)[0]
    loop.bootstrap_frames = 15
    res = loop.run(None, 0.0, np.random.default_rng(1), Convergence(settle=30), progress=False)
    coef = np.linalg.lstsq(maps, screen[pupil], rcond=None)[0]
    assert len(calls) == res.residual.size - 15
    assert res.settle == 45 and res.mean == pytest.approx(
        np.var(screen[pupil] - maps @ coef), rel=1e-6
    )


def test_fitting_error_is_the_least_squares_residual_of_the_modes(monkeypatch):
    """σ²_fit from the Gram route equals a dense least-squares fit of the mode maps, and a
    screen made of the modes is fitted exactly."""
    from lgswfs.pipeline.config import closed_loop_slice, telescope_slice
    from lgswfs.stages import closed_loop as cl
    from lgswfs.stages import modes as modes_stage

    cfg = small_config(
        closed_loop={
            "systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}},
            "fit_alias_runs": 2,
        }
    )
    c = closed_loop_slice(cfg, "4m")
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    grid = cl.science_grid(modes, c["science_samples"])
    mask = grid.mask()
    F = modal_basis(modes).mirror.influence_matrix(grid.coordinates, mask).toarray()
    B = F @ modes["m2c"].values
    ds = cl.fitting_error(c, modes)
    for i in range(2):
        phi = cl.screen(c, grid, i + 1)[mask]
        A = np.column_stack([B, np.ones(len(phi))])  # piston is free
        coef, *_ = np.linalg.lstsq(A, phi, rcond=None)
        assert float(ds["fitting_residual"][i]) == pytest.approx(np.var(phi - A @ coef), rel=1e-8)
    assert 0 < float(ds["fitting"]) < np.var(cl.screen(c, grid, 1)[mask])

    in_span = np.zeros(mask.shape)
    in_span[mask] = B @ np.random.default_rng(3).normal(size=B.shape[1]) + 0.7  # + piston
    monkeypatch.setattr(cl, "screen", lambda *a, **k: in_span)
    assert float(cl.fitting_error(c, modes)["fitting"]) < 1e-12 * np.var(in_span[mask])


def synthetic_fit_alias(value: float = 2.0, runs: int = 3) -> xr.Dataset:
    """A fit_alias dataset with σ²_fit+alias = ``value`` rad² over ``runs`` screens (what
    :func:`lgswfs.stages.closed_loop.summary` reads of it)."""
    return xr.Dataset(
        {"fit_alias": ((), value, {"units": "rad2", "long_name": "sigma^2_fit+alias"})},
        coords={"run": ("run", np.arange(1, runs + 1), {"units": "1", "long_name": "screen"})},
    )


def test_sh_loop_sensor_takes_the_wcog_of_each_noisy_frame(sh_system):
    """The SH loop sensor's slopes are the weighted centroid of the noisy frame (weights of the
    spots dataset, its own denominator Σ W I) minus the reference centroid, times the calibrated
    gains, computed directly from the same frame; a subaperture without positive weighted flux
    gives 0."""
    from lgswfs.shack_hartmann.diffractive import detector_frame

    c, _, datasets = sh_system
    sensor, D = loops.sensor_and_matrix("sh_lgs", c, datasets)
    assert sensor.sensor_model == "shack_hartmann_diffractive_lgs_kernels"
    assert sensor.estimator == "wcog_per_frame_denominator"
    assert D.shape == datasets["calibration"]["interaction_matrix"].shape
    n = sensor.model.sensor.pupil_grid.n_pixels
    y, x = (np.mgrid[:n, :n] - (n - 1) / 2) / n
    phase = 3.0 * x + 2.0 * x * y - 1.5 * y**2  # rad: tilt + astigmatism + defocus-like terms
    n_ph, ron = 4.0 * sensor.model.n_valid, 2.0  # 4 photons per subaperture: faint
    got = sensor.measure(phase, n_ph, ron, np.random.default_rng(11))
    img = sensor.model.images(sensor.model.sensor.subaperture_phases(phase)).astype(float)
    frame = detector_frame(img * n_ph, ron, np.random.default_rng(11)) / n_ph
    spots, calib = datasets["spots"], datasets["calibration"]
    args = (
        spots["reference_image"].values.astype(float),
        spots["weight"].values.astype(float),
        calib["optical_gain"].values,
        float(spots.attrs["pixel_scale_arcsec"]),
    )
    expect, flux = direct_wcog(frame[None], *args)
    bad = np.concatenate([flux[0] <= 0, flux[0] <= 0])
    assert bad.any() and not bad.all()
    np.testing.assert_allclose(got[~bad], expect[0][~bad], rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(got[bad], 0.0)
    clean = sensor.measure(phase, None, ron, np.random.default_rng(0))
    np.testing.assert_allclose(clean, direct_wcog(img[None], *args)[0][0], rtol=1e-9)


def test_sh_loop_refuses_spots_that_are_not_the_calibrations(sh_system):

    c, _, datasets = sh_system
    spots = datasets["spots"].copy(deep=True)
    spots["weight"] = spots["weight"] ** 2  # another weighting: other reference centroids
    with pytest.raises(ValueError, match="not made from these spots"):
        loops.sensor_and_matrix("sh_lgs", c, {**datasets, "spots": spots})


@pytest.mark.slow
def test_sh_lgs_system_through_the_stages(sh_system):
    """The SH-LGS loop corrects most of the screen noiselessly, a faint star adds noise; runs and
    summary name the frame model and estimator, the summary calls the comparison an independent
    test; its model curves on the loop's own noiseless residual start from that residual."""
    from lgswfs.loop.controller import Integrator
    from lgswfs.stages import closed_loop as cl

    c, modes, datasets = sh_system
    clean = cl.run("sh_lgs", None, c, modes, datasets, progress=False)
    faint = cl.run("sh_lgs", 11.0, c, modes, datasets, progress=False)
    assert missing_attributes(clean) == [] and clean.attrs["status"] == "converged"
    assert clean["e2e_residual"].item() < 0.05 * clean["open_loop_variance"].item()
    assert faint["e2e_residual"].item() > clean["e2e_residual"].item()
    for ds in (clean, faint):
        assert ds.attrs["sensor_model"] == "shack_hartmann_diffractive_lgs_kernels"
        assert ds.attrs["estimator"] == "wcog_per_frame_denominator"
    s = cl.summary("sh_lgs", c, [faint], clean, synthetic_fit_alias(), datasets)
    assert missing_attributes(s) == []
    assert s.attrs["validation"] == "independent_test"
    assert s.attrs["sensitivity_model"] == datasets["sensitivity"].attrs["lgswfs_model"]
    assert (s.attrs["sensor_model"], s.attrs["estimator"]) == (
        "shack_hartmann_diffractive_lgs_kernels",
        "wcog_per_frame_denominator",
    )
    delta = Integrator(c["loop"]["gain"], c["loop"]["delay_frames"]).noise_propagation()
    base = clean["e2e_residual"].item()
    np.testing.assert_allclose(
        s["model_strehl_own_noiseless_photon"], np.exp(-base - delta * s["model_sigma2_photon"])
    )
    assert (s["model_strehl_own_noiseless"] < s["model_strehl_own_noiseless_photon"]).all()
    table = cl.noise_propagation_table({("4m", "sh_lgs"): s})
    assert str(table["validation"].sel(system="4m", case="sh_lgs").values) == "independent_test"
    # runs of another sensor are not mixed into a summary
    other = faint.assign_attrs(estimator="wcog_frozen_denominator")
    with pytest.raises(ValueError, match="different sensors"):
        cl.summary("sh_lgs", c, [other], clean, synthetic_fit_alias(), datasets)
    old = faint.copy()
    del old.attrs["sensor_model"]
    with pytest.raises(ValueError, match="does not name its sensor"):
        cl.summary("sh_lgs", c, [old], clean, synthetic_fit_alias(), datasets)


@pytest.mark.parametrize(
    ("sensor_model", "sensitivity_model", "kind"),
    [
        ("pyramid_local_geometric", "pyramid_local_geometric", "consistency_check"),
        ("pyramid_local_geometric", "pyramid_local_geometric_corrected", "consistency_check"),
        ("pyramid_exact_diffractive_lgs", "pyramid_exact_diffractive_lgs", "independent_test"),
        ("pyramid_exact_diffractive_lgs", "pyramid_local_geometric", "independent_test"),
        ("pyramid_diffractive_modulated", "pyramid_diffractive_jacobian", "independent_test"),
        (
            "shack_hartmann_diffractive_lgs_kernels",
            "diffractive_sh_band_limited_mft; interaction matrix: push_pull",
            "independent_test",
        ),
    ],
)
def test_validation_kind(sensor_model, sensitivity_model, kind):
    from lgswfs.stages.closed_loop import validation_kind

    assert validation_kind(sensor_model, sensitivity_model) == kind


PHOTOMETRY = {
    "photometry": {
        "zero_point_photons_per_s_per_m2": 8.96e9,
        "throughput": 1.0,
        "frame_rate_hz": 1000.0,
    }
}


def synthetic_summary(case: str, magnitudes: list[float], sums=(3e3, 40.0, 1.0)) -> xr.Dataset:
    """A summary dataset of the 4 m system whose model noise is σ²_RON = V_RON RON²/N²,
    σ²_γ = V_γ/N (``sums``) at ``magnitudes``; E2E = model on its noiseless residual."""
    from lgswfs.estimation.performance import noise_variances
    from lgswfs.optics.photometry import photons

    m = np.asarray(magnitudes, dtype=float)
    n = photons(PHOTOMETRY["photometry"], m, circular(4.0))
    s_ron, s_ph = noise_variances(sums, n, 2.0)
    base, fa, delta = 1.7, 2.2, 0.242
    dims = ("magnitude",)
    unit = {"units": "1", "long_name": "-"}
    sr = np.exp(-base - delta * (s_ron + s_ph))
    return xr.Dataset(
        {
            "n_photons": (dims, n, unit),
            "model_sigma2_ron": (dims, s_ron, unit),
            "model_sigma2_photon": (dims, s_ph, unit),
            "model_strehl": (dims, np.exp(-fa - delta * (s_ron + s_ph)), unit),
            "model_strehl_photon": (dims, np.exp(-fa - delta * s_ph), unit),
            "model_strehl_own_noiseless": (dims, sr, unit),
            "model_strehl_own_noiseless_photon": (dims, np.exp(-base - delta * s_ph), unit),
            "e2e_strehl": (dims, np.where(m < 13, sr, np.nan), unit),
            "e2e_strehl_spread": (dims, 0.05 * sr, unit),
            "e2e_status": (dims, np.where(m < 13, "converged", "diverged").astype(object), unit),
        },
        coords={"magnitude": ("magnitude", m, unit)},
        attrs={
            "fit_alias": fa,
            "fit_alias_runs": 3,
            "noiseless_residual": base,
            "delta_model": delta,
            "diameter_m": 4.0,
            "ron_electrons": 2.0,
            "validation": "independent_test" if case != "pwfs_lgs" else "consistency_check",
        },
    )


def test_fig_cl_model_curves_are_exact_between_the_magnitudes(tmp_path):
    """Between the summary's magnitudes the drawn model is exp(−σ²_0 − δ(σ²_RON + σ²_γ)) of the
    photometry (σ²_RON ∝ N⁻², σ²_γ ∝ N⁻¹), on either baseline; at them it is the stored curves."""
    from lgswfs.estimation.performance import noise_variances
    from lgswfs.figures import closed_loop as cl_figures
    from lgswfs.optics.photometry import photons
    from lgswfs.stages.common import CASES

    ds = synthetic_summary("sh_lgs", [6.0, 10.0, 14.0])
    for baseline, var in (("fit_alias", "model_strehl"), ("own", "model_strehl_own_noiseless")):
        stored = ds[var].values
        np.testing.assert_allclose(
            cl_figures.model_strehl_curve(ds, ds["magnitude"].values, baseline), stored, rtol=1e-12
        )
    mid = np.array([7.3, 12.6])
    s_ron, s_ph = noise_variances(
        (3e3, 40.0, 1.0), photons(PHOTOMETRY["photometry"], mid, circular(4.0)), 2.0
    )
    np.testing.assert_allclose(
        cl_figures.model_strehl_curve(ds, mid, "own"), np.exp(-1.7 - 0.242 * (s_ron + s_ph)), 1e-10
    )
    np.testing.assert_allclose(
        cl_figures.model_strehl_curve(ds, mid, "fit_alias", photon_only=True),
        np.exp(-2.2 - 0.242 * s_ph),
        rtol=1e-10,
    )
    summaries = {("4m", c): synthetic_summary(c, [6.0, 10.0, 14.0]) for c in CASES}
    cl_figures.plot_closed_loop(summaries, ["4m"], tmp_path / "fig_CL.png")
    assert (tmp_path / "fig_CL.png").stat().st_size > 10_000


def test_linearised_local_pyramid_is_the_first_order_of_the_local_model():
    """The diagnostic sensor's ΔI = J G φ is the tangent of the local model's non-linear ΔI: the
    remainder of a phase a φ is second order (halving a quarters it) and is small at a small a;
    it refuses noisy frames."""
    from lgswfs.loop.end_to_end import LinearisedLocalPyramidSensor, LocalPyramidSensor
    from lgswfs.pipeline.config import pyramid_slice
    from lgswfs.pyramid.design import local_model

    cfg = small_config()
    model = local_model(pyramid_slice(cfg, "4m"))
    full, lin = LocalPyramidSensor(model), LinearisedLocalPyramidSensor(model)
    n = model.geometry.pupil_grid.n_pixels
    y, x = (np.mgrid[:n, :n] - (n - 1) / 2) / n
    phase = 2.0 * np.sin(2 * np.pi * 1.5 * x) * np.cos(2 * np.pi * y) + 1.0 * x * y  # rad
    rng = np.random.default_rng(0)

    def remainder(a):
        exact = full.measure(a * phase, None, 0.0, rng)
        first = lin.measure(a * phase, None, 0.0, rng)
        return np.linalg.norm(exact - first), np.linalg.norm(first)

    (r1, s1), (r2, s2) = remainder(0.2), remainder(0.1)
    assert s1 == pytest.approx(2 * s2, rel=1e-12)  # linear by construction
    assert r1 / r2 == pytest.approx(4.0, rel=0.1)  # the local model's remainder is O(a²)
    assert r2 < 0.02 * s2
    with pytest.raises(ValueError, match="noiseless"):
        lin.measure(phase, 100.0, 0.0, rng)


def test_loop_noise_injects_the_noise_models_covariance(sh_system):
    """The loop-noise study's injected noise is the noise model's: its per-mode variances
    through the loop's own reconstructor sum to the V_RON, V_γ of the closed-loop noise model
    (:func:`lgswfs.stages.common.noise_sums`), and the frozen variant is the linear M."""
    from lgswfs.loop.residual_noise import modal_variances
    from lgswfs.stages import loop_noise
    from lgswfs.stages.common import noise_sums

    c, modes, datasets = sh_system
    loop, _ = loops.build_loop("sh_lgs", c, modes, datasets)
    factors = loop_noise.noise_factors("sh_lgs", datasets)
    v_ron, v_ph = modal_variances(loop.reconstructor, factors)
    want = noise_sums("sh_lgs", datasets, loop=True)
    assert (v_ron.sum(), v_ph.sum(), factors[2]) == pytest.approx(want, rel=1e-9)
    sensors = loop_noise.variants(loop, factors)
    assert list(sensors) == ["injected", "frozen", "full"]
    assert sensors["frozen"].estimator == "wcog_frozen_denominator"
    # the frozen M is the direct WCoG renormalised by the reference's weighted flux:
    # g (Σ W x I / Σ W I − c) × Σ W I / Σ W I0, subaperture by subaperture (no matrix)
    sh = loop.sensor.model.sensor
    phase = np.random.default_rng(0).normal(0, 0.3, (sh.pupil_grid.n_pixels,) * 2)
    img = loop.sensor.model.images(sh.subaperture_phases(phase)).astype(float)
    spots, calib = datasets["spots"], datasets["calibration"]
    ref, w = spots["reference_image"].values.astype(float), spots["weight"].values.astype(float)
    args = (ref, w, calib["optical_gain"].values, float(spots.attrs["pixel_scale_arcsec"]))
    direct, flux = direct_wcog(img[None], *args)
    ratio = np.tile(flux[0] / (w * ref).sum(axis=(1, 2)), 2)
    np.testing.assert_allclose(
        sensors["frozen"].measure(phase, None, 0.0, None), direct[0] * ratio, rtol=1e-8, atol=1e-12
    )


@pytest.fixture(scope="module")
def pwfs_lgs_4m():
    """The 4 m, 8 × 8 pyramid-LGS system of the stages (its local model: cheap loops)."""
    from lgswfs.pipeline.config import closed_loop_slice, telescope_slice
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import pyramid as pyramid_stage

    cfg = small_config(
        closed_loop={"systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}}},
    )
    c = closed_loop_slice(cfg, "4m")
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    sens = pyramid_stage.sensitivity(c["pyramid"], modes, "lgs")
    sens.attrs["lgswfs_model"] = pyramid_stage.model_name(c["pyramid"], "lgs")
    return c, modes, {"sensitivity": sens}


def test_loops_on_several_screens_pair_each_screen_with_its_noiseless_loop(pwfs_lgs_4m):
    """Screens 0 … n − 1: screen 0 is the single-screen loop (its seeds kept), the others are
    other turbulence; the summary's noise is the mean over the screens of each screen's residual
    minus the same screen's noiseless residual, δ its ratio to the model's Σσ²."""
    from lgswfs.stages import closed_loop as cl

    c, modes, sens = pwfs_lgs_4m
    one = cl.run("pwfs_lgs", 12.0, c, modes, sens, progress=False)
    c3 = {**c, "screens": 3}
    clean = cl.run("pwfs_lgs", None, c3, modes, sens, progress=False)
    faint = cl.run("pwfs_lgs", 12.0, c3, modes, sens, progress=False)
    assert missing_attributes(faint) == []
    assert faint["e2e_residual"].sel(screen=0).item() == one["e2e_residual"].item()
    base = clean["e2e_residual"].values
    assert base.size == 3 and np.unique(base).size == 3  # three screens, three fits
    s = cl.summary("pwfs_lgs", c3, [faint], clean, synthetic_fit_alias(), sens)
    assert missing_attributes(s) == [] and s.attrs["n_screens"] == 3
    noise = faint["e2e_residual"].values - base
    np.testing.assert_allclose(s["e2e_noise"].sel(magnitude=12.0), noise)
    np.testing.assert_allclose(s["e2e_noise_mean"], noise.mean())
    assert s["e2e_noise_sem"].item() >= noise.std(ddof=1) / np.sqrt(3) * (1 - 1e-12)
    sigma2 = float((s["model_sigma2_ron"] + s["model_sigma2_photon"]).squeeze())
    np.testing.assert_allclose(s["delta_measured"], noise.mean() / sigma2)
    assert s.attrs["noiseless_residual"] == pytest.approx(base.mean())
    # runs of other screens than the noiseless run's are refused
    with pytest.raises(ValueError, match="noiseless run's screens"):
        cl.summary("pwfs_lgs", c, [faint], one, synthetic_fit_alias(), sens)


def test_screen_noise_error_is_the_scatter_or_the_loops_own():
    """Five screens whose noise differs by ±0.1 and loops with errors 0.01: the scatter over √5;
    loops with errors 1: their own errors propagated, 1/√5 × √2 (noiseless and noisy loop); one
    screen: its own error; a diverged loop is left out of the mean."""
    from lgswfs.stages.common import screen_noise

    base = np.zeros(5)
    e2e = np.array([[1.0, 1.1, 0.9, 1.1, 0.9]]).T
    ok = np.ones((5, 1), dtype=bool)
    small = screen_noise(base, np.full(5, 0.01), e2e, np.full((5, 1), 0.01), ok)
    assert small["mean"][0] == pytest.approx(1.0)
    assert small["sem"][0] == pytest.approx(e2e.std(ddof=1) / np.sqrt(5))
    large = screen_noise(base, np.ones(5), e2e, np.ones((5, 1)), ok)
    assert large["sem"][0] == pytest.approx(np.sqrt(2) / np.sqrt(5))
    single = screen_noise(base[:1], np.array([0.3]), e2e[:1], np.array([[0.4]]), ok[:1])
    assert single["sem"][0] == pytest.approx(0.5)
    ok[1] = False
    part = screen_noise(base, np.full(5, 0.01), e2e, np.full((5, 1), 0.01), ok)
    assert part["n_ok"][0] == 4 and part["mean"][0] == pytest.approx(np.mean([1.0, 0.9, 1.1, 0.9]))


def test_ratio_pooled_over_magnitudes_that_share_the_screens():
    """Screens whose ratio is the same at every magnitude (errors fully correlated): pooling 4
    magnitudes must not shrink the screen-to-screen error by √4; independent errors (a different
    draw per magnitude) come out near the inverse-variance value."""
    from lgswfs.stages.closed_loop import pooled_over_screens

    a = np.array([0.9, 1.0, 1.1, 1.2, 0.8])
    ratios = np.repeat(a[:, None], 4, axis=1)
    sem = np.full(4, a.std(ddof=1) / np.sqrt(5))
    mean, err = pooled_over_screens(ratios, sem)
    assert mean == pytest.approx(1.0)
    assert err == pytest.approx(a.std(ddof=1) / np.sqrt(5))  # not / √20
    rng = np.random.default_rng(3)
    trials = [
        pooled_over_screens(1.0 + 0.1 * rng.standard_normal((5, 4)), np.full(4, 0.1 / np.sqrt(5)))
        for _ in range(400)
    ]
    means, errs = np.array(trials).T
    # the inverse-variance error 0.1 / √20 describes the spread of the pooled means (±10 %)
    assert np.std(means) == pytest.approx(0.1 / np.sqrt(20), rel=0.1)
    assert (errs >= 0.1 / np.sqrt(20) - 1e-12).all()


def test_loops_with_fixed_frames_average_the_same_frames(pwfs_lgs_4m):
    """``frames`` in the slice: every loop, noiseless or not and on every screen, runs its
    transient and then exactly that many frames (the stopping rule is not consulted)."""
    from lgswfs.stages import closed_loop as cl
    from lgswfs.stages.loops import convergence

    c, modes, sens = pwfs_lgs_4m
    c2 = {**c, "screens": 2, "frames": 40}
    clean = cl.run("pwfs_lgs", None, c2, modes, sens, progress=False)
    faint = cl.run("pwfs_lgs", 12.0, c2, modes, sens, progress=False)
    want = clean.attrs["settle_frames"] + 40
    assert clean.attrs["settle_frames"] >= convergence(c).settle
    for ds in (clean, faint):
        assert ds["n_frames"].values.tolist() == [want, want]
