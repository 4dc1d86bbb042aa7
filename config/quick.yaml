# lgswfs — the small, fast profile: small telescopes, few modes, few frames.
# Runs the whole chain to every figure in a few minutes (CI and a first look):
#   snakemake --cores 2 --configfile config/quick.yaml
# It replaces config/config.yaml (it is not merged into it); unset keys take the schema defaults,
# which are the paper's values.

seed: 7

telescopes:
  4m:
    diameter_m: 4.0
    n_subapertures: 8
    n_modes: 40
    pixels_per_subaperture: 8
  8m:
    diameter_m: 8.0
    n_subapertures: 16
    n_modes: 100
    pixels_per_subaperture: 4
  12m:
    diameter_m: 12.0
    n_subapertures: 24
    n_modes: 200
    pixels_per_subaperture: 4
  8m_elt:                           # a reduced ELT-like pupil (issue 22): CI runs the real-pupil path end to end
    diameter_m: 8.0
    n_subapertures: 16
    n_modes: 100
    pixels_per_subaperture: 4
    central_obstruction: 0.28
    pupil: {kind: circular, spiders: {count: 6, width_m: 0.15, angle_deg: 30.0}}

lgs:
  magnitudes: [6, 8, 10, 12, 14]

ngs:
  magnitudes: [6, 8, 10, 12, 14, 16]

shack_hartmann:
  4m: {telescope: 4m, n_subapertures: 8, pixel_scale_arcsec: 0.5, fov_arcsec: 4.0}
  8m: {telescope: 8m, n_subapertures: 16, pixel_scale_arcsec: 0.5, fov_arcsec: 5.0}
  12m: {telescope: 12m, n_subapertures: 24, pixel_scale_arcsec: 0.5, fov_arcsec: 8.0}
  8m_elt: {telescope: 8m_elt, n_subapertures: 16, pixel_scale_arcsec: 0.5, fov_arcsec: 5.0}
  4m_mf: {telescope: 4m, n_subapertures: 8, pixel_scale_arcsec: 0.5, fov_arcsec: 4.0,
          centroiding: matched_filter, matched_filter: {design_magnitude: 11.0}}
  12m_mf: {telescope: 12m, n_subapertures: 24, pixel_scale_arcsec: 0.5, fov_arcsec: 8.0,
           centroiding: matched_filter, matched_filter: {design_magnitude: 10.0}}
  12m_image: {telescope: 12m, n_subapertures: 24, pixel_scale_arcsec: 0.5, fov_arcsec: 8.0,
              weighting: {kind: image}}
  # studies.harmoni in miniature: coarse pixels, the like-for-like reference, a cropping field
  12m_coarse: {telescope: 12m, n_subapertures: 20, pixel_scale_arcsec: 1.15, fov_arcsec: 9.2,
               n_modes: 150, interaction_matrix: geometric}
  12m_coarse_reference: {telescope: 12m, n_subapertures: 24, pixel_scale_arcsec: 0.5,
                         fov_arcsec: 8.0, n_modes: 150, interaction_matrix: geometric}
  12m_coarse_cropped: {telescope: 12m, n_subapertures: 20, pixel_scale_arcsec: 1.15,
                       fov_arcsec: 3.45, n_modes: 150, interaction_matrix: geometric}

studies:
  lgs_centroiding: {shack_hartmann: 8m, n_draws: 2000}
  open_loop: {shack_hartmann: 12m_image, n_realisations: 50}
  harmoni: {shack_hartmann: 12m_coarse, reference: 12m_coarse_reference,
            cropped: 12m_coarse_cropped, pyramid: 12m}
  pwfs_lgs_convergence: {sizes_lambda_over_d: [2, 3], n_kl: 2}
  pwfs_source_size: {pyramid: 4m, fwhm_arcsec: [0.5, 1.0], convergence_modes: 5}
  loop_noise:                      # fig_loop_noise (issue 21): the loops' noise one mechanism at a time
    systems: {4m: {sh_lgs: [10], pwfs_ngs: [12]}}   # the path only (CI): 2 screens, 120 frames
    screens: 2
    frames: 120
    snapshots: 2
    optical_gain_modes: 8
  single_spot:
    n_draws: 5000
    fov_lambda_over_d: [3, 6, 12, 20]
    fwhm_arcsec: [0.3, 0.8, 1.6, 3.0]

predictions:
  systems:
    12m: {shack_hartmann: 12m, pyramid: 12m, fit_alias_from: 4m}
    8m_elt: {shack_hartmann: 8m_elt, pyramid: 8m_elt, fit_alias_from: 4m}   # the obstructed, spidered 8 m
    12m_coarse: {shack_hartmann: 12m_coarse, pyramid: 12m, fit_alias_from: 4m}
    12m_coarse_reference: {shack_hartmann: 12m_coarse_reference, pyramid: 12m, fit_alias_from: 4m}
    12m_coarse_cropped: {shack_hartmann: 12m_coarse_cropped, pyramid: 12m, fit_alias_from: 4m}
    # each sensor with its best linear estimator as a design choice (results/estimators compares them)
    12m_best: {shack_hartmann: 12m_mf, pyramid: 12m_weighted, fit_alias_from: 4m}
  noise_model: {systems: [12m]}     # the residual noise model on the 12 m telescope's own sensors
  loops:                            # opt-in (snakemake prediction_loops): E2E loops on the 12 m itself
    systems: [12m]
    cases:
      pwfs_ngs: {magnitudes: [13.0, 14.0], screens: 2, settle_frames: 40, frames: 100}
      sh_lgs: {magnitudes: [9.0, 10.0], screens: 2, settle_frames: 40, frames: 100}

estimators:
  systems:
    12m: {shack_hartmann: 12m, matched_filter: 12m_mf, pyramid: 12m, fit_alias_from: 4m, n_lgs: 6}
    4m: {shack_hartmann: 4m, matched_filter: 4m_mf, pyramid: 4m, fit_alias_from: 4m,
         loop: {closed_loop: 4m, magnitudes: [10, 12]}}
  linear_range_samples: 16
  noise_model: {systems: [12m]}     # and with the residual noise model

ltao: {n_lgs: 6, shack_hartmann: 12m, pyramid: 12m, prediction: 12m}

conclusions_study:
  sodium_profiles:
    sor_mean: {kind: file, path: config/sodium_profiles/sor_mean_1998_2000.csv, n_altitudes: 21}
  peak_fractions: [0.1]
  weighting_fwhm_arcsec: [1.5]

closed_loop:
  systems:
    4m: {shack_hartmann: 4m, pyramid: 4m, pwfs_lgs_magnitudes: [8, 10, 12],   # exact 3D-LGS frames
         pwfs_lgs_screens: 1}
  screens: 2                        # a first look: the noise's error from two screens
  frames: 200
  fit_alias_runs: 4
  convergence: {max_frames: 400}
  noise_model: {screens: 2, gain_modes: 6, gain_residuals: 2}   # a first look: the exact 4 m pyramid-LGS frames pushed for 6 modes about 2 residuals

pyramid:
  4m: {telescope: 4m, n_subapertures: 8, lgs_model: diffractive}
  8m: {telescope: 8m, n_subapertures: 16}
  8m_elt: {telescope: 8m_elt, n_subapertures: 16}
  12m: {telescope: 12m, n_subapertures: 24}
  12m_weighted: {telescope: 12m, n_subapertures: 24, estimator: weighted,
                 weighted: {design_magnitude: 10.0}}
