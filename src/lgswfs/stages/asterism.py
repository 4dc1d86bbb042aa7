"""Several LGS around the pupil combined by GLS (paper §3.3, App. C, DESIGN §3.7).

For each launcher of an asterism (``n_lgs`` launchers at the pupil edge, evenly spaced in position
angle from the configured one), the per-subaperture 2 × 2 covariances of a sensor (SH centroids
with the design's weighting and optical gains; pyramid slopes of the local model), for RON
(Σ_RON = 1 e⁻, N_ph = 1) and photon noise (N_ph = 1); their GLS combination
(:mod:`lgswfs.estimation.gls`); and the same quantities for a non-elongated 1″ spot (one sodium slice, the
launcher on axis), by which the paper normalises (tab_SignalVariances). For the pyramid also the
covariances of each pixel's score J_kᵀ ΔI_k, from which the LTAO stage estimates the modes from
all the sensors' intensities, as the single pyramid does from its own
(:func:`lgswfs.estimation.performance.score_noise_sums`).

The covariances are in the pupil's x/y axes: rotating each sensor's axes to its elongation
(App. C) does not change the GLS result (``tests/test_gls.py``).
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
import xarray as xr
from threadpoolctl import threadpool_limits

from ..estimation.gls import gls_covariance
from ..lgs.guide_star import LaserGuideStar, launch_angles, with_launch_angle
from ..lgs.guide_star import from_config as lgs_from_config
from ..pipeline.paper import TABLE_2
from ..pipeline.variables import variable
from ..pyramid.design import local_model
from ..shack_hartmann.centroiding import covariance_blocks
from ..shack_hartmann.design import design_centroider
from ..shack_hartmann.design import sensor as sh_sensor
from ..shack_hartmann.diffractive import spot_model
from .common import design_weighting


def round_spot(lgs: LaserGuideStar) -> LaserGuideStar:
    """The non-elongated reference: one slice at the LGS's focus range, launcher on axis, the
    same beam."""
    return LaserGuideStar(np.array([lgs.h_ref]), np.array([1.0]), (0.0, 0.0), lgs.beam_fwhm_arcsec)


def sh_covariances(cfg: Mapping[str, Any], lgs: LaserGuideStar) -> tuple[np.ndarray, np.ndarray]:
    """Centroid covariance blocks of a SH design with a given LGS: the design's centroider (its
    weighting, or its matched filter for this LGS's images) with the optical gains making the
    tilt response unitary (as the calibration stage), arcsec².

    Returns
    -------
    ron, photon : numpy.ndarray
        (n_subapertures, 2, 2) for Σ_RON = 1 e⁻, N_ph = 1 and for photon noise with N_ph = 1.
    """
    model = spot_model(sh_sensor(cfg), lgs)
    ref = model.images().astype(float)
    w = design_weighting(cfg, ref, model.sensor.pixel_scale_arcsec)
    cent = design_centroider(cfg, model, ref, w)
    return covariance_blocks(cent), covariance_blocks(cent, ref)


def pyramid_covariances(
    cfg: Mapping[str, Any], lgs: LaserGuideStar
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Blocks of a pyramid design (local model) with a given LGS: the covariances of its slopes
    (RON, photon; arcsec²) and of its per-pixel scores J_kᵀ ΔI_k (RON, photon; arcsec⁻²), each
    (n_pixels, 2, 2)."""
    lp = local_model(cfg, lgs)
    return (*lp.slope_covariances(), *lp.score_covariances())


BLOCKS = {
    "shack_hartmann": ("ron", "photon"),
    "pyramid": ("ron", "photon", "score_ron", "score_photon"),
}
"""The per-launcher blocks of each sensor, in the order its covariances function returns them."""

SENSITIVITY_BLOCKS = {
    "shack_hartmann": ("centroid_cov_ron", "centroid_cov_photon"),
    "pyramid": ("slope_cov_ron", "slope_cov_photon", "score_cov_ron", "score_cov_photon"),
}
"""The names of :data:`BLOCKS` in the sensor's LGS sensitivity dataset (the first launcher's)."""


def combined_variances(
    sensor: str,
    cfg: Mapping[str, Any],
    n_lgs: int,
    first: tuple[np.ndarray, ...] | None = None,
    workers: int = 1,
) -> dict[str, np.ndarray | float]:
    """GLS-combined covariances of ``n_lgs`` launchers and the normalisation by a 1″ round spot.

    Parameters
    ----------
    sensor : {"shack_hartmann", "pyramid"}
    cfg : mapping
        The design's config slice (:func:`lgswfs.pipeline.config.shack_hartmann_slice` or
        :func:`lgswfs.pipeline.config.pyramid_slice`).
    n_lgs : int
        Launchers around the pupil.
    first : tuple of numpy.ndarray, optional
        The blocks (n_sub, 2, 2) of the configured launcher (the first of the asterism), in the
        order of :data:`BLOCKS`, as the sensitivity stage stored them (the pipeline reads them);
        computed here if None, like the other launchers and the round spot.
    workers : int
        Threads sharing the launchers and the round spot (each is independent; numpy and
        scipy.fft release the GIL).

    Returns
    -------
    dict
        ``angles_deg`` (n_lgs,); per block name b of :data:`BLOCKS` (``ron``, ``photon``, and
        for the pyramid ``score_ron``, ``score_photon``) ``single_<b>`` (n_lgs, n_sub, 2, 2) and
        the round spot's ``round_blocks_<b>`` (n_sub, 2, 2); ``gls_ron``/``gls_photon``
        (n_sub, 2, 2, each noise with its own GLS weights, paper App. C); ``round_ron``/
        ``round_photon`` (the round spot's mean x/y variance, arcsec²) and the normalised mean
        variances ``ratio_ron`` and ``ratio_photon`` (mean over subapertures and axes of GLS /
        round; paper Table 2).
    """
    covariances = {"shack_hartmann": sh_covariances, "pyramid": pyramid_covariances}[sensor]
    names = BLOCKS[sensor]
    D = cfg["telescope_config"]["diameter_m"]
    angles = launch_angles(cfg["lgs"].get("launch", {}).get("position_angle_deg", -90.0), n_lgs)
    sources = [round_spot(lgs_from_config(cfg["lgs"], D))] + [
        lgs_from_config(with_launch_angle(cfg["lgs"], a), D)
        for a in (angles if first is None else angles[1:])
    ]
    # one BLAS thread per worker: the workers share the cores (measured at 16 m: 2.8 s → 1.4 s)
    blas = threadpool_limits(1) if workers > 1 else contextlib.nullcontext()
    with blas, ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        blocks = list(pool.map(lambda lgs: covariances(cfg, lgs), sources))
    round_blocks, launchers = blocks[0], blocks[1:]
    if first is not None:
        if len(first) != len(names):
            raise ValueError(f"first: {len(names)} blocks expected ({', '.join(names)})")
        launchers = [first, *launchers]
    out: dict[str, np.ndarray | float] = {"angles_deg": angles}
    for k, b in enumerate(names):
        out[f"single_{b}"] = np.stack([np.asarray(blk[k]) for blk in launchers])
        out[f"round_blocks_{b}"] = np.asarray(round_blocks[k])
    for noise in ("ron", "photon"):
        g = gls_covariance(out[f"single_{noise}"])
        ref = float(np.mean(np.diagonal(out[f"round_blocks_{noise}"], axis1=1, axis2=2)))
        out[f"gls_{noise}"] = g
        out[f"round_{noise}"] = ref
        out[f"ratio_{noise}"] = float(np.mean(np.diagonal(g, axis1=1, axis2=2)) / ref)
    return out


def dataset(
    sensor: str,
    cfg: Mapping[str, Any],
    n_lgs: int,
    sensitivity: xr.Dataset | None = None,
    workers: int = 1,
) -> xr.Dataset:
    """:func:`combined_variances` as a dataset, with the subaperture positions.

    ``sensitivity`` is the design's LGS sensitivity dataset (the pipeline's): its covariance
    blocks (``centroid_cov_*`` of the SH, ``slope_cov_*`` of the pyramid's local model) and
    positions are those of the asterism's first launcher. None: computed. ``workers``: threads
    sharing the launchers (:func:`combined_variances`).
    """
    if sensitivity is None:
        r = combined_variances(sensor, cfg, n_lgs, workers=workers)
        geom = sh_sensor(cfg) if sensor == "shack_hartmann" else local_model(cfg).geometry
        v = geom.valid()
        xs, ys = (c[v] for c in geom.subaperture_centres())
    else:
        first = tuple(sensitivity[name].values for name in SENSITIVITY_BLOCKS[sensor])
        r = combined_variances(sensor, cfg, n_lgs, first, workers=workers)
        where = "subaperture" if sensor == "shack_hartmann" else "pupil"
        xs, ys = (sensitivity[f"{where}_{ax}"].values for ax in "xy")
    dims4 = ("lgs", "subaperture", "axis", "axis2")
    dims3 = ("subaperture", "axis", "axis2")
    data = {
        "single_cov_ron": variable("single_cov_ron", dims4, r["single_ron"]),
        "single_cov_photon": variable("single_cov_photon", dims4, r["single_photon"]),
        "gls_cov_ron": variable("gls_cov_ron", dims3, r["gls_ron"]),
        "gls_cov_photon": variable("gls_cov_photon", dims3, r["gls_photon"]),
        "round_cov_ron": variable("round_cov_ron", dims3, r["round_blocks_ron"]),
        "round_cov_photon": variable("round_cov_photon", dims3, r["round_blocks_photon"]),
    }
    if sensor == "pyramid":
        for noise in ("ron", "photon"):
            name = f"single_score_cov_{noise}"
            data[name] = variable(name, dims4, r[f"single_score_{noise}"])
            name = f"round_score_cov_{noise}"
            data[name] = variable(name, dims3, r[f"round_blocks_score_{noise}"])
    for noise in ("ron", "photon"):
        g = r[f"gls_{noise}"]
        for k, ax in enumerate("xy"):
            name = f"normalised_var_{ax}_{noise}"
            data[name] = variable(name, ("subaperture",), g[:, k, k] / r[f"round_{noise}"])
    return xr.Dataset(
        data,
        coords={
            "lgs": variable("lgs", "lgs", np.arange(n_lgs, dtype=np.int32)),
            "launch_angle": variable("launch_angle", "lgs", r["angles_deg"]),
            "subaperture": variable(
                "subaperture", "subaperture", np.arange(xs.size, dtype=np.int32)
            ),
            "subaperture_x": variable("subaperture_x", "subaperture", xs),
            "subaperture_y": variable("subaperture_y", "subaperture", ys),
            "axis": variable("axis", "axis", np.array(["x", "y"], dtype=object)),
            "axis2": variable("axis2", "axis2", np.array(["x", "y"], dtype=object)),
        },
        attrs={
            "sensor": sensor,
            "design": cfg["design"],
            "diameter_m": cfg["telescope_config"]["diameter_m"],
            "n_lgs": n_lgs,
            "round_spot_variance_ron": r["round_ron"],
            "round_spot_variance_photon": r["round_photon"],
            "ratio_ron": r["ratio_ron"],
            "ratio_photon": r["ratio_photon"],
        },
    )


def signal_variances_table(datasets: list[xr.Dataset]) -> xr.Dataset:
    """tab_SignalVariances: mean GLS variance over a 1″ round spot's, per sensor, beside the paper."""
    sensors = [d.attrs["sensor"] for d in datasets]
    ron = np.array([d.attrs["ratio_ron"] for d in datasets])
    ph = np.array([d.attrs["ratio_photon"] for d in datasets])
    paper = np.array([TABLE_2.get(s, (np.nan, np.nan)) for s in sensors])
    dim = ("sensor",)
    return xr.Dataset(
        {
            "normalised_variance_ron": variable("normalised_variance_ron", dim, ron),
            "normalised_variance_photon": variable("normalised_variance_photon", dim, ph),
            "paper_ron": variable("paper_ron", dim, paper[:, 0]),
            "paper_photon": variable("paper_photon", dim, paper[:, 1]),
            "design": variable(
                "design", dim, np.array([d.attrs["design"] for d in datasets], dtype=object)
            ),
            "n_lgs": variable(
                "n_lgs", dim, np.array([d.attrs["n_lgs"] for d in datasets], dtype=np.int32)
            ),
        },
        coords={"sensor": variable("sensor", "sensor", np.array(sensors, dtype=object))},
    )
