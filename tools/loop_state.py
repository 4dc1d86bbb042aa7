"""Where does a noiseless loop on a prediction's telescope settle, and why? (issue 21)

On one screen of a prediction system (``predictions.loops``), run the case's noiseless loop for
the configured frames and print its residual every 10 frames, the controlled modes that hold the
final residual (their variance, rad², from the ideal modal projection) and the sensor's linear
response to the largest of them about a flat wavefront (R s(a B_i) / a at several amplitudes a,
with its largest cross-talk): a sensor that measures each mode as its interaction matrix says but
settles with rad of that mode in the residual reports a bias about the residual. Not part of the
pipeline: at 40 m the SH's loop takes about 5 min.

With ``--aliasing`` it also gives what the sensor reports about the screen's fitting residual
alone (the screen minus its ideal projection on the modes, twice): R s(+e) and R s(−e) (their odd
part is a linear response, an aliasing) and, for a SH, the same without the slopes of its
partly lit subapertures; for a SH also with the frozen linear M, and with
``--point-source`` for the SH with point-source spots (the design's ``sh_<design>_ngs`` spots
and calibration: ``snakemake results/calibration/sh_<design>_ngs.nc``).

Usage: ``python tools/loop_state.py --system 40m --case sh_lgs --screen 1 [--design 40m_cl]
[--aliasing [--point-source]] [--config config/config.yaml [more.yaml …]] [--results results]``.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np
import yaml

from lgswfs.estimation.sensitivity import least_squares_reconstructor
from lgswfs.loop.end_to_end import ShackHartmannSensor
from lgswfs.pipeline.config import prediction_loops_slice, validate_config, with_override
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.shack_hartmann.design import model_of
from lgswfs.stages import prediction_loops
from lgswfs.stages.common import centroider_from_calibration
from lgswfs.stages.loops import build_loop, fixed_frames


def _datasets(results: str, case: str, design: str) -> dict:
    if case == "sh_lgs":
        names = {k: f"{k}/sh_{design}_lgs.nc" for k in ("spots", "calibration", "sensitivity")}
    else:
        names = {"sensitivity": f"sensitivity/pwfs_{design}_ngs.nc"}
    return {k: open_dataset(f"{results}/{p}") for k, p in names.items()}


def _fitting_residual(loop) -> np.ndarray:
    """The screen minus its ideal projection on the controlled and noiseless modes (twice: the
    projection is approximate)."""
    u = np.zeros(loop.n_modes)
    for _ in range(2):
        e = loop.residual_phase(u)
        u[loop.controlled] += loop.bootstrap(e[loop.pupil])
        u[loop.noiseless_modes] += loop._projector @ e[loop.pupil]
    return loop.residual_phase(u)


def aliasing(loop, sensors: dict) -> None:
    """Print R s(±e) about the fitting residual e for each (sensor, reconstructor)."""
    e = _fitting_residual(loop)
    ctrl = list(loop.controlled)
    left = loop.bootstrap(e[loop.pupil])
    print(f"fitting residual: {np.var(e[loop.pupil]):.3f} rad², in the modes {np.sum(left**2):.2g}")
    rng = np.random.default_rng(0)
    for name, (sensor, rec) in sensors.items():
        flat = sensor.measure(np.zeros_like(e), None, 0.0, rng)
        yp = rec @ (sensor.measure(e, None, 0.0, rng) - flat)
        ym = rec @ (sensor.measure(-e, None, 0.0, rng) - flat)
        odd, even = (yp - ym) / 2, (yp + ym) / 2
        top = np.argsort(np.abs(odd))[::-1][:5]
        print(
            f"{name}: odd part {np.sum(odd**2):.3f} rad² (largest "
            f"{[(int(ctrl[j]), round(float(odd[j]), 3)) for j in top]}), even part "
            f"{np.sum(even**2):.3g} rad²"
        )
        if isinstance(sensor, ShackHartmannSensor):
            # the same without the slopes of the partly lit subapertures
            sh = sensor.model.sensor
            lit = np.tile(sh.illumination()[sh.valid()] >= 0.999, 2)
            s = np.where(lit, sensor.measure(e, None, 0.0, rng) - flat, 0.0)
            y = rec @ s
            print(
                f"  without the {int((~lit).sum() // 2)} partly lit subapertures' slopes: "
                f"{np.sum(y**2):.3f} rad² (mode {int(ctrl[top[0]])}: {y[top[0]]:.3f} rad)"
            )


def _sensors(loop, a, c, design) -> dict:
    """The loop's sensor, and for a SH its frozen linear M and its point-source twin."""
    out = {"loop's sensor": (loop.sensor, loop.reconstructor)}
    if a.case == "sh_lgs":
        frozen = dataclasses.replace(loop.sensor, frozen_denominator=True)
        out["frozen linear M"] = (frozen, loop.reconstructor)
        if a.point_source:
            spots = open_dataset(f"{a.results}/spots/sh_{design}_ngs.nc")
            calib = open_dataset(f"{a.results}/calibration/sh_{design}_ngs.nc")
            point = ShackHartmannSensor(
                model_of(c["shack_hartmann"], "ngs"),
                centroider_from_calibration(calib),
                spots["weight"].values.astype(float),
                spots["reference_image"].values.astype(float),
            )
            d = calib["interaction_matrix"].values[:, loop.controlled]
            out["point source"] = (point, least_squares_reconstructor(d))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="40m")
    ap.add_argument("--case", default="sh_lgs", choices=prediction_loops.CASES)
    ap.add_argument("--screen", type=int, default=1)
    ap.add_argument("--design", help="the sensor design instead of the system's")
    ap.add_argument("--config", nargs="+", default=["config/config.yaml"])
    ap.add_argument("--results", default="results")
    ap.add_argument("--aliasing", action="store_true", help="R s(±e) about the fitting residual")
    ap.add_argument("--point-source", action="store_true", help="also point-source spots (SH)")
    a = ap.parse_args()
    raw: dict = {}
    for path in a.config:  # merged left to right, key by key, as Snakemake's configfiles
        with open(path) as fh:
            raw = with_override(raw, yaml.safe_load(fh) or {})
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
    if a.aliasing:
        aliasing(loop, _sensors(loop, a, c, design))
    res = loop.run(
        None,
        0.0,
        np.random.default_rng(0),
        fixed_frames(c, c["frames"], c["settle_frames"]),
        snapshot_every=20,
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
