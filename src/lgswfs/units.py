"""Unit conversions shared by every model (angles on the sky, Gaussian widths)."""

from __future__ import annotations

import numpy as np

RAD_TO_ARCSEC = 180.0 / np.pi * 3600.0
"""Arcseconds per radian."""
FWHM_TO_SIGMA = 1.0 / (2.0 * np.sqrt(2.0 * np.log(2.0)))
"""Standard deviation of a Gaussian per unit full width at half maximum."""
