"""Time one OOPAO Shack-Hartmann detector frame, for comparison with ``lgswfs.shack_hartmann.diffractive``.

Run it with the interpreter of a separate virtual environment that has OOPAO installed (never
install OOPAO into the lgswfs environment)::

    /work/oopao-venv/bin/python tools/oopao_sh_frame.py [--source ngs|lgs|both] [--repeats 20]

The set-up uses OOPAO's public API only: a telescope of ``pixels * n_subapertures`` pixels across
(D = 16 m, no central obstruction, 1 ms sampling), a 589 nm ("Na" band) source and a diffractive
``ShackHartmann`` (``is_geometric=False``, ``lightRatio=0.5``) with ``pixel_scale=0.5`` and
``n_pixel_per_subaperture=20``. OOPAO ties the pixel scale to its FFT sampling: the lenslet
spots are computed at λ/(2d) (zero-padding factor 2, 0.1215″ at 589 nm for d = 0.5 m) and binned
by an integer factor, so the requested 0.5″ becomes 4 × 0.1215 = 0.486″ and the field of view
20 × 0.486 = 9.72″ (OOPAO prints a warning). The sources are

``ngs``
    a point source at infinity;
``lgs``
    ``Source(..., laser_coordinates=..., Na_profile=..., fwhm_spot_up=1.0)``: a laser launched from
    the pupil edge (default (0, 8) m, which puts the launcher on the same side of the detector
    frame as lgswfs's launcher at position angle −90°) with a 1″ beam. OOPAO ships no default
    sodium profile; the default here reproduces lgswfs's stand-in (``config/config.yaml``,
    ``lgs.sodium_profile``: a uniform 80-100 km layer with 30 % of the column in a 1 km FWHM
    Gaussian peak at 90 km, 41 slices, return ∝ density / h²), or ``--na-profile`` reads
    ``{"altitudes_m": [...], "weights": [...]}`` from a JSON file. OOPAO builds each valid
    subaperture's elongated kernel in the image plane (a sum of one 2-D Gaussian per sodium
    slice, wings below 5 % of the peak set to zero) on a grid of
    max(elongation, n_pixel_per_subaperture × binning) samples of λ/(2d) (80 × 0.1215″ = 9.72″
    here), and convolves the zero-padded lenslet spot with it by FFT at every frame, before
    binning and cropping to the detector pixels.

What is timed, after ``--warmup`` untimed frames, is ``src * tel * wfs`` with a flat wavefront
(OOPAO's propagation of one frame: lenslet FFTs, LGS convolution, binning, detector frame,
noiseless camera read-out and centroiding), ``--repeats`` times; the median is ``ms_per_frame``.
``ms_spots_only`` is the median of ``wfs.wfs_measure(..., integrate=False)`` (the same without the
camera read-out and the centroiding, closer to what lgswfs's ``SpotModel.images`` computes).
``setup_s`` is the telescope, source and ``ShackHartmann`` construction (OOPAO computes the LGS
kernels, the reference slopes and the slope units there).

OOPAO's own messages go to stderr; stdout gets one JSON line per source kind::

    {"tool": "oopao", "source": "ngs"|"lgs", "ms_per_frame": ..., "setup_s": ...,
     "n_valid_subapertures": ..., "pixel_scale_arcsec": ..., "n_pixels": ..., "notes": "...", ...}

With ``--source both`` (the default) each source kind runs in a fresh subprocess of this script.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np

ARCSEC_PER_RAD = 180.0 / np.pi * 3600.0


def peak_rss_gb() -> float:
    """Peak resident set size of this process so far.

    Returns
    -------
    float
        GB (10⁹ bytes); Linux reports ``ru_maxrss`` in KiB.
    """
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024 / 1e9


def stand_in_profile(n_slices: int = 41) -> tuple[np.ndarray, np.ndarray]:
    """lgswfs's stand-in sodium profile, sliced as ``lgswfs.lgs.guide_star.from_config`` slices it.

    Uniform density over 80-100 km plus 30 % of the column in a Gaussian peak (FWHM 1 km) at
    90 km; ``n_slices`` equal slices of 80-100 km, each weighted by the density integrated over
    it (trapezoid on a 64× finer grid) divided by h², normalised to a unit sum.

    Parameters
    ----------
    n_slices : int
        Number of sodium slices.

    Returns
    -------
    altitudes : numpy.ndarray
        Slice centres, m, shape (n_slices,), increasing.
    weights : numpy.ndarray
        Return fractions, shape (n_slices,), summing to 1.
    """
    bottom, top, peak, fwhm, fraction = 80.0, 100.0, 90.0, 1.0, 0.3
    lo, hi = min(bottom, peak - 3 * fwhm), max(top, peak + 3 * fwhm)
    edges = np.linspace(lo, hi, n_slices + 1)
    fine = np.linspace(lo, hi, 64 * n_slices + 1)
    sigma = fwhm / (2 * np.sqrt(2 * np.log(2)))
    gauss = np.exp(-0.5 * ((fine - peak) / sigma) ** 2) / (sigma * np.sqrt(2 * np.pi))
    flat = ((fine >= bottom) & (fine <= top)) / (top - bottom)
    density = (1 - fraction) * flat + fraction * gauss
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (density[1:] + density[:-1]) * np.diff(fine))])
    w = np.diff(np.interp(edges, fine, cum))
    h_km = 0.5 * (edges[1:] + edges[:-1])
    w = w / h_km**2
    return h_km * 1e3, w / w.sum()


def load_profile(path: Path | None) -> tuple[np.ndarray, np.ndarray, str]:
    """The sodium profile to give OOPAO.

    Parameters
    ----------
    path : pathlib.Path, optional
        JSON file with ``altitudes_m`` and ``weights``; None for :func:`stand_in_profile`.

    Returns
    -------
    altitudes : numpy.ndarray
        m, increasing.
    weights : numpy.ndarray
        Normalised to a unit sum.
    description : str
        Where the profile comes from.
    """
    if path is None:
        h, w = stand_in_profile()
        return h, w, "lgswfs stand-in (top hat 80-100 km + 30 % peak at 90 km, 41 slices, /h²)"
    data = json.loads(Path(path).read_text())
    h = np.asarray(data["altitudes_m"], dtype=float)
    w = np.asarray(data["weights"], dtype=float)
    order = np.argsort(h)
    return h[order], w[order] / w.sum(), f"{len(h)} slices from {path}"


def run(
    source: str,
    repeats: int = 20,
    warmup: int = 1,
    diameter: float = 16.0,
    n_subapertures: int = 32,
    pixels: int = 8,
    pixel_scale: float = 0.5,
    n_pixels: int = 20,
    launch: tuple[float, float] = (0.0, 8.0),
    beam_fwhm: float = 1.0,
    na_profile: Path | None = None,
) -> dict:
    """Build the OOPAO telescope, source and Shack-Hartmann and time one frame.

    Parameters
    ----------
    source : {"ngs", "lgs"}
        Guide star kind.
    repeats : int
        Timed frames (the median is reported).
    warmup : int
        Untimed frames first.
    diameter : float
        Telescope diameter, m.
    n_subapertures : int
        Subapertures across the pupil.
    pixels : int
        Pupil pixels per subaperture.
    pixel_scale : float
        Requested detector pixel, arcsec (OOPAO rounds it to a multiple of λ/(2d)).
    n_pixels : int
        Detector pixels across a subaperture (``n_pixel_per_subaperture``).
    launch : tuple of float
        ``laser_coordinates`` of the launch telescope, m (LGS only).
    beam_fwhm : float
        ``fwhm_spot_up``, arcsec (LGS only).
    na_profile : pathlib.Path, optional
        Sodium profile JSON (see :func:`load_profile`; LGS only).

    Returns
    -------
    dict
        The measurements (see the module docstring).
    """
    from OOPAO.ShackHartmann import ShackHartmann
    from OOPAO.Source import Source
    from OOPAO.Telescope import Telescope

    profile_note = ""
    t0 = time.perf_counter()
    tel = Telescope(
        resolution=n_subapertures * pixels,
        diameter=diameter,
        samplingTime=1e-3,
        centralObstruction=0.0,
    )
    if source == "lgs":
        h, w, profile_note = load_profile(na_profile)
        src = Source(
            optBand="Na",
            magnitude=8,
            laser_coordinates=list(launch),
            Na_profile=np.array([h, w]),
            fwhm_spot_up=beam_fwhm,
        )
    else:
        src = Source(optBand="Na", magnitude=8)
    src * tel
    wfs = ShackHartmann(
        nSubap=n_subapertures,
        telescope=tel,
        lightRatio=0.5,
        is_geometric=False,
        pixel_scale=pixel_scale,
        n_pixel_per_subaperture=n_pixels,
    )
    setup = time.perf_counter() - t0

    sh_data = wfs.sh_data["src_0"]
    for _ in range(warmup):
        src * tel * wfs
    frame_ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        src * tel * wfs
        frame_ms.append(1e3 * (time.perf_counter() - t0))
    spots_ms = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        wfs.wfs_measure(src=src, sh_data=sh_data, phase_in=src.phase, integrate=False)
        spots_ms.append(1e3 * (time.perf_counter() - t0))
    spots = np.asarray(wfs.maps_intensity)

    lambda_over_2d = src.wavelength / (diameter / n_subapertures) / 2 * ARCSEC_PER_RAD
    notes = [
        f"pixel {wfs.pixel_scale:.4f}″ = {wfs.binning_pixel_scale} × λ/(2d) = "
        f"{wfs.binning_pixel_scale} × {lambda_over_2d:.4f}″ (requested {pixel_scale}″)",
        f"FoV {wfs.pixel_scale * wfs.n_pix_subap:.2f}″",
        f"lenslet FFT {wfs.n_pix_lenslet_init}² (field {wfs.n_pix_lenslet_init * lambda_over_2d:.2f}″)",
        f"precision {np.dtype(wfs.precision).name}",
    ]
    result = {
        "tool": "oopao",
        "oopao_version": version("oopao"),
        "source": source,
        "ms_per_frame": round(statistics.median(frame_ms), 2),
        "ms_min": round(min(frame_ms), 2),
        "ms_spots_only": round(statistics.median(spots_ms), 2),
        "repeats": repeats,
        "setup_s": round(setup, 3),
        "n_valid_subapertures": int(sh_data.nValidSubaperture),
        "pixel_scale_arcsec": round(float(wfs.pixel_scale), 5),
        "n_pixels": int(wfs.n_pix_subap),
        "fov_arcsec": round(float(wfs.pixel_scale * wfs.n_pix_subap), 3),
        "image_shape": list(spots.shape),
        "image_dtype": str(spots.dtype),
        "precision_bits": 32 if wfs.precision is np.float32 else 64,
        "peak_rss_gb": round(peak_rss_gb(), 3),
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }
    if source == "lgs":
        kernel = sh_data.spot_kernel_elongation_fft
        result["kernel_samples"] = int(kernel.shape[1])
        result["kernel_field_arcsec"] = round(kernel.shape[1] * lambda_over_2d, 3)
        result["max_elongation_arcsec"] = round(float(wfs.max_elongation_arcsec), 3)
        result["n_sodium_slices"] = int(src.Na_profile.shape[1])
        # the slice positions OOPAO used (λ/(2d) units, relative to the kernel centre, which is
        # the middle slice of the profile); recomputed after the timing (this takes seconds)
        sx, sy, _, _ = wfs.get_convolution_spot(src=src, sh_data=sh_data)
        sx, sy = sx * wfs.pixel_scale_init, sy * wfs.pixel_scale_init
        length = np.hypot(sx.max(1) - sx.min(1), sy.max(1) - sy.min(1))
        result["max_spot_length_arcsec"] = round(float(length.max()), 3)
        result["max_offset_arcsec"] = round(float(np.hypot(sx, sy).max()), 3)
        wraps = result["max_offset_arcsec"] + beam_fwhm / 2 > result["kernel_field_arcsec"] / 2
        notes += [
            f"LGS: FFT convolution of each spot with an image-plane kernel of {kernel.shape[1]}² "
            f"samples ({result['kernel_field_arcsec']}″, circular), max elongation "
            f"{result['max_elongation_arcsec']}″ (OOPAO's max_elongation_arcsec), slice "
            f"positions: longest spot {result['max_spot_length_arcsec']}″, farthest slice "
            f"{result['max_offset_arcsec']}″ from the kernel centre (the middle slice)"
            + (", so its edge can wrap around the kernel field" if wraps else "")
            + "; kernel wings < 5 % of its peak zeroed",
            f"Na profile: {profile_note}",
            f"launch {list(launch)} m, beam {beam_fwhm}″",
        ]
    result["notes"] = "; ".join(notes)
    return result


def main(argv: list[str] | None = None) -> None:
    """Parse the command line, run, print one JSON line per source kind.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: ``sys.argv[1:]``).
    """
    if argv is None:
        argv = sys.argv[1:]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", choices=["ngs", "lgs", "both"], default="both")
    parser.add_argument("--repeats", type=int, default=20, help="timed frames")
    parser.add_argument("--warmup", type=int, default=1, help="untimed frames first")
    parser.add_argument("--diameter", type=float, default=16.0, help="telescope diameter, m")
    parser.add_argument("--n-subapertures", type=int, default=32, help="subapertures across")
    parser.add_argument("--pixels", type=int, default=8, help="pupil pixels per subaperture")
    parser.add_argument("--pixel-scale", type=float, default=0.5, help="requested pixel, arcsec")
    parser.add_argument("--n-pixels", type=int, default=20, help="detector pixels per subaperture")
    parser.add_argument(
        "--launch",
        type=float,
        nargs=2,
        default=(0.0, 8.0),
        metavar=("X", "Y"),
        help="laser_coordinates of the launch telescope, m",
    )
    parser.add_argument("--beam-fwhm", type=float, default=1.0, help="LGS beam FWHM, arcsec")
    parser.add_argument("--na-profile", type=Path, help="JSON with altitudes_m and weights")
    parser.add_argument(
        "--precision", choices=["32", "64"], help="OOPAO_PRECISION (default: OOPAO's, 64)"
    )
    args = parser.parse_args(argv)
    if args.precision:
        os.environ["OOPAO_PRECISION"] = args.precision  # read when OOPAO builds its objects
    if args.source == "both":  # each source kind in a fresh process
        for kind in ("ngs", "lgs"):
            sub = [a for a in argv if a not in ("both", "--source", "--source=both")]
            cmd = [sys.executable, __file__, *sub, "--source", kind]
            out = subprocess.run(cmd, check=True, stdout=subprocess.PIPE, text=True).stdout
            print(out.strip().splitlines()[-1], flush=True)
        return
    with contextlib.redirect_stdout(sys.stderr):
        result = run(
            args.source,
            repeats=args.repeats,
            warmup=args.warmup,
            diameter=args.diameter,
            n_subapertures=args.n_subapertures,
            pixels=args.pixels,
            pixel_scale=args.pixel_scale,
            n_pixels=args.n_pixels,
            launch=tuple(args.launch),
            beam_fwhm=args.beam_fwhm,
            na_profile=args.na_profile,
        )
    print(json.dumps(result, ensure_ascii=False), flush=True)


if __name__ == "__main__":
    main()
