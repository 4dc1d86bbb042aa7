"""Limiting magnitude against an analytic Strehl curve (the model curves themselves run in the
CI's small-profile pipeline)."""

import numpy as np
import pytest

from lgswfs.stages.predictions import limiting_magnitude


def test_limiting_magnitude_of_an_analytic_curve():
    """SR = exp(−a − b 10^{0.4 m}) (photon noise ∝ 1/N_ph) falls to half of exp(−a) where
    b 10^{0.4 m} = ln 2."""
    a, b = 1.8, 1e-4
    m = np.linspace(3, 15, 1201)
    sr = np.exp(-a - b * 10 ** (0.4 * m))
    expected = 2.5 * np.log10(np.log(2) / b)
    assert limiting_magnitude(m, sr, 0.5 * np.exp(-a)) == pytest.approx(expected, abs=1e-4)
    assert np.isnan(limiting_magnitude(m, sr, 1e-300))
