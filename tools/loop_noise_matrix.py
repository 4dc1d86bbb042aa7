"""Does the cross-talk of the optical gains explain a loop's noise? (issue 21)

On one screen of a closed-loop system, run the noiseless loop and the loop with the noise
model's Gaussian noise injected in measurement space (:class:`~lgswfs.loop.end_to_end.
InjectedNoiseSensor`) at one magnitude; measure the sensor's full modal response G about the
residual snapshots of each (push-pull of every controlled mode:
:func:`~lgswfs.loop.optical_gains.push_pull_matrix`); and set the injected loop's measured noise
factor δ = (residual − noiseless) / Σσ²_i beside the two predictions — the diagonal one,
Σ δ(g·G_ii)/G_ii² σ²_i / Σσ²_i, and the matrix one, tr P / Σσ²_i with P the Lyapunov solution of
the loop with response G (:func:`~lgswfs.loop.controller.matrix_noise_covariance`). Not part of
the pipeline: a 16 m NGS pyramid costs about 3 min of push-pull per residual state.

Usage: ``python tools/loop_noise_matrix.py --system 16m --case pwfs_ngs --screen 3
--magnitude 13 [--config config/config.yaml] [--results results] [--frames 300]``.
"""

from __future__ import annotations

import argparse

import numpy as np
import yaml

from lgswfs.loop.controller import matrix_noise_covariance, modal_noise_factor
from lgswfs.loop.end_to_end import InjectedNoiseSensor
from lgswfs.loop.optical_gains import push_pull_matrix
from lgswfs.optics.photometry import photons
from lgswfs.pipeline.config import closed_loop_slice, validate_config
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.stages import loop_noise
from lgswfs.stages.common import aperture_of
from lgswfs.stages.loops import build_loop, fixed_frames


def _inputs(root: str, cfg: dict, case: str) -> tuple:
    """The modes dataset and the case's sensor datasets of a finished run."""
    sh, pw = cfg["shack_hartmann"]["design"], cfg["pyramid"]["design"]
    if case == "sh_lgs":
        names = ("spots", "calibration", "sensitivity")
        ds = {k: open_dataset(f"{root}/{k}/sh_{sh}_lgs.nc") for k in names}
    else:
        ds = {"sensitivity": open_dataset(f"{root}/sensitivity/pwfs_{pw}_{case[-3:]}.nc")}
    return open_dataset(f"{root}/modes/{cfg['pyramid']['telescope']}.nc"), ds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--config", default="config/config.yaml")
    ap.add_argument("--results", default="results")
    ap.add_argument("--system", required=True)
    ap.add_argument("--case", default="pwfs_ngs")
    ap.add_argument("--screen", type=int, default=1)
    ap.add_argument("--magnitude", type=float, required=True)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--amplitude", type=float, default=0.05)
    a = ap.parse_args()
    with open(a.config) as fh:
        cfg = closed_loop_slice(validate_config(yaml.safe_load(fh)), a.system)
    modes, ds = _inputs(a.results, cfg, a.case)
    loop, _ = build_loop(a.case, cfg, modes, ds, screen_index=a.screen)
    base = loop.sensor
    cv = fixed_frames(cfg, a.frames)
    every = a.frames // 2
    clean = loop.run(None, 0.0, np.random.default_rng(0), cv, True, "noiseless", every)
    factors = loop_noise.noise_factors(a.case, ds)
    n_ph = float(photons(cfg["photometry"], [a.magnitude], aperture_of(modes))[0])
    loop.sensor = InjectedNoiseSensor(base, *factors)
    ron = cfg["ron_electrons"]
    noisy = loop.run(n_ph, ron, np.random.default_rng(1), cv, True, "injected", every)
    loop.sensor = base
    L_ron, L_ph, fraction = factors
    n = n_ph * fraction
    R = loop.reconstructor
    S = R @ (((ron / n) ** 2 * (L_ron @ L_ron.T) + (L_ph @ L_ph.T) / n) @ R.T)
    total = np.trace(S)
    measured = (noisy.mean - clean.mean) / total
    error = np.hypot(noisy.sem, clean.sem) / total
    print(f"{a.system} {a.case} screen {a.screen} m = {a.magnitude:g}: Σσ² = {total:.4g} rad²")
    print(f"  measured δ (injected) {measured:.4f} ± {error:.4f}")
    maps = loop_noise.sensor_grid_modes(loop, np.arange(loop.controlled.size))
    lp = cfg["loop"]

    def response(phase: np.ndarray) -> np.ndarray:
        return R @ base.measure(phase, None, 0.0, None)

    for label, snaps in (("noiseless", clean.snapshots), ("injected", noisy.snapshots)):
        G = push_pull_matrix(response, snaps, maps, a.amplitude, progress=True)
        diag = modal_noise_factor(lp["gain"], lp["delay_frames"], np.clip(np.diag(G), 1e-3, None))
        matrix = np.trace(matrix_noise_covariance(lp["gain"], lp["delay_frames"], G, S))
        print(
            f"  G about the {label} residual (diagonal mean {np.diag(G).mean():.3f}): predicted "
            f"δ diagonal {np.sum(diag * np.diag(S)) / total:.4f}, matrix {matrix / total:.4f}"
        )


if __name__ == "__main__":
    main()
