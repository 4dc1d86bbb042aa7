"""Time OOPAO's KL modal basis, for comparison with ``lgswfs.optics.modal_basis``.

Run it with the interpreter of a separate virtual environment that has OOPAO installed (never
install OOPAO into the lgswfs environment)::

    python3 -m venv /work/oopao-venv
    /work/oopao-venv/bin/pip install oopao==1.0.0
    /work/oopao-venv/bin/python tools/oopao_kl_basis.py --diameter 16 --n-subapertures 32

The set-up uses OOPAO's public API only: a telescope of ``8 * n_subapertures`` pixels across
(no central obstruction, 1 ms sampling), a 589 nm ("Na" band) natural guide star, a one-layer
frozen atmosphere (r0 = 0.15 m at 500 nm, L0 = 25 m, ground layer, no wind) and a Fried-geometry
DM with (N+1)² actuators (mechanical coupling 0.35; OOPAO keeps those within D/2 + 0.7533 pitch
of the centre). The KL basis comes from ``OOPAO.calibration.compute_KL_modal_basis.
compute_KL_basis``, which always computes every mode the DM supports (piston removed); the first
``--n-modes`` columns are kept.

OOPAO's own messages go to stderr; stdout gets exactly one JSON line::

    {"tool": "oopao", "diameter_m": 16.0, "n_actuators": ..., "n_modes": ..., "seconds": ...,
     "peak_rss_gb": ..., ...}

``seconds`` times the KL computation only (``setup_seconds`` is the telescope, source,
atmosphere and DM); ``peak_rss_gb`` is the process's peak resident set size in GB (10⁹ bytes),
from ``resource.getrusage``, so it includes the set-up.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import resource
import sys
import time
from importlib.metadata import version


def peak_rss_gb() -> float:
    """Peak resident set size of this process so far.

    Returns
    -------
    float
        GB (10⁹ bytes); Linux reports ``ru_maxrss`` in KiB.
    """
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9


def run(diameter: float, n_subapertures: int, n_modes: int, pixels: int = 8) -> dict:
    """Build the OOPAO objects and time ``compute_KL_basis``.

    Parameters
    ----------
    diameter : float
        Telescope diameter, m.
    n_subapertures : int
        Subapertures across the pupil; the DM has ``n_subapertures + 1`` actuators across.
    n_modes : int
        Modes kept from OOPAO's basis (it computes all of them anyway).
    pixels : int
        Pupil pixels per subaperture.

    Returns
    -------
    dict
        The measurements (see the module docstring).
    """
    from OOPAO.Atmosphere import Atmosphere
    from OOPAO.calibration.compute_KL_modal_basis import compute_KL_basis
    from OOPAO.DeformableMirror import DeformableMirror
    from OOPAO.Source import Source
    from OOPAO.Telescope import Telescope

    t0 = time.perf_counter()
    tel = Telescope(
        resolution=n_subapertures * pixels,
        diameter=diameter,
        samplingTime=1e-3,
        centralObstruction=0.0,
    )
    ngs = Source(optBand="Na", magnitude=8)
    ngs * tel
    atm = Atmosphere(
        telescope=tel,
        r0=0.15,
        L0=25.0,
        windSpeed=[0.0],
        fractionalR0=[1.0],
        windDirection=[0.0],
        altitude=[0.0],
    )
    atm.initializeAtmosphere(tel)
    dm = DeformableMirror(telescope=tel, nSubap=n_subapertures, mechCoupling=0.35)
    setup = time.perf_counter() - t0

    t0 = time.perf_counter()
    m2c = compute_KL_basis(tel, atm, dm)
    seconds = time.perf_counter() - t0
    kept = m2c[:, :n_modes]
    return {
        "tool": "oopao",
        "oopao_version": version("oopao"),
        "diameter_m": float(diameter),
        "n_subapertures": int(n_subapertures),
        "resolution_px": int(tel.resolution),
        "n_actuators": int(dm.nValidAct),
        "n_modes": int(kept.shape[1]),
        "n_modes_computed": int(m2c.shape[1]),
        "seconds": round(seconds, 2),
        "setup_seconds": round(setup, 2),
        "peak_rss_gb": round(peak_rss_gb(), 3),
    }


def main(argv: list[str] | None = None) -> None:
    """Parse the command line, run, print one JSON line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--diameter", type=float, default=16.0, help="telescope diameter, m")
    parser.add_argument("--n-subapertures", type=int, default=32, help="subapertures across")
    parser.add_argument("--n-modes", type=int, default=700, help="modes kept")
    parser.add_argument("--pixels", type=int, default=8, help="pupil pixels per subaperture")
    args = parser.parse_args(argv)
    with contextlib.redirect_stdout(sys.stderr):
        result = run(args.diameter, args.n_subapertures, args.n_modes, args.pixels)
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
