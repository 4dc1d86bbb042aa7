"""Von Kármán statistics against independent numerical integrals, literature constants and the
Kolmogorov limit."""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import j0

from lgswfs.atmosphere.turbulence import (
    PSD_CONSTANT,
    phase_covariance,
    phase_psd,
    phase_variance,
    r0_at_wavelength,
    structure_function,
)


def covariance_by_hankel_transform(r: float, r0: float, L0: float) -> float:
    """B(r) = ∫ Φ(f) J0(2π f r) 2π f df, by quadrature of the PSD (independent of the K_ν form)."""

    def integrand(f):
        return phase_psd(f, r0, L0) * j0(2 * np.pi * f * r) * 2 * np.pi * f

    total, edges = 0.0, np.concatenate([[0.0], np.logspace(-4, 3, 300)]) / max(r, L0 / 100)
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        total += quad(integrand, a, b, limit=200)[0]
    return total


def test_psd_constant():
    assert PSD_CONSTANT == pytest.approx(0.0229, abs=5e-5)


@pytest.mark.parametrize("r", [0.0, 0.1, 1.0, 5.0, 20.0])
def test_covariance_matches_psd_integral(r):
    r0, L0 = 0.15, 25.0
    assert phase_covariance(r, r0, L0) == pytest.approx(
        covariance_by_hankel_transform(r, r0, L0), rel=1e-4
    )


def test_variance_constant():
    """B(0) = 0.0863 (L0/r0)^(5/3) (Conan 2000, Sasiela 1994)."""
    assert phase_variance(1.0, 1.0) == pytest.approx(0.0863, abs=1e-4)


@pytest.mark.parametrize("r", [0.05, 0.5, 3.0, 15.0])
def test_structure_function_matches_psd_integral(r):
    """D(r) = 2 ∫ Φ(f) (1 − J0(2π f r)) 2π f df, by quadrature."""
    r0, L0 = 0.15, 25.0

    def integrand(f):
        return 2 * phase_psd(f, r0, L0) * (1 - j0(2 * np.pi * f * r)) * 2 * np.pi * f

    edges = np.concatenate([[0.0], np.logspace(-5, 3, 400)]) / r
    ref = sum(
        quad(integrand, a, b, limit=200)[0] for a, b in zip(edges[:-1], edges[1:], strict=True)
    )
    assert structure_function(r, r0, L0) == pytest.approx(ref, rel=1e-4)


def test_kolmogorov_limit():
    """D(r) → 6.88 (r/r0)^(5/3) for r ≪ L0 (correction of order (r/L0)^(1/3) ≈ 2e-3 here)."""
    r, r0, L0 = 0.01, 0.15, 1e6
    assert structure_function(r, r0, L0) == pytest.approx(6.8839 * (r / r0) ** (5 / 3), rel=1e-2)
    # and the deviation shrinks as L0 grows
    dev = [
        abs(structure_function(r, r0, L) / (6.8839 * (r / r0) ** (5 / 3)) - 1) for L in (1e2, 1e4)
    ]
    assert dev[1] < dev[0] / 3


def test_r0_scales_as_six_fifths():
    assert r0_at_wavelength(0.15, 500e-9, 1000e-9) == pytest.approx(0.15 * 2**1.2)
