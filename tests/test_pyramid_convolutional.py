"""Convolutional pyramid model with an extended source (the paper's route, §2.3, §3.1): the exact
linearisation of an infinite pupil, the full-aperture source image, the point-source limit,
symmetry and sign, and the route against two independent diffractive results — the modulated
pyramid (a ring source) and the brute-force LGS reference (a round Gaussian source).

The sensitivities are compared per photon entering the pupil (s_RON × f and s_γ × √f, f the
share of the pupil's light in the valid pixels each model assumes): the noise budget takes
N_ph = f × the pupil's photons, so these are what set the propagated noise."""

import numpy as np
import pytest
import scipy.sparse as sp

from lgswfs.estimation.sensitivity import least_squares_variances
from lgswfs.lgs.guide_star import LaserGuideStar
from lgswfs.optics.pupil import PupilGrid
from lgswfs.pyramid import convolutional as pc
from lgswfs.pyramid.diffractive import Pyramid, mode_phases, pupil_images, pyramid_model
from lgswfs.pyramid.reference import lgs_signal, reference_frame
from lgswfs.stages import modes
from lgswfs.stages.common import modal_basis
from lgswfs.units import FWHM_TO_SIGMA, RAD_TO_ARCSEC

WL = 589e-9


def modes_config(diameter: float, n: int, n_modes: int) -> dict:
    return {
        "telescope": f"{diameter:g}m",
        "diameter_m": diameter,
        "central_obstruction": 0.0,
        "n_subapertures": n,
        "mechanical_coupling": 0.35,
        "valid_actuator_margin": 0.3,
        "n_modes": n_modes,
        "pixels_per_subaperture": 4,
        "atmosphere": {"r0_m": 0.15, "r0_wavelength_m": 5e-7, "L0_m": 25.0},
        "wavelength_sensing_m": WL,
    }


@pytest.fixture(scope="module")
def modes_8m():
    """8 m, 16 × 16 pixels, tip, tilt, focus and 57 KL modes."""
    return modes.compute(modes_config(8.0, 16, 60), progress=False)


@pytest.fixture(scope="module")
def modes_2m():
    """2 m, 8 × 8 pixels, tip, tilt, focus and 5 KL modes (as stages.pwfs_lgs_convergence.convergence_study)."""
    return modes.compute(modes_config(2.0, 8, 8), progress=False)


@pytest.fixture(scope="module")
def small_2m(modes_2m):
    """Unmodulated 2 m pyramid, 4 pupil samples per pixel, its modes and exact point-source D."""
    model = pyramid_model(Pyramid(2.0, 8, WL, 0.0, pupil_samples=4), batch=16, workers=1)
    phases = mode_phases(modal_basis(modes_2m), model.sensor)
    return model, phases, model.jacobian(phases)


def sensitivities(model, D, i0):
    """s_RON, s_γ (paper Eq. 9, 10) with the least-squares reconstructor."""
    v_ron, v_ph = least_squares_variances(D, [sp.identity(D.shape[0]), sp.diags(i0)])
    return np.sqrt(model.n_sap / v_ron), 1.0 / np.sqrt(v_ph)


def gaussian_image(sensor: Pyramid, fwhm_lambda_over_d: float) -> np.ndarray:
    lod = sensor.wavelength / sensor.diameter * RAD_TO_ARCSEC
    return pc.full_aperture_image(
        LaserGuideStar.gaussian_spot(fwhm_lambda_over_d * lod),
        sensor.diameter,
        sensor.wavelength,
        sensor.n_fft,
        sensor.samples_per_lambda_over_d,
    )


def test_model_is_the_exact_linearisation_of_a_pupil_filling_the_grid():
    """Eq. 2 against a textbook propagation: explicit DFT matrices, every focal sample of a random
    ω a separate incoherent tilt, a field of amplitude 1 over the whole periodic grid, the frame's
    derivative by central differences, binned like a frame."""
    pyr = Pyramid(1.0, 4, WL, 0.0, pupil_samples=2)
    model = pyramid_model(pyr, workers=1)
    n, npup, s = pyr.n_fft, pyr.n_pupil, pyr.face_shift
    rng = np.random.default_rng(5)
    omega = rng.random((n, n))
    omega /= omega.sum()
    phase = rng.normal(size=(npup, npup)) * pyr.pupil_mask()
    full = np.zeros((n, n))
    full[:npup, :npup] = phase
    j = np.arange(n) - (npup - 1) / 2  # pupil samples about the pupil centre, whole grid
    u = np.arange(n) + 0.5 - n / 2
    W = np.exp(-2j * np.pi * np.outer(u, j) / n)
    V = np.exp(2j * np.pi * np.outer(u, u) / n) / n
    mask = np.exp(-2j * np.pi * s * (np.abs(u)[:, None] + np.abs(u)[None, :]) / n)

    def frame(eps):
        out = np.zeros((n, n))
        for ky in range(n):
            for kx in range(n):
                e = np.exp(2j * np.pi * (u[kx] * j[None, :] + u[ky] * j[:, None]) / n)
                e = e * np.exp(1j * eps * full)
                out += omega[ky, kx] * np.abs(V @ ((W @ e @ W.T) * mask) @ V.T) ** 2
        return out

    np.testing.assert_allclose(frame(0.0), 1.0, atol=1e-12)  # the flat intensity of one sample
    eps = 1e-4
    d = (frame(eps) - frame(-eps)) / (2 * eps)
    lo, hi = pyr.image_origins()
    idx = np.concatenate([lo + np.arange(npup), hi + np.arange(npup)])
    det = d[np.ix_(idx, idx)].reshape(8, 2, 8, 2).sum(axis=(1, 3))
    brute = pupil_images(det)[:, model.valid_pixels].ravel() / pyr.pupil_mask().sum()
    conv = pc.convolutional_response(model, pc.source_from_image(pyr, omega), phase[None])[:, 0]
    np.testing.assert_allclose(conv, brute, rtol=0, atol=1e-7 * np.abs(brute).max())


def test_point_and_image_routes_agree_and_the_impulse_response_has_four_lobes():
    pyr = Pyramid(2.0, 8, WL, 0.0, pupil_samples=4)
    n, s = pyr.n_fft, pyr.face_shift
    rng = np.random.default_rng(6)
    ky, kx = rng.integers(0, n, size=(2, 30))
    w = rng.random(30)
    w /= w.sum()
    image = np.zeros((n, n))
    np.add.at(image, (ky, kx), w)
    u = pc.focal_positions(pyr)
    a = pc.source_from_points(pyr, np.stack([u[kx], u[ky]], axis=1), w)
    b = pc.source_from_image(pyr, image)
    np.testing.assert_allclose(a.transfer_function, b.transfer_function, atol=1e-13)
    np.testing.assert_allclose(a.face_fractions, b.face_fractions, atol=1e-13)
    # a piston gives no signal, the faces shift their light by (±s, ±s)
    ir = pc.impulse_response(pc.source_from_image(pyr, gaussian_image(pyr, 4.0)).transfer_function)
    assert abs(ir.sum()) < 1e-12 * np.abs(ir).max()
    c, h = n // 2, s // 2
    lobes = sum(
        (ir[c + dy - h : c + dy + h, c + dx - h : c + dx + h] ** 2).sum()
        for dy in (-s, s)
        for dx in (-s, s)
    )
    assert lobes > 0.99 * (ir**2).sum()


def test_full_aperture_image_of_a_gaussian_spot_is_a_round_gaussian():
    pyr = Pyramid(2.0, 8, WL, 0.0, pupil_samples=8)
    fwhm = 4.0  # λ/D
    img = gaussian_image(pyr, fwhm)
    u = pc.focal_positions(pyr)
    assert img.sum() == pytest.approx(1.0, abs=1e-12)
    mx, my = img.sum(axis=0) @ u, img.sum(axis=1) @ u
    vx, vy = img.sum(axis=0) @ u**2, img.sum(axis=1) @ u**2
    cxy = u @ img @ u
    h = 1.0 / pyr.samples_per_lambda_over_d
    sigma2 = (fwhm * FWHM_TO_SIGMA) ** 2 + h**2 / 12  # Sheppard's correction for the cells
    assert abs(mx) < 1e-12 and abs(my) < 1e-12 and abs(cxy) < 1e-12
    assert vx == pytest.approx(sigma2, rel=1e-9) and vy == pytest.approx(sigma2, rel=1e-9)
    # the point limit is δ at the apex, as the model represents it
    point = pc.full_aperture_image(
        LaserGuideStar.gaussian_spot(0.0), 2.0, WL, pyr.n_fft, pyr.samples_per_lambda_over_d
    )
    np.testing.assert_array_equal(point, pc.point_source_image(pyr))
    with pytest.raises(ValueError, match="pupil_samples"):
        gaussian_image(pyr, 30.0)


def test_full_aperture_image_is_the_pupil_average_of_the_kernels():
    """An elongated LGS (launcher at −y): against LaserGuideStar.kernel_image summed directly at
    the cell centres (midpoint rule, error ≈ (h/σ)²/24 per axis, 5e-3 of the peak here) over the
    same pupil points;
    centred on the apex (h_ref is the return-weighted focus) and elongated along y."""
    d_tel = 2.0
    pyr = Pyramid(d_tel, 8, WL, 0.0, pupil_samples=8)
    lgs = LaserGuideStar(np.linspace(85e3, 95e3, 5), np.full(5, 0.2), (0.0, -d_tel / 2), 0.3)
    n_pts = 12
    img = pc.full_aperture_image(
        lgs, d_tel, WL, pyr.n_fft, pyr.samples_per_lambda_over_d, n_pupil_points=n_pts
    )
    lod = WL / d_tel * RAD_TO_ARCSEC
    theta = pc.focal_positions(pyr) * lod
    tx, ty = np.meshgrid(theta, theta)
    grid = PupilGrid(d_tel, n_pts)
    x, y = grid.meshgrid()
    m = grid.mask()
    direct = sum(lgs.kernel_image(a, b, tx, ty) for a, b in zip(x[m], y[m], strict=True))
    direct *= (lod / pyr.samples_per_lambda_over_d) ** 2 / m.sum()
    np.testing.assert_allclose(img, direct, rtol=0, atol=6e-3 * direct.max())
    u = pc.focal_positions(pyr)
    assert abs(img.sum(axis=0) @ u) < 1e-9 and abs(img.sum(axis=1) @ u) < 1e-9
    assert img.sum(axis=1) @ u**2 > 1.3 * img.sum(axis=0) @ u**2  # 7.2 against 5.0 (λ/D)²


def test_point_source_gains_are_one(small_2m):
    """ω = δ, the model's own source: g = 1 exactly (both definitions), and D is the point-source
    matrix put per photon of the geometric valid fraction (the factor f_point / f_ω)."""
    model, phases, D0 = small_2m
    pyr = model.sensor
    point = pc.full_aperture_image(
        LaserGuideStar.gaussian_spot(0.0),
        pyr.diameter,
        WL,
        pyr.n_fft,
        pyr.samples_per_lambda_over_d,
    )
    for method in ("norm", "projection"):
        D, g = pc.convolutional_interaction_matrix(
            model, phases, point, method=method, point_matrix=D0
        )
        np.testing.assert_allclose(g, 1.0, rtol=1e-12)
    _, f_src = pc.reference_intensity(model, pc.source_from_image(pyr, point))
    f_point = (1 - model.outside_valid_fraction) * model.detector_fraction
    np.testing.assert_allclose(D, D0 * f_point / f_src, rtol=1e-12)
    with pytest.raises(ValueError, match="method"):
        pc.modal_optical_gains(model, phases, pc.model_source(model), method="ratio")


def test_round_source_symmetry_sign_and_gains_below_one(small_2m):
    """A round source keeps the x ↔ y symmetry (tilt = transposed tip with the faces (+x, −y) and
    (−x, +y) swapped; equal gains), a +x tilt sends light to the +x images (the convention of
    lgswfs.pyramid.diffractive), and the gains are < 1 and fall as the source grows."""
    model, phases, _ = small_2m
    pyr = model.sensor
    assert np.abs(phases[0].T - phases[1]).max() < 1e-12  # KL tip and tilt are transposes
    src = pc.source_from_image(pyr, gaussian_image(pyr, 4.0))
    d = pc.convolutional_response(model, src, phases[:2])
    nn = pyr.n_subapertures
    maps = np.zeros((4, nn, nn, 2))
    maps[:, model.valid_pixels] = d.reshape(4, -1, 2)
    swapped = maps[[0, 2, 1, 3]].transpose(0, 2, 1, 3)
    np.testing.assert_allclose(swapped[..., 0], maps[..., 1], atol=1e-12 * np.abs(maps).max())
    # sign: an explicit +x tilt
    x = pyr.pupil_grid.meshgrid()[0] * pyr.pupil_mask()
    faces = pc.convolutional_response(model, src, x[None]).reshape(4, -1).sum(axis=1)
    assert faces[1] > 0 and faces[3] > 0 and faces[0] < 0 and faces[2] < 0
    gains = [
        pc.modal_optical_gains(model, phases, pc.source_from_image(pyr, gaussian_image(pyr, f)))
        for f in (2.0, 4.0, 8.0)
    ]
    for g in gains:
        assert g[0] == pytest.approx(g[1], rel=1e-12)
        assert np.all(g < 1)
    assert np.all(gains[1] < gains[0]) and np.all(gains[2] < gains[1])


def per_pupil_photon(model, D, i0, f):
    """s_RON × f and s_γ × √f: the sensitivities the noise budget uses with N_ph = f N_pupil."""
    s_ron, s_gamma = sensitivities(model, D, i0)
    return s_ron * f, s_gamma * np.sqrt(f)


@pytest.mark.parametrize(
    ("radius", "mean_range"),
    [(3.0, (0.90, 1.0)), (4.0, (0.84, 0.94))],
)
def test_ring_gains_on_the_unmodulated_matrix_against_the_modulated_pyramid(
    modes_8m, radius, mean_range
):
    """ω = the modulation ring of R λ/D (the diffractive model's own K points): D_point (R = 0)
    times the convolutional gains against the diffractive modulated pyramid's D, same valid
    pixels (8 m, 16 × 16, ``pupil_samples`` 2).

    Measured, sensitivities per pupil photon, route / diffractive (s_RON; s_γ on average within 2 % of it):
    modes 4–60 on average 0.95 (R = 3), 0.88 (R = 4) [0.92, 0.90 at R = 2, 6], every mode within
    0.76–1.33; tip and tilt 1.8 × too sensitive, focus 1.4 ×. The columns themselves cannot
    agree (an unmodulated and a modulated pyramid answer with different patterns: a scalar per
    mode only rescales), so the test is on what the noise model uses. The low orders are where
    the approximation is worst: the ring's mutual intensity (a Bessel function) decays slowly,
    so the infinite pupil's light from outside the pupil edge spoils the response of the whole
    pupil (the edge pixels of the ring's convolutional tip response are 3–5 × the interior's).
    Calibrating instead on a modulated point source (R = 2) brings modes 4–60 to 0.96–1.03 and
    there the projection works too (0.90–0.97), both sources being in the slope regime."""
    p0 = Pyramid(8.0, 16, WL, 0.0, pupil_samples=2)
    m0 = pyramid_model(p0, workers=1)
    pm = Pyramid(8.0, 16, WL, radius, pupil_samples=2)
    mm = pyramid_model(pm, workers=1, valid_pixels=m0.valid_pixels)
    phases = mode_phases(modal_basis(modes_8m), p0)
    D_mod = mm.jacobian(phases)
    f_mod = (1 - mm.outside_valid_fraction) * mm.detector_fraction
    ring = pc.source_from_points(p0, pm.modulation_points())
    i0, f_ring = pc.reference_intensity(m0, ring)
    np.testing.assert_allclose(ring.face_fractions, 0.25, atol=1e-12)
    D, g = pc.convolutional_interaction_matrix(m0, phases, ring)
    r_ron, r_gamma = (
        a / b
        for a, b in zip(
            per_pupil_photon(m0, D, i0, f_ring),
            per_pupil_photon(mm, D_mod, mm.i0.astype(float), f_mod),
            strict=True,
        )
    )
    for r in (r_ron, r_gamma):
        assert mean_range[0] < r[3:].mean() < mean_range[1]
        assert np.all((r[3:] > 0.7) & (r[3:] < 1.45))
        assert 1.5 < r[0] < 2.2 and r[1] == pytest.approx(r[0], rel=1e-6)
    # the projection on the unmodulated response is no gain for the ring (nearly orthogonal)
    g_proj = pc.modal_optical_gains(m0, phases, ring, method="projection")
    assert np.median(g_proj[3:] / g[3:]) < 0.3


@pytest.mark.parametrize(
    ("fwhm", "tol"), [(4.0, 0.09), pytest.param(8.0, 0.06, marks=pytest.mark.slow)]
)
def test_round_gaussian_against_the_brute_force_reference(small_2m, fwhm, tol):
    """ω = a round Gaussian of FWHM 4 and 8 λ/D on 2 m, 8 × 8 pixels: the route's D against the
    brute-force diffractive reference (:func:`lgswfs.pyramid.reference.reference_frame`, push-pull of
    ±0.05 rad, its own I0 and valid fraction).

    Measured, per pupil photon, route / reference, modes 4–8: s_RON 0.93 (4 λ/D), 0.96 (8 λ/D)
    [0.90 at 2 λ/D], s_γ 0.92, 0.96; per mode 0.76–1.05 and 0.78–1.19 (focus −22 %, tip/tilt
    +4 %, +19 %). The error shrinks as the source grows (the coherence length λ/θ falls below
    the pixel). The raw sensitivities are 0.88, 0.93: the geometric valid fraction (0.97) is
    above the reference's (0.915, 0.94: an extended source still diffracts some light out of the
    pupil images). The projection gains give 0.42, 0.34: the reason for the norm definition.
    The choice of I0: the reference's s_γ computed with the convolutional I_c instead of its own
    I0 changes by ≤ 2.6 % (≤ 1 % at 8 λ/D), although the two I0 differ by 18 %, 9 % RMS."""
    model, phases, D0 = small_2m
    pyr = model.sensor
    lgs = LaserGuideStar.gaussian_spot(fwhm * WL / pyr.diameter * RAD_TO_ARCSEC)
    f0 = reference_frame(model, lgs)
    a = 0.05
    D_ref = np.stack(
        [
            lgs_signal(model, reference_frame(model, lgs, a * p), f0)
            - lgs_signal(model, reference_frame(model, lgs, -a * p), f0)
            for p in phases
        ],
        axis=1,
    ) / (2 * a)
    v = model.valid_pixels
    i0_ref = pupil_images(f0)[:, v].ravel()
    f_ref = i0_ref.sum() / f0.sum()
    i0_ref = i0_ref / i0_ref.sum()
    src = pc.source_from_image(pyr, gaussian_image(pyr, fwhm))
    i0, f_src = pc.reference_intensity(model, src)
    D, _ = pc.convolutional_interaction_matrix(model, phases, src, point_matrix=D0)
    ref_ron, ref_gamma = per_pupil_photon(model, D_ref, i0_ref, f_ref)
    ron, gamma = per_pupil_photon(model, D, i0, f_src)
    assert abs(np.mean(ron[3:] / ref_ron[3:]) - 1) < tol
    assert abs(np.mean(gamma[3:] / ref_gamma[3:]) - 1) < tol + 0.01
    assert np.all(np.abs(ron / ref_ron - 1) < 0.3)
    # I_c in place of the reference's own I0
    _, sg_own = sensitivities(model, D_ref, i0_ref)
    _, sg_ic = sensitivities(model, D_ref, i0)
    np.testing.assert_allclose(sg_ic, sg_own, rtol=0.03)
    # the projection definition is far off
    D_proj, _ = pc.convolutional_interaction_matrix(
        model, phases, src, method="projection", point_matrix=D0
    )
    ron_proj, _ = per_pupil_photon(model, D_proj, i0, f_src)
    assert np.mean(ron_proj[3:] / ref_ron[3:]) < 0.6


@pytest.mark.slow
def test_route_at_the_8m_operating_point_against_the_reference(repo):
    """The 8 m pyramid of config/config.yaml (16 × 16, 200 KL modes of the ``8m`` modes stage),
    a round 0.1″ Gaussian (6.6 λ/D), ``pupil_samples`` 2: the route against the brute-force
    reference (push-pull of every mode, 1581 beam samples per frame; ≈ 20 s).

    Measured, per pupil photon, route / reference, mean over modes 4–200 (s_RON; s_γ):
    unmodulated D_point, norm gains 0.82; 0.80 (0.81; 0.79 with 4 pupil samples; 0.82; 0.81 at
    0.2″), projection 0.18 — the unmodulated point source is the worst case of the infinite
    pupil (its coherence is total), and its convolutional response is too large by ≈ 15 %
    relative to the diffractive one (with the exact ‖D_point,i‖ as denominator: 0.95); D_point
    of the 4 λ/D modulated NGS pyramid, calibrated on its ring: norm 0.965; 0.94 (0.98; 0.96 at
    0.2″), projection 0.93; 0.90 — the ring and the source are then both in the slope regime.
    The local (geometric) model gives 2.5 here (1.6 at 0.2″)."""
    import yaml

    from lgswfs.pipeline.config import telescope_slice, validate_config

    with open(repo / "config" / "config.yaml") as fh:
        cfg = validate_config(yaml.safe_load(fh))
    mds = modes.compute(telescope_slice(cfg, "8m"), workers=1, progress=False)
    pyr = Pyramid(8.0, 16, WL, 0.0, pupil_samples=2)
    model = pyramid_model(pyr, batch=16, workers=1)
    phases = mode_phases(modal_basis(mds), pyr)
    lgs = LaserGuideStar.gaussian_spot(0.1)
    f0 = reference_frame(model, lgs)
    a = 0.05
    D_ref = np.stack(
        [
            lgs_signal(model, reference_frame(model, lgs, a * p), f0)
            - lgs_signal(model, reference_frame(model, lgs, -a * p), f0)
            for p in phases
        ],
        axis=1,
    ) / (2 * a)
    i0_ref = pupil_images(f0)[:, model.valid_pixels].ravel()
    f_ref = i0_ref.sum() / f0.sum()
    ref_ron, ref_gamma = per_pupil_photon(model, D_ref, i0_ref / i0_ref.sum(), f_ref)
    src = pc.source_from_image(pyr, pc.full_aperture_image(lgs, 8.0, WL, pyr.n_fft, 2.0))
    i0, f_src = pc.reference_intensity(model, src)
    ngs = pyramid_model(
        Pyramid(8.0, 16, WL, 4.0, pupil_samples=2), workers=1, valid_pixels=model.valid_pixels
    )
    D_point, D_ngs = model.jacobian(phases), ngs.jacobian(phases)
    cases = {
        ("unmodulated", "norm"): ((0.78, 0.86), (0.76, 0.84)),
        ("unmodulated", "projection"): ((0.0, 0.3), (0.0, 0.3)),
        ("ngs", "norm"): ((0.93, 1.0), (0.90, 0.98)),
        ("ngs", "projection"): ((0.89, 0.96), (0.86, 0.94)),
    }
    for (cal, method), (range_ron, range_gamma) in cases.items():
        m, Dp = (model, D_point) if cal == "unmodulated" else (ngs, D_ngs)
        D, _ = pc.convolutional_interaction_matrix(m, phases, src, method=method, point_matrix=Dp)
        ron, gamma = per_pupil_photon(model, D, i0, f_src)
        r, q = np.mean(ron[3:] / ref_ron[3:]), np.mean(gamma[3:] / ref_gamma[3:])
        assert range_ron[0] < r < range_ron[1], (cal, method, r)
        assert range_gamma[0] < q < range_gamma[1], (cal, method, q)
