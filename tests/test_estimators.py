"""Best linear estimators and Cramér-Rao bounds (lgswfs.estimation.best_estimators, lgswfs.stages.estimators):
analytic cases, Gauss-Markov orderings, two independent routes to the SH bound, a Monte Carlo of
the weighted estimator, the shift theorem of the spot model and the linear range."""

import numpy as np
import pytest
import scipy.sparse as sp
import xarray as xr
from conftest import top_hat_lgs
from test_matched_filter import pixel_gaussian

from lgswfs.estimation.best_estimators import (
    fisher_bound_sum,
    interpolate_log,
    pixel_variances,
    weighted_noise_sums,
)
from lgswfs.estimation.performance import modal_noise_sums, noise_variances, score_noise_sums
from lgswfs.optics.aperture import circular
from lgswfs.shack_hartmann.matched_filter import matched_filter, tilt_information
from lgswfs.stages.estimators import (
    ESTIMATORS,
    LTAO_ESTIMATORS,
    linear_range,
    residual_ratios,
)


@pytest.fixture(scope="module")
def sh_model_8m():
    """The paper's 8 m SH (16 × 16, 0.5″ pixels, 5″ field, 16 pupil samples per subaperture)
    with a side-launched top-hat LGS, its focal grid 1″ larger to move images."""
    from lgswfs.shack_hartmann.diffractive import ShackHartmann, spot_model

    sh = ShackHartmann(8.0, 16, 0.5, 5.0, 589e-9, pupil_samples=16)
    return spot_model(sh, top_hat_lgs(8.0), margin_arcsec=1.0)


def random_problem(n_meas=60, n_modes=8, seed=1):
    rng = np.random.default_rng(seed)
    D = rng.normal(size=(n_meas, n_modes))
    i0 = rng.uniform(0.2, 3.0, n_meas)
    i0 /= i0.sum()
    return D, i0


def explicit_sums(D, w, variances):
    """Σ_i (R V Rᵀ)_ii with R formed explicitly from D⁺ of the whitened D (numpy's SVD), the
    reference the estimators' factorised routes are checked against."""
    sw = np.sqrt(w)
    R = np.linalg.pinv(sw[:, None] * D) * sw[None, :]
    return [float(np.einsum("ip,p,ip->", R, v, R)) for v in variances]


def test_weighted_sums_against_the_explicit_reconstructor():
    """weighted_noise_sums (a factorisation, R never formed) against R formed explicitly; with
    W = 𝟙 it is D⁺, the pipeline's modal_noise_sums (paper Eq. 1)."""
    D, i0 = random_problem()
    vs = [np.ones_like(i0), i0]
    w = 1.0 / pixel_variances(i0, 40.0, 1.5)
    np.testing.assert_allclose(
        weighted_noise_sums(D, w, vs, source="ngs"), explicit_sums(D, w, vs), rtol=1e-9
    )
    ours = weighted_noise_sums(D, np.ones_like(i0), vs, source="ngs")
    np.testing.assert_allclose(ours, explicit_sums(D, np.ones_like(i0), vs), rtol=1e-9)
    ref = modal_noise_sums(D, [sp.identity(i0.size), sp.diags(i0)])
    np.testing.assert_allclose(ours, ref, rtol=1e-10)


def test_bound_of_a_diagonal_sensor_is_sum_of_variance_over_gain_squared():
    """One measurement per mode, y_i = d_i m_i + n_i: the bound is Σ_i var_i / d_i²."""
    d = np.array([0.5, 2.0, 3.0, 1.5, 4.0])
    var = np.array([1.0, 0.3, 2.0, 0.7, 0.1])
    assert fisher_bound_sum(np.diag(d), var, source="ngs") == pytest.approx(np.sum(var / d**2))
    # the LGS leaves the first 3 modes to a noiseless loop: the sum is over the others
    assert fisher_bound_sum(np.diag(d), var) == pytest.approx(np.sum(var[3:] / d[3:] ** 2))


def test_weighted_least_squares_reaches_the_bound_at_its_design_flux_only():
    """Gauss-Markov: R = (DᵀC_d⁻¹D)⁻¹DᵀC_d⁻¹ has noise (DᵀC_d⁻¹D)⁻¹ at the design flux and more
    than the bound at any other; plain least squares has more than the bound unless the pixel
    variances are equal (the RON limit), where it is efficient."""
    D, i0 = random_problem()
    ron, n_design = 2.0, 50.0
    w = 1.0 / pixel_variances(i0, n_design, ron)
    v = weighted_noise_sums(D, w, [np.ones_like(i0), i0], source="ngs")
    for n in (5.0, 50.0, 500.0, 5e4):
        r, p = noise_variances((*v, 1.0), np.array([n]), ron)
        bound = fisher_bound_sum(D, pixel_variances(i0, n, ron), source="ngs")
        if n == n_design:
            assert (r + p)[0] == pytest.approx(bound, rel=1e-10)
        else:
            assert (r + p)[0] > bound * (1 + 1e-6)
    ls = modal_noise_sums(D, [sp.identity(i0.size), sp.diags(i0)])
    r, p = noise_variances((*ls, 1.0), np.array([1e-3]), 1e3)  # RON-dominated
    bound = fisher_bound_sum(D, pixel_variances(i0, 1e-3, 1e3), source="ngs")
    assert (r + p)[0] == pytest.approx(bound, rel=1e-6)


def test_weighted_estimator_monte_carlo():
    """Draws of y = n with the pixels' Poisson-like Gaussian noise at a flux n: the empirical
    summed variance of R y matches V_RON σ²/n² + V_γ/n within its sampling error."""
    D, i0 = random_problem(n_meas=40, n_modes=5, seed=3)
    ron, n_design, n = 1.0, 30.0, 200.0
    w = 1.0 / pixel_variances(i0, n_design, ron)
    v = weighted_noise_sums(D, w, [np.ones_like(i0), i0], source="ngs")
    r, p = noise_variances((*v, 1.0), np.array([n]), ron)
    rng = np.random.default_rng(0)
    draws = 40000
    y = rng.normal(size=(draws, i0.size)) * np.sqrt(pixel_variances(i0, n, ron))
    Dw = D * w[:, None]
    R = np.linalg.solve(D.T @ Dw, Dw.T)
    est = y @ R.T
    emp = est.var(axis=0).sum()
    # the sum of 5 variances: relative error ≲ sqrt(2/draws) per variance
    assert emp == pytest.approx((r + p)[0], rel=4 * np.sqrt(2 / draws))


def test_sh_bound_two_routes():
    """The SH's modal bound from the tilt information (score_noise_sums with S = F) equals the
    noise of the flux-free matched filter's slopes combined by GLS with their covariance (another
    route: the filter's rows, then M C Mᵀ, then the weighted modal least squares)."""
    rng = np.random.default_rng(5)
    n_sub, n, ron = 6, 300.0, 1.5
    spots = [
        pixel_gaussian(16, 0.25, s, 1.8 * s, x0=0.1 * k)
        for k, s in enumerate(rng.uniform(0.4, 0.8, n_sub))
    ]
    I0, gx, gy = (np.concatenate([s[i] for s in spots]) for i in range(3))
    T = rng.normal(size=(2 * n_sub, 7))
    info = tilt_information(I0, gx, gy, n, ron)
    bound = score_noise_sums(T, info, info)[0]
    cent = matched_filter(I0, gx, gy, n, ron, constrain_flux=False)
    var = pixel_variances(I0, n, ron).ravel()
    M = cent.matrix
    C = (M.multiply(var[None, :]) @ M.T).toarray()
    blocks = np.stack([C[np.ix_([k, k + n_sub], [k, k + n_sub])] for k in range(n_sub)])
    W = np.linalg.inv(blocks)
    gls = score_noise_sums(T, W, W @ blocks @ W)[0]
    assert gls == pytest.approx(bound, rel=1e-8)
    # unweighted D⁺ of the same slopes is worse: the spots differ
    from lgswfs.estimation.performance import block_noise_sums

    assert block_noise_sums(T, blocks)[0] > bound * 1.001


def test_linear_range_of_a_cubic_response():
    """s(α) = α − α³/a²: |s − α| = 0.1 α at α = a √0.1."""
    a = 2.0
    tilts = np.geomspace(0.01, 5.0, 400)
    resp = tilts - tilts**3 / a**2
    assert linear_range(tilts, resp) == pytest.approx(a * np.sqrt(0.1), rel=1e-3)
    assert np.isnan(linear_range(tilts, tilts))  # never departs


def test_interpolate_log_of_the_two_term_noise():
    """A two-term noise curve a/N² + b/N sampled every magnitude is recovered on a fine grid to
    0.3 % (the bounds are drawn this way; 0.2 % measured)."""
    m = np.arange(3.0, 15.01, 1.0)
    fine = np.arange(3.0, 15.001, 0.05)
    flux = lambda mag: 1e6 * 10 ** (-0.4 * mag)  # noqa: E731
    f = lambda mag: 4.0 / flux(mag) ** 2 + 1.0 / flux(mag)  # noqa: E731
    np.testing.assert_allclose(interpolate_log(m, f(m), fine), f(fine), rtol=3e-3)


def test_shifted_images_are_the_tilted_images(sh_model_8m):
    """SpotModel.images(shift_arcsec) against the tilt phase: the same response of the paper's
    WCoG (image ⊗ 1″ weighting) to a 0.05″ push-pull, to 0.2 % in the median subaperture and
    2 % in the worst. (The tilt phase's PSF, one period of pupil_samples λ/d with its wings
    folded in, moves its folded wings less than the shift does: with 8 pupil samples instead of
    16 the WCoG's responses differ by 5 %.) And against the same image moved by exactly one
    detector pixel."""
    from lgswfs.shack_hartmann.calibration import tilt_phases
    from lgswfs.shack_hartmann.centroiding import centroider, weighting

    m = sh_model_8m
    p = m.sensor.pixel_scale_arcsec
    flat = m.images().astype(float)
    cent = centroider(flat, weighting(flat, "image_gaussian", p, 1.0), p)
    n, a = m.n_valid, 0.05
    r = {}
    for kind in ("tilt", "shift"):
        im = {
            sign: (
                m.images(tilt_phases(m, sign * a, 0.0))
                if kind == "tilt"
                else m.images(shift_arcsec=(sign * a, 0.0))
            ).astype(float)
            for sign in (1, -1)
        }
        r[kind] = (cent.slopes(im[1]) - cent.slopes(im[-1]))[:n] / (2 * a)
    ratio = r["shift"] / r["tilt"]
    assert np.median(ratio) == pytest.approx(1.0, abs=2e-3)
    assert np.all(np.abs(ratio - 1) < 0.02)
    one = m.images(shift_arcsec=(p, 0.0))
    np.testing.assert_allclose(one[:, :, 1:], flat[:, :, :-1], atol=1e-4 * flat.max())


def test_block_bound_is_the_score_route():
    """block_fisher_bound_sum (whitened tilts, one Cholesky) against score_noise_sums with the
    score covariance = the information (the GLS of the tilts): the same bound by two codes."""
    rng = np.random.default_rng(2)
    n_sub = 30
    T = rng.normal(size=(2 * n_sub, 12))
    A = rng.normal(size=(n_sub, 2, 2))
    info = A @ np.swapaxes(A, 1, 2) + 0.1 * np.eye(2)
    from lgswfs.estimation.best_estimators import block_fisher_bound_sum

    assert block_fisher_bound_sum(T, info) == pytest.approx(
        score_noise_sums(T, info, info)[0], rel=1e-10
    )


def test_pyramid_bound_by_pixel_blocks_is_the_dense_bound():
    """The local pyramid's D = J T: the bound from the per-pixel 2 × 2 informations
    (jacobian_gram, block_fisher_bound_sum: the LTAO route) equals the dense (Dᵀ C⁻¹ D)⁻¹ of the
    single sensor, and jacobian_gram with unit and I0 weights gives the score covariances."""
    from lgswfs.estimation.best_estimators import block_fisher_bound_sum, jacobian_gram
    from lgswfs.pyramid.local import local_pyramid, local_tilts, score_covariances

    lp = local_pyramid(4.0, 8, 589e-9, top_hat_lgs(4.0))
    J, i0 = lp.jacobian_blocks(), lp.reference()
    T = np.random.default_rng(4).normal(size=(2 * lp.n_valid, 10))
    D = np.asarray(lp.tilt_jacobian() @ T)
    np.testing.assert_allclose(local_tilts(D, J), T, rtol=1e-8, atol=1e-10)
    var = pixel_variances(i0, 800.0, 1.5)
    dense = fisher_bound_sum(D, var.ravel())
    blocks = block_fisher_bound_sum(T, jacobian_gram(J, 1.0 / var))
    assert blocks == pytest.approx(dense, rel=1e-9)
    ron, photon = score_covariances(J, i0)
    np.testing.assert_allclose(jacobian_gram(J, np.ones_like(i0)), ron, rtol=1e-12)
    np.testing.assert_allclose(jacobian_gram(J, i0), photon, rtol=1e-12)


def test_weighted_pyramid_design_through_the_sensitivity_stage():
    """``estimator: weighted`` on a pyramid design: its sensitivity dataset holds the weights and
    the weighted sensitivities; the noise sums the predictions and loops read are the weighted
    least squares, which reaches the Cramér-Rao bound at its design flux and beats D⁺ there;
    the loops' reconstructor is that estimator (unit response on the controlled modes)."""
    from conftest import small_config

    from lgswfs.optics.photometry import photons
    from lgswfs.pipeline.config import pyramid_slice
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import pyramid as pw_stage
    from lgswfs.stages.common import noise_sums, pyramid_reconstructor

    cfg = small_config()
    cfg["pyramid"]["4m_w"] = {
        **cfg["pyramid"]["4m"],
        "estimator": "weighted",
        "weighted": {"design_magnitude": 11.0},
    }
    from lgswfs.pipeline.config import telescope_slice

    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    ls = pw_stage.sensitivity(pyramid_slice(cfg, "4m"), modes, progress=False)
    w = pw_stage.sensitivity(pyramid_slice(cfg, "4m_w"), modes, progress=False)
    assert "noise_weight" not in ls and w.attrs["estimator"] == "weighted"
    np.testing.assert_allclose(w["interaction_matrix"], ls["interaction_matrix"])
    n = float(photons(cfg["photometry"], [11.0], circular(4.0))[0]) * w.attrs["photon_fraction"]
    ron = cfg["detector"]["ron_electrons"]

    def noise(sums):
        r, p = noise_variances((*sums[:2], 1.0), np.array([n]), ron)
        return (r + p)[0]

    i0 = w["reference_intensity"].values.ravel()
    bound = fisher_bound_sum(w["interaction_matrix"].values, pixel_variances(i0, n, ron))
    assert noise(noise_sums("pwfs_lgs", {"sensitivity": w})) == pytest.approx(bound, rel=1e-9)
    assert noise(noise_sums("pwfs_lgs", {"sensitivity": ls})) > bound * (1 + 1e-4)
    D = w["interaction_matrix"].values
    R = pyramid_reconstructor(w, D, "lgs")
    np.testing.assert_allclose(R @ D[:, 3:], np.eye(D.shape[1] - 3), atol=1e-8)
    # the s_RON and s_γ of the dataset are the weighted estimator's (of all the modes, as D⁺'s),
    # against the explicitly formed reconstructor
    v = explicit_sums(D, w["noise_weight"].values.ravel(), [np.ones_like(i0), i0])
    assert np.sum(w.attrs["n_sap"] / w["s_ron"].values ** 2) == pytest.approx(v[0], rel=1e-9)
    assert np.sum(1 / w["s_gamma"].values ** 2) == pytest.approx(v[1], rel=1e-9)


def test_weighted_ngs_pyramid_reweights_its_twins_matrix():
    """A weighted design's least-squares twin is the design with the same optics (and none if
    any optical key differs); the NGS dataset reweighted from the twin's is the one computed
    from scratch, exactly; a twin of the wrong kind is refused."""
    from conftest import small_config

    from lgswfs.pipeline.config import least_squares_twin, pyramid_slice, telescope_slice
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import pyramid as pw_stage

    cfg = small_config()
    cfg["pyramid"]["4m_w"] = {
        **cfg["pyramid"]["4m"],
        "estimator": "weighted",
        "weighted": {"design_magnitude": 11.0},
    }
    cfg["pyramid"]["4m_r2"] = {**cfg["pyramid"]["4m"], "modulation_lambda_over_d": 2.0}
    assert least_squares_twin(cfg, "4m_w") == "4m"
    assert least_squares_twin(cfg, "4m") is None
    cfg_other = {**cfg, "pyramid": {k: v for k, v in cfg["pyramid"].items() if k != "4m"}}
    assert least_squares_twin(cfg_other, "4m_w") is None  # 4m_r2 has other optics

    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    twin = pw_stage.sensitivity(pyramid_slice(cfg, "4m"), modes, "ngs", progress=False)
    scratch = pw_stage.sensitivity(pyramid_slice(cfg, "4m_w"), modes, "ngs", progress=False)
    reweighted = pw_stage.sensitivity(
        pyramid_slice(cfg, "4m_w"), modes, "ngs", progress=False, twin_ds=twin
    )
    xr.testing.assert_identical(reweighted, scratch)
    with pytest.raises(ValueError, match="least-squares NGS"):
        pw_stage.sensitivity(pyramid_slice(cfg, "4m_w"), modes, "ngs", twin_ds=scratch)


def _noise_model(case: str, ratio: list[float], converged: list[int]) -> xr.Dataset:
    """A residual noise-model dataset of one case on magnitudes 5, 6, 7, 8 (linear noise 1)."""
    dims = ("case", "magnitude")
    return xr.Dataset(
        {
            "model_noise_residual": (dims, [ratio]),
            "model_noise_linear": (dims, [[1.0] * len(ratio)]),
            "model_converged": (dims, [converged]),
        },
        coords={"case": [case], "magnitude": [5.0, 6.0, 7.0, 8.0]},
    )


def test_each_estimator_takes_its_designs_residual_ratio():
    """The WCoG the SH design's ratio, the matched filters (weighted too) the matched-filter
    design's, the pyramids the pyramid's; the LTAO estimators hold the last finite ratio where
    the single loop is lost, the single ones are lost (infinite) there; the bounds and an
    estimator whose design has no noise model get NaN."""
    models = {
        "shack_hartmann": _noise_model("sh_lgs", [1.1, 1.2, 1.3, 1.4], [1, 1, 1, 1]),
        "matched_filter": _noise_model("sh_lgs", [1.0, 1.5, 2.0, np.nan], [1, 1, 1, 0]),
    }
    names = ESTIMATORS + LTAO_ESTIMATORS
    mags = np.array([5.0, 6.5, 7.5, 8.0])
    r = dict(zip(names, residual_ratios(names, models, mags), strict=True))
    np.testing.assert_allclose(r["sh_wcog"], [1.1, 1.25, 1.35, 1.4])
    for e in ("sh_matched_filter", "sh_matched_filter_weighted"):
        np.testing.assert_allclose(r[e], [1.0, 1.75, 2.0, np.inf])
    np.testing.assert_allclose(r["ltao_sh_matched_filter_weighted"], [1.0, 1.75, 2.0, 2.0])
    for e in ("sh_crb", "pwfs", "pwfs_weighted", "pwfs_crb", "ltao_pwfs", "ltao_sh_crb"):
        assert np.isnan(r[e]).all(), e
