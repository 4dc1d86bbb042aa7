"""Dataset contract: attributes enforced, provenance stored, identical inputs give identical bytes."""

import numpy as np
import pytest
import xarray as xr

from lgswfs import __version__
from lgswfs.cli import main
from lgswfs.datasets import config_hash, dataset_config, open_dataset, write_dataset


def _dataset() -> xr.Dataset:
    return xr.Dataset(
        {"signal": (("mode",), np.linspace(0, 1, 5), {"units": "rad", "long_name": "a signal"})},
        coords={"mode": ("mode", np.arange(1, 6), {"units": "1", "long_name": "mode number"})},
    )


def test_round_trip_and_provenance(tmp_path):
    cfg = {"b": 2, "a": [1.0, 2.0]}
    path = write_dataset(_dataset(), tmp_path / "x.nc", stage="test", config_slice=cfg, model="m")
    ds = open_dataset(path)
    np.testing.assert_array_equal(ds["signal"], np.linspace(0, 1, 5))
    assert ds.attrs["Conventions"].startswith("CF-")
    assert ds.attrs["lgswfs_version"] == __version__
    assert ds.attrs["lgswfs_model"] == "m"
    assert dataset_config(ds) == cfg
    assert ds.attrs["lgswfs_config_sha256"] == config_hash({"a": [1.0, 2.0], "b": 2})


def test_identical_config_gives_identical_bytes(tmp_path):
    a = write_dataset(_dataset(), tmp_path / "a.nc", stage="t", config_slice={"k": 1}, model="m")
    b = write_dataset(_dataset(), tmp_path / "b.nc", stage="t", config_slice={"k": 1}, model="m")
    assert a.read_bytes() == b.read_bytes()


@pytest.mark.parametrize("attr", ["units", "long_name"])
def test_missing_attribute_is_refused(tmp_path, attr):
    ds = _dataset()
    del ds["signal"].attrs[attr]
    with pytest.raises(ValueError, match=f"signal.{attr}"):
        write_dataset(ds, tmp_path / "x.nc", stage="t", config_slice={}, model="m")
    assert not (tmp_path / "x.nc").exists()


def test_dimension_without_coordinate_is_refused(tmp_path):
    ds = xr.Dataset({"v": (("n",), np.ones(3), {"units": "1", "long_name": "v"})})
    with pytest.raises(ValueError, match="dimension without coordinate"):
        write_dataset(ds, tmp_path / "x.nc", stage="t", config_slice={}, model="m")


def test_inspect_prints_units_shapes_and_provenance(tmp_path, capsys):
    path = write_dataset(
        _dataset(), tmp_path / "x.nc", stage="test", config_slice={"k": 3}, model="m"
    )
    assert main(["inspect", str(path)]) == 0
    out = capsys.readouterr().out
    for text in ["stage:    test", "signal", "[rad]", "a signal", "mode", '"k": 3', "(mode) 5"]:
        assert text in out


def test_reserved_attributes_are_refused(tmp_path):
    ds = _dataset()
    ds.attrs["source"] = "lgs"
    with pytest.raises(ValueError, match="reserved"):
        write_dataset(ds, tmp_path / "x.nc", stage="t", config_slice={}, model="m")
