"""Stage ``pwfs_sensitivity``: interaction matrix and sensitivities of a pyramid design.

Model: the local (geometric) pyramid of :mod:`lgswfs.pyramid_local` for the LGS and for the
modulated NGS. Its validation against a diffractive reference model (DESIGN §3.4) is the open part
of the pyramid issue; every dataset records the model in ``lgswfs_model``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import scipy.sparse as sp
import xarray as xr

from ..lgs import from_config as lgs_from_config
from ..pyramid_local import local_pyramid
from ..sensitivity import least_squares_variances
from . import modes as modes_stage

MODEL = "pyramid_local_geometric"


def sensitivity(cfg: Mapping[str, Any], modes_ds: xr.Dataset, source: str = "lgs") -> xr.Dataset:
    """s_RON and s_γ per mode of a pyramid design with the LGS or the modulated NGS.

    The measurement is the reduced intensity of the 4 × n_valid pixels; read-out noise has
    covariance 𝟙 (Σ_RON = 1, N_ph = 1) and photon noise diag(I0); N_sap = n_valid pupil pixels.
    """
    tel = cfg["telescope_config"]
    D_m = tel["diameter_m"]
    src = lgs_from_config(cfg["lgs"], D_m) if source == "lgs" else "ngs"
    lp = local_pyramid(
        D_m,
        cfg["n_subapertures"],
        cfg["wavelength_sensing_m"],
        src,
        modulation_lambda_over_d=cfg["modulation_lambda_over_d"],
        n_modulation_points=cfg["n_modulation_points"],
        pupil_samples=cfg["pupil_samples"],
        valid_threshold=cfg["valid_pixel_threshold"],
    )
    dm = modes_stage.mirror(modes_ds)
    F = dm.influence_matrix(lp.geometry.pupil_grid.coordinates)
    D = np.asarray((lp.phase_operator() @ F) @ modes_ds["m2c"].values)
    I0 = lp.reference()
    n = lp.n_valid
    v_ron, v_ph = least_squares_variances(
        D, [sp.identity(4 * n, format="csr"), sp.diags(I0.ravel())]
    )
    cov_ron, cov_ph = lp.slope_covariances()
    xs, ys = lp.geometry.subaperture_centres()
    v = lp.geometry.valid()
    return xr.Dataset(
        {
            "s_ron": (
                "mode",
                np.sqrt(n / v_ron),
                {"units": "1", "long_name": "sensitivity to read-out noise (Eq. 9)"},
            ),
            "s_gamma": (
                "mode",
                1.0 / np.sqrt(v_ph),
                {"units": "1", "long_name": "sensitivity to photon noise (Eq. 10)"},
            ),
            "reference_intensity": (
                ("face", "pixel"),
                I0,
                {"units": "1", "long_name": "I0: flat-wavefront intensity per photon in the pupil"},
            ),
            "interaction_matrix": (
                ("measurement", "mode"),
                D,
                {"units": "rad-1", "long_name": "reduced intensity per rad RMS of each mode"},
            ),
            "slope_cov_ron": (
                ("pixel", "axis", "axis2"),
                cov_ron,
                {
                    "units": "arcsec2",
                    "long_name": "slopes covariance for RON = 1 e- and N_ph = 1 (multiply by RON^2/N_ph^2)",
                },
            ),
            "slope_cov_photon": (
                ("pixel", "axis", "axis2"),
                cov_ph,
                {
                    "units": "arcsec2",
                    "long_name": "slopes covariance from photon noise for N_ph = 1 (divide by N_ph)",
                },
            ),
        },
        coords={
            "mode": ("mode", modes_ds["mode"].values, modes_ds["mode"].attrs),
            "face": (
                "face",
                np.arange(4, dtype=np.int32),
                {"units": "1", "long_name": "pyramid face: (-x,-y), (+x,-y), (-x,+y), (+x,+y)"},
            ),
            "pixel": (
                "pixel",
                np.arange(n, dtype=np.int32),
                {"units": "1", "long_name": "valid pupil pixel"},
            ),
            "pixel_x": ("pixel", xs[v], {"units": "m", "long_name": "pupil pixel centre x"}),
            "pixel_y": ("pixel", ys[v], {"units": "m", "long_name": "pupil pixel centre y"}),
            "axis": (
                "axis",
                np.array(["x", "y"], dtype=object),
                {"units": "1", "long_name": "slope axis"},
            ),
            "axis2": (
                "axis2",
                np.array(["x", "y"], dtype=object),
                {"units": "1", "long_name": "slope axis (second)"},
            ),
            "measurement": (
                "measurement",
                np.arange(4 * n, dtype=np.int32),
                {"units": "1", "long_name": "face-major index of the reduced intensity"},
            ),
        },
        attrs={
            "design": cfg["design"],
            "guide_star": source,
            "diameter_m": D_m,
            "n_subapertures": cfg["n_subapertures"],
            "n_sap": n,
            "modulation_lambda_over_d": cfg["modulation_lambda_over_d"] if source == "ngs" else 0.0,
        },
    )
