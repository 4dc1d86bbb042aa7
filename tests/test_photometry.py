import numpy as np
import pytest

from lgswfs.optics.aperture import circular, elt
from lgswfs.optics.photometry import (
    magnitude_from_photons,
    photons,
    photons_per_frame,
)


def test_paper_reference_flux():
    """Paper, caption of fig_SH_OL_16m: 16 m, 1 kHz, magnitude 10 → 1.8e5 photons on the pupil."""
    n = photons_per_frame(10.0, circular(16.0).area(), 1000.0)
    assert n == pytest.approx(8.96e9 * 1e-4 * np.pi * 64 * 1e-3, rel=1e-12)
    assert n == pytest.approx(1.8e5, rel=0.005)


def test_five_magnitudes_is_a_factor_100():
    a = circular(8.0).area()
    assert photons_per_frame(5.0, a, 500.0) / photons_per_frame(10.0, a, 500.0) == pytest.approx(
        100
    )


def test_magnitude_round_trip():
    a = circular(40.0, 0.1).area()
    m = np.array([5.0, 9.5, 14.0])
    assert magnitude_from_photons(
        photons_per_frame(m, a, 1e3, throughput=0.5), a, 1e3, throughput=0.5
    ) == pytest.approx(m)


def test_photons_are_proportional_to_the_collecting_area():
    """An obstruction of ε D takes 1 − ε² of the disc's photons; the ELT's 798 segments less
    their spiders collect their area (√3/2 f² each, f the flat-to-flat width, less the vanes'),
    which is the lit area a Monte Carlo over the aperture measures."""
    ph = {"frame_rate_hz": 500.0, "zero_point_photons_per_s_per_m2": 8.96e9, "throughput": 1.0}
    disc, annulus = (photons(ph, [10.0], circular(10.0, e))[0] for e in (0.0, 0.5))
    assert annulus / disc == pytest.approx(0.75, rel=1e-12)
    a = elt()
    f = a.segments.flat_to_flat
    segments = 798 * np.sqrt(3) / 2 * f**2
    vanes = sum(v.area_over(a.mirrors, a.diameter) for v in a.vanes)
    assert 0.02 < vanes / segments < 0.04  # six 0.4 m vanes over ~14 m of segments each
    assert photons(ph, [10.0], a)[0] / disc == pytest.approx(
        (segments - vanes) / (np.pi * 25.0), rel=1e-12
    )
    # and against the lit area of uniform random points, independent of the area's formula:
    # within 4 standard errors D² √(p(1 − p)/M)
    rng = np.random.default_rng(5)
    m = 1_000_000
    x, y = rng.uniform(-a.diameter / 2, a.diameter / 2, (2, m))
    p = a.transmits(x, y).mean()
    lit, sem = p * a.diameter**2, a.diameter**2 * np.sqrt(p * (1 - p) / m)
    assert abs(photons(ph, [10.0], a)[0] / disc * np.pi * 25.0 - lit) < 4 * sem


def test_bad_geometry():
    with pytest.raises(ValueError):
        circular(-1.0)
    with pytest.raises(ValueError):
        circular(8.0, 1.0)
