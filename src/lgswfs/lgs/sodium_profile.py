"""Sodium density profiles: the named, parametrised families of the ``lgs.sodium_profile``
config section, profiles read from a file, and their extent in altitude (DESIGN §3.2).

Altitudes are km above the telescope, densities in arbitrary units (only their shape matters:
:func:`lgswfs.lgs.guide_star.from_config` normalises the return of the slices).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..units import FWHM_TO_SIGMA


def _gaussian(h: np.ndarray, centre: float, fwhm: float) -> np.ndarray:
    s = fwhm * FWHM_TO_SIGMA
    return np.exp(-0.5 * ((h - centre) / s) ** 2) / (s * np.sqrt(2 * np.pi))


def check_profile(altitudes_km: np.ndarray, density: np.ndarray) -> None:
    """Refuse a tabulated sodium profile that is not one: raise ValueError saying why.

    Checks: at least 3 points of equal count, finite values, altitudes strictly increasing and
    within (0, 1000) km (larger values are metres), density ≥ 0 and not all zero.
    """
    h, d = np.asarray(altitudes_km, dtype=float), np.asarray(density, dtype=float)
    if h.ndim != 1 or h.shape != d.shape:
        raise ValueError(f"{h.size} altitudes but {d.size} densities")
    if h.size < 3:
        raise ValueError(f"{h.size} points: at least 3 are needed")
    bad = np.flatnonzero(~np.isfinite(h) | ~np.isfinite(d))
    if bad.size:
        raise ValueError(f"row {bad[0] + 1} is not a finite number")
    step = np.flatnonzero(np.diff(h) <= 0)
    if step.size:
        k = int(step[0]) + 1
        raise ValueError(
            f"altitudes must increase strictly: row {k + 1} ({h[k]:g} km) after {h[k - 1]:g} km"
        )
    if h[0] <= 0 or h[-1] >= 1000:
        raise ValueError(f"altitudes {h[0]:g}–{h[-1]:g} are not in km (expected within 0–1000 km)")
    neg = np.flatnonzero(d < 0)
    if neg.size:
        raise ValueError(f"density must be non-negative: row {neg[0] + 1} is {d[neg[0]]:g}")
    if not np.any(d > 0):
        raise ValueError("the density is zero everywhere")


def read_profile(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Altitudes (km) and relative density of a measured sodium profile file.

    Formats:

    - CSV (``.csv``): lines starting with ``#`` are comments (the source); a header row names
      the columns, which must include ``altitude_km`` and ``density`` (others are ignored);
    - NetCDF (``.nc``): a variable ``density`` along one dimension whose coordinate
      ``altitude`` has ``units`` km.

    The density is relative (any unit per km): the pipeline normalises it to a unit column.

    Raises
    ------
    ValueError
        Naming the file and the problem (unknown format, missing column, :func:`check_profile`).
    """
    p = Path(path)
    try:
        if p.suffix == ".csv":
            lines = [
                ln for ln in p.read_text().splitlines() if ln.strip() and not ln.startswith("#")
            ]
            header = [c.strip() for c in lines[0].split(",")] if lines else []
            missing = [c for c in ("altitude_km", "density") if c not in header]
            if missing:
                raise ValueError(f"no column {', '.join(missing)} in the header {header}")
            rows = [[c.strip() for c in ln.split(",")] for ln in lines[1:]]
            table = {
                c: np.array([float(r[i]) for r in rows])
                for i, c in enumerate(header)
                if c in ("altitude_km", "density")
            }
            h, d = table["altitude_km"], table["density"]
        elif p.suffix == ".nc":
            import xarray as xr

            with xr.open_dataset(p) as ds:
                if "density" not in ds or "altitude" not in ds.coords:
                    raise ValueError("needs a variable 'density' and a coordinate 'altitude'")
                units = ds["altitude"].attrs.get("units")
                if units != "km":
                    raise ValueError(f"altitude has units {units!r}, not 'km'")
                h = ds["altitude"].values.astype(float)
                d = ds["density"].values.astype(float)
        else:
            raise ValueError(f"unknown format '{p.suffix}' (.csv or .nc)")
        check_profile(h, d)
    except (OSError, ValueError, IndexError) as err:
        raise ValueError(f"sodium profile {p}: {err}") from None
    return h, d


def sodium_density(profile: Mapping[str, Any], h_km: np.ndarray) -> np.ndarray:
    """Sodium density of a profile family member, normalised to unit column, per km.

    Parameters
    ----------
    profile : mapping
        ``kind`` ∈ {top_hat_peak, top_hat, gaussian, multi_peak, tabulated} and its parameters
        (km): top_hat_peak: bottom_km, top_km, peak_altitude_km, peak_fwhm_km, peak_fraction;
        top_hat: bottom_km, top_km; gaussian: altitude_km, fwhm_km;
        multi_peak: altitudes_km, fwhms_km, weights; tabulated: altitudes_km, density (a
        measured profile, linear between its points, 0 outside; the configuration's ``file``
        kind is read into it, :func:`lgswfs.pipeline.config.validate_config`).
    h_km : numpy.ndarray
        Altitudes, km.

    Returns
    -------
    numpy.ndarray
        Density, km⁻¹, same shape as ``h_km``.
    """
    h = np.asarray(h_km, dtype=float)
    kind = profile["kind"]
    if kind in ("top_hat", "top_hat_peak"):
        b, t = profile["bottom_km"], profile["top_km"]
        flat = ((h >= b) & (h <= t)) / (t - b)
        if kind == "top_hat":
            return flat
        f = profile["peak_fraction"]
        return (1 - f) * flat + f * _gaussian(
            h, profile["peak_altitude_km"], profile["peak_fwhm_km"]
        )
    if kind == "gaussian":
        return _gaussian(h, profile["altitude_km"], profile["fwhm_km"])
    if kind == "tabulated":
        a = np.asarray(profile["altitudes_km"], dtype=float)
        d = np.asarray(profile["density"], dtype=float)
        column = float(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(a)))
        return np.interp(h, a, d, left=0.0, right=0.0) / column
    if kind == "multi_peak":
        w = np.asarray(profile["weights"], dtype=float)
        w = w / w.sum()
        return sum(
            wi * _gaussian(h, a, f)
            for wi, a, f in zip(w, profile["altitudes_km"], profile["fwhms_km"], strict=True)
        )
    raise ValueError(f"unknown sodium profile kind '{kind}'")


def profile_extent_km(profile: Mapping[str, Any]) -> tuple[float, float]:
    """Altitude range (km) holding the profile: the top hat, ±3 FWHM around Gaussian peaks, or
    the table's."""
    kind = profile["kind"]
    lo, hi = np.inf, -np.inf
    if kind in ("top_hat", "top_hat_peak"):
        lo, hi = profile["bottom_km"], profile["top_km"]
    if kind == "top_hat_peak":
        a, f = profile["peak_altitude_km"], profile["peak_fwhm_km"]
        lo, hi = min(lo, a - 3 * f), max(hi, a + 3 * f)
    if kind == "gaussian":
        a, f = profile["altitude_km"], profile["fwhm_km"]
        lo, hi = a - 3 * f, a + 3 * f
    if kind == "tabulated":
        lo, hi = profile["altitudes_km"][0], profile["altitudes_km"][-1]
    if kind == "multi_peak":
        for a, f in zip(profile["altitudes_km"], profile["fwhms_km"], strict=True):
            lo, hi = min(lo, a - 3 * f), max(hi, a + 3 * f)
    return float(max(lo, 1.0)), float(hi)
