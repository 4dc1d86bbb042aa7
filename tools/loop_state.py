"""Where does a noiseless loop on a prediction's telescope settle, and why? (issue 21)

On one screen of a prediction system (``predictions.loops``), run the case's noiseless loop for
the configured frames and print its residual every 10 frames, the controlled modes that hold the
final residual (their variance, rad², from the ideal modal projection) and the sensor's linear
response to the largest of them about a flat wavefront (R s(a B_i) / a at several amplitudes a,
with its largest cross-talk): a sensor that measures each mode as its interaction matrix says but
settles with rad of that mode in the residual reports a bias about the residual. Not part of the
pipeline: at 40 m the SH's loop takes about 5 min.

Usage: ``python tools/loop_state.py --system 40m --case sh_lgs --screen 1 [--design 40m_cl]
[--config config/config.yaml [more.yaml …]] [--results results]``.
"""

from __future__ import annotations

import argparse

import numpy as np
import yaml

from lgswfs.pipeline.config import prediction_loops_slice, validate_config
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.stages import prediction_loops
from lgswfs.stages.loops import build_loop


def _datasets(results: str, case: str, design: str) -> dict:
    if case == "sh_lgs":
        names = {k: f"{k}/sh_{design}_lgs.nc" for k in ("spots", "calibration", "sensitivity")}
    else:
        names = {"sensitivity": f"sensitivity/pwfs_{design}_ngs.nc"}
    return {k: open_dataset(f"{results}/{p}") for k, p in names.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="40m")
    ap.add_argument("--case", default="sh_lgs", choices=prediction_loops.CASES)
    ap.add_argument("--screen", type=int, default=1)
    ap.add_argument("--design", help="the sensor design instead of the system's")
    ap.add_argument("--config", nargs="+", default=["config/config.yaml"])
    ap.add_argument("--results", default="results")
    a = ap.parse_args()
    raw: dict = {}
    for path in a.config:  # merged left to right, one level deep, as Snakemake's configfiles
        with open(path) as fh:
            for k, v in (yaml.safe_load(fh) or {}).items():
                raw[k] = {**raw[k], **v} if isinstance(v, dict) and k in raw else v
    cfg = validate_config(raw)
    family = "shack_hartmann" if a.case == "sh_lgs" else "pyramid"
    if a.design:
        cfg["predictions"]["systems"][a.system][family] = a.design
    if a.case not in cfg["predictions"]["loops"]["cases"]:
        cfg["predictions"]["loops"]["cases"][a.case] = {
            "magnitudes": [],
            "screens": 2,
            "settle_frames": 60,
            "frames": 120,
        }
    c = prediction_loops_slice(cfg, a.system, a.case)
    design = cfg["predictions"]["systems"][a.system][family]
    modes = open_dataset(f"{a.results}/modes/{c[family]['telescope']}.nc")
    loop, _ = build_loop(a.case, c, modes, _datasets(a.results, a.case, design), a.screen)
    res = loop.run(
        None, 0.0, np.random.default_rng(0), prediction_loops.fixed_frames(c), snapshot_every=20
    )
    print(f"{a.system} {a.case} {design} screen {a.screen}: noiseless {res.mean:.4f} rad²")
    print("every 10 frames:", np.round(res.residual[::10], 3).tolist())
    ctrl = list(loop.controlled)
    coef = loop.bootstrap(res.snapshots[-1][loop.pupil])
    top = np.argsort(coef**2)[::-1][:8]
    print(
        f"controlled modes: {float((coef**2).sum()):.3f} rad²; largest:",
        [(int(ctrl[i]), round(float(coef[i] ** 2), 3)) for i in top],
    )
    rng = np.random.default_rng(0)
    flat = loop.sensor.measure(np.zeros_like(loop.screen), None, 0.0, rng)
    print(f"flat wavefront: max |s| = {np.abs(flat).max():.2g}")
    for i in top[:3]:
        k = int(ctrl[i])
        for amp in (0.05, 1.0, 3.0):
            u = np.zeros(loop.n_modes)
            u[k] = amp
            e = np.zeros_like(loop.screen)
            e[loop.pupil] = loop.mode_operator(u)
            y = loop.reconstructor @ (loop.sensor.measure(e, None, 0.0, rng) - flat) / amp
            other = np.delete(np.abs(y), i).max()
            print(f"mode {k}, {amp} rad: response {y[i]:.3f}, largest cross-talk {other:.3f}")


if __name__ == "__main__":
    main()
