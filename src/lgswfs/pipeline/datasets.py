"""The one place that writes (and summarises) lgswfs NetCDF datasets.

Every dataset written here carries, by contract (DESIGN §4):

- named dimensions with coordinates, ``units`` and ``long_name`` on every variable and coordinate
  (checked: a missing attribute is an error, not a warning);
- CF ``Conventions``, the package version, the pipeline stage, the model that produced it, and the
  config slice that produced it as canonical JSON with its SHA-256;
- zlib compression; no timestamps, so that the same config gives byte-identical files.
"""

from __future__ import annotations

import glob
import hashlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from .. import __version__
from .variables import mismatches

CONVENTIONS = "CF-1.10"
REQUIRED_ATTRS = ("units", "long_name")


def canonical_json(obj: Any) -> str:
    """JSON with sorted keys and no whitespace variation (numpy scalars converted)."""

    def default(o: Any) -> Any:
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(f"not JSON serialisable: {type(o).__name__}")

    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=default)


def config_hash(config_slice: Any) -> str:
    """SHA-256 (hex) of the canonical JSON of a config slice."""
    return hashlib.sha256(canonical_json(config_slice).encode()).hexdigest()


PROVENANCE_ATTRS = ("Conventions", "title", "source")


def inherited_attrs(ds: xr.Dataset) -> dict[str, Any]:
    """The physical attributes of an upstream dataset, without its provenance (which the writer
    of the downstream dataset sets anew)."""
    return {
        k: v
        for k, v in ds.attrs.items()
        if k not in PROVENANCE_ATTRS and not k.startswith("lgswfs_")
    }


def missing_attributes(ds: xr.Dataset) -> list[str]:
    """Names of variables or coordinates lacking ``units`` or ``long_name``."""
    missing = []
    for name, var in list(ds.coords.items()) + list(ds.data_vars.items()):
        for attr in REQUIRED_ATTRS:
            if attr not in var.attrs:
                missing.append(f"{name}.{attr}")
    for dim in ds.dims:
        if dim not in ds.coords:
            missing.append(f"{dim} (dimension without coordinate)")
    return missing


def write_dataset(
    ds: xr.Dataset,
    path: str | os.PathLike,
    *,
    stage: str,
    config_slice: Any,
    model: str,
    title: str | None = None,
) -> Path:
    """Write ``ds`` to NetCDF with the lgswfs conventions.

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset whose variables and coordinates all have ``units`` and ``long_name``.
    path : path-like
        Output file (``.nc``); written atomically (temporary file, then rename).
    stage : str
        Pipeline stage that produced the dataset (e.g. ``"modes"``).
    config_slice : Any
        The part of the configuration the stage read (JSON-serialisable).
    model : str
        Which model produced the data (e.g. ``"kl_double_diagonalisation"``).
    title : str, optional
        Human-readable title.

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    ValueError
        If a variable or coordinate lacks ``units`` or ``long_name``, a dimension has no
        coordinate, or a name is not in the catalogue of variables or has other attributes than
        its entry (:data:`lgswfs.pipeline.variables.CATALOGUE`: one name per quantity).
    """
    missing = missing_attributes(ds)
    if missing:
        raise ValueError(f"dataset for stage '{stage}' is missing: {', '.join(missing)}")
    wrong = mismatches({str(k): v.attrs for k, v in ds.variables.items()})
    if wrong:
        raise ValueError(f"dataset for stage '{stage}': " + "; ".join(wrong))
    reserved = set(PROVENANCE_ATTRS) | {k for k in ds.attrs if k.startswith("lgswfs_")}
    clash = sorted(reserved & set(ds.attrs) - {"title"})
    if clash:
        raise ValueError(f"dataset attributes {clash} are reserved for provenance")
    ds = ds.copy()
    ds.attrs.update(
        {
            "Conventions": CONVENTIONS,
            "title": title or f"lgswfs {stage}",
            "source": f"lgswfs {__version__}",
            "lgswfs_version": __version__,
            "lgswfs_stage": stage,
            "lgswfs_model": model,
            "lgswfs_config": canonical_json(config_slice),
            "lgswfs_config_sha256": config_hash(config_slice),
        }
    )
    encoding = {}
    for name, var in list(ds.data_vars.items()) + list(ds.coords.items()):
        if np.issubdtype(var.dtype, np.number) and var.ndim > 0:
            encoding[name] = {"zlib": True, "complevel": 4, "shuffle": True}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # A writer killed outright (SIGKILL, a node lost) leaves its temporary file: the next writer
    # of the same dataset removes it (one job writes a given output at a time).
    for stale in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
        stale.unlink(missing_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="netcdf4", format="NETCDF4", encoding=encoding)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    return path


def open_dataset(path: str | os.PathLike) -> xr.Dataset:
    """Open an lgswfs dataset fully into memory (the file is closed on return)."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        return ds.load()


def dataset_config(ds: xr.Dataset) -> Any:
    """The config slice stored in a dataset's attributes."""
    return json.loads(ds.attrs["lgswfs_config"])


def describe(path: str | os.PathLike) -> str:
    """A readable summary of a dataset: provenance, dimensions, variables with units and shapes."""
    with xr.open_dataset(path, engine="netcdf4") as ds:
        lines = [f"{path}"]
        a = ds.attrs
        lines.append(f"  title:    {a.get('title', '')}")
        lines.append(
            f"  stage:    {a.get('lgswfs_stage', '?')}   model: {a.get('lgswfs_model', '?')}   "
            f"lgswfs {a.get('lgswfs_version', '?')}   {a.get('Conventions', '')}"
        )
        lines.append(f"  config:   sha256 {a.get('lgswfs_config_sha256', '?')[:16]}…")
        if "lgswfs_config" in a:
            cfg = json.dumps(json.loads(a["lgswfs_config"]), indent=2, sort_keys=True)
            lines += ["            " + s for s in cfg.splitlines()]
        lines.append("  dimensions:")
        for dim, size in ds.sizes.items():
            coord = ds.coords.get(dim)
            rng = ""
            if coord is not None and np.issubdtype(coord.dtype, np.number) and size > 0:
                rng = f"  [{coord.values.min():.4g} … {coord.values.max():.4g}] {coord.attrs.get('units', '')}"
            lines.append(f"    {dim:<24} {size:>8}{rng}")
        lines.append("  variables:")
        for name, var in list(ds.data_vars.items()) + [
            (k, v) for k, v in ds.coords.items() if k not in ds.dims
        ]:
            shape = "×".join(str(s) for s in var.shape) or "scalar"
            dims = ",".join(var.dims)
            lines.append(
                f"    {name:<24} ({dims}) {shape} {var.dtype}  [{var.attrs.get('units', '?')}]  "
                f"{var.attrs.get('long_name', '')}"
            )
        other = {
            k: v
            for k, v in a.items()
            if not k.startswith("lgswfs_") and k not in ("title", "Conventions", "source")
        }
        if other:
            lines.append("  attributes:")
            for k, v in other.items():
                lines.append(f"    {k} = {v}")
    return "\n".join(lines)
