"""The functions whose datasets the claims table reads, against numbers obtained another way:

- :func:`closed_loop.summary`: sensors whose interaction matrices measure each mode on its own
  slopes or pixels, so that D⁺ C D⁺ᵀ is a hand computation, and runs whose excess residual is a
  chosen δ times that noise; δ of the integrator from the closed form of its AR(2) residual;
- :func:`closed_loop.noise_propagation_table`: the inverse-variance mean over the magnitudes of
  the window, by hand;
- :func:`closed_loop.fit_alias`: a loop whose sensor aliases a known part of the screen onto the
  modes, whose converged residual is σ²_fit + σ²_alias in closed form; and the real 4 m system,
  whose residual is bounded below by the least-squares fit of the same screen;
- :func:`sensitivity_ratios`: per-mode ratios with a known mean;
- :func:`asterism.signal_variances_table`: N round spots combined by GLS give 1/N, beside the
  paper's Table 2 as printed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
import xarray as xr
from conftest import small_config

from lgswfs.loop.controller import Integrator
from lgswfs.loop.end_to_end import ClosedLoop
from lgswfs.pipeline.config import closed_loop_slice
from lgswfs.pipeline.datasets import missing_attributes
from lgswfs.stages import asterism
from lgswfs.stages import closed_loop as cl

try:
    from lgswfs.stages.sh_studies import sensitivity_ratios
except ImportError:
    from lgswfs.figures import sensitivity_ratios

G, DELAY = 0.3, 2
# δ of the integrator e_k = e_{k−1} − g e_{k−2} − g w_{k−2} (d = 2): the variance of an AR(2)
# process x_k = φ1 x_{k−1} + φ2 x_{k−2} + ε_k is (1 − φ2) σ²_ε / ((1 + φ2)((1 − φ2)² − φ1²));
# with φ1 = 1, φ2 = −g, σ²_ε = g²: δ = g (1 + g) / ((1 − g)(2 + g)) = 0.39 / 1.61 = 0.24224
DELTA_AR2 = G * (1 + G) / ((1 - G) * (2 + G))
RON = 3.0
UNIT = {"units": "1", "long_name": "-"}


def loop_config(noise_propagation="transfer_function"):
    return {
        "ron_electrons": RON,
        "loop": {"gain": G, "delay_frames": DELAY, "noise_propagation": noise_propagation},
    }


# --- sensors whose noise propagation is a hand computation -------------------------------------
# Mode j is seen only by its own measurements, with responses v_j, so the columns of D are
# orthogonal and the least-squares estimate of mode j is v_jᵀ y / |v_j|²: its variance is
# v_jᵀ C v_j / |v_j|⁴ (C the covariance of those measurements).

N_MODES = 6


def sh_sensor():
    """An SH of 6 subapertures; mode j tilts subaperture j by (a_j, b_j) (slope order: x of all,
    then y of all) and the 2 × 2 centroid covariances are correlated. Returns the datasets and
    the hand-computed V_RON, V_γ per mode."""
    a = np.array([1.0, 2.0, 0.5, 1.5, 3.0, 0.8])
    b = np.array([0.0, 1.0, -1.0, 0.5, -2.0, 0.3])
    ron = np.array([[[2.0, 0.5], [0.5, 1.0]]] * N_MODES) * np.arange(1, 7)[:, None, None]
    ph = np.array([[[1.0, -0.2], [-0.2, 3.0]]] * N_MODES) / np.arange(1, 7)[:, None, None]
    D = np.zeros((2 * N_MODES, N_MODES))
    D[np.arange(N_MODES), np.arange(N_MODES)] = a
    D[N_MODES + np.arange(N_MODES), np.arange(N_MODES)] = b

    def var(c):
        return (a**2 * c[:, 0, 0] + 2 * a * b * c[:, 0, 1] + b**2 * c[:, 1, 1]) / (a**2 + b**2) ** 2

    axes = ("subaperture", "axis", "axis2")
    sens = xr.Dataset(
        {"centroid_cov_ron": (axes, ron, UNIT), "centroid_cov_photon": (axes, ph, UNIT)},
        attrs={"lgswfs_model": "diffractive_sh_band_limited_mft; interaction matrix: push_pull"},
    )
    calib = xr.Dataset({"interaction_matrix": (("measurement", "mode"), D, UNIT)})
    return {"sensitivity": sens, "calibration": calib}, var(ron), var(ph), 1.0


def pyramid_sensor(corrected: bool = False):
    """A pyramid signal of 18 pixels; mode j is seen by pixels 3j … 3j + 2 with responses v_j;
    RON covariance 𝟙, photon covariance diag(I0), 40 % of the photons on the pixels. A corrected
    local model's loop reconstructs with D / c (its own matrix): its variances are c² larger."""
    rng = np.random.default_rng(5)
    v = rng.uniform(0.5, 2.0, (N_MODES, 3)) * rng.choice([-1, 1], (N_MODES, 3))
    i0 = rng.uniform(0.01, 0.1, 3 * N_MODES)
    D = np.zeros((3 * N_MODES, N_MODES))
    for j in range(N_MODES):
        D[3 * j : 3 * j + 3, j] = v[j]
    n2 = (v**2).sum(1)
    v_ron = 1 / n2
    v_ph = (v**2 * i0.reshape(N_MODES, 3)).sum(1) / n2**2
    sens = xr.Dataset(
        {
            "interaction_matrix": (("measurement", "mode"), D, UNIT),
            "reference_intensity": (("pixel",), i0, UNIT),
        },
        attrs={"lgswfs_model": "pyramid_diffractive_jacobian", "photon_fraction": 0.4},
    )
    if corrected:
        c = np.linspace(0.6, 1.4, N_MODES)
        sens["correction_factor"] = ("mode", c, UNIT)
        v_ron, v_ph = v_ron * c**2, v_ph * c**2
        sens.attrs["lgswfs_model"] = "pyramid_local_geometric_corrected"
    return {"sensitivity": sens}, v_ron, v_ph, 0.4


def run_dataset(magnitude, n_photons, mean, sem, status="converged"):
    """What :func:`closed_loop.summary` reads of a run (:func:`closed_loop.run`'s dataset)."""
    s = ("screen",)
    return xr.Dataset(
        {
            "e2e_residual": (s, [mean], UNIT),
            "e2e_residual_sem": (s, [sem], UNIT),
            "e2e_strehl_spread": (s, [0.01], UNIT),
            "e2e_status": (s, np.array([status], dtype=object), UNIT),
            "n_frames": (s, [500], UNIT),
        },
        coords={"screen": ("screen", [0], UNIT)},
        attrs={
            "magnitude": magnitude,
            "n_photons": n_photons,
            "status": status,
            "sensor_model": "toy_frames",
            "estimator": "toy_estimator",
            "diameter_m": 4.0,
        },
    )


def fit_alias_dataset(value, runs=5):
    return xr.Dataset(
        {"fit_alias": ((), value, UNIT)},
        coords={"run": ("run", np.arange(1, runs + 1), UNIT)},
    )


@pytest.mark.parametrize(
    ("case", "make"),
    [
        ("sh_lgs", sh_sensor),
        ("pwfs_ngs", pyramid_sensor),
        ("pwfs_lgs", pyramid_sensor),
        ("pwfs_lgs", lambda: pyramid_sensor(corrected=True)),
    ],
)
def test_summary_noise_model_and_measured_delta(case, make):
    """σ²_RON = V_RON RON²/N², σ²_γ = V_γ/N (N = N_ph × photon fraction, V summed by hand over
    the controlled modes: all for the NGS, 4 … for the LGS); runs whose excess residual is
    δ_true = 0.3 times that give δ measured = 0.3 exactly; the model curves use δ of the AR(2)
    closed form."""
    sensor_ds, v_ron, v_ph, fraction = make()
    first = 0 if case == "pwfs_ngs" else 3
    V_ron, V_ph = v_ron[first:].sum(), v_ph[first:].sum()
    n_ph = np.array([40.0, 400.0, 4000.0])
    mags = np.array([12.0, 9.5, 7.0])
    N = n_ph * fraction
    s_ron, s_ph = V_ron * RON**2 / N**2, V_ph / N
    base, fa, delta_true = 0.8, 1.1, 0.3
    sems, sem0 = np.array([0.01, 0.002, 0.003]), 0.004
    runs = [
        run_dataset(m, n, base + delta_true * (r + p), s)
        for m, n, r, p, s in zip(mags, n_ph, s_ron, s_ph, sems, strict=True)
    ]
    runs.append(run_dataset(14.0, 4.0, np.nan, np.nan, status="diverged"))
    noiseless = run_dataset(np.nan, np.nan, base, sem0)
    s = cl.summary(case, loop_config(), runs, noiseless, fit_alias_dataset(fa), sensor_ds)

    order = np.argsort(mags)  # the summary sorts its runs by magnitude
    np.testing.assert_array_equal(s["magnitude"].values, [*mags[order], 14.0])
    got = s.isel(magnitude=slice(0, 3))
    np.testing.assert_allclose(got["model_sigma2_ron"], s_ron[order], rtol=1e-10)
    np.testing.assert_allclose(got["model_sigma2_photon"], s_ph[order], rtol=1e-10)
    noise = (s_ron + s_ph)[order]
    np.testing.assert_allclose(got["delta_measured"], delta_true, rtol=1e-10)
    np.testing.assert_allclose(
        got["delta_measured_sem"], np.sqrt(sems[order] ** 2 + sem0**2) / noise, rtol=1e-10
    )
    assert s.attrs["delta_transfer_function"] == pytest.approx(DELTA_AR2, rel=1e-10)
    assert s.attrs["delta_model"] == pytest.approx(DELTA_AR2, rel=1e-10)
    np.testing.assert_allclose(got["model_strehl"], np.exp(-fa - DELTA_AR2 * noise), rtol=1e-10)
    np.testing.assert_allclose(
        got["model_strehl_photon"], np.exp(-fa - DELTA_AR2 * s_ph[order]), rtol=1e-10
    )
    np.testing.assert_allclose(
        got["model_strehl_own_noiseless"], np.exp(-base - DELTA_AR2 * noise), rtol=1e-10
    )
    np.testing.assert_allclose(
        got["deviation_residual"], (delta_true - DELTA_AR2) * noise, rtol=1e-10
    )
    np.testing.assert_allclose(got["e2e_strehl"], np.exp(-base - delta_true * noise), rtol=1e-12)
    assert np.isnan(float(s["e2e_strehl"].sel(magnitude=14.0)))
    assert s.attrs["n_diverged"] == 1
    assert (s.attrs["noiseless_residual"], s.attrs["fit_alias"]) == (base, fa)
    assert s.attrs["fit_alias_runs"] == 5
    assert missing_attributes(s) == []


def test_summary_with_a_fixed_delta():
    """A configured δ (the paper's 0.33) replaces the transfer function's in the model curves
    only; the transfer function's is still reported."""
    sensor_ds, v_ron, v_ph, fraction = pyramid_sensor()
    N = 1000.0 * fraction
    noise = v_ron.sum() * RON**2 / N**2 + v_ph.sum() / N
    run = run_dataset(8.0, 1000.0, 0.5 + 0.2 * noise, 0.001)
    s = cl.summary(
        "pwfs_ngs",
        loop_config(0.33),
        [run],
        run_dataset(np.nan, np.nan, 0.5, 0.001),
        fit_alias_dataset(0.7),
        sensor_ds,
    )
    assert s.attrs["delta_model"] == 0.33
    assert s.attrs["delta_transfer_function"] == pytest.approx(DELTA_AR2, rel=1e-10)
    assert float(s["model_strehl"][0]) == pytest.approx(np.exp(-0.7 - 0.33 * noise), rel=1e-10)
    assert float(s["delta_measured"][0]) == pytest.approx(0.2, rel=1e-10)


# --- noise_propagation_table ---------------------------------------------------------------------


def summary_like(mags, noise, delta, sem, delta_model=0.25, validation="independent_test"):
    """What :func:`closed_loop.noise_propagation_table` reads of a summary; the model noise
    δ_model (σ²_RON + σ²_γ) is ``noise`` rad², split 1 : 3 between RON and photons."""
    total = np.asarray(noise, dtype=float) / delta_model
    m = ("magnitude",)
    return xr.Dataset(
        {
            "model_sigma2_ron": (m, 0.25 * total, UNIT),
            "model_sigma2_photon": (m, 0.75 * total, UNIT),
            "delta_measured": (m, np.asarray(delta, dtype=float), UNIT),
            "delta_measured_sem": (m, np.asarray(sem, dtype=float), UNIT),
        },
        coords={"magnitude": ("magnitude", np.asarray(mags, dtype=float), UNIT)},
        attrs={
            "delta_model": delta_model,
            "delta_transfer_function": delta_model,
            "sensor_model": "frames",
            "estimator": "estimator",
            "sensitivity_model": "sensitivity; detail",
            "validation": validation,
        },
    )


def test_noise_propagation_table_is_the_inverse_variance_mean_within_the_window():
    """Window 0.05 … 1 rad² of δσ²_noise: magnitudes with 0.01 and 3 rad² are left out, as are a
    NaN δ and a zero standard error. Kept (δ, sem) = (0.30, 0.01), (0.20, 0.02): weights 10⁴ and
    2500, mean (3000 + 500) / 12500 = 0.28, sem 1/√12500 = 0.0089443."""
    sh = summary_like(
        [6, 8, 10, 12, 13, 14],
        [0.01, 0.1, 0.5, 0.6, 0.7, 3.0],
        [9.0, 0.30, 0.20, np.nan, 5.0, 9.0],
        [0.01, 0.01, 0.02, 0.01, 0.0, 0.01],
    )
    pw = summary_like([8, 10], [0.2, 0.9], [0.5, 0.7], [0.1, 0.1], validation="consistency_check")
    t = cl.noise_propagation_table({("8m", "sh_lgs"): sh, ("16m", "pwfs_lgs"): pw})
    got = t.sel(system="8m", case="sh_lgs")
    assert float(got["delta_measured"]) == pytest.approx(0.28, rel=1e-12)
    assert float(got["delta_measured_sem"]) == pytest.approx(1 / np.sqrt(12500), rel=1e-12)
    assert int(got["n_magnitudes"]) == 2
    assert str(got["magnitudes_run"].values) == "6, 8, 10, 12, 13, 14"
    # equal weights: the plain mean 0.6, sem 0.1/√2
    got = t.sel(system="16m", case="pwfs_lgs")
    assert float(got["delta_measured"]) == pytest.approx(0.6, rel=1e-12)
    assert float(got["delta_measured_sem"]) == pytest.approx(0.1 / np.sqrt(2), rel=1e-12)
    assert str(got["validation"].values) == "consistency_check"
    # cases not run: no value, no name
    assert list(t["case"].values) == ["sh_lgs", "pwfs_lgs"]
    assert list(t["system"].values) == ["16m", "8m"]
    empty = t.sel(system="16m", case="sh_lgs")
    assert np.isnan(float(empty["delta_measured"])) and int(empty["n_magnitudes"]) == 0
    assert str(empty["validation"].values) == ""
    assert float(t["delta_paper"]) == 0.33
    assert missing_attributes(t) == []


def test_noise_propagation_table_without_a_magnitude_in_the_window():
    t = cl.noise_propagation_table({("4m", "pwfs_ngs"): summary_like([6], [2.0], [0.3], [0.01])})
    assert np.isnan(float(t["delta_measured"].sel(system="4m", case="pwfs_ngs")))
    assert int(t["n_magnitudes"].sel(system="4m", case="pwfs_ngs")) == 0


# --- fit_alias ------------------------------------------------------------------------------------


@dataclass
class AliasingSensor:
    """Measures the modal coefficients of the residual, Bᵀe/P, plus A times the coefficients of
    its high-order part, Hᵀe/P (B, H orthonormal for the pupil mean, zero mean, HᵀB = 0)."""

    modes: np.ndarray  # B, (P, n)
    high: np.ndarray  # H, (P, m)
    alias: np.ndarray  # A, (n, m)
    pupil: np.ndarray
    samples: int = 1
    sensor_model: str = "toy_aliasing"
    estimator: str = "toy_projection"

    def measure(self, phase, n_photons, ron, rng):
        e = phase[self.pupil]
        p = e.size
        return self.modes.T @ e / p + self.alias @ (self.high.T @ e / p)


def test_fit_alias_is_the_mean_of_fitting_plus_aliasing_over_the_screens(monkeypatch):
    """With screens φ_i = B c_i + H a_i, the integrator settles where the measurement vanishes,
    u = c_i + A a_i, leaving e = H a_i − B A a_i: σ²_i = |a_i|² + |A a_i|² (fitting + aliasing),
    exactly. The loop uses the config's convergence (transient of 68 frames, after which the
    loop's own poles, |z| = √0.3, have decayed by 0.548⁶⁸ ≈ 10⁻¹⁸): tolerance 1e-9."""
    c = closed_loop_slice(
        small_config(
            closed_loop={
                "systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}},
                "fit_alias_runs": 4,
            }
        ),
        "4m",
    )
    assert (c["loop"]["gain"], c["loop"]["delay_frames"]) == (G, DELAY)
    rng = np.random.default_rng(2)
    n_side, n, m = 24, 5, 8
    y, x = np.mgrid[:n_side, :n_side] - (n_side - 1) / 2
    pupil = x**2 + y**2 <= (n_side / 2) ** 2
    P = int(pupil.sum())
    q, _ = np.linalg.qr(np.column_stack([np.ones(P), rng.normal(size=(P, n + m))]))
    B, H = q[:, 1 : n + 1] * np.sqrt(P), q[:, n + 1 :] * np.sqrt(P)  # zero mean, BᵀB/P = 𝟙
    A = rng.normal(0, 0.3, (n, m))
    coef = rng.normal(0, 2.0, (c["fit_alias_runs"] + 1, n))
    high = rng.normal(0, 0.5, (c["fit_alias_runs"] + 1, m))

    def screen(cfg, grid, index=0):
        phi = np.zeros(pupil.shape)
        phi[pupil] = B @ coef[index] + H @ high[index]
        return phi

    def build_loop(case, cfg, modes_ds, sensor_ds, screen_index=0, threads=1):
        assert case == "pwfs_ngs"
        loop = ClosedLoop(
            screen=screen(cfg, None, screen_index),
            pupil=pupil,
            mode_operator=lambda u: B @ u,
            sensor=AliasingSensor(B, H, A, pupil),
            science_samples=1,
            reconstructor=np.eye(n),
            controlled=np.arange(n),
            controller=Integrator(G, DELAY),
            n_modes=n,
        )
        return loop, None

    monkeypatch.setattr(cl, "screen", screen)
    monkeypatch.setattr(cl, "build_loop", build_loop)
    monkeypatch.setattr(cl, "science_grid", lambda *a: None)
    modes_ds = xr.Dataset(attrs={"diameter_m": 4.0})
    ds = cl.fit_alias(c, modes_ds, xr.Dataset(), progress=False)

    a = high[1:]  # screens 1 … fit_alias_runs (0 is the E2E screen)
    expected = (a**2).sum(1) + ((a @ A.T) ** 2).sum(1)
    np.testing.assert_allclose(ds["noiseless_residual"], expected, rtol=1e-9)
    assert float(ds["fit_alias"]) == pytest.approx(expected.mean(), rel=1e-9)
    assert float(ds["fit_alias_sem"]) == pytest.approx(
        expected.std(ddof=1) / np.sqrt(expected.size), rel=1e-6
    )
    assert (ds.attrs["sensor_model"], ds.attrs["case"]) == ("toy_aliasing", "pwfs_ngs")
    assert ds.sizes["run"] == 4 and list(ds["run"].values) == [1, 2, 3, 4]
    assert missing_attributes(ds) == []


@pytest.mark.slow
def test_fit_alias_of_the_4m_pyramid_is_above_the_least_squares_fit():
    """The real 4 m NGS pyramid: no mirror shape leaves less than the least-squares fit of the
    modes to the same screen (:func:`closed_loop.fitting_error`), so σ²_fit+alias ≥ σ²_fit screen
    by screen; aliasing and the loop's finite convergence make it strictly larger."""
    from lgswfs.pipeline.config import telescope_slice
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import pyramid as pyramid_stage

    cfg = small_config(
        closed_loop={
            "systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}},
            "fit_alias_runs": 2,
            "convergence": {"max_frames": 300},
        }
    )
    c = closed_loop_slice(cfg, "4m")
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    sens = pyramid_stage.sensitivity(c["pyramid"], modes, "ngs", progress=False)
    fa = cl.fit_alias(c, modes, sens, progress=False)
    fit = cl.fitting_error(c, modes)
    assert (fa["noiseless_residual"].values > fit["fitting_residual"].values).all()
    # and the loop corrects: far below the open-loop screens
    grid = cl.science_grid(modes, c["science_samples"])
    open_loop = [np.var(cl.screen(c, grid, i)[grid.mask()]) for i in (1, 2)]
    assert (fa["noiseless_residual"].values < 0.2 * np.array(open_loop)).all()


# --- sensitivity_ratios ---------------------------------------------------------------------------


def sensitivity_like(s_ron, s_gamma, model=""):
    mode = np.arange(1, len(s_ron) + 1)
    return xr.Dataset(
        {"s_ron": ("mode", s_ron, UNIT), "s_gamma": ("mode", s_gamma, UNIT)},
        coords={"mode": ("mode", mode, UNIT)},
        attrs={"lgswfs_model": model},
    )


def test_sensitivity_ratios_are_the_mean_per_mode_ratio_over_modes_4_to_n():
    """PWFS / SH ratio of mode j (zero-based) = j + 1 for s_RON, 2 for s_γ, but 100 on tip, tilt
    and focus (left to the NGS loop); the PWFS has 40 modes, the SH 50, so modes 4 … 40:
    mean of 4 … 40 = 22. The SH's own values vary over modes, so the mean of the ratios (22)
    is not the ratio of the means."""
    rng = np.random.default_rng(0)
    sh = sensitivity_like(rng.uniform(0.1, 10, 50), rng.uniform(0.1, 10, 50))
    r_ron = np.where(np.arange(40) < 3, 100.0, np.arange(40) + 1.0)
    r_g = np.where(np.arange(40) < 3, 100.0, 2.0)
    pw = sensitivity_like(
        sh["s_ron"].values[:40] * r_ron, sh["s_gamma"].values[:40] * r_g, "pyramid_x"
    )
    sh2 = sensitivity_like(np.ones(40), np.ones(40))
    pw2 = sensitivity_like(np.full(40, 3.0), np.full(40, 0.5), "pyramid_y")
    ds = sensitivity_ratios([sh, sh2], [pw, pw2], ["8m", "40m"])
    np.testing.assert_allclose(ds["ratio_s_ron"], [22.0, 3.0], rtol=1e-12)
    np.testing.assert_allclose(ds["ratio_s_gamma"], [2.0, 0.5], rtol=1e-12)
    assert list(ds["telescope"].values) == ["8m", "40m"]
    assert ds.attrs["pwfs_model"] == "pyramid_x; pyramid_y"
    assert missing_attributes(ds) == []


# --- signal_variances_table -----------------------------------------------------------------------


@pytest.mark.slow
def test_signal_variances_table_of_round_spots_is_one_over_n():
    """A sodium layer 0.1 m thick does not elongate the spots: 6 LGS with the round spot's
    covariance combine by GLS to 1/6 of it, for both sensors and both noises (rel. 2e-3: the
    residual elongation, as in test_asterism); beside it the paper's Table 2 as printed."""
    from lgswfs.pipeline.config import pyramid_slice, shack_hartmann_slice

    cfg = small_config(
        lgs={
            "sodium_profile": {
                "kind": "gaussian",
                "altitude_km": 90.0,
                "fwhm_km": 1e-4,
                "n_altitudes": 5,
            }
        },
        ltao={"n_lgs": 6, "shack_hartmann": "4m", "pyramid": "4m"},
    )
    sh = asterism.dataset("shack_hartmann", shack_hartmann_slice(cfg, "4m"), 6)
    pw = asterism.dataset("pyramid", pyramid_slice(cfg, "4m"), 6)
    t = asterism.signal_variances_table([sh, pw])
    assert list(t["sensor"].values) == ["shack_hartmann", "pyramid"]
    np.testing.assert_allclose(t["normalised_variance_ron"], 1 / 6, rtol=2e-3)
    np.testing.assert_allclose(t["normalised_variance_photon"], 1 / 6, rtol=2e-3)
    # paper Table 2: SH 0.81 (RON), 0.24 (photon); PWFS 0.70, 0.50
    np.testing.assert_array_equal(t["paper_ron"], [0.81, 0.70])
    np.testing.assert_array_equal(t["paper_photon"], [0.24, 0.50])
    np.testing.assert_array_equal(t["n_lgs"], [6, 6])
    assert list(t["design"].values) == ["4m", "4m"]
    assert missing_attributes(t) == []


def test_signal_variances_table_reads_each_dataset_and_has_no_paper_value_for_another_sensor():
    def ast(sensor, ron, photon):
        return xr.Dataset(
            attrs={
                "sensor": sensor,
                "design": f"{sensor}_d",
                "n_lgs": 4,
                "ratio_ron": ron,
                "ratio_photon": photon,
            }
        )

    t = asterism.signal_variances_table(
        [ast("pyramid", 0.6, 0.4), ast("ingot", 0.9, 0.3), ast("shack_hartmann", 0.8, 0.2)]
    )
    np.testing.assert_array_equal(t["normalised_variance_ron"], [0.6, 0.9, 0.8])
    np.testing.assert_array_equal(t["normalised_variance_photon"], [0.4, 0.3, 0.2])
    np.testing.assert_array_equal(t["paper_ron"], [0.70, np.nan, 0.81])
    np.testing.assert_array_equal(t["paper_photon"], [0.50, np.nan, 0.24])
