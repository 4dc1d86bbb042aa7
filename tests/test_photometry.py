import numpy as np
import pytest

from lgswfs.optics.photometry import collecting_area, magnitude_from_photons, photons_per_frame


def test_paper_reference_flux():
    """Paper, caption of fig_SH_OL_16m: 16 m, 1 kHz, magnitude 10 → 1.8e5 photons on the pupil."""
    n = photons_per_frame(10.0, collecting_area(16.0), 1000.0)
    assert n == pytest.approx(8.96e9 * 1e-4 * np.pi * 64 * 1e-3, rel=1e-12)
    assert n == pytest.approx(1.8e5, rel=0.005)


def test_five_magnitudes_is_a_factor_100():
    a = collecting_area(8.0)
    assert photons_per_frame(5.0, a, 500.0) / photons_per_frame(10.0, a, 500.0) == pytest.approx(
        100
    )


def test_magnitude_round_trip():
    a = collecting_area(40.0, 0.1)
    m = np.array([5.0, 9.5, 14.0])
    assert magnitude_from_photons(
        photons_per_frame(m, a, 1e3, throughput=0.5), a, 1e3, throughput=0.5
    ) == pytest.approx(m)


def test_obstruction_reduces_area():
    assert collecting_area(10.0, 0.5) == pytest.approx(collecting_area(10.0) * 0.75)


@pytest.mark.parametrize("bad", [dict(diameter=-1.0), dict(diameter=8.0, central_obstruction=1.0)])
def test_bad_geometry(bad):
    with pytest.raises(ValueError):
        collecting_area(**bad)
