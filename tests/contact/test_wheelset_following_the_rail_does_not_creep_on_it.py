"""Creepages are sliding velocities of material points (kernel docstring, "Rail rates"): a wheelset that rolls
along a yawed rail and is yawed with it, or follows a pitched rail up a ramp, does not slide on it, so its creep
forces are those of the same wheelset on a straight, level rail. A rail whose material moves sideways under a
wheelset that does not follow it does make it creep."""

import numpy as np
import pytest

from tbcstudy.core.contact.kernel import W_FX, W_FY, W_MZ

V = 69.44
Q0 = np.array([[0.001, -2e-4, 0.0, 0.0]])   # 1 mm to the left, both wheels pressed into the rails
CREEP = [W_FX, W_FY, W_MZ]


def _creep(evaluate, q=Q0, qd=None, rail_vel=None, irr_rate=None):
    return evaluate(q, qd, rail_vel=rail_vel, irr_rate=irr_rate, speed=V).wheel_out[:, CREEP]


@pytest.mark.parametrize("slope", [-4e-3, 1e-3, 5e-3])
def test_wheelset_steered_along_a_yawed_rail_creeps_as_on_a_straight_rail(evaluate, slope):
    straight = _creep(evaluate)
    q = Q0.copy()
    q[0, 3] = slope                                  # yawed with the rail
    qd = np.array([[V * slope, 0.0, 0.0, 0.0]])     # and moving sideways with it at V times its slope
    irr_rate = np.array([[V * slope, 0.0], [V * slope, 0.0]])
    yawed = _creep(evaluate, q, qd, irr_rate=irr_rate)
    # the yaw moves the contact points a little (second order in the angle), hence 1 %; without the rule the
    # lateral creep force would differ by f22 times the slope, several times the force itself
    np.testing.assert_allclose(yawed, straight, rtol=1e-2, atol=1e-3 * np.abs(straight).max())


@pytest.mark.parametrize("slope", [-5e-3, 3e-3])
def test_wheelset_following_a_pitched_rail_creeps_as_on_a_level_rail(evaluate, slope):
    level = _creep(evaluate)
    qd = np.array([[0.0, V * slope, 0.0, 0.0]])     # the wheelset rises with the rail at V times its pitch
    irr_rate = np.array([[0.0, V * slope], [0.0, V * slope]])
    pitched = _creep(evaluate, qd=qd, irr_rate=irr_rate)
    np.testing.assert_allclose(pitched, level, rtol=1e-9, atol=1e-9 * np.abs(level).max())


def test_rail_material_moving_sideways_under_a_still_wheelset_makes_it_creep(evaluate):
    still = _creep(evaluate)
    moving = _creep(evaluate, rail_vel=np.array([[0.05, 0.0], [0.05, 0.0]]))
    assert np.all(np.abs(moving[:, 1] - still[:, 1]) > 1e3)      # N: a lateral creep force appears
