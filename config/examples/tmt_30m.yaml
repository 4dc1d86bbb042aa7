# lgswfs example — a 30 m telescope with TMT NFIRAOS-like LGS wavefront sensing: a 60 × 60 LGS
# Shack-Hartmann fed by a CENTER-launched LGS, against a pyramid with the same sampling.
#
#   snakemake --cores 2 --configfile config/examples/tmt_30m.yaml results/figures/fig_CL_tmt.png
#
# A --configfile replaces config/config.yaml entirely: every section this example needs is here,
# unset keys take the schema defaults (the paper's values). Units are in the key names.
#
# Center launch: the laser launch telescope sits behind the secondary mirror [ELL08], on the
# telescope axis. The config represents it with lgs.launch.radius_fraction = 0 (launcher at the
# pupil centre; position_angle_deg is then irrelevant): every subaperture sees its spot elongated
# radially, by |r| Δh / h² (at most 7.5″ on the outermost subapertures for the 20 km stand-in layer,
# against ≈ 20″ for a side launch on 40 m). In the LTAO section all 6 launchers coincide, so the
# 6 WFS see the same elongation pattern (no elongation diversity for GLS to exploit).
#
# Sources (cited next to each number below):
#   [TMT-W]  TMT International Observatory, "Facility Adaptive Optics (NFIRAOS)" (public web page,
#            tmt.org/page/instruments-adaptive-optics): order 60 × 60 LGS MCAO, two order 60 × 60
#            DMs, 6 laser guide stars.
#   [ELL08]  Ellerbroek et al. 2008, "Progress towards developing the TMT adaptive optical systems
#            and their components", Proc. SPIE 7015: order 60 × 60 NFIRAOS, six LGS WFS, a laser
#            launch telescope located behind the TMT secondary mirror.
#   [ELL10]  Ellerbroek et al. 2010, "First light adaptive optics systems and components for the
#            Thirty Meter Telescope", Proc. SPIE 7736, 773604.
#   [ADK]    Adkins, Boyer, Ellerbroek & Leach, "Laser guide star optimized wavefront sensor system
#            for the Thirty Meter Telescope", Proc. SPIE (year not checked): the polar-coordinate
#            CCD of the six LGS WFS, and one camera for NFIRAOS's natural guide star pyramid WFS.
#   [MAOS]   Wang & Ellerbroek 2012, "Computer simulations and real-time control of ELT AO systems
#            using graphical processing units", Proc. SPIE 8447 — MAOS, TMT's AO simulator, whose
#            public NFIRAOS configuration (config/maos/ of its repository) gives:
#              aper_tmt.conf       aper.d = 30 m, aper.din = 3.6 m;
#              atm_mk13n50p.conf   Mauna Kea 13N median: r0 = 0.186 m (500 nm, zenith), L0 = 30 m;
#              llt_CL.conf         center launch, llt.ox = llt.oy = 0;
#              nfiraos_lgs.conf    LGS WFS pixtheta 1″, pixpsa 10 (10 × 10 pixels), rne 3 e-,
#                                  siglev 614 photons per subaperture and frame at sim.dt = 1/600 s,
#                                  dsa 0.4 m subapertures (on the 0.5 m DM, dm.dx = 0.5);
#              wfs_lgs_ttf_tt.conf the earlier baseline: 0.5″ polar pixels (6 × 16), siglev 900 at
#                                  800 Hz on 0.5 m subapertures, constrained matched filter.
#   [PAPER]  Oyarzún et al. 2024 (reference/paper.tex), Table 1 (loop, photometry conventions).
#
# The pupil is TMT's (telescopes.tmt.pupil, lgswfs.optics.aperture.tmt): 492 hexagonal segments
# of 1.44 m with 2.5 mm gaps, a 3.64 m central obstruction ([MAOS] aper_tmt.conf: aper.din
# 3.6 m) and six 0.22 m spiders, on every model (modes, DM, SH, both pyramids, photometry). The
# center launch sits behind the obstruction. The loop telescope tmt_8m (σ²_fit+alias, the
# pyramid's LGS correction) keeps a circle of the same pitch.
#
# Two designs per sensor: the paper's estimators (WCoG; least squares) in system `tmt`, and the
# best linear ones in `tmt_best` (NFIRAOS's matched filter [MAOS], the noise-weighted pyramid),
# both designed at the nominal return.
#
# What this example cannot represent (see docs/own-telescope.md, "What the
# configuration cannot represent"):
#   - the polar-coordinate CCD ([ADK]; 6 × 16 pixels along each spot's elongation [MAOS]): a SH
#     design has one square field of square pixels for every subaperture (pixel_scale_arcsec,
#     fov_arcsec); this example takes the newer 10 × 10 pixels of 1″ [MAOS nfiraos_lgs.conf];
#   - MCAO: one DM, the LGS on axis; the LTAO section is the paper's §3.3 GLS model.

seed: 20240601                      # ASSUMPTION: any fixed seed

wavelength_sensing_m: 5.89e-7       # sodium D2 line

photometry:
  zero_point_photons_per_s_per_m2: 8.96e+9   # [PAPER] Table 1 (Na band)
  throughput: 1.0                   # ASSUMPTION: magnitudes count detected photons, as in [PAPER]
  frame_rate_hz: 600.0              # [MAOS] nfiraos_lgs.conf sim.dt = 1/600 s (800 Hz in the earlier baseline)

detector:
  ron_electrons: 3.0                # [MAOS] nfiraos_lgs.conf powfs.rne = 3 e- (LGS WFS); ASSUMPTION: the same for the pyramid (the NGS PWFS uses the same camera family [ADK])

atmosphere:
  r0_m: 0.186                       # [MAOS] atm_mk13n50p.conf (Mauna Kea 13N median, TMT site testing)
  r0_wavelength_m: 5.0e-7           # [MAOS]: r0 at 500 nm
  L0_m: 30.0                        # [MAOS] atm_mk13n50p.conf

telescopes:
  tmt:
    diameter_m: 30.5                # the grid that holds TMT's 30 m pupil ([MAOS] aper_tmt.conf, [TMT-W]), whose segments reach 30.23 m corner to corner: 61 × 0.5 m
    pupil: {kind: tmt}              # its segments, 3.64 m obstruction and spiders (lgswfs.optics.aperture.tmt); central_obstruction stays 0 (the pupil's own)
    n_subapertures: 61              # 0.5 m pitch ([MAOS] dm.dx; [TMT-W], [ELL08]: order 60 × 60 across the 30 m), Fried geometry, 2727 valid actuators on the pupil
    mechanical_coupling: 0.35       # ASSUMPTION: as [PAPER]'s config
    valid_actuator_margin: 0.3      # ASSUMPTION: as [PAPER]'s config
    n_modes: 2140                   # ASSUMPTION: the paper config's 40 m ratio (4000 / 5097) × 2727 valid actuators
    pixels_per_subaperture: 4       # ASSUMPTION: as the paper config's 40 m
  tmt_8m:                           # NOT TMT: 16 TMT subapertures (0.5 m, the paper's 8 m), for the noiseless NGS
    diameter_m: 8.0                 # loops that give σ²_fit+alias (same pitch and r0) and for the exact-vs-local
    n_subapertures: 16              # pyramid study
    n_modes: 200                    # as the paper config's 8 m
    pixels_per_subaperture: 8
  tmt_4m:                           # NOT TMT: the transfer test of the pyramid correction, as the paper config's 4 m
    diameter_m: 4.0
    n_subapertures: 8
    n_modes: 50
    pixels_per_subaperture: 8

lgs:
  zenith_angle_deg: 0.0             # [PAPER] Table 1
  beam_fwhm_arcsec: 1.0             # ASSUMPTION: [PAPER] §1's 1″ spot in the sodium layer
  return_inverse_square: true
  launch:                           # CENTER launch [ELL08], [MAOS] llt_CL.conf
    position_angle_deg: -90.0       # irrelevant at radius 0
    radius_fraction: 0.0            # launcher on the axis
  sodium_profile:                   # ASSUMPTION: [PAPER]'s stand-in ([MAOS] uses measured profiles, e.g. NapMean.bin, not given as parameters)
    kind: top_hat_peak
    bottom_km: 80.0
    top_km: 100.0
    peak_altitude_km: 90.0
    peak_fwhm_km: 1.0
    peak_fraction: 0.3
    n_altitudes: 41

shack_hartmann:
  tmt:
    telescope: tmt
    n_subapertures: 61              # 0.5 m subapertures [TMT-W], [ELL08] ([MAOS]'s newest nfiraos_lgs.conf has 0.4 m ones: not this example)
    pixel_scale_arcsec: 1.0         # [MAOS] nfiraos_lgs.conf powfs.pixtheta = 1″
    fov_arcsec: 10.0                # [MAOS] nfiraos_lgs.conf powfs.pixpsa = 10 pixels
    centroiding: wcog               # the paper's estimator (NFIRAOS's matched filter: tmt_mf)
    weighting: {kind: image_gaussian, fwhm_arcsec: 0.5}   # ASSUMPTION: [PAPER] §3.2's 40 m prediction weighting
  tmt_mf:                           # the same sensor with NFIRAOS's estimator, the matched filter [MAOS]
    telescope: tmt
    n_subapertures: 61
    pixel_scale_arcsec: 1.0
    fov_arcsec: 10.0
    centroiding: matched_filter
    matched_filter: {design_magnitude: 8.73}   # ASSUMPTION: designed at the nominal return (lgs_return_magnitudes)
  tmt_8m:                           # the same sensor on the loop telescope
    telescope: tmt_8m
    n_subapertures: 16
    pixel_scale_arcsec: 1.0
    fov_arcsec: 10.0
    weighting: {kind: image_gaussian, fwhm_arcsec: 0.5}

pyramid:
  tmt:
    telescope: tmt
    n_subapertures: 61              # ASSUMPTION: the SH's sampling (NFIRAOS's pyramid [ADK] is for NGS only)
    modulation_lambda_over_d: 4.0   # [PAPER] Table 1 (NGS reference curve)
    lgs_model: local_corrected      # the local model × the correction measured on tmt_8m
  tmt_weighted:                     # the same pyramid with the noise-weighted least squares, designed at the nominal return
    telescope: tmt
    n_subapertures: 61
    modulation_lambda_over_d: 4.0
    lgs_model: local_corrected
    estimator: weighted
    weighted: {design_magnitude: 8.73}   # ASSUMPTION: as tmt_mf
  tmt_8m:
    telescope: tmt_8m
    n_subapertures: 16
    modulation_lambda_over_d: 4.0
    lgs_model: local                # the study computes the exact model itself; TRIMMED: `diffractive` here would add the exact 3D-LGS loops to a full run
  tmt_4m:
    telescope: tmt_4m
    n_subapertures: 8
    lgs_model: local

studies:
  pwfs_source_size:                 # exact vs local pyramid on 0.5 m pupil pixels, with THIS config's LGS (center launch: on 8 m its spots are nearly round, so the correction is measured at small elongation and applied at up to 7.5″)
    pyramid: tmt_8m
    transfer_from: tmt_4m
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
    tmt_8m: {shack_hartmann: tmt_8m, pyramid: tmt_8m}
  fit_alias_runs: 20                # [PAPER] §3.1

predictions:
  systems:
    tmt: {shack_hartmann: tmt, pyramid: tmt, fit_alias_from: tmt_8m}
    tmt_best: {shack_hartmann: tmt_mf, pyramid: tmt_weighted, fit_alias_from: tmt_8m}   # each sensor at its best linear estimator
  magnitude_range: [3.0, 17.0, 0.05]   # ASSUMPTION: the schema default stops at 15, short of the NGS pyramid's photon-only limit
  limiting_fractions: [0.5, 0.8]
  lgs_return_magnitudes: [8.73, 8.98]   # [MAOS]: 900 photons per 0.5 m subaperture at 800 Hz, 614 per 0.4 m subaperture at 600 Hz, with the zero point above

estimators:                         # the best linear estimators with 6 LGS too (the LTAO row at the best estimators),
  systems:                          # and the Cramér-Rao bounds of the pixels (results/estimators/tmt.nc, fig_estimators_tmt)
    tmt: {shack_hartmann: tmt, matched_filter: tmt_mf, pyramid: tmt, fit_alias_from: tmt_8m, n_lgs: 6}   # the matched filter's design magnitude is also the weighted pyramid's

ltao:
  n_lgs: 6                          # [TMT-W], [ELL08]: six LGS
  shack_hartmann: tmt
  pyramid: tmt
  prediction: tmt
  sub_electron_ron: [0.1, 0.2, 0.3, 0.4, 0.5]   # "sub-electron RON" (§3.3) swept over its range, e⁻

loop:
  gain: 0.3                         # ASSUMPTION: [PAPER] Table 1 (δ scales both sensors alike)
  delay_frames: 2                   # ASSUMPTION: [PAPER] Table 1
  noise_propagation: transfer_function
