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
