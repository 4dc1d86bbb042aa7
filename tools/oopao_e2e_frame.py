"""Time one OOPAO closed-loop iteration, for comparison with ``lgswfs.loop.end_to_end``.

Run it with the interpreter of a separate virtual environment that has OOPAO installed (never
install OOPAO into the lgswfs environment)::

    /work/oopao-venv/bin/python tools/oopao_e2e_frame.py --case pwfs_ngs_8m|pwfs_ngs_16m|sh_lgs_8m|sh_lgs_16m
        [--repeats 20] [--warmup 3] [--n-modulation-points 52] [--na-profile profile.json]
        [--magnitude 10] [--noiseless] [--threads 2] [--precision 32|64]

The set-up uses OOPAO's public API only, with the sampling of the lgswfs end-to-end loops of
``config/config.yaml`` (``closed_loop.systems``):

==============  ===  ===  ==========  ===========  =======  =====
case            D/m  N    tel. px     DM           modes    WFS
==============  ===  ===  ==========  ===========  =======  =====
pwfs_ngs_8m     8    16   64 (4 N)    17 × 17      200      ``Pyramid``, 4 λ/D, K points
pwfs_ngs_16m    16   32   128 (4 N)   33 × 33      700      ``Pyramid``, 4 λ/D, K points
sh_lgs_8m       8    16   256 (16 N)  17 × 17      200      ``ShackHartmann`` + LGS, 0.5″, 5″
sh_lgs_16m      16   32   512 (16 N)  33 × 33      700      ``ShackHartmann`` + LGS, 0.5″, 10″
==============  ===  ===  ==========  ===========  =======  =====

- ``Telescope``: no central obstruction, 1 ms sampling; a 589 nm (``"Na"`` band) ``Source``.
- ``Atmosphere``: one layer at 0 m, r0 = 0.15 m at 500 nm, L0 = 25 m, wind 0 (a static screen;
  ``atm.update()`` is never called), built with ``compute_covariance=False`` (the covariance
  matrices only serve to extend a moving screen).
- ``DeformableMirror``: Fried geometry (N + 1 actuators across), mechanical coupling 0.35 and
  the valid actuators of lgswfs (within D/2 + 0.3 pitch of the centre, ``actuator_selection``;
  OOPAO's default, D/2 + 0.7533 pitch, keeps more); OOPAO stores its influence functions as a
  dense (pixels², actuators) matrix.
- ``pwfs_ngs``: ``Pyramid(nSubap=N, modulation=4, lightRatio=0.5, postProcessing="fullFrame",
  nTheta_user_defined=K)``, K = ``--n-modulation-points`` (default 52, lgswfs's default for 4 λ/D:
  4⌈4π⌉; OOPAO's own default would be 4⌈2π·4/4⌉ = 28). ``"fullFrame"`` gives the four-pupil
  signal lgswfs's loop uses (its ``reduced_intensity``) rather than slopes maps. OOPAO's pyramid
  takes point sources only (an ``Na_profile`` is ignored by it), so there is no ``pwfs_lgs`` case.
- ``sh_lgs``: ``ShackHartmann(nSubap=N, lightRatio=0.5, is_geometric=False, pixel_scale=0.5,
  n_pixel_per_subaperture=FoV/0.5)`` with the sodium LGS of ``tools/oopao_sh_frame.py``
  (``Source(..., laser_coordinates=(0, D/2), Na_profile=..., fwhm_spot_up=1.0)``; OOPAO rounds the
  pixel to 4 × λ/(2d) = 0.486″, see that script). The atmosphere sees the LGS at its mean sodium
  altitude (cone effect, an interpolation of the screen even for a ground layer).

One iteration, timed after ``--warmup`` untimed ones, ``--repeats`` times (the median is
``frame_ms``)::

    src ** atm * tel * dm * wfs          # reset the source, atmosphere, pupil, DM, WFS (+ camera)
    u -= gain * (R @ wfs.signal)         # reconstruction and integrator (gain 0.3)
    dm.coefs = M2C @ u                   # modal -> zonal DM update (OOPAO recomputes dm.OPD)

``src ** atm`` is OOPAO 1.0's re-propagation (``**`` resets the source's OPD: the ``*`` chain
alone would keep adding the DM to the previous OPD). R is a random (n_modes, n_signals) matrix and
M2C a random (n_actuators, n_modes) one, scaled so that the DM stays at the nanometre level: the
timing only needs the matrix products, no calibration is made. ``wfs_ms`` is the median of the
propagation alone, ``control_ms`` of the reconstruction + DM update. With the default noise the
WFS camera has photon noise and 2 e⁻ read-out noise (``--magnitude``; ``--noiseless`` turns both
off), like lgswfs's noisy loops. ``setup_s`` is the construction of the telescope, source,
atmosphere, DM and WFS (OOPAO computes the reference signal, valid pixels and LGS kernels there).

Threads: at most ``--threads`` (default 2): ``OMP_NUM_THREADS`` and friends are set before NumPy
is imported, ``Pyramid.nJobs``, ``ShackHartmann.fft_workers``, ``Atmosphere.fft_workers`` and the
DM's ``nJobs``/``nThreads`` are set to it.

OOPAO's own messages go to stderr; stdout gets one JSON line::

    {"case": ..., "frame_ms": ..., "setup_s": ..., "n_signals": ..., "tool": "oopao", ...}
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import statistics
import sys
import time
from importlib.metadata import version
from pathlib import Path

CASES: dict[str, dict] = {
    "pwfs_ngs_8m": {"wfs": "pyramid", "D": 8.0, "N": 16, "pixels": 4, "n_modes": 200},
    "pwfs_ngs_16m": {"wfs": "pyramid", "D": 16.0, "N": 32, "pixels": 4, "n_modes": 700},
    "sh_lgs_8m": {"wfs": "sh", "D": 8.0, "N": 16, "pixels": 16, "n_modes": 200, "fov": 5.0},
    "sh_lgs_16m": {"wfs": "sh", "D": 16.0, "N": 32, "pixels": 16, "n_modes": 700, "fov": 10.0},
}
"""Case → WFS kind, diameter m, subapertures (pyramid pixels) across, telescope pixels per
subaperture, modes, SH field of view arcsec."""

MODULATION_LAMBDA_OVER_D = 4.0
PIXEL_SCALE_ARCSEC = 0.5
COUPLING = 0.35
VALID_ACTUATOR_MARGIN = 0.3
"""Valid actuators within D/2 + this × pitch of the centre (lgswfs's ``valid_actuator_margin``)."""
GAIN = 0.3
RON_ELECTRONS = 2.0
THREAD_VARIABLES = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "NUMEXPR_MAX_THREADS",
    "NUMBA_NUM_THREADS",
)


def run(
    case: str,
    repeats: int = 20,
    warmup: int = 3,
    n_modulation_points: int = 52,
    na_profile: Path | None = None,
    magnitude: float = 10.0,
    noiseless: bool = False,
    threads: int = 2,
    seed: int = 0,
) -> dict:
    """Build the OOPAO loop of a case and time one iteration.

    Parameters
    ----------
    case : str
        Key of :data:`CASES`.
    repeats : int
        Timed iterations (the median is reported).
    warmup : int
        Untimed iterations first.
    n_modulation_points : int
        Pyramid modulation points (``nTheta_user_defined``).
    na_profile : pathlib.Path, optional
        Sodium profile JSON (``altitudes_m``, ``weights``; default: lgswfs's stand-in).
    magnitude : float
        Guide-star magnitude (the flux does not change the cost).
    noiseless : bool
        No photon and read-out noise on the WFS camera.
    threads : int
        Threads for OOPAO's FFTs and joblib pools.
    seed : int
        Seed of the random reconstructor and M2C.

    Returns
    -------
    dict
        The measurements (see the module docstring).
    """
    import numpy as np
    from OOPAO.Atmosphere import Atmosphere
    from OOPAO.DeformableMirror import DeformableMirror
    from OOPAO.Source import Source
    from OOPAO.Telescope import Telescope

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from oopao_sh_frame import load_profile, peak_rss_gb

    c = CASES[case]
    D, N, n_modes = c["D"], c["N"], c["n_modes"]
    resolution = N * c["pixels"]
    pitch = D / N
    notes = []
    t0 = time.perf_counter()
    tel = Telescope(resolution=resolution, diameter=D, samplingTime=1e-3, centralObstruction=0.0)
    if c["wfs"] == "sh":
        h, w, profile_note = load_profile(na_profile)
        launch = [0.0, D / 2]
        src = Source(
            optBand="Na",
            magnitude=magnitude,
            laser_coordinates=launch,
            Na_profile=np.array([h, w]),
            fwhm_spot_up=1.0,
        )
        notes += [f"Na profile: {profile_note}", f"launch {launch} m, beam 1.0″"]
    else:
        src = Source(optBand="Na", magnitude=magnitude)
    src * tel
    atm = Atmosphere(
        telescope=tel,
        r0=0.15,
        L0=25.0,
        windSpeed=[0.0],
        fractionalR0=[1.0],
        windDirection=[0.0],
        altitude=[0.0],
    )
    atm.fft_workers = threads
    atm.initializeAtmosphere(tel, compute_covariance=False)
    dm = DeformableMirror(
        telescope=tel,
        nSubap=N,
        mechCoupling=COUPLING,
        actuator_selection=[-pitch, D / 2 + VALID_ACTUATOR_MARGIN * pitch + 1e-9],
        nJobs=threads,
        nThreads=threads,
        print_dm_properties=False,
    )
    if c["wfs"] == "pyramid":
        from OOPAO.Pyramid import Pyramid

        wfs = Pyramid(
            nSubap=N,
            telescope=tel,
            modulation=MODULATION_LAMBDA_OVER_D,
            lightRatio=0.5,
            postProcessing="fullFrame",
            nTheta_user_defined=n_modulation_points,
        )
        wfs.nJobs = threads
    else:
        from OOPAO.ShackHartmann import ShackHartmann

        wfs = ShackHartmann(
            nSubap=N,
            telescope=tel,
            lightRatio=0.5,
            is_geometric=False,
            pixel_scale=PIXEL_SCALE_ARCSEC,
            n_pixel_per_subaperture=int(round(c["fov"] / PIXEL_SCALE_ARCSEC)),
        )
        wfs.fft_workers = threads
    setup = time.perf_counter() - t0
    if not noiseless:
        wfs.cam.photonNoise = True
        wfs.cam.readoutNoise = RON_ELECTRONS

    n_signals = int(wfs.nSignal)
    n_act = int(dm.nValidAct)
    rng = np.random.default_rng(seed)
    # random matrices of the right shapes; amplitudes keep the DM OPD at the nm level
    R = rng.standard_normal((n_modes, n_signals)) * (1e-9 / np.sqrt(n_signals))
    M2C = rng.standard_normal((n_act, n_modes)) / np.sqrt(n_modes)
    u = np.zeros(n_modes)
    dm.coefs = 0

    wfs_ms, control_ms, frame_ms = [], [], []
    for i in range(warmup + repeats):
        t0 = time.perf_counter()
        src**atm * tel * dm * wfs
        t1 = time.perf_counter()
        u -= GAIN * (R @ wfs.signal)
        dm.coefs = M2C @ u
        t2 = time.perf_counter()
        if i >= warmup:
            wfs_ms.append(1e3 * (t1 - t0))
            control_ms.append(1e3 * (t2 - t1))
            frame_ms.append(1e3 * (t2 - t0))
    residual_nm = float(np.std(src.OPD[tel.pupil]) * 1e9)
    if not np.all(np.isfinite(wfs.signal)):
        raise RuntimeError(f"{case}: non-finite WFS signal")

    result = {
        "case": case,
        "frame_ms": round(statistics.median(frame_ms), 2),
        "setup_s": round(setup, 3),
        "n_signals": n_signals,
        "tool": "oopao",
        "oopao_version": version("oopao"),
        "ms_min": round(min(frame_ms), 2),
        "wfs_ms": round(statistics.median(wfs_ms), 2),
        "control_ms": round(statistics.median(control_ms), 3),
        "repeats": repeats,
        "warmup": warmup,
        "diameter_m": D,
        "n_subapertures": N,
        "telescope_resolution": resolution,
        "n_actuators": n_act,
        "n_modes": n_modes,
        "noise": "none" if noiseless else f"photon + {RON_ELECTRONS} e- RON",
        "residual_opd_nm": round(residual_nm, 1),
        "precision_bits": 32 if wfs.precision is np.float32 else 64,
        "threads": threads,
        "peak_rss_gb": round(peak_rss_gb(), 3),
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }
    if c["wfs"] == "pyramid":
        result["n_modulation_points"] = int(wfs.nTheta)
        result["modulation_lambda_over_d"] = MODULATION_LAMBDA_OVER_D
        result["fft_size"] = int(wfs.resolution)
        result["samples_per_lambda_over_d"] = round(float(wfs.zeroPaddingFactor), 3)
        result["n_valid_pixels_per_pupil"] = n_signals // 4  # fullFrame: the 4 pupils' pixels
        notes.append(
            f"pyramid: {wfs.nTheta} modulation points at {MODULATION_LAMBDA_OVER_D} λ/D, "
            f"{wfs.resolution}² FFTs ({wfs.zeroPaddingFactor:.2f} samples per λ/D) of the "
            f"{resolution}² telescope pupil, postProcessing fullFrame"
        )
    else:
        sh_data = wfs.sh_data["src_0"]
        result["n_valid_subapertures"] = int(sh_data.nValidSubaperture)
        result["pixel_scale_arcsec"] = round(float(wfs.pixel_scale), 5)
        result["n_pixels"] = int(wfs.n_pix_subap)
        result["fov_arcsec"] = round(float(wfs.pixel_scale * wfs.n_pix_subap), 3)
        result["kernel_samples"] = int(sh_data.spot_kernel_elongation_fft.shape[1])
        result["n_sodium_slices"] = int(src.Na_profile.shape[1])
        notes.append(
            f"SH: {wfs.pixel_scale:.4f}″ pixels (requested {PIXEL_SCALE_ARCSEC}″), "
            f"{wfs.n_pix_subap} per subaperture, LGS kernels of "
            f"{result['kernel_samples']}² samples"
        )
    result["notes"] = "; ".join(notes)
    return result


def main(argv: list[str] | None = None) -> None:
    """Parse the command line, run one case, print one JSON line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).
    """
    if argv is None:
        argv = sys.argv[1:]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=list(CASES), required=True)
    parser.add_argument("--repeats", type=int, default=20, help="timed iterations")
    parser.add_argument("--warmup", type=int, default=3, help="untimed iterations first")
    parser.add_argument(
        "--n-modulation-points", type=int, default=52, help="pyramid nTheta_user_defined"
    )
    parser.add_argument("--na-profile", type=Path, help="JSON with altitudes_m and weights")
    parser.add_argument("--magnitude", type=float, default=10.0, help="guide-star magnitude")
    parser.add_argument("--noiseless", action="store_true", help="no photon or read-out noise")
    parser.add_argument("--threads", type=int, default=2, help="threads at most")
    parser.add_argument(
        "--precision", choices=["32", "64"], help="OOPAO_PRECISION (default: OOPAO's, 64)"
    )
    args = parser.parse_args(argv)
    # before NumPy (and OOPAO) are imported: their thread pools are sized at import
    for var in THREAD_VARIABLES:
        os.environ[var] = str(args.threads)
    if args.precision:
        os.environ["OOPAO_PRECISION"] = args.precision  # read when OOPAO builds its objects
    with contextlib.redirect_stdout(sys.stderr):
        result = run(
            args.case,
            repeats=args.repeats,
            warmup=args.warmup,
            n_modulation_points=args.n_modulation_points,
            na_profile=args.na_profile,
            magnitude=args.magnitude,
            noiseless=args.noiseless,
            threads=args.threads,
        )
    print(json.dumps(result, ensure_ascii=False), flush=True)


if __name__ == "__main__":
    main()
