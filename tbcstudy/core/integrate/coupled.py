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
3. all wheels' contact forces and Jacobians from the scenario's contact model (a plug-in of
   ``tbcstudy.core.contact.interface``: the detailed ``kernel.evaluate_contact`` or the ``tight`` model);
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
Jacobian with respect to the rail is minus that with respect to the wheelset), starting from the last
evaluation's R moved along its condensed Jacobian (``_predict_rail_force``) and backing off halfway where a step
makes a wheel's mismatch worse (a creep force saturating against the light rail at low speed); after the first
contact evaluation only the wheelsets not yet converged are evaluated again (``WheelKinematics.active``). It
returns the wheelset Jacobian with the local modes eliminated, ``J_eff = J - A (I + E^T A)^-1 E^T J``,
``A = -(J_y,z G + J_y',z' Gv)``: the outer Newton iteration is then exact in the local track. In
``LOCAL_STATIC`` mode (the static state at t = 0, a vertical-plane solve) the vertical local modes are
quasi-static, ``u_r = G R`` with ``G = sum phi^2 / omega^2``, and the lateral ones held at 0 like the lateral
DOFs.

After every accepted step ``coupled_record`` checks for a derailment (``EVENT``): a wheel whose LWRRD reaches the
derailment threshold or whose rail passes the flange crest latches the event, and the next force evaluation
returns ``STATUS_DERAILED``, which ends the run (a result, "derailed"). Ending, rather than switching off that
wheelset's contact and going on, because nothing holds a wheel beside the rail in this model (no sleeper or slab
contact): its wheelset and bogie would fall freely and everything after the event would describe no train.

A force evaluation that wants no Jacobian (every one of Zhai's; Newton iterations on a kept matrix) asks the
contact model for the rows (Fy, Fz) of the wheel Jacobian alone (``WheelKinematics.jacobian``): the local track's
iteration, its condensation of those rows and the rail-force predictor read no other.

The Jacobian returned for Newmark is the contact stiffness/damping on the vehicle block only (the wheelsets'
y, z, roll, yaw) plus the bump stops' stiffness (car body and bogie DOFs of one car); the vehicle-mode coupling
is left to the block-Jacobi iteration (see ``kernels``).

The force function's arguments are one ``CoupledArgs`` (a NamedTuple of named groups, built by
``tbcstudy.core.simulate.build_system``); the contact model is a plug-in (``tbcstudy.core.contact.interface``):
its parameter object's type selects the compiled implementation, so the force function never names a model.

No reference counting. Every function here is compiled with ``_nrt=False``: with numba's runtime on, a call
increfs and decrefs every array of its NamedTuple arguments (``CoupledArgs`` holds about 50), which LLVM cannot
remove; a per-wheel helper taking ``kin`` cost 0.36 us a call for 0.01 us of work (measured: the irregularity
lookup of 16 wheels, 5.8 us -> 0.23 us). Nothing here allocates; the loop (``kernels.run_chunk``) inherits
the flag from ``coupled_chunk``; a contact plug-in that may allocate gets the runtime back explicitly, and one
registered with ``runtime=False`` (the detailed model) is called without it (``interface.contact_forces``).
``tests/integrate/test_compiled_step_does_no_reference_counting.py`` keeps it so.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from tbcstudy.core.contact.kernel import J_XD, W_DRW, W_LWRRD, W_N, W_P, W_Q, ContactOutputs
from tbcstudy.core.contact.registry import WheelKinematics, contact_forces
from tbcstudy.core.integrate.kernels import run_chunk
from tbcstudy.core.integrate.stops import bump_stop_forces, bump_stop_jacobian
from tbcstudy.core.jit import CACHE, static

__all__ = ["coupled_force", "coupled_record", "CoupledArgs", "TrainArrays", "RailTable", "IrregularityTable",
           "GroundMotion", "LocalTrackArrays", "LocalTrackWork", "StopArrays", "ForceWork", "Derailment",
           "RecordArgs", "Recorded", "EVENT", "MECHANISMS", "STATUS_DERAILED"]


class TrainArrays(NamedTuple):
    """The train as the force function sees it: DOF numbers of each wheelset's (x, y, z, roll, yaw), its distance
    behind the first axle, the constant load (gravity) and the ground-acceleration influence (n, 3)."""

    n_vehicle_dof: int
    wheelset_dofs: np.ndarray
    wheelset_offset_m: np.ndarray
    f_const: np.ndarray
    influence: np.ndarray
    speed_m_per_s: float


class RailTable(NamedTuple):
    """Mode shapes under the two rails, (n_x, 2 rails, 2 = lateral/vertical, n_m) on x0 + j dx."""

    n_modes: int
    table: np.ndarray
    x0_m: float
    dx_m: float


class IrregularityTable(NamedTuple):
    """Columns z_left, z_right, y_left, y_right and their x-slopes, on x0 + j dx."""

    table: np.ndarray
    x0_m: float
    dx_m: float


class GroundMotion(NamedTuple):
    """Ground acceleration (n_t, 3) m/s2 on t0 + j dt."""

    acceleration: np.ndarray
    t0_s: float
    dt_s: float


class LocalTrackArrays(NamedTuple):
    """The local track modes under each wheel (module docstring): shapes (n_xi, n_l) through the fastener bay
    starting at x0, their directions (0 lateral, 1 vertical; the lateral ones first, ``n_lateral`` of them), the
    modelled track's extent and the Newmark coefficients (11, n_l) at the run's dt (row 10: omega^2)."""

    shape: np.ndarray
    direction: np.ndarray
    n_lateral: int
    x0_m: float
    bay_m: float
    x_lo_m: float
    x_hi_m: float
    coef: np.ndarray


class LocalTrackWork(NamedTuple):
    """Committed and trial local states (3, n_l, n_w), shapes under each wheel (2, n_l, n_w) (the wheel last: the
    per-mode loops run over the wheels), the affine rail-head response (n_w, 2, 4), the rail-force iterate
    (n_w, 2), the modal rail motion (n_w, 2, 2), the control integers ``ctl`` (LC_*) and the wheel-rail relative
    coordinates of the last evaluation (n_w, N_REL) the rail-force predictor starts from
    (``_predict_rail_force``)."""

    state: np.ndarray
    trial: np.ndarray
    phi: np.ndarray
    lin: np.ndarray
    force: np.ndarray
    base: np.ndarray
    ctl: np.ndarray
    rel_prev: np.ndarray
    force_prev: np.ndarray      # (n_w, 2) the last iterate that reduced the wheel's mismatch
    mis_prev: np.ndarray        # (n_w,) that mismatch (m)
    free: np.ndarray            # (3, n_l, n_w) the local modes' state at the end of the step at zero rail force
    sums: np.ndarray            # (6, n_w) the predictor's sums over one direction's modes (_local_free_range)


class StopArrays(NamedTuple):
    """Lateral bump stops (tbcstudy.core.vehicle.BumpStops; integrate.stops) and their work rows (n_stops, 3)."""

    dofs: np.ndarray
    coef: np.ndarray
    prm: np.ndarray
    out: np.ndarray


class ForceWork(NamedTuple):
    """Per-evaluation work: wheel positions, the ground acceleration now, mode-shape rows under the wheels
    (n_w, 3, n_m) and the time they were made for."""

    x_wheel_m: np.ndarray
    ag_now: np.ndarray
    phirow: np.ndarray
    row_t: np.ndarray
    rel: np.ndarray


class Derailment(NamedTuple):
    """The derailment event (EVENT fields, float64 (5,)), whether each wheel was in contact at the previous
    accepted step, and the event's thresholds; ``enabled`` is False for a model that cannot derail."""

    event: np.ndarray
    in_contact: np.ndarray
    threshold_m: float
    crest_m: float
    enabled: bool


class CoupledArgs(NamedTuple):
    """Everything the coupled force and record functions read and write (one object, named groups)."""

    train: TrainArrays
    rails: RailTable
    irregularity: IrregularityTable
    ground: GroundMotion
    contact: object            # the contact model's parameters (tbcstudy.core.contact.interface)
    kin: WheelKinematics
    out: ContactOutputs
    work: ForceWork
    local: LocalTrackArrays
    local_work: LocalTrackWork
    stops: StopArrays
    derailment: Derailment


class Recorded(NamedTuple):
    """The stored outputs, one row per ``stride``-th step (tbcstudy.core.simulate turns them into a Response)."""

    t: np.ndarray
    N: np.ndarray
    Q: np.ndarray
    P: np.ndarray
    lwrrd: np.ndarray
    d_rw: np.ndarray
    state: np.ndarray
    y_wheelset: np.ndarray
    carbody_acc: np.ndarray
    carbody_disp: np.ndarray
    bridge_disp: np.ndarray
    bridge_acc: np.ndarray
    ground_acc: np.ndarray
    stop_disp: np.ndarray


class RecordArgs(NamedTuple):
    stride: int
    car_dofs: np.ndarray
    mid_rows: np.ndarray
    out: Recorded


# the derailment event (Derailment.event, float64 (5,)), written by coupled_record after the accepted step at
# which a wheel's LWRRD reaches the derailment threshold or its rail passes the flange crest; the next force
# evaluation then returns STATUS_DERAILED, which ends the run (kernels.STATUS_CODES).
EVENT = ("derailed", "wheel", "time_s", "mechanism", "d_rw_m")
E_FLAG, E_WHEEL, E_TIME, E_MECH, E_DRW = range(5)
# mechanism codes: the wheel was in contact at the crossing or the step before (it climbed its flange), or it was
# in the air at both (it was lifted off and came down beyond the threshold / crest)
MECH_FLANGE_CLIMB, MECH_LIFT_OFF = 1, 2
MECHANISMS = {MECH_FLANGE_CLIMB: "flange_climb", MECH_LIFT_OFF: "lift_off"}
STATUS_DERAILED = 4
# numba's disk cache checks only a function's own file, but these link the contact kernel's code: the cache
# directory is keyed by every core source (tbcstudy.core.jit), so an edit there cannot leave stale code here
_CACHE = CACHE
# local track: LocalTrackWork.ctl entries (mode, inner contact evaluations, force evaluations whose inner
# iteration hit the cap, the cap, whether rel_prev and the condensed Jacobian hold a previous evaluation, the
# wheelsets evaluated by those inner evaluations), the modes, and the tolerance on the rail-head displacement
# mismatch
LC_MODE, LC_ITER, LC_NOCONV, LC_MAXIT, LC_PREDICT, LC_WHEELSET_EVALUATIONS = range(6)
N_LOCAL_CTL = 6
# the wheel-rail relative coordinates the contact depends on (Jacobian columns 0-7 and 9, with the rail's
# motion taken off the wheelset's: kernel docstring, "Rail derivatives")
N_REL = 9
_REL_COLS = (0, 1, 2, 3, 4, 5, 6, 7, 9)
LOCAL_STATIC, LOCAL_DYNAMIC = 0, 1
LOCAL_MAX_ITERATIONS = 30
# 1e-8 m of rail head: 15 N of Hertz force at 1.5e9 N/m, 2e-4 of a static wheel load, against kN of time-step error
# in the load peaks at the default dt (results/step_size.md). Tightening it to 1e-9 m needs a second contact
# evaluation for 93 % of the wheelsets at 2.5e-4 s and moves the peaks by less than 2e-4 (issue 15).
LOCAL_TOL_M = 1.0e-8
LOCAL_MIN_DET = 0.1         # below this determinant of I + A the Newton step on the rail force is not taken


@njit(cache=_CACHE, _nrt=False)
def _grid(x, x0, dx, n):
    """(j, w) for linear interpolation on x0 + j dx, clamped to [0, n-2]; j = -1 when x is off the grid."""
    s = (x - x0) / dx
    if s < 0.0 or s > n - 1:
        return -1, 0.0
    j = int(math.floor(s))
    if j > n - 2:
        j = n - 2
    return j, s - j


@njit(cache=_CACHE, fastmath=True, _nrt=False)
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
    # one loop per output row: with the three rows in one loop the compiler did not vectorise it (measured:
    # 1.3 against 0.8 ns per wheel and mode)
    for m in range(nm):
        out[i, 0, m] = (1.0 - w) * table[j, r, 0, m] + w * table[j + 1, r, 0, m]
    for m in range(nm):
        out[i, 1, m] = (1.0 - w) * table[j, r, 1, m] + w * table[j + 1, r, 1, m]
    for m in range(nm):
        out[i, 2, m] = (table[j + 1, r, 1, m] - table[j, r, 1, m]) * idx


@njit(cache=_CACHE, fastmath=True, _nrt=False)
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


@njit(cache=_CACHE, fastmath=True, _nrt=False)
def _scatter_row(phirow, i, fl, fv, f, off):
    for m in range(phirow.shape[2]):
        f[off + m] += phirow[i, 0, m] * fl + phirow[i, 1, m] * fv


@njit(cache=_CACHE, fastmath=True, _nrt=False)
def _local_rows(lt, x, loc_phi, i):
    """Local track mode shapes under wheel i at x: ``loc_phi[0, k, i]`` = phi_k(xi), ``loc_phi[1, k, i]`` =
    d phi_k/dx (linear in the bay coordinate xi = (x - x0)/bay mod 1; zero off the modelled track [x_lo, x_hi],
    where the rails are on rigid ground)."""
    loc_shape = lt.shape
    nl = loc_shape.shape[1]
    if x < lt.x_lo_m or x > lt.x_hi_m:
        for k in range(nl):
            loc_phi[0, k, i] = 0.0
            loc_phi[1, k, i] = 0.0
        return
    s = (x - lt.x0_m) / lt.bay_m
    nxi = loc_shape.shape[0]
    g = (s - math.floor(s)) * (nxi - 1)
    j = int(math.floor(g))
    if j > nxi - 2:
        j = nxi - 2
    w = g - j
    inv = (nxi - 1) / lt.bay_m
    for k in range(nl):
        a = loc_shape[j, k]
        b = loc_shape[j + 1, k]
        loc_phi[0, k, i] = (1.0 - w) * a + w * b
        loc_phi[1, k, i] = (b - a) * inv


@njit(cache=_CACHE, fastmath=True, _nrt=False)
def _local_free_range(loc_phi, loc_coef, loc_state, loc_free, sums, k0, k1, convective):
    """``_local_predict`` over the local modes k0..k1-1 (one direction) of every wheel: their free response into
    ``loc_free`` and the sums over them of the rail-head response into ``sums`` (6, n_w): u0, v0, G, Gv and,
    with ``convective``, the convective u0 and G. The wheels are the inner loop (the arrays' last index), so
    that the compiler vectorises it; each wheel's sums still run over k in order."""
    n_w = loc_phi.shape[2]
    for c in range(6):
        for i in range(n_w):
            sums[c, i] = 0.0
    for k in range(k0, k1):
        a0, a1, a2, a3, a4, a5, a6, a7 = (loc_coef[0, k], loc_coef[1, k], loc_coef[2, k], loc_coef[3, k],
                                          loc_coef[4, k], loc_coef[5, k], loc_coef[6, k], loc_coef[7, k])
        cc, kinv = loc_coef[8, k], loc_coef[9, k]
        for i in range(n_w):
            p = loc_phi[0, k, i]
            e, ed, edd = loc_state[0, k, i], loc_state[1, k, i], loc_state[2, k, i]
            e0 = (a0 * e + a2 * ed + a3 * edd + cc * (a1 * e + a4 * ed + a5 * edd)) * kinv   # eta_{n+1} at R = 0
            edd0 = a0 * (e0 - e) - a2 * ed - a3 * edd
            ed0 = ed + a6 * edd + a7 * edd0
            loc_free[0, k, i] = e0
            loc_free[1, k, i] = ed0
            loc_free[2, k, i] = edd0
            sums[0, i] += p * e0
            sums[1, i] += p * ed0
            sums[2, i] += p * p * kinv
            sums[3, i] += p * a7 * a0 * p * kinv
        if convective:
            for i in range(n_w):
                p = loc_phi[0, k, i]
                sums[4, i] += loc_phi[1, k, i] * loc_free[0, k, i]
                sums[5, i] += loc_phi[1, k, i] * p * kinv


@njit(cache=_CACHE, fastmath=True, _nrt=False)
def _local_predict(loc_phi, n_lat, loc_coef, loc_state, speed, static, loc_lin, loc_free, sums):
    """The affine rail-head response of every wheel's local modes within the step: ``loc_lin[i, d]`` =
    (u0, v0, G, Gv) with u_r = u0 + G R and u_r' = v0 + Gv R for the rail force R in direction d; and the modes'
    free response (their state at the end of the step at R = 0) into ``loc_free``, which ``_local_trial``
    completes with the rail force's part. The first ``n_lat`` modes are lateral, the rest vertical
    (``LocalTrackArrays``)."""
    nl = loc_coef.shape[1]
    n_w = loc_phi.shape[2]
    if static:
        # the static state is a vertical-plane solve (lateral DOFs held at 0): the lateral local track is
        # held too, so that a wheel near its flange at t = 0 cannot make the held problem ill-posed
        for i in range(n_w):
            for d in range(2):
                for c in range(4):
                    loc_lin[i, d, c] = 0.0
            g = 0.0
            for k in range(n_lat, nl):
                p = loc_phi[0, k, i]
                g += p * p / loc_coef[10, k]
            loc_lin[i, 1, 2] = g
        return
    _local_free_range(loc_phi, loc_coef, loc_state, loc_free, sums, 0, n_lat, False)
    for i in range(n_w):
        for c in range(4):
            loc_lin[i, 0, c] = sums[c, i]
    _local_free_range(loc_phi, loc_coef, loc_state, loc_free, sums, n_lat, nl, True)
    # the vertical rate is taken along the wheel's path (``_rail_motion``)
    for i in range(n_w):
        loc_lin[i, 1, 0] = sums[0, i]
        loc_lin[i, 1, 1] = sums[1, i] + speed * sums[4, i]
        loc_lin[i, 1, 2] = sums[2, i]
        loc_lin[i, 1, 3] = sums[3, i] + speed * sums[5, i]


@njit(cache=_CACHE, fastmath=True, _nrt=False)
def _local_trial(loc_phi, n_lat, loc_coef, loc_free, loc_trial, static, wheel_gen):
    """Every wheel's local modal state at the end of the step under its rail forces (minus ``wheel_gen``'s
    columns Fy, Fz), into loc_trial: in the dynamic mode ``_local_predict``'s free response plus the forced part,
    linear in the force; in the static mode the vertical modes' quasi-static deflection (the lateral ones held
    at 0)."""
    nl = loc_coef.shape[1]
    n_w = loc_phi.shape[2]
    if static:
        for k in range(nl):
            for i in range(n_w):
                loc_trial[0, k, i] = loc_phi[0, k, i] * -wheel_gen[i, 2] / loc_coef[10, k] if k >= n_lat else 0.0
                loc_trial[1, k, i] = 0.0
                loc_trial[2, k, i] = 0.0
        return
    for k in range(nl):
        col = 1 if k < n_lat else 2          # the lateral modes take the rail's lateral force, the others Fz
        kinv, a0, a7 = loc_coef[9, k], loc_coef[0, k], loc_coef[7, k]
        for i in range(n_w):
            de = loc_phi[0, k, i] * -wheel_gen[i, col] * kinv       # eta_{n+1} - its free value
            dedd = a0 * de
            loc_trial[0, k, i] = loc_free[0, k, i] + de
            loc_trial[1, k, i] = loc_free[1, k, i] + a7 * dedd
            loc_trial[2, k, i] = loc_free[2, k, i] + dedd


@njit(cache=_CACHE, fastmath=True, _nrt=False)
def _local_matrix(jac_wheel, loc_lin, i):
    """(m00, m01, m10, m11, det) of M = I + A for wheel i, A = -(J_y,z G + J_y',z' Gv) on the (Fy, Fz) rows: the
    derivative of (iterate minus produced rail force) with respect to the iterate."""
    m00 = 1.0 - (jac_wheel[i, 1, 0] * loc_lin[i, 0, 2] + jac_wheel[i, 1, 4] * loc_lin[i, 0, 3])
    m01 = -(jac_wheel[i, 1, 1] * loc_lin[i, 1, 2] + jac_wheel[i, 1, 5] * loc_lin[i, 1, 3])
    m10 = -(jac_wheel[i, 2, 0] * loc_lin[i, 0, 2] + jac_wheel[i, 2, 4] * loc_lin[i, 0, 3])
    m11 = 1.0 - (jac_wheel[i, 2, 1] * loc_lin[i, 1, 2] + jac_wheel[i, 2, 5] * loc_lin[i, 1, 3])
    return m00, m01, m10, m11, m00 * m11 - m01 * m10


@njit(cache=_CACHE, fastmath=True, _nrt=False)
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


@njit(cache=_CACHE, fastmath=True, _nrt=False)
def _local_row(jac_wheel, loc_lin, i, r):
    """Row r of A = -(J_y,z G + J_y',z' Gv) of wheel i (``_local_matrix``), its (lateral, vertical) entries."""
    return (-(jac_wheel[i, r, 0] * loc_lin[i, 0, 2] + jac_wheel[i, r, 4] * loc_lin[i, 0, 3]),
            -(jac_wheel[i, r, 1] * loc_lin[i, 1, 2] + jac_wheel[i, r, 5] * loc_lin[i, 1, 3]))


@njit(cache=_CACHE, fastmath=True, _nrt=False)
def _local_condense(jac_wheel, jac_ws, loc_lin, n_ws, full):
    """Replace each wheel's Jacobian by the one with its local modes eliminated (module docstring) and rebuild
    the wheelset sums; without ``full`` only the rows (Fy, Fz) the rail-force predictor reads (they depend on no
    other row), as the contact model made them (``WheelKinematics.jacobian``)."""
    for i in range(2 * n_ws):
        m00, m01, m10, m11, det = _local_matrix(jac_wheel, loc_lin, i)
        if det < LOCAL_MIN_DET:
            continue          # near singular (see _local_update): the wheel keeps its own Jacobian
        # row r of A: a_r0, a_r1 (read before the columns 0, 1, 4, 5 they come from are updated below)
        a00, a01 = _local_row(jac_wheel, loc_lin, i, 0)
        a10, a11 = _local_row(jac_wheel, loc_lin, i, 1)
        a20, a21 = _local_row(jac_wheel, loc_lin, i, 2)
        a30, a31 = _local_row(jac_wheel, loc_lin, i, 3)
        a40, a41 = _local_row(jac_wheel, loc_lin, i, 4)
        for b in range(jac_wheel.shape[2]):
            y = jac_wheel[i, 1, b]
            z = jac_wheel[i, 2, b]
            s0 = (m11 * y - m01 * z) / det
            s1 = (-m10 * y + m00 * z) / det
            jac_wheel[i, 1, b] -= a10 * s0 + a11 * s1
            jac_wheel[i, 2, b] -= a20 * s0 + a21 * s1
            if full:
                jac_wheel[i, 0, b] -= a00 * s0 + a01 * s1
                jac_wheel[i, 3, b] -= a30 * s0 + a31 * s1
                jac_wheel[i, 4, b] -= a40 * s0 + a41 * s1
    if not full:
        return
    for k in range(n_ws):
        for r in range(5):
            for b in range(jac_wheel.shape[2]):
                jac_ws[k, r, b] = jac_wheel[2 * k, r, b] + jac_wheel[2 * k + 1, r, b]


@njit(cache=_CACHE, _nrt=False)
def _ground_now(t, ground, ag_now):
    """The ground acceleration at t, linear in the run's samples (0 off the record)."""
    for c in range(3):
        ag_now[c] = 0.0
    ng = ground.acceleration.shape[0]
    if ng > 1:
        jg, wg = _grid(t, ground.t0_s, ground.dt_s, ng)
        if jg >= 0:
            for c in range(3):
                ag_now[c] = (1.0 - wg) * ground.acceleration[jg, c] + wg * ground.acceleration[jg + 1, c]


@njit(cache=_CACHE, _nrt=False)
def _wheelset_kinematics(u, v, ws_dofs, kin):
    """The contact's wheelset coordinates (y, z, roll, yaw[, x]) and rates from the state."""
    q, qd = kin.q, kin.qd
    for k in range(ws_dofs.shape[0]):
        for a in range(4):
            q[k, a] = u[ws_dofs[k, a + 1]]
            qd[k, a] = v[ws_dofs[k, a + 1]]
        if q.shape[1] > 4:              # the longitudinal DOF: its rate enters the longitudinal creepage
            q[k, 4] = u[ws_dofs[k, 0]]
            qd[k, 4] = v[ws_dofs[k, 0]]


@njit(cache=_CACHE, _nrt=False)
def _irregularity_under(irr_tab, x, i, r, speed, kin):
    """Irregularity (lateral, vertical) under wheel i on rail r at x, and its rate along the path."""
    table = irr_tab.table
    nxi = table.shape[0]
    ji, wi = _grid(x, irr_tab.x0_m, irr_tab.dx_m, nxi)
    if ji < 0:
        ji, wi = (0, 0.0) if x < irr_tab.x0_m else (nxi - 2, 1.0)
    # table columns: z_left, z_right, y_left, y_right, then their x-slopes
    cz = r
    cy = 2 + r
    kin.irr[i, 0] = (1.0 - wi) * table[ji, cy] + wi * table[ji + 1, cy]
    kin.irr[i, 1] = (1.0 - wi) * table[ji, cz] + wi * table[ji + 1, cz]
    kin.irr_rate[i, 0] = speed * ((1.0 - wi) * table[ji, cy + 4] + wi * table[ji + 1, cy + 4])
    kin.irr_rate[i, 1] = speed * ((1.0 - wi) * table[ji, cz + 4] + wi * table[ji + 1, cz + 4])


@njit(cache=_CACHE, _nrt=False)
def _rails_under_wheels(t, u, v, fa):
    """Steps 1-2 of the module docstring: wheel positions, the modal rail motion under every wheel (rows made
    only when t changes, not in every Newton iteration), the local track's predictor and the irregularity."""
    tr, rails, lt, lw, kin, wk = fa.train, fa.rails, fa.local, fa.local_work, fa.kin, fa.work
    n_m = rails.n_modes
    n_l = lt.direction.shape[0]
    speed = tr.speed_m_per_s
    nx = rails.table.shape[0]
    new_rows = wk.row_t[0] != t
    wk.row_t[0] = t
    for i in range(2 * tr.wheelset_dofs.shape[0]):
        k = i // 2
        r = i % 2
        x = speed * t - tr.wheelset_offset_m[k]
        wk.x_wheel_m[i] = x
        if n_m > 0 and new_rows:
            j, w = _grid(x, rails.x0_m, rails.dx_m, nx)
            _interp_rows(rails.table, j, w, r, rails.dx_m, wk.phirow, i)
        if n_m > 0:
            _rail_motion(wk.phirow, i, u, v, tr.n_vehicle_dof, speed, kin.rail_disp, kin.rail_vel)
        else:
            for c in range(2):
                kin.rail_disp[i, c] = 0.0
                kin.rail_vel[i, c] = 0.0
        if n_l > 0 and new_rows:
            _local_rows(lt, x, lw.phi, i)
        _irregularity_under(fa.irregularity, x, i, r, speed, kin)
    if n_l > 0 and new_rows:
        _local_predict(lw.phi, lt.n_lateral, lt.coef, lw.state, speed, lw.ctl[LC_MODE] == LOCAL_STATIC, lw.lin,
                       lw.free, lw.sums)


@njit(cache=_CACHE, _nrt=False)
def _relative_coordinates(kin, loc_base, loc_lin, loc_force, rel):
    """Per wheel, the coordinates its contact forces depend on at the rail-force iterate ``loc_force``: the
    wheelset's, less the rail head's motion (the structure's, the local track's free motion and its response
    to the iterate, and the irregularity). The response term matters across steps: the wheel moves ~7 mm per
    step through a 0.65 m fastener bay, where the local compliance G changes, and G times a 70 kN load moves."""
    for i in range(rel.shape[0]):
        k = i // 2
        ey = loc_base[i, 0, 0] + loc_lin[i, 0, 0] + loc_lin[i, 0, 2] * loc_force[i, 0] + kin.irr[i, 0]
        ez = loc_base[i, 0, 1] + loc_lin[i, 1, 0] + loc_lin[i, 1, 2] * loc_force[i, 1] + kin.irr[i, 1]
        ey_rate = loc_base[i, 1, 0] + loc_lin[i, 0, 1] + loc_lin[i, 0, 3] * loc_force[i, 0]
        ez_rate = loc_base[i, 1, 1] + loc_lin[i, 1, 1] + loc_lin[i, 1, 3] * loc_force[i, 1] + kin.irr_rate[i, 1]
        rel[i, 0] = kin.q[k, 0] - ey
        rel[i, 1] = kin.q[k, 1] - ez
        rel[i, 2] = kin.q[k, 2]
        rel[i, 3] = kin.q[k, 3]
        rel[i, 4] = kin.qd[k, 0] - ey_rate
        rel[i, 5] = kin.qd[k, 1] - ez_rate
        rel[i, 6] = kin.qd[k, 2]
        rel[i, 7] = kin.qd[k, 3]
        rel[i, 8] = kin.qd[k, 4]


@njit(cache=_CACHE, _nrt=False)
def _predict_rail_force(jac_wheel, rel, rel_prev, loc_force):
    """Move each wheel's rail-force iterate along the last evaluation's condensed Jacobian (``_local_condense``:
    the wheel force with the local track eliminated, so its derivative is that of the converged rail force)
    by the change of the relative coordinates at the unchanged iterate since then: the inner iteration then
    starts within second-order terms of its solution and usually needs one contact evaluation."""
    for i in range(rel.shape[0]):
        d0 = 0.0
        d1 = 0.0
        for c in range(N_REL):
            dr = rel[i, c] - rel_prev[i, c]
            d0 += jac_wheel[i, 1, _REL_COLS[c]] * dr
            d1 += jac_wheel[i, 2, _REL_COLS[c]] * dr
        loc_force[i, 0] -= d0            # the rail force is minus the wheel force
        loc_force[i, 1] -= d1


@njit(cache=_CACHE, _nrt=False)
def _contact_with_local_track(fa):
    """Step 3 with the local track: the rail force of every wheel consistent with its local track (module
    docstring, "Local track"); returns 1 on a NaN mismatch, else 0."""
    lt, lw, kin, out = fa.local, fa.local_work, fa.kin, fa.out
    speed = fa.train.speed_m_per_s
    n_w = kin.rail_disp.shape[0]
    loc_base, loc_lin, loc_force, loc_ctl = lw.base, lw.lin, lw.force, lw.ctl
    wheel_gen, jac_wheel = out.wheel_gen, out.jac_wheel
    static = loc_ctl[LC_MODE] == LOCAL_STATIC
    for i in range(n_w):
        for c in range(2):
            loc_base[i, 0, c] = kin.rail_disp[i, c]
            loc_base[i, 1, c] = kin.rail_vel[i, c]
    rel = fa.work.rel
    if loc_ctl[LC_PREDICT] != 0:
        _relative_coordinates(kin, loc_base, loc_lin, loc_force, rel)
        _predict_rail_force(jac_wheel, rel, lw.rel_prev, loc_force)
    # only the wheelsets whose rail force has not converged are evaluated again (kin.active): the others' inputs
    # do not change, so their outputs stay those of the evaluation at their converged iterate
    active = kin.active
    n_ws = n_w // 2
    for k in range(n_ws):
        active[k] = 1
    it = 0
    status = 0
    while True:
        for i in range(n_w):
            if active[i // 2] == 0:
                continue
            for c in range(2):
                kin.rail_disp[i, c] = loc_base[i, 0, c] + loc_lin[i, c, 0] + loc_lin[i, c, 2] * loc_force[i, c]
                kin.rail_vel[i, c] = loc_base[i, 1, c] + loc_lin[i, c, 1] + loc_lin[i, c, 3] * loc_force[i, c]
        contact_forces(fa.contact, kin, speed, out)
        it += 1
        # the outputs stay those of the evaluation at the converged iterate: test first, then update
        mis = 0.0
        for k in range(n_ws):
            if active[k] == 0:
                continue
            loc_ctl[LC_WHEELSET_EVALUATIONS] += 1
            mis_k = 0.0
            for i in range(2 * k, 2 * k + 2):
                r0 = loc_force[i, 0] + wheel_gen[i, 1]
                r1 = loc_force[i, 1] + wheel_gen[i, 2]
                mis_k = max(mis_k, abs(r0) * loc_lin[i, 0, 2], abs(r1) * loc_lin[i, 1, 2])
            if not np.isfinite(mis_k):
                status = 1
            if mis_k <= LOCAL_TOL_M:
                active[k] = 0
            mis = max(mis, mis_k)
        if status != 0:
            break
        if mis <= LOCAL_TOL_M:
            break
        if it >= loc_ctl[LC_MAXIT]:
            loc_ctl[LC_NOCONV] += 1
            break
        for i in range(n_w):
            if active[i // 2] == 0:
                continue
            r_i = max(abs(loc_force[i, 0] + wheel_gen[i, 1]) * loc_lin[i, 0, 2],
                      abs(loc_force[i, 1] + wheel_gen[i, 2]) * loc_lin[i, 1, 2])
            if it > 1 and r_i > lw.mis_prev[i]:
                # the last step made this wheel's mismatch worse (a creep force that saturates within the step,
                # at low speed where creep damping is huge against the light rail): back off halfway to the
                # last iterate that reduced it, so the iteration cannot cycle
                for c in range(2):
                    loc_force[i, c] = 0.5 * (loc_force[i, c] + lw.force_prev[i, c])
                continue
            lw.mis_prev[i] = r_i
            lw.force_prev[i, 0] = loc_force[i, 0]
            lw.force_prev[i, 1] = loc_force[i, 1]
            _local_update(jac_wheel, wheel_gen, loc_lin, loc_force, i)
    for k in range(n_ws):
        active[k] = 1                   # other callers evaluate every wheelset
    if status != 0:
        return status
    loc_ctl[LC_ITER] += it
    _relative_coordinates(kin, loc_base, loc_lin, loc_force, lw.rel_prev)     # at the iterate reached
    loc_ctl[LC_PREDICT] = 1
    _local_trial(lw.phi, lt.n_lateral, lt.coef, lw.free, lw.trial, static, wheel_gen)
    _local_condense(jac_wheel, out.jac_ws, loc_lin, n_w // 2, kin.jacobian[0] != 0)
    return 0


@njit(cache=_CACHE, _nrt=False)
def _coupled_jacobian(fa, Ju, Jv):
    """The contact stiffness/damping on the wheelsets' DOFs and the bump stops' stiffness (module docstring)."""
    ws_dofs, jac_ws = fa.train.wheelset_dofs, fa.out.jac_ws
    nd = Ju.shape[0]
    for i in range(nd):
        for j in range(nd):
            Ju[i, j] = 0.0
            Jv[i, j] = 0.0
    # jac_ws rows: (Fx, Fy, Fz, M_roll, M_yaw) = DOFs (x, y, z, roll, yaw); columns (y, z, roll, yaw, rates)
    for k in range(ws_dofs.shape[0]):
        for a in range(5):
            da = ws_dofs[k, a]
            for b in range(4):
                db = ws_dofs[k, b + 1]
                Ju[da, db] += jac_ws[k, a, b]
                Jv[da, db] += jac_ws[k, a, 4 + b]
            Jv[da, ws_dofs[k, 0]] += jac_ws[k, a, J_XD]
    st = fa.stops
    bump_stop_jacobian(Ju, st.dofs, st.coef, st.out)


@njit(cache=_CACHE, _nrt=False)
def coupled_force(t, u, v, f, Ju, Jv, want_jac, fa):
    """The ``force`` function of the coupled system (module docstring); returns 0, or 1 on a NaN force."""
    if fa.derailment.event[E_FLAG] > 0.0:
        return STATUS_DERAILED          # a wheel derailed at the last accepted step: the run ends there
    tr, out = fa.train, fa.out
    n_v = tr.n_vehicle_dof
    n = u.shape[0]
    ag_now = fa.work.ag_now
    _ground_now(t, fa.ground, ag_now)
    infl = tr.influence
    for i in range(n):
        f[i] = tr.f_const[i] - infl[i, 0] * ag_now[0] - infl[i, 1] * ag_now[1] - infl[i, 2] * ag_now[2]
    _wheelset_kinematics(u, v, tr.wheelset_dofs, fa.kin)
    _rails_under_wheels(t, u, v, fa)
    # the contact's whole Jacobian only when the caller wants one: otherwise only the rows (Fy, Fz) that the
    # local track's iteration and the rail-force predictor read (WheelKinematics.jacobian)
    fa.kin.jacobian[0] = 1 if want_jac else 0
    if fa.local.direction.shape[0] == 0:
        contact_forces(fa.contact, fa.kin, tr.speed_m_per_s, out)
        status = 0
    else:
        status = _contact_with_local_track(fa)
    fa.kin.jacobian[0] = 1              # other callers read every row
    if status != 0:
        return 1
    # forces on the wheelsets: wheel_gen columns (Fx, Fy, Fz, Mroll, Myaw) = DOF order (x, y, z, roll, yaw)
    ws_dofs = tr.wheelset_dofs
    for k in range(ws_dofs.shape[0]):
        for a in range(5):
            f[ws_dofs[k, a]] += out.ws_force[k, a]
    # rail forces on the modes (transpose of the interpolation)
    if fa.rails.n_modes > 0:
        for i in range(2 * ws_dofs.shape[0]):
            _scatter_row(fa.work.phirow, i, out.rail_force[i, 1], out.rail_force[i, 2], f, n_v)
    # the secondary suspension's lateral bump stops (car body - bogie)
    st = fa.stops
    bump_stop_forces(u, f, st.dofs, st.coef, st.prm, st.out)
    for i in range(n):
        if not np.isfinite(f[i]):
            return 1
    if want_jac:
        _coupled_jacobian(fa, Ju, Jv)
    return 0


@njit(cache=_CACHE, _nrt=False)
def _detect_derailment(t, fa):
    """The derailment event (see EVENT): the first wheel whose LWRRD reaches the derailment threshold
    (scenario indices.lwrrd_threshold_m) or whose rail passes the flange crest, at an accepted state of a
    contact model that can derail (the tight comparison model is always in contact by construction)."""
    dr = fa.derailment
    wheel_out = fa.out.wheel_out
    event, in_contact = dr.event, dr.in_contact
    if not dr.enabled:
        return
    if event[E_FLAG] == 0.0:
        for i in range(wheel_out.shape[0]):
            d = wheel_out[i, W_DRW]
            if d >= dr.threshold_m or d > dr.crest_m:
                event[E_FLAG] = 1.0
                event[E_WHEEL] = i
                event[E_TIME] = t
                touching = wheel_out[i, W_N] > 0.0 or in_contact[i] > 0.0
                event[E_MECH] = MECH_FLANGE_CLIMB if touching else MECH_LIFT_OFF
                event[E_DRW] = d
                break
    for i in range(wheel_out.shape[0]):
        in_contact[i] = 1.0 if wheel_out[i, W_N] > 0.0 else 0.0


@njit(cache=_CACHE, _nrt=False)
def _copy3(src, dst):
    """dst[...] = src for (n, m, k) arrays, as loops: a slice assignment needs numba's runtime."""
    for i in range(src.shape[0]):
        for j in range(src.shape[1]):
            for k in range(src.shape[2]):
                dst[i, j, k] = src[i, j, k]


@njit(cache=_CACHE, _nrt=False)
def coupled_record(k, t, u, v, a, fa, ra):
    """Detect a derailment after every accepted step, and store every ``stride``-th state's outputs."""
    # the local track modes' state at the accepted step (the last force evaluation was made there)
    _copy3(fa.local_work.trial, fa.local_work.state)
    _detect_derailment(t, fa)
    if k % ra.stride != 0:
        return None
    r = k // ra.stride
    rec = ra.out
    if r >= rec.t.shape[0]:
        return None
    ws_dofs = fa.train.wheelset_dofs
    wheel_out = fa.out.wheel_out
    state = fa.out.state
    ag = fa.work.ag_now
    n_v = fa.train.n_vehicle_dof
    n_m = fa.rails.n_modes
    rec.t[r] = t
    for i in range(wheel_out.shape[0]):
        rec.N[r, i] = wheel_out[i, W_N]
        rec.Q[r, i] = wheel_out[i, W_Q]
        rec.P[r, i] = wheel_out[i, W_P]
        rec.lwrrd[r, i] = wheel_out[i, W_LWRRD]
        rec.d_rw[r, i] = wheel_out[i, W_DRW]
        rec.state[r, i] = state[i]
        rec.y_wheelset[r, i] = u[ws_dofs[i // 2, 1]]
    car_dofs = ra.car_dofs
    for c in range(car_dofs.shape[0]):
        d0 = car_dofs[c]
        rec.carbody_acc[r, c, 0] = a[d0 + 1] + ag[1]
        rec.carbody_acc[r, c, 1] = a[d0 + 2] + ag[2]
        rec.carbody_disp[r, c, 0] = u[d0 + 1]
        rec.carbody_disp[r, c, 1] = u[d0 + 2]
    mid_rows = ra.mid_rows
    for s in range(mid_rows.shape[0]):
        for c in range(2):
            sd = 0.0
            sa = 0.0
            for m in range(n_m):
                sd += mid_rows[s, c, m] * u[n_v + m]
                sa += mid_rows[s, c, m] * a[n_v + m]
            rec.bridge_disp[r, s, c] = sd
            rec.bridge_acc[r, s, c] = sa + ag[1 + c]
    for c in range(3):
        rec.ground_acc[r, c] = ag[c]
    # car body - bogie lateral displacement at each bump stop (recomputed: the last force evaluation may not be
    # the accepted state's when the record follows a converged Newton update)
    stop_dofs, stop_coef = fa.stops.dofs, fa.stops.coef
    for st in range(stop_dofs.shape[0]):
        d = 0.0
        for j in range(stop_dofs.shape[1]):
            d += stop_coef[st, j] * u[stop_dofs[st, j]]
        rec.stop_disp[r, st] = d
    return None


# the callbacks as values that keep coupled_chunk cachable (a plain dispatcher value is a process address)
_FORCE, _RECORD = static(coupled_force), static(coupled_record)


@njit(cache=_CACHE, _nrt=False)
def coupled_chunk(k0, k1, stepping, lin, state, ctl, work, fa, ra):
    """``kernels.run_chunk`` specialised to the coupled force/record functions, as a module-level function so
    numba can cache its compiled code on disk (a loop taking the functions as arguments is recompiled in
    every process)."""
    return run_chunk(k0, k1, stepping, lin, state, ctl, work, _FORCE, fa, _RECORD, ra)
