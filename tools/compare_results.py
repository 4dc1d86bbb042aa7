"""Compare two result trees file by file: which datasets are byte-identical, which differ and how.

Usage::

    python tools/compare_results.py BEFORE/results AFTER/results

Every file under both roots is compared byte for byte. A NetCDF that differs is opened on both
sides and the difference is named: variables whose values differ (largest absolute and relative
difference), variables or attributes present on one side only, and attributes (global and per
variable) whose values differ. Files present on one side only are listed. Figures (PNG) and
the report are compared bytes only. Exit status 0 when every common NetCDF is byte-identical.
"""

from __future__ import annotations

import argparse
import filecmp
import sys
from pathlib import Path

import numpy as np
import xarray as xr


def _attr_differences(a: dict, b: dict, where: str) -> list[str]:
    out = []
    for k in sorted(set(a) | set(b)):
        if k not in a or k not in b:
            out.append(f"{where}attribute {k}: only {'after' if k in b else 'before'}")
        elif not np.array_equal(np.asarray(a[k]), np.asarray(b[k])):
            out.append(f"{where}attribute {k}: {str(a[k])[:60]!r} → {str(b[k])[:60]!r}")
    return out


def _value_difference(x: xr.DataArray, y: xr.DataArray) -> str | None:
    if x.dims != y.dims or x.shape != y.shape:
        return f"dims {x.dims}{x.shape} → {y.dims}{y.shape}"
    u, v = x.values, y.values
    if u.dtype.kind in "fc" and v.dtype.kind in "fc":
        if np.array_equal(u, v, equal_nan=True):
            return None
        d = np.abs(u - v)
        scale = np.maximum(np.abs(u), np.abs(v))
        rel = np.nanmax(np.where(scale > 0, d / np.where(scale > 0, scale, 1), 0))
        return f"values: max |Δ| {np.nanmax(d):.3g}, max relative {rel:.3g}"
    return None if np.array_equal(u, v) else "values differ"


def describe(before: Path, after: Path) -> list[str]:
    """What differs between two NetCDF files (empty: the same content, different bytes)."""
    with xr.open_dataset(before) as a, xr.open_dataset(after) as b:
        out = _attr_differences(a.attrs, b.attrs, "")
        names = set(a.variables) | set(b.variables)
        for n in sorted(names):
            if n not in a.variables or n not in b.variables:
                out.append(f"variable {n}: only {'after' if n in b.variables else 'before'}")
                continue
            diff = _value_difference(a[n], b[n])
            if diff:
                out.append(f"variable {n}: {diff}")
            out += _attr_differences(a[n].attrs, b[n].attrs, f"{n}: ")
        return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    args = parser.parse_args()
    files_a = {p.relative_to(args.before) for p in args.before.rglob("*") if p.is_file()}
    files_b = {p.relative_to(args.after) for p in args.after.rglob("*") if p.is_file()}
    common = sorted(files_a & files_b)
    same, differ = [], []
    for rel in common:
        (
            same if filecmp.cmp(args.before / rel, args.after / rel, shallow=False) else differ
        ).append(rel)
    nc_same = sum(1 for r in same if r.suffix == ".nc")
    nc_differ = [r for r in differ if r.suffix == ".nc"]
    print(f"{len(common)} files in both: {len(same)} byte-identical ({nc_same} NetCDF)")
    for rel in differ:
        print(f"DIFFERS {rel}")
        if rel.suffix == ".nc":
            for line in describe(args.before / rel, args.after / rel) or ["same content"]:
                print(f"    {line}")
    for rel in sorted(files_a - files_b):
        print(f"only before: {rel}")
    for rel in sorted(files_b - files_a):
        print(f"only after: {rel}")
    return 1 if nc_differ else 0


if __name__ == "__main__":
    sys.exit(main())
