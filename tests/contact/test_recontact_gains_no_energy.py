"""A wheelset dropped onto the rails bounces off and recontacts without gaining energy: the Hertz force is the
gradient of its potential (exactly 0 while detached), so the only energy error is the integrator's, which
vanishes as dt^2 (velocity Verlet); V4's "loss and re-contact" test.

Frictionless flat tread (tread slope 0) so that vertical sliding creates no creep and the motion is
conservative; tolerance: the energy error at dt must fall by >= 3x when dt halves, and stay below 1e-4 J/J.
"""

import dataclasses

import numpy as np
from reference_normal import hertz_potential

from tbcstudy.core.contact.interface import WheelKinematics
from tbcstudy.core.contact.kernel import allocate_outputs, evaluate_contact, pack_parameters


def drop(profile, dt, t_end=0.03, mass=1800.0, height=2e-4):
    prm = pack_parameters(profile)
    out = allocate_outputs(1)
    z2 = np.zeros((2, 2))
    qd = np.zeros((1, 4))
    g = 9.81
    z, v = height, 0.0
    losses_of_contact = 0

    def force(z, v):
        qd[0, 1] = v
        evaluate_contact(WheelKinematics(np.array([[0.0, z, 0.0, 0.0]]), qd, z2, z2, z2, z2), 0.0, prm, out)
        return out.ws_force[0, 2] - mass * g, out.wheel_out[:, 6].copy(), out.state.copy()

    def energy(z, v, dzs):
        return 0.5 * mass * v * v + mass * g * z + hertz_potential(dzs, profile.hertz_G_m_per_N2_3).sum()

    f, dzs, state = force(z, v)
    e0 = energy(z, v, dzs)
    emax = 0.0
    was_detached = True
    for _ in range(int(t_end / dt)):
        v += 0.5 * dt * f / mass
        z += dt * v
        f, dzs, state = force(z, v)
        v += 0.5 * dt * f / mass
        detached = bool(np.all(state == 2))
        losses_of_contact += int(detached and not was_detached)
        was_detached = detached
        emax = max(emax, abs(energy(z, v, dzs) - e0))
    return emax / abs(e0), losses_of_contact


def test_drop_and_recontact_conserve_energy(profile):
    flat = dataclasses.replace(profile, tread_slope=0.0)
    err1, losses = drop(flat, 2e-6)
    err2, _ = drop(flat, 1e-6)
    assert losses >= 2                       # it bounced: contact was lost and regained several times
    assert err1 < 1e-4 and err2 < err1 / 3.0


def test_contact_force_vanishes_when_wheel_lifts(evaluate):
    # lifted by 1 mm: no normal force, no creep, no Jacobian, state detached, even at speed and in motion
    out = evaluate([0.005, 1e-3, 0.0, 0.002], qd=[0.3, 0.2, 0.1, 0.05], speed=80.0)
    assert np.all(out.state == 2)
    assert np.all(out.wheel_out[:, [0, 1, 2, 3, 4, 5, 10]] == 0.0)
    assert np.all(out.ws_force == 0.0) and np.all(out.jac_ws == 0.0) and np.all(out.rail_force == 0.0)


def test_step_down_irregularity_separates_then_recontacts_without_energy_gain(profile):
    # a wheelset resting on its rails meets a 0.3 mm step down of both rails at t = 0 (frictionless flat tread)
    flat = dataclasses.replace(profile, tread_slope=0.0)
    prm = pack_parameters(flat)
    out = allocate_outputs(1)
    mass, g = 1800.0, 9.81
    gh = flat.hertz_G_m_per_N2_3
    z = -gh * (mass * g / 2) ** (2 / 3)                  # static on the rails
    irr = np.full((2, 2), 0.0)
    irr[:, 1] = -3e-4
    z2, qd = np.zeros((2, 2)), np.zeros((1, 4))
    dt = 1e-6

    def force(z, v):
        qd[0, 1] = v
        evaluate_contact(WheelKinematics(np.array([[0.0, z, 0.0, 0.0]]), qd, z2, z2, irr, z2), 0.0, prm, out)
        return out.ws_force[0, 2] - mass * g

    def energy(z, v):
        return 0.5 * mass * v * v + mass * g * z + hertz_potential(out.wheel_out[:, 6], gh).sum()

    v = 0.0
    f = force(z, v)
    e0 = energy(z, v)
    separated_steps, recontacted, emax = 0, False, -np.inf
    for _ in range(20000):
        v += 0.5 * dt * f / mass
        z += dt * v
        f = force(z, v)
        v += 0.5 * dt * f / mass
        if np.all(out.wheel_out[:, 6] <= 0.0):
            separated_steps += 1
            assert np.all(out.wheel_out[:, 0] == 0.0) and out.ws_force[0, 2] == 0.0
        elif separated_steps:
            recontacted = True
        emax = max(emax, energy(z, v) - e0)
    assert separated_steps > 100 and recontacted
    assert emax <= 1e-6 * mass * g * 3e-4             # no energy gain beyond the integrator's O(dt^2)
