"""Diffractive pyramid (NGS): normalisation, symmetry, signs, linearity, a brute-force reference,
convergence in modulation points and pupil sampling, and the geometric-optics gain ∝ 1/(πR)."""

import numpy as np
import pytest

from lgswfs.optics.aperture import circular
from lgswfs.pyramid.diffractive import (
    Pyramid,
    default_modulation_points,
    mode_phases,
    pupil_images,
    pyramid_model,
)
from lgswfs.stages import modes
from lgswfs.stages.common import modal_basis

WL = 589e-9
D_TEL = 8.0
N = 16
CFG = {
    "telescope": "8m",
    "diameter_m": D_TEL,
    "central_obstruction": 0.0,
    "n_subapertures": N,
    "mechanical_coupling": 0.35,
    "valid_actuator_margin": 0.3,
    "n_modes": 60,
    "pixels_per_subaperture": 4,
    "atmosphere": {"r0_m": 0.15, "r0_wavelength_m": 5e-7, "L0_m": 25.0},
    "wavelength_sensing_m": WL,
}


@pytest.fixture(scope="module")
def modes_ds():
    return modes.compute(CFG, progress=False)


def sensor(**kw) -> Pyramid:
    return Pyramid(D_TEL, N, WL, **kw)


def tilt_phase(pyr: Pyramid, alpha_x: float, alpha_y: float) -> np.ndarray:
    """φ = 2π (α_x x + α_y y) / λ, α in λ/D, on the sensor's pupil grid."""
    x, y = pyr.pupil_grid.meshgrid()
    lod = pyr.wavelength / pyr.diameter
    return 2 * np.pi * lod * (alpha_x * x + alpha_y * y) / pyr.wavelength


def unit_tip(pyr: Pyramid) -> np.ndarray:
    """A pure x-tilt of 1 rad RMS over the pupil pixels (zero mean)."""
    mask = pyr.pupil_mask()
    t = np.where(mask, pyr.pupil_grid.meshgrid()[0], 0.0)
    t[mask] -= t[mask].mean()
    return t / np.sqrt(np.mean(t[mask] ** 2))


def brute_force_frame(pyr: Pyramid, phase: np.ndarray) -> np.ndarray:
    """Textbook propagation with explicit DFT matrices, point by point (no FFT, no factorisation):
    E(u) = Σ_j A e^{iφ} e^{2iπ t·(j − j_c)/n} e^{−2iπ u·(j − j_c)/n} on half-integer u, times the
    pyramid e^{−2iπ s (|u_x| + |u_y|)/n}, back to half-integer positions x, |·|², averaged over
    the modulation points, cut into the four pupil images and binned."""
    n, npup, s = pyr.n_fft, pyr.n_pupil, pyr.face_shift
    jc = np.arange(npup) - (npup - 1) / 2
    u = np.arange(n) + 0.5 - n / 2
    x = np.arange(n) + 0.5 - n / 2
    W = np.exp(-2j * np.pi * np.outer(u, jc) / n)  # (n, n_pup)
    V = np.exp(2j * np.pi * np.outer(x, u) / n) / n  # (n, n)
    pyramid = np.exp(-2j * np.pi * s * (np.abs(u)[:, None] + np.abs(u)[None, :]) / n)
    field = pyr.pupil_mask() * np.exp(1j * phase)
    intensity = np.zeros((n, n))
    points = pyr.modulation_points() * pyr.samples_per_lambda_over_d
    for tx, ty in points:
        e = field * np.exp(2j * np.pi * (tx * jc[None, :] + ty * jc[:, None]) / n)
        out = V @ ((W @ e @ W.T) * pyramid) @ V.T
        intensity += np.abs(out) ** 2 / len(points)
    lo, hi = pyr.image_origins()
    idx = np.concatenate([lo + np.arange(npup), hi + np.arange(npup)])
    det = intensity[np.ix_(idx, idx)]
    p, nn = pyr.pupil_samples, pyr.n_subapertures
    det = det.reshape(2 * nn, p, 2 * nn, p).sum(axis=(1, 3))
    flat_total = pyr.pupil_mask().sum()  # padding 2: the detector holds all the light
    return det / flat_total


@pytest.mark.parametrize("radius", [0.0, 4.0])
def test_flat_frame_is_normalised_and_symmetric(radius):
    """A frame sums to 1, I0 to 1 over the valid pixels, and the four images are mirror images
    of one another (hence carry a quarter of the light each), to float32 rounding."""
    model = pyramid_model(sensor(modulation_lambda_over_d=radius))
    frame = model.flat_frame
    assert frame.shape == (2 * N, 2 * N)
    assert frame.sum(dtype=np.float64) == pytest.approx(1.0, abs=1e-6)
    assert model.i0.sum(dtype=np.float64) == pytest.approx(1.0, abs=1e-6)
    assert model.i0.shape == (4 * model.n_sap,) and model.n_valid == 4 * model.n_sap
    images = pupil_images(frame).astype(np.float64)
    np.testing.assert_allclose(images.sum(axis=(1, 2)), 0.25, atol=1e-6)
    tol = 1e-6 * images.max()
    np.testing.assert_allclose(images[1], images[0][:, ::-1], atol=tol)  # x → −x
    np.testing.assert_allclose(images[2], images[0][::-1, :], atol=tol)  # y → −y
    np.testing.assert_allclose(images[3], images[0][::-1, ::-1], atol=tol)
    np.testing.assert_allclose(images[0], images[0].T, atol=tol)  # x ↔ y
    # the light outside the valid pixels is what the docstring says
    expected = (0.25, 0.32) if radius == 0 else (0.03, 0.05)
    assert expected[0] < model.outside_valid_fraction < expected[1]


def test_valid_pixels_are_the_pupil():
    """Valid positions: pixels at least half inside the pupil, the same in the four images."""
    pyr = sensor()
    model = pyramid_model(pyr)
    p = pyr.pupil_samples
    inside = pyr.pupil_mask().reshape(N, p, N, p).mean(axis=(1, 3)) >= 0.5
    np.testing.assert_array_equal(model.valid_pixels, inside)
    assert model.n_sap == inside.sum()
    # an obstructed pupil loses its centre
    obstructed = pyramid_model(sensor(aperture=circular(D_TEL, 0.3)))
    assert not obstructed.valid_pixels[N // 2, N // 2]
    assert obstructed.n_sap < model.n_sap


def test_reduced_intensity_of_a_flat_wavefront_is_exactly_zero():
    model = pyramid_model(sensor())
    assert np.all(model.signal() == 0.0)
    zeros = np.zeros((model.sensor.n_pupil,) * 2)
    assert np.all(model.reduced_intensity(model.frame(zeros)) == 0.0)


def test_separable_model_matches_brute_force_propagation():
    """The factorised FFT model against explicit DFT matrices, on a random phase."""
    pyr = Pyramid(4.0, 8, WL, modulation_lambda_over_d=2.0, pupil_samples=2)
    rng = np.random.default_rng(1)
    phase = 0.5 * rng.standard_normal((pyr.n_pupil, pyr.n_pupil))
    ref = brute_force_frame(pyr, phase)
    got = pyramid_model(pyr).frame(phase)
    np.testing.assert_allclose(got, ref, atol=2e-6 * ref.max())


@pytest.mark.parametrize(("ax", "ay"), [(0.1, 0.0), (0.0, 0.1), (-0.1, 0.0), (0.0, -0.1)])
@pytest.mark.parametrize("radius", [0.0, 4.0])
def test_sign_of_tilt(ax, ay, radius):
    """Sign convention: φ = 2π α x/λ with α > 0 moves light from the two left pupil images
    (columns < N) to the two right ones; α_y > 0 from the bottom images to the top ones. The
    other axis does not change (symmetry)."""
    pyr = sensor(modulation_lambda_over_d=radius)
    model = pyramid_model(pyr)
    flux = pupil_images(model.frame(tilt_phase(pyr, ax, ay))).sum(axis=(1, 2))
    right_minus_left = (flux[1] + flux[3]) - (flux[0] + flux[2])
    top_minus_bottom = (flux[2] + flux[3]) - (flux[0] + flux[1])
    along, across = (
        (right_minus_left, top_minus_bottom) if ax else (top_minus_bottom, right_minus_left)
    )
    alpha = ax or ay
    assert np.sign(along) == np.sign(alpha) and abs(along) > 0.01
    assert abs(across) < 1e-6
    if radius > 0:  # geometric optics: (2/π) arcsin(α/R), within the diffraction excess (< 10 %)
        geometric = 2 / np.pi * np.arcsin(abs(alpha) / radius)
        assert abs(along) == pytest.approx(geometric, rel=0.1)


def test_pupil_images_are_not_inverted():
    """A phase bump at (+x, +y) in the pupil shows in every image at the same (+x, +y) pixel."""
    pyr = sensor()
    model = pyramid_model(pyr)
    x, y = pyr.pupil_grid.meshgrid()
    x0, y0 = 0.3 * D_TEL / 2, 0.5 * D_TEL / 2
    bump = 0.3 * np.exp(-((x - x0) ** 2 + (y - y0) ** 2) / (2 * (D_TEL / N) ** 2))
    delta = np.abs(pupil_images(model.frame(bump) - model.flat_frame))
    c = (np.arange(N) + 0.5 - N / 2) * pyr.pitch
    expect = (np.argmin(np.abs(c - y0)), np.argmin(np.abs(c - x0)))
    for q in range(4):
        peak = np.unravel_index(np.argmax(delta[q]), delta[q].shape)
        assert max(abs(peak[0] - expect[0]), abs(peak[1] - expect[1])) <= 1


def test_response_is_linear(modes_ds):
    """Push-pull at a and 2a gives twice the signal (the same D) to 1 %, for 60 KL modes at
    a = 0.05 rad RMS (the default calibration amplitude, 0.01 rad, is 25× more linear)."""
    pyr = sensor()
    model = pyramid_model(pyr)
    phases = mode_phases(modal_basis(modes_ds), pyr)
    d1 = model.interaction_matrix(phases, 0.05)
    d2 = model.interaction_matrix(phases, 0.1)
    assert d1.shape == (model.n_valid, 60)
    dev = np.linalg.norm(d2 - d1, axis=0) / np.linalg.norm(d1, axis=0)
    assert dev.max() < 0.01


@pytest.mark.slow
def test_default_modulation_points_are_converged(modes_ds):
    """Doubling the default K (4⌈πR⌉, two points per λ/D of the circle) changes every mode's
    sensitivities by < 1 % (in fact < 1e-3 %); the tip converges last, and K = 20 at R = 3 — half
    the default — is already off by more than 1 %, so the test can tell."""
    assert default_modulation_points(0) == 1
    assert default_modulation_points(3) == 40 and default_modulation_points(4) == 52
    assert default_modulation_points(0.5) == 8

    def sens(radius, k=None):
        pyr = sensor(modulation_lambda_over_d=radius, n_modulation_points=k)
        model = pyramid_model(pyr)
        return model.sensitivities(
            model.interaction_matrix(mode_phases(modal_basis(modes_ds), pyr))
        )

    for radius in (3.0, 4.0):
        k = default_modulation_points(radius)
        s1, s2 = sens(radius), sens(radius, 2 * k)
        for a, b in zip(s1, s2, strict=True):
            assert np.abs(b / a - 1).max() < 0.01
    coarse = sens(3.0, 20)
    assert abs(coarse[1][0] / sens(3.0)[1][0] - 1) > 0.01


def test_pupil_sampling_is_converged_for_low_orders(modes_ds):
    """pupil_samples 2 → 4: tip, tilt and focus sensitivities change by < 1 % (measured: 0.1 %
    and 0.2 %); higher modes by more (measured 2.8 % at most over the first 60 KL modes,
    asserted < 5 %)."""
    out = []
    for p in (2, 4):
        pyr = sensor(pupil_samples=p)
        model = pyramid_model(pyr)
        out.append(
            model.sensitivities(model.interaction_matrix(mode_phases(modal_basis(modes_ds), pyr)))
        )
    for a, b in zip(out[0], out[1], strict=True):
        assert np.abs(b[:3] / a[:3] - 1).max() < 0.01
        assert np.abs(b / a - 1).max() < 0.05


def test_padding_changes_the_modulated_tip_by_a_few_percent():
    """Opening a gap between the pupil images (padding 2 → 4, 2 → 4 samples per λ/D) changes
    the tip sensitivity of the 4 λ/D pyramid by ≈ 2 % (stated, not a convergence claim)."""
    s = []
    for padding in (2.0, 4.0):
        pyr = sensor(padding=padding)
        model = pyramid_model(pyr)
        s.append(model.sensitivities(model.interaction_matrix(unit_tip(pyr)[None]))[1][0])
    assert 0.0 < s[1] / s[0] - 1 < 0.03


def test_tip_sensitivity_follows_the_geometric_gain():
    """Geometric optics: a tilt α (λ/D) gives (I₊ − I₋)/(I₊ + I₋) = (2/π) arcsin(α/R) ≈ 2α/(πR),
    so with a uniform I0, s_γ(tip) = 2α₁/(πR) (α₁: tilt of 1 rad RMS) and s_RON = s_γ / 2.
    Diffraction (the PSF's finite width) adds a correction that falls as 1/R: measured +8 % at
    R = 3 and +4 % at R = 6 (+10 % and +6 % with 32 × 32 pixels), so s_γ lies within
    [1, 1.12] × geometric for R ≥ 3 and the ratio s(3)/s(6) within 2 × [1/1.12, 1.12]
    (measured 2.07)."""
    s = {}
    for radius in (3.0, 6.0):
        pyr = sensor(modulation_lambda_over_d=radius)
        model = pyramid_model(pyr)
        tip = unit_tip(pyr)
        mask = pyr.pupil_mask()
        x = pyr.pupil_grid.meshgrid()[0]
        slope = np.polyfit(x[mask], tip[mask], 1)[0]  # rad/m per rad RMS
        alpha = slope / (2 * np.pi) * pyr.diameter  # λ/D per rad RMS (2/π for a disc)
        s_ron, s_gamma = model.sensitivities(model.interaction_matrix(tip[None]))
        geometric = 2 * alpha / (np.pi * radius)
        assert 1.0 < s_gamma[0] / geometric < 1.12
        assert s_ron[0] == pytest.approx(s_gamma[0] / 2, rel=0.02)
        s[radius] = s_gamma[0], s_ron[0]
    for k in (0, 1):
        assert 2 / 1.12 < s[3.0][k] / s[6.0][k] < 2 * 1.12


def test_unmodulated_pyramid_is_more_sensitive_for_low_orders(modes_ds):
    """Without modulation the pyramid is far more sensitive on low orders: measured 15–19× the
    4 λ/D pyramid's s_RON and s_γ on tip and tilt, ≥ 3× on the first 20 modes, and the gap
    closes towards the modulation radius (≥ 1.5× over the first 60 modes)."""
    out = {}
    for radius in (0.0, 4.0):
        pyr = sensor(modulation_lambda_over_d=radius)
        model = pyramid_model(pyr)
        out[radius] = model.sensitivities(
            model.interaction_matrix(mode_phases(modal_basis(modes_ds), pyr))
        )
    for k in (0, 1):
        ratio = out[0.0][k] / out[4.0][k]
        assert np.all(ratio[:2] > 10)
        assert np.all(ratio[:20] > 2.5)
        assert np.all(ratio > 1.4)


def test_invalid_geometry_is_refused(modes_ds):
    with pytest.raises(ValueError):
        Pyramid(D_TEL, 15, WL, pupil_samples=1)  # an odd pupil cannot be centred
    with pytest.raises(ValueError):
        mode_phases(modal_basis(modes_ds), Pyramid(D_TEL, 8, WL))
    with pytest.raises(ValueError):
        pyramid_model(sensor()).frame(np.zeros((3, 3)))


def test_jacobian_is_the_limit_of_push_pull():
    """Push-pull differs from the exact linear response by O(a²): halving a divides the gap by 4;
    at a = 0.01 rad only the float32 round-off (~1e-5) is left."""
    m = pyramid_model(sensor(modulation_lambda_over_d=4.0, pupil_samples=4))
    x, y = m.sensor.pupil_grid.meshgrid()
    rng = np.random.default_rng(1)
    freqs = [(1, 0), (0, 1), (2, 1), (3, 3), (5, 2)]
    ph = np.stack(
        [np.cos(2 * np.pi * (k * x + q * y) / D_TEL + rng.uniform(0, 6)) for k, q in freqs]
    )
    J = m.interaction_matrix(ph)  # jacobian is the default

    def gap(a):
        P = m.interaction_matrix(ph, amplitude=a, method="push_pull")
        return np.linalg.norm(P - J) / np.linalg.norm(J)

    assert 3.6 < gap(0.08) / gap(0.04) < 4.4
    assert gap(0.01) < 1e-4
    with pytest.raises(ValueError, match="unknown method"):
        m.interaction_matrix(ph, method="finite")


def test_jacobian_about_a_residual_is_the_limit_of_push_pull_about_it():
    """About a residual of 1 rad RMS (the loop's operating point), the Jacobian is the limit of
    push-pull of the full non-linear frames about the same residual: halving a divides the gap
    by 4. The optical gains it holds are below 1 (the residual lowers the response), and about
    zero it is the flat-wavefront Jacobian itself."""
    m = pyramid_model(sensor(modulation_lambda_over_d=3.0, pupil_samples=4))
    x, y = m.sensor.pupil_grid.meshgrid()
    rng = np.random.default_rng(5)
    freqs = [(1, 0), (0, 1), (2, 1), (3, 3)]
    ph = np.stack(
        [np.cos(2 * np.pi * (k * x + q * y) / D_TEL + rng.uniform(0, 6)) for k, q in freqs]
    )
    ph /= ph[:, m.sensor.pupil_mask()].std(axis=1)[:, None, None]
    residual = rng.standard_normal(ph.shape[1:]) * m.sensor.pupil_mask()
    J = m.jacobian(ph, about=residual)

    def push_pull(a):
        cols = [
            (m.signal(residual + a * p).astype(float) - m.signal(residual - a * p)) / (2 * a)
            for p in ph
        ]
        return np.stack(cols, axis=1)

    def gap(a):
        return np.linalg.norm(push_pull(a) - J) / np.linalg.norm(J)

    assert 3.4 < gap(0.1) / gap(0.05) < 4.6
    flat = m.jacobian(ph)
    np.testing.assert_array_equal(m.jacobian(ph, about=np.zeros_like(residual)), flat)
    gains = np.einsum("ij,ij->j", J, flat) / np.einsum("ij,ij->j", flat, flat)
    assert np.all(gains < 0.95) and np.all(gains > 0.1)


def test_threads_share_the_jacobian_modes_without_changing_it():
    """Consistency check: the modes split between two threads give the same D as one thread."""
    pyr = Pyramid(D_TEL, 8, WL, 3.0, pupil_samples=4)
    rng = np.random.default_rng(3)
    phases = rng.standard_normal((5, pyr.n_pupil, pyr.n_pupil)).astype(np.float32)
    one = pyramid_model(pyr, workers=1).jacobian(phases)
    two = pyramid_model(pyr, workers=2).jacobian(phases)
    np.testing.assert_array_equal(one, two)


def test_an_annular_pupil_is_the_disc_with_the_obstruction_as_an_explicit_mask():
    """The modulated pyramid built on an annulus with spiders and the disc's pyramid whose pupil
    field is multiplied by that aperture's mask give the same frames (to float32 rounding), flat
    and aberrated, once both are normalised by their flat flux; hence the same sensitivities. A
    consistency check of the aperture's path into the model (both routes share the
    propagation); the physics of an obstructed pupil is tested against the brute-force
    reference (test_pyramid_extended) and the lit-part gradient (test_shack_hartmann)."""
    aperture = circular(D_TEL, 0.3, {"count": 4, "width_m": 0.3, "angle_deg": 45.0})
    annulus = pyramid_model(sensor(aperture=aperture))
    disc = pyramid_model(sensor())
    mask = aperture.transmits(*disc.sensor.pupil_grid.meshgrid())
    assert mask.sum() < disc.sensor.pupil_mask().sum()

    def explicit(phase):
        e = disc.pupil_field(phase) * mask
        return disc.incoherent_frame(e, disc.source_points(disc.sensor.modulation_points()))

    flat = np.zeros((annulus.sensor.n_pupil,) * 2)
    rng = np.random.default_rng(4)
    x, y = annulus.sensor.pupil_grid.meshgrid()
    aberrated = 0.7 * np.sin(2 * np.pi * (x + 0.6 * y) / D_TEL + rng.uniform(0, 6))
    norm = explicit(flat).sum(dtype=np.float64)
    for ph in (flat, aberrated):
        ref = explicit(ph) / norm
        np.testing.assert_allclose(annulus.frame(ph), ref, rtol=0, atol=2e-6 * ref.max())
