"""The noise model at the closed-loop residual (issue 21): the convolutional optical gains about a
residual against diffractive push-pull about the same screens, their flat-wavefront limit, the
fitting residual, and the fixed point's linear limit (no residual: δ σ², the linear model)."""

import numpy as np
import pytest
import xarray as xr
from test_pyramid_convolutional import WL, modes_config

from lgswfs.atmosphere.phase_screens import phase_screens
from lgswfs.loop.controller import Integrator
from lgswfs.loop.optical_gains import SelectedModeGains, geometric_modes
from lgswfs.loop.residual_model import CoherenceGains, PyramidNoise, ResidualNoiseModel
from lgswfs.optics.coherence import ResidualCoherence, residual_coherence
from lgswfs.optics.modal_basis import fitting_residuals
from lgswfs.pyramid.convolutional import ResidualOpticalGains
from lgswfs.pyramid.diffractive import Pyramid, mode_phases, pyramid_model
from lgswfs.stages import modes
from lgswfs.stages.common import modal_basis


@pytest.fixture(scope="module")
def pyramid_4m():
    """4 m, 8 × 8 pixels, modulation 3 λ/D, 20 modes; its mode maps, R = D⁺ and modes."""
    mds = modes.compute(modes_config(4.0, 8, 20), progress=False)
    model = pyramid_model(Pyramid(4.0, 8, WL, 3.0, pupil_samples=4), batch=16, workers=1)
    phases = mode_phases(modal_basis(mds), model.sensor)
    D = model.jacobian(phases)
    return model, phases, np.linalg.pinv(D), mds


def fitting(model, mds, n, seed):
    """Fitting residuals of von Kármán screens (r0 = 0.15 m at 500 nm) on the pyramid's pupil
    pixels, (n, n_pixels), and the influence matrix and commands that fitted them."""
    pyr = model.sensor
    p = pyr.pupil_mask()
    basis = modal_basis(mds)
    grid = basis.pupil_grid(pyr.pupil_samples)
    assert np.array_equal(grid.mask(), p)
    F = basis.mirror.influence_matrix(grid.coordinates, p)
    r0 = 0.15 * (WL / 5e-7) ** 1.2
    rng = np.random.default_rng(seed)
    scr = phase_screens(pyr.n_pupil, pyr.diameter / pyr.n_pupil, r0, 25.0, n, rng)[:, p]
    return fitting_residuals(scr, F, basis.m2c), F, basis.m2c


def residual_screens(model, mds, phases, n, noise_rms, seed):
    """Fitting residuals plus Gaussian modal errors of ``noise_rms`` rad per mode (0.15: SR
    0.04), (n, n_pup, n_pup)."""
    p = model.sensor.pupil_mask()
    fit, *_ = fitting(model, mds, n, seed)
    rng = np.random.default_rng(seed + 100)
    res = np.zeros((n, *p.shape))
    res[:, p] = fit + rng.normal(0.0, noise_rms, (n, phases.shape[0])) @ phases[:, p]
    return res


def test_gains_are_one_on_a_flat_wavefront(pyramid_4m):
    model, phases, R, mds = pyramid_4m
    n = model.sensor.n_fft
    flat = ResidualCoherence(np.ones((n, n), dtype=complex), floor=1.0, variance=0.0)
    np.testing.assert_allclose(ResidualOpticalGains(model, phases, R)(flat), 1.0, atol=1e-12)


def test_convolutional_gains_against_diffractive_push_pull(pyramid_4m):
    """The same residual screens through both: the convolutional model with their coherence,
    and the diffractive sensor pushed and pulled by 0.01 rad about each screen (its error
    O(a²) ≪ 1 %). The convolutional model is an approximation (infinite pupil, the ensemble's
    coherence for each screen's own phase): measured 3.8 % mean deviation over the modes and
    3–4 % low on tip and tilt at this point (SR 0.04); the test allows 8 % and 6 %. The gains
    themselves are far below 1 (≈ 0.4–0.7), so a model without the residual fails it."""
    model, phases, R, mds = pyramid_4m
    p = model.sensor.pupil_mask()
    res = residual_screens(model, mds, phases, 6, 0.15, seed=1)
    g_conv = ResidualOpticalGains(model, phases, R)(residual_coherence(res, p, model.sensor.n_fft))
    a = 0.01
    g_pp = np.zeros(phases.shape[0])
    for r in res:
        for i, z in enumerate(phases):
            g_pp[i] += (R @ (model.signal(r + a * z) - model.signal(r - a * z)))[i] / (2 * a)
    g_pp /= res.shape[0]
    assert np.all(g_pp < 0.8)
    assert np.mean(np.abs(g_conv / g_pp - 1)) < 0.08
    np.testing.assert_allclose(g_conv[:2], g_pp[:2], rtol=0.06)


def test_gains_of_selected_modes_are_those_of_the_full_computation(pyramid_4m):
    """Each mode's convolutional gain reads only its own response and reconstructor row, so
    computing a subset gives the full computation's values at those modes exactly, and
    SelectedModeGains interpolates between them (end values outside)."""
    model, phases, R, mds = pyramid_4m
    p = model.sensor.pupil_mask()
    coherence = residual_coherence(
        residual_screens(model, mds, phases, 3, 0.15, seed=4), p, model.sensor.n_fft
    )
    full = ResidualOpticalGains(model, phases, R)(coherence)
    sel = geometric_modes(phases.shape[0], 6)
    sub = SelectedModeGains(ResidualOpticalGains(model, phases[sel], R[sel]), sel, len(full))
    g = sub(coherence)
    np.testing.assert_allclose(g[sel], full[sel], rtol=1e-12)
    k = np.arange(len(full))
    np.testing.assert_allclose(g, np.interp(k, sel, full[sel]), rtol=1e-12)
    assert sel[0] == 0 and sel[-1] == len(full) - 1


def test_fitting_residual_removes_the_modes_and_piston_only(pyramid_4m):
    model, phases, _, mds = pyramid_4m
    p = model.sensor.pupil_mask()
    fit, F, m2c = fitting(model, mds, 2, seed=3)
    c = np.random.default_rng(2).normal(size=(2, m2c.shape[1]))
    in_span = (F @ (m2c @ c.T)).T + 0.7
    np.testing.assert_allclose(fitting_residuals(in_span, F, m2c), 0.0, atol=1e-9)
    np.testing.assert_allclose(fitting_residuals(fit, F, m2c), fit, atol=1e-9)
    assert fit.shape == (2, p.sum())


def residual_model(pyramid_4m, fit):
    """The residual model of the 4 m pyramid on its own grid (the science grid), the modes'
    maps as the mirror operator."""
    model, phases, R, _ = pyramid_4m
    pyr = model.sensor
    p = pyr.pupil_mask()
    sensor = PyramidNoise(
        signal_of=lambda x: model.signal(x).astype(float),
        optical_gains=CoherenceGains(ResidualOpticalGains(model, phases, R), p, pyr.n_fft),
        pupil=p,
        reconstructor=R,
        reference_intensity=model.i0.astype(float),
        photon_fraction=model.detector_fraction * (1 - model.outside_valid_fraction),
        science_pupil=p,
    )
    maps = phases[:, p].T
    return ResidualNoiseModel(sensor, lambda c: maps @ c, p, fit, phases.shape[0], 0.3, 2, draws=2)


def test_without_a_residual_the_model_is_the_linear_one(pyramid_4m):
    """No fitting residual and a bright star: g_i → 1 and v_i → δ(g) σ²_i (the linear model)."""
    model, *_ = pyramid_4m
    rm = residual_model(pyramid_4m, np.zeros((2, int(model.sensor.pupil_mask().sum()))))
    st = rm.solve(1e9, 0.5, np.random.default_rng(0))
    assert st.converged
    np.testing.assert_allclose(st.optical_gains, 1.0, atol=1e-4)
    flat = rm.sensor.measurement_noise(np.zeros((1, *rm.pupil.shape)), 1e9, 0.5)
    delta = Integrator(0.3, 2).noise_propagation()
    np.testing.assert_allclose(st.noise, delta * flat, rtol=1e-3)


def test_a_larger_residual_lowers_the_gains_and_raises_the_noise(pyramid_4m):
    """With a fitting residual the gains fall below 1 and the noise exceeds the linear model's;
    a larger residual (the same screens at full strength against 0.3 of it: 3.8 against
    0.29 rad²) lowers the gains (0.40 against 0.92) and raises the excess (1.80 against 1.03).
    The noise's own residual barely moves the gains of this modulated 4 m pyramid (its 20 modes
    are low orders, which only shift the modulation ring: 0.922 at 0.29 rad² of residual,
    0.924 at 0.88 rad², the Jacobian about such residuals agrees), so the residual's size is set
    by the fitting, not the flux."""
    model, phases, _, mds = pyramid_4m
    fit = fitting(model, mds, 2, seed=6)[0]
    delta = Integrator(0.3, 2).noise_propagation()
    flat = np.zeros((1, *model.sensor.pupil_mask().shape))
    ratio, gains = [], []
    for scale in (0.3, 1.0):
        rm = residual_model(pyramid_4m, scale * fit)
        st = rm.solve(3e3, 0.5, np.random.default_rng(0))
        assert st.converged
        linear = delta * rm.sensor.measurement_noise(flat, 3e3, 0.5).sum()
        ratio.append(st.noise.sum() / linear)
        gains.append(st.optical_gains.mean())
    assert 1.0 < ratio[0] < ratio[1]
    assert gains[1] < gains[0] < 1.0


@pytest.fixture(scope="module")
def ngs_system():
    """The small configuration's 4 m NGS pyramid: its noise-model config slice, modes and
    sensitivity."""
    from conftest import small_config

    from lgswfs.pipeline.config import noise_model_slice, telescope_slice
    from lgswfs.stages import pyramid as pyramid_stage

    cfg = small_config(closed_loop={"systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}}})
    c = noise_model_slice(cfg, "4m", "pwfs_ngs")
    c["magnitudes"] = [10.0, 13.0]
    mds = modes.compute(telescope_slice(cfg, "4m"), progress=False)
    return c, mds, {"sensitivity": pyramid_stage.sensitivity(c["pyramid"], mds, "ngs")}


def test_the_model_does_not_depend_on_the_loops_seed(ngs_system):
    """Issue 21: no parameter of the model is tuned to the loops. The loops draw their screens
    and noise from ``seed``; the model from ``noise_model.seed`` only: changing the first
    leaves it bit-identical, changing the second moves it (so the comparison can fail)."""
    from lgswfs.stages import noise_model

    c, mds, sens = ngs_system
    base = noise_model.compute("pwfs_ngs", c, mds, sens, progress=False)
    other_loops = noise_model.compute(
        "pwfs_ngs", {**c, "seed": c["seed"] + 1}, mds, sens, progress=False
    )
    assert base.identical(other_loops)
    reseeded = {**c, "noise_model": {**c["noise_model"], "seed": c["noise_model"]["seed"] + 1}}
    moved = noise_model.compute("pwfs_ngs", reseeded, mds, sens, progress=False)
    assert not np.allclose(moved["model_noise_residual"], base["model_noise_residual"], rtol=1e-6)
    assert base["model_converged"].values.all()
    # the residual model's noise exceeds the linear model's: gains below 1
    assert (base["residual_optical_gain"].values < 1).all()


def test_the_summary_compares_the_loops_with_both_noise_models(ngs_system):
    """model_noise_residual(noise_model, magnitude): δσ² for linear, the noise-model dataset's
    value for residual; e2e_over_model their ratio to the loops' excess over the noiseless run."""
    from lgswfs.stages import closed_loop as cl
    from lgswfs.stages import noise_model

    c, mds, sens = ngs_system
    nm = noise_model.compute("pwfs_ngs", c, mds, sens, progress=False)
    sens = {"sensitivity": sens["sensitivity"].assign_attrs(lgswfs_model="pyramid_diffractive")}
    clean = cl.run("pwfs_ngs", None, c, mds, sens, progress=False)
    faint = cl.run("pwfs_ngs", 13.0, c, mds, sens, progress=False)
    fa = xr.Dataset({"fit_alias": ((), 2.0)}, coords={"run": [1, 2]})
    s = cl.summary("pwfs_ngs", c, [faint], clean, fa, sens, nm)
    res = s["model_noise_residual"].sel(noise_model="residual", magnitude=13.0)
    assert float(res) == float(nm["model_noise_residual"].sel(magnitude=13.0))
    lin = s["model_noise_residual"].sel(noise_model="linear", magnitude=13.0)
    assert float(lin) == pytest.approx(
        s.attrs["delta_model"]
        * float((s["model_sigma2_ron"] + s["model_sigma2_photon"]).sel(magnitude=13.0))
    )
    excess = (faint["e2e_residual"] - clean["e2e_residual"]).item()
    np.testing.assert_allclose(
        s["e2e_over_model"].sel(magnitude=13.0), excess / np.array([lin, res])
    )
    without = cl.summary("pwfs_ngs", c, [faint], clean, fa, sens)
    assert np.isnan(without["model_noise_residual"].sel(noise_model="residual")).all()


def assert_linear_without_a_residual(rm):
    """A SH residual model with its fitting residual removed, bright star (10⁹ photons, RON
    0.5 e⁻), integrator gain 0.3 and 2 frames of delay: tilt gains 1 (2e-3) and the noise δ σ²
    of the model's slope covariance through R (2 %)."""
    flat = ResidualNoiseModel(
        rm.sensor, rm.mode_operator, rm.pupil, np.zeros_like(rm.fitting), rm.n_controlled, 0.3, 2
    )
    st = flat.solve(1e9, 0.5, np.random.default_rng(0))
    np.testing.assert_allclose(st.optical_gains, 1.0, atol=2e-3)
    R = rm.sensor.reconstructor
    c_ron, c_ph = rm.sensor.covariance
    sigma2 = np.einsum("ij,ij->i", (((0.5 / 1e9) ** 2 * c_ron + c_ph / 1e9) @ R.T).T, R)
    np.testing.assert_allclose(st.noise, Integrator(0.3, 2).noise_propagation() * sigma2, rtol=2e-2)


def test_shack_hartmann_model_without_a_residual_is_the_linear_one(sh_system):
    """The SH's residual model with no fitting residual and a bright star: its tilt gains are 1
    (the flat response over itself, through R = D⁺) and the noise δ σ² of the model's slope
    covariance (the per-frame WCoG's second-order excess vanishes with the flux noise)."""
    from lgswfs.stages import noise_model

    c, mds, datasets = sh_system
    c = {**c, "noise_model": {"screens": 1, "draws": 2, "seed": 1}}
    rm = noise_model.residual_model("sh_lgs", c, mds, datasets)
    assert_linear_without_a_residual(rm)
    # about a fitting residual the spots broaden: the WCoG's gains fall below 1
    g = rm.sensor.gains(
        rm.residuals(
            np.ones(rm.n_controlled), np.zeros(rm.n_controlled), np.zeros((1, 1, rm.n_controlled))
        )
    )
    assert 0.5 < g.mean() < 0.999


def test_shack_hartmann_tilt_gains_against_modal_push_pull(sh_system):
    """The SH model's modal gains (each slope's tilt response about the residuals, through
    R diag(g) D) against the direct route: push-pull of each mode through the loop's sensor and
    reconstructor about the same residuals (loop.optical_gains). They share the frames only;
    the tilt route assumes one gain per slope. Tolerance 2 % (the loop-noise study at 8 m:
    0.929 against 0.929)."""
    from lgswfs.loop.optical_gains import geometric_modes, push_pull_gains
    from lgswfs.stages import noise_model

    c, mds, datasets = sh_system
    c = {**c, "noise_model": {"screens": 2, "draws": 1, "seed": 3}}
    rm = noise_model.residual_model("sh_lgs", c, mds, datasets)
    res = rm.residuals(
        np.ones(rm.n_controlled), np.zeros(rm.n_controlled), np.zeros((2, 1, rm.n_controlled))
    )
    sensor = rm.sensor
    g_model = sensor.gains(res)
    selected = geometric_modes(rm.n_controlled, 5)
    maps = []
    for i in selected:
        u = np.zeros(rm.n_controlled)
        u[i] = 1.0
        maps.append(rm._phase(rm.mode_operator(u)))

    def response(ph):
        return sensor.reconstructor @ sensor.signal(ph)

    g_pp = push_pull_gains(response, res, np.array(maps), selected, 0.05).mean(axis=0)
    assert np.all(g_pp < 0.99)  # the residual does lower the gains: the comparison is not 1 = 1
    np.testing.assert_allclose(g_model[selected], g_pp, rtol=0.02)


def test_cross_talk_with_a_diagonal_response_is_the_diagonal_model(pyramid_4m):
    """The cross-talk route (the loop's noise covariance with a response matrix, the static
    error −G⁻¹a) given the diagonal model's own gains as a diagonal response reproduces the
    diagonal model's fixed point (δ(g·g_i)/g_i² σ²_i, −a/g_i), to the iteration's tolerance."""
    import dataclasses

    from lgswfs.loop.residual_model import CrossTalk

    model, phases, R, mds = pyramid_4m
    fit = 0.5 * fitting(model, mds, 2, seed=6)[0]
    diagonal = residual_model(pyramid_4m, fit)
    assert diagonal.cross_talk() is None
    g0 = diagonal.solve(1e12, 0.0, np.random.default_rng(0), tolerance=1e-8).optical_gains
    with_g = residual_model(pyramid_4m, fit)
    with_g.sensor = dataclasses.replace(with_g.sensor, response_of=lambda r: np.diag(g0))
    with_g._cross_talk = CrossTalk(
        np.stack([np.diag(g0)] * fit.shape[0]), g0, -with_g._aliasing / g0
    )
    a = diagonal.solve(3e3, 0.5, np.random.default_rng(1), tolerance=1e-8)
    b = with_g.solve(3e3, 0.5, np.random.default_rng(1), tolerance=1e-8)
    assert a.converged and b.converged
    np.testing.assert_allclose(b.noise, a.noise, rtol=1e-6)
    np.testing.assert_allclose(b.optical_gains, a.optical_gains, rtol=1e-6)


def test_a_response_that_destabilises_the_loop_is_a_lost_loop_not_an_error(pyramid_4m):
    """A cross-talk response with a negative eigenvalue (a mode sensed with its sign reversed)
    puts a closed-loop pole outside the unit circle from the first iteration: the fixed point
    reports the loop lost (not converged, NaN noise) instead of raising."""
    import dataclasses

    from lgswfs.loop.residual_model import CrossTalk

    model, phases, R, mds = pyramid_4m
    fit = 0.5 * fitting(model, mds, 2, seed=6)[0]
    rm = residual_model(pyramid_4m, fit)
    g0 = np.ones(phases.shape[0])
    G = np.diag(g0)
    G[3, 3] = -0.5
    rm.sensor = dataclasses.replace(rm.sensor, response_of=lambda r: G)
    rm._cross_talk = CrossTalk(np.stack([G] * fit.shape[0]), g0, -rm._aliasing / g0)
    st = rm.solve(3e3, 0.5, np.random.default_rng(1))
    assert not st.converged and np.isnan(st.noise.sum())


def test_the_cross_talk_is_computed_once_about_the_noiseless_residual(pyramid_4m):
    """With the diffractive Jacobian as the response: one G per screen, about the loop's
    noiseless operating point (its diagonal near the convolutional gains g₀ there, 8 %), kept
    for the next magnitude; the noise it propagates differs from the diagonal model's."""
    import dataclasses

    model, phases, R, mds = pyramid_4m
    fit = fitting(model, mds, 2, seed=6)[0]
    rm = residual_model(pyramid_4m, fit)
    calls = []

    def response_of(r):
        calls.append(1)
        return R @ model.jacobian(phases, about=r)

    rm.sensor = dataclasses.replace(rm.sensor, response_of=response_of)
    xt = rm.cross_talk()
    assert xt.responses.shape == (2, phases.shape[0], phases.shape[0]) and len(calls) == 2
    diag = np.diagonal(xt.responses, axis1=1, axis2=2).mean(axis=0)
    assert np.mean(np.abs(diag / xt.reference_gains - 1)) < 0.08
    st = rm.solve(3e3, 0.5, np.random.default_rng(0))
    assert st.converged and len(calls) == 2
    plain = residual_model(pyramid_4m, fit).solve(3e3, 0.5, np.random.default_rng(0))
    assert abs(st.noise.sum() / plain.noise.sum() - 1) > 0.01


@pytest.mark.slow
def test_the_cross_talk_predicts_a_diffractive_loop_the_diagonal_does_not(pyramid_4m):
    """Monte Carlo: a closed loop of the diffractive 4 m pyramid (integrator 0.3, 2 frames of
    delay) on a static fitting residual (4.0 rad², SR 0.02), white pixel noise added to every
    frame, 8000 frames. The variance of its modal coefficients about their mean against the
    covariance of the loop with the full response G = R J(r∞) Z about its noiseless residual
    r∞ (:func:`~lgswfs.loop.controller.matrix_noise_covariance`), and with its diagonal only
    (δ(g·G_ii)/G_ii² σ²_i). Measured on 20 000 frames: 0.02579 ± 0.00028 against 0.02582 with
    the cross-talk, 0.02300 (−11 %, 10 standard errors) without. Tolerance: 4 batch-means
    standard errors; the diagonal must be outside them."""
    from lgswfs.loop.controller import matrix_noise_covariance, modal_noise_factor

    model, phases, R, mds = pyramid_4m
    p = model.sensor.pupil_mask()
    r_fit = np.zeros(p.shape)
    r_fit[p] = fitting(model, mds, 2, seed=6)[0][1]
    Zp = phases[:, p]
    g, d, sigma = 0.3, 2, 0.001
    rng = np.random.default_rng(1)

    def run(n, c0, noisy):
        applied = [c0.copy()] * d  # the commands of the last d frames, oldest first
        out = np.empty((n, c0.size))
        for k in range(n):
            e = r_fit.copy()
            e[p] -= applied[0] @ Zp
            y = model.signal(e).astype(float)
            if noisy:
                y = y + sigma * rng.standard_normal(y.size)
            applied = applied[1:] + [applied[-1] + g * (R @ y)]
            out[k] = applied[0]
        return out

    c_inf = run(400, np.zeros(phases.shape[0]), False)[-1]
    # the model's operating point is where this loop settles (with its delay, from e = 0)
    rm = residual_model(pyramid_4m, fitting(model, mds, 2, seed=6)[0][1:])
    e_star = rm.operating_point(tolerance=1e-6)[0]
    np.testing.assert_allclose(e_star, -c_inf, atol=1e-3 * np.abs(c_inf).max())
    r_inf = r_fit.copy()
    r_inf[p] -= c_inf @ Zp
    G = R @ model.jacobian(phases, about=r_inf)
    S = sigma**2 * R @ R.T
    want = np.trace(matrix_noise_covariance(g, d, G, S))
    diagonal = np.sum(modal_noise_factor(g, d, np.diag(G)) * np.diag(S))
    c = run(8200, c_inf, True)[200:]
    tr = ((c - c.mean(axis=0)) ** 2).sum(axis=1)
    b = tr.reshape(-1, 500).mean(axis=1)
    se = b.std(ddof=1) / np.sqrt(b.size)
    assert abs(b.mean() - want) < 4 * se
    assert abs(b.mean() - diagonal) > 4 * se


def test_a_shack_hartmann_of_another_subaperture_count_senses_on_its_own_grid(tmp_path):
    """HARMONI's 68 × 68 SH on the 40 m telescope's 80 × 80, controlling 2900 of its 4000 modes
    (found in the full run: its residual model failed): here a 6 × 6 SH controlling 20 modes on
    the 4 m telescope of 8 × 8 and 40 modes, whose science grid its grid does not divide. The
    model's residuals live on the SH's own pupil grid, it controls the SH's modes, and without
    a residual it is the linear model (δ σ² of the slope covariance, tilt gains 1)."""
    from conftest import _through_file, small_config

    from lgswfs.pipeline.config import closed_loop_slice, telescope_slice
    from lgswfs.stages import noise_model
    from lgswfs.stages import shack_hartmann as sh_stage

    design = {"telescope": "4m", "n_subapertures": 6, "n_modes": 20}
    design |= {"pixel_scale_arcsec": 0.5, "fov_arcsec": 5.0}
    cfg = small_config(
        shack_hartmann={"4m": design},
        closed_loop={"systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}}},
    )
    c = closed_loop_slice(cfg, "4m")
    s = c["shack_hartmann"]
    mds = modes.compute(telescope_slice(cfg, "4m"), progress=False)
    spots = _through_file(sh_stage.spots(s), tmp_path / "spots.nc", "spots", s, sh_stage.MODEL)
    calib = sh_stage.calibration(s, spots, mds, progress=False)
    calib = _through_file(calib, tmp_path / "calib.nc", "calibration", s, "push_pull")
    sens = sh_stage.sensitivity(spots, calib)
    datasets = {"spots": spots, "calibration": calib, "sensitivity": sens}
    c = {**c, "noise_model": {"screens": 1, "draws": 2, "seed": 1}}
    assert (8 * c["science_samples"]) % (6 * s["pupil_samples"])  # the grids do not nest
    rm = noise_model.residual_model("sh_lgs", c, mds, datasets)
    assert rm.pupil.shape == (6 * s["pupil_samples"],) * 2
    assert rm.n_controlled == 20 - 3  # the LGS's tip, tilt and focus not controlled
    assert rm.fitting_variance() > 0
    assert_linear_without_a_residual(rm)


def test_the_operating_point_zeroes_the_loops_signal_where_the_first_order_one_does_not(
    pyramid_4m,
):
    """The noiseless operating point e* is a static equilibrium of the loop: the sensor reads
    nothing about φ_fit + Z e* (R y below 1e-3 of what it reads of φ_fit alone), while about the
    first-order static error −a/g_i of the diagonal model it still reads a signal (a fitting
    residual of 4 rad² is beyond the pyramid's linear range: the two differ)."""
    model, phases, R, mds = pyramid_4m
    fit = fitting(model, mds, 2, seed=6)[0]
    rm = residual_model(pyramid_4m, fit)
    e_star = rm.operating_point(tolerance=1e-6)
    g0 = rm.solve(np.inf, 0.0, np.random.default_rng(0), tolerance=1e-8).optical_gains
    first_order = -rm._aliasing / g0
    for f, e, e1 in zip(fit, e_star, first_order, strict=True):
        read = np.linalg.norm(R @ rm.sensor.signal(rm._phase(f)))
        assert (
            np.linalg.norm(R @ rm.sensor.signal(rm._phase(f + rm.mode_operator(e)))) < 1e-3 * read
        )
        assert (
            np.linalg.norm(R @ rm.sensor.signal(rm._phase(f + rm.mode_operator(e1)))) > 1e-2 * read
        )
