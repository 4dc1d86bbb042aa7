# lgswfs example — the Giant Magellan Telescope (25.4 m, seven 8.4 m mirrors) with a GMT-LTAO-like
# LGS Shack-Hartmann, against a pyramid with the same sampling.
#
#   snakemake --cores 2 --configfile config/examples/gmt_25m.yaml results/figures/fig_CL_gmt.png
#
# A --configfile replaces config/config.yaml entirely: every section this example needs is here,
# unset keys take the schema defaults (the paper's values). Units are in the key names.
#
# The GMT's LGS wavefront sensors have no public parameter set that this example could cite (no
# subaperture count, pixel scale or field was found in public sources): every WFS number below
# is an ASSUMPTION, chosen like the ELT's and TMT's examples (a pitch between their 0.5 and
# 0.57 m, 1″ pixels, 10 × 10 pixels). Change them to your design; the pupil, the asterism and the
# mirrors are the GMT's.
#
# Sources (cited next to each number below):
#   [OAD]    GMTO, "Observatory Architecture Document" GMT-REQ-03215 Rev. F: the seven mirrors,
#            the secondary's truss (the pupil lgswfs.optics.aperture.gmt builds, checked pixel by
#            pixel against HCIPy's make_gmt_aperture).
#   [CoDR]   GMT Conceptual Design Report (2008), ch. 9 "Adaptive optics": LTAO with six laser
#            beacons at 35″ radius.
#   [BOU14]  Bouchez et al. 2014, "The Giant Magellan Telescope adaptive optics program",
#            Proc. SPIE 9148: LTAO with 6 lasers and one off-axis NGS; the segmented adaptive
#            secondary is the DM.
#   [vDAM]   van Dam, McLeod & Bouchez, "Measuring segment piston with a dispersed fringe sensor
#            on the GMT": seven 8.365 m segments 0.345 m apart; segment piston is measured by a
#            separate phasing sensor on off-axis NGS, not by the LGS.
#   [PAPER]  Oyarzún et al. 2024 (reference/paper.tex), Table 1 (loop, photometry, atmosphere).
#
# The pupil is the GMT's (telescopes.gmt.pupil, lgswfs.optics.aperture.gmt): seven mirrors (the
# six off-axis ones seen tilted, as ellipses), the central one's 3.5 m hole and the secondary's
# truss, on every model (modes, DM, SH, both pyramids, photometry). Its mirrors reach 25.42 m
# across, so the grid is 60 × 0.425 m = 25.5 m. The loop telescopes gmt_8m and gmt_4m
# (σ²_fit+alias, the pyramid's LGS correction) keep circles of the same pitch.
#
# Segment pistons: the DM is one continuous Fried lattice over the whole pupil, so its KL modes
# on the real pupil carry no independent piston per mirror; differential piston between the
# mirrors is left to the phasing sensor [vDAM], as the GMT plans. Subapertures that straddle a
# 0.345 m gap see its two sides and get their lit share of the light and their own spot.
#
# Two designs per sensor: the paper's estimators (WCoG; least squares) in system `gmt`, and the
# best linear ones in `gmt_best` (the matched filter, the noise-weighted pyramid), both designed
# at the nominal return.
#
# What this example cannot represent (see docs/own-telescope.md, "What the configuration
# cannot represent"):
#   - the segmented adaptive secondary's own actuator layout (672 per segment) and its segment
#     edges: the DM is the square Fried lattice matched to the SH;
#   - the LGS at 35″ off axis [CoDR]: one LGS per WFS on axis; the LTAO section combines six
#     launchers around the pupil (the paper's §3.3 GLS model);
#   - the launch geometry (no public source found here): ASSUMPTION, a centre launch behind the
#     secondary (radius_fraction 0, inside the central mirror's hole), as TMT's.

seed: 20240601                      # ASSUMPTION: any fixed seed

wavelength_sensing_m: 5.89e-7       # sodium D2 line

photometry:
  zero_point_photons_per_s_per_m2: 8.96e+9   # [PAPER] Table 1 (Na band)
  throughput: 1.0                   # ASSUMPTION: magnitudes count detected photons, as in [PAPER]
  frame_rate_hz: 500.0              # [PAPER] Table 1 (no public GMT LGS WFS frame rate found)

detector:
  ron_electrons: 3.0                # ASSUMPTION: as the ELT and TMT examples' LGS WFS detectors, for both sensors

# atmosphere: the schema defaults, [PAPER] Table 1 (ASSUMPTION: Las Campanas' own r0 and L0 are not set here)

telescopes:
  gmt:
    diameter_m: 25.5                # the grid that holds the GMT's pupil (its mirrors reach 25.42 m [OAD]): 60 × 0.425 m
    pupil: {kind: gmt}              # seven mirrors, the central hole and the truss (lgswfs.optics.aperture.gmt); central_obstruction stays 0 (the pupil's own)
    n_subapertures: 60              # ASSUMPTION: 0.425 m pitch, between TMT's 0.5 m and the ELT's 0.566 m; Fried geometry
    mechanical_coupling: 0.35       # ASSUMPTION: as [PAPER]'s config
    valid_actuator_margin: 0.3      # ASSUMPTION: as [PAPER]'s config
    n_modes: 2000                   # ASSUMPTION: 2000 of the 2148 valid actuators (0.93; the paper config's 40 m keeps 0.78)
    pixels_per_subaperture: 4       # ASSUMPTION: as the paper config's 40 m
  gmt_8m:                           # NOT the GMT: 20 GMT subapertures (0.425 m, 8.5 m), for the noiseless NGS
    diameter_m: 8.5                 # loops that give σ²_fit+alias (same pitch and r0) and for the exact-vs-local
    n_subapertures: 20              # pyramid study
    n_modes: 300                    # about the paper config's 8 m ratio (200 modes on 16 × 16) at 20 × 20
    pixels_per_subaperture: 8
  gmt_4m:                           # NOT the GMT: the transfer test of the pyramid correction (4.25 m, 10 subapertures)
    diameter_m: 4.25
    n_subapertures: 10
    n_modes: 75
    pixels_per_subaperture: 8

lgs:
  zenith_angle_deg: 0.0             # [PAPER] Table 1
  beam_fwhm_arcsec: 1.0             # ASSUMPTION: [PAPER] §1's 1″ spot in the sodium layer
  return_inverse_square: true
  launch:                           # ASSUMPTION: centre launch behind the secondary (no public source found here)
    position_angle_deg: -90.0       # irrelevant at radius 0
    radius_fraction: 0.0            # launcher on the axis, inside the central mirror's hole
  sodium_profile:                   # ASSUMPTION: [PAPER]'s stand-in (no public Las Campanas profile is given as parameters)
    kind: top_hat_peak
    bottom_km: 80.0
    top_km: 100.0
    peak_altitude_km: 90.0
    peak_fwhm_km: 1.0
    peak_fraction: 0.3
    n_altitudes: 41

shack_hartmann:
  gmt:
    telescope: gmt
    n_subapertures: 60              # ASSUMPTION: as the telescope's lattice
    pixel_scale_arcsec: 1.0         # ASSUMPTION: as TMT's example (spots up to ~6″ long at the pupil's edge with a centre launch)
    fov_arcsec: 10.0                # ASSUMPTION: 10 × 10 pixels, as TMT's example
    centroiding: wcog               # the paper's estimator
    weighting: {kind: image_gaussian, fwhm_arcsec: 0.5}   # ASSUMPTION: [PAPER] §3.2's 40 m prediction weighting
  gmt_mf:                           # the same sensor with the matched filter
    telescope: gmt
    n_subapertures: 60
    pixel_scale_arcsec: 1.0
    fov_arcsec: 10.0
    centroiding: matched_filter
    matched_filter: {design_magnitude: 9.95}   # ASSUMPTION: designed at the nominal return (lgs_return_magnitudes)
  gmt_8m:                           # the same sensor on the loop telescope
    telescope: gmt_8m
    n_subapertures: 20
    pixel_scale_arcsec: 1.0
    fov_arcsec: 10.0
    weighting: {kind: image_gaussian, fwhm_arcsec: 0.5}

pyramid:
  gmt:
    telescope: gmt
    n_subapertures: 60              # ASSUMPTION: the SH's sampling ([PAPER] §2.3 compares equal numbers of subapertures)
    modulation_lambda_over_d: 4.0   # [PAPER] Table 1 (NGS reference curve)
    lgs_model: local_corrected      # the local model × the correction measured on gmt_8m
  gmt_weighted:                     # the same pyramid with the noise-weighted least squares, designed at the nominal return
    telescope: gmt
    n_subapertures: 60
    modulation_lambda_over_d: 4.0
    lgs_model: local_corrected
    estimator: weighted
    weighted: {design_magnitude: 9.95}   # ASSUMPTION: as gmt_mf
  gmt_8m:
    telescope: gmt_8m
    n_subapertures: 20
    modulation_lambda_over_d: 4.0
    lgs_model: local                # the study computes the exact model itself; TRIMMED: `diffractive` here would add the exact 3D-LGS loops to a full run
  gmt_4m:
    telescope: gmt_4m
    n_subapertures: 10
    lgs_model: local

studies:
  pwfs_source_size:                 # exact vs local pyramid on 0.425 m pupil pixels, with THIS config's LGS
    pyramid: gmt_8m
    transfer_from: gmt_4m
    fwhm_arcsec: [1.0]              # TRIMMED: the correction is fitted on the configured LGS only
  pwfs_lgs_convergence:             # TRIMMED as in config/quick.yaml (a model validation, independent of this telescope)
    sizes_lambda_over_d: [2, 3]
    n_kl: 2
  single_spot:                      # TRIMMED as in config/quick.yaml (App. A, independent of this telescope)
    n_draws: 5000
    fov_lambda_over_d: [3, 6, 12, 20]
    fwhm_arcsec: [0.3, 0.8, 1.6, 3.0]

closed_loop:                        # only for σ²_fit+alias (rule fit_alias)
  systems:
    gmt_8m: {shack_hartmann: gmt_8m, pyramid: gmt_8m}
  fit_alias_runs: 20                # [PAPER] §3.1

predictions:
  systems:
    gmt: {shack_hartmann: gmt, pyramid: gmt, fit_alias_from: gmt_8m}
    gmt_best: {shack_hartmann: gmt_mf, pyramid: gmt_weighted, fit_alias_from: gmt_8m}   # each sensor at its best linear estimator
  magnitude_range: [3.0, 17.0, 0.05]   # ASSUMPTION: the schema default stops at 15, short of the NGS pyramid's photon-only limit
  limiting_fractions: [0.5, 0.8]
  lgs_return_magnitudes: [9.95, 10.9]   # ASSUMPTION: the ELT example's nominal and derated returns (the same photons per m²): 340 and 140 detected photons per 0.425 m subaperture per frame at 500 Hz with the zero point above

estimators:                         # the best linear estimators with 6 LGS too (the LTAO row at the best estimators),
  systems:                          # and the Cramér-Rao bounds of the pixels (results/estimators/gmt.nc, fig_estimators_gmt)
    gmt: {shack_hartmann: gmt, matched_filter: gmt_mf, pyramid: gmt, fit_alias_from: gmt_8m, n_lgs: 6}   # the matched filter's design magnitude is also the weighted pyramid's

ltao:
  n_lgs: 6                          # [CoDR], [BOU14]: six laser beacons
  shack_hartmann: gmt
  pyramid: gmt
  prediction: gmt
  sub_electron_ron: [0.1, 0.2, 0.3, 0.4, 0.5]   # "sub-electron RON" (§3.3) swept over its range, e⁻

loop:
  gain: 0.3                         # ASSUMPTION: [PAPER] Table 1 (δ scales both sensors alike)
  delay_frames: 2                   # ASSUMPTION: [PAPER] Table 1
  noise_propagation: transfer_function
