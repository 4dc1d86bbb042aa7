# lgswfs example — ESO ELT ("39 m") with a MORFEO-like LGS Shack-Hartmann, against a pyramid
# with the same sampling: does the paper's answer hold for the ELT's own numbers?
#
#   snakemake --cores 2 --configfile config/examples/elt_39m.yaml results/figures/fig_CL_elt.png
#
# A --configfile replaces config/config.yaml entirely: every section this example needs is here,
# unset keys take the schema defaults (the paper's values). Units are in the key names.
#
# Sources (cited next to each number below):
#   [ESO-D]  ESO, "E-ELT telescope design" (public web page, eso.org/sci/facilities/eelt/telescope/design):
#            39 m primary, 11.1 m central obstruction.
#   [TIPTOP] Neichel et al. 2020, "TIPTOP: a new tool to efficiently predict your favorite AO PSF",
#            Proc. SPIE 11448 — its public parameter file of MORFEO (perfTest/MORFEO.ini of the
#            TIPTOP repository): TelescopeDiameter 38.5 m, ObscurationRatio 0.28, LGS WFS
#            NumberLenslets 68, PixelScale 1200 mas, FieldOfView 14 (pixels per subaperture),
#            SigmaRON 3.0 e-, SensorFrameRate_HO 500 Hz, nominal LGS return 600 photons per
#            subaperture and frame (250 after a truncation derating), seeing 0.65″ at 500 nm, L0 25 m.
#   [PAT18]  Patti et al. 2018, "Prototype of a laser guide star wavefront sensor for the
#            Extremely Large Telescope" (arXiv:1804.07126): six sodium LGS on the ELT, launched
#            from the edge of the telescope aperture.
#   [BAR21]  Bardou et al. 2021, "ELT-scale elongated LGS wavefront sensing: on-sky results",
#            A&A 649, A158: ELT elongation up to ~20″, reproduced on the WHT with a launcher 40 m
#            away from the pupil (the ELT's largest launcher-to-subaperture distance).
#   [AGA23]  Agapito et al. 2023, "NGSs acquisition in MORFEO" (arXiv:2310.08181): MORFEO uses
#            6 LGS.
#   [PAPER]  Oyarzún et al. 2024 (reference/paper.tex): §2.3 HARMONI LGS SH, 68 × 68, 1.15″/pixel;
#            Table 1 (loop, photometry conventions).
#
# The pupil is the ELT's (telescopes.elt.pupil, lgswfs.optics.aperture.elt): 798 hexagonal
# segments of 1.45 m corner to corner with 4 mm gaps around a 9.41 m hexagonal hole (whose
# circumscribed 10.9 m is the 0.28 obstruction of [ESO-D, TIPTOP]) and six 0.4 m spiders, on
# every model (modes, DM, SH, both pyramids, photometry). Its segments reach 40.18 m corner to
# corner, so the grid is 71 × 0.566 m = 40.2 m (the MORFEO SH's 68 × 68 across 38.5 m [TIPTOP]
# at the same pitch). The loop telescopes elt_8m and elt_4m (σ²_fit+alias, the pyramid's LGS
# correction) keep circles of the same pitch.
#
# Two designs per sensor: the paper's estimators (WCoG; least squares) in system `elt`, and the
# best linear ones in `elt_best` (the matched filter, the noise-weighted pyramid), both designed
# at the nominal return.
#
# What this example cannot represent (limitations of the config and pupil model, see
# docs/own-telescope.md, "What the configuration cannot represent"):
#   - the DM is a square Fried lattice matched to the SH (telescopes.elt.n_subapertures), not
#     M4's own actuator layout;
#   - one LGS per WFS, on axis: the LTAO section combines 6 launchers around the pupil (the
#     paper's §3.3 model), not 6 LGS at 45″ off axis.

seed: 20240601                      # ASSUMPTION: any fixed seed (the paper's config uses this one)

wavelength_sensing_m: 5.89e-7       # sodium D2 line (LGS and, as in [PAPER] Table 1, the NGS)

photometry:
  zero_point_photons_per_s_per_m2: 8.96e+9   # [PAPER] Table 1 (Na band); magnitudes are on this scale
  throughput: 1.0                   # ASSUMPTION: magnitudes count detected photons, as in [PAPER]; the return magnitudes below are computed from detected photons
  frame_rate_hz: 500.0              # [TIPTOP] SensorFrameRate_HO = 500 Hz

detector:
  ron_electrons: 3.0                # [TIPTOP] SigmaRON = 3.0 e- (LGS WFS detector); ASSUMPTION: the pyramid's detector has the same RON (the comparison changes the sensor, not the detector)

atmosphere:
  r0_m: 0.155                       # [TIPTOP] median seeing 0.65″ at 500 nm: r0 = 0.98 λ / seeing = 0.155 m
  r0_wavelength_m: 5.0e-7           # [TIPTOP] seeing given at 500 nm
  L0_m: 25.0                        # [TIPTOP] L0 = 25 m

telescopes:
  elt:
    diameter_m: 40.198529           # the grid that holds the ELT's pupil (its segments reach 40.18 m): 71 × the 0.566 m pitch of [TIPTOP]'s 68 × 68 over 38.5 m
    pupil: {kind: elt}              # 798 segments, the 9.41 m hexagonal hole, six 0.4 m spiders (lgswfs.optics.aperture.elt); central_obstruction stays 0 (the pupil's own)
    n_subapertures: 71              # DM at the SH's 0.566 m pitch ([TIPTOP]), Fried geometry, 72 × 72 actuators, 3508 valid on the ELT pupil (the modes log); ASSUMPTION: M4's own actuator layout ("up to 8000 actuators" [ESO-D]) is not modelled
    mechanical_coupling: 0.35       # ASSUMPTION: as [PAPER]'s config (OOMAO/OOPAO default)
    valid_actuator_margin: 0.3      # ASSUMPTION: as [PAPER]'s config
    n_modes: 2755                   # ASSUMPTION: the paper config's 40 m ratio (4000 modes / 5097 actuators) × 3508 valid actuators (2753; 2755 was set on the circular version's 3511)
    pixels_per_subaperture: 4       # ASSUMPTION: as the paper config's 40 m (the basis in minutes)
  elt_8m:                           # NOT the ELT: 14 ELT subapertures (0.566 m pitch, 7.93 m), for the
    diameter_m: 7.9265              # noiseless NGS loops that give σ²_fit+alias (same pitch and r0 as the
    n_subapertures: 14              # ELT: [PAPER] §3.2 takes the 40 m value from 16 m loops the same way)
    n_modes: 160                    # and for the exact-vs-local pyramid study; 160 of 177 valid actuators (the 8 m ratio of [PAPER]'s config)
    pixels_per_subaperture: 8       # as the paper config's 8 m
  elt_4m:                           # NOT the ELT: 8 ELT subapertures (4.53 m), on which the pyramid study
    diameter_m: 4.5294              # measures the local model's correction a second time, to test its
    n_subapertures: 8               # transfer to a larger pupil with the same pupil pixel
    n_modes: 50                     # 50 of 61 valid actuators, as the paper config's 4 m
    pixels_per_subaperture: 8

ngs:
  zenith_angle_deg: 0.0             # [PAPER] Table 1 (the ELT's pyramid reference curve)

lgs:
  zenith_angle_deg: 0.0             # [PAPER] Table 1; ASSUMPTION: zenith ([TIPTOP]'s MORFEO case is at 30°)
  beam_fwhm_arcsec: 1.0             # ASSUMPTION: [PAPER] §1's 1″ spot in the sodium layer ([TIPTOP]'s 2.5″ "SpotFWHM" includes the up- and down-link seeing, which the pipeline does not model)
  return_inverse_square: true       # as [PAPER]'s config
  launch:                           # side launch [PAT18]
    position_angle_deg: -90.0       # ASSUMPTION: first launcher on −y (elongation along y), as [PAPER]'s config; the LTAO section spreads 6 evenly from here
    radius_fraction: 1.0324         # ASSUMPTION (derived): [BAR21] reproduces the ELT with a 40 m launcher-to-subaperture baseline, i.e. a launcher 40 − 19.25 = 20.75 m off axis = 1.0324 radii of the 40.2 m grid (outside the segments)
  sodium_profile:                   # ASSUMPTION: [PAPER]'s stand-in (no single public Armazones profile); change it here, it matters
    kind: top_hat_peak
    bottom_km: 80.0
    top_km: 100.0
    peak_altitude_km: 90.0
    peak_fwhm_km: 1.0
    peak_fraction: 0.3
    n_altitudes: 41

shack_hartmann:
  elt:                              # the MORFEO LGS WFS [TIPTOP] (HARMONI's is 68 × 68 at 1.15″ [PAPER] §2.3)
    telescope: elt
    n_subapertures: 71              # [TIPTOP] NumberLenslets = 68 across 38.5 m ([PAPER] §2.3: HARMONI's too): the same 0.566 m subapertures over the 40.2 m grid
    pixel_scale_arcsec: 1.2         # [TIPTOP] PixelScale = 1200 mas
    fov_arcsec: 16.8                # [TIPTOP] FieldOfView = 14 pixels × 1.2″; the far subapertures' spots reach 20″ [BAR21]: 266 of the 3298 valid subapertures lose more than 5 % of their light (worst 13.0 %, the sh_spots log)
    n_modes: 2755                   # all of the telescope's modes
    centroiding: wcog               # [TIPTOP] Algorithm = 'wcog'
    weighting: {kind: image_gaussian, fwhm_arcsec: 0.5}   # ASSUMPTION: [PAPER] §3.2's weighting for the 40 m prediction (noiseless image ⊗ 0.5″)
  elt_mf:                           # the same sensor with the matched filter
    telescope: elt
    n_subapertures: 71
    pixel_scale_arcsec: 1.2
    fov_arcsec: 16.8
    n_modes: 2755
    centroiding: matched_filter
    matched_filter: {design_magnitude: 9.95}   # ASSUMPTION: designed at the nominal return (lgs_return_magnitudes)
  elt_8m:                           # the same sensor on the loop telescope (fit + aliasing; the SH loops run only under `snakemake` without target)
    telescope: elt_8m
    n_subapertures: 14
    pixel_scale_arcsec: 1.2
    fov_arcsec: 16.8
    weighting: {kind: image_gaussian, fwhm_arcsec: 0.5}

pyramid:
  elt:
    telescope: elt
    n_subapertures: 71              # ASSUMPTION: the SH's sampling ([PAPER] §2.3 compares equal numbers of subapertures); no LGS pyramid is planned for the ELT
    modulation_lambda_over_d: 4.0   # [PAPER] Table 1 (NGS reference curve)
    lgs_model: local_corrected      # the local model × the correction measured on elt_8m (studies.pwfs_source_size), as [PAPER]'s config at 40 m
  elt_weighted:                     # the same pyramid with the noise-weighted least squares, designed at the nominal return
    telescope: elt
    n_subapertures: 71
    modulation_lambda_over_d: 4.0
    lgs_model: local_corrected
    estimator: weighted
    weighted: {design_magnitude: 9.95}   # ASSUMPTION: as elt_mf
  elt_8m:                           # loop telescope and the exact-vs-local study design
    telescope: elt_8m
    n_subapertures: 14
    modulation_lambda_over_d: 4.0
    lgs_model: local                # the study computes the exact model itself; TRIMMED: `diffractive` here would add the exact 3D-LGS loops (~1 s per frame) to a full run
  elt_4m:
    telescope: elt_4m
    n_subapertures: 8
    lgs_model: local

studies:
  pwfs_source_size:                 # the exact pyramid model against the local one, on the ELT's 0.566 m pupil pixel
    pyramid: elt_8m
    transfer_from: elt_4m
    fwhm_arcsec: [1.0]              # TRIMMED from [PAPER]'s config (0.1–1″): the correction the ELT pyramid uses is fitted on the configured LGS only; one round source is kept for the figure
  pwfs_lgs_convergence:             # the paper's 2 m validation of the local model (independent of this telescope): TRIMMED as in config/quick.yaml
    sizes_lambda_over_d: [2, 3]
    n_kl: 2
  single_spot:                      # App. A validation (independent of this telescope): TRIMMED as in config/quick.yaml
    n_draws: 5000
    fov_lambda_over_d: [3, 6, 12, 20]
    fwhm_arcsec: [0.3, 0.8, 1.6, 3.0]
  # lgs_centroiding and open_loop (App. A, §2.2) are left unset: skipped

closed_loop:                        # only for σ²_fit+alias (rule fit_alias: 20 noiseless NGS pyramid loops)
  systems:
    elt_8m: {shack_hartmann: elt_8m, pyramid: elt_8m}
  fit_alias_runs: 20                # [PAPER] §3.1

predictions:                        # fig_CL_elt: the model curves (§3.2)
  systems:
    elt: {shack_hartmann: elt, pyramid: elt, fit_alias_from: elt_8m}
    elt_best: {shack_hartmann: elt_mf, pyramid: elt_weighted, fit_alias_from: elt_8m}   # each sensor at its best linear estimator
  magnitude_range: [3.0, 17.0, 0.05]   # ASSUMPTION: the schema default stops at 15, short of the NGS pyramid's photon-only limit
  limiting_fractions: [0.5, 0.8]    # ASSUMPTION (the paper does not define it): SR at 0.5 (the verdicts) and 0.8 of its noise-free value
  lgs_return_magnitudes: [9.95, 10.9]   # [TIPTOP]: 600 (nominal) and 250 (derated) detected photons per 0.566 m subaperture per frame at 500 Hz, with the zero point above

estimators:                         # the best linear estimators with 6 LGS too (the LTAO row at the best estimators),
  systems:                          # and the Cramér-Rao bounds of the pixels (results/estimators/elt.nc, fig_estimators_elt)
    elt: {shack_hartmann: elt, matched_filter: elt_mf, pyramid: elt, fit_alias_from: elt_8m, n_lgs: 6}   # the matched filter's design magnitude is also the weighted pyramid's

ltao:                               # §3.3, App. C: 6 launchers around the pupil combined by GLS (fig_CL_LTAO, tab_SignalVariances)
  n_lgs: 6                          # [PAT18], [AGA23]: six LGS
  shack_hartmann: elt
  pyramid: elt
  prediction: elt
  sub_electron_ron: [0.1, 0.2, 0.3, 0.4, 0.5]   # "sub-electron RON" (§3.3) swept over its range, e⁻

# conclusions_study: left empty (no variants): each variant reruns the whole ELT chain

loop:
  gain: 0.3                         # ASSUMPTION: [PAPER] Table 1; δ scales both sensors' noise alike, so the SH/PWFS comparison does not depend on it
  delay_frames: 2                   # ASSUMPTION: [PAPER] Table 1 ([TIPTOP]'s MORFEO RTC: gain 0.25, 3 frames)
  noise_propagation: transfer_function
