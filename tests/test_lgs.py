"""LGS geometry and kernels against first-principles projection and analytic profile moments."""

import numpy as np
import pytest
from scipy.integrate import quad

from lgswfs.lgs.guide_star import from_config
from lgswfs.lgs.sodium_profile import sodium_density
from lgswfs.units import RAD_TO_ARCSEC

TOP_HAT = {"kind": "top_hat", "bottom_km": 80.0, "top_km": 100.0}


def lgs_cfg(profile, n=2001, inverse_square=False, zenith=0.0, pa=-90.0):
    return {
        "sodium_profile": {**profile, "n_altitudes": n},
        "return_inverse_square": inverse_square,
        "zenith_angle_deg": zenith,
        "beam_fwhm_arcsec": 1.0,
        "launch": {"position_angle_deg": pa, "radius_fraction": 1.0},
    }


@pytest.mark.parametrize(
    "profile",
    [
        TOP_HAT,
        {"kind": "gaussian", "altitude_km": 90.0, "fwhm_km": 5.0},
        {
            "kind": "top_hat_peak",
            "bottom_km": 80.0,
            "top_km": 100.0,
            "peak_altitude_km": 92.0,
            "peak_fwhm_km": 1.0,
            "peak_fraction": 0.4,
        },
        {
            "kind": "multi_peak",
            "altitudes_km": [85.0, 95.0],
            "fwhms_km": [2.0, 1.0],
            "weights": [2, 1],
        },
    ],
)
def test_profiles_have_unit_column(profile):
    assert quad(
        lambda h: sodium_density(profile, h), 60, 120, points=[80, 85, 90, 92, 95, 100], limit=400
    )[0] == pytest.approx(1.0, rel=1e-6)


def test_elongation_against_projection_from_first_principles():
    """Seen from pupil point r, the beam point at altitude h (above the launcher r_L) is in
    direction (r_L − r)/h: the streak from 80 to 100 km has length ρ (1/80 km − 1/100 km), which
    is ρ Δh / h_ref² to (Δh/2h)² (about 1 %)."""
    D = 40.0
    lgs = from_config(lgs_cfg(TOP_HAT), D)
    x = np.array([0.0, 10.0, -15.0, 0.0])
    y = np.array([0.0, 5.0, 12.0, 19.0])
    xl, yl = lgs.launch_position
    assert (xl, yl) == pytest.approx((0.0, -20.0))
    rho = np.hypot(xl - x, yl - y)
    exact = rho * (1 / 80e3 - 1 / 100e3) * RAD_TO_ARCSEC
    e = lgs.elongation(x, y)
    np.testing.assert_allclose(e["length_arcsec"], exact, rtol=2e-3)  # slice centres vs edges
    approx = rho * 20e3 / lgs.h_ref**2 * RAD_TO_ARCSEC
    np.testing.assert_allclose(e["length_arcsec"], approx, rtol=0.02)
    np.testing.assert_allclose(e["angle_deg"], np.degrees(np.arctan2(yl - y, xl - x)))
    # 40 m: the farthest subaperture sees ≈20″ (paper §1)
    assert lgs.elongation(0.0, 20.0)["length_arcsec"] == pytest.approx(20.6, abs=0.3)


def test_h_ref_is_the_harmonic_mean_altitude():
    """Uniform density over [80, 100] km without 1/h²: 1/h_ref = ⟨1/h⟩ = ln(100/80)/20 km."""
    lgs = from_config(lgs_cfg(TOP_HAT), 8.0)
    assert lgs.h_ref == pytest.approx(20e3 / np.log(100 / 80), rel=1e-6)


def test_lower_slices_appear_towards_the_launcher():
    lgs = from_config(lgs_cfg(TOP_HAT, n=11), 8.0)  # launcher at (0, -4)
    ell = lgs.offsets_arcsec_per_m  # positive for h < h_ref: displacement along r_L − r
    assert ell[np.argmin(lgs.altitudes)] > 0 > ell[np.argmax(lgs.altitudes)]
    # seen from (0, 4), the 80 km end of the streak is towards the launcher (−y), as the direct
    # projection (r_L − r)(1/h − 1/h_ref) says
    rho, psi = lgs.baselines(0.0, 4.0)
    low = np.argmin(lgs.altitudes)
    theta_y = ell[low] * rho * np.sin(psi)
    direct = (-4.0 - 4.0) * (1 / lgs.altitudes[low] - 1 / lgs.h_ref) * RAD_TO_ARCSEC
    assert theta_y == pytest.approx(direct) and theta_y < 0


def test_zenith_angle_shrinks_elongation_by_cos_z():
    a = from_config(lgs_cfg(TOP_HAT), 16.0).elongation(0.0, 8.0)["length_arcsec"]
    b = from_config(lgs_cfg(TOP_HAT, zenith=60.0), 16.0).elongation(0.0, 8.0)["length_arcsec"]
    assert b == pytest.approx(a * 0.5, rel=1e-6)


def test_kernel_transform_matches_numerical_fourier_transform_of_kernel_image():
    lgs = from_config(
        lgs_cfg(
            {
                "kind": "top_hat_peak",
                "bottom_km": 80.0,
                "top_km": 100.0,
                "peak_altitude_km": 90.0,
                "peak_fwhm_km": 1.0,
                "peak_fraction": 0.3,
            },
            n=81,
            inverse_square=True,
        ),
        16.0,
    )
    step = 0.05
    th = np.arange(-10, 10, step)
    tx, ty = np.meshgrid(th, th)
    x0, y0 = 3.0, 7.0
    img = lgs.kernel_image(x0, y0, tx, ty) * step**2
    assert img.sum() == pytest.approx(1.0, rel=1e-4)
    fx = np.array([[0.0, 0.1, 0.37, -0.2]])
    fy = np.array([[0.0, 0.25, -0.1, 0.6]])
    num = np.array(
        [
            np.sum(img * np.exp(-2j * np.pi * (u * tx + v * ty)))
            for u, v in zip(fx[0], fy[0], strict=True)
        ]
    )
    ana = lgs.kernel_transform(fx, fy, np.array([x0]), np.array([y0]))[0, 0]
    np.testing.assert_allclose(ana, num, atol=2e-4)


def test_peak_keeps_its_return_whatever_the_sampling():
    prof = {
        "kind": "top_hat_peak",
        "bottom_km": 80.0,
        "top_km": 100.0,
        "peak_altitude_km": 90.0,
        "peak_fwhm_km": 0.2,
        "peak_fraction": 0.5,
    }
    for n in (11, 41, 401):
        lgs = from_config(lgs_cfg(prof, n=n), 8.0)
        near = np.abs(lgs.altitudes - 90e3) <= 1.0e3 + 10e3 / n
        # the flat part contributes (1 − f) × (width of the window) / 20 km
        flat = 0.5 * (near.sum() * 20e3 / n) / 20e3
        assert lgs.weights[near].sum() == pytest.approx(0.5 + flat, abs=0.02)


def _write_csv(path, h, d, header="altitude_km,density"):
    path.write_text(
        "# a test profile\n"
        + header
        + "\n"
        + "".join(f"{a},{b}\n" for a, b in zip(h, d, strict=True))
    )
    return path


def test_a_measured_profile_file_gives_the_lgs_of_its_analytic_shape(tmp_path, repo):
    """The shipped SOR profile (a Gaussian of centroid 91.60 km, RMS 4.30 km sampled every
    0.5 km) read from its CSV, and from a NetCDF copy, gives the LGS of the analytic Gaussian:
    the same h_ref and RMS elongation to the quadrature's precision (linear interpolation of a
    0.5 km table: < 1e-3 relative)."""
    import xarray as xr

    from lgswfs.lgs.sodium_profile import read_profile

    h, d = read_profile(repo / "config" / "sodium_profiles" / "sor_mean_1998_2000.csv")
    nc = tmp_path / "sor.nc"
    xr.Dataset(
        {"density": ("altitude", d)}, coords={"altitude": ("altitude", h, {"units": "km"})}
    ).to_netcdf(nc)
    h2, d2 = read_profile(nc)
    np.testing.assert_array_equal(h2, h)
    tab = {"kind": "tabulated", "altitudes_km": list(h), "density": list(d)}
    gauss = {"kind": "gaussian", "altitude_km": 91.60, "fwhm_km": 4.30 * 2 * np.sqrt(2 * np.log(2))}
    a, b = from_config(lgs_cfg(tab, n=201), 40.0), from_config(lgs_cfg(gauss, n=201), 40.0)
    assert a.h_ref == pytest.approx(b.h_ref, rel=1e-4)
    x, y = np.array([0.0, 10.0]), np.array([20.0, -10.0])
    # the RMS elongation (the table stops at 75–110 km, the analytic extent at ±3 FWHM, so the
    # full lengths differ by construction)
    np.testing.assert_allclose(
        a.elongation(x, y)["rms_arcsec"], b.elongation(x, y)["rms_arcsec"], rtol=1e-3
    )


@pytest.mark.parametrize(
    "h, d, header, words",
    [
        ([80, 90, 85, 100], [1, 2, 1, 0], "altitude_km,density", "increase strictly: row 3"),
        ([80, 90, 100], [1, -2, 1], "altitude_km,density", "non-negative: row 2"),
        ([80e3, 90e3, 100e3], [1, 2, 1], "altitude_km,density", "not in km"),
        ([80, 90, 100], [1, 2, 1], "altitude,density", "no column altitude_km"),
        ([80, 90], [1, 2], "altitude_km,density", "at least 3"),
        ([80, 90, 100], [0, 0, 0], "altitude_km,density", "zero everywhere"),
    ],
)
def test_a_bad_profile_file_is_refused_naming_the_file_and_the_problem(
    tmp_path, h, d, header, words
):
    from lgswfs.lgs.sodium_profile import read_profile

    path = _write_csv(tmp_path / "bad.csv", h, d, header)
    with pytest.raises(ValueError, match="bad.csv") as err:
        read_profile(path)
    assert words in str(err.value)
