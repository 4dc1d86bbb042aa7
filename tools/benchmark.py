"""Benchmarks of lgswfs building blocks.

Usage (from the repository root, with the lgswfs environment)::

    python tools/benchmark.py kl [--case 16m|40m|all] [--oopao-python PYTHON] [--json out.json]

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
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

CASES: dict[str, tuple[float, int, int, int]] = {
    "16m": (16.0, 32, 8, 700),
    "40m": (40.0, 80, 4, 4000),
    "40m8": (40.0, 80, 8, 4000),
}
"""Case name → (diameter m, subapertures across, pupil pixels per subaperture, modes)."""

OOPAO_SCRIPT = Path(__file__).with_name("oopao_kl_basis.py")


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
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p_kl = sub.add_parser("kl", help="KL modal basis (lgswfs, optionally OOPAO)")
    p_kl.add_argument("--case", choices=["16m", "40m", "all"], default="16m")
    p_kl.add_argument("--oopao-python", help="python of an environment with oopao installed")
    p_kl.add_argument("--json", type=Path, help="also save the results to this JSON file")
    args = parser.parse_args(argv)
    cases = list(CASES) if args.case == "all" else [args.case]
    results = kl(cases, args.oopao_python)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    main()
