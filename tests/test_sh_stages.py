"""SH stages end to end on a reduced 8 m case: interaction-matrix methods agree, the open-loop
Monte Carlo matches the sensitivity model, datasets follow the contract."""

import copy

import numpy as np
import pytest
import yaml

from lgswfs.optics.aperture import circular
from lgswfs.pipeline.config import shack_hartmann_slice, telescope_slice, validate_config
from lgswfs.pipeline.datasets import missing_attributes, open_dataset, write_dataset
from lgswfs.stages import modes as modes_stage
from lgswfs.stages import sh_studies
from lgswfs.stages import shack_hartmann as sh_stage
from lgswfs.stages.common import centroider_from, modal_basis

pytestmark = pytest.mark.slow  # every test needs the reduced 8 m case: 4–12 s to build


@pytest.fixture(scope="module")
def case(repo, tmp_path_factory):
    with open(repo / "config" / "config.yaml") as fh:
        cfg = yaml.safe_load(fh)
    cfg["telescopes"]["8m"].update(n_modes=60, pixels_per_subaperture=4)
    cfg = validate_config(cfg)
    modes = modes_stage.compute(telescope_slice(cfg, "8m"), progress=False)
    sh_cfg = shack_hartmann_slice(cfg, "8m")
    # through the file, as in the pipeline
    path = tmp_path_factory.mktemp("sh") / "spots.nc"
    write_dataset(sh_stage.spots(sh_cfg), path, stage="spots", config_slice=sh_cfg, model="m")
    spots = open_dataset(path)
    calib = {}
    for method in ("push_pull", "shift", "geometric"):
        c = copy.deepcopy(sh_cfg)
        c["interaction_matrix"] = method
        calib[method] = sh_stage.calibration(c, spots, modes, progress=False)
    return cfg, spots, calib


def test_datasets_follow_the_contract_through_files(case, tmp_path):
    _, spots, calib = case
    assert missing_attributes(spots) == []
    path = tmp_path / "calib.nc"
    write_dataset(calib["push_pull"], path, stage="calibration", config_slice={}, model="m")
    stored = open_dataset(path)
    sens = sh_stage.sensitivity(spots, stored)
    write_dataset(sens, tmp_path / "sens.nc", stage="sensitivity", config_slice={}, model="m")
    assert missing_attributes(sens) == []
    assert sens.sizes["mode"] == 60 and np.all(sens["s_ron"] > 0)
    direct = sh_stage.sensitivity(spots, calib["push_pull"])
    np.testing.assert_allclose(sens["s_ron"], direct["s_ron"], rtol=1e-10)


@pytest.fixture(scope="module")
def matched_filter_case(case):
    """The paper config's 8m_mf design (the 8 m SH with the matched filter of magnitude 11) on
    the reduced case's modes: its slice, the modes and its calibration (push-pull)."""
    cfg, spots, _ = case
    mf_cfg = shack_hartmann_slice(cfg, "8m_mf")
    modes = modes_stage.compute(telescope_slice(cfg, "8m"), progress=False)
    return mf_cfg, modes, sh_stage.calibration(mf_cfg, spots, modes, progress=False)


def test_tilt_only_bound_is_the_full_pixel_bound_at_8m(case, matched_filter_case):
    """The SH's Cramér-Rao bound of the estimators stage assumes each subaperture's pixels see
    its tilt only (Tᵀ F T with the tilt information F). Against the Fisher information of all
    the pixels about every mode (the diffractive images' push-pull derivatives, which hold the
    modes' defocus and astigmatism within a subaperture): within 1 % at magnitudes 6-14
    (measured 0.40, 0.09 and 0.17 % at 6, 10 and 14)."""
    from lgswfs.estimation.best_estimators import (
        block_fisher_bound_sum,
        fisher_bound_sum,
        pixel_variances,
    )
    from lgswfs.optics.photometry import photons
    from lgswfs.shack_hartmann.design import model_of
    from lgswfs.shack_hartmann.matched_filter import derivative_images, tilt_information

    cfg, spots, _ = case
    mf_cfg, modes, mf = matched_filter_case
    model = model_of(mf_cfg)
    sh = model.sensor
    ref = spots["reference_image"].values.astype(float)
    F = modal_basis(modes).mirror.influence_matrix(sh.pupil_grid.coordinates)
    m2c, a = modes["m2c"].values, 0.05
    cols = []
    for i in range(m2c.shape[1]):
        sub = sh.subaperture_phases((F @ m2c[:, i]).reshape(sh.pupil_grid.n_pixels, -1))
        plus, minus = model.images(a * sub), model.images(-a * sub)
        cols.append(((plus.astype(float) - minus) / (2 * a)).ravel())
    D_pix = np.stack(cols, axis=1)
    gx, gy = derivative_images(model, 0.05)
    T = mf["interaction_matrix"].values
    for mag in (6.0, 10.0, 14.0):
        n = float(photons(cfg["photometry"], [mag], circular(8.0))[0])
        full = fisher_bound_sum(D_pix, pixel_variances(ref, n, 2.0).ravel())
        tilt = block_fisher_bound_sum(T, tilt_information(ref, gx, gy, n, 2.0))
        assert tilt == pytest.approx(full, rel=0.01)


def test_matched_filter_design_calibrates_to_unit_gains_and_beats_the_wcog(
    case, matched_filter_case
):
    """centroiding: matched_filter through the calibration stage: M I0 = 0, optical gains 1 (its
    tilt derivatives are the gains' push-pull), the design flux stated; at its design flux its
    per-subaperture covariance (photon + RON) is below the WCoG's in every subaperture, in the
    Loewner order (Gauss-Markov: both are unbiased once the WCoG's 2 × 2 response is inverted;
    measured: the trace 3.4 % lower in the median subaperture, 22 % in the most elongated)."""
    from lgswfs.optics.photometry import photons

    cfg, spots, calib = case
    mf_cfg, _, mf = matched_filter_case
    assert mf_cfg["matched_filter"]["design_magnitude"] == 11.0 and mf_cfg["ron_electrons"] == 2.0
    assert mf.attrs["centroiding"] == "matched_filter"
    n = float(photons(cfg["photometry"], [11.0], circular(8.0))[0])
    assert mf.attrs["design_photons"] == pytest.approx(n)
    np.testing.assert_allclose(mf["optical_gain"].values, 1.0, atol=1e-4)
    cent = sh_stage.centroider_from_calibration(mf)
    ref = spots["reference_image"].values.astype(float)
    assert np.abs(cent.slopes(ref)).max() < 1e-9
    # Gauss-Markov per subaperture: any unbiased tilt estimator from these pixels has a
    # covariance ≥ the matched filter's at its design flux (Loewner order); the WCoG is unbiased
    # once its 2 × 2 response R = M G (cross-coupling included) is inverted
    from lgswfs.shack_hartmann.centroiding import covariance_blocks
    from lgswfs.shack_hartmann.design import model_of
    from lgswfs.shack_hartmann.matched_filter import derivative_images

    gx, gy = derivative_images(model_of(mf_cfg), 0.05)
    w = sh_stage.centroider_from_calibration(calib["push_pull"])
    k = ref.shape[0]
    R = np.stack([w.slopes(gx).reshape(2, k), w.slopes(gy).reshape(2, k)], axis=1)  # (2, 2, k)
    R = np.moveaxis(R, -1, 0)  # R[k] = [[∂s_x/∂α_x, ∂s_x/∂α_y], [∂s_y/∂α_x, ∂s_y/∂α_y]]

    def noise(c):
        return covariance_blocks(c) * (2.0 / n) ** 2 + covariance_blocks(c, ref) / n

    Rinv = np.linalg.inv(R)
    wcog = Rinv @ noise(w) @ np.swapaxes(Rinv, 1, 2)
    gap = np.linalg.eigvalsh(wcog - noise(cent))
    assert gap.min() > -1e-9 * np.abs(wcog).max()
    # the gain is small for the round spots near the launcher, large for the elongated ones
    ratio = np.trace(noise(cent), axis1=1, axis2=2) / np.trace(wcog, axis1=1, axis2=2)
    assert np.median(ratio) < 0.99 and ratio.min() < 0.85


def test_stored_centroider_is_the_calibrated_one(case):
    """M rebuilt from the stored rows equals M built afresh from the spots with the stored gains,
    and it still gives zero slopes on the reference."""
    _, spots, calib = case
    stored = sh_stage.centroider_from_calibration(calib["push_pull"])
    fresh = centroider_from(spots, calib["push_pull"]["optical_gain"].values)
    assert abs(stored.matrix - fresh.matrix).max() < 1e-12 * abs(fresh.matrix).max()
    assert np.abs(stored.slopes(spots["reference_image"].values.astype(float))).max() < 1e-9


@pytest.mark.parametrize("method", ["shift", "geometric"])
def test_interaction_matrix_methods_agree_with_push_pull(case, method):
    """The paper's shift shortcut and the mean-gradient model against the diffractive push-pull
    at 8 m: columns agree to a few per cent away from the partially illuminated edge (where the
    shortcut is known to be approximate, §2.3), and the sensitivities to a few per cent."""
    _, spots, calib = case
    D0 = calib["push_pull"]["interaction_matrix"].values
    D1 = calib[method]["interaction_matrix"].values
    r = np.hypot(spots["subaperture_x"], spots["subaperture_y"]).values
    inner = np.tile(r < 3.5, 2)
    diff = np.linalg.norm((D1 - D0)[inner], axis=0) / np.linalg.norm(D0[inner], axis=0)
    assert np.median(diff) < 0.06
    s0 = sh_stage.sensitivity(spots, calib["push_pull"])
    s1 = sh_stage.sensitivity(spots, calib[method])
    for name in ("s_ron", "s_gamma"):
        ratio = (s1[name] / s0[name]).values
        assert abs(np.median(ratio) - 1) < 0.03
        assert np.percentile(np.abs(ratio - 1), 90) < 0.06


def test_open_loop_monte_carlo_matches_the_model(case):
    """Residual phase variance of D⁺ s over noisy frames against σ²_RON + σ²_γ (Eq. 3): the mean
    over n frames has standard error std/√n."""
    cfg, spots, calib = case
    n = 400
    ds = sh_studies.open_loop(
        spots, calib["push_pull"], cfg["photometry"], [7.0, 11.0], 2.0, n, 5, progress=False
    )
    err = ds["residual_std"].values / np.sqrt(n)
    assert np.all(np.abs(ds["residual_mean"].values - ds["model_sigma2_total"].values) < 4 * err)
    # RON dominates at low flux, photons at high flux
    assert (
        ds["model_sigma2_photon"][0] > ds["model_sigma2_ron"][0]
        and ds["model_sigma2_ron"][1] > ds["model_sigma2_photon"][1]
    )


def test_crop_warning(case, caplog):
    cfg, _, _ = case
    c = shack_hartmann_slice(cfg, "8m")
    c["fov_arcsec"] = 2.0
    with caplog.at_level("WARNING"):
        ds = sh_stage.spots(c)
    assert ds["cropped_fraction"].max() > 0.05
    assert "outside the" in caplog.text


def test_calibration_uses_the_lgs_of_the_spots(case):
    """The gains of the stored calibration are those of the LGS spots (a WCoG with a 1″ weight on
    a ≥1″ spot has a gain well above 1; a sharp NGS spot would give less)."""
    _, spots, calib = case
    assert spots.attrs["guide_star"] == "lgs"
    assert calib["push_pull"]["optical_gain"].values.min() > 1.2


def test_the_shift_shortcut_is_not_used_on_an_obstructed_pupil(case):
    """A translated actuator response needs a translation-invariant pupil: on an obstructed or
    spidered pupil ``auto`` takes the mean gradient over each subaperture's lit part (found at
    the obstructed 40 m: the shortcut's centre actuator lies under the obstruction), and an
    explicit ``shift`` is refused by name."""
    cfg, _, _ = case
    sh_cfg = copy.deepcopy(shack_hartmann_slice(cfg, "40m"))
    assert sh_stage._interaction_method(sh_cfg) == "shift"
    sh_cfg["telescope_config"]["central_obstruction"] = 0.28
    assert sh_stage._interaction_method(sh_cfg) == "geometric"
    sh_cfg["telescope_config"]["central_obstruction"] = 0.0
    sh_cfg["telescope_config"]["pupil"] = {
        "kind": "circular",
        "spiders": {"count": 6, "width_m": 0.4},
    }
    assert sh_stage._interaction_method(sh_cfg) == "geometric"


def test_geometric_interaction_matrix_on_an_obstructed_pupil(repo):
    """The mean gradient over each subaperture's lit part against the diffractive push-pull on
    an 8 m pupil with a 0.28 obstruction and six spiders (the obstructed 40 m's method): the
    sensitivities within the tolerances of the disc's comparison above."""
    with open(repo / "config" / "config.yaml") as fh:
        cfg = yaml.safe_load(fh)
    tel = cfg["telescopes"]["8m"]
    tel.update(n_modes=60, pixels_per_subaperture=4, central_obstruction=0.28)
    tel["pupil"] = {"kind": "circular", "spiders": {"count": 6, "width_m": 0.15}}
    cfg = validate_config(cfg)
    modes = modes_stage.compute(telescope_slice(cfg, "8m"), progress=False)
    sh_cfg = shack_hartmann_slice(cfg, "8m")
    spots = sh_stage.spots(sh_cfg)
    sens = {}
    for method in ("push_pull", "geometric"):
        c = {**sh_cfg, "interaction_matrix": method}
        sens[method] = sh_stage.sensitivity(
            spots, sh_stage.calibration(c, spots, modes, progress=False)
        )
        if method == "push_pull":
            with pytest.raises(ValueError, match="shift shortcut needs the disc"):
                sh_stage.calibration(
                    {**sh_cfg, "interaction_matrix": "shift"}, spots, modes, progress=False
                )
    for name in ("s_ron", "s_gamma"):
        ratio = (sens["geometric"][name] / sens["push_pull"][name]).values
        assert abs(np.median(ratio) - 1) < 0.03
        assert np.percentile(np.abs(ratio - 1), 90) < 0.06


def test_reference_images_match_to_float32_round_off_and_not_another_sensor(case):
    """The check that stored spots are a sensor's own passes the round-off a 2-thread job adds
    to near-zero pixels (a few 1e-7 of the peak: seen as a false refusal with the 1e-7 atol it
    replaces), and refuses the spots of a sensor whose beam is 10 % wider."""
    from lgswfs.stages.common import same_reference_images
    from lgswfs.stages.shack_hartmann import model_of

    cfg, spots, _ = case
    ref = spots["reference_image"].values.astype(float)
    sh_cfg = shack_hartmann_slice(cfg, "8m")
    own = model_of(sh_cfg, "lgs").images().astype(float)
    assert same_reference_images(own, ref)
    noise = np.random.default_rng(1).uniform(-3e-7, 3e-7, ref.shape) * ref.max()
    assert same_reference_images(own + noise, ref)
    assert not np.allclose(own + noise, ref, rtol=1e-4, atol=1e-7 * ref.max())  # the old check
    wider = copy.deepcopy(sh_cfg)
    wider["lgs"]["beam_fwhm_arcsec"] *= 1.1
    assert not same_reference_images(model_of(wider, "lgs").images().astype(float), ref)
    assert not same_reference_images(own[:-1], ref)
