"""The compiled kernel and the pure vectorised functions (geometry, Hertz, creepages, Kalker, SHE, states)
compute the same numbers for random states over all wheels (round-off tolerance 1e-9 relative)."""

import numpy as np
from reference_normal import normal_force

from tbcstudy.core.contact.creep import (
    contact_ellipse,
    creep_coefficients,
    creepages,
    kalker_coefficients,
    linear_creep_forces,
    she_saturation,
)
from tbcstudy.core.contact.geometry import profile_height, wheel_rail_geometry, zone_blend
from tbcstudy.core.contact.kernel import W_ANGLE, W_DN, W_DRW, W_DZ, W_FX, W_FY, W_LWRRD, W_MZ, W_N, W_PV
from tbcstudy.core.contact.states import classify


def test_kernel_matches_vectorised_chain(evaluate, profile):
    rng = np.random.default_rng(7)
    n = 16
    q = np.column_stack([rng.uniform(-0.035, 0.035, n), rng.normal(3e-3, 3e-3, n), rng.normal(0, 4e-3, n),
                         rng.normal(0, 5e-3, n), np.zeros(n)])
    qd = rng.normal(0, 0.05, (n, 5))
    rail_disp, rail_vel = rng.normal(0, 1e-4, (2 * n, 2)), rng.normal(0, 1e-2, (2 * n, 2))
    irr, irr_rate = rng.normal(0, 1e-3, (2 * n, 2)), rng.normal(0, 1e-2, (2 * n, 2))
    speed = 69.44
    out = evaluate(q, qd, rail_disp, rail_vel, irr, irr_rate, speed=speed)
    wo = out.wheel_out

    ws = np.repeat(np.arange(n), 2)
    side = np.tile([1.0, -1.0], n)
    y, z, phi, psi = (q[ws, j] for j in range(4))
    ry, rz = rail_disp[:, 0] + irr[:, 0], rail_disp[:, 1] + irr[:, 1]
    geo = wheel_rail_geometry(y, z, phi, psi, ry, rz, side, profile)
    np.testing.assert_allclose(wo[:, W_DZ], geo.dz, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(wo[:, W_DRW], geo.d_rw, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(wo[:, W_LWRRD], geo.lwrrd, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(wo[:, W_ANGLE], geo.contact_angle, rtol=1e-12, atol=1e-15)
    n_force = normal_force(geo, profile)
    np.testing.assert_allclose(wo[:, W_N], n_force, rtol=1e-9)
    np.testing.assert_allclose(wo[:, W_PV], n_force * np.cos(geo.contact_angle), rtol=1e-9)
    inside = np.isfinite(geo.dn)
    np.testing.assert_allclose(wo[inside, W_DN], geo.dn[inside], rtol=1e-12, atol=1e-15)
    assert np.all(out.state == classify(geo.d_rw, n_force, profile.max_angle_end_lwrrd_m, 0.020,
                                        profile.crest_lwrrd_m))
    assert set(np.unique(out.state)) >= {0, 1, 2, 4}
    assert np.any((geo.d_rw > 0.0) & (n_force > 0.0))          # some wheels are in flange contact

    # creep chain: creepages (eq. 17), ellipse (19-21), Kalker (18), linear law (16), SHE (22-25)
    h = profile_height(geo.u, profile)[0]
    r0, b0 = profile.wheel_radius_m, profile.half_contact_distance_b0_m
    dy = side * b0 + ry - y
    dz = rz - r0 - z
    beta = phi + side * geo.contact_angle
    xi = creepages(speed, side, h, geo.contact_angle, beta, dy, dz, qd[ws, 0], qd[ws, 1], qd[ws, 2], qd[ws, 3],
                   psi, rail_vel[:, 0], rail_vel[:, 1] + irr_rate[:, 1], r0,   # kernel: Rail rates
                   profile.min_creep_speed_m_per_s, x_dot=qd[ws, 4])
    # each zone's ellipse (its own transverse radii), the coefficients blended like the Hertz constant
    per_zone = []
    for rw, rr in profile.zone_transverse_radii():
        a, b = contact_ellipse(n_force, r0, rw, rr)
        ratio = np.where(b > 0, a / np.where(b > 0, b, 1.0), 1.0)
        per_zone.append(np.array(creep_coefficients(a, b, profile.E_Pa, profile.nu, kalker_coefficients(ratio))))
    per_zone = np.array(per_zone)                          # (zone, coefficient, wheel)
    left, right, t, _ = zone_blend(geo.d_rw, profile)
    cols = np.arange(2 * n)
    f = (1.0 - t) * per_zone[left, :, cols].T + t * per_zone[right, :, cols].T
    fx, fy, mz = she_saturation(*linear_creep_forces(*xi, *f), n_force, profile.friction)
    scale = np.abs(fy).max()
    np.testing.assert_allclose(wo[:, W_FX], fx, rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(wo[:, W_FY], fy, rtol=1e-9, atol=1e-12 * scale)
    np.testing.assert_allclose(wo[:, W_MZ], mz, rtol=1e-9, atol=1e-12 * np.abs(mz).max())
    # wheelset forces are the sums over the two wheels, the rail gets the opposite
    np.testing.assert_allclose(out.ws_force, out.wheel_gen[0::2] + out.wheel_gen[1::2], rtol=1e-14)
    np.testing.assert_array_equal(out.rail_force, -out.wheel_gen[:, :3])


def test_creep_forces_never_generate_power(evaluate):
    # the creep part of the generalised force does no positive work on the wheelset's velocities (rails at rest)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = [rng.uniform(-0.012, 0.012), -8e-5 + rng.normal(0, 2e-5), rng.normal(0, 1e-5), rng.normal(0, 3e-3)]
        qd = rng.normal(0, 0.2, 4)
        with_motion = evaluate(q, qd, speed=0.0).ws_force[0, 1:5]
        at_rest = evaluate(q, np.zeros(4), speed=0.0).ws_force[0, 1:5]
        assert np.dot(with_motion - at_rest, qd) <= 1e-9 * np.abs(with_motion).max()
