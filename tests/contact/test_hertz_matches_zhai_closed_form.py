"""Hertz normal contact (seed eq. 12) against verification.md V4 (Zhai's simplified constant).

Tolerances: the closed form is re-derived here, so force/compression/stiffness agree to 1e-9 relative (V4
asks 1e-9 for the stiffness, 1e-12 for the round trip); the V4 table is printed to 4 digits, hence 1e-3.
"""

import numpy as np
import pytest
from reference_normal import hertz_compression, hertz_force, hertz_G, hertz_potential, hertz_stiffness

CONICAL = (4.57e-8, -0.149)


@pytest.mark.parametrize(("radius", "coef", "g_table", "dz70_mm", "k70", "dz85_mm"), [
    (0.43, CONICAL, 5.182e-8, 0.0880, 1.193e9, 0.1002),
    (0.43, (3.86e-8, -0.115), 4.253e-8, 0.0722, 1.453e9, 0.0822),
    (0.46, CONICAL, 5.131e-8, 0.0871, 1.205e9, 0.0992),
])
def test_hertz_constant_compression_and_stiffness_match_v4_table(radius, coef, g_table, dz70_mm, k70, dz85_mm):
    g = hertz_G(radius, *coef)
    assert g == pytest.approx(g_table, rel=1e-3)
    dz70 = hertz_compression(70e3, g)
    assert dz70 * 1e3 == pytest.approx(dz70_mm, rel=2e-3)
    assert hertz_compression(85e3, g) * 1e3 == pytest.approx(dz85_mm, rel=2e-3)
    assert hertz_stiffness(dz70, g) == pytest.approx(k70, rel=2e-3)


def test_hertz_round_trip_and_linearised_stiffness_to_1e_9():
    g = hertz_G(0.46)
    p = np.array([1.0, 1e3, 7e4, 8.5e4, 3e5])
    dz = hertz_compression(p, g)
    np.testing.assert_allclose(dz, g * p ** (2.0 / 3.0), rtol=1e-12)
    np.testing.assert_allclose(hertz_force(dz, g), p, rtol=1e-12)
    # V4: k = 1.5 P^(1/3) / G
    np.testing.assert_allclose(hertz_stiffness(dz, g), 1.5 * p ** (1.0 / 3.0) / g, rtol=1e-9)
    # and it is the derivative of the force (central difference, truncation ~ (h/dz)^2)
    h = dz * 1e-5
    fd = (hertz_force(dz + h, g) - hertz_force(dz - h, g)) / (2 * h)
    np.testing.assert_allclose(hertz_stiffness(dz, g), fd, rtol=1e-8)


def test_contact_force_is_exactly_zero_without_compression_and_continuous_at_zero():
    g = hertz_G(0.46)
    dz = np.array([-1e-3, -1e-12, -0.0, 0.0])
    assert np.all(hertz_force(dz, g) == 0.0)
    assert np.all(hertz_stiffness(dz, g) == 0.0)
    assert np.all(hertz_potential(dz, g) == 0.0)
    # continuity: P(dz) -> 0 as dz -> 0+, as dz^1.5
    forces = [float(hertz_force(e, g)) for e in (1e-9, 1e-12, 1e-15)]
    np.testing.assert_allclose(forces, [(e / g) ** 1.5 for e in (1e-9, 1e-12, 1e-15)], rtol=1e-12)
    assert forces[0] < 1.0 and forces[2] < 1e-5      # below 1 N at 1 nm: no jump at contact


def test_potential_is_the_integral_of_the_force():
    from scipy.integrate import quad
    g = hertz_G(0.46)
    for top in (1e-6, 7e-5, 2e-4):
        val, _ = quad(lambda d: float(hertz_force(d, g)), 0.0, top, epsabs=0.0, epsrel=1e-12)
        assert float(hertz_potential(top, g)) == pytest.approx(val, rel=1e-10)


def test_kernel_uses_the_hertz_law_of_its_normal_approach_on_the_tread(evaluate, profile):
    from tbcstudy.core.contact.kernel import W_ANGLE, W_DN, W_DZ, W_N, W_PV
    g = profile.hertz_G_m_per_N2_3
    assert g == pytest.approx(3.86e-8 * 0.46 ** -0.115, rel=1e-15)
    for z in (-2e-4, -7e-5, -1e-6, 0.0, 1e-5):
        out = evaluate([0.001, z, 1e-4, 0.0])
        wo = out.wheel_out
        np.testing.assert_allclose(wo[:, W_DN], wo[:, W_DZ] * np.cos(wo[:, W_ANGLE]), rtol=1e-14)
        np.testing.assert_allclose(wo[:, W_N], hertz_force(wo[:, W_DN], g), rtol=1e-12, atol=0.0)
        np.testing.assert_allclose(wo[:, W_PV], wo[:, W_N] * np.cos(wo[:, W_ANGLE]), rtol=1e-14)
