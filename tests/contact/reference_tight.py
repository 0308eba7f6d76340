"""Test reference: the tight-contact constraint as pure vectorised functions (seed Sec. 4.2, eq. 48-50; Zhai's /
Xia's assumption); the solver's compiled tight model is ``tbcstudy.core.contact.tight``.

Selected by ``contact.model = "tight"``. The wheel never leaves the knife-edge rail: each wheelset's lateral,
vertical and roll motion is prescribed by the two rails under it plus the irregularity (a kinematic
constraint, so the wheel-rail forces do not enter the load vector), and the wheel-rail forces are recovered
after each step from the equilibrium of the vehicle.

Conventions as in geometry.py: wheel 2k left (y = +b0), 2k+1 right (y = -b0); z up; roll about +x lifts the
left side; pitch about +y (a positive pitch lowers the front); the vertical wheel force is positive when the
wheel presses the rail down (the compression sign of the detailed model).
"""

from __future__ import annotations

import numpy as np

from tbcstudy.core.constants import G_M_PER_S2
from tbcstudy.core.contact.geometry import wheel_rail_geometry


def _tight_residual(q, pos, profile):
    """(dZ_L, dZ_R, u_L - u_R) of every wheelset for q (n_ws, 3) = (y, z, phi) on rail points pos (n_ws, 2, 2)."""
    out = []
    for k, s in ((0, 1.0), (1, -1.0)):
        out.append(wheel_rail_geometry(q[:, 0], q[:, 1], q[:, 2], 0.0, pos[:, k, 0], pos[:, k, 1], s, profile))
    return np.stack([out[0].dz, out[1].dz, out[0].u - out[1].u], axis=1)


def tight_constraint(rail_disp, irr, profile, rail_vel=None, irr_rate=None, *, iterations=8):
    """Wheelset (y, z, phi) that keeps both wheels on their rails (and the rates if velocities are given).

    rail_disp, irr : (n_w, 2) rail displacement and irregularity (lateral, vertical) under each wheel, m.
    profile : ContactProfile (the knife-edge geometry of geometry.py).
    Returns q (n_ws, 3) = (y, z, phi) in m, m, rad [and qd (n_ws, 3) when rail_vel and irr_rate are given]:
    both wheels touch their rail point with zero compression (dZ = 0, tight contact) and the wheelset is
    centred between the rails (u_L = u_R; a gauge change is shared equally). Newton's method on the
    vectorised geometry, starting from the small-angle solution (means of the rails, cross-level roll); the
    rates solve the linearised constraint J_q qd = -J_rail (rail_vel + irr_rate).
    """
    pos = (np.asarray(rail_disp, float) + np.asarray(irr, float)).reshape(-1, 2, 2)
    b0 = profile.half_contact_distance_b0_m
    q = np.stack([0.5 * (pos[:, 0, 0] + pos[:, 1, 0]), 0.5 * (pos[:, 0, 1] + pos[:, 1, 1]),
                  (pos[:, 0, 1] - pos[:, 1, 1]) / (2.0 * b0)], axis=1)
    h = 1e-9

    def jac_q(q):
        r = _tight_residual(q, pos, profile)
        cols = [(_tight_residual(q + h * e, pos, profile) - r) / h for e in np.eye(3)]
        return r, np.stack(cols, axis=2)

    for _ in range(iterations):
        r, jq = jac_q(q)
        q = q - np.linalg.solve(jq, r[..., None])[..., 0]
    if rail_vel is None or irr_rate is None:
        return q
    rate = (np.asarray(rail_vel, float) + np.asarray(irr_rate, float)).reshape(-1, 2, 2)
    r, jq = jac_q(q)
    # directional derivative of the residual along the rail motion
    dr = (_tight_residual(q, pos + h * rate, profile) - r) / h
    qd = -np.linalg.solve(jq, dr[..., None])[..., 0]
    return q, qd


def tight_wheel_forces(car_acc, bogie_acc, wheelset_acc, *, car_mass_kg, car_pitch_inertia_kg_m2,
                       car_roll_inertia_kg_m2, bogie_mass_kg, bogie_pitch_inertia_kg_m2, bogie_roll_inertia_kg_m2,
                       wheelset_mass_kg, half_bogie_distance_Lc_m, half_wheelbase_Lt_m, b0_m,
                       static_wheel_load_N):
    """Seed eq. 48-50: vertical wheel-rail force of every wheel from the vehicle's accelerations.

    car_acc : (n_veh, 3) car-body (z'', pitch'', roll'') in m/s2, rad/s2.
    bogie_acc : (n_veh, 2, 3) front/rear bogie (z'', pitch'', roll'').
    wheelset_acc : (n_veh, 4) wheelset z'' (wheelset 1 leading).
    Inertias and geometry: scalars or (n_veh,) arrays. ``static_wheel_load_N`` = W_i, the static load of one
    wheel (scalar, (n_veh,) or (n_veh, 4)).

    Reading of eq. 48-50 in our axes (z up, pitch about +y lowers the front, roll about +x lifts the left):
    the car body's inertia is shared by its four wheelsets, each bogie's by its two, each wheelset carries its
    own; the pitch terms need the front (rear) bogie/wheelset to push down (up), hence the seed's (-1)^(j+1)
    with our sign; the roll terms split between the left and right wheel through the lever b0::

        F_ws = W_ws + M_c z_c''/4 -+ J_cy th_c''/(4 L_c) + M_t z_t''/2 -+ J_ty th_t''/(2 L_t) + M_w z_w''
        F_L,R = F_ws/2 +- (J_cx ph_c''/8 + J_tx ph_t''/4) / b0

    (upper sign: front bogie / leading wheelset of a bogie). The seed prints its F_wi per wheel; we follow the
    same split. Returns (n_veh, 4, 2) wheel forces (N), last axis (left, right), positive = compression.
    """
    car_acc = np.asarray(car_acc, float)
    bogie_acc = np.asarray(bogie_acc, float)
    wheelset_acc = np.asarray(wheelset_acc, float)
    n_veh = car_acc.shape[0]

    def col(x):
        return np.broadcast_to(np.asarray(x, float), (n_veh,))[:, None]

    mc, jcy, jcx = col(car_mass_kg), col(car_pitch_inertia_kg_m2), col(car_roll_inertia_kg_m2)
    mt, jty, jtx = col(bogie_mass_kg), col(bogie_pitch_inertia_kg_m2), col(bogie_roll_inertia_kg_m2)
    mw, lc, lt, b0 = col(wheelset_mass_kg), col(half_bogie_distance_Lc_m), col(half_wheelbase_Lt_m), col(b0_m)
    w = np.broadcast_to(np.asarray(static_wheel_load_N, float).reshape(-1, 1) if np.ndim(static_wheel_load_N) == 1
                        else np.asarray(static_wheel_load_N, float), (n_veh, 4))
    bog = np.array([0, 0, 1, 1])                          # bogie of each wheelset
    front_bogie = np.array([1.0, 1.0, -1.0, -1.0])        # +1 under the front bogie
    lead = np.array([1.0, -1.0, 1.0, -1.0])               # +1 leading wheelset of its bogie
    zt, tht, pht = bogie_acc[:, bog, 0], bogie_acc[:, bog, 1], bogie_acc[:, bog, 2]
    f_ws = (2.0 * w + mc * car_acc[:, [0]] / 4.0 - front_bogie * jcy * car_acc[:, [1]] / (4.0 * lc)
            + mt * zt / 2.0 - lead * jty * tht / (2.0 * lt) + mw * wheelset_acc)
    roll = (jcx * car_acc[:, [2]] / 8.0 + jtx * pht / 4.0) / b0
    return np.stack([0.5 * f_ws + roll, 0.5 * f_ws - roll], axis=-1)


def tight_reaction_forces(wheelset_acc, suspension_force, *, wheelset_mass_kg, wheelset_roll_inertia_kg_m2, b0_m,
                          g_m_per_s2=G_M_PER_S2):
    """Exact post-step recovery: the constraint reaction of each wheelset from its own equation of motion.

    wheelset_acc : (n_ws, 3) constrained (y'', z'', phi'') of each wheelset.
    suspension_force : (n_ws, 3) primary-suspension force (lateral, vertical, roll moment) on the wheelset.
    Returns (lateral, vertical) wheel-rail force on each wheel, shape (n_ws, 2, 2) with axes (wheelset, side
    (left, right), (Q_on_wheel_y, P)) where P > 0 presses the rail down. The lateral reaction is split
    equally between the two wheels (the tight model cannot tell them apart); the roll moment about the
    wheelset centre is carried by the vertical pair through the lever b0.
    """
    acc = np.asarray(wheelset_acc, float)
    fs = np.asarray(suspension_force, float)
    m = np.asarray(wheelset_mass_kg, float)
    jx = np.asarray(wheelset_roll_inertia_kg_m2, float)
    fy = m * acc[:, 0] - fs[:, 0]
    fz = m * (acc[:, 1] + g_m_per_s2) - fs[:, 1]
    mx = jx * acc[:, 2] - fs[:, 2]
    left = np.stack([0.5 * fy, 0.5 * fz + mx / (2.0 * b0_m)], axis=-1)
    right = np.stack([0.5 * fy, 0.5 * fz - mx / (2.0 * b0_m)], axis=-1)
    return np.stack([left, right], axis=1)
