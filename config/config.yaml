# lgswfs — the configuration of the paper (Oyarzún et al., "Comparison of the performance of the
# Shack-Hartmann and Pyramid wavefront sensors with a laser guide star for 40 m telescopes").
# Sources: Table 1 (8 m and 16 m), §2.3 and §3.2 (40 m, HARMONI), Appendix A/C.
# Every value the paper does not state is marked ASSUMPTION, with the reason.
# Units are in the key names: _m metres, _km kilometres, _arcsec, _deg, _hz, _electrons.
# Validated against workflow/schemas/config.schema.yaml at start-up.

seed: 20240601                      # ASSUMPTION: any fixed seed; the same config gives the same datasets

wavelength_sensing_m: 5.89e-7       # Table 1: λ_sens = 589 nm; Strehl ratios are at this wavelength (Table 1: λ_sci = λ_sens)

photometry:
  zero_point_photons_per_s_per_m2: 8.96e+9   # Table 1 (Na band, OOMAO/OOPAO: 3.3e12/368)
  throughput: 1.0                           # Table 1: 100 %
  frame_rate_hz: 1000.0                     # Table 1: 1 kHz

detector:
  ron_electrons: 2.0                # §2.1: Σ_RON = 2 e⁻/pix/frame for both sensors

atmosphere:
  r0_m: 0.15                        # Table 1
  r0_wavelength_m: 5.0e-7           # ASSUMPTION: the paper does not say; 500 nm convention, r0 ∝ λ^(6/5)
  L0_m: 25.0                        # Table 1
  # Table 1's one static layer at 0 m is the model itself: the loops' screens do not move and
  # every guide star sees the same one (no key: nothing else is modelled)

# Telescopes: pupil, DM (Fried geometry, n_subapertures + 1 actuators across) and modal basis.
telescopes:
  8m:
    diameter_m: 8.0                 # Table 1
    central_obstruction: 0.0        # Table 1: none
    n_subapertures: 16              # Table 1: 17 × 17 actuators
    mechanical_coupling: 0.35       # ASSUMPTION: not stated; the OOMAO/OOPAO default
    valid_actuator_margin: 0.3      # ASSUMPTION (pitch units): gives the paper's ≈5100 valid actuators at 40 m (§3.2)
    n_modes: 200                    # Table 1: 200 KL modes
    pixels_per_subaperture: 8       # ASSUMPTION: pupil sampling on which the KL basis is orthonormal
  16m:
    diameter_m: 16.0                # Table 1
    central_obstruction: 0.0
    n_subapertures: 32              # Table 1: 33 × 33 actuators
    mechanical_coupling: 0.35       # ASSUMPTION (as 8m)
    valid_actuator_margin: 0.3      # ASSUMPTION (as 8m)
    n_modes: 700                    # Table 1: 700 KL modes
    pixels_per_subaperture: 8       # ASSUMPTION (as 8m)
  4m:                               # NOT in the paper: a 4 m telescope with the same 0.5 m pupil pixels, on which
    diameter_m: 4.0                 # the exact pyramid model measures the local model's correction a second time
    central_obstruction: 0.0        # (studies.pwfs_source_size.transfer_from), to test its transfer to 8 m
    n_subapertures: 8
    mechanical_coupling: 0.35
    valid_actuator_margin: 0.3
    n_modes: 50                     # 50 of its 61 valid actuators (the 8 m: 200 of 221)
    pixels_per_subaperture: 8
  40m:
    diameter_m: 40.0                # §3.2
    central_obstruction: 0.0        # ASSUMPTION: as Table 1
    n_subapertures: 80              # §3.2: 81 × 81 DM, ≈5100 actuators
    mechanical_coupling: 0.35       # ASSUMPTION (as 8m)
    valid_actuator_margin: 0.3      # ASSUMPTION (as 8m): 5097 valid actuators
    n_modes: 4000                   # ASSUMPTION: not stated in the paper
    pixels_per_subaperture: 4       # ASSUMPTION: coarser pupil sampling to fit the 40 m basis in minutes

# Guide stars
ngs:
  zenith_angle_deg: 0.0             # Table 1
  magnitudes: [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]   # Table 1: 5-16

lgs:
  zenith_angle_deg: 0.0             # Table 1
  magnitudes: [5, 6, 7, 8, 9, 10, 11, 12, 13, 14]           # Table 1: 5-14
  # Table 1's 10,000 random samples of the LGS are replaced by deterministic quadrature: the
  # sodium slices (sodium_profile.n_altitudes) and, for the exact pyramid, a beam grid
  beam_fwhm_arcsec: 1.0             # §1: the beam is about 1″ wide in the sodium layer
  return_inverse_square: true       # ASSUMPTION: slice return ∝ density / h²
  launch:                           # Table 1: side launch, at the pupil edge
    position_angle_deg: -90.0       # ASSUMPTION: launcher on −y, so elongation is along y (App. A, fig_LGS_Centroiding)
    radius_fraction: 1.0            # at the pupil edge (fraction of the pupil radius)
  sodium_profile:
    # The paper's "TopHatPeak" (Fig. 2 of Pfrommer & Hickson 2014) is not public. Stand-in
    # (DESIGN §3.2): uniform density over 80-100 km plus a narrow Gaussian peak near 90 km.
    kind: top_hat_peak
    bottom_km: 80.0                 # ASSUMPTION (stand-in)
    top_km: 100.0                   # ASSUMPTION (stand-in)
    peak_altitude_km: 90.0          # ASSUMPTION (stand-in)
    peak_fwhm_km: 1.0               # ASSUMPTION (stand-in)
    peak_fraction: 0.3              # ASSUMPTION (stand-in): fraction of the column density in the peak
    n_altitudes: 41                 # ASSUMPTION: sodium slices sampled by the kernels

# Shack-Hartmann designs (each on a telescope of the list above)
shack_hartmann:
  8m:
    telescope: 8m
    n_subapertures: 16              # Table 1
    pixel_scale_arcsec: 0.5         # Table 1
    fov_arcsec: 5.0                 # Table 1
    centroiding: wcog               # §2.3
    weighting: {kind: image_gaussian, fwhm_arcsec: 1.0}   # §2.3: noiseless image ⊗ 1″ Gaussian
  16m:
    telescope: 16m
    n_subapertures: 32              # Table 1
    pixel_scale_arcsec: 0.5         # Table 1
    fov_arcsec: 10.0                # Table 1
    centroiding: wcog
    weighting: {kind: image_gaussian, fwhm_arcsec: 1.0}
  40m:                              # fig_SH_sRON (§2.3): weighting = noiseless image ⊗ 1″
    telescope: 40m
    n_subapertures: 80              # §3.2
    pixel_scale_arcsec: 0.5         # §3.2
    fov_arcsec: 25.0                # §3.2
    valid_subaperture_threshold: 0.999   # NOT in the paper (issue 21): fully lit subapertures only (4880 of 5024; below)
    centroiding: wcog
    weighting: {kind: image_gaussian, fwhm_arcsec: 1.0}   # §2.3
  40m_cl:                           # fig_CL_40m (§3.2): the same sensor, weighting ⊗ 0.5″
    telescope: 40m
    n_subapertures: 80
    pixel_scale_arcsec: 0.5
    fov_arcsec: 25.0
    valid_subaperture_threshold: 0.999   # the 144 partly lit edge subapertures alias the fitting residual into the 40 m loop's low modes (KL 4: 14 rad² on screen 1; docs/models.md)
    centroiding: wcog
    weighting: {kind: image_gaussian, fwhm_arcsec: 0.5}   # §3.2 ("for robustness and linearity")
  16m_image:                        # §2.2, fig_SH_OL_16m: the noiseless image itself as weighting
    telescope: 16m
    n_subapertures: 32
    pixel_scale_arcsec: 0.5
    fov_arcsec: 10.0
    centroiding: wcog
    weighting: {kind: image}
  # estimators (NOT in the paper): the same sensors with the matched filter of a design flux
  8m_mf:
    telescope: 8m
    n_subapertures: 16
    pixel_scale_arcsec: 0.5
    fov_arcsec: 5.0
    centroiding: matched_filter
    matched_filter: {design_magnitude: 11.0}   # ASSUMPTION: near the knee of the 8 m SH's SR curve
  16m_mf:
    telescope: 16m
    n_subapertures: 32
    pixel_scale_arcsec: 0.5
    fov_arcsec: 10.0
    centroiding: matched_filter
    matched_filter: {design_magnitude: 10.0}   # ASSUMPTION: near the knee
  40m_mf:
    telescope: 40m
    n_subapertures: 80
    pixel_scale_arcsec: 0.5
    fov_arcsec: 25.0
    valid_subaperture_threshold: 0.999   # the sensor of 40m_cl
    centroiding: matched_filter
    matched_filter: {design_magnitude: 8.5}    # ASSUMPTION: near the knee (WCoG 8.3, pyramid 9.3 at SR/SR0 = 0.5)
  # studies.harmoni (fig_SH_HARMONI, §2.3, §3.2): HARMONI's SH against an 80 × 80 SH that
  # differs from it only in its sampling; the cropping of HARMONI's field separately
  harmoni:
    telescope: 40m
    n_subapertures: 68              # §2.3
    pixel_scale_arcsec: 1.15        # §2.3
    fov_arcsec: 25.3                # 22 pixels: the most elongated spots fit, as in the 80 × 80 SH's 25″ (§2.3: cropping is not modelled)
    n_modes: 2900                   # ASSUMPTION: a 68 × 68 SH cannot see the 81 × 81 DM's highest modes; the 40 m ratio (4000 modes / 5027 subapertures) applied to its 3640
    interaction_matrix: geometric   # its lattice is not the DM's: the shift shortcut does not apply
    centroiding: wcog
    weighting: {kind: image_gaussian, fwhm_arcsec: 1.0}
  harmoni_reference:                # the 80 × 80, 0.5″/pix SH of fig_SH_sRON with HARMONI's modes and interaction-matrix method
    telescope: 40m
    n_subapertures: 80
    pixel_scale_arcsec: 0.5
    fov_arcsec: 25.0
    n_modes: 2900
    interaction_matrix: geometric
    centroiding: wcog
    weighting: {kind: image_gaussian, fwhm_arcsec: 1.0}
  harmoni_cropped:                  # HARMONI's SH with a field that crops the far subapertures' spots
    telescope: 40m
    n_subapertures: 68
    pixel_scale_arcsec: 1.15
    fov_arcsec: 11.5                # ASSUMPTION: not stated; 10 pixels of 1.15″ (an 800-pixel detector across 68 subapertures)
    n_modes: 2900
    interaction_matrix: geometric
    centroiding: wcog
    weighting: {kind: image_gaussian, fwhm_arcsec: 1.0}

# Pyramid designs
pyramid:
  4m:                               # NOT in the paper: validation of the local-model correction (studies.pwfs_source_size)
    telescope: 4m
    n_subapertures: 8
    modulation_lambda_over_d: 4.0
    lgs_model: diffractive
  8m:
    telescope: 8m
    n_subapertures: 16              # §2.3: same number of subapertures as the SH
    modulation_lambda_over_d: 4.0   # Table 1 (NGS)
    lgs_model: diffractive          # the exact 3D-LGS model fits at 8 m (fig_pwfs_source_size)
  16m:
    telescope: 16m
    n_subapertures: 32
    modulation_lambda_over_d: 4.0
    lgs_model: local_corrected      # the exact model does not fit (≈ 5 h): local × the correction measured at 8 m
  40m:
    telescope: 40m
    n_subapertures: 80
    modulation_lambda_over_d: 4.0
    lgs_model: local_corrected      # as 16 m

# Validation studies (Appendix A, §2.2)
studies:
  lgs_centroiding:                  # fig_LGS_Centroiding: 8 m, 16 × 16, WCoG, RON 2 e⁻
    shack_hartmann: 8m
    photons_per_subaperture: 100    # App. A
    n_draws: 10000                  # App. A
  single_spot:                      # fig_SH_DL_test, fig_SH_gauss_test, fig_SH_DL_conv_gauss_test
    n_photons: 100                  # App. A
    n_draws: 100000                 # App. A: 1e5 draws
    fov_lambda_over_d: [2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30]   # ASSUMPTION: range not stated
    fwhm_arcsec: [0.2, 0.255, 0.325, 0.415, 0.53, 0.675, 0.86, 1.1, 1.4, 1.8, 2.3, 3.0]   # ASSUMPTION
    gaussian_fov_arcsec: 3.0        # App. A: 3″ field for the Gaussian spots
    pixel_scale_arcsec: 0.12        # App. A (Fig. A.3); ASSUMPTION for Fig. A.2
    convolved_fov_lambda_over_d: 15 # App. A (Fig. A.3)
  pwfs_lgs_convergence:             # fig_pwfs_lgs_model_convergence (DESIGN §3.4; not in the paper)
    sizes_lambda_over_d: [2, 3, 4, 5, 6, 8, 10]   # LGS beam FWHM = elongation, in λ/D
    diameter_m: 2.0                 # a small telescope, so that the reference fits
    n_subapertures: 8
    n_kl: 5
    padding: 2.0                    # focal samples per λ/D: the four pupil images touch
  loop_noise:                       # fig_loop_noise (issue 21; not in the paper): the loops' noise one mechanism at a time
    systems:                        # ASSUMPTION: magnitudes where the loops converge and the noise is measurable (Σσ² ≈ 0.4–5 rad²)
      8m: {sh_lgs: [10, 11], pwfs_ngs: [12, 13]}
      16m: {pwfs_ngs: [13]}
    screens: 5                      # issue 21: at least 5 screens per system
    frames: 300
  pwfs_source_size:                 # fig_pwfs_source_size (DESIGN §3.4; not in the paper): exact vs fast pyramid models
    pyramid: 8m                     # the 8 m design: 16 × 16 pixels of 0.5 m, 200 modes
    fwhm_arcsec: [0.1, 0.2, 0.5, 1.0]   # round Gaussian sources, plus the configured LGS
    include_lgs: true
    transfer_from: 4m               # the correction of the local model measured on 4 m, tested on 8 m
  harmoni:                          # fig_SH_HARMONI (§2.3, §3.2): one difference at a time
    shack_hartmann: harmoni         # 68 × 68, 1.15″/pix, a field that does not crop
    reference: harmoni_reference    # 80 × 80, 0.5″/pix, the same modes, weighting and interaction-matrix method
    cropped: harmoni_cropped        # HARMONI's 11.5″ field (not in the paper's model)
    pyramid: 40m
  open_loop:                        # fig_SH_OL_16m: flat wavefront, open loop
    shack_hartmann: 16m_image
    n_realisations: 200             # §2.2

closed_loop:                        # fig_CL: end-to-end loops on a static screen (§3.1, Table 1)
  systems:
    8m: {shack_hartmann: 8m, pyramid: 8m,      # 16 × 16, 17 × 17 DM, 200 KL
         pwfs_lgs_magnitudes: [10, 11, 12],    # exact 3D-LGS frames (~1 s each): around the knee of the model (δσ² = 0.2, 0.55, 1.7 rad²)
         pwfs_lgs_screens: 1}                  # ASSUMPTION: 180-250 s a loop on 2 cores (full run at 038172c); 5 screens would add ~60 min to the full run
    16m: {shack_hartmann: 16m, pyramid: 16m}   # 32 × 32, 33 × 33 DM, 700 KL
  screens: 5                        # NOT in the paper (issue 21): every loop on screens 0-4, the noise a mean with its error (the paper: one screen)
  frames: 300                       # NOT in the paper: 300 frames after the transient for every loop (the stopping rule stopped the 8 m NGS m = 13 loops low: 0.87 against 0.94 times the model)
  science_samples: 16               # ASSUMPTION: the SH's pupil sampling; the pyramids see 4 × 4 block means
  fit_alias_runs: 20                # §3.1: 20 noiseless NGS pyramid runs
  noise_model:                      # NOT in the paper (issue 21): the noise model at the residual, solved without loops
    screens: 4                      # ASSUMPTION: fitting residuals of 4 screens × 4 noise draws per iteration
    draws: 4
    seed: 2021                      # the model's own (the loops' seed does not enter it)

predictions:                        # fig_CL_40m (§3.2): model curves
  systems:
    40m: {shack_hartmann: 40m_cl, pyramid: 40m, fit_alias_from: 16m}   # ASSUMPTION: 40 m loops not run; same pitch and r0 as 16 m
    harmoni: {shack_hartmann: harmoni, pyramid: 40m, fit_alias_from: 16m}   # §3.2: HARMONI's SH against the same pyramids
    harmoni_reference: {shack_hartmann: harmoni_reference, pyramid: 40m, fit_alias_from: 16m}   # studies.harmoni: its like-for-like 80 × 80 SH
    harmoni_cropped: {shack_hartmann: harmoni_cropped, pyramid: 40m, fit_alias_from: 16m}       # studies.harmoni: HARMONI's cropping field
  limiting_fractions: [0.5, 0.8]    # ASSUMPTION (the paper does not define it): SR at 0.5 (the verdicts) and 0.8 of its noise-free value
  lgs_return_magnitudes: [7.0, 9.0] # §3.2: expected LGS return
  noise_model:                      # NOT in the paper (issue 21): the residual noise model on the 40 m telescope's own sensors
    systems: [40m, harmoni, harmoni_reference, harmoni_cropped]   # every 40 m system (the HARMONI ones add only their SH: ~5 min each)
    variants: baseline              # ASSUMPTION: the conclusions study's variants take the baseline sensors' ratio residual / linear (own: a noise model per changed sensor)
    magnitude_step: 1.0             # solved every magnitude where the linear noise is 0.02-3 rad² (its ratio to the linear model interpolated)
    screens: 1                      # ASSUMPTION: 1 screen × 2 draws; ~5000 subapertures average each slope's statistics
    draws: 2
    cross_talk: false               # ASSUMPTION: the NGS pyramid's diagonal gains; its cross-talk (~1 CPU-h at 40 m: a 4000-mode Jacobian, an eigen-decomposition per iteration) closes most of the 40 m loops' excess: opt-in, config/ngs_cross_talk.yaml
  loops:                            # NOT in the paper (issue 21): E2E loops on the 40 m itself, opt-in (`snakemake prediction_loops`, ~45 CPU-min)
    systems: [40m]
    cases:                          # magnitudes around the models' limits at SR half
      pwfs_ngs: {magnitudes: [13.0, 13.5, 14.0, 14.5], screens: 5,   # limits 14.07 (residual), 14.35 (linear); a frame ~0.3 s
                 settle_frames: 150, frames: 300}   # its noiseless residual: 1.51 rad² at the start-up's end, 2.12 at frame 180, 2.150 at 680
      sh_lgs: {magnitudes: [7.5, 8.0, 8.5], screens: 5,   # limits 8.10 (residual), 8.24 (linear); a frame ~0.8 s (4880 LGS spots)
               settle_frames: 60, frames: 120}    # optical gains ≈ 0.93: settled in ~20 frames; ~5000 subapertures average each frame's noise

ltao:                               # §3.3, App. C: 6 LGS around the pupil, combined by GLS
  n_lgs: 6                          # §3.3
  shack_hartmann: 40m_cl            # §3.2: 80 × 80, 0.5″ pixels, 25″ FoV, image ⊗ 0.5″ weighting
  pyramid: 40m
  prediction: 40m                   # magnitudes, fit + alias and limiting magnitude of fig_CL_40m
  sub_electron_ron: [0.1, 0.2, 0.3, 0.4, 0.5]   # "sub-electron RON" (§3.3) swept over its range, e⁻

estimators:                         # NOT in the paper (results/estimators, fig_estimators_40m): each sensor at its
  systems:                          # best linear estimator and at the Cramér-Rao bound of its pixels
    8m: {shack_hartmann: 8m, matched_filter: 8m_mf, pyramid: 8m, fit_alias_from: 8m,
         loop: {closed_loop: 8m, magnitudes: [10, 11, 12]}}   # E2E matched-filter loops around its knee (10.6)
    16m: {shack_hartmann: 16m, matched_filter: 16m_mf, pyramid: 16m, fit_alias_from: 16m}
    40m: {shack_hartmann: 40m_cl, matched_filter: 40m_mf, pyramid: 40m, fit_alias_from: 16m,
          n_lgs: 6}                 # and LTAO with 6 LGS (§3.3)
  bound_magnitude_step: 1.0         # the bounds' Fisher matrices every magnitude (and at the design one), interpolated
  linear_range_samples: 32          # tilts from 0.02″ to 6″ (or half the field), geometric
  linear_range_max_arcsec: 6.0
  noise_model: {systems: [40m]}     # NOT in the paper (issue 21): the 40 m estimators also with the residual noise model (+1 job: the matched filter's)

variants:                           # NOT in the paper: named overrides, each through the same rules (results/variants/<name>/)
  obstructed:                       # issue 22: the 40 m with the ELT's obstruction (0.28 [ESO-D, TIPTOP]) and six 0.4 m spiders [ESO ELT Construction Proposal]
    telescopes:
      40m:
        central_obstruction: 0.28
        pupil: {kind: circular, spiders: {count: 6, width_m: 0.4, angle_deg: 30.0}}
    shack_hartmann:                 # its SH keeps the partly lit subapertures: fully lit ones only (4104) leave strips along the spiders unsensed and its limit falls from 8.11 to 6.48 (docs/own-telescope.md)
      40m: {valid_subaperture_threshold: 0.5}
      40m_cl: {valid_subaperture_threshold: 0.5}
      40m_mf: {valid_subaperture_threshold: 0.5}

conclusions_study:                  # claims.csv, fig_conclusions_study: one input of the ltao systems changed at a time
  sodium_profiles:                  # alternatives to the stand-in (lgs.sodium_profile)
    sor_mean: {kind: file, path: config/sodium_profiles/sor_mean_1998_2000.csv, n_altitudes: 41}   # a measured mean (Starfire Optical Range), see the file
    double_peak: {kind: multi_peak, altitudes_km: [85.0, 94.0], fwhms_km: [3.0, 3.0], weights: [0.5, 0.5], n_altitudes: 41}   # ASSUMPTION: a common two-layer shape
  peak_fractions: [0.0, 0.1, 0.3]   # the stand-in's peak: a sharp peak raises the pyramid's gain along the streak (0.3: the baseline)
  peak_fwhms_km: [1.0, 3.0]         # (1 km: the baseline)
  weighting_fwhm_arcsec: [0.25, 1.0, 2.0]   # around §3.2's 0.5″ (§2.3 uses 1″)

loop:
  gain: 0.3                         # Table 1
  delay_frames: 2                   # Table 1
  noise_propagation: transfer_function   # δ from the controller's noise transfer function; or a number (paper: 0.33)
