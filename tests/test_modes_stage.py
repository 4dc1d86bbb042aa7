"""Stage `modes`: dataset contents and rebuilding modes on other grids from it."""

import numpy as np
import pytest

from lgswfs.pipeline.datasets import missing_attributes, open_dataset, write_dataset
from lgswfs.stages import modes
from lgswfs.stages.common import modal_basis
from lgswfs.stages.modes import basis_dataset

CFG = {
    "telescope": "4m",
    "diameter_m": 4.0,
    "central_obstruction": 0.0,
    "n_subapertures": 8,
    "mechanical_coupling": 0.35,
    "valid_actuator_margin": 0.3,
    "n_modes": 30,
    "pixels_per_subaperture": 6,
    "atmosphere": {"r0_m": 0.15, "r0_wavelength_m": 5e-7, "L0_m": 25.0},
    "wavelength_sensing_m": 5.89e-7,
}


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    ds = modes.compute(CFG, progress=False)
    path = tmp_path_factory.mktemp("modes") / "4m.nc"
    write_dataset(ds, path, stage="modes", config_slice=CFG, model=modes.MODEL)
    return open_dataset(path)


def test_contract(dataset):
    assert missing_attributes(dataset) == []
    assert dataset.sizes["mode"] == 30 and dataset.sizes["x"] == 48
    assert dataset.sizes["actuator"] == modal_basis(dataset).mirror.n_valid
    assert list(dataset["mode_kind"].values[:4]) == ["tip", "tilt", "focus", "KL"]


def test_modes_from_file_are_orthonormal(dataset):
    maps = modal_basis(dataset).maps()
    mask = dataset["pupil"].values.astype(bool)
    A = maps[:, mask]
    assert np.abs(A @ A.T / mask.sum() - np.eye(30)).max() < 1e-6


def test_modes_on_a_finer_grid_stay_nearly_orthonormal(dataset):
    """On another sampling the pupil edge is discretised differently: orthonormal to ~1 %."""
    maps = modal_basis(dataset).maps(pixels_per_subaperture=16)
    mask = modal_basis(dataset).pupil_grid(16).mask()
    A = maps[:, mask]
    assert np.abs(A @ A.T / mask.sum() - np.eye(30)).max() < 0.02


def test_variance_is_rad2_at_sensing_wavelength(dataset):
    assert dataset["turbulence_variance"].attrs["units"] == "rad2"
    assert dataset.attrs["r0_sensing_m"] == pytest.approx(0.15 * (589 / 500) ** 1.2)


def test_stored_basis_reads_back_the_same(basis_8m):
    """The modes dataset is the basis's stored form: modal_basis(basis_dataset(b)) gives the same
    commands, mirror and pupil, hence the same mode maps."""
    _, _, basis = basis_8m
    ds = basis_dataset(basis, {"L0_m": 25.0})
    assert missing_attributes(ds) == [] and ds.attrs["L0_m"] == 25.0
    back = modal_basis(ds)
    np.testing.assert_array_equal(back.m2c, basis.m2c)
    np.testing.assert_array_equal(back.variance, basis.variance)
    assert back.kind == basis.kind and back.mirror == basis.mirror
    assert back.pupil_grid() == basis.pupil_grid()
    np.testing.assert_array_equal(back.maps(slice(0, 3)), basis.maps(slice(0, 3)))


@pytest.mark.parametrize(
    "pupil",
    [
        {"kind": "circular", "spiders": {"count": 4, "width_m": 0.15, "angle_deg": 45.0}},
        {"kind": "gmt"},
    ],
)
def test_modes_on_a_real_pupil_are_orthonormal_on_it_and_read_back(tmp_path, pupil):
    """The KL basis of an obstructed, spidered (or the GMT's) pupil: the dataset's pupil is the
    aperture's (no light on the vanes), the modes are orthonormal on it, and the basis read from
    the file has the same aperture."""
    from lgswfs.optics.aperture import from_config

    gmt = pupil["kind"] == "gmt"
    cfg = {
        **CFG,
        "diameter_m": 25.5 if gmt else 4.0,
        "central_obstruction": 0.0 if gmt else 0.28,
        "pupil": pupil,
        "n_subapertures": 16 if gmt else 8,
        "n_modes": 60 if gmt else 30,
        "pixels_per_subaperture": 4 if gmt else 6,
    }
    ds = modes.compute(cfg, progress=False)
    path = tmp_path / "modes.nc"
    write_dataset(ds, path, stage="modes", config_slice=cfg, model=modes.MODEL)
    ds = open_dataset(path)
    basis = modal_basis(ds)
    grid = basis.pupil_grid()
    mask = ds["pupil"].values.astype(bool)
    x, y = grid.meshgrid()
    np.testing.assert_array_equal(mask, from_config(cfg).transmits(x, y))
    assert basis.aperture == from_config(cfg)
    if not gmt:  # a vane at 45° through (1, 1) m blocks it, the obstruction the centre
        i = np.argmin(np.abs(grid.coordinates - 1.0))
        assert not mask[i, i] and not mask[mask.shape[0] // 2, mask.shape[1] // 2]
    A = basis.maps()[:, mask]
    n = cfg["n_modes"]
    assert np.abs(A @ A.T / mask.sum() - np.eye(n)).max() < 1e-6
