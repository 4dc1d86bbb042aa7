"""Is the pyramid-LGS noiseless level set by the non-linearity of the local model?

The noiseless E2E loop of the pyramid with the LGS (local model) is run twice on the system's
E2E screen: once with the model's non-linear face intensities (the pipeline's
:class:`~lgswfs.loop.end_to_end.LocalPyramidSensor`), once with its linearisation ΔI = J · G · φ
(:class:`~lgswfs.loop.end_to_end.LinearisedLocalPyramidSensor`), with the same reconstructor,
controller, start-up and stopping rule. The linearised loop converges to the residual that the
interaction matrix itself leaves (fitting + the local model's linear aliasing); the difference
is what the non-linearity costs. Two references on the same screen: a loop that senses the bare
mean gradient G of the same pupil pixels (J replaced by a uniform gain, its own D⁺), and the
least-squares fit of the modes (no sensor). Not part of the pipeline.

Usage: ``python tools/pwfs_lgs_linearity.py [--config config/quick.yaml] [--system 4m]
[--pyramid 8m ...]``: reads the modes and pyramid-LGS sensitivity datasets of a finished run of
that configuration (``results/``); ``--pyramid`` adds a system built from a pyramid design (and
the SH design of the same name) that has no loops in the configuration.
"""

from __future__ import annotations

import argparse
import json
import logging
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import scipy.sparse as sp
import xarray as xr
import yaml
from _results import closed_loop_inputs

from lgswfs.loop.end_to_end import LinearisedLocalPyramidSensor
from lgswfs.pipeline.config import closed_loop_slice, validate_config
from lgswfs.pipeline.datasets import open_dataset
from lgswfs.shack_hartmann.calibration import gradient_operator
from lgswfs.stages import closed_loop as cl
from lgswfs.stages.common import modal_basis

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class MeanGradientSensor:
    """The mean phase gradient of every pupil pixel of the local pyramid's geometry, G · φ
    (arcsec), with no LGS in it: the local model's linear response with J replaced by a uniform
    gain. Noiseless."""

    operator: sp.csr_matrix
    samples: int
    sensor_model: ClassVar[str] = "mean_gradient_of_the_pyramid_pixels"
    estimator: ClassVar[str] = "least_squares"

    def measure(self, phase, n_photons, ron, rng):
        return self.operator @ np.asarray(phase, dtype=float).ravel()


def noiseless_residuals(
    cfg: Mapping[str, Any], modes_ds: xr.Dataset, sensitivity_ds: xr.Dataset
) -> dict[str, float]:
    """Noiseless converged residuals (rad²) of the pyramid-LGS loop of a system with the local
    model's non-linear intensities, with their linearisation J · G, and with the bare mean
    gradient G of the same pupil pixels; and the least-squares fit of the modes to the screen.

    Parameters
    ----------
    cfg : mapping
        The system's closed-loop config slice (:func:`lgswfs.pipeline.config.closed_loop_slice`).
    modes_ds, sensitivity_ds : xarray.Dataset
        The modes and the pyramid-LGS sensitivity datasets of the system.

    Returns
    -------
    dict
        ``nonlinear``, ``linearised``, ``mean_gradient`` and ``mean_gradient_fine`` (G on the
        science grid's sampling instead of the pyramid's) mean residuals (rad²) with their
        standard errors (``*_sem``) and frames (``*_frames``); ``fit``: the residual of the
        least-squares fit of all the modes to the screen (piston free); ``open_loop``.
    """
    loop, _ = cl.build_loop("pwfs_lgs", cfg, modes_ds, {"sensitivity": sensitivity_ds})
    cv = cl.convergence(cfg)
    local = loop.sensor.model
    G = gradient_operator(local.geometry)
    F = modal_basis(modes_ds).mirror.influence_matrix(local.geometry.pupil_grid.coordinates)
    n_modes = loop.n_modes
    m2c = modes_ds["m2c"].values[:, :n_modes]
    D_g = np.asarray((G @ F) @ m2c)
    fine = replace(local.geometry, pupil_samples=cfg["science_samples"])
    G_fine = gradient_operator(fine)
    F_fine = modal_basis(modes_ds).mirror.influence_matrix(fine.pupil_grid.coordinates)
    D_fine = np.asarray((G_fine @ F_fine) @ m2c)
    variants = {
        "nonlinear": (loop.sensor, loop.reconstructor),
        "linearised": (LinearisedLocalPyramidSensor(local), loop.reconstructor),
        "mean_gradient": (
            MeanGradientSensor(G, local.geometry.pupil_samples),
            np.linalg.pinv(D_g[:, loop.controlled]),
        ),
        "mean_gradient_fine": (
            MeanGradientSensor(G_fine, fine.pupil_samples),
            np.linalg.pinv(D_fine[:, loop.controlled]),
        ),
    }
    out: dict[str, float] = {"open_loop": loop.open_loop_variance()}
    for name, (sensor, R) in variants.items():
        variant = replace(loop, sensor=sensor, reconstructor=R)  # same screen, mirror, controller
        res = variant.run(None, 0.0, np.random.default_rng(0), cv, progress=False)
        out[name] = res.mean
        out[f"{name}_sem"] = res.sem
        out[f"{name}_frames"] = int(res.residual.size)
    B = np.column_stack([np.asarray(loop.mode_operator(e)) for e in np.eye(n_modes)])
    phi = loop.screen[loop.pupil]
    A = np.column_stack([B, np.ones(phi.size)])  # piston free
    out["fit"] = float(np.var(phi - A @ np.linalg.lstsq(A, phi, rcond=None)[0]))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", type=Path, default=ROOT / "config" / "quick.yaml")
    ap.add_argument("--system", nargs="*", default=None, help="closed-loop systems (default all)")
    ap.add_argument("--pyramid", nargs="*", default=[], help="extra systems from design names")
    ap.add_argument("--results", type=Path, default=ROOT)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    with open(args.config) as fh:
        raw = yaml.safe_load(fh)
    raw.setdefault("closed_loop", {}).setdefault("systems", {})
    for d in args.pyramid:
        raw["closed_loop"]["systems"][d] = {"shack_hartmann": d, "pyramid": d}
    full = validate_config(raw)
    systems = args.system or list(full["closed_loop"]["systems"])
    systems += [d for d in args.pyramid if d not in systems]
    for system in systems:
        cfg = closed_loop_slice(full, system)
        paths = closed_loop_inputs(full, system, "pwfs_lgs")
        modes = open_dataset(args.results / paths["modes"])
        sens = open_dataset(args.results / paths["sensitivity"])
        r = noiseless_residuals(cfg, modes, sens)
        r.update(system=system, diameter_m=float(modes.attrs["diameter_m"]))
        for k in ("nonlinear", "linearised", "mean_gradient", "mean_gradient_fine", "fit"):
            r[f"strehl_{k}"] = float(np.exp(-r[k]))
        print(json.dumps(r))


if __name__ == "__main__":
    main()
