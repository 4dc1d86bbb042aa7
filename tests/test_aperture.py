"""Apertures (issue 22): the ELT's, TMT's and GMT's segment counts, their dimensions measured
along lines across the sampled aperture (a vane's width, a gap, a segment's flats), their
symmetries, the analytic collecting area against a Monte Carlo estimate with its statistical
error, the circular aperture against the pupil grid's mask, and geometry that makes no pupil
refused. (Pixel by pixel against HCIPy's apertures: ``tools/hcipy_apertures.py``, which needs
HCIPy in another environment.)"""

from __future__ import annotations

import numpy as np
import pytest

from lgswfs.optics import PupilGrid
from lgswfs.optics import aperture as ap


@pytest.fixture(scope="module")
def presets():
    return {name: make() for name, make in ap.PRESETS.items()}


def test_segment_counts_are_the_telescopes(presets):
    """ESO: 798 segments; TMT: 492; GMT: 7 mirrors."""
    assert {k: a.n_segments for k, a in presets.items()} == {"elt": 798, "tmt": 492, "gmt": 7}
    assert ap.circular(8.0).n_segments == 1


def _run_lengths(mask: np.ndarray, step: float) -> tuple[np.ndarray, np.ndarray]:
    """Lengths (m) of the runs of True and of False of a sampled line, inner runs only."""
    edges = np.flatnonzero(np.diff(mask.astype(int))) + 1
    runs = np.diff(edges) * step
    first_true = mask[edges[0]]
    return runs[0 if first_true else 1 :: 2], runs[1 if first_true else 0 :: 2]


def _line(a: ap.Aperture, start, direction, length: float, n: int = 400_001):
    t = np.linspace(0.0, length, n)
    d = np.asarray(direction) / np.hypot(*direction)
    return a.transmits(start[0] + t * d[0], start[1] + t * d[1]), length / (n - 1)


def test_the_elt_vane_gap_and_segment_have_their_widths(presets):
    """Across a vane: 0.4 m opaque; from one segment centre to its neighbour's along the flat
    normal: a 4 mm gap and each segment 1.2557 m flat to flat (1.45 m corner to corner)."""
    elt = presets["elt"]
    # a vane at 30°, crossed perpendicularly 12 m out, on a line that stays on one segment row
    v = np.radians(30.0)
    centre = 12.0 * np.array([np.cos(v), np.sin(v)])
    normal = np.array([-np.sin(v), np.cos(v)])
    on, step = _line(elt, centre - 0.3 * normal, normal, 0.6)
    # the blocked run that contains the vane's centre line
    blocked = np.flatnonzero(~on)
    mid = np.argmin(np.abs(np.arange(on.size) * step - 0.3))
    run = np.flatnonzero(np.diff(np.concatenate([[0], (~on).astype(int), [0]])))
    starts, ends = run[::2], run[1::2]
    k = np.flatnonzero((starts <= mid) & (ends > mid))[0]
    width = (ends[k] - starts[k]) * step
    assert blocked.size and width == pytest.approx(0.4, abs=2 * step + 0.004)  # a gap may touch it
    # two neighbouring segments away from the vanes: along the lattice direction (90°)
    seg = elt.segments
    c = seg.centres()
    i = np.argmin(np.hypot(c[:, 0] - 8.0, c[:, 1]))  # near (8, 0): between the vanes at ±30°
    on, step = _line(elt, c[i], (0.0, 1.0), seg.pitch)
    lit, dark = _run_lengths(on, step)
    assert dark == pytest.approx([0.004], abs=2 * step)
    assert seg.flat_to_flat == pytest.approx(1.45 * np.sqrt(3) / 2, rel=1e-12)
    on, step = _line(elt, c[i] - 0.7 * np.array([0, 1]), (0.0, 1.0), 1.4)
    lit, _ = _run_lengths(on, step)
    assert lit.max() == pytest.approx(seg.flat_to_flat, abs=2 * step)


@pytest.mark.parametrize(
    ("name", "turn", "mirror"), [("elt", 60.0, True), ("tmt", 60.0, True), ("gmt", 120.0, False)]
)
def test_apertures_have_their_symmetries(presets, name, turn, mirror):
    """The ELT and TMT are unchanged by a turn of 60° and by the mirror y → −y; the GMT by a
    turn of 120° (its truss legs are not mirror-symmetric)."""
    a = presets[name]
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-a.diameter / 2, a.diameter / 2, (2, 200_000))
    t = np.radians(turn)
    here = a.transmits(x, y)
    turned = a.transmits(x * np.cos(t) - y * np.sin(t), x * np.sin(t) + y * np.cos(t))
    assert (here != turned).mean() < 1e-4  # points on an edge, to rounding
    if mirror:
        assert (here != a.transmits(x, -y)).mean() < 1e-4


@pytest.mark.parametrize("name", ["elt", "tmt", "gmt", "annulus"])
def test_analytic_area_against_monte_carlo(presets, name):
    """The collecting area against the fraction of uniform random points that transmit, within
    4 of its standard errors D² √(p(1 − p)/M)."""
    a = presets.get(name) or ap.circular(8.0, 0.14, {"count": 4, "width_m": 0.05, "angle_deg": 45})
    rng = np.random.default_rng(11)
    m = 1_000_000
    x, y = rng.uniform(-a.diameter / 2, a.diameter / 2, (2, m))
    p = a.transmits(x, y).mean()
    sem = a.diameter**2 * np.sqrt(p * (1 - p) / m)
    assert abs(p * a.diameter**2 - a.area()) < 4 * sem, (p * a.diameter**2, a.area(), sem)


def test_annulus_with_vanes_has_the_closed_form_area():
    """π/4 (D² − d²) − n w (D − d)/2 for vanes from the obstruction to the edge."""
    a = ap.circular(8.0, 0.14, {"count": 4, "width_m": 0.05, "angle_deg": 45})
    exact = np.pi / 4 * (8.0**2 - 1.12**2) - 4 * 0.05 * (4.0 - 0.56)
    assert a.area() == pytest.approx(exact, rel=1e-6)


def test_a_circular_aperture_sampled_at_pixel_centres_is_the_annulus():
    """The pupil grid's mask of a circular aperture: the pixel centres with ε R ≤ r ≤ R (the
    grid's default aperture: the disc)."""
    grid = PupilGrid(8.0, 64, ap.circular(8.0, 0.14))
    x, y = grid.meshgrid()
    r = np.hypot(x, y)
    np.testing.assert_array_equal(grid.mask(), (r <= 4.0) & (r >= 0.14 * 4.0))
    np.testing.assert_array_equal(grid.aperture.transmission(grid.coordinates) > 0, grid.mask())
    np.testing.assert_array_equal(PupilGrid(8.0, 64).mask(), r <= 4.0)
    assert grid.central_obstruction == pytest.approx(0.14)


def test_supersampled_transmission_is_the_fraction_of_the_pixel_that_transmits():
    """A half-plane edge through pixel centres: the pixels it crosses transmit half, to the
    sub-sampling."""
    a = ap.Aperture(4.0, vanes=(ap.Vane((0.0, -10.0), 90.0, 1.5),))  # opaque for |x| ≤ 0.75 m
    c = (np.arange(8) + 0.5 - 4) * 0.5  # pixel centres at ±0.25, ±0.75, … m
    t = a.transmission(c, supersample=8)
    row = t[4]  # y = 0.25
    np.testing.assert_allclose(row[[3, 4]], 0.0)  # x = ±0.25: inside the vane
    np.testing.assert_allclose(row[[2, 5]], 0.5)  # x = ±0.75: half the pixel past the edge


def test_geometry_that_makes_no_pupil_is_refused():
    with pytest.raises(ValueError, match="obstruction"):
        ap.Aperture(8.0, obstruction=8.0)
    with pytest.raises(ValueError, match="gap"):
        ap.HexagonalSegments(1.0, 0.5, 90.0, frozenset({(0, 0)}))  # as wide as the segment
    with pytest.raises(ValueError, match="vane"):
        ap.circular(8.0, 0.1, {"count": 3, "width_m": 5.0})
    with pytest.raises(ValueError, match="segments reach"):
        ap.Aperture(30.0, segments=ap.elt().segments)
