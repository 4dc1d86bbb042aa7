"""DM geometry and influence functions."""

import numpy as np
import pytest

from lgswfs.optics.deformable_mirror import DeformableMirror


@pytest.mark.parametrize("coupling", [0.15, 0.35, 0.6])
def test_coupling_at_neighbour_actuator(coupling):
    """The influence matrix, sampled on a grid through the actuators, equals the configured
    mechanical coupling at the neighbouring actuators and 1 at its own."""
    dm = DeformableMirror(4.0, 8, coupling, 0.3)
    pitch = dm.pitch
    coords = np.arange(-40, 41) * pitch / 10  # pixel centres on the actuator lattice
    F = dm.influence_matrix(coords).toarray()
    xa, ya = dm.actuator_positions()
    centre = int(np.argmin(np.hypot(xa, ya)))
    phase = F[:, centre].reshape(coords.size, coords.size)  # [y, x]
    i0 = 40
    assert phase[i0, i0] == pytest.approx(1.0, abs=1e-12)
    for dy, dx in [(0, 10), (0, -10), (10, 0), (-10, 0)]:
        assert phase[i0 + dy, i0 + dx] == pytest.approx(coupling, rel=1e-12)
    assert phase[i0 + 10, i0 + 10] == pytest.approx(
        coupling**2, rel=1e-12
    )  # diagonal: r² = 2 pitch²


def test_fried_geometry_and_valid_actuators():
    dm = DeformableMirror(8.0, 16, 0.35, 0.3)
    assert dm.n_actuators_across == 17
    xa, ya = dm.actuator_positions()
    # actuators at subaperture corners: multiples of the pitch, centred lattice
    np.testing.assert_allclose(np.mod(xa / dm.pitch + 8, 1), 0, atol=1e-12)
    assert np.hypot(xa, ya).max() <= 4.0 + 0.3 * dm.pitch + 1e-9
    # symmetric set: the mirror image of every actuator is an actuator
    pts = {(round(x, 9), round(y, 9)) for x, y in zip(xa, ya, strict=True)}
    assert all(
        (round(-x, 9), round(y, 9)) in pts and (round(x, 9), round(-y, 9)) in pts for x, y in pts
    )


def test_40m_has_the_papers_5100_actuators():
    """§3.2: 81 × 81 DM with ≈5100 actuators."""
    assert DeformableMirror(40.0, 80, 0.35, 0.3).n_valid == pytest.approx(5100, abs=20)


def test_sparse_matrix_equals_the_gaussian_to_threshold():
    dm = DeformableMirror(4.0, 8, 0.35, 0.3, threshold=1e-4)
    coords = (np.arange(48) + 0.5 - 24) * 4.0 / 48
    F = dm.influence_matrix(coords)
    x, y = np.meshgrid(coords, coords)
    xa, ya = dm.actuator_positions()
    dense = dm.influence(np.hypot(x.ravel()[:, None] - xa, y.ravel()[:, None] - ya))
    assert np.abs(F.toarray() - dense).max() < 1e-4
    assert F.nnz < 0.5 * dense.size


def test_mask_selects_rows():
    dm = DeformableMirror(4.0, 8, 0.35, 0.3)
    coords = (np.arange(32) + 0.5 - 16) * 4.0 / 32
    x, y = np.meshgrid(coords, coords)
    mask = np.hypot(x, y) <= 2.0
    full = dm.influence_matrix(coords).toarray()
    np.testing.assert_array_equal(dm.influence_matrix(coords, mask).toarray(), full[mask.ravel()])


@pytest.mark.parametrize("bad", [dict(mechanical_coupling=0.0), dict(mechanical_coupling=1.2)])
def test_bad_coupling(bad):
    with pytest.raises(ValueError):
        DeformableMirror(8.0, 16, **bad)


def test_valid_actuators_of_an_annulus_and_of_the_elt():
    """Valid: within margin · pitch of the mirrors. An annulus loses the actuators deeper than
    that in its obstruction (counted on the lattice), spiders change nothing; on the ELT the
    distance map agrees with a brute-force distance to the sampled segments to its step."""
    from scipy.spatial import cKDTree

    from lgswfs.optics.aperture import circular, elt

    disc = DeformableMirror(8.0, 16, 0.35, 0.3)
    annulus = DeformableMirror(8.0, 16, 0.35, 0.3, aperture=circular(8.0, 0.3))
    x, y = disc.actuator_positions()
    r = np.hypot(x, y)
    assert annulus.n_valid == disc.n_valid - int((r < 1.2 - 0.3 * 0.5 - 1e-9).sum()) == 208
    vanes = circular(8.0, 0.3, {"count": 4, "width_m": 0.3})
    assert DeformableMirror(8.0, 16, 0.35, 0.3, aperture=vanes).n_valid == annulus.n_valid
    a = elt()
    dm = DeformableMirror(a.diameter, 80, 0.35, 0.3, aperture=a)
    full = DeformableMirror(a.diameter, 80, 0.35, 0.3)
    xf, yf = full.actuator_positions()
    d = a.distance(xf, yf, step=dm.pitch / 16)
    c = (np.arange(1600) + 0.5 - 800) * (a.diameter / 1600)
    gx, gy = np.meshgrid(c, c)
    on = a.mirrors(gx, gy)
    exact = cKDTree(np.column_stack([gx[on], gy[on]])).query(np.column_stack([xf, yf]))[0]
    exact[a.mirrors(xf, yf)] = 0.0
    assert np.abs(d - exact).max() <= dm.pitch / 16 + a.diameter / 1600
    assert dm.n_valid == int((d <= 0.3 * dm.pitch + 1e-9).sum()) < full.n_valid
    assert not (np.hypot(*dm.actuator_positions()) < 4.0).any()  # the hexagonal hole
