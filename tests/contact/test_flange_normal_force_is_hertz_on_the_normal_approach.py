"""On the flange the normal force is Hertz's law on the true normal approach, with the Hertz constant of the
flange's own curvatures (wheel flange radius against the rail's gauge corner), not on the vertical overlap.

Independent computation: the flange is rebuilt here from the library's numbers (tread slope, C_wr, R1, flank
Lf, R2, theta), the rail point is put on it at a contact angle of 60 or 70 deg and pushed into the wheel by a
given lateral and vertical interpenetration, the true normal approach is its distance to the circle (root or
tip arc) or line (flank), and G comes from Hertz's theory with the complete elliptic integrals evaluated here
by the arithmetic-geometric mean (Johnson 1985, Sec. 3.5 and 4.2).

Tolerances: on the straight flank dZ cos(delta) is the exact distance, so only round-off and the quadrature
remain (1e-6). On an arc of radius R the kernel's approach dZ cos(delta(u)), with delta taken where the rail
point is rather than at its foot on the circle, differs from the true distance dn by (dn / R) tan^2(delta)
relative to first order (smaller on the concave root, larger on the convex tip: 0.6-1.3 % at 60 deg here), which
the 1.5 power turns into 1.5 (dn / R) tan^2(delta) in N: we allow twice that.
"""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from tbcstudy.core import params
from tbcstudy.core.contact.kernel import W_ANGLE, W_DZ, W_N

R0 = 0.46          # the conftest profile's wheel radius


def elliptic_k_e(m):
    """K(m), E(m) by the arithmetic-geometric mean (Gauss): K = pi / (2 agm(1, sqrt(1 - m))),
    E = K (1 - sum 2^(n-1) c_n^2) with c_0^2 = m, c_(n+1) = (a_n - b_n) / 2."""
    a, b = 1.0, math.sqrt(1.0 - m)
    total, weight = 0.5 * m, 0.5
    for _ in range(60):
        c = 0.5 * (a - b)
        a, b = 0.5 * (a + b), math.sqrt(a * b)
        weight *= 2.0
        total += weight * c * c
        if c < 1e-17:
            break
    k = math.pi / (2.0 * a)
    return k, k * (1.0 - total)


def hertz_g(a_curv, b_curv, e_pa, nu):
    """approach = G P^(2/3) for relative curvatures A < B (Johnson 1985, eq. 3.46-3.48 and Sec. 4.2)."""
    e_star = e_pa / (2.0 * (1.0 - nu * nu))

    def mismatch(m):
        k, e = elliptic_k_e(m)
        return ((e / (1.0 - m)) - k) / (k - e) - b_curv / a_curv

    m = brentq(mismatch, 1e-10, 1.0 - 1e-7, xtol=1e-15, rtol=1e-14)     # b/a >= 3e-4: all wheel-rail cases
    k, e = elliptic_k_e(m)
    a = (3.0 * (k - e) / (2.0 * math.pi * e_star * a_curv * m)) ** (1.0 / 3.0)
    return 3.0 * k / (2.0 * math.pi * a * e_star)


class Flange:
    """The library flange in the (u, h) plane: u lateral towards the flange, h the rise of the wheel radius."""

    def __init__(self):
        e = params.get("lma", kind="contact")
        self.lam, self.cwr = e["tread_slope"], e["flange_clearance_C_wr_m"]
        self.th = math.radians(e["flange_angle_theta_R1R2_deg"])
        self.d0 = math.atan(self.lam)
        # the radii from the arcs' lateral extents (the library's R1, R2 agree with them to 1e-6 m)
        self.r1 = e["flange_root_extent_L1_m"] / (math.sin(self.th) - math.sin(self.d0))
        self.r2 = e["flange_tip_extent_L2_m"] / math.sin(self.th)
        self.lf = e["flange_flank_extent_Lf_m"]
        assert abs(self.r1 - e["flange_radius_R1_m"]) < 1e-6 and abs(self.r2 - e["flange_radius_R2_m"]) < 1e-6
        self.gc = e["rail_gauge_corner_radius_m"]
        self.e_pa, self.nu = e["E_Pa"], e["nu"]
        # root arc: centre above the curve, starting at the end of the tread
        us, hs = self.cwr, self.lam * self.cwr
        self.c1 = (us - self.r1 * math.sin(self.d0), hs + self.r1 * math.cos(self.d0))
        # flank: from the end of the root arc at theta
        self.f0 = (self.c1[0] + self.r1 * math.sin(self.th), self.c1[1] - self.r1 * math.cos(self.th))
        # tip arc: centre below the curve, starting at the end of the flank
        ue, he = self.f0[0] + self.lf, self.f0[1] + self.lf * math.tan(self.th)
        self.c2 = (ue + self.r2 * math.sin(self.th), he - self.r2 * math.cos(self.th))

    def point(self, part, angle):
        """(u, h) of the profile point at contact angle ``angle`` on "root", "flank" (start) or "tip"."""
        if part == "root":
            return self.c1[0] + self.r1 * math.sin(angle), self.c1[1] - self.r1 * math.cos(angle)
        if part == "tip":
            return self.c2[0] - self.r2 * math.sin(angle), self.c2[1] + self.r2 * math.cos(angle)
        return self.f0[0] + 0.5 * self.lf, self.f0[1] + 0.5 * self.lf * math.tan(self.th)

    def normal_approach(self, part, p):
        """Distance of the point p inside the wheel to the profile curve of that part."""
        if part == "root":          # material outside the root circle
            return math.hypot(p[0] - self.c1[0], p[1] - self.c1[1]) - self.r1
        if part == "tip":           # material inside the tip circle
            return self.r2 - math.hypot(p[0] - self.c2[0], p[1] - self.c2[1])
        h_line = self.f0[1] + math.tan(self.th) * (p[0] - self.f0[0])
        return (h_line - p[1]) * math.cos(self.th)

    def hertz_constant(self, part):
        inv_rw = {"root": -1.0 / self.r1, "flank": 0.0, "tip": 1.0 / self.r2}[part]
        return hertz_g(0.5 / R0, 0.5 * (inv_rw + 1.0 / self.gc), self.e_pa, self.nu)


CASES = [("root", 60.0), ("flank", 70.0), ("tip", 60.0)]


@pytest.mark.parametrize(("part", "angle_deg"), CASES)
@pytest.mark.parametrize(("lateral_m", "vertical_m"), [(5e-5, 5e-5), (1e-4, 0.0), (0.0, 1.5e-4)])
def test_flange_normal_force_is_hertz_on_the_normal_approach(evaluate, part, angle_deg, lateral_m, vertical_m):
    fl = Flange()
    u0, h0 = fl.point(part, math.radians(angle_deg))
    # the rail point moved into the wheel: towards the flange by lateral_m, down into the tread by vertical_m;
    # with phi = psi = 0 and the rails at 0 the left wheel's rail point sits at u = y, h = z (geometry.py)
    p = (u0 + lateral_m, h0 - vertical_m)
    out = evaluate([p[0], p[1], 0.0, 0.0])
    assert np.degrees(out.wheel_out[0, W_ANGLE]) == pytest.approx(angle_deg, abs=1.0)    # the point moved
    dn = fl.normal_approach(part, p)
    assert dn > 0.0
    radius = {"root": fl.r1, "flank": math.inf, "tip": fl.r2}[part]
    rtol = 2.0 * 1.5 * dn / radius * math.tan(math.radians(angle_deg)) ** 2 + 1e-6
    expected = (dn / fl.hertz_constant(part)) ** 1.5
    assert out.wheel_out[0, W_N] == pytest.approx(expected, rel=rtol)
    assert out.wheel_out[1, W_N] == 0.0                       # the other wheel is lifted off its rail
    # what changed: Hertz on the vertical overlap with the tread's constant, along the normal, was
    # cos^(-5/2)(delta) (G_flange / G_tread)^(3/2) times this
    g_tread = params.get("lma", kind="contact")["hertz_G_coefficient"] * R0 ** -0.115
    old = (out.wheel_out[0, W_DZ] / g_tread) ** 1.5 / math.cos(out.wheel_out[0, W_ANGLE])
    ratio = math.cos(math.radians(angle_deg)) ** -2.5 * (fl.hertz_constant(part) / g_tread) ** 1.5
    assert old / out.wheel_out[0, W_N] == pytest.approx(ratio, rel=3 * rtol)


def test_the_old_vertical_overlap_law_was_cos_minus_five_halves_too_stiff():
    # the figures: x5.7 at 60 deg and x14.6 at 70 deg from the cosine alone
    assert math.cos(math.radians(60.0)) ** -2.5 == pytest.approx(5.66, abs=0.01)
    assert math.cos(math.radians(70.0)) ** -2.5 == pytest.approx(14.6, abs=0.05)


def test_hertz_constant_matches_the_sphere_and_the_independent_quadrature():
    from reference_normal import hertz_constant

    # equal curvatures: the sphere, approach = (9 P^2 / (16 E*^2 R))^(1/3)
    e_pa, nu, r = 2.06e11, 0.3, 0.46
    e_star = e_pa / (2 * (1 - nu * nu))
    g, a, b = hertz_constant(0.5 / r, 0.5 / r, e_pa, nu)
    assert g == pytest.approx((9.0 / (16.0 * e_star ** 2 * r)) ** (1.0 / 3.0), rel=1e-12)
    assert a == b == pytest.approx((3.0 * r / (4.0 * e_star)) ** (1.0 / 3.0), rel=1e-12)
    # elongated contacts, both orders of A and B, against the AGM evaluation above
    for a_c, b_c in ((1.087, 2.667), (1.087, 7.34), (1.087, 71.0), (71.0, 1.087)):
        g, a, b = hertz_constant(a_c, b_c, e_pa, nu)
        assert g == pytest.approx(hertz_g(min(a_c, b_c), max(a_c, b_c), e_pa, nu), rel=1e-9)
        assert (a > b) == (a_c < b_c)       # the long axis lies along the smaller curvature
    # the flange zones are softer than Zhai's worn tread (their curvatures are sharper)
    fl = Flange()
    g_tread = 3.86e-8 * R0 ** -0.115
    assert all(fl.hertz_constant(part) > 1.3 * g_tread for part in ("root", "flank", "tip"))
