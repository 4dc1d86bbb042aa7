"""Benchmarks of lgswfs building blocks.

Usage (from the repository root, with the lgswfs environment)::

    python tools/benchmark.py kl [--case 16m|40m|all] [--oopao-python PYTHON] [--json out.json]
    python tools/benchmark.py sh [--repeats 20] [--oopao-python PYTHON] [--oopao-precision 32|64]
                                 [--json out.json]
    python tools/benchmark.py pwfs [--repeats 20] [--reference-ms 318] [--json out.json]
    python tools/benchmark.py pwfs-lgs [--case 4m|8m|16m|all] [--repeats 3] [--modes 4]
                                       [--json out.json]
    python tools/benchmark.py lsq [--measurements 7280] [--modes 3997] [--threads 1]
                                  [--json out.json]
    python tools/benchmark.py e2e [--system 8m|16m|all] [--case sh_lgs|pwfs_lgs|pwfs_ngs|all]
                                  [--frames 20] [--repeats 5] [--magnitude 10]
                                  [--oopao-python PYTHON] [--json out.json]

``kl`` times :func:`lgswfs.optics.modal_basis.kl_basis` (2 FFT workers) for each case, each in a fresh
subprocess so that its peak resident memory is its own:

====  ===  ====  =========  =====
case  D/m  N     px/subap   modes
====  ===  ====  =========  =====
16m   16   32    8          700
40m   40   80    4          4000
40m8  40   80    8          4000   (``--case all`` only)
====  ===  ====  =========  =====

With ``--oopao-python`` (an interpreter whose environment has ``oopao`` installed, kept apart
from lgswfs's), the 16m case is also run through OOPAO's ``compute_KL_basis`` at the same
sampling by ``tools/oopao_kl_basis.py``, and the speed and memory ratios are printed. Times are
of the KL computation only; peak RSS is in GB (10⁹ bytes) and includes the set-up.

``sh`` times one noiseless diffractive Shack-Hartmann detector frame,
:meth:`lgswfs.shack_hartmann.diffractive.SpotModel.images` with a flat wavefront, for the 16 m design of
``config/config.yaml`` (D = 16 m, 32 × 32 subapertures, 8 pupil samples per subaperture, 0.5″
pixels, 10″ field of view, 589 nm), once with a natural guide star and once with the configured
sodium LGS, each in a fresh subprocess: the median over ``--repeats`` frames after one warm-up
frame, and the set-up time (sensor, LGS and spot model). With ``--oopao-python``,
``tools/oopao_sh_frame.py`` builds the same sensor with OOPAO (its pixel scale is rounded to a
multiple of λ/(2d): 0.486″, field of view 9.72″) and the same sodium slices, and the ratios
OOPAO / lgswfs are printed.

``pwfs`` times one noiseless modulated pyramid frame, :meth:`lgswfs.pyramid.diffractive.PyramidModel.frame`
(2 FFT workers), in a fresh subprocess: the median over ``--repeats`` frames after one warm-up
frame, and the set-up time (the model, its flat frame and valid pixels). The setting is that of
OOPAO's reference time on this machine: D = 16 m, 32 × 32 pixels per pupil image, 8 pupil samples
per pixel (256 × 256 pupil, 512 × 512 FFTs), modulation 3 λ/D with 20 points, 589 nm; the
wavefront is a fixed random phase (1 rad RMS per pupil pixel; the cost does not depend on it).
OOPAO is not run: ``--reference-ms`` (default :data:`PWFS_OOPAO_REFERENCE_MS`) is its time per
frame at this setting, and the ratio reference / lgswfs is printed. Note that 20 points are too
few at 3 λ/D for a converged tip (3.3 % off, ``tests/test_pyramid.py``); lgswfs's default is 40.

``pwfs-lgs`` times the exact diffractive pyramid with the configured 3D LGS
(:mod:`lgswfs.pyramid.extended_source`, the mutual-intensity sum, 2 FFT threads) on 4, 8 or 16 m
telescopes with 0.5 m pupil pixels, each in a fresh subprocess: the set-up (pupil grid holding
the source, offsets, the stored flat-wavefront f_Δ, I0), one frame with an aberrated wavefront
(median of ``--repeats``), the flat frame, and ``--modes`` columns of the exact Jacobian, with the
projected time of a 200-mode interaction matrix and the number of point-source propagations the
brute-force sum (:func:`lgswfs.pyramid.reference.reference_frame`) would need per frame.

``lsq`` times the least-squares noise of one interaction matrix, the step of every SH
sensitivity, noise sums and residual noise model (``sh_sensitivity``, ``noise_sums``,
``prediction_noise_model``): :func:`lgswfs.estimation.sensitivity.least_squares_reconstructor`
(Cholesky) + :func:`~lgswfs.estimation.sensitivity.propagated_variance` for the RON and photon
covariances, against the SVD route (``numpy.linalg.pinv``) and the previous one
(A⁻¹ (DᵀCD) A⁻¹ per covariance, two n_modes³ solves each), with the largest relative difference
of their variances. The default size is the 40 m SH's (80 × 80, 3640 valid subapertures, the
LGS's 3997 controlled modes), a random D (the cost does not depend on its values), 2 × 2
covariance blocks; ``--threads`` BLAS threads (the rules run these at 1).

``e2e`` times one iteration of the end-to-end closed loop of the pipeline (``fig_CL``), each
(system, case) in a fresh subprocess, with the real pipeline objects: the loop is built by
:func:`lgswfs.stages.closed_loop.build_loop` from the config slice
:func:`lgswfs.pipeline.config.closed_loop_slice` of ``config/config.yaml`` and the pipeline's datasets
(those of ``cl_inputs`` in ``workflow/rules/common.smk``: ``results/modes/{8m,16m}.nc``, and
``results/calibration/sh_*_lgs.nc`` + ``results/sensitivity/sh_*_lgs.nc`` for ``sh_lgs`` or
``results/sensitivity/pwfs_*_{lgs,ngs}.nc`` for the pyramids; they must exist: run the pipeline
first). One timed run is
``loop.run`` of exactly ``--frames`` frames (``Convergence(settle=frames, max_frames=frames)``) at
``--magnitude`` (photon noise and 2 e⁻ RON), divided by ``--frames``; ``ms_per_frame`` is the
median over ``--repeats`` runs after one 2-frame warm-up run. A frame is everything the pipeline
does per frame: residual phase on the science grid (mirror F · M2C · u, sparse), its variance,
block means to the sensor's sampling, the noisy sensor measurement, R · s, the integrator (gain
0.3, delay 2) and, with the LGS, the noiseless tip/tilt/focus loop. ``setup_s`` is ``build_loop``
(sensor model, R = D⁺, influence matrix, screen).

====  ========  ==  =========  =================================================
D/m   case      N   modes      sensor (lgswfs)
====  ========  ==  =========  =================================================
8     sh_lgs    16  200        SH + LGS, 16 px/subap., 0.5″ pixels, 5″ FoV, WCoG
8     pwfs_lgs  16  200        local (geometric) pyramid model, LGS
8     pwfs_ngs  16  200        diffractive pyramid, 4 λ/D, 4 px/pixel
16    sh_lgs    32  700        SH + LGS, 16 px/subap., 0.5″ pixels, 10″ FoV, WCoG
16    pwfs_lgs  32  700        local (geometric) pyramid model, LGS
16    pwfs_ngs  32  700        diffractive pyramid, 4 λ/D, 4 px/pixel
====  ========  ==  =========  =================================================

With ``--oopao-python``, ``tools/oopao_e2e_frame.py`` builds the same loops with OOPAO
(``sh_lgs_{8m,16m}``, ``pwfs_ngs_{8m,16m}``; Fried DM with the same valid actuators, a static
ground layer, r0 = 0.15 m at 500 nm, L0 = 25 m, the same sodium slices and as many modulation
points as lgswfs) and times ``src ** atm * tel * dm * wfs``, ``R @ wfs.signal`` (a random R of
shape (modes, signals)) and ``dm.coefs = M2C @ u``: the median over ``--frames`` iterations after
3 warm-up ones, with photon noise and 2 e⁻ RON; the ratio OOPAO / lgswfs is printed.
``pwfs_lgs`` has no OOPAO counterpart (OOPAO's pyramid takes point sources only): "n/a". What
differs between the two codes at "equal sampling":

- lgswfs's science grid has 16 samples per subaperture for every case (``closed_loop.
  science_samples``), and its pyramids see 4 × 4 block means of it (4 samples per pyramid pixel);
  OOPAO's pyramid runs at its telescope resolution, 4 samples per pixel (64² / 128² pupils), and
  its SH at 16 per subaperture (256² / 512²): OOPAO's pyramid loop propagates a 16× smaller
  atmosphere and DM than lgswfs's.
- Pyramid FFTs: lgswfs's n_fft = 2 n_pup + 4 gap (2 samples per λ/D, ``padding``), separable
  x/y propagation, complex64; OOPAO's (2N + 4) · 4 = 144 / 272 (2.25 per λ/D), full 2-D FFTs,
  complex128 by default. lgswfs's signal is the reduced intensity ΔI of its valid pixels in the
  four pupils, OOPAO's ``fullFrame`` signal the normalised frame minus its reference on its own
  valid pixels (``n_signals`` of each: 832 / 816 at 8 m).
- SH: lgswfs uses the band-limited spot model with per-subaperture LGS kernels and the calibrated
  linear (W)CoG centroider of the pipeline; OOPAO its FFT spots convolved by FFT with its
  elongation kernels, 0.486″ pixels (its pixel scale is a multiple of λ/(2d)) and CoG.
- The DM: lgswfs's influence matrix is sparse and applied to the pupil pixels; OOPAO's is a
  dense (pixels², actuators) matrix. The atmosphere: lgswfs's static screen is a fixed array;
  OOPAO extracts the source's footprint from its layer at every frame (an interpolation for the
  LGS: cone effect), then adds pupil and DM.
- lgswfs's frame also includes the residual variance and, with the LGS, the exact noiseless
  tip/tilt/focus loop; OOPAO computes the residual variance in ``tel`` too.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES: dict[str, tuple[float, int, int, int]] = {
    "16m": (16.0, 32, 8, 700),
    "40m": (40.0, 80, 4, 4000),
    "40m8": (40.0, 80, 8, 4000),
}
"""Case name → (diameter m, subapertures across, pupil pixels per subaperture, modes)."""

OOPAO_SCRIPT = Path(__file__).with_name("oopao_kl_basis.py")
OOPAO_SH_SCRIPT = Path(__file__).with_name("oopao_sh_frame.py")
CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"
"""The lgswfs configuration (the ``lgs`` section gives the LGS of the ``sh`` benchmark)."""

SH_DESIGN: tuple[float, int, float, float, float, int] = (16.0, 32, 0.5, 10.0, 589e-9, 8)
"""``sh`` sensor: D m, subapertures across, pixel arcsec, FoV arcsec, wavelength m, pupil samples
per subaperture."""

PWFS_DESIGN: tuple[float, int, float, float, int, int] = (16.0, 32, 589e-9, 3.0, 20, 8)
"""``pwfs`` sensor: D m, pixels across a pupil image, wavelength m, modulation radius λ/D,
modulation points, pupil samples per pixel."""

PWFS_OOPAO_REFERENCE_MS = 318.0
"""OOPAO's time per frame for :data:`PWFS_DESIGN` on this machine (2 cores), ms."""

PWFS_LGS_CASES: dict[str, tuple[float, int]] = {"4m": (4.0, 8), "8m": (8.0, 16), "16m": (16.0, 32)}
"""``pwfs-lgs`` cases: diameter m, pixels across a pupil image (0.5 m pupil pixels)."""

OOPAO_E2E_SCRIPT = Path(__file__).with_name("oopao_e2e_frame.py")
ROOT = CONFIG.parents[1]
"""Repository root (the pipeline's ``results/`` are under it)."""
E2E_SYSTEMS = ("8m", "16m")
E2E_CASES = ("sh_lgs", "pwfs_lgs", "pwfs_ngs")
E2E_OOPAO_CASES = {"sh_lgs", "pwfs_ngs"}
"""Cases with an OOPAO counterpart (``tools/oopao_e2e_frame.py --case {case}_{system}``)."""
E2E_THREADS = 2
"""Threads of the ``e2e`` subprocesses (BLAS, OpenMP, numexpr; OOPAO's FFTs and pools)."""


def peak_rss_gb() -> float:
    """Peak resident set size of this process, GB (10⁹ bytes; ``ru_maxrss`` is KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9


def kl_worker(diameter: float, n_subapertures: int, pixels: int, n_modes: int) -> dict:
    """Build the lgswfs KL basis once, in this process, and measure it.

    Parameters
    ----------
    diameter : float
        Pupil diameter, m.
    n_subapertures : int
        Subapertures across the pupil.
    pixels : int
        Pupil pixels per subaperture.
    n_modes : int
        Modes including tip, tilt and focus.

    Returns
    -------
    dict
        ``tool``, ``n_actuators``, ``n_modes``, ``seconds`` (KL computation), ``peak_rss_gb``.
    """
    from lgswfs.atmosphere.turbulence import r0_at_wavelength
    from lgswfs.optics.deformable_mirror import DeformableMirror
    from lgswfs.optics.modal_basis import kl_basis
    from lgswfs.optics.pupil import PupilGrid

    dm = DeformableMirror(diameter, n_subapertures, 0.35, 0.3)
    grid = PupilGrid(diameter, n_subapertures * pixels)
    r0 = r0_at_wavelength(0.15, 500e-9, 589e-9)
    t0 = time.perf_counter()
    basis = kl_basis(dm, grid, r0, 25.0, n_modes, workers=2, progress=False)
    seconds = time.perf_counter() - t0
    return {
        "tool": "lgswfs",
        "diameter_m": diameter,
        "resolution_px": grid.n_pixels,
        "n_actuators": dm.n_valid,
        "n_modes": int(basis.m2c.shape[1]),
        "seconds": round(seconds, 2),
        "peak_rss_gb": round(peak_rss_gb(), 3),
    }


def load_config() -> dict:
    """The validated lgswfs configuration :data:`CONFIG`."""
    import yaml

    from lgswfs.pipeline.config import validate_config

    with CONFIG.open() as f:
        return validate_config(yaml.safe_load(f))


def sh_worker(source: str, repeats: int, warmup: int = 1) -> dict:
    """Build the lgswfs Shack-Hartmann spot model once, in this process, and time one frame.

    Parameters
    ----------
    source : {"ngs", "lgs"}
        Guide star: a point source at infinity, or the LGS of the configuration.
    repeats : int
        Timed frames (the median is reported).
    warmup : int
        Untimed frames first.

    Returns
    -------
    dict
        ``tool``, ``source``, ``ms_per_frame`` (median), ``ms_min``, ``setup_s`` (sensor, LGS and
        spot model), ``n_valid_subapertures``, ``pixel_scale_arcsec``, ``n_pixels``,
        ``fov_arcsec``, ``peak_rss_gb`` and the spot model's sampling.
    """
    import numpy as np

    from lgswfs.lgs.guide_star import from_config
    from lgswfs.shack_hartmann.diffractive import ShackHartmann, spot_model

    cfg = load_config()
    t0 = time.perf_counter()
    sh = ShackHartmann(*SH_DESIGN)
    guide_star = from_config(cfg["lgs"], SH_DESIGN[0]) if source == "lgs" else None
    model = spot_model(sh, guide_star)
    setup = time.perf_counter() - t0
    phases = np.zeros((model.n_valid, sh.pupil_samples, sh.pupil_samples), np.float32)
    for _ in range(warmup):
        img = model.images(phases)
    frame_ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        img = model.images(phases)
        frame_ms.append(1e3 * (time.perf_counter() - t0))
    return {
        "tool": "lgswfs",
        "source": source,
        "ms_per_frame": round(statistics.median(frame_ms), 2),
        "ms_min": round(min(frame_ms), 2),
        "repeats": repeats,
        "setup_s": round(setup, 3),
        "n_valid_subapertures": model.n_valid,
        "pixel_scale_arcsec": sh.pixel_scale_arcsec,
        "n_pixels": sh.n_pixels,
        "fov_arcsec": sh.n_pixels * sh.pixel_scale_arcsec,
        "image_shape": list(img.shape),
        "image_dtype": str(img.dtype),
        "focal_step_arcsec": round(sh.focal_step_arcsec, 5),
        "n_focal": model.n_focal,
        "psf_samples": model.psf_samples,
        "n_sodium_slices": 0 if guide_star is None else int(guide_star.altitudes.size),
        "peak_rss_gb": round(peak_rss_gb(), 3),
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }


def pwfs_worker(repeats: int, warmup: int = 1) -> dict:
    """Build the lgswfs pyramid model once, in this process, and time one modulated frame.

    Parameters
    ----------
    repeats : int
        Timed frames (the median is reported).
    warmup : int
        Untimed frames first.

    Returns
    -------
    dict
        ``tool``, ``ms_per_frame`` (median), ``ms_min``, ``setup_s`` (model, flat frame and valid
        pixels), the sampling (``n_fft``, ``samples_per_lambda_over_d``, ``n_modulation_points``,
        ``n_valid_pixels``), ``peak_rss_gb`` and the 1-min load average.
    """
    import numpy as np

    from lgswfs.pyramid.diffractive import Pyramid, pyramid_model

    D, N, wl, radius, n_points, samples = PWFS_DESIGN
    t0 = time.perf_counter()
    pyr = Pyramid(
        D,
        N,
        wl,
        modulation_lambda_over_d=radius,
        n_modulation_points=n_points,
        pupil_samples=samples,
    )
    model = pyramid_model(pyr, workers=2)
    setup = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    phase = rng.standard_normal((pyr.n_pupil, pyr.n_pupil)).astype(np.float32)
    for _ in range(warmup):
        frame = model.frame(phase)
    frame_ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        frame = model.frame(phase)
        frame_ms.append(1e3 * (time.perf_counter() - t0))
    return {
        "tool": "lgswfs",
        "ms_per_frame": round(statistics.median(frame_ms), 2),
        "ms_min": round(min(frame_ms), 2),
        "repeats": repeats,
        "setup_s": round(setup, 3),
        "diameter_m": D,
        "n_subapertures": N,
        "pupil_samples": samples,
        "n_fft": pyr.n_fft,
        "samples_per_lambda_over_d": pyr.samples_per_lambda_over_d,
        "modulation_lambda_over_d": radius,
        "n_modulation_points": pyr.n_points,
        "n_valid_pixels": model.n_valid,
        "frame_shape": list(frame.shape),
        "frame_dtype": str(frame.dtype),
        "peak_rss_gb": round(peak_rss_gb(), 3),
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }


def pwfs_lgs_worker(diameter: float, n_subapertures: int, modes: int, repeats: int) -> dict:
    """Build the exact 3D-LGS pyramid (:mod:`lgswfs.pyramid.extended_source`) of the configured LGS on a
    telescope of ``diameter`` m, in this process, and time one frame with an aberrated wavefront,
    the flat frame and ``modes`` columns of the exact Jacobian (2 FFT threads).

    Returns
    -------
    dict
        ``setup_s`` (model, offsets, stored f_Δ, I0), ``s_per_frame`` (median of ``repeats``),
        ``s_per_flat_frame``, ``s_per_jacobian_column``, the projected ``jacobian_200_min`` for
        200 modes, the sampling, ``n_offsets``, the brute-force sum's number of propagations
        per frame (``reference_propagations``) and ``peak_rss_gb``.
    """
    import numpy as np

    from lgswfs.lgs.guide_star import from_config
    from lgswfs.pipeline.config import validate_config
    from lgswfs.pyramid.extended_source import extended_source_pyramid
    from lgswfs.pyramid.reference import n_propagations

    cfg = validate_config(load_config())
    wl = cfg["wavelength_sensing_m"]
    lgs = from_config(cfg["lgs"], diameter)
    t0 = time.perf_counter()
    ex = extended_source_pyramid(diameter, n_subapertures, wl, lgs, workers=2)
    setup = time.perf_counter() - t0
    npup = ex.model.sensor.n_pupil
    rng = np.random.default_rng(0)
    x, y = ex.model.sensor.pupil_grid.meshgrid()
    phase = np.cos(2 * np.pi * (3 * x + 2 * y) / diameter) + 0.1 * rng.standard_normal((npup, npup))
    ex.frame(phase)  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        ex.frame(phase)
        times.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    ex.frame()
    flat = time.perf_counter() - t0
    maps = np.stack([np.cos(2 * np.pi * (k + 1) * x / diameter) for k in range(modes)])
    t0 = time.perf_counter()
    ex.jacobian(maps)
    column = (time.perf_counter() - t0) / modes
    return {
        "tool": "lgswfs",
        "diameter_m": diameter,
        "n_subapertures": n_subapertures,
        "pupil_samples": ex.model.sensor.pupil_samples,
        "n_pupil": npup,
        "n_fft": ex.model.sensor.n_fft,
        "n_slices": int(np.count_nonzero(lgs.weights)),
        "n_offsets": ex.offsets.n,
        "stored_fields": ex.stores_fields,
        "reference_propagations": n_propagations(ex.model, lgs),
        "setup_s": round(setup, 2),
        "s_per_frame": round(statistics.median(times), 3),
        "s_per_flat_frame": round(flat, 3),
        "s_per_jacobian_column": round(column, 3),
        "jacobian_200_min": round(200 * column / 60, 1),
        "peak_rss_gb": round(peak_rss_gb(), 3),
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }


def e2e_worker(system: str, case: str, frames: int, repeats: int, magnitude: float) -> dict:
    """Build the pipeline's closed loop of a case once, in this process, and time its frames.

    Parameters
    ----------
    system : str
        Key of ``closed_loop.systems`` (``8m``, ``16m``).
    case : {"sh_lgs", "pwfs_lgs", "pwfs_ngs"}
        Loop case.
    frames : int
        Frames per timed run.
    repeats : int
        Timed runs (the median per-frame time is reported).
    magnitude : float
        Guide-star magnitude (photons per frame of the configuration; 2 e⁻ RON).

    Returns
    -------
    dict
        ``tool``, ``system``, ``case``, ``ms_per_frame`` (median), ``ms_min``, ``setup_s``
        (``build_loop``), ``n_signals``, ``n_modes``, the sampling, ``peak_rss_gb`` and the
        1-min load average.
    """
    import numpy as np
    from _results import closed_loop_inputs

    from lgswfs.loop.end_to_end import Convergence
    from lgswfs.optics.aperture import circular
    from lgswfs.optics.photometry import photons
    from lgswfs.pipeline.config import closed_loop_slice
    from lgswfs.pipeline.datasets import open_dataset
    from lgswfs.stages.closed_loop import build_loop

    full = load_config()
    cfg = closed_loop_slice(full, system)
    paths = {k: ROOT / v for k, v in closed_loop_inputs(full, system, case).items()}
    modes_ds = open_dataset(paths.pop("modes"))
    sensor_ds = {k: open_dataset(p) for k, p in paths.items()}
    t0 = time.perf_counter()
    loop, D = build_loop(case, cfg, modes_ds, sensor_ds)
    setup = time.perf_counter() - t0
    loop.bootstrap_frames = 0  # time the WFS frames, not the ideal start-up sensor
    diameter = float(modes_ds.attrs["diameter_m"])
    n_ph = float(photons(cfg["photometry"], [magnitude], circular(diameter))[0])
    ron = cfg["ron_electrons"]
    rng = np.random.default_rng(0)
    loop.run(n_ph, ron, rng, Convergence(settle=2, max_frames=2), progress=False)  # warm-up
    frame_ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        res = loop.run(
            n_ph, ron, rng, Convergence(settle=frames, max_frames=frames), progress=False
        )
        frame_ms.append(1e3 * (time.perf_counter() - t0) / frames)
        if res.residual.size != frames or res.diverged:
            raise RuntimeError(
                f"{system} {case}: {res.residual.size} frames, diverged {res.diverged}"
            )
    sensor = loop.sensor
    result = {
        "tool": "lgswfs",
        "system": system,
        "case": case,
        "ms_per_frame": round(statistics.median(frame_ms), 2),
        "ms_min": round(min(frame_ms), 2),
        "frames": frames,
        "repeats": repeats,
        "setup_s": round(setup, 3),
        "diameter_m": diameter,
        "n_signals": int(D.shape[0]),
        "n_modes": int(D.shape[1]),
        "n_controlled": int(loop.controlled.size),
        "n_actuators": int(modes_ds.sizes["actuator"]),
        "science_grid": int(loop.screen.shape[0]),
        "science_samples": int(loop.science_samples),
        "sensor": type(sensor).__name__,
        "sensor_samples": int(sensor.samples),
        "magnitude": magnitude,
        "n_photons": round(n_ph, 1),
        "ron_electrons": ron,
        "last_residual_rad2": round(float(res.residual[-1]), 4),
        "open_loop_rad2": round(loop.open_loop_variance(), 4),
        "peak_rss_gb": round(peak_rss_gb(), 3),
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }
    model = getattr(sensor, "model", None)
    pyr = getattr(model, "sensor", None)
    if case == "pwfs_ngs" and pyr is not None:
        result["n_modulation_points"] = int(pyr.n_points)
        result["n_fft"] = int(pyr.n_fft)
        result["samples_per_lambda_over_d"] = round(float(pyr.samples_per_lambda_over_d), 3)
    return result


def lsq_worker(n_meas: int, n_modes: int) -> dict:
    """Time the least-squares routes on a random (n_meas, n_modes) D (see the module docstring)."""
    import numpy as np
    import scipy.linalg

    from lgswfs.estimation.sensitivity import (
        block_diagonal,
        least_squares_reconstructor,
        propagated_variance,
    )

    rng = np.random.default_rng(0)
    D = rng.normal(size=(n_meas, n_modes))
    blocks = rng.normal(size=(n_meas // 2, 2, 2))
    covs = [block_diagonal(np.einsum("kij,klj->kil", b, b)) for b in (blocks, blocks**2)]

    def timed(route):
        t0 = time.perf_counter()
        out = route()
        return out, time.perf_counter() - t0

    def previous():
        factor = scipy.linalg.cho_factor(D.T @ D)
        out = []
        for C in covs:
            Y = scipy.linalg.cho_solve(factor, D.T @ (C @ D))
            out.append(np.diag(scipy.linalg.cho_solve(factor, Y.T)).copy())
        return out

    new, t_new = timed(
        lambda: [propagated_variance(least_squares_reconstructor(D), C) for C in covs]
    )
    old, t_old = timed(previous)
    svd, t_svd = timed(lambda: [propagated_variance(np.linalg.pinv(D), C) for C in covs])
    diff = max(float(np.max(np.abs(a / b - 1))) for a, b in zip(new, svd, strict=True))
    return {
        "n_measurements": n_meas,
        "n_modes": n_modes,
        "cholesky_s": t_new,
        "previous_s": t_old,
        "svd_s": t_svd,
        "max_relative_difference": diff,
        "peak_rss_gb": peak_rss_gb(),
    }


def lsq(n_meas: int, n_modes: int, threads: int) -> list[dict]:
    """Run the least-squares benchmark in a fresh subprocess with ``threads`` BLAS threads."""
    env = {**os.environ, **{k: str(threads) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}}
    res = run_json([sys.executable, __file__, "_lsq-worker", str(n_meas), str(n_modes)], env)
    res["threads"] = threads
    print(
        f"D {n_meas} × {n_modes}, {threads} thread(s): Cholesky {res['cholesky_s']:.1f} s, "
        f"previous {res['previous_s']:.1f} s, SVD {res['svd_s']:.1f} s; largest relative "
        f"difference Cholesky / SVD {res['max_relative_difference']:.1e}; "
        f"peak RSS {res['peak_rss_gb']:.2f} GB",
        flush=True,
    )
    return [res]


def write_sodium_profile(path: Path) -> None:
    """Write the sodium slices of the configured LGS as JSON for ``tools/oopao_sh_frame.py``.

    Parameters
    ----------
    path : pathlib.Path
        Output file: ``{"altitudes_m": [...], "weights": [...]}``.
    """
    from lgswfs.lgs.guide_star import from_config

    guide_star = from_config(load_config()["lgs"], SH_DESIGN[0])
    data = {"altitudes_m": guide_star.altitudes.tolist(), "weights": guide_star.weights.tolist()}
    path.write_text(json.dumps(data) + "\n")


def run_json(command: list[str], env: dict[str, str] | None = None) -> dict:
    """Run a command and parse the last line of its standard output as JSON.

    Parameters
    ----------
    command : list of str
        The command; its stderr is passed through.
    env : dict, optional
        Environment of the command (default: this process's).

    Returns
    -------
    dict
        The parsed line.
    """
    out = subprocess.run(command, check=True, stdout=subprocess.PIPE, text=True, env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def kl(cases: list[str], oopao_python: str | None) -> list[dict]:
    """Run the KL benchmark cases and print a table.

    Parameters
    ----------
    cases : list of str
        Keys of :data:`CASES`.
    oopao_python : str, optional
        Interpreter with OOPAO, for the 16m comparison.

    Returns
    -------
    list of dict
        One result per case (with an ``oopao`` entry for the compared case).
    """
    results = []
    print(f"{'case':<6}{'n_actuators':>12}{'n_modes':>9}{'seconds':>10}{'peak RSS GB':>13}")
    for case in cases:
        D, N, px, n_modes = CASES[case]
        worker = [sys.executable, __file__, "_kl-worker", str(D), str(N), str(px), str(n_modes)]
        res = {"case": case, **run_json(worker)}
        print(
            f"{case:<6}{res['n_actuators']:>12}{res['n_modes']:>9}"
            f"{res['seconds']:>10.1f}{res['peak_rss_gb']:>13.2f}",
            flush=True,
        )
        if oopao_python and case == "16m":
            cmd = [oopao_python, str(OOPAO_SCRIPT), "--diameter", str(D)]
            cmd += ["--n-subapertures", str(N), "--n-modes", str(n_modes), "--pixels", str(px)]
            oo = res["oopao"] = run_json(cmd)
            res["time_ratio"] = round(oo["seconds"] / res["seconds"], 2)
            res["memory_ratio"] = round(oo["peak_rss_gb"] / res["peak_rss_gb"], 2)
            print(
                f"{'OOPAO':<6}{oo['n_actuators']:>12}{oo['n_modes']:>9}"
                f"{oo['seconds']:>10.1f}{oo['peak_rss_gb']:>13.2f}\n"
                f"OOPAO / lgswfs: time x{res['time_ratio']}, peak RSS x{res['memory_ratio']}",
                flush=True,
            )
        results.append(res)
    return results


def sh(repeats: int, oopao_python: str | None, oopao_precision: str | None = None) -> list[dict]:
    """Run the Shack-Hartmann frame benchmark (NGS, then LGS) and print a table.

    Parameters
    ----------
    repeats : int
        Timed frames per case.
    oopao_python : str, optional
        Interpreter with OOPAO, for the comparison.
    oopao_precision : {"32", "64"}, optional
        ``OOPAO_PRECISION`` for the OOPAO run (default: OOPAO's, 64 bits).

    Returns
    -------
    list of dict
        One result per source kind (with an ``oopao`` entry and the ratios when compared).
    """
    results = []
    print(
        f"{'tool':<8}{'source':<8}{'n_valid':>8}{'pixel″':>8}{'n_px':>6}{'FoV″':>7}"
        f"{'setup s':>9}{'ms/frame':>10}{'ms min':>8}"
    )

    def row(res: dict) -> str:
        return (
            f"{res['tool']:<8}{res['source']:<8}{res['n_valid_subapertures']:>8}"
            f"{res['pixel_scale_arcsec']:>8.3f}{res['n_pixels']:>6}{res['fov_arcsec']:>7.2f}"
            f"{res['setup_s']:>9.2f}{res['ms_per_frame']:>10.1f}{res['ms_min']:>8.1f}"
        )

    with tempfile.TemporaryDirectory() as tmp:
        profile = Path(tmp) / "sodium_profile.json"
        if oopao_python:
            write_sodium_profile(profile)
        for source in ("ngs", "lgs"):
            worker = [sys.executable, __file__, "_sh-worker", source, str(repeats)]
            res = run_json(worker)
            print(row(res), flush=True)
            if oopao_python:
                cmd = [oopao_python, str(OOPAO_SH_SCRIPT), "--source", source]
                cmd += ["--repeats", str(repeats), "--na-profile", str(profile)]
                if oopao_precision:
                    cmd += ["--precision", oopao_precision]
                oo = res["oopao"] = run_json(cmd)
                res["time_ratio"] = round(oo["ms_per_frame"] / res["ms_per_frame"], 2)
                res["spots_only_time_ratio"] = round(oo["ms_spots_only"] / res["ms_per_frame"], 2)
                res["setup_ratio"] = round(oo["setup_s"] / res["setup_s"], 1)
                print(
                    f"{row(oo)}   (spots only {oo['ms_spots_only']:.1f} ms, "
                    f"{oo['precision_bits']}-bit)\n"
                    f"OOPAO / lgswfs ({source}): frame x{res['time_ratio']}, "
                    f"spots only x{res['spots_only_time_ratio']}, set-up x{res['setup_ratio']}",
                    flush=True,
                )
            results.append(res)
    return results


def pwfs(repeats: int, reference_ms: float = PWFS_OOPAO_REFERENCE_MS) -> list[dict]:
    """Run the pyramid frame benchmark and print a line with the ratio to the OOPAO reference.

    Parameters
    ----------
    repeats : int
        Timed frames.
    reference_ms : float
        OOPAO's time per frame at the same setting, ms (not measured here).

    Returns
    -------
    list of dict
        One result (with ``reference_ms`` and ``time_ratio`` = reference / lgswfs).
    """
    print(
        f"{'tool':<8}{'N':>4}{'n_pup':>7}{'n_fft':>7}{'R λ/D':>7}{'K':>5}{'n_valid':>9}"
        f"{'setup s':>9}{'ms/frame':>10}{'ms min':>8}"
    )
    res = run_json([sys.executable, __file__, "_pwfs-worker", str(repeats)])
    res["reference_ms"] = reference_ms
    res["time_ratio"] = round(reference_ms / res["ms_per_frame"], 2)
    print(
        f"{res['tool']:<8}{res['n_subapertures']:>4}"
        f"{res['n_subapertures'] * res['pupil_samples']:>7}{res['n_fft']:>7}"
        f"{res['modulation_lambda_over_d']:>7.1f}{res['n_modulation_points']:>5}"
        f"{res['n_valid_pixels']:>9}{res['setup_s']:>9.2f}{res['ms_per_frame']:>10.1f}"
        f"{res['ms_min']:>8.1f}\n"
        f"OOPAO reference {reference_ms:.0f} ms / lgswfs: x{res['time_ratio']} "
        f"(load average {res['load_avg_1min']})",
        flush=True,
    )
    return [res]


def pwfs_lgs(cases: list[str], repeats: int, modes: int) -> list[dict]:
    """Run the exact 3D-LGS pyramid benchmark for each case (a fresh subprocess each) and print a
    table."""
    print(
        f"{'case':<6}{'n_pup':>7}{'n_fft':>7}{'slices':>8}{'offsets':>9}{'brute-force':>13}"
        f"{'setup s':>9}{'s/frame':>9}{'s/flat':>8}{'s/column':>10}{'200 cols min':>14}{'RSS GB':>8}"
    )
    out = []
    for case in cases:
        D, N = PWFS_LGS_CASES[case]
        res = run_json(
            [sys.executable, __file__, "_pwfs-lgs-worker", str(D), str(N), str(modes), str(repeats)]
        )
        res["case"] = case
        print(
            f"{case:<6}{res['n_pupil']:>7}{res['n_fft']:>7}{res['n_slices']:>8}{res['n_offsets']:>9}"
            f"{res['reference_propagations']:>13}{res['setup_s']:>9.1f}{res['s_per_frame']:>9.2f}"
            f"{res['s_per_flat_frame']:>8.2f}{res['s_per_jacobian_column']:>10.2f}"
            f"{res['jacobian_200_min']:>14.1f}{res['peak_rss_gb']:>8.2f}",
            flush=True,
        )
        out.append(res)
    return out


def e2e(
    systems: list[str],
    cases: list[str],
    frames: int,
    repeats: int,
    magnitude: float,
    oopao_python: str | None,
) -> list[dict]:
    """Run the closed-loop frame benchmark and print a table (with OOPAO if given).

    Parameters
    ----------
    systems : list of str
        Keys of ``closed_loop.systems``.
    cases : list of str
        Loop cases (:data:`E2E_CASES`).
    frames : int
        Frames per timed lgswfs run; OOPAO's timed iterations.
    repeats : int
        Timed lgswfs runs.
    magnitude : float
        Guide-star magnitude of both codes.
    oopao_python : str, optional
        Interpreter with OOPAO, for the comparison.

    Returns
    -------
    list of dict
        One result per (system, case), with an ``oopao`` entry and ``time_ratio`` = OOPAO /
        lgswfs where compared.
    """
    env = {
        **os.environ,
        **{
            v: str(E2E_THREADS)
            for v in (
                "OMP_NUM_THREADS",
                "OPENBLAS_NUM_THREADS",
                "MKL_NUM_THREADS",
                "NUMEXPR_NUM_THREADS",
            )
        },
    }
    results = []
    print(
        f"{'system':<8}{'case':<10}{'signals':>9}{'OOPAO sig':>11}{'setup s':>9}"
        f"{'lgswfs ms':>11}{'OOPAO ms':>10}{'OOPAO/lgswfs':>14}"
    )
    with tempfile.TemporaryDirectory() as tmp:
        profile = Path(tmp) / "sodium_profile.json"
        if oopao_python:
            write_sodium_profile(profile)
        for system in systems:
            for case in cases:
                worker = [sys.executable, __file__, "_e2e-worker", system, case, str(frames)]
                worker += [str(repeats), str(magnitude)]
                res = run_json(worker, env)
                oo_ms = oo_sig = ratio = "n/a"
                if oopao_python and case in E2E_OOPAO_CASES:
                    cmd = [oopao_python, str(OOPAO_E2E_SCRIPT), "--case", f"{case}_{system}"]
                    cmd += ["--repeats", str(frames), "--magnitude", str(magnitude)]
                    cmd += ["--threads", str(E2E_THREADS)]
                    if case == "sh_lgs":
                        cmd += ["--na-profile", str(profile)]
                    else:
                        cmd += ["--n-modulation-points", str(res["n_modulation_points"])]
                    oo = res["oopao"] = run_json(cmd, env)
                    res["time_ratio"] = round(oo["frame_ms"] / res["ms_per_frame"], 2)
                    oo_ms, oo_sig = f"{oo['frame_ms']:.1f}", str(oo["n_signals"])
                    ratio = f"x{res['time_ratio']}"
                elif oopao_python:
                    res["oopao"] = None  # OOPAO's pyramid takes point sources only
                print(
                    f"{system:<8}{case:<10}{res['n_signals']:>9}{oo_sig:>11}"
                    f"{res['setup_s']:>9.2f}{res['ms_per_frame']:>11.1f}{oo_ms:>10}{ratio:>14}",
                    flush=True,
                )
                results.append(res)
    loads = [r["load_avg_1min"] for r in results]
    print(f"(load average {min(loads)}-{max(loads)} during the lgswfs runs)", flush=True)
    return results


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).
    """
    if argv is None:
        argv = sys.argv[1:]
    if argv[:1] == ["_kl-worker"]:  # internal: one case in this (fresh) process
        D, N, px, n_modes = float(argv[1]), int(argv[2]), int(argv[3]), int(argv[4])
        print(json.dumps(kl_worker(D, N, px, n_modes)), flush=True)
        return
    if argv[:1] == ["_sh-worker"]:  # internal: one source kind in this (fresh) process
        print(json.dumps(sh_worker(argv[1], int(argv[2]))), flush=True)
        return
    if argv[:1] == ["_pwfs-worker"]:  # internal: the pyramid frame in this (fresh) process
        print(json.dumps(pwfs_worker(int(argv[1]))), flush=True)
        return
    if argv[:1] == ["_pwfs-lgs-worker"]:  # internal: one telescope in this (fresh) process
        D, N, modes, repeats = float(argv[1]), int(argv[2]), int(argv[3]), int(argv[4])
        print(json.dumps(pwfs_lgs_worker(D, N, modes, repeats)), flush=True)
        return
    if argv[:1] == ["_lsq-worker"]:  # internal: the least-squares routes in this process
        print(json.dumps(lsq_worker(int(argv[1]), int(argv[2]))), flush=True)
        return
    if argv[:1] == ["_e2e-worker"]:  # internal: one loop case in this (fresh) process
        system, case, frames, repeats, mag = argv[1:6]
        res = e2e_worker(system, case, int(frames), int(repeats), float(mag))
        print(json.dumps(res), flush=True)
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_kl = sub.add_parser("kl", help="KL modal basis (lgswfs, optionally OOPAO)")
    p_kl.add_argument("--case", choices=["16m", "40m", "all"], default="16m")
    p_kl.add_argument("--oopao-python", help="python of an environment with oopao installed")
    p_kl.add_argument("--json", type=Path, help="also save the results to this JSON file")
    p_sh = sub.add_parser("sh", help="one Shack-Hartmann frame, NGS and LGS (optionally OOPAO)")
    p_sh.add_argument("--repeats", type=int, default=20, help="timed frames per case")
    p_sh.add_argument("--oopao-python", help="python of an environment with oopao installed")
    p_sh.add_argument(
        "--oopao-precision", choices=["32", "64"], help="OOPAO_PRECISION (default: OOPAO's, 64)"
    )
    p_sh.add_argument("--json", type=Path, help="also save the results to this JSON file")
    p_pwfs = sub.add_parser("pwfs", help="one modulated pyramid frame (16 m, 32×32, 3 λ/D)")
    p_pwfs.add_argument("--repeats", type=int, default=20, help="timed frames")
    p_pwfs.add_argument(
        "--reference-ms",
        type=float,
        default=PWFS_OOPAO_REFERENCE_MS,
        help="OOPAO's time per frame at this setting, ms",
    )
    p_pwfs.add_argument("--json", type=Path, help="also save the results to this JSON file")
    p_lgs = sub.add_parser("pwfs-lgs", help="the exact 3D-LGS pyramid: frame and Jacobian")
    p_lgs.add_argument("--case", choices=[*PWFS_LGS_CASES, "all"], default="8m")
    p_lgs.add_argument("--repeats", type=int, default=3, help="timed frames")
    p_lgs.add_argument("--modes", type=int, default=4, help="timed Jacobian columns")
    p_lgs.add_argument("--json", type=Path, help="also save the results to this JSON file")
    p_lsq = sub.add_parser("lsq", help="least-squares noise of an interaction matrix (40 m SH)")
    p_lsq.add_argument("--measurements", type=int, default=7280, help="rows of D")
    p_lsq.add_argument("--modes", type=int, default=3997, help="columns of D")
    p_lsq.add_argument("--threads", type=int, default=1, help="BLAS threads")
    p_lsq.add_argument("--json", type=Path, help="also save the results to this JSON file")
    p_e2e = sub.add_parser("e2e", help="one closed-loop frame of the pipeline (optionally OOPAO)")
    p_e2e.add_argument("--system", choices=[*E2E_SYSTEMS, "all"], default="all")
    p_e2e.add_argument("--case", choices=[*E2E_CASES, "all"], default="all")
    p_e2e.add_argument("--frames", type=int, default=20, help="frames per timed run")
    p_e2e.add_argument("--repeats", type=int, default=5, help="timed runs (lgswfs)")
    p_e2e.add_argument("--magnitude", type=float, default=10.0, help="guide-star magnitude")
    p_e2e.add_argument("--oopao-python", help="python of an environment with oopao installed")
    p_e2e.add_argument("--json", type=Path, help="also save the results to this JSON file")
    args = parser.parse_args(argv)
    if args.command == "sh":
        results = sh(args.repeats, args.oopao_python, args.oopao_precision)
    elif args.command == "pwfs":
        results = pwfs(args.repeats, args.reference_ms)
    elif args.command == "pwfs-lgs":
        cases = list(PWFS_LGS_CASES) if args.case == "all" else [args.case]
        results = pwfs_lgs(cases, args.repeats, args.modes)
    elif args.command == "lsq":
        results = lsq(args.measurements, args.modes, args.threads)
    elif args.command == "e2e":
        systems = list(E2E_SYSTEMS) if args.system == "all" else [args.system]
        cases = list(E2E_CASES) if args.case == "all" else [args.case]
        results = e2e(
            systems,
            cases,
            args.frames,
            args.repeats,
            args.magnitude,
            args.oopao_python,
        )
    else:
        cases = list(CASES) if args.case == "all" else [args.case]
        results = kl(cases, args.oopao_python)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
