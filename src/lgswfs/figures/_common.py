"""Helpers and styles shared by the figure modules."""

from __future__ import annotations

import numpy as np
import xarray as xr

CL_STYLE = {
    "sh_lgs": ("tab:green", "SH LGS"),
    "pwfs_lgs": ("tab:red", "PWFS LGS"),
    "pwfs_ngs": ("tab:blue", "PWFS NGS"),
}
"""Closed-loop case → (colour, label), the same in fig_CL, fig_CL_noise_validation and
fig_CL_{prediction}."""


def photons_at(ds: xr.Dataset, magnitude: float) -> str:
    """'N_ph = … at magnitude m' from a dataset with n_photons(magnitude)."""
    m, n = ds["magnitude"].values, ds["n_photons"].values
    val = np.exp(np.interp(magnitude, m, np.log(n)))
    e = int(np.floor(np.log10(val)))
    return rf"$N_{{ph}}$ = {val / 10**e:.1f}×10$^{e}$ at magnitude {magnitude:g}"
