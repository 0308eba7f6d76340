"""The tight wheel-rail contact, the always-in-contact comparison model of seed Sec. 4.2 (``contact.model =
"tight"``), as a plug-in of ``tbcstudy.core.contact.interface``.

Knife-edge rail, conical tread, first-order kinematics: the normal force is the Hertz law linearised at the
static load and *bilateral* (it may become negative: the wheel never leaves the rail); the flange is a linear
lateral spring beyond the flange clearance (the seed's simplified flange contact, Fig. 12b); creep is Kalker's
linear law at the static load, not saturated. Its geometry, tread Hertz constant and creep coefficients are the
detailed model's tread values (``kernel.pack_parameters``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from tbcstudy.core.contact.geometry import ContactProfile
from tbcstudy.core.contact.interface import N_JAC_COLS, N_WHEEL_COLS, ModelContext, implements, wheelset_active
from tbcstudy.core.contact.kernel import (
    J_XD,
    P_A11,
    P_A22,
    P_B0,
    P_CREST,
    P_CWR,
    P_G,
    P_LAM,
    P_LCLIMB,
    P_R0,
    P_THR,
    W_DRW,
    W_DZ,
    W_LWRRD,
    W_N,
    W_P,
    W_PV,
    W_Q,
    pack_parameters,
)
from tbcstudy.core.contact.states import state_code

__all__ = ["Params", "parameters", "evaluate", "CAN_DERAIL", "FLANGE_STIFFNESS_N_PER_M"]

FLANGE_STIFFNESS_N_PER_M = 1.0e8    # assumed: lateral flange spring (order of a rail's lateral support stiffness;
#                                     the seed gives no value)
CAN_DERAIL = False                  # bilateral: the wheel never leaves the rail


class Params(NamedTuple):
    """The detailed model's parameter vector (for the tread geometry and creep), each wheel's static load and the
    Hertz stiffness linearised there, and the flange spring."""

    prm: np.ndarray
    static_load_N: np.ndarray
    normal_stiffness_N_per_m: np.ndarray
    flange_stiffness_N_per_m: float


def parameters(profile: ContactProfile, context: ModelContext) -> Params:
    """The plug-in's parameter object (interface docstring): Hertz N = (dz / G)^(3/2) linearised at N0."""
    n0 = np.ascontiguousarray(context.static_wheel_load_N, dtype=float)
    return Params(pack_parameters(profile, lwrrd_threshold_m=context.lwrrd_threshold_m), n0,
                  1.5 * n0 ** (1.0 / 3.0) / profile.hertz_G_m_per_N2_3, FLANGE_STIFFNESS_N_PER_M)


@implements(Params)
@njit(cache=True)
def evaluate(params, kin, speed, out):
    """Every wheel's forces, states and Jacobians with the tight model (module docstring; the same outputs as
    ``kernel.evaluate_contact``)."""
    q, qd, rail_disp, rail_vel, irr = kin.q, kin.qd, kin.rail_disp, kin.rail_vel, kin.irr
    active = kin.active
    wheel_out, wheel_gen, ws_force, rail_force, state, jac_wheel, jac_ws = out
    prm = params.prm
    n_ws = q.shape[0]
    r0 = prm[P_R0]
    b0 = prm[P_B0]
    cwr = prm[P_CWR]
    lam = prm[P_LAM]
    lclimb = prm[P_LCLIMB]
    crest = prm[P_CREST]
    thr = prm[P_THR]
    v = max(abs(speed), 1.0)
    has_x = qd.shape[1] > 4
    for k in range(n_ws):
        if not wheelset_active(active, k):
            continue
        for c in range(5):
            ws_force[k, c] = 0.0
        for a in range(5):
            for b in range(N_JAC_COLS):
                jac_ws[k, a, b] = 0.0
    for i in range(2 * n_ws):
        k = i // 2
        if not wheelset_active(active, k):
            continue
        s = 1.0 if i % 2 == 0 else -1.0
        n0 = params.static_load_N[i]
        kn = params.normal_stiffness_N_per_m[i]
        kf = params.flange_stiffness_N_per_m
        y, z, ph, ps = q[k, 0], q[k, 1], q[k, 2], q[k, 3]
        yd, psd = qd[k, 0], qd[k, 3]
        xd = qd[k, 4] if has_x else 0.0
        yr = rail_disp[i, 0] + irr[i, 0]
        zr = rail_disp[i, 1] + irr[i, 1]
        ydr = rail_vel[i, 0]              # the rail's material velocity (kernel docstring: Rail rates)
        u = s * (y - yr)
        d_rw = u - cwr
        dz = lam * u - z + zr - s * b0 * ph
        dz0 = prm[P_G] * n0 ** (2.0 / 3.0)
        nn = n0 + kn * (dz - dz0)
        f11 = prm[P_A11] * n0 ** (2.0 / 3.0)
        f22 = prm[P_A22] * n0 ** (2.0 / 3.0)
        fx = -f11 * (xd - v * lam * u / r0 - psd * s * b0) / v
        fy_c = -f22 * (yd - v * ps - ydr) / v
        pen = d_rw if d_rw > 0.0 else 0.0
        ffl = -s * kf * pen
        fy = fy_c + ffl - s * lam * nn
        fz = nn
        wheel_gen[i, 0] = fx
        wheel_gen[i, 1] = fy
        wheel_gen[i, 2] = fz
        wheel_gen[i, 3] = s * b0 * fz + r0 * fy
        wheel_gen[i, 4] = -s * b0 * fx
        rail_force[i, 0] = -fx
        rail_force[i, 1] = -fy
        rail_force[i, 2] = -fz
        for c in range(5):
            ws_force[k, c] += wheel_gen[i, c]
        # d(Fx, Fy, Fz, Mroll, Myaw)/d(y, z, phi, psi, y', z', phi', psi')
        dn = np.zeros(N_JAC_COLS)
        dn[0] = kn * lam * s
        dn[1] = -kn
        dn[2] = -kn * s * b0
        dfy = np.zeros(N_JAC_COLS)
        for a in range(N_JAC_COLS):
            dfy[a] = -s * lam * dn[a]
        dfy[4] += -f22 / v
        dfy[3] += f22
        if d_rw > 0.0:
            dfy[0] += -kf
        dfx = np.zeros(N_JAC_COLS)
        dfx[0] = f11 * lam * s / r0
        dfx[7] = f11 * s * b0 / v
        dfx[J_XD] = -f11 / v
        for a in range(N_JAC_COLS):
            jac_wheel[i, 0, a] = dfx[a]
            jac_wheel[i, 1, a] = dfy[a]
            jac_wheel[i, 2, a] = dn[a]
            jac_wheel[i, 3, a] = s * b0 * dn[a] + r0 * dfy[a]
            jac_wheel[i, 4, a] = -s * b0 * dfx[a]
            for r in range(5):
                jac_ws[k, r, a] += jac_wheel[i, r, a]
        for c in range(N_WHEEL_COLS):
            wheel_out[i, c] = 0.0
        wheel_out[i, W_N] = nn
        wheel_out[i, W_Q] = -s * fy
        wheel_out[i, W_P] = fz
        wheel_out[i, W_DZ] = dz
        wheel_out[i, W_DRW] = d_rw
        wheel_out[i, W_LWRRD] = pen
        wheel_out[i, W_PV] = nn
        state[i] = state_code(pen, d_rw, lclimb, thr, True, crest)  # the tight model never detaches
