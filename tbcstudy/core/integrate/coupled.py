"""Compiled force and record functions of the coupled train-track-bridge system (seed Sec. 2, Fig. 2).

State vector ``u = [vehicle DOFs (n_v), modal coordinates of the track-bridge (n_m)]``, both *relative to the
ground* (uniform support excitation, seed eq. 27): the vehicle's translational DOFs carry the inertia load
``-m a_g`` and the modes ``-gamma a_g``, so the wheel-rail relative motion the contact sees is the same as in
absolute coordinates (rails and wheels both moved by the rigid ground translation cancel out).

Per force evaluation (``coupled_force``, the ``force`` protocol of ``kernels``):

1. wheel positions ``X_k = V t - offset_k`` (wheelset k's distance behind the first axle);
2. rail-head (lateral, vertical) displacement under every wheel from the tabulated mode shapes (``rail_table``
   (n_x, 2 rails, 2 channels, n_m) on ``x0 + j dx``, linear in x; zero off the table = rigid ground) and its
   rates (lateral: material ``Phi q'``; vertical: along the moving wheel, ``Phi q' + V Phi_x q``), plus the
   track's local dynamics under that wheel (below), and the irregularity
   (``tbcstudy.core.excitation.irregularity`` table; its slope times V is the rate the wheel sees);
3. all wheels' contact forces and Jacobians (``tbcstudy.core.contact.kernel.evaluate_contact``, or the
   ``tight`` always-in-contact comparison model below);
4. forces on the wheelset DOFs, the equal and opposite rail forces projected on the modes (the exact transpose
   of step 2), gravity and the ground-motion inertia loads;
5. the lateral bump stops between car bodies and bogies (``tbcstudy.core.integrate.stops``).

Local track (``tbcstudy.core.structure.local_track``). Each wheel has ``n_l`` unit-mass local track modes
(``loc_shape`` (n_xi, n_l): shapes phi_k through the fastener bay, ``loc_dir``: 0 lateral, 1 vertical) driven
by its own rail force. They are a substructure condensed into the force function, not DOFs of the loop: the
rail is 7-21 kg of effective mass against a 1.5e9 N/m Hertz spring and creep damping of order 3e9 N s/m per
(m/s) x gamma/(beta dt), so a block-Jacobi iteration between the wheel and its rail converges slowly or not at
all (measured: 13.6 iterations per step, a third of the steps not converged). Within one step the local modes
follow the average-acceleration Newmark rule (``loc_coef``) from their committed state (``loc_state``, copied
from the trial state of the accepted evaluation by ``coupled_record``), so the rail-head motion under wheel i
is affine in its rail force R: ``u_r = u0 + G R`` and ``u_r' = v0 + Gv R`` per direction (``loc_lin``). The
force function solves R = R_contact(q, q', u_r(R), u_r'(R)) by Newton on the 2 x 2 system per wheel (the contact
Jacobian with respect to the rail is minus that with respect to the wheelset), and returns the wheelset
Jacobian with the local modes eliminated, ``J_eff = J - A (I + E^T A)^-1 E^T J``, ``A = -(J_y,z G + J_y',z' Gv)``:
the outer Newton iteration is then exact in the local track. In ``LOCAL_STATIC`` mode (the static state at
t = 0, a vertical-plane solve) the vertical local modes are quasi-static, ``u_r = G R`` with
``G = sum phi^2 / omega^2``, and the lateral ones held at 0 like the lateral DOFs.

After every accepted step ``coupled_record`` checks for a derailment (``EVENT``): a wheel whose LWRRD reaches the
derailment threshold or whose rail passes the flange crest latches the event, and the next force evaluation
returns ``STATUS_DERAILED``, which ends the run (a result, "derailed"). Ending, rather than switching off that
wheelset's contact and going on, because nothing holds a wheel beside the rail in this model (no sleeper or slab
contact): its wheelset and bogie would fall freely and everything after the event would describe no train.

The Jacobian returned for Newmark is the contact stiffness/damping on the vehicle block only (the wheelsets'
y, z, roll, yaw) plus the bump stops' stiffness (car body and bogie DOFs of one car); the vehicle-mode coupling
is left to the block-Jacobi iteration (see ``kernels``).

``fargs`` layout (tuple; built by ``tbcstudy.core.simulate``), see ``FARGS``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from tbcstudy.core.contact.kernel import (
    J_XD,
    N_JAC_COLS,
    N_WHEEL_COLS,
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
    evaluate_contact,
)
from tbcstudy.core.contact.states import state_code
from tbcstudy.core.integrate.kernels import run_chunk
from tbcstudy.core.integrate.stops import bump_stop_forces, bump_stop_jacobian
from tbcstudy.core.jit import CACHE, static

__all__ = ["coupled_force", "coupled_record", "FARGS", "IP", "FP", "CONTACT_DETAILED", "CONTACT_TIGHT", "EVENT",
           "MECHANISMS", "STATUS_DERAILED"]

FARGS = ("ip", "fp", "ws_dofs", "ws_offset", "f_const", "infl", "rail_table", "irr_table", "ground_acc", "prm",
         "tight", "q", "qd", "rail_disp", "rail_vel", "irr", "irr_rate", "wheel_out", "wheel_gen", "ws_force",
         "rail_force", "state", "jac_wheel", "jac_ws", "xw", "ag_now", "phirow", "row_t",
         # the track's local dynamics under the wheels (module docstring, "Local track")
         "loc_shape", "loc_dir", "loc_fp", "loc_coef", "loc_state", "loc_trial", "loc_phi", "loc_lin", "loc_force",
         "loc_base", "loc_ctl",
         # lateral bump stops (tbcstudy.core.vehicle.BumpStops; integrate.stops): dofs, coef, prm, work (n_stops, 3)
         "stop_dofs", "stop_coef", "stop_prm", "stop_out",
         # the derailment event (below)
         "event", "in_contact")
# the derailment event (fargs "event", float64 (5,)), written by coupled_record after the accepted step at which
# a wheel's LWRRD reaches the derailment threshold or its rail passes the flange crest; the next force evaluation
# then returns STATUS_DERAILED, which ends the run (kernels.STATUS_CODES). "in_contact" (n_w,) holds whether each
# wheel was in contact at the previous accepted step, for the mechanism.
EVENT = ("derailed", "wheel", "time_s", "mechanism", "d_rw_m")
E_FLAG, E_WHEEL, E_TIME, E_MECH, E_DRW = range(5)
# mechanism codes: the wheel was in contact at the crossing or the step before (it climbed its flange), or it was
# in the air at both (it was lifted off and came down beyond the threshold / crest)
MECH_FLANGE_CLIMB, MECH_LIFT_OFF = 1, 2
MECHANISMS = {MECH_FLANGE_CLIMB: "flange_climb", MECH_LIFT_OFF: "lift_off"}
STATUS_DERAILED = 4
# integer parameters
IP = ("n_v", "n_m", "n_ws", "contact_model", "n_ground")
# float parameters
FP = ("speed", "rail_x0", "rail_dx", "irr_x0", "irr_dx", "ground_t0", "ground_dt")
CONTACT_DETAILED, CONTACT_TIGHT = 0, 1
# numba's disk cache checks only a function's own file, but these link the contact kernel's code: the cache
# directory is keyed by every core source (tbcstudy.core.jit), so an edit there cannot leave stale code here
_CACHE = CACHE
# tight-model parameters per wheel: static load N0, linearised normal stiffness, flange spring
T_N0, T_K, T_KF = range(3)
# local track: loc_ctl entries (mode, inner contact evaluations, force evaluations whose inner iteration hit
# the cap, the cap), the modes, and the tolerance on the rail-head displacement mismatch
LC_MODE, LC_ITER, LC_NOCONV, LC_MAXIT = range(4)
LOCAL_STATIC, LOCAL_DYNAMIC = 0, 1
LOCAL_MAX_ITERATIONS = 30
LOCAL_TOL_M = 1.0e-12       # 1e-12 m of rail head times the 1.5e9 N/m Hertz stiffness = 1.5e-3 N
LOCAL_MIN_DET = 0.1         # below this determinant of I + A the Newton step on the rail force is not taken
# positions of the arrays the record function reads (FARGS is the one list of names)
(_I_WHEEL_OUT, _I_STATE, _I_AG, _I_LOC_STATE, _I_LOC_TRIAL, _I_STOP_DOFS, _I_STOP_COEF, _I_EVENT,
 _I_IN_CONTACT) = (FARGS.index(name) for name in ("wheel_out", "state", "ag_now", "loc_state", "loc_trial",
                                                    "stop_dofs", "stop_coef", "event", "in_contact"))


@njit(cache=_CACHE)
def _grid(x, x0, dx, n):
    """(j, w) for linear interpolation on x0 + j dx, clamped to [0, n-2]; j = -1 when x is off the grid."""
    s = (x - x0) / dx
    if s < 0.0 or s > n - 1:
        return -1, 0.0
    j = int(math.floor(s))
    if j > n - 2:
        j = n - 2
    return j, s - j


@njit(cache=_CACHE, fastmath=True)
def _interp_rows(table, j, w, r, dx, out, i):
    """out[i] (3, n_m) under rail r between grid rows j, j+1 (weight w): channels 0, 1 the (lateral, vertical)
    mode-shape rows, channel 2 the vertical row's x-slope (the exact derivative of the linear interpolation);
    zero for j < 0 (rigid ground)."""
    nm = out.shape[2]
    if j < 0:
        for c in range(3):
            for m in range(nm):
                out[i, c, m] = 0.0
        return
    idx = 1.0 / dx
    for m in range(nm):
        out[i, 0, m] = (1.0 - w) * table[j, r, 0, m] + w * table[j + 1, r, 0, m]
        a = table[j, r, 1, m]
        b = table[j + 1, r, 1, m]
        out[i, 1, m] = (1.0 - w) * a + w * b
        out[i, 2, m] = (b - a) * idx


@njit(cache=_CACHE, fastmath=True)
def _rail_motion(phirow, i, u, v, off, speed, rail_disp, rail_vel):
    """Rail (lateral, vertical) displacement under wheel i (the rows dotted with q) and the rates the contact
    needs (kernel docstring, "Rail rates"): laterally the material velocity Phi_y q'; vertically the rate along
    the moving wheel's path, Phi_z q' + V Phi_z,x q, whose convective part is the deflected rail's pitch times
    the speed, as the irregularity's V dr/dx."""
    nm = phirow.shape[2]
    s0 = 0.0
    s1 = 0.0
    w0 = 0.0
    w1 = 0.0
    for m in range(nm):
        qm = u[off + m]
        vm = v[off + m]
        s0 += phirow[i, 0, m] * qm
        s1 += phirow[i, 1, m] * qm
        w0 += phirow[i, 0, m] * vm
        w1 += phirow[i, 1, m] * vm + speed * phirow[i, 2, m] * qm
    rail_disp[i, 0] = s0
    rail_disp[i, 1] = s1
    rail_vel[i, 0] = w0
    rail_vel[i, 1] = w1


@njit(cache=_CACHE, fastmath=True)
def _scatter_row(phirow, i, fl, fv, f, off):
    for m in range(phirow.shape[2]):
        f[off + m] += phirow[i, 0, m] * fl + phirow[i, 1, m] * fv


@njit(cache=_CACHE, fastmath=True)
def _local_rows(loc_shape, loc_fp, x, loc_phi, i):
    """Local track mode shapes under wheel i at x: ``loc_phi[i, 0]`` = phi_k(xi), ``loc_phi[i, 1]`` = d phi_k/dx
    (linear in the bay coordinate xi = (x - x0)/bay mod 1; loc_fp = (x0, bay, x_lo, x_hi); zero off the
    modelled track, where the rails are on rigid ground)."""
    nl = loc_shape.shape[1]
    if x < loc_fp[2] or x > loc_fp[3]:
        for k in range(nl):
            loc_phi[i, 0, k] = 0.0
            loc_phi[i, 1, k] = 0.0
        return
    s = (x - loc_fp[0]) / loc_fp[1]
    nxi = loc_shape.shape[0]
    g = (s - math.floor(s)) * (nxi - 1)
    j = int(math.floor(g))
    if j > nxi - 2:
        j = nxi - 2
    w = g - j
    inv = (nxi - 1) / loc_fp[1]
    for k in range(nl):
        a = loc_shape[j, k]
        b = loc_shape[j + 1, k]
        loc_phi[i, 0, k] = (1.0 - w) * a + w * b
        loc_phi[i, 1, k] = (b - a) * inv


@njit(cache=_CACHE, fastmath=True)
def _local_predict(loc_phi, loc_dir, loc_coef, loc_state, i, speed, static, loc_lin):
    """The affine rail-head response of wheel i's local modes within the step: ``loc_lin[i, d]`` =
    (u0, v0, G, Gv) with u_r = u0 + G R and u_r' = v0 + Gv R for the rail force R in direction d."""
    for d in range(2):
        for c in range(4):
            loc_lin[i, d, c] = 0.0
    for k in range(loc_dir.shape[0]):
        d = loc_dir[k]
        p = loc_phi[i, 0, k]
        if static:
            # the static state is a vertical-plane solve (lateral DOFs held at 0): the lateral local track is
            # held too, so that a wheel near its flange at t = 0 cannot make the held problem ill-posed
            if d == 1:
                loc_lin[i, d, 2] += p * p / loc_coef[10, k]
            continue
        a0, a1, a2, a3, a4, a5, a6, a7 = (loc_coef[0, k], loc_coef[1, k], loc_coef[2, k], loc_coef[3, k],
                                          loc_coef[4, k], loc_coef[5, k], loc_coef[6, k], loc_coef[7, k])
        cc, kinv = loc_coef[8, k], loc_coef[9, k]
        e, ed, edd = loc_state[i, 0, k], loc_state[i, 1, k], loc_state[i, 2, k]
        e0 = (a0 * e + a2 * ed + a3 * edd + cc * (a1 * e + a4 * ed + a5 * edd)) * kinv   # eta_{n+1} at R = 0
        ed0 = ed + a6 * edd + a7 * (a0 * (e0 - e) - a2 * ed - a3 * edd)
        loc_lin[i, d, 0] += p * e0
        loc_lin[i, d, 2] += p * p * kinv
        loc_lin[i, d, 1] += p * ed0
        loc_lin[i, d, 3] += p * a7 * a0 * p * kinv
        if d == 1:          # the vertical rate is taken along the wheel's path (``_rail_motion``)
            loc_lin[i, d, 1] += speed * loc_phi[i, 1, k] * e0
            loc_lin[i, d, 3] += speed * loc_phi[i, 1, k] * p * kinv


@njit(cache=_CACHE, fastmath=True)
def _local_trial(loc_phi, loc_dir, loc_coef, loc_state, loc_trial, i, static, fl, fv):
    """Wheel i's local modal state at the end of the step under the rail forces (fl, fv), into loc_trial."""
    for k in range(loc_dir.shape[0]):
        r = fl if loc_dir[k] == 0 else fv
        p = loc_phi[i, 0, k]
        kinv = loc_coef[9, k]
        if static:
            loc_trial[i, 0, k] = p * r / loc_coef[10, k] if loc_dir[k] == 1 else 0.0
            loc_trial[i, 1, k] = 0.0
            loc_trial[i, 2, k] = 0.0
            continue
        a0, a1, a2, a3, a4, a5, a6, a7 = (loc_coef[0, k], loc_coef[1, k], loc_coef[2, k], loc_coef[3, k],
                                          loc_coef[4, k], loc_coef[5, k], loc_coef[6, k], loc_coef[7, k])
        cc = loc_coef[8, k]
        e, ed, edd = loc_state[i, 0, k], loc_state[i, 1, k], loc_state[i, 2, k]
        e1 = (p * r + a0 * e + a2 * ed + a3 * edd + cc * (a1 * e + a4 * ed + a5 * edd)) * kinv
        edd1 = a0 * (e1 - e) - a2 * ed - a3 * edd
        loc_trial[i, 0, k] = e1
        loc_trial[i, 1, k] = ed + a6 * edd + a7 * edd1
        loc_trial[i, 2, k] = edd1


@njit(cache=_CACHE, fastmath=True)
def _local_matrix(jac_wheel, loc_lin, i):
    """(m00, m01, m10, m11, det) of M = I + A for wheel i, A = -(J_y,z G + J_y',z' Gv) on the (Fy, Fz) rows: the
    derivative of (iterate minus produced rail force) with respect to the iterate."""
    m00 = 1.0 - (jac_wheel[i, 1, 0] * loc_lin[i, 0, 2] + jac_wheel[i, 1, 4] * loc_lin[i, 0, 3])
    m01 = -(jac_wheel[i, 1, 1] * loc_lin[i, 1, 2] + jac_wheel[i, 1, 5] * loc_lin[i, 1, 3])
    m10 = -(jac_wheel[i, 2, 0] * loc_lin[i, 0, 2] + jac_wheel[i, 2, 4] * loc_lin[i, 0, 3])
    m11 = 1.0 - (jac_wheel[i, 2, 1] * loc_lin[i, 1, 2] + jac_wheel[i, 2, 5] * loc_lin[i, 1, 3])
    return m00, m01, m10, m11, m00 * m11 - m01 * m10


@njit(cache=_CACHE, fastmath=True)
def _local_update(jac_wheel, wheel_gen, loc_lin, loc_force, i):
    """One Newton step on wheel i's rail force ``loc_force[i]`` from the evaluation just made there."""
    m00, m01, m10, m11, det = _local_matrix(jac_wheel, loc_lin, i)
    r0 = loc_force[i, 0] + wheel_gen[i, 1]          # iterate minus the rail force it produced (-wheel force)
    r1 = loc_force[i, 1] + wheel_gen[i, 2]
    if det < LOCAL_MIN_DET:
        # the contact stiffens less than the local track gives way (a destabilising contact geometry, e.g.
        # a flange-root contact angle that grows with the lateral offset): Newton's matrix is near singular, so
        # take a damped fixed-point step instead
        loc_force[i, 0] -= 0.5 * r0
        loc_force[i, 1] -= 0.5 * r1
        return
    loc_force[i, 0] -= (m11 * r0 - m01 * r1) / det
    loc_force[i, 1] -= (-m10 * r0 + m00 * r1) / det


@njit(cache=_CACHE, fastmath=True)
def _local_condense(jac_wheel, jac_ws, loc_lin, n_ws):
    """Replace each wheel's Jacobian by the one with its local modes eliminated (module docstring) and rebuild
    the wheelset sums."""
    a = np.empty((5, 2))
    for i in range(2 * n_ws):
        for r in range(5):
            for e in range(2):
                a[r, e] = -(jac_wheel[i, r, e] * loc_lin[i, e, 2] + jac_wheel[i, r, 4 + e] * loc_lin[i, e, 3])
        m00, m01, m10, m11, det = _local_matrix(jac_wheel, loc_lin, i)
        if det < LOCAL_MIN_DET:
            continue          # near singular (see _local_update): the wheel keeps its own Jacobian
        for b in range(jac_wheel.shape[2]):
            y = jac_wheel[i, 1, b]
            z = jac_wheel[i, 2, b]
            s0 = (m11 * y - m01 * z) / det
            s1 = (-m10 * y + m00 * z) / det
            for r in range(5):
                jac_wheel[i, r, b] -= a[r, 0] * s0 + a[r, 1] * s1
    for k in range(n_ws):
        for r in range(5):
            for b in range(jac_wheel.shape[2]):
                jac_ws[k, r, b] = jac_wheel[2 * k, r, b] + jac_wheel[2 * k + 1, r, b]


@njit(cache=_CACHE)
def _tight_contact(q, qd, rail_disp, rail_vel, irr, irr_rate, speed, prm, tight,
                   wheel_out, wheel_gen, ws_force, rail_force, state, jac_wheel, jac_ws):
    """The always-in-contact comparison model of seed Sec. 4.2 (a "tight" wheel-rail contact).

    Knife-edge rail, conical tread, first-order kinematics: the normal force is the Hertz law linearised at the
    static load and *bilateral* (it may become negative: the wheel never leaves the rail); the flange is a
    linear lateral spring beyond the flange clearance (the seed's simplified flange contact, Fig. 12b); creep
    is Kalker's linear law at the static load, not saturated. Same outputs as ``evaluate_contact``.
    """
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
        for c in range(5):
            ws_force[k, c] = 0.0
        for a in range(5):
            for b in range(N_JAC_COLS):
                jac_ws[k, a, b] = 0.0
    for i in range(2 * n_ws):
        k = i // 2
        s = 1.0 if i % 2 == 0 else -1.0
        n0 = tight[i, T_N0]
        kn = tight[i, T_K]
        kf = tight[i, T_KF]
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


@njit(cache=_CACHE)
def _contact(model, q, qd, rail_disp, rail_vel, irr, irr_rate, speed, prm, tight, wheel_out, wheel_gen,
             ws_force, rail_force, state, jac_wheel, jac_ws):
    """All wheels' contact forces, states and Jacobians with the chosen contact model."""
    if model == CONTACT_TIGHT:
        _tight_contact(q, qd, rail_disp, rail_vel, irr, irr_rate, speed, prm, tight, wheel_out, wheel_gen,
                       ws_force, rail_force, state, jac_wheel, jac_ws)
    else:
        evaluate_contact(q, qd, rail_disp, rail_vel, irr, irr_rate, speed, prm, wheel_out, wheel_gen, ws_force,
                         rail_force, state, jac_wheel, jac_ws)


@njit(cache=_CACHE)
def coupled_force(t, u, v, f, Ju, Jv, want_jac, fargs):
    """The ``force`` function of the coupled system (module docstring); returns 0, or 1 on a NaN force."""
    (ip, fp, ws_dofs, ws_offset, f_const, infl, rail_table, irr_table, ground_acc, prm, tight, q, qd,
     rail_disp, rail_vel, irr, irr_rate, wheel_out, wheel_gen, ws_force, rail_force, state, jac_wheel, jac_ws,
     xw, ag_now, phirow, row_t, loc_shape, loc_dir, loc_fp, loc_coef, loc_state, loc_trial, loc_phi, loc_lin,
     loc_force, loc_base, loc_ctl, stop_dofs, stop_coef, stop_prm, stop_out, event, in_contact) = fargs
    if event[E_FLAG] > 0.0:
        return STATUS_DERAILED          # a wheel derailed at the last accepted step: the run ends there
    n_v = ip[0]
    n_m = ip[1]
    n_ws = ip[2]
    n_l = loc_dir.shape[0]
    speed = fp[0]
    n = u.shape[0]
    # ground acceleration at t (linear in the run's samples)
    ng = ground_acc.shape[0]
    for c in range(3):
        ag_now[c] = 0.0
    if ng > 1:
        jg, wg = _grid(t, fp[5], fp[6], ng)
        if jg >= 0:
            for c in range(3):
                ag_now[c] = (1.0 - wg) * ground_acc[jg, c] + wg * ground_acc[jg + 1, c]
    for i in range(n):
        f[i] = f_const[i] - infl[i, 0] * ag_now[0] - infl[i, 1] * ag_now[1] - infl[i, 2] * ag_now[2]
    # wheelset kinematics (y, z, roll, yaw)
    for k in range(n_ws):
        for a in range(4):
            q[k, a] = u[ws_dofs[k, a + 1]]
            qd[k, a] = v[ws_dofs[k, a + 1]]
        if q.shape[1] > 4:              # the longitudinal DOF: its rate enters the longitudinal creepage
            q[k, 4] = u[ws_dofs[k, 0]]
            qd[k, 4] = v[ws_dofs[k, 0]]
    # rails and irregularity under the wheels
    nx = rail_table.shape[0]
    nxi = irr_table.shape[0]
    # mode-shape rows under the wheels: recomputed only when t changes (not in every Newton iteration)
    new_rows = row_t[0] != t
    row_t[0] = t
    for i in range(2 * n_ws):
        k = i // 2
        r = i % 2
        x = speed * t - ws_offset[k]
        xw[i] = x
        if n_m > 0 and new_rows:
            j, w = _grid(x, fp[1], fp[2], nx)
            _interp_rows(rail_table, j, w, r, fp[2], phirow, i)
        if n_m > 0:
            _rail_motion(phirow, i, u, v, n_v, speed, rail_disp, rail_vel)
        else:
            for c in range(2):
                rail_disp[i, c] = 0.0
                rail_vel[i, c] = 0.0
        if n_l > 0 and new_rows:
            _local_rows(loc_shape, loc_fp, x, loc_phi, i)
            _local_predict(loc_phi, loc_dir, loc_coef, loc_state, i, speed, loc_ctl[LC_MODE] == LOCAL_STATIC,
                           loc_lin)
        ji, wi = _grid(x, fp[3], fp[4], nxi)
        if ji < 0:
            ji, wi = (0, 0.0) if x < fp[3] else (nxi - 2, 1.0)
        # table columns: z_left, z_right, y_left, y_right, then their x-slopes
        cz = r
        cy = 2 + r
        irr[i, 0] = (1.0 - wi) * irr_table[ji, cy] + wi * irr_table[ji + 1, cy]
        irr[i, 1] = (1.0 - wi) * irr_table[ji, cz] + wi * irr_table[ji + 1, cz]
        irr_rate[i, 0] = speed * ((1.0 - wi) * irr_table[ji, cy + 4] + wi * irr_table[ji + 1, cy + 4])
        irr_rate[i, 1] = speed * ((1.0 - wi) * irr_table[ji, cz + 4] + wi * irr_table[ji + 1, cz + 4])
    if n_l == 0:
        _contact(ip[3], q, qd, rail_disp, rail_vel, irr, irr_rate, speed, prm, tight, wheel_out, wheel_gen,
                 ws_force, rail_force, state, jac_wheel, jac_ws)
    else:
        # the rail force of every wheel consistent with its local track (module docstring, "Local track")
        static = loc_ctl[LC_MODE] == LOCAL_STATIC
        for i in range(2 * n_ws):
            for c in range(2):
                loc_base[i, 0, c] = rail_disp[i, c]
                loc_base[i, 1, c] = rail_vel[i, c]
        it = 0
        while True:
            for i in range(2 * n_ws):
                for c in range(2):
                    rail_disp[i, c] = loc_base[i, 0, c] + loc_lin[i, c, 0] + loc_lin[i, c, 2] * loc_force[i, c]
                    rail_vel[i, c] = loc_base[i, 1, c] + loc_lin[i, c, 1] + loc_lin[i, c, 3] * loc_force[i, c]
            _contact(ip[3], q, qd, rail_disp, rail_vel, irr, irr_rate, speed, prm, tight, wheel_out, wheel_gen,
                     ws_force, rail_force, state, jac_wheel, jac_ws)
            it += 1
            # the outputs stay those of the evaluation at the converged iterate: test first, then update
            mis = 0.0
            for i in range(2 * n_ws):
                r0 = loc_force[i, 0] + wheel_gen[i, 1]
                r1 = loc_force[i, 1] + wheel_gen[i, 2]
                mis = max(mis, abs(r0) * loc_lin[i, 0, 2], abs(r1) * loc_lin[i, 1, 2])
            if not np.isfinite(mis):
                return 1
            if mis <= LOCAL_TOL_M:
                break
            if it >= loc_ctl[LC_MAXIT]:
                loc_ctl[LC_NOCONV] += 1
                break
            for i in range(2 * n_ws):
                _local_update(jac_wheel, wheel_gen, loc_lin, loc_force, i)
        loc_ctl[LC_ITER] += it
        for i in range(2 * n_ws):
            _local_trial(loc_phi, loc_dir, loc_coef, loc_state, loc_trial, i, static, -wheel_gen[i, 1],
                         -wheel_gen[i, 2])
        _local_condense(jac_wheel, jac_ws, loc_lin, n_ws)
    # forces on the wheelsets: wheel_gen columns (Fx, Fy, Fz, Mroll, Myaw) = DOF order (x, y, z, roll, yaw)
    for k in range(n_ws):
        for a in range(5):
            f[ws_dofs[k, a]] += ws_force[k, a]
    # rail forces on the modes (transpose of the interpolation)
    if n_m > 0:
        for i in range(2 * n_ws):
            _scatter_row(phirow, i, rail_force[i, 1], rail_force[i, 2], f, n_v)
    # the secondary suspension's lateral bump stops (car body - bogie)
    bump_stop_forces(u, f, stop_dofs, stop_coef, stop_prm, stop_out)
    for i in range(n):
        if not np.isfinite(f[i]):
            return 1
    if want_jac:
        nd = Ju.shape[0]
        for i in range(nd):
            for j in range(nd):
                Ju[i, j] = 0.0
                Jv[i, j] = 0.0
        # jac_ws rows: (Fx, Fy, Fz, M_roll, M_yaw) = DOFs (x, y, z, roll, yaw); columns (y, z, roll, yaw, rates)
        for k in range(n_ws):
            for a in range(5):
                da = ws_dofs[k, a]
                for b in range(4):
                    db = ws_dofs[k, b + 1]
                    Ju[da, db] += jac_ws[k, a, b]
                    Jv[da, db] += jac_ws[k, a, 4 + b]
                Jv[da, ws_dofs[k, 0]] += jac_ws[k, a, J_XD]
        bump_stop_jacobian(Ju, stop_dofs, stop_coef, stop_out)
    return 0


@njit(cache=_CACHE)
def _detect_derailment(t, fargs):
    """The derailment event (see EVENT): the first wheel whose LWRRD reaches the derailment threshold
    (prm P_THR, scenario indices.lwrrd_threshold_m) or whose rail passes the flange crest, at an accepted state
    of the detailed contact model (the tight comparison model is always in contact by construction)."""
    ip = fargs[0]
    prm = fargs[9]
    wheel_out = fargs[_I_WHEEL_OUT]
    event = fargs[_I_EVENT]
    in_contact = fargs[_I_IN_CONTACT]
    if ip[3] != CONTACT_DETAILED:
        return
    if event[E_FLAG] == 0.0:
        thr = prm[P_THR]
        crest = prm[P_CREST]
        for i in range(wheel_out.shape[0]):
            d = wheel_out[i, W_DRW]
            if d >= thr or d > crest:
                event[E_FLAG] = 1.0
                event[E_WHEEL] = i
                event[E_TIME] = t
                touching = wheel_out[i, W_N] > 0.0 or in_contact[i] > 0.0
                event[E_MECH] = MECH_FLANGE_CLIMB if touching else MECH_LIFT_OFF
                event[E_DRW] = d
                break
    for i in range(wheel_out.shape[0]):
        in_contact[i] = 1.0 if wheel_out[i, W_N] > 0.0 else 0.0


@njit(cache=_CACHE)
def coupled_record(k, t, u, v, a, fargs, rargs):
    """Detect a derailment after every accepted step, and store every ``stride``-th state's outputs (see
    ``tbcstudy.core.simulate`` for the rargs layout)."""
    (ri, car_dofs, mid_rows, out_t, out_N, out_Q, out_P, out_lw, out_drw, out_state, out_yw, out_cb_acc,
     out_cb_disp, out_br_disp, out_br_acc, out_ag, out_stop) = rargs
    # the local track modes' state at the accepted step (the last force evaluation was made there)
    fargs[_I_LOC_STATE][:] = fargs[_I_LOC_TRIAL]
    _detect_derailment(t, fargs)
    stride = ri[0]
    if k % stride != 0:
        return None
    r = k // stride
    if r >= out_t.shape[0]:
        return None
    ip = fargs[0]
    ws_dofs = fargs[2]
    wheel_out = fargs[_I_WHEEL_OUT]
    state = fargs[_I_STATE]
    ag = fargs[_I_AG]
    n_v = ip[0]
    n_m = ip[1]
    out_t[r] = t
    for i in range(wheel_out.shape[0]):
        out_N[r, i] = wheel_out[i, W_N]
        out_Q[r, i] = wheel_out[i, W_Q]
        out_P[r, i] = wheel_out[i, W_P]
        out_lw[r, i] = wheel_out[i, W_LWRRD]
        out_drw[r, i] = wheel_out[i, W_DRW]
        out_state[r, i] = state[i]
        out_yw[r, i] = u[ws_dofs[i // 2, 1]]
    for c in range(car_dofs.shape[0]):
        d0 = car_dofs[c]
        out_cb_acc[r, c, 0] = a[d0 + 1] + ag[1]
        out_cb_acc[r, c, 1] = a[d0 + 2] + ag[2]
        out_cb_disp[r, c, 0] = u[d0 + 1]
        out_cb_disp[r, c, 1] = u[d0 + 2]
    for s in range(mid_rows.shape[0]):
        for c in range(2):
            sd = 0.0
            sa = 0.0
            for m in range(n_m):
                sd += mid_rows[s, c, m] * u[n_v + m]
                sa += mid_rows[s, c, m] * a[n_v + m]
            out_br_disp[r, s, c] = sd
            out_br_acc[r, s, c] = sa + ag[1 + c]
    for c in range(3):
        out_ag[r, c] = ag[c]
    # car body - bogie lateral displacement at each bump stop (recomputed: the last force evaluation may not be
    # the accepted state's when the record follows a converged Newton update)
    stop_dofs = fargs[_I_STOP_DOFS]
    stop_coef = fargs[_I_STOP_COEF]
    for st in range(stop_dofs.shape[0]):
        d = 0.0
        for j in range(stop_dofs.shape[1]):
            d += stop_coef[st, j] * u[stop_dofs[st, j]]
        out_stop[r, st] = d
    return None


# the callbacks as values that keep coupled_chunk cachable (a plain dispatcher value is a process address)
_FORCE, _RECORD = static(coupled_force), static(coupled_record)


@njit(cache=_CACHE)
def coupled_chunk(scheme_id, coefs, t0, dt, k0, k1, m, Cp, Ci, Cx, Kp, Ki, Kx, S0, Sd, u, v, a, a_prev, fargs,
                  rargs, tol, f_scale, max_iter, jac_mode, S_inv, piv, bs, have_inv, counters, u_max, u_weight):
    """``kernels.run_chunk`` specialised to the coupled force/record functions, as a module-level function so
    numba can cache its compiled code on disk (a loop taking the functions as arguments is recompiled in
    every process)."""
    return run_chunk(scheme_id, coefs, t0, dt, k0, k1, m, Cp, Ci, Cx, Kp, Ki, Kx, S0, Sd, u, v, a, a_prev,
                     _FORCE, fargs, _RECORD, rargs, tol, f_scale, max_iter, jac_mode, S_inv, piv,
                     bs, have_inv, counters, u_max, u_weight)
