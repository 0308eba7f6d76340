"""Tight-contact model (seed Sec. 4.2): the constraint keeps every wheel on its rail + irregularity, and the
post-step forces of eq. 48-50 are in equilibrium with the vehicle's inertia (exact balances, 1e-12)."""

import numpy as np
import pytest
from reference_tight import tight_constraint, tight_reaction_forces, tight_wheel_forces

from tbcstudy.core.constants import G_M_PER_S2
from tbcstudy.core.contact.geometry import wheel_rail_geometry


def test_constraint_puts_both_wheels_exactly_on_their_rails(profile):
    rng = np.random.default_rng(5)
    n = 8
    common = rng.normal(0, 2e-3, (n, 1, 2))          # rails moving together (bridge)
    rail = np.repeat(common, 2, axis=1).reshape(2 * n, 2)
    irr = rng.normal(0, 1e-3, (2 * n, 2))            # vertical profile, cross level, alignment and gauge
    q = tight_constraint(rail, irr, profile)
    ws = np.repeat(np.arange(n), 2)
    side = np.tile([1.0, -1.0], n)
    pos = rail + irr
    geo = wheel_rail_geometry(q[ws, 0], q[ws, 1], q[ws, 2], 0.0, pos[:, 0], pos[:, 1], side, profile)
    # knife-edge contact: no compression, the wheelset centred (a gauge change shared by the two wheels)
    assert np.all(np.abs(geo.dz) < 1e-12)
    np.testing.assert_allclose(geo.u[0::2], geo.u[1::2], atol=1e-12)
    gauge = (irr[0::2, 0] - irr[1::2, 0])
    np.testing.assert_allclose(geo.u[0::2], -gauge / 2, atol=2e-6)


def test_constraint_rates_follow_the_rails(profile):
    rail_vel = np.array([[0.1, 0.02], [0.1, -0.02]])
    irr_rate = np.array([[0.0, 0.01], [0.0, 0.01]])
    _, qd = tight_constraint(np.zeros((2, 2)), np.zeros((2, 2)), profile, rail_vel, irr_rate)
    b0, r0 = profile.half_contact_distance_b0_m, profile.wheel_radius_m
    phid = 0.04 / (2 * b0)
    # small-angle kinematics: the contact points stay under the wheels, so the centre moves by -r0 phi'
    np.testing.assert_allclose(qd, [[0.1 - r0 * phid, 0.01, phid]], rtol=1e-4)


INERTIA = dict(car_mass_kg=4.8e4, car_pitch_inertia_kg_m2=2.7e6, car_roll_inertia_kg_m2=1.15e5, bogie_mass_kg=3.2e3,
               bogie_pitch_inertia_kg_m2=7.2e3, bogie_roll_inertia_kg_m2=3.2e3, wheelset_mass_kg=2.4e3,
               half_bogie_distance_Lc_m=8.6875, half_wheelbase_Lt_m=1.25, b0_m=0.7465)


def test_eq48_50_balance_vehicle_inertia():
    w = 7.0e4
    rng = np.random.default_rng(2)
    car, bog, wsa = rng.normal(0, 1, (1, 3)), rng.normal(0, 1, (1, 2, 3)), rng.normal(0, 1, (1, 4))
    f = tight_wheel_forces(car, bog, wsa, static_wheel_load_N=w, **INERTIA)[0]     # (4 wheelsets, 2 sides)
    p = INERTIA
    # vertical: the sum of wheel forces carries the weight and every body's inertia
    total = 8 * w + p["car_mass_kg"] * car[0, 0] + p["bogie_mass_kg"] * bog[0, :, 0].sum() \
        + p["wheelset_mass_kg"] * wsa.sum()
    assert f.sum() == pytest.approx(total, rel=1e-12)
    # roll: left-right difference times b0 carries the car-body and bogie roll inertia
    assert ((f[:, 0] - f[:, 1]).sum() * p["b0_m"]) == pytest.approx(
        p["car_roll_inertia_kg_m2"] * car[0, 2] + p["bogie_roll_inertia_kg_m2"] * bog[0, :, 2].sum(), rel=1e-12)
    # car pitch: about +y a vertical force F at x contributes -x F; wheelsets under the bogies at +-Lc
    x_bogie = np.array([1, 1, -1, -1]) * p["half_bogie_distance_Lc_m"]
    only_pitch = tight_wheel_forces(np.array([[0.0, car[0, 1], 0.0]]), np.zeros((1, 2, 3)), np.zeros((1, 4)),
                                    static_wheel_load_N=0.0, **INERTIA)[0].sum(axis=1)
    assert -(x_bogie * only_pitch).sum() == pytest.approx(p["car_pitch_inertia_kg_m2"] * car[0, 1], rel=1e-12)


def test_static_tight_forces_equal_static_loads():
    f = tight_wheel_forces(np.zeros((2, 3)), np.zeros((2, 2, 3)), np.zeros((2, 4)), static_wheel_load_N=[7e4, 6e4],
                           **INERTIA)
    np.testing.assert_allclose(f[0], 7e4)
    np.testing.assert_allclose(f[1], 6e4)


def test_reaction_recovery_from_wheelset_equation_of_motion():
    m, jx, b0 = 2400.0, 1200.0, 0.7465
    acc = np.array([[0.5, -1.0, 2.0]])
    susp = np.array([[1e3, -1.2e5, 3e3]])
    r = tight_reaction_forces(acc, susp, wheelset_mass_kg=m, wheelset_roll_inertia_kg_m2=jx, b0_m=b0)
    fy, fz = r[0, :, 0].sum(), r[0, :, 1].sum()
    assert fy + susp[0, 0] == pytest.approx(m * acc[0, 0])
    assert fz + susp[0, 1] - m * G_M_PER_S2 == pytest.approx(m * acc[0, 1])
    assert (r[0, 0, 1] - r[0, 1, 1]) * b0 + susp[0, 2] == pytest.approx(jx * acc[0, 2])
