"""Benchmarks of lgswfs building blocks.

Usage (from the repository root, with the lgswfs environment)::

    python tools/benchmark.py kl [--case 16m|40m|all] [--oopao-python PYTHON] [--json out.json]
    python tools/benchmark.py sh [--repeats 20] [--oopao-python PYTHON] [--oopao-precision 32|64]
                                 [--json out.json]
    python tools/benchmark.py pwfs [--repeats 20] [--reference-ms 318] [--json out.json]

``kl`` times :func:`lgswfs.kl_basis.kl_basis` (2 FFT workers) for each case, each in a fresh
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
:meth:`lgswfs.shack_hartmann.SpotModel.images` with a flat wavefront, for the 16 m design of
``config/config.yaml`` (D = 16 m, 32 × 32 subapertures, 8 pupil samples per subaperture, 0.5″
pixels, 10″ field of view, 589 nm), once with a natural guide star and once with the configured
sodium LGS, each in a fresh subprocess: the median over ``--repeats`` frames after one warm-up
frame, and the set-up time (sensor, LGS and spot model). With ``--oopao-python``,
``tools/oopao_sh_frame.py`` builds the same sensor with OOPAO (its pixel scale is rounded to a
multiple of λ/(2d): 0.486″, field of view 9.72″) and the same sodium slices, and the ratios
OOPAO / lgswfs are printed.

``pwfs`` times one noiseless modulated pyramid frame, :meth:`lgswfs.pyramid.PyramidModel.frame`
(2 FFT workers), in a fresh subprocess: the median over ``--repeats`` frames after one warm-up
frame, and the set-up time (the model, its flat frame and valid pixels). The setting is that of
OOPAO's reference time on this machine: D = 16 m, 32 × 32 pixels per pupil image, 8 pupil samples
per pixel (256 × 256 pupil, 512 × 512 FFTs), modulation 3 λ/D with 20 points, 589 nm; the
wavefront is a fixed random phase (1 rad RMS per pupil pixel; the cost does not depend on it).
OOPAO is not run: ``--reference-ms`` (default :data:`PWFS_OOPAO_REFERENCE_MS`) is its time per
frame at this setting, and the ratio reference / lgswfs is printed. Note that 20 points are too
few at 3 λ/D for a converged tip (3.3 % off, ``tests/test_pyramid.py``); lgswfs's default is 40.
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
    from lgswfs.deformable_mirror import DeformableMirror
    from lgswfs.kl_basis import kl_basis
    from lgswfs.pupil import PupilGrid
    from lgswfs.turbulence import r0_at_wavelength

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

    from lgswfs.config import validate_config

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

    from lgswfs.lgs import from_config
    from lgswfs.shack_hartmann import ShackHartmann, spot_model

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

    from lgswfs.pyramid import Pyramid, pyramid_model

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


def write_sodium_profile(path: Path) -> None:
    """Write the sodium slices of the configured LGS as JSON for ``tools/oopao_sh_frame.py``.

    Parameters
    ----------
    path : pathlib.Path
        Output file: ``{"altitudes_m": [...], "weights": [...]}``.
    """
    from lgswfs.lgs import from_config

    guide_star = from_config(load_config()["lgs"], SH_DESIGN[0])
    data = {"altitudes_m": guide_star.altitudes.tolist(), "weights": guide_star.weights.tolist()}
    path.write_text(json.dumps(data) + "\n")


def run_json(command: list[str]) -> dict:
    """Run a command and parse the last line of its standard output as JSON.

    Parameters
    ----------
    command : list of str
        The command; its stderr is passed through.

    Returns
    -------
    dict
        The parsed line.
    """
    out = subprocess.run(command, check=True, stdout=subprocess.PIPE, text=True).stdout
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
    args = parser.parse_args(argv)
    if args.command == "sh":
        results = sh(args.repeats, args.oopao_python, args.oopao_precision)
    elif args.command == "pwfs":
        results = pwfs(args.repeats, args.reference_ms)
    else:
        cases = list(CASES) if args.case == "all" else [args.case]
        results = kl(cases, args.oopao_python)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
