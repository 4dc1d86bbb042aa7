$schema: "https://json-schema.org/draft/2020-12/schema"
title: lgswfs configuration
description: >
  Configuration of the lgswfs pipeline. Units are in the key names. Defaults are filled in at
  start-up; unknown keys are refused. Cross-key checks (a sensor's telescope exists, more modes
  than actuators, a field of view smaller than a pixel, ...) are in lgswfs.pipeline.config.check_consistency.
type: object
additionalProperties: false
required: [telescopes]
properties:
  seed:
    type: integer
    minimum: 0
    default: 20240601
    description: seed of every random generator of the pipeline
  wavelength_sensing_m:
    type: number
    exclusiveMinimum: 0
    maximum: 1.0e-4
    default: 5.89e-7
  photometry:
    type: object
    additionalProperties: false
    default: {}
    properties:
      zero_point_photons_per_s_per_m2: {type: number, exclusiveMinimum: 0, default: 8.96e+9}
      throughput: {type: number, exclusiveMinimum: 0, maximum: 1, default: 1.0}
      frame_rate_hz: {type: number, exclusiveMinimum: 0, default: 1000.0}
  detector:
    type: object
    additionalProperties: false
    default: {}
    properties:
      ron_electrons:
        type: number
        minimum: 0
        default: 2.0
        description: read-out noise, e-/pixel/frame (Gaussian)
  atmosphere:
    type: object
    additionalProperties: false
    default: {}
    properties:
      r0_m: {type: number, exclusiveMinimum: 0, default: 0.15}
      r0_wavelength_m: {type: number, exclusiveMinimum: 0, default: 5.0e-7}
      L0_m: {type: number, exclusiveMinimum: 0, default: 25.0}
  telescopes:
    type: object
    minProperties: 1
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties: {$ref: "#/$defs/telescope"}
  ngs:
    type: object
    additionalProperties: false
    default: {}
    properties:
      zenith_angle_deg: {type: number, minimum: 0, maximum: 60, default: 0.0}
      magnitudes:
        $ref: "#/$defs/magnitudes"
        default: [5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16]
  lgs:
    $ref: "#/$defs/lgs"
    default: {}
  shack_hartmann:
    type: object
    default: {}
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties: {$ref: "#/$defs/shack_hartmann"}
  pyramid:
    type: object
    default: {}
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties: {$ref: "#/$defs/pyramid"}
  studies:
    type: object
    additionalProperties: false
    default: {}
    description: the validation studies of the paper's appendices
    properties:
      lgs_centroiding:
        type: object
        additionalProperties: false
        default: {}
        description: fig_LGS_Centroiding (App. A)
        properties:
          shack_hartmann: {$ref: "#/$defs/name", description: "SH design studied (the study is skipped when unset)"}
          photons_per_subaperture: {type: number, exclusiveMinimum: 0, default: 100}
          n_draws: {type: integer, minimum: 10, default: 10000}
      single_spot:
        type: object
        additionalProperties: false
        default: {}
        description: fig_SH_DL_test, fig_SH_gauss_test, fig_SH_DL_conv_gauss_test (App. A), one 0.5 m square subaperture, CoG, photon noise
        properties:
          n_photons: {type: number, exclusiveMinimum: 0, default: 100}
          n_draws: {type: integer, minimum: 100, default: 100000}
          fov_lambda_over_d:
            type: array
            minItems: 2
            items: {type: number, minimum: 1}
            default: [2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30]
          fwhm_arcsec:
            type: array
            minItems: 2
            items: {type: number, exclusiveMinimum: 0}
            default: [0.2, 0.255, 0.325, 0.415, 0.53, 0.675, 0.86, 1.1, 1.4, 1.8, 2.3, 3.0]
          gaussian_fov_arcsec: {type: number, exclusiveMinimum: 0, default: 3.0}
          pixel_scale_arcsec: {type: number, exclusiveMinimum: 0, default: 0.12}
          convolved_fov_lambda_over_d: {type: number, minimum: 1, default: 15}
      pwfs_lgs_convergence:
        type: object
        additionalProperties: false
        default: {}
        description: fig_pwfs_lgs_model_convergence, local vs diffractive reference pyramid with a scaled LGS on a small telescope
        properties:
          sizes_lambda_over_d:
            type: array
            minItems: 2
            items: {type: number, exclusiveMinimum: 0, maximum: 20}
            default: [2, 3, 4, 5, 6, 8, 10]
          diameter_m: {type: number, exclusiveMinimum: 0, default: 2.0}
          n_subapertures: {type: integer, minimum: 2, default: 8}
          n_kl: {type: integer, minimum: 1, default: 5}
          padding: {type: number, minimum: 2, default: 2.0}
      loop_noise:
        type: object
        additionalProperties: false
        default: {}
        description: "fig_loop_noise (issue 21): the E2E loops' noise one mechanism at a time: model-covariance noise injected, the frozen linear estimator, the full loop, on several screens, and the modal optical gains about the loops' residuals"
        properties:
          systems:
            type: object
            default: {}
            description: "closed-loop system → case (sh_lgs, pwfs_lgs, pwfs_ngs) → magnitudes studied (the study is skipped when empty)"
            propertyNames: {$ref: "#/$defs/name"}
            additionalProperties:
              type: object
              additionalProperties: false
              propertyNames: {enum: [sh_lgs, pwfs_lgs, pwfs_ngs]}
              additionalProperties:
                type: array
                minItems: 1
                items: {type: number}
          screens: {type: integer, minimum: 2, default: 5, description: "screens 1 … n (the fit + alias screens): the noise is a mean over them with its standard error"}
          frames: {type: integer, minimum: 20, default: 300, description: "frames of each loop after its transient"}
          snapshots: {type: integer, minimum: 1, default: 3, description: "residuals of each loop about which the optical gains are measured"}
          optical_gain_modes: {type: integer, minimum: 2, default: 16, description: "controlled modes whose optical gain is measured (geometrically spaced; interpolated between)"}
          optical_gain_amplitude: {type: number, exclusiveMinimum: 0, default: 0.05, description: "push-pull amplitude, rad RMS"}
      pwfs_source_size:
        type: object
        additionalProperties: false
        default: {}
        description: "fig_pwfs_source_size: exact diffractive vs fast pyramid models with the LGS at the pipeline's operating point (round Gaussian sources and the configured LGS)"
        properties:
          pyramid: {$ref: "#/$defs/name", description: "pyramid design studied (the study is skipped when unset)"}
          fwhm_arcsec:
            type: array
            minItems: 1
            items: {type: number, exclusiveMinimum: 0}
            default: [0.1, 0.2, 0.5, 1.0]
            description: round Gaussian sources (FWHM, arcsec)
          include_lgs: {type: boolean, default: true, description: "also the configured LGS (elongated, side launch)"}
          transfer_from: {$ref: "#/$defs/name", description: "a smaller pyramid design with the same pupil pixel: the local-model correction measured there is tested on the studied design (model local_corrected)"}
          convergence_modes: {type: integer, minimum: 2, default: 20, description: "modes of the pupil-sampling convergence check (evenly spread)"}
          convergence_factor: {type: number, minimum: 1.1, default: 1.5, description: "finer pupil sampling of the check, × the study's"}
      harmoni:
        type: object
        additionalProperties: false
        default: {}
        description: "fig_SH_HARMONI (§2.3, §3.2): HARMONI's SH against a well-sampled SH that differs from it only in its sampling, and the cropping of its field separately (skipped when shack_hartmann or reference is unset)"
        properties:
          shack_hartmann: {$ref: "#/$defs/name", description: "HARMONI's SH design (68 × 68, 1.15″/pix) with a field that does not crop"}
          reference: {$ref: "#/$defs/name", description: "the 80 × 80, 0.5″/pix SH with the same telescope, modes, weighting and interaction-matrix method"}
          cropped: {$ref: "#/$defs/name", description: "HARMONI's SH with a field that crops the most elongated spots (optional)"}
          pyramid: {$ref: "#/$defs/name", description: "pyramid design drawn beside them (optional)"}
      open_loop:
        type: object
        additionalProperties: false
        default: {}
        description: fig_SH_OL_16m (§2.2)
        properties:
          shack_hartmann: {$ref: "#/$defs/name", description: "SH design studied (the study is skipped when unset)"}
          n_realisations: {type: integer, minimum: 2, default: 200}
  closed_loop:
    type: object
    additionalProperties: false
    default: {}
    description: fig_CL, the end-to-end loops on a static screen (§3.1); magnitudes from lgs.magnitudes and ngs.magnitudes
    properties:
      systems:
        type: object
        default: {}
        description: "one panel of fig_CL per entry: the SH and pyramid designs of one telescope"
        propertyNames: {$ref: "#/$defs/name"}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [shack_hartmann, pyramid]
          properties:
            shack_hartmann: {$ref: "#/$defs/name"}
            pyramid: {$ref: "#/$defs/name"}
            pwfs_lgs_magnitudes:
              type: array
              minItems: 1
              items: {type: number}
              description: "magnitudes of the pyramid-LGS loops (default lgs.magnitudes): with the exact diffractive model (lgs_model diffractive) a frame costs ~1 s at 8 m, so a few that bracket the knee of the model curve"
            pwfs_lgs_screens:
              type: integer
              minimum: 1
              description: "screens of the pyramid-LGS loops (default closed_loop.screens): the exact 3D-LGS frames cost ~150 s a loop at 8 m"
      screens:
        type: integer
        minimum: 1
        default: 5
        description: "screens 0 … n − 1 every loop of fig_CL runs on (the same for a case's noiseless and noisy loops): its noise, the residual minus the same screen's noiseless residual, is their mean with its screen-to-screen error (issue 21: one screen is one realisation)"
      frames:
        type: [integer, "null"]
        minimum: 20
        default: null
        description: "frames every loop of fig_CL averages after its transient, the same for its noiseless and noisy loops (null: until the stopping rule of convergence, as the paper; a rule that stops at a quiet moment of the noise biases the noisy loops low)"
      science_samples:
        type: integer
        minimum: 2
        default: 16
        description: phase samples per subaperture of the science grid (residual variance, screen); a multiple of every sensor's pupil_samples
      fit_alias_runs: {type: integer, minimum: 2, default: 20, description: "noiseless NGS pyramid runs on independent screens (§3.1)"}
      convergence:
        type: object
        additionalProperties: false
        default: {}
        description: frames per loop, by convergence (lgswfs.loop.end_to_end.Convergence)
        properties:
          block: {type: integer, minimum: 2, default: 20, description: frames per block of the batch-means standard error}
          min_blocks: {type: integer, minimum: 3, default: 5}
          max_frames: {type: integer, minimum: 10, default: 1500}
          relative_tolerance: {type: number, exclusiveMinimum: 0, default: 0.01, description: standard error of the mean residual / mean}
          strehl_tolerance: {type: number, exclusiveMinimum: 0, default: 0.001, description: "… or its error on SR = exp(-mean)"}
          settle_optical_gain: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.3, description: "transient dropped: the settling time (1e-3) of a loop with gain × this optical gain"}
      noise_model:
        type: object
        additionalProperties: false
        default: {}
        description: "the noise model at the residual (noise_model: residual, lgswfs.loop.residual_model): the model's own screens and its fixed point, no loop"
        properties:
          screens: {type: integer, minimum: 1, default: 4, description: "von Kármán screens whose fitting residual (and its aliasing) the model's residual carries"}
          draws: {type: integer, minimum: 1, default: 4, description: "noise draws per screen in each iteration's residuals"}
          seed: {type: integer, minimum: 0, default: 2021, description: "the model's screens and draws (not the loops' seed: the model does not depend on them)"}
          tolerance: {type: number, exclusiveMinimum: 0, default: 0.01, description: "relative change of the noise and of every optical gain at which the fixed point stops"}
          max_iterations: {type: integer, minimum: 1, default: 20}
          gain_modes: {type: integer, minimum: 2, default: 12, description: "sensors without a fast gain model (the LGS pyramid): modes pushed and pulled about the residuals, geometrically spaced, the others interpolated"}
          gain_amplitude: {type: number, exclusiveMinimum: 0, default: 0.05, description: "their push-pull amplitude, rad RMS"}
          gain_residuals: {type: integer, minimum: 1, default: 4, description: "their residuals pushed about (spread over the screens)"}
  predictions:
    type: object
    additionalProperties: false
    default: {}
    description: "model SR curves and limiting magnitudes (fig_CL_<system>, §3.2)"
    properties:
      systems:
        type: object
        default: {}
        propertyNames: {$ref: "#/$defs/name"}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [shack_hartmann, pyramid, fit_alias_from]
          properties:
            shack_hartmann: {$ref: "#/$defs/name"}
            pyramid: {$ref: "#/$defs/name"}
            fit_alias_from: {$ref: "#/$defs/name", description: "closed_loop system whose noiseless NGS loops give sigma^2_fit+alias"}
      magnitude_range:
        type: array
        minItems: 3
        maxItems: 3
        items: {type: number}
        default: [3.0, 15.0, 0.05]
        description: "[first, last, step] of the magnitude grid of the curves"
      limiting_fractions:
        type: array
        minItems: 1
        uniqueItems: true
        items: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1}
        default: [0.5, 0.8]
        description: "limiting magnitude: where SR falls to each of these fractions of its noise-free value (the claims' verdicts use the first; the paper does not define it)"
      lgs_return_magnitudes: {type: array, minItems: 2, maxItems: 2, items: {type: number}, default: [7.0, 9.0], description: "expected LGS return, shaded (§3.2)"}
      noise_model:
        type: object
        additionalProperties: false
        default: {}
        description: "the noise model at the residual (issue 21) on a prediction system's own telescope and sensors: its fixed point per case on a coarse magnitude grid, the curves' noise interpolated between (the other settings: closed_loop.noise_model)"
        properties:
          systems: {type: array, uniqueItems: true, items: {$ref: "#/$defs/name"}, default: [], description: "prediction systems whose curves get the residual model (the variants' predictions keep the linear model)"}
          magnitude_step: {type: number, exclusiveMinimum: 0, default: 1.0, description: "the coarse grid: every magnitude_step of the curves' grid"}
          noise_range_rad2: {type: array, minItems: 2, maxItems: 2, items: {type: number, exclusiveMinimum: 0}, default: [0.02, 3.0], description: "the fixed point is solved where the linear model's noise lies in this range, rad²; outside it the residual model's ratio to the linear one is held at the nearest solved magnitude"}
          screens: {type: integer, minimum: 1, default: 1, description: "von Kármán screens (a 40 m pupil has ~5000 subapertures to average each slope's statistics over)"}
          draws: {type: integer, minimum: 1, default: 2, description: "noise draws per screen in each iteration's residuals"}
          cross_talk: {type: boolean, default: false, description: "the NGS pyramid's cross-talk between modes (an eigen-decomposition of the controlled modes' response per iteration: minutes at 5000 modes)"}
          ngs_gain_modes: {type: integer, minimum: 2, default: 64, description: "the NGS pyramid's convolutional optical gains computed for this many geometrically spaced controlled modes, interpolated in mode index (all 4000 at 40 m: ~70 s per iteration)"}
          variants: {enum: [baseline, own], default: baseline, description: "the variants' predictions (conclusions study): the baseline sensors' ratio residual / linear (baseline) or a noise model of each sensor a variant changes (own: ~5 min per SH and ~4 min per LGS pyramid at 40 m)"}
      loops:
        type: object
        additionalProperties: false
        default: {}
        description: "E2E loops on a prediction system's own telescope (opt-in target prediction_loops, not in all; issue 21): the prediction's noise models checked where they operate"
        properties:
          systems: {type: array, uniqueItems: true, items: {$ref: "#/$defs/name"}, default: [], description: "prediction systems whose telescope the loops run on"}
          cases:
            type: object
            additionalProperties: false
            minProperties: 1
            default: {pwfs_ngs: {magnitudes: [13.0, 13.5, 14.0, 14.5]}}
            description: "each sensor of the loops and how they run; the LGS pyramid is not offered (its frames at 40 m would be its local model's own)"
            properties:
              sh_lgs: {$ref: "#/$defs/prediction_loops_case"}
              pwfs_ngs: {$ref: "#/$defs/prediction_loops_case"}
  ltao:
    type: object
    additionalProperties: false
    default: {}
    description: "LGS around the pupil combined by GLS (§3.3, App. C): fig_GLSCentroidingVariance*, tab_SignalVariances; skipped when the designs are unset"
    properties:
      n_lgs: {type: integer, minimum: 1, maximum: 24, default: 6}
      shack_hartmann: {$ref: "#/$defs/name", description: SH design of each WFS}
      pyramid: {$ref: "#/$defs/name", description: pyramid design of each WFS}
      prediction: {$ref: "#/$defs/name", description: "predictions system giving the magnitudes, σ²_fit+alias and the limiting-magnitude rule of fig_CL_LTAO"}
      sub_electron_ron:
        type: array
        minItems: 1
        items: {type: number, minimum: 0, exclusiveMaximum: 1}
        default: [0.1, 0.2, 0.3, 0.4, 0.5]
        description: "RONs of the sub-electron pyramid LTAO system, e- (§3.3 'sub-electron')"
      ron_sweep_electrons:
        type: array
        minItems: 2
        items: {type: number, minimum: 0}
        default: [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 12.0]
  estimators:
    type: object
    additionalProperties: false
    default: {}
    description: >
      beyond the paper: each sensor with the LGS at its best linear estimator (matched filter,
      noise-weighted pyramid) and at the Cramér-Rao bound of its pixels
      (results/estimators/<system>.nc, fig_estimators_<system>)
    properties:
      systems:
        type: object
        default: {}
        propertyNames: {$ref: "#/$defs/name"}
        additionalProperties:
          type: object
          additionalProperties: false
          required: [shack_hartmann, matched_filter, pyramid, fit_alias_from]
          properties:
            shack_hartmann: {$ref: "#/$defs/name", description: "SH design with the (W)CoG"}
            matched_filter: {$ref: "#/$defs/name", description: "the same sensor with centroiding matched_filter; its design flux is also the weighted pyramid's"}
            pyramid: {$ref: "#/$defs/name"}
            fit_alias_from: {$ref: "#/$defs/name", description: "closed_loop system whose noiseless NGS loops give sigma^2_fit+alias"}
            n_lgs:
              type: integer
              minimum: 2
              maximum: 24
              description: >
                also the LTAO estimators of this many LGS around the pupil (ltao_*; the pyramid
                needs lgs_model local or local_corrected)
            loop:
              type: object
              additionalProperties: false
              required: [closed_loop, magnitudes]
              description: >
                end-to-end loops of the matched-filter SH (noiseless and at these magnitudes),
                with the screens, controller and convergence of a closed_loop system on the
                same telescope, against its model curve
              properties:
                closed_loop: {$ref: "#/$defs/name"}
                magnitudes: {type: array, minItems: 1, items: {type: number}}
      bound_magnitude_step:
        type: number
        exclusiveMinimum: 0
        default: 1.0
        description: >
          the Cramér-Rao bounds are computed every this many magnitudes over the predictions'
          range and at the design magnitude (one Fisher matrix each: ~10 s at 40 m) and
          interpolated
      linear_range_samples:
        type: integer
        minimum: 4
        default: 32
        description: tilts, geometrically spaced from 0.02″ to half the SH's field (at most linear_range_max_arcsec), at which the linear range is measured
      noise_model:
        type: object
        additionalProperties: false
        default: {}
        description: "NOT in the paper (issue 21): the estimators of these systems also with the residual noise model (one noise-model job per design: the WCoG's, the matched filter's, the pyramid's; shared with the predictions')"
        properties:
          systems:
            type: array
            default: []
            items: {$ref: "#/$defs/name"}
      linear_range_max_arcsec:
        type: number
        exclusiveMinimum: 0.02
        default: 6.0
        description: the largest tilt of the linear range (a range beyond it is reported as NaN, "> this")
  conclusions_study:
    type: object
    additionalProperties: false
    default: {}
    description: "how the two main conclusions (PWFS − SH at 40 m; LTAO SH − PWFS) move when one input of the ltao systems changes; each entry is one variant job (claims.csv, fig_conclusions_study)"
    properties:
      sodium_profiles:
        type: object
        default: {}
        description: "name → sodium profile replacing lgs.sodium_profile (both sensors)"
        additionalProperties: {$ref: "#/$defs/sodium_profile"}
      peak_fractions:
        type: array
        default: []
        description: "fractions of the column in the peak replacing lgs.sodium_profile.peak_fraction (a top_hat_peak; both sensors)"
        items: {type: number, minimum: 0, maximum: 1}
      peak_fwhms_km:
        type: array
        default: []
        description: "FWHMs (km) replacing lgs.sodium_profile.peak_fwhm_km (a top_hat_peak; both sensors)"
        items: {type: number, exclusiveMinimum: 0}
      weighting_fwhm_arcsec:
        type: array
        default: []
        description: "FWHMs (arcsec) replacing shack_hartmann.<ltao.shack_hartmann>.weighting.fwhm_arcsec (SH only)"
        items: {type: number, exclusiveMinimum: 0, maximum: 10}
  variants:
    type: object
    default: {}
    description: "name → a named override of this configuration (nested keys merged into it; a mapping with a different 'kind' replaces the one it overrides). Each variant's datasets are under results/variants/<name>/, made by the same rules; only the stages its override changes, and those downstream, run again. The conclusions study shows every variant."
    propertyNames: {$ref: "#/$defs/name"}
    additionalProperties: {type: object}
  loop:
    type: object
    additionalProperties: false
    default: {}
    properties:
      gain: {type: number, exclusiveMinimum: 0, maximum: 2, default: 0.3}
      delay_frames: {type: integer, minimum: 0, maximum: 10, default: 2}
      noise_propagation:
        description: "'transfer_function' (computed from gain and delay) or a fixed factor δ"
        default: transfer_function
        oneOf:
          - {const: transfer_function}
          - {type: number, exclusiveMinimum: 0}

$defs:
  prediction_loops_case:
    type: object
    additionalProperties: false
    required: [magnitudes]
    properties:
      magnitudes: {type: array, minItems: 2, items: {type: number}, description: "magnitudes of each screen's loops (on the curves' grid), besides the noiseless loop"}
      screens: {type: integer, minimum: 2, default: 5, description: "independent screens (1 … n of the system), one job each: the noise is a mean over them with its standard error"}
      settle_frames: {type: integer, minimum: 0, default: 150, description: "frames dropped after the start-up"}
      frames: {type: integer, minimum: 40, default: 300, description: "frames kept, the same for the noiseless loop and every magnitude (no stopping rule: a drift common to them cancels in their difference)"}
  name:
    type: string
    pattern: "^[A-Za-z0-9][A-Za-z0-9_]*$"
  magnitudes:
    type: array
    minItems: 1
    items: {type: number, minimum: -5, maximum: 30}
  pupil:
    type: object
    additionalProperties: false
    description: >
      the telescope's aperture (lgswfs.optics.aperture; absent: the circle of diameter_m with
      central_obstruction): circular (optional spiders) or a segmented telescope's, whose
      dimensions default to the published ones (metres, degrees); diameter_m must hold it
    required: [kind]
    properties:
      kind: {enum: [circular, elt, tmt, gmt]}
      spiders:
        type: object
        additionalProperties: false
        required: [count, width_m]
        description: "circular only: count vanes of width_m from the obstruction to the edge, the first at angle_deg, evenly spaced"
        properties:
          count: {type: integer, minimum: 1, maximum: 12}
          width_m: {type: number, exclusiveMinimum: 0}
          angle_deg: {type: number, default: 0.0}
      segment_size_m: {type: number, exclusiveMinimum: 0, description: "elt, tmt: a hexagonal segment's size corner to corner"}
      gap_m: {type: number, minimum: 0, description: "elt, tmt: gap between segments; gmt: between the central and off-axis mirrors"}
      spider_width_m: {type: number, exclusiveMinimum: 0, description: "elt, tmt: width of the six spiders"}
      inner_hole_m: {type: number, exclusiveMinimum: 0, description: "elt: flat-to-flat width of the central hexagon without segments"}
      outline_m: {type: number, exclusiveMinimum: 0, description: "elt, tmt: the diameter the rows of segments end at"}
      obstruction_m: {type: number, minimum: 0, description: "tmt: the secondary's central obstruction"}
      central_diameter_m: {type: number, exclusiveMinimum: 0, description: "gmt: the central mirror"}
      off_axis_diameter_m: {type: number, exclusiveMinimum: 0, description: "gmt: an off-axis mirror"}
      central_hole_m: {type: number, minimum: 0, description: "gmt: the central mirror's hole"}
      off_axis_tilt_deg: {type: number, minimum: 0, maximum: 45, description: "gmt: the off-axis mirrors' tilt"}
      truss_size_m: {type: number, minimum: 0, description: "gmt: circumdiameter of the secondary's truss triangle"}
  telescope:
    type: object
    additionalProperties: false
    required: [diameter_m, n_subapertures, n_modes]
    properties:
      diameter_m: {type: number, exclusiveMinimum: 0, maximum: 100}
      central_obstruction: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0.0}
      pupil: {$ref: "#/$defs/pupil"}
      n_subapertures:
        type: integer
        minimum: 2
        description: DM in Fried geometry, n_subapertures + 1 actuators across
      mechanical_coupling: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.35}
      valid_actuator_margin:
        type: number
        minimum: 0
        maximum: 3
        default: 0.3
        description: valid actuators lie within D/2 + margin * pitch
      n_modes:
        type: integer
        minimum: 4
        description: tip, tilt, focus and KL modes
      pixels_per_subaperture:
        type: integer
        minimum: 2
        maximum: 32
        default: 8
        description: pupil sampling of the modal basis
  sodium_profile:
    type: object
    required: [kind]
    properties:
      kind:
        enum: [top_hat_peak, top_hat, gaussian, multi_peak, file, tabulated]
        description: "a family member, a measured profile from a file (CSV or NetCDF, lgswfs.lgs.sodium_profile.read_profile: altitude in km, relative density; read at start-up into 'tabulated'), or a table given inline"
      n_altitudes: {type: integer, minimum: 3, default: 41}
    allOf:
      - if: {properties: {kind: {const: top_hat_peak}}}
        then:
          additionalProperties: false
          required: [bottom_km, top_km, peak_altitude_km, peak_fwhm_km, peak_fraction]
          properties:
            kind: true
            n_altitudes: true
            bottom_km: {type: number, exclusiveMinimum: 0}
            top_km: {type: number, exclusiveMinimum: 0}
            peak_altitude_km: {type: number, exclusiveMinimum: 0}
            peak_fwhm_km: {type: number, exclusiveMinimum: 0}
            peak_fraction: {type: number, minimum: 0, maximum: 1}
      - if: {properties: {kind: {const: top_hat}}}
        then:
          additionalProperties: false
          required: [bottom_km, top_km]
          properties:
            kind: true
            n_altitudes: true
            bottom_km: {type: number, exclusiveMinimum: 0}
            top_km: {type: number, exclusiveMinimum: 0}
      - if: {properties: {kind: {const: gaussian}}}
        then:
          additionalProperties: false
          required: [altitude_km, fwhm_km]
          properties:
            kind: true
            n_altitudes: true
            altitude_km: {type: number, exclusiveMinimum: 0}
            fwhm_km: {type: number, exclusiveMinimum: 0}
      - if: {properties: {kind: {const: file}}}
        then:
          additionalProperties: false
          required: [path]
          properties:
            kind: true
            n_altitudes: true
            path: {type: string, minLength: 1, description: "CSV or NetCDF file; relative to the working directory, else to the project directory"}
      - if: {properties: {kind: {const: tabulated}}}
        then:
          additionalProperties: false
          required: [altitudes_km, density]
          properties:
            kind: true
            n_altitudes: true
            altitudes_km: {type: array, minItems: 3, items: {type: number}}
            density: {type: array, minItems: 3, items: {type: number}}
            source: {type: string, description: "the file it was read from"}
      - if: {properties: {kind: {const: multi_peak}}}
        then:
          additionalProperties: false
          required: [altitudes_km, fwhms_km, weights]
          properties:
            kind: true
            n_altitudes: true
            altitudes_km: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}}
            fwhms_km: {type: array, minItems: 1, items: {type: number, exclusiveMinimum: 0}}
            weights: {type: array, minItems: 1, items: {type: number, minimum: 0}}
  lgs:
    type: object
    additionalProperties: false
    default: {}
    properties:
      zenith_angle_deg: {type: number, minimum: 0, maximum: 60, default: 0.0}
      magnitudes:
        $ref: "#/$defs/magnitudes"
        default: [5, 6, 7, 8, 9, 10, 11, 12, 13, 14]
      beam_fwhm_arcsec: {type: number, exclusiveMinimum: 0, maximum: 10, default: 1.0}
      return_inverse_square: {type: boolean, default: true}
      launch:
        type: object
        additionalProperties: false
        default: {}
        properties:
          position_angle_deg: {type: number, minimum: -360, maximum: 360, default: -90.0}
          radius_fraction:
            type: number
            minimum: 0
            maximum: 2
            default: 1.0
            description: launcher distance from the pupil centre in pupil radii (1 = side launch)
      sodium_profile:
        $ref: "#/$defs/sodium_profile"
        default: {kind: top_hat_peak, bottom_km: 80.0, top_km: 100.0, peak_altitude_km: 90.0,
                  peak_fwhm_km: 1.0, peak_fraction: 0.3, n_altitudes: 41}
  shack_hartmann:
    type: object
    additionalProperties: false
    required: [telescope, n_subapertures, pixel_scale_arcsec, fov_arcsec]
    properties:
      telescope: {$ref: "#/$defs/name"}
      n_subapertures: {type: integer, minimum: 1}
      pixel_scale_arcsec: {type: number, exclusiveMinimum: 0, maximum: 10}
      fov_arcsec: {type: number, exclusiveMinimum: 0, maximum: 120}
      centroiding:
        enum: [cog, wcog, matched_filter]
        default: wcog
        description: >
          centre of gravity, weighted centre of gravity (weighting), or the matched filter
          (matched_filter: the least-variance linear estimator of the tilt at a design flux,
          not in the paper)
      matched_filter:
        type: object
        additionalProperties: false
        default: {}
        description: the matched filter of centroiding matched_filter (Gilles & Ellerbroek 2006)
        properties:
          design_magnitude:
            type: number
            default: 10.0
            description: >
              LGS magnitude whose flux (photometry, detector RON) the filter is optimal for; at
              another flux its noise is M C(N) Mᵀ
          constrain_flux:
            type: boolean
            default: true
            description: no response to the spot's flux (M I0 = 0) as well as unit response to tilt
          derivative_arcsec:
            type: number
            exclusiveMinimum: 0
            maximum: 1
            default: 0.05
            description: half-step of the central differences of the image's tilt derivatives, arcsec
      pupil_samples:
        type: integer
        minimum: 2
        maximum: 256
        default: 16
        description: >
          pupil samples across a subaperture of the diffractive model; the PSF is computed over
          one period, pupil_samples λ/d, and its wings beyond are folded in (WCoG variances of a
          1″ spot in a 10″ field: 3 % low at 8, 0.6 % at 16)
      valid_subaperture_threshold:
        type: number
        exclusiveMinimum: 0
        maximum: 1
        default: 0.5
        description: >
          lit fraction of its area from which a subaperture is used; 0.999 keeps the fully lit
          ones only (the 40 m designs: the partly lit edge subapertures alias the fitting residual
          into the closed loop's low-order modes, docs/models.md)
      interaction_matrix:
        enum: [auto, push_pull, shift, geometric]
        default: auto
        description: >
          diffractive push-pull of every mode; the paper's shift shortcut (one actuator, shifted);
          geometric (mean gradient per subaperture, for a SH lattice that differs from the DM's);
          auto = push_pull up to 40 × 40, then shift, or geometric when the lattices differ or
          the pupil is not the disc (shift needs a translation-invariant pupil)
      push_amplitude_rad: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.05}
      n_modes:
        type: integer
        minimum: 4
        description: modes of the telescope's basis that this sensor reconstructs (default all)
      crop_warning_fraction:
        type: number
        minimum: 0
        maximum: 1
        default: 0.05
        description: warn when a subaperture loses more than this fraction of its light outside the field of view
      weighting:
        type: object
        additionalProperties: false
        default: {kind: image_gaussian, fwhm_arcsec: 1.0}
        required: [kind]
        properties:
          kind:
            enum: [image_gaussian, image, none]
            description: noiseless image ⊗ Gaussian, the noiseless image itself, or uniform (CoG)
          fwhm_arcsec: {type: number, exclusiveMinimum: 0}
  pyramid:
    type: object
    additionalProperties: false
    required: [telescope, n_subapertures]
    properties:
      telescope: {$ref: "#/$defs/name"}
      n_subapertures: {type: integer, minimum: 2}
      modulation_lambda_over_d: {type: number, minimum: 0, default: 4.0}
      n_modulation_points:
        description: "modulation points on the circle (NGS); auto: max(8, 4⌈πR⌉), converged to < 1e-4"
        default: auto
        oneOf:
          - {const: auto}
          - {type: integer, minimum: 4}
      padding:
        type: number
        minimum: 2
        default: 2.0
        description: "focal samples per λ/D of the diffractive model (NGS); 2: the four pupil images touch"
      pupil_samples:
        type: integer
        minimum: 1
        maximum: 32
        default: 4
        description: "phase samples across a pupil pixel (local model: for the mean gradient)"
      valid_pixel_threshold: {type: number, exclusiveMinimum: 0, maximum: 1, default: 0.5}
      diffractive:
        type: object
        additionalProperties: false
        default: {}
        description: "the exact diffractive pyramid with the LGS (lgswfs.pyramid.extended_source)"
        properties:
          min_pupil_samples:
            type: integer
            minimum: 2
            default: 8
            description: "fewest pupil samples per detector pixel (more are taken when the source needs them: its farthest light must fit in the focal field)"
          coherence_tolerance:
            type: number
            exclusiveMinimum: 0
            exclusiveMaximum: 1
            default: 1.0e-4
            description: "smallest beam coherence factor C(Δ) kept in the mutual-intensity sum (1e-4: |Δ| ≤ 0.195 m for a 1″ beam; frames converged to 1e-5 of their peak)"
      estimator:
        enum: [least_squares, weighted]
        default: least_squares
        description: >
          modes from the reduced intensities: least squares D⁺ (the paper), or least squares
          weighted by the pixels' noise at a design flux, (DᵀC⁻¹D)⁻¹DᵀC⁻¹ (not in the paper; its
          noise at another flux is R C(N) Rᵀ). Sensitivities, predictions and the E2E loops'
          reconstructor follow; the LTAO stage needs least_squares (its weighted counterpart is in
          results/estimators)
      weighted:
        type: object
        additionalProperties: false
        default: {}
        properties:
          design_magnitude:
            type: number
            default: 10.0
            description: guide-star magnitude whose pixel noise (photometry, detector RON) weights estimator weighted
      lgs_model:
        enum: [local, local_corrected, diffractive]
        default: local_corrected
        description: "model of the pyramid with the LGS: the exact diffractive model (lgswfs.pyramid.extended_source; fits up to 8 m), the local geometric model corrected by the exact/local ratio measured in studies.pwfs_source_size (lgswfs.pyramid.correction), or the local model as it is (over-estimates the sensitivities: fig_pwfs_source_size)"
