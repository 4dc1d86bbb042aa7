"""Shared fixtures: small telescopes whose modal bases take a second to compute."""

from __future__ import annotations

import os

os.environ.setdefault("MPLBACKEND", "Agg")  # before matplotlib is imported: tests are headless

from pathlib import Path

import numpy as np
import pytest

from lgswfs.atmosphere.turbulence import r0_at_wavelength
from lgswfs.optics.deformable_mirror import DeformableMirror
from lgswfs.optics.modal_basis import kl_basis
from lgswfs.optics.pupil import PupilGrid

REPO = Path(__file__).resolve().parents[1]
R0_SENSING = r0_at_wavelength(0.15, 500e-9, 589e-9)
L0 = 25.0


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


@pytest.fixture(scope="session")
def basis_8m():
    """The paper's 8 m case (17×17 DM, 200 modes) at 4 pixels per subaperture."""
    dm = DeformableMirror(8.0, 16, 0.35, 0.3)
    grid = PupilGrid(8.0, 16 * 4)
    basis = kl_basis(dm, grid, R0_SENSING, L0, 200, progress=False)
    return dm, grid, basis


def top_hat_lgs(diameter: float, position_angle_deg: float = -90.0):
    """A side-launched LGS with a uniform 80-100 km sodium layer and a 1″ beam (41 slices)."""
    from lgswfs.lgs.guide_star import from_config

    cfg = {
        "sodium_profile": {
            "kind": "top_hat",
            "bottom_km": 80.0,
            "top_km": 100.0,
            "n_altitudes": 41,
        },
        "beam_fwhm_arcsec": 1.0,
        "launch": {"position_angle_deg": position_angle_deg, "radius_fraction": 1.0},
    }
    return from_config(cfg, diameter)


def small_config(**sections):
    """The validated configuration of a 4 m telescope (8 × 8 subapertures, 40 modes, 4 pupil
    samples per subaperture) with an SH and a pyramid named ``4m``; ``sections`` are added."""
    from lgswfs.pipeline.config import validate_config

    return validate_config(
        {
            "telescopes": {
                "4m": {
                    "diameter_m": 4.0,
                    "n_subapertures": 8,
                    "n_modes": 40,
                    "pixels_per_subaperture": 4,
                }
            },
            "shack_hartmann": {
                "4m": {
                    "telescope": "4m",
                    "n_subapertures": 8,
                    "pixel_scale_arcsec": 0.5,
                    "fov_arcsec": 4.0,
                }
            },
            "pyramid": {"4m": {"telescope": "4m", "n_subapertures": 8, "lgs_model": "local"}},
            **sections,
        }
    )


def direct_wcog(
    frames: np.ndarray, reference: np.ndarray, weights: np.ndarray, gains: np.ndarray, pixel: float
) -> tuple[np.ndarray, np.ndarray]:
    """The weighted centroid of each subaperture of each frame, minus that of the reference,
    times the gain, subaperture by subaperture (no matrix): (n_frames, 2 n_sub) slopes, arcsec,
    and the (n_frames, n_sub) weighted fluxes Σ W I."""
    n_frames, n_sub, npx, _ = frames.shape
    c = (np.arange(npx) - (npx - 1) / 2) * pixel
    out = np.empty((n_frames, 2 * n_sub))
    flux = np.empty((n_frames, n_sub))
    for k in range(n_sub):
        w0 = weights[k] * reference[k]
        ref_x, ref_y = (w0 * c[None, :]).sum() / w0.sum(), (w0 * c[:, None]).sum() / w0.sum()
        for f in range(n_frames):
            wi = weights[k] * frames[f, k]
            flux[f, k] = wi.sum()
            out[f, k] = gains[k, 0] * ((wi * c[None, :]).sum() / wi.sum() - ref_x)
            out[f, n_sub + k] = gains[k, 1] * ((wi * c[:, None]).sum() / wi.sum() - ref_y)
    return out, flux


CLAIMS_CONFIG = {
    "sensitivity": {"a": 8.0, "b": 40.0},
    "closed_loop": {"small": 8.0},
    "predictions": {"big": 12.0},
    "photometry": {
        "zero_point_photons_per_s_per_m2": 8.96e9,
        "throughput": 1.0,
        "frame_rate_hz": 1000.0,
    },
    "limiting_fractions": [0.5, 0.8],
}
"""The claims stage's config slice for synthetic datasets: two sensitivity designs (8 and 40 m),
one closed-loop system (8 m), one prediction system (12 m)."""


def _through_file(ds, path, stage: str, cfg, model: str):
    """Write a dataset as the pipeline does and read it back."""
    from lgswfs.pipeline.datasets import open_dataset, write_dataset

    write_dataset(ds, path, stage=stage, config_slice=cfg, model=model)
    return open_dataset(path)


@pytest.fixture(scope="session")
def sh_system(tmp_path_factory):
    """The 4 m SH with the LGS through spots, calibration and sensitivity, each through its file
    as in the pipeline: (closed-loop config slice, modes, {spots, calibration, sensitivity})."""
    from lgswfs.pipeline.config import closed_loop_slice, telescope_slice
    from lgswfs.stages import modes as modes_stage
    from lgswfs.stages import shack_hartmann as sh_stage

    cfg = small_config(
        closed_loop={
            "systems": {"4m": {"shack_hartmann": "4m", "pyramid": "4m"}},
            "convergence": {"max_frames": 400},
        },
    )
    c = closed_loop_slice(cfg, "4m")
    s = c["shack_hartmann"]
    modes = modes_stage.compute(telescope_slice(cfg, "4m"), progress=False)
    d = tmp_path_factory.mktemp("sh_loop")
    spots = _through_file(sh_stage.spots(s), d / "spots.nc", "spots", s, sh_stage.MODEL)
    model = f"{sh_stage.MODEL}; interaction matrix: push_pull"
    calib = sh_stage.calibration(s, spots, modes, progress=False)
    calib = _through_file(calib, d / "calib.nc", "calibration", s, model)
    sens = _through_file(sh_stage.sensitivity(spots, calib), d / "sens.nc", "sensitivity", s, model)
    return c, modes, {"spots": spots, "calibration": calib, "sensitivity": sens}
