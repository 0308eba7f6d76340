"""Compiled timers of the coupled solver's parts, for ``bench_solver.py``'s cost split (one ``name: value`` per
part). Each loop calls one part of the force evaluation or of the Newmark step on the arrays of a built system at
a state of the run; bench_solver weights them by the run's counters (force evaluations, Newton iterations and
contact evaluations per step)."""

from __future__ import annotations

import time

import numpy as np
from numba import njit

from tbcstudy.core.contact.registry import contact_forces
from tbcstudy.core.integrate import coupled as cp
from tbcstudy.core.integrate.kernels import block_lu_factor, block_lu_solve, csr_matvec
from tbcstudy.core.integrate.stops import bump_stop_forces


@njit
def _structure_new_rows(n, t, u, v, fa):
    # the modal rail motion under every wheel with fresh mode-shape rows, the local track's predictor and the
    # irregularity (once per step), then the rail forces scattered on the modes
    f = np.zeros(u.shape[0])
    for _ in range(n):
        fa.work.row_t[0] = -1.0
        cp._rails_under_wheels(t, u, v, fa)
        for i in range(fa.kin.rail_disp.shape[0]):
            cp._scatter_row(fa.work.phirow, i, 1.0, 2.0, f, fa.train.n_vehicle_dof)


@njit
def _structure_same_rows(n, t, u, v, fa):
    f = np.zeros(u.shape[0])
    for _ in range(n):
        cp._rails_under_wheels(t, u, v, fa)
        for i in range(fa.kin.rail_disp.shape[0]):
            cp._scatter_row(fa.work.phirow, i, 1.0, 2.0, f, fa.train.n_vehicle_dof)


@njit
def _contact(n, fa):
    for _ in range(n):
        contact_forces(fa.contact, fa.kin, fa.train.speed_m_per_s, fa.out)


@njit
def _local_track(n, fa):
    # one pass of the local-track condensation around a contact evaluation (the contact evaluations themselves
    # are timed by _contact and subtracted by the caller)
    for _ in range(n):
        cp._contact_with_local_track(fa)


@njit
def _vehicle(n, t, u, v, fa):
    # gravity and ground-motion loads, the wheelsets' kinematics, the bump stops
    tr, st = fa.train, fa.stops
    f = np.zeros(u.shape[0])
    for _ in range(n):
        cp._ground_now(t, fa.ground, fa.work.ag_now)
        ag = fa.work.ag_now
        for i in range(u.shape[0]):
            f[i] = tr.f_const[i] - tr.influence[i, 0] * ag[0] - tr.influence[i, 1] * ag[1] - tr.influence[i, 2] * ag[2]
        cp._wheelset_kinematics(u, v, tr.wheelset_dofs, fa.kin)
        bump_stop_forces(u, f, st.dofs, st.coef, st.prm, st.out)


@njit
def _solve(n, lin, S, piv, bs, x):
    # one Newton iteration's linear algebra: C v and K u, and the factorised step matrix solve
    out = np.zeros(x.shape[0])
    du = np.zeros(S.shape[0])
    for _ in range(n):
        csr_matvec(lin[0], lin[1], lin[2], x, out)
        csr_matvec(lin[3], lin[4], lin[5], x, out)
        for b0 in range(0, S.shape[0], bs):
            for i in range(b0, b0 + bs):
                du[i] = out[i]
        block_lu_solve(S, piv, out, du, bs)


def _best_us(fn, *args, n=2000, repeats=3) -> float:
    fn(2, *args)
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn(n, *args)
        best = min(best, (time.perf_counter() - t0) / n)
    return 1e6 * best


def part_costs_us(system, u, v, t) -> dict[str, float]:
    """Microseconds per call of each part at state (u, v) and time t (the system's arrays are reused)."""
    import scipy.sparse as sp

    fa = system.fargs
    nd = system.n_v
    lin = system.linear
    C, K = sp.csr_matrix(lin.C), sp.csr_matrix(lin.K)
    arrays = tuple(np.ascontiguousarray(a, dtype=dt) for a, dt in (
        (C.indptr, np.int64), (C.indices, np.int64), (C.data, float),
        (K.indptr, np.int64), (K.indices, np.int64), (K.data, float)))
    S = np.eye(nd) * 1e9 + K[:nd, :nd].toarray()
    piv = np.zeros(nd, dtype=np.int64)
    block_lu_factor(S, piv, 38)
    x = np.ascontiguousarray(u, dtype=float)
    out = {
        "structure_new_rows": _best_us(_structure_new_rows, t, u, v, fa),
        "structure_same_rows": _best_us(_structure_same_rows, t, u, v, fa),
        "contact_evaluation": _best_us(_contact, fa),
        "local_track_pass": _best_us(_local_track, fa),
        "vehicle": _best_us(_vehicle, t, u, v, fa),
        "solve_iteration": _best_us(_solve, arrays, S, piv, 38, x),
    }
    # an evaluation that wants no Jacobian makes only the contact Jacobian's force rows
    # (WheelKinematics.jacobian): Zhai's steps and Newton iterations on a kept matrix
    fa.kin.jacobian[0] = 0
    try:
        out["contact_evaluation_force_rows"] = _best_us(_contact, fa)
        out["local_track_pass_force_rows"] = _best_us(_local_track, fa)
    finally:
        fa.kin.jacobian[0] = 1
    out["local_track_overhead"] = max(out["local_track_pass"] - out["contact_evaluation"], 0.0)
    out["local_track_overhead_force_rows"] = max(out["local_track_pass_force_rows"]
                                                 - out["contact_evaluation_force_rows"], 0.0)
    return out
