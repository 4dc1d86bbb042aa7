"""Sensitivities of the 8 m pyramid with round Gaussian sources by the paper's route: the
unmodulated point-source interaction matrix times convolutional optical gains
(:mod:`lgswfs.pyramid.convolutional`), with the convolutional I_c as I0.

Usage: ``python tools/pwfs_convolutional.py [--config config/config.yaml] [--telescope 8m]
[--fwhm 0.1 0.2 0.5 1.0] [--pupil-samples N] [--no-local] [--no-ngs]``.

The modes are those of the ``modes`` stage for the telescope's config slice (computed in memory,
as :func:`lgswfs.stages.pwfs_lgs_convergence.convergence_study` does); the pyramid is the telescope's pyramid
design (``n_subapertures``, ``padding``, ``valid_pixel_threshold``) without modulation, with
``pupil_samples`` large enough that the largest source fits in the focal field, with touching
pupil images (default), or as given. Two calibrations: the unmodulated point source (D_point of the paper's route as the brief
states it) and, unless ``--no-ngs``, the design's modulated NGS pyramid (its ring as the
gains' reference; measured closer to the brute-force reference at 8 m, see
``tests/test_pyramid_convolutional.py``). Prints, per source, the mean s_RON and s_γ over modes
4…n of each route, the valid fraction f_ω (N_ph = f_ω × the pupil's photons) and the timings,
then the per-mode tables; with the local (geometric) model of the pipeline for comparison
unless ``--no-local``. Nothing is written.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import yaml

from lgswfs.estimation.sensitivity import least_squares_variances
from lgswfs.lgs.guide_star import LaserGuideStar
from lgswfs.optics.aperture import from_config as aperture_from_config
from lgswfs.pipeline.config import telescope_slice, validate_config
from lgswfs.pyramid import convolutional as pc
from lgswfs.pyramid.diffractive import Pyramid, mode_phases, pyramid_model
from lgswfs.pyramid.local import local_pyramid
from lgswfs.stages import modes as modes_stage
from lgswfs.stages.common import modal_basis
from lgswfs.units import FWHM_TO_SIGMA, RAD_TO_ARCSEC

LOST = 1e-3  # largest share of a source outside the focal field


def sensitivities(D: np.ndarray, i0: np.ndarray, n_sap: int) -> tuple[np.ndarray, np.ndarray]:
    """s_RON, s_γ per mode (paper Eq. 9, 10, least squares)."""
    v_ron, v_ph = least_squares_variances(D, [sp.identity(D.shape[0]), sp.diags(i0)])
    return np.sqrt(n_sap / v_ron), 1.0 / np.sqrt(v_ph)


def needed_pupil_samples(n_sub: int, fwhm_lambda_over_d: float, wavelength: float) -> int:
    """Smallest pupil_samples (≥ 4) whose focal field (±n_pup/2 λ/D) holds a round Gaussian
    with less than LOST of it outside (erf(H / (σ√2))² > 1 − LOST, plus 1 λ/D) and whose FFT
    grid needs no gap between the pupil images (the touching images of ``padding`` = 2: a gap
    changes the unmodulated pyramid by several per cent)."""
    from scipy.special import erfinv

    sigma = fwhm_lambda_over_d * FWHM_TO_SIGMA
    half = np.sqrt(2) * sigma * erfinv(np.sqrt(1 - LOST))
    ps = max(4, int(np.ceil(2 * (half + 1.0) / n_sub)))
    while Pyramid(1.0, n_sub, wavelength, 0.0, pupil_samples=ps).gap:
        ps += 1
    return ps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=Path("config/config.yaml"))
    ap.add_argument("--telescope", default="8m")
    ap.add_argument("--fwhm", type=float, nargs="+", default=[0.1, 0.2, 0.5, 1.0], help="arcsec")
    ap.add_argument("--pupil-samples", type=int, default=None)
    ap.add_argument("--no-local", action="store_true", help="skip the local model")
    ap.add_argument(
        "--no-ngs", action="store_true", help="skip the route on the modulated NGS matrix"
    )
    args = ap.parse_args()

    with open(args.config) as fh:
        cfg = validate_config(yaml.safe_load(fh))
    tel = telescope_slice(cfg, args.telescope)
    design = next(
        (p for p in cfg["pyramid"].values() if p["telescope"] == args.telescope), None
    ) or {"n_subapertures": tel["n_subapertures"]}
    diameter, wl = float(tel["diameter_m"]), float(tel["wavelength_sensing_m"])
    n_sub = int(design["n_subapertures"])
    lod_arcsec = wl / diameter * RAD_TO_ARCSEC
    ps = args.pupil_samples or max(
        needed_pupil_samples(n_sub, f / lod_arcsec, wl) for f in args.fwhm
    )

    t0 = time.perf_counter()
    mds = modes_stage.compute(tel, workers=1, progress=False)
    t_modes = time.perf_counter() - t0
    n_modes = mds.sizes["mode"]
    pyr = Pyramid(
        diameter,
        n_sub,
        wl,
        0.0,
        pupil_samples=ps,
        padding=design.get("padding", 2.0),
        aperture=aperture_from_config({"diameter_m": diameter, **tel}),
    )
    valid_threshold = design.get("valid_pixel_threshold", 0.5)
    t0 = time.perf_counter()
    model = pyramid_model(pyr, valid_threshold=valid_threshold, workers=1)
    phases = mode_phases(modal_basis(mds), pyr)
    t_setup = time.perf_counter() - t0
    print(
        f"{args.telescope}: D = {diameter:g} m, {n_sub} × {n_sub} pixels, {n_modes} modes, "
        f"λ/D = {lod_arcsec:.4f}″, pupil_samples {ps} (n_fft {pyr.n_fft}), "
        f"{model.n_sap} valid pixels per image"
    )
    print(f"timings: modes {t_modes:.1f} s, point model + mode maps {t_setup:.1f} s")
    # the calibrations: the unmodulated point source (the brief's D_point) and the design's
    # modulated NGS pyramid (same valid pixels), each with its own source as reference
    calibrations = {"unmodulated": model}
    if not args.no_ngs and design.get("modulation_lambda_over_d", 0.0) > 0:
        r = float(design["modulation_lambda_over_d"])
        calibrations[f"NGS R = {r:g} λ/D"] = pyramid_model(
            dataclasses.replace(pyr, modulation_lambda_over_d=r),
            valid_pixels=model.valid_pixels,
            workers=1,
        )
    point_matrices = {}
    for name, m in calibrations.items():
        t0 = time.perf_counter()
        point_matrices[name] = m.jacobian(phases)
        t = time.perf_counter() - t0
        s = sensitivities(point_matrices[name], m.i0.astype(float), m.n_sap)
        print(
            f"D_point, {name} (exact Jacobian, {m.sensor.n_points} source points): {t:.1f} s; "
            f"with its own I0, mean s_RON {s[0][3:].mean():.4f}, s_γ {s[1][3:].mean():.4f} "
            f"over modes 4…{n_modes}"
        )

    dm = None if args.no_local else modal_basis(mds).mirror
    rows: dict[str, dict[float, tuple]] = {name: {} for name in calibrations}
    for fwhm in args.fwhm:
        lgs = LaserGuideStar.gaussian_spot(fwhm)
        t0 = time.perf_counter()
        image = pc.full_aperture_image(
            lgs, diameter, wl, pyr.n_fft, pyr.samples_per_lambda_over_d, max_lost_fraction=LOST
        )
        src = pc.source_from_image(pyr, image)
        i0, f_src = pc.reference_intensity(model, src)
        t_src = time.perf_counter() - t0
        print(
            f"FWHM {fwhm:g}″ ({fwhm / lod_arcsec:.1f} λ/D): f_ω {f_src:.4f}, "
            f"image + TF {t_src:.2f} s"
        )
        for name, m in calibrations.items():
            t0 = time.perf_counter()
            D, g = pc.convolutional_interaction_matrix(
                m, phases, src, point_matrix=point_matrices[name]
            )
            t_gain = time.perf_counter() - t0
            s_ron, s_gamma = sensitivities(D, i0, model.n_sap)
            rows[name][fwhm] = (s_ron, s_gamma, g)
            print(
                f"    route on {name:16s}: mean s_RON {s_ron[3:].mean():.4f}, s_γ "
                f"{s_gamma[3:].mean():.4f} (modes 4…{n_modes}); tip {s_ron[0]:.4f}/"
                f"{s_gamma[0]:.4f}, focus {s_ron[2]:.4f}/{s_gamma[2]:.4f}; gains "
                f"{g[3:].min():.4f}…{g[3:].max():.4f}; gains + D {t_gain:.2f} s"
            )
        if dm is not None:
            t0 = time.perf_counter()
            lp = local_pyramid(
                diameter, n_sub, wl, lgs, pupil_samples=4, valid_threshold=valid_threshold
            )
            F = dm.influence_matrix(lp.geometry.pupil_grid.coordinates)
            D_loc = np.asarray((lp.phase_operator() @ F) @ mds["m2c"].values)
            sl = sensitivities(D_loc, lp.reference().ravel(), lp.n_valid)
            print(
                f"    local model             : mean s_RON {sl[0][3:].mean():.4f}, s_γ "
                f"{sl[1][3:].mean():.4f}; {time.perf_counter() - t0:.2f} s"
            )

    for name, table in rows.items():
        print(f"\nper mode, route on {name}: s_RON, s_γ and gain g for each FWHM")
        print(
            "mode " + " ".join(f"{f'{f:g}″ s_RON':>11s} {'s_γ':>8s} {'g':>7s}" for f in args.fwhm)
        )
        for i in range(n_modes):
            cells = " ".join(
                f"{table[f][0][i]:11.4f} {table[f][1][i]:8.4f} {table[f][2][i]:7.4f}"
                for f in args.fwhm
            )
            print(f"{i + 1:4d} {cells}")


if __name__ == "__main__":
    main()
