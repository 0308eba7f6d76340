"""A wheelset pushed laterally in small steps on a static rail passes tread -> flange -> climbing -> derailed.

Quasi-static: for each position of the rail on the flanging wheel's profile (D_rw, in small steps: on the steep
flank the wheelset's roll makes D_rw move ~6x faster than y, so D_rw is the well-conditioned control) the
wheelset's lateral position, height and roll are solved for a vertical load W and a lateral push applied at
rail level (so the push does not tip the wheelset over). The push needed, i.e. the restoring force -F_y, must
rise monotonically on the root arc, peak on the 70 deg flank (the maximum flange angle, L1 <= D_rw <= L1 + Lf)
and fall beyond it (climbing on the tip arc: force control would run away); the state turns "derailed" exactly
where the LWRRD reaches the scenario's derailment threshold (20 mm, an index parameter), which on this flange
lies before the crest (30.9 mm), while the contact angle is still about 45 deg.
"""

import numpy as np
import pytest

from tbcstudy.core.contact.interface import WheelKinematics
from tbcstudy.core.contact.kernel import W_ANGLE, W_DRW, W_LWRRD, W_N, allocate_outputs, evaluate_contact

W = 140e3


def push(profile, prm, speed, d_max=0.0295, step=2e-5):
    from scipy.optimize import fsolve

    r0 = profile.wheel_radius_m
    z2 = np.zeros((2, 2))
    out = allocate_outputs(1)
    qd = np.zeros((1, 4))

    def residual(x, d_target):
        evaluate_contact(WheelKinematics(np.array([[x[0], x[1], x[2], 0.0]]), qd, z2, z2, z2, z2), speed, prm, out)
        f = out.ws_force[0]
        return [(f[2] - W) / W, (f[3] - r0 * f[1]) / W, (out.wheel_out[0, W_DRW] - d_target) * 1e3]

    def jacobian(x, d_target):
        # the kernel's own Jacobian for the forces; D_rw = u - C_wr of the left wheel (geometry.py) analytically
        evaluate_contact(WheelKinematics(np.array([[x[0], x[1], x[2], 0.0]]), qd, z2, z2, z2, z2), speed, prm, out)
        jac = out.jac_ws[0]
        c, sn = np.cos(x[2]), np.sin(x[2])
        dy, dz = profile.half_contact_distance_b0_m - x[0], -r0 - x[1]
        return np.array([jac[2, :3] / W, (jac[3, :3] - r0 * jac[1, :3]) / W,
                         np.array([c, sn, sn * dy - c * dz]) * 1e3])

    x = np.array([0.0, -profile.hertz_G_m_per_N2_3 * (W / 2) ** (2 / 3), 0.0])
    rows = []
    # from the centred wheelset on, off the zone boundaries (where the Jacobian kinks)
    for d in np.arange(-profile.flange_clearance_m, d_max, step) + 1.234e-7:
        x, info, ier, msg = fsolve(residual, x, args=(d,), fprime=jacobian, xtol=1e-13, full_output=True)
        if np.abs(residual(x, d)).max() > 1e-9:          # ier may flag slow progress at a kink
            raise AssertionError(f"no quasi-static equilibrium at D_rw = {d}: {msg}")
        evaluate_contact(WheelKinematics(np.array([[x[0], x[1], x[2], 0.0]]), qd, z2, z2, z2, z2), speed, prm, out)
        rows.append((-out.ws_force[0, 1], out.wheel_out[0, W_DRW], out.wheel_out[0, W_LWRRD],
                     out.wheel_out[0, W_ANGLE], out.state[0], out.state[1], out.wheel_out[1, W_N], x[0]))
    return np.array(rows)


@pytest.mark.parametrize("speed", [0.0, 80.0])
def test_restoring_force_peaks_on_the_flank_and_the_state_turns_derailed_at_the_lwrrd_threshold(profile, prm, speed):
    rows = push(profile, prm, speed)
    force, d_rw, lw, angle, state_l, state_r, n_right, y = rows.T
    l1, lclimb = profile.flange_root_extent_m, profile.max_angle_end_lwrrd_m
    assert d_rw.max() < profile.crest_lwrrd_m                # the push stays on the flange
    # states pass tread -> flange -> climbing -> derailed, in this order, and the other wheel stays on its tread
    seq = [int(s) for i, s in enumerate(state_l) if i == 0 or s != state_l[i - 1]]
    assert seq == [0, 1, 3, 4]
    assert np.all(state_r == 0) and np.all(n_right > 0.0)
    # monotonic restoring force from the flange root up to its peak, which lies on the flank (to within the step
    # of D_rw there) ... (on the tread at speed the spin creep force changes as the creep coefficients blend into
    # the root's over the last 0.5 mm, by ~0.1 kN)
    peak = int(np.argmax(force))
    root = (d_rw > 0.0) & (np.arange(d_rw.size) <= peak)
    assert np.all(np.diff(force[root]) >= 0.0)
    assert np.all(np.diff(force[(d_rw > 0) & (d_rw <= l1)]) > 0.0)
    dd = 2e-5
    assert l1 - dd <= d_rw[peak] <= lclimb + dd
    # ... and on the tip arc (climbing) the force falls
    climbing = d_rw > lclimb + dd
    assert np.all(np.diff(force[climbing]) < 0.0)
    # "derailed" from the first position whose LWRRD reaches 20 mm, with the contact still on the tip arc
    first = int(np.argmax(lw >= 0.020))
    assert lw[first - 1] < 0.020 <= lw[first]
    assert state_l[first] == 4 and state_l[first - 1] == 3 and np.all(state_l[first:] == 4)
    assert np.degrees(angle[first]) == pytest.approx(44.8, abs=1.5)


def test_frictionless_flange_peak_matches_nadal_angle(profile, prm):
    # with V = 0 there is no creep: on the flank (maximum flange angle) the flanging wheel's Q/P = tan(theta)
    from tbcstudy.core.contact.kernel import W_P, W_Q, allocate_outputs, evaluate_contact
    out = allocate_outputs(1)
    z2 = np.zeros((2, 2))
    c, l1, lf = profile.flange_clearance_m, profile.flange_root_extent_m, profile.flange_flank_extent_m
    q = np.array([[c + l1 + 0.5 * lf, 0.0, 0.0, 0.0]])       # on the flank
    evaluate_contact(WheelKinematics(q, np.zeros((1, 4)), z2, z2, z2, z2), 0.0, prm, out)
    # lift the wheelset until the left wheel is just compressed
    q[0, 1] = out.wheel_out[0, 6] - 1e-5
    evaluate_contact(WheelKinematics(q, np.zeros((1, 4)), z2, z2, z2, z2), 0.0, prm, out)
    assert out.wheel_out[0, W_Q] / out.wheel_out[0, W_P] == pytest.approx(np.tan(profile.flange_angle_rad), rel=1e-6)
