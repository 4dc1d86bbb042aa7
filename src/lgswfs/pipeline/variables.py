"""The catalogue of the variables the stages write: one name per quantity, its units and
long_name (CF attributes), in one place.

A stage builds a dataset variable as ``variable(name, dims, data)``; :func:`lgswfs.pipeline.datasets.write_dataset`
refuses a catalogued name whose attributes differ from its entry, so a quantity has one name and
one description in every dataset. Entries whose units depend on the sensor (the interaction
matrix: SH slopes in arcsec, pyramid reduced intensity) have ``units`` None: the stage gives them.
Conventions (DESIGN §2): phase in rad at the sensing wavelength, residual variances in rad²,
angles on the sky in arcsec, noise variances "for RON = 1 e⁻ and N_ph = 1" scale as RON²/N_ph²,
photon-noise ones "for N_ph = 1" as 1/N_ph.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Variable:
    """Units (None: given by the stage) and long_name of a catalogued quantity."""

    units: str | None
    long_name: str


_RON_1 = "for RON = 1 e- and N_ph = 1 (multiply by RON^2/N_ph^2)"
_PHOTON_1 = "from photon noise for N_ph = 1 (divide by N_ph)"

CATALOGUE: dict[str, Variable] = {
    # --- pupil, mirror, modal basis
    "x": Variable("m", "pupil x (pixel centres)"),
    "y": Variable("m", "pupil y (pixel centres)"),
    "pupil": Variable("1", "pupil transmission (1 inside, 0 outside)"),
    "actuator": Variable("1", "valid actuator index"),
    "actuator_x": Variable("m", "actuator position along x"),
    "actuator_y": Variable("m", "actuator position along y"),
    "actuator_i": Variable("1", "actuator lattice column index (along x)"),
    "actuator_j": Variable("1", "actuator lattice row index (along y)"),
    "m2c": Variable(
        "rad",
        "modal-to-command matrix: actuator commands (peak phase of each influence function) "
        "giving each mode at 1 rad RMS on the pupil",
    ),
    "turbulence_variance": Variable(
        "rad2", "von Karman variance of each mode coefficient at the sensing wavelength"
    ),
    "mode": Variable("1", "mode number (1 tip, 2 tilt, 3 focus, then KL)"),
    "mode_kind": Variable("1", "tip, tilt, focus or KL"),
    "mode_frequency": Variable("1", "RMS spatial frequency of the mode, cycles per pupil pixel"),
    # --- Shack-Hartmann: spots, calibration
    "subaperture": Variable("1", "valid subaperture (valid pupil pixel for the pyramid)"),
    "subaperture_x": Variable("m", "subaperture centre x"),
    "subaperture_y": Variable("m", "subaperture centre y"),
    "pixel_x": Variable("arcsec", "detector pixel centre x"),
    "pixel_y": Variable("arcsec", "detector pixel centre y"),
    "reference_image": Variable(
        "1", "noiseless image I0 / N_ph (photons per pixel per photon in the pupil)"
    ),
    "cropped_fraction": Variable(
        "1", "fraction of the subaperture's light outside its field of view"
    ),
    "elongation_length": Variable("arcsec", "full length of the LGS streak"),
    "elongation_rms": Variable("arcsec", "RMS extent of the LGS return along the streak"),
    "elongation_angle": Variable(
        "degree", "direction of the streak (towards the launcher) from +x"
    ),
    "weight": Variable("1", "WCoG weighting mask, peak 1 (attribute weighting: its kind)"),
    "optical_gain": Variable("1", "optical gain making the response to a known tilt unitary"),
    "reference_centroid": Variable("arcsec", "weighted centroid of the reference image"),
    "centroiding_x": Variable(
        "arcsec", "row of M giving the x slope of the subaperture from I/N_ph"
    ),
    "centroiding_y": Variable(
        "arcsec", "row of M giving the y slope of the subaperture from I/N_ph"
    ),
    "axis": Variable("1", "slope axis"),
    "axis2": Variable("1", "slope axis (second)"),
    "slope": Variable("1", "slope index: x of every subaperture, then y"),
    "interaction_matrix": Variable(
        None,
        "modal interaction matrix: measurement (SH slopes, pyramid reduced intensity) per rad RMS "
        "of each mode",
    ),
    # --- pyramid
    "face": Variable("1", "pyramid face: (-x,-y), (+x,-y), (-x,+y), (+x,+y)"),
    "pixel": Variable("1", "valid pupil pixel"),
    "pupil_x": Variable("m", "pupil pixel centre x"),
    "pupil_y": Variable("m", "pupil pixel centre y"),
    "measurement": Variable("1", "face-major index of the reduced intensity"),
    "reference_intensity": Variable(
        "1", "I0: flat-wavefront intensity per photon in the valid pixels"
    ),
    "photon_fraction": Variable("1", "share of the pupil photons in the measurement pixels"),
    "slopes_coefficient": Variable(
        "arcsec",
        "local model's slope of each pixel per unit reduced intensity of each face "
        "(lgswfs.pyramid.local.slopes_matrix)",
    ),
    "tilt_jacobian": Variable(
        "arcsec-1",
        "local model: reduced intensity of each face per arcsec of the pixel's local tilt",
    ),
    "score_cov_ron": Variable(
        "arcsec-2", f"covariance of the pixel's score J^T dI (= its information J^T J) {_RON_1}"
    ),
    "score_cov_photon": Variable("arcsec-2", f"covariance of the pixel's score J^T dI {_PHOTON_1}"),
    "correction_factor": Variable(
        "1", "factor c(f) applied to the local model's IM column (and s) of each mode"
    ),
    "correction_lgs": Variable(
        "1",
        "correction of the local model with the configured LGS: sqrt(s_RON ratio x s_gamma "
        "ratio), exact / local",
    ),
    "source_size": Variable("lambda/D", "beam FWHM = elongation at ρ = D"),
    # the pyramid LGS model studies (pwfs_source_size, pwfs_lgs_model_convergence): a model
    # against the diffractive reference; suffix _lgs: the same for the configured LGS
    "model": Variable("1", "pyramid model"),
    "fwhm_arcsec": Variable("arcsec", "FWHM of the Gaussian (attribute gaussian: of what)"),
    "fwhm_lambda_over_pixel": Variable("1", "source FWHM in lambda / pupil pixel"),
    "check_mode": Variable("1", "modes of the convergence check"),
    "i0_rel_diff": Variable("1", "||I0_model - I0_reference|| / ||I0_reference||"),
    "i0_max_rel_diff": Variable("1", "max |I0_model - I0_reference| / max I0_reference"),
    "im_rel_diff": Variable("1", "||D_model - D_reference|| / ||D_reference|| per IM column"),
    "s_ron_rel_diff": Variable("1", "s_RON local / reference - 1"),
    "s_gamma_rel_diff": Variable("1", "s_gamma local / reference - 1"),
    "s_ron_reference": Variable("1", "s_RON, diffractive reference"),
    "s_ron_local": Variable("1", "s_RON, local geometric model"),
    "s_gamma_reference": Variable("1", "s_gamma, diffractive reference"),
    "s_gamma_local": Variable("1", "s_gamma, local geometric model"),
    "n_propagations": Variable("1", "point-source propagations per reference frame"),
    "reference_pupil_samples": Variable("1", "pupil samples per detector pixel of the reference"),
    **{
        f"fit_exponent_{q}": Variable(
            "1",
            f"exponent b of |{q}| = a s^b, fitted over s >= fit_from_lambda_over_d (attribute)",
        )
        for q in ("s_ron_rel_diff", "s_gamma_rel_diff", "im_rel_diff")
    },
    **{
        f"extrapolated_{q}": Variable("1", f"|{q}| extrapolated to the pipeline's LGS")
        for q in ("s_ron_rel_diff", "s_gamma_rel_diff", "im_rel_diff")
    },
    **{
        f"{q}_error_{key}": Variable("1", f"{qn}: {long}")
        for q, qn in (("s_ron", "s_RON"), ("s_gamma", "s_gamma"))
        for key, long in (
            ("mean_ratio", "mean over modes >= 4 of s_model / s_diffractive - 1"),
            ("noise", "sqrt(sum 1/s_diffractive^2 / sum 1/s_model^2) - 1 over modes >= 4"),
            ("max_abs", "max over modes >= 4 of |s_model / s_diffractive - 1|"),
        )
    },
    "exact_im_sampling_change": Variable(
        "1", "exact model: ||D(finer pupil grid) - D|| / ||D|| per IM column"
    ),
    "exact_s_ron_sampling_change": Variable("1", "exact model: s_RON(finer) / s_RON - 1 (subset)"),
    "exact_s_gamma_sampling_change": Variable(
        "1", "exact model: s_gamma(finer) / s_gamma - 1 (subset)"
    ),
    "exact_pupil_samples": Variable("1", "pupil samples per detector pixel, exact model"),
    "exact_pupil_samples_check": Variable("1", "pupil samples per pixel of the convergence check"),
    "exact_terms": Variable("1", "offsets (mutual intensity) or points (point sum) per frame"),
    "exact_method": Variable("1", "exact method: mutual_intensity or point_sum"),
    # --- sensitivities and noise covariances
    "s_ron": Variable("1", "sensitivity to read-out noise (Eq. 9)"),
    "s_gamma": Variable("1", "sensitivity to photon noise (Eq. 10)"),
    "centroid_cov_ron": Variable("arcsec2", f"centroid covariance {_RON_1}"),
    "centroid_cov_photon": Variable("arcsec2", f"centroid covariance {_PHOTON_1}"),
    "slope_cov_ron": Variable("arcsec2", f"slopes covariance {_RON_1}"),
    "slope_cov_photon": Variable("arcsec2", f"slopes covariance {_PHOTON_1}"),
    "ratio_s_ron": Variable("1", "mean over modes 4-N of s_RON(PWFS) / s_RON(SH)"),
    "ratio_s_gamma": Variable("1", "mean over modes 4-N of s_gamma(PWFS) / s_gamma(SH)"),
    "telescope": Variable("1", "telescope"),
    # --- App. A and the SH studies
    "centroid_variance_mc": Variable(
        "arcsec2", "Monte Carlo centroid variance (linear WCoG, frozen denominator)"
    ),
    "centroid_variance_mc_wcog": Variable(
        "arcsec2", "Monte Carlo centroid variance (WCoG normalised per frame)"
    ),
    "centroid_variance_mc_stderr": Variable(
        "arcsec2", "standard error of the Monte Carlo variance (Gaussian approximation)"
    ),
    "centroid_variance_model_ron": Variable(
        "arcsec2", "model: read-out noise RON^2/N_ph^2 diag(M M^T)"
    ),
    "centroid_variance_model_photon": Variable(
        "arcsec2", "model: photon noise diag(M diag(I0) M^T)/N_ph"
    ),
    "centroid_variance_model_total": Variable("arcsec2", "model: read-out + photon noise"),
    "residual_mean": Variable("rad2", "mean residual phase variance (linear WCoG)"),
    "residual_std": Variable(
        "rad2",
        "standard deviation of the residual phase variance over realisations (linear WCoG)",
    ),
    "residual_wcog_mean": Variable(
        "rad2", "mean residual phase variance (WCoG normalised per frame)"
    ),
    "residual_wcog_std": Variable(
        "rad2", "standard deviation over realisations (WCoG normalised per frame)"
    ),
    # --- end-to-end loops and the noise model
    "frame": Variable("1", "loop frame"),
    "run": Variable("1", "screen index"),
    "magnitude": Variable("mag", "guide-star magnitude"),
    "magnitudes_run": Variable("mag", "magnitudes the loops ran at (and noiseless)"),
    "n_photons": Variable("photon", "photons per frame on the pupil"),
    "n_frames": Variable("1", "frames run"),
    "n_magnitudes": Variable("1", "magnitudes used"),
    "system": Variable("1", "closed-loop system of the configuration"),
    "case": Variable("1", "sensor and guide star"),
    "residual_variance": Variable("rad2", "residual phase variance on the pupil (piston removed)"),
    "e2e_residual": Variable("rad2", "E2E converged residual variance (mean after the transient)"),
    "e2e_residual_sem": Variable("rad2", "standard error of e2e_residual (batch means)"),
    "e2e_strehl": Variable("1", "E2E Strehl exp(-residual); NaN if the loop diverged"),
    "e2e_strehl_spread": Variable("1", "frame-to-frame standard deviation of the Strehl"),
    "e2e_status": Variable("1", "converged, max_frames or diverged"),
    "open_loop_variance": Variable("rad2", "residual phase variance of the uncorrected screen"),
    "noiseless_residual": Variable("rad2", "converged noiseless residual variance"),
    "noiseless_residual_sem": Variable("rad2", "its standard error over frames"),
    "fitting_residual": Variable("rad2", "fitting residual variance on the pupil (piston removed)"),
    "model_sigma2_ron": Variable("rad2", "model sigma^2_RON per frame (Eq. 3)"),
    "model_sigma2_photon": Variable("rad2", "model sigma^2_gamma per frame (Eq. 3)"),
    "model_sigma2_total": Variable("rad2", "model sigma^2_RON + sigma^2_gamma per frame (Eq. 3)"),
    "model_strehl": Variable(
        "1", "model SR = exp(-fit_alias - delta (sigma^2_RON + sigma^2_gamma))"
    ),
    "model_strehl_photon": Variable("1", "model SR, photon noise only"),
    "model_strehl_residual_noise": Variable(
        "1",
        "model SR = exp(-fit_alias - the residual noise model's noise (optical gains and "
        "estimator statistics at the residual))",
    ),
    "model_strehl_own_noiseless": Variable(
        "1", "model SR with this loop's own noiseless residual instead of fit_alias"
    ),
    "model_strehl_residual": Variable(
        "1",
        "model SR with this loop's own noiseless residual and the residual noise model's noise "
        "(optical gains, cross-talk and estimator statistics at the residual)",
    ),
    "model_strehl_own_noiseless_photon": Variable(
        "1", "model SR with this loop's own noiseless residual, photon noise only"
    ),
    "deviation_strehl": Variable("1", "E2E SR - model SR (photon + RON)"),
    "deviation_residual": Variable(
        "rad2", "E2E residual - (this loop's noiseless residual + delta sigma^2_noise)"
    ),
    "delta_measured": Variable(
        "1",
        "noise propagation factor measured in the E2E loop: (E2E - noiseless residual) / model "
        "noise variance",
    ),
    "delta_measured_sem": Variable("1", "standard error of delta_measured"),
    "fit_alias": Variable("rad2", "sigma^2_fit+alias: mean over the screens"),
    "fit_alias_sem": Variable("rad2", "standard error of sigma^2_fit+alias over the screens"),
    "fitting": Variable("rad2", "sigma^2_fit: mean over the screens"),
    "fitting_sem": Variable("rad2", "standard error of sigma^2_fit over the screens"),
    "sensor_model": Variable("1", "frame model of the loop's sensor"),
    "estimator": Variable("1", "estimator of the measurement from the detector frame"),
    "sensitivity_model": Variable("1", "model of the sensitivity the noise model is computed from"),
    "validation": Variable(
        "1", "independent_test or consistency_check (same frame model as the sensitivity)"
    ),
    "delta_transfer_function": Variable("1", "delta of the controller's noise transfer function"),
    "delta_paper": Variable("1", "delta used in the paper"),
    # the loop-noise study (issue 21): controlled variants of the E2E loops
    "loop_variant": Variable(
        "1", "loop variant: injected (model-covariance noise), frozen (linear M), full"
    ),
    "screen": Variable(
        "1",
        "phase screen index of the system (0: the E2E screen; 1 ... n: the fit + alias screens)",
    ),
    "loop_residual": Variable("rad2", "converged residual variance of the variant's loop"),
    "loop_residual_sem": Variable("rad2", "standard error of loop_residual (batch means)"),
    "loop_diverged": Variable("1", "1 if the variant's loop diverged"),
    "controlled_mode": Variable("1", "index of the mode among the controlled modes"),
    "mode_noise": Variable(
        "rad2", "model noise variance per frame of each controlled mode (photon + RON)"
    ),
    "gain_state": Variable(
        "1", "residual the optical gains are measured about: flat, noiseless loop, m<mag> loop"
    ),
    "gain_mode": Variable("1", "controlled-mode index whose optical gain is measured"),
    "modal_optical_gain": Variable(
        "1", "push-pull response of the mode about the residual / its calibrated response"
    ),
    "point": Variable("1", "study point: a (system, case, magnitude) of the loop-noise study"),
    "modal_optical_gain_model": Variable(
        "1",
        "the residual noise model's optical gain of the mode about the same residuals "
        "(convolutional model for the NGS pyramid, tilt push-pull for the SH)",
    ),
    "modal_optical_gain_frozen": Variable(
        "1", "the same for the frozen linear M (SH; the loop's estimator for other sensors)"
    ),
    "n_converged": Variable("1", "screens on which the variant's loop converged"),
    "delta_residual_model": Variable(
        "1",
        "delta of the residual noise model (solved without a loop): its noise contribution over "
        "the linear model's sum sigma_i^2",
    ),
    "delta_model": Variable(
        "1",
        "delta the variant should measure: its estimator's noise about the residual (second "
        "order for the per-frame WCoG) through the loop at the measured optical gains, over "
        "the linear model's sum sigma_i^2",
    ),
    "delta_model_sem": Variable("1", "standard error of delta_model over the screens"),
    # the noise model at the residual (issue 21)
    "noise_model": Variable(
        "1",
        "noise model: linear (flat-wavefront sensitivities through the controller's delta) or "
        "residual (optical gains and noise at the closed-loop residual, solved self-consistently)",
    ),
    "model_noise_residual": Variable(
        "rad2",
        "model noise contribution to the residual phase variance, controller and optical gains "
        "applied (the loop's residual minus its noiseless residual)",
    ),
    "measurement_noise": Variable(
        "rad2",
        "reconstructed measurement noise per frame, summed over the controlled modes, about the "
        "model's residual",
    ),
    "model_residual_variance": Variable(
        "rad2",
        "pupil variance of the model's residual phases (fitting + aliasing + noise) on the "
        "sensor's grid",
    ),
    "model_converged": Variable(
        "1", "1 if the residual noise model reached its fixed point, 0 if not (-1: not solved)"
    ),
    "model_noise_linear": Variable(
        "rad2",
        "the linear model's noise delta (sigma^2_RON + sigma^2_gamma) of the sensor the residual "
        "model runs (flat-wavefront sensitivities)",
    ),
    "mean_optical_gain": Variable(
        "1",
        "the residual noise model's optical gains at its fixed point, mean over the controlled modes",
    ),
    "iterations": Variable("1", "fixed-point iterations of the residual noise model"),
    "residual_optical_gain": Variable(
        "1",
        "modal optical gain about the model's residual (convolutional model, read through the "
        "loop's reconstructor)",
    ),
    "e2e_over_model": Variable(
        "1", "E2E loop noise variance (residual minus noiseless residual) over the model's"
    ),
    "e2e_over_model_sem": Variable("1", "standard error of e2e_over_model"),
    # the E2E loops on a prediction's telescope (stages.prediction_loops)
    "e2e_noise": Variable(
        "rad2", "E2E loop noise: residual minus the same screen's noiseless residual"
    ),
    "e2e_noise_mean": Variable("rad2", "e2e_noise: mean over the screens whose loop converged"),
    "e2e_noise_sem": Variable(
        "rad2",
        "standard error of e2e_noise_mean (screen-to-screen scatter, or the loops' own errors "
        "where larger)",
    ),
    "e2e_over_model_pooled": Variable(
        "1",
        "e2e_over_model pooled (inverse-variance) over the magnitudes where every screen's loop "
        "converged",
    ),
    "e2e_over_model_pooled_sem": Variable("1", "standard error of e2e_over_model_pooled"),
    "e2e_limiting_magnitude": Variable(
        "mag",
        "magnitude where the loops' mean noise reaches ln(1/threshold) rad^2 (their SR at the "
        "threshold fraction of its noise-free value), log-linear between the loops' magnitudes",
    ),
    "e2e_limiting_magnitude_err": Variable(
        "mag", "first-order error of e2e_limiting_magnitude from the bracketing points"
    ),
    "model_limiting_magnitude": Variable(
        "mag", "the prediction's limiting magnitude at the same threshold, per noise model"
    ),
    # --- predictions, LTAO, tab_SignalVariances
    "limiting_magnitude": Variable(
        "mag",
        "magnitude where the model SR falls to the threshold fraction of its noise-free value "
        "(photon + RON)",
    ),
    "threshold": Variable(
        "1", "fraction of the noise-free SR at which the limiting magnitude is read"
    ),
    "sub_electron_ron": Variable("electron", "read-out noise of the sub-electron pyramid"),
    "model_strehl_subelectron": Variable(
        "1", "model SR of the pyramid LTAO system (pwfs_ltao) with a sub-electron RON"
    ),
    "limiting_magnitude_subelectron": Variable(
        "mag", "limiting magnitude of the pyramid LTAO system with a sub-electron RON"
    ),
    "ron_pwfs_overtakes_sh": Variable(
        "electron",
        "RON above which the pyramid LTAO system's limiting magnitude is above the SH one's "
        "(NaN: never within the sweep)",
    ),
    "ron_pwfs_overtakes_sh_paper_routes": Variable(
        "electron",
        "the same for the paper's routes (sh_ltao_per_noise, pwfs_ltao_slopes)",
    ),
    "ron_crossing_note": Variable("1", "what ron_pwfs_overtakes_sh means at this threshold"),
    "limiting_magnitude_photon": Variable("mag", "the same, photon noise only"),
    "limiting_magnitude_subelectron_residual_noise": Variable(
        "mag",
        "the pyramid LTAO system's limiting magnitude at each sub-electron RON, with the residual "
        "noise model's ratio",
    ),
    "noise_ratio_residual": Variable(
        "1",
        "the residual noise model's noise over the linear model's at the same magnitude "
        "(infinite where its loop is lost)",
    ),
    "limiting_magnitude_residual_noise": Variable(
        "mag", "the same, with the residual noise model's noise (model_strehl_residual_noise)"
    ),
    "sensor_system": Variable(
        "1",
        "sensor system of fig_CL_LTAO (single sensors, LTAO combinations, Ingot; lgswfs.stages.ltao)",
    ),
    "v_ron": Variable("rad2", "summed modal RON variance for RON = 1 e-, N_ph = 1"),
    # --- estimators (beyond the paper: each sensor at its best estimator, Cramér-Rao bounds)
    "strehl": Variable("1", "model SR = exp(-fit_alias - delta sigma^2_noise) of the estimator"),
    "strehl_residual_noise": Variable(
        "1",
        "the same, with the residual noise model's ratio to the linear noise of the estimator's "
        "design (NaN: none, e.g. the bounds)",
    ),
    "modal_noise": Variable(
        "rad2", "noise variance per frame summed over the controlled modes (photon + RON)"
    ),
    "bound_magnitude": Variable("mag", "magnitudes at which the Cramer-Rao bounds are computed"),
    "bound_modal_noise": Variable(
        "rad2", "Cramer-Rao bound per frame summed over the controlled modes, at bound_magnitude"
    ),
    "centroider": Variable("1", "Shack-Hartmann centroiding"),
    "bound": Variable("1", "Cramer-Rao bound of a sensor's pixels"),
    "noise_weight": Variable(
        "1",
        "weight of each pixel in the weighted least squares: 1 / its noise variance at the "
        "design flux, relative to the mean",
    ),
    "tilt": Variable("arcsec", "tilt of the spot"),
    "response": Variable("arcsec", "centroider's slope for the tilt (noiseless, diffractive)"),
    "linear_range": Variable(
        "arcsec", "tilt at which the centroider's response departs 10 % from linear"
    ),
    "v_photon": Variable("rad2", "summed modal photon variance for N_ph = 1"),
    "limiting_magnitude_vs_ron": Variable(
        "mag", "limiting magnitude of the LTAO systems against RON"
    ),
    "ltao": Variable("1", "LTAO system"),
    "ron": Variable("electron", "read-out noise per pixel per frame"),
    "lgs": Variable("1", "laser guide star"),
    "launch_angle": Variable("degree", "position angle of the launcher"),
    "n_lgs": Variable("1", "LGS combined"),
    "design": Variable("1", "design"),
    "sensor": Variable("1", "wavefront sensor"),
    "normalised_variance_ron": Variable(
        "1", "normalised average signal variance due to RON (tab_SignalVariances)"
    ),
    "normalised_variance_photon": Variable(
        "1", "normalised average signal variance due to photon noise (tab_SignalVariances)"
    ),
    # the asterism: covariances are of the sensor's slopes (SH centroids, pyramid local slopes)
    "single_cov_ron": Variable("arcsec2", f"slopes covariance of each LGS {_RON_1}"),
    "single_cov_photon": Variable("arcsec2", f"slopes covariance of each LGS {_PHOTON_1}"),
    "gls_cov_ron": Variable("arcsec2", f"GLS-combined slopes covariance {_RON_1}"),
    "gls_cov_photon": Variable("arcsec2", f"GLS-combined slopes covariance {_PHOTON_1}"),
    "round_cov_ron": Variable("arcsec2", f"slopes covariance of the round 1 arcsec spot {_RON_1}"),
    "round_cov_photon": Variable(
        "arcsec2", f"slopes covariance of the round 1 arcsec spot {_PHOTON_1}"
    ),
    "single_score_cov_ron": Variable(
        "arcsec-2", f"covariance of each LGS's per-pixel score J^T dI {_RON_1}"
    ),
    "single_score_cov_photon": Variable(
        "arcsec-2", f"covariance of each LGS's per-pixel score J^T dI {_PHOTON_1}"
    ),
    "round_score_cov_ron": Variable(
        "arcsec-2", f"covariance of the round 1 arcsec spot's per-pixel score {_RON_1}"
    ),
    "round_score_cov_photon": Variable(
        "arcsec-2", f"covariance of the round 1 arcsec spot's per-pixel score {_PHOTON_1}"
    ),
    **{
        f"normalised_var_{ax}_{noise}": Variable(
            "1", f"GLS {ax} variance / that of a non-elongated 1 arcsec spot ({noise})"
        )
        for ax in "xy"
        for noise in ("ron", "photon")
    },
    "paper_ron": Variable("1", "paper Table 2, RON"),
    "paper_photon": Variable("1", "paper Table 2, photon noise"),
    # --- the conclusions study
    "variant": Variable("1", "configuration variant"),
    "weighting_fwhm_arcsec": Variable(
        "arcsec", "FWHM of the SH weighting's Gaussian (NaN: that of the baseline)"
    ),
    "variant_kind": Variable("1", "what the variant changes"),
    "description": Variable("1", "the variant's change"),
    "scao_pwfs_minus_sh": Variable("mag", "single PWFS − single SH, LGS"),
    "ltao_sh_minus_pwfs": Variable("mag", "6 SH − 6 PWFS, GLS (LTAO)"),
    "scao_pwfs_minus_sh_residual_noise": Variable(
        "mag", "single PWFS − single SH, LGS, with the residual noise model"
    ),
    "ltao_sh_minus_pwfs_residual_noise": Variable(
        "mag", "6 SH − 6 PWFS, GLS (LTAO), with the residual noise model"
    ),
    # --- App. A (centroid variances as the phase difference across the subaperture)
    "variance_mc": Variable(
        "rad2",
        "Monte Carlo variance of the linear CoG centroid (noiseless denominator, as the model), "
        "as phase difference across the subaperture",
    ),
    "variance_mc_stderr": Variable(
        "rad2", "standard error of variance_mc, sqrt((m4 - var^2) / n_draws)"
    ),
    "variance_mc_nonlinear": Variable(
        "rad2",
        "Monte Carlo variance of the true CoG centroid (each frame divided by its own flux), as "
        "phase difference across the subaperture",
    ),
    "variance_mc_nonlinear_stderr": Variable("rad2", "standard error of variance_mc_nonlinear"),
    "variance_model": Variable(
        "rad2",
        "matrix model M diag(I0) M^T / N_ph (paper Eq. A.7), as phase difference across the "
        "subaperture",
    ),
    "variance_theory": Variable(
        "rad2", "CoG photon-noise variance of the theory (the dataset's attribute theory)"
    ),
    "variance_theory_pixelised": Variable(
        "rad2",
        "variance_theory plus the pixel-integration term pi^2/(3 N_samp^2)/n_ph (Sheppard's "
        "Delta^2/12, not in the paper's formula)",
    ),
    "flux_in_fov": Variable("1", "fraction of the spot's flux inside the field of view"),
    "fov_lambda_over_d": Variable("lambda/d", "field of view of the subaperture W"),
    "n_pixels": Variable("1", "detector pixels across the field of view"),
    "pupil_samples": Variable("1", "pupil samples across the subaperture (spot model)"),
    # --- claims
    "claim": Variable("1", "claim identifier"),
    "section": Variable("1", "where the paper states it"),
    "statement": Variable("1", "the claim"),
    "paper_value": Variable("1", "the value as the paper quotes it"),
    "accepted_low": Variable("1", "lowest value that agrees with the paper"),
    "accepted_high": Variable("1", "highest value that agrees with the paper"),
    "tolerance": Variable("1", "basis of the accepted interval"),
    "computed": Variable("1", "value computed by the pipeline"),
    "computed_sem": Variable(
        "1", "standard error of the computed value (E2E only; 0 for model values)"
    ),
    "computed_linear": Variable(
        "1",
        "the computed value with the linear noise model (flat-wavefront sensitivities); "
        "'computed' and the verdict use the residual noise model where a dataset has it",
    ),
    "computed_at_threshold": Variable(
        "1", "value computed with the limiting magnitude read at each threshold (the row's unit)"
    ),
    "unit": Variable("1", "unit of paper and computed values"),
    "verdict": Variable("1", "agrees / differs / not computed"),
    "note": Variable(
        "1", "detail, the reason it was not computed, or the known cause of a difference"
    ),
    "study_low": Variable("1", "lowest value over the conclusions study's configurations"),
    "study_high": Variable("1", "highest value over the conclusions study's configurations"),
    "study_verdict": Variable("1", "in how many of the study's configurations the claim holds"),
}
"""Name → :class:`Variable` of every catalogued quantity."""


SUFFIXES = {"_lgs": ", configured LGS"}
"""Name suffix → what it adds to the long_name of the catalogued stem (the source-size study
stores the configured LGS beside its round sources as ``<name>_lgs``)."""


def entry(name: str) -> Variable:
    """The catalogue entry of ``name`` (a catalogued name, or one with a :data:`SUFFIXES`
    suffix on a catalogued stem).

    Raises
    ------
    KeyError
        If ``name`` is not catalogued.
    """
    if name in CATALOGUE:
        return CATALOGUE[name]
    for suffix, words in SUFFIXES.items():
        stem = name.removesuffix(suffix)
        if stem != name and stem in CATALOGUE:
            e = CATALOGUE[stem]
            return Variable(e.units, e.long_name + words)
    raise KeyError(f"variable '{name}' is not in lgswfs.pipeline.variables.CATALOGUE")


def attrs(name: str, units: str | None = None, **extra: Any) -> dict[str, Any]:
    """The CF attributes of catalogued variable ``name`` (plus ``extra`` attributes).

    ``units`` only for an entry whose units the stage gives (None in the catalogue).

    Raises
    ------
    KeyError
        If ``name`` is not catalogued.
    ValueError
        If ``units`` is missing for a sensor-dependent entry, or given for another.
    """
    e = entry(name)
    if (e.units is None) == (units is None):
        raise ValueError(
            f"variable '{name}': units "
            + ("are needed (they depend on the sensor)" if units is None else "are catalogued")
        )
    return {"units": units or e.units, "long_name": e.long_name, **extra}


def variable(name: str, dims: Any, data: Any, units: str | None = None, **extra: Any) -> tuple:
    """``(dims, data, attrs)`` of catalogued variable ``name``, for an ``xarray.Dataset``."""
    return (dims, data, attrs(name, units, **extra))


def mismatches(variables: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """Names among ``variables`` (name → attrs) that are not catalogued, or whose units or
    long_name differ from the catalogue's, as one line each."""
    out = []
    for name, a in variables.items():
        try:
            e = entry(str(name))
        except KeyError:
            out.append(f"{name}: not in the catalogue (lgswfs.pipeline.variables.CATALOGUE)")
            continue
        if a.get("long_name") != e.long_name or (e.units is not None and a.get("units") != e.units):
            out.append(
                f"{name}: ({a.get('units')!r}, {a.get('long_name')!r}) where the catalogue has "
                f"({e.units!r}, {e.long_name!r})"
            )
    return out
