"""Compiled step kernels and the single compiled time loop.

The system integrated is

    M a + C v + K u = f(t, u, v)

with ``M`` diagonal (vector ``m``: lumped vehicle masses and mass-normalised modal masses), ``C`` and
``K`` constant and sparse (CSR arrays), and ``f`` every load that is not linear-constant: gravity,
wheel-rail contact, support excitation. ``f`` is a numba-compiled *force function* supplied by the caller::

    status = force(t, u, v, f, Ju, Jv, want_jac, fargs)

which writes ``f`` (n,) and, when ``want_jac`` is true, ``Ju = df/du`` and ``Jv = df/dv`` restricted to the
first ``n_dense`` DOFs ((n_dense, n_dense); it must overwrite every entry, zeros included). The DOFs after
``n_dense`` (modal coordinates) must have diagonal C and K; their Newton matrix is the constant diagonal
``m/(beta dt^2) + gamma/(beta dt) c + k`` and their coupling to the dense block through ``f`` is resolved by
the iteration (block-Jacobi Newton: it converges fast when the modal DOFs are much stiffer within one step
than the contact, as a bridge's modes are at dt <= 1e-3 s; the residual test guarantees the tolerance).
``fargs`` is whatever the force function reads (a NamedTuple of parameters and work arrays, see
``tbcstudy.core.integrate.coupled``); returning a non-zero ``status`` aborts the run with that code. After
every accepted step the loop calls::

    record(k, t, u, v, a, fargs, rargs)

which may store anything (the force function leaves its last evaluation -- made at the accepted state -- in
its work arrays). Both callbacks are numba dispatchers passed as arguments (first-class functions), so the
loop compiles once per (force, record) pair.

The loop's own state is named (numba NamedTuples, built by ``tbcstudy.core.integrate.loop``): ``Stepping``
(scheme and time axis), ``LinearArrays`` (the constant linear part), ``NewtonControl`` (tolerances and limits),
``State`` (u, v, a, a_prev, advanced in place) and ``Work`` (preallocated work arrays, the step matrix, the
counters). Counters (float64 array, see ``COUNTER_NAMES``) are updated in place; the loop returns a status code
(``STATUS_CODES``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from tbcstudy.core.response import KERNEL_CODES

__all__ = ["run_chunk", "COUNTER_NAMES", "STATUS_CODES", "csr_matvec", "lu_factor", "lu_solve", "Stepping",
           "LinearArrays", "NewtonControl", "State", "Work"]

COUNTER_NAMES = (
    "steps",  # accepted steps so far
    "iterations",  # total Newton iterations (linear solves); 0 for explicit schemes
    "max_iterations_step",  # most iterations in any one step
    "max_residual",  # largest converged relative residual
    "not_converged_steps",  # steps that hit max_iterations without reaching the tolerance
    "force_evaluations",
    "jacobian_factorisations",
    "failed_step",  # index of the step where the run stopped, -1 if none
    "unconfirmed_steps",  # steps accepted on the predicted residual, without a confirming force evaluation
)
# 4: the force function reported a derailment (a result, not a failure: tbcstudy.core.integrate.coupled)
# (the codes' meanings are the run statuses of tbcstudy.core.response, shared by every layer)
STATUS_CODES = KERNEL_CODES
_I_STEPS, _I_ITER, _I_MAXIT, _I_RES, _I_NOCONV, _I_NFEV, _I_NJAC, _I_FAIL, _I_UNCONF = range(9)
# a step may be accepted without its confirming evaluation when the contraction seen at the last confirmed
# iterations, times this safety factor, predicts the residual after the update below the tolerance
CONTRACTION_SAFETY = 4.0
# The step functions and the loop take the caller's force and record functions as first-class arguments. Numba's
# disk cache keys such a compilation by the dispatcher's address, which differs between processes: every process
# added an entry to the index (it grew without bound), and re-pickling the index with entries whose dispatcher had
# vanished raised "ReferenceError: underlying object has vanished" on the first run after a code change
# (numba issue 9348). So these three compile per process; the leaf kernels they call stay cached.
_CACHE_FIRST_CLASS = False


class Stepping(NamedTuple):
    """The scheme and the time axis: step k goes from t0 + k dt to t0 + (k + 1) dt."""

    scheme_id: int          # schemes.SCHEME_IDS: 0 Newmark, 1 Zhai
    c0: float               # Newmark beta, or Zhai psi
    c1: float               # Newmark gamma, or Zhai phi
    t0_s: float
    dt_s: float


class LinearArrays(NamedTuple):
    """``M a + C v + K u`` in the compiled loop's form: diagonal mass, C and K as CSR arrays, and the Newton
    matrix's constant part: dense ``S0`` on the first n_dense DOFs, the diagonal ``Sd`` on the rest (Newmark)."""

    m: np.ndarray
    C_indptr: np.ndarray
    C_indices: np.ndarray
    C_data: np.ndarray
    K_indptr: np.ndarray
    K_indices: np.ndarray
    K_data: np.ndarray
    S0: np.ndarray
    Sd: np.ndarray
    n_sparse: int           # rows n_sparse.. of C and K hold only their diagonal (C_diag, K_diag): the modes
    C_diag: np.ndarray
    K_diag: np.ndarray


class NewtonControl(NamedTuple):
    """Newton tolerance and limits (Newmark) and the divergence test (both schemes), see ``_newmark_step``.

    confirm_every : 1 confirms every step's last update by a force evaluation (the residual test proper); N > 1
        lets a step end on its update when the residual it leaves is predicted below the tolerance (the
        contraction ratio seen at the last confirmed iterations times ``CONTRACTION_SAFETY``), and still
        confirms every N-th step and any step after a change of contraction, so the prediction stays measured.
    """

    tol: float
    f_scale: float
    max_iter: int
    jac_mode: int
    block_size: int
    u_max: float
    u_weight: np.ndarray
    confirm_every: int


class State(NamedTuple):
    """The state advanced in place: u, v, a at the last accepted step and a at the one before."""

    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    a_prev: np.ndarray


class Work(NamedTuple):
    """Preallocated work arrays: the factorised step matrix and whether it is valid (``have_inv[0]``), the
    counters, the force and its Jacobians, and the Newton iterate."""

    S_inv: np.ndarray
    piv: np.ndarray
    have_inv: np.ndarray
    counters: np.ndarray
    contraction: np.ndarray     # (1,) the largest recent ratio of consecutive residuals (``confirm_every``)
    f: np.ndarray
    Ju: np.ndarray
    Jv: np.ndarray
    cv: np.ndarray
    ku: np.ndarray
    u1: np.ndarray
    v1: np.ndarray
    a1: np.ndarray
    R: np.ndarray
    ut: np.ndarray
    vt: np.ndarray
    du: np.ndarray



@njit(cache=True, _nrt=False)
def csr_matvec(indptr, indices, data, x, out):
    """out = A @ x for A in CSR arrays; out is overwritten."""
    n = indptr.shape[0] - 1
    for i in range(n):
        s = 0.0
        for p in range(indptr[i], indptr[i + 1]):
            s += data[p] * x[indices[p]]
        out[i] = s


@njit(cache=True, _nrt=False)
def lu_factor(A, piv):
    """In-place LU factorisation with partial pivoting of the square A; piv (n,) int64. False if singular.

    Written out (not LAPACK) so that the compiled loop holds no foreign pointers and numba can cache it."""
    n = A.shape[0]
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        piv[k] = p
        if big == 0.0 or not np.isfinite(big):
            return False
        if p != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[p, j]
                A[p, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
        for i in range(k + 1, n):
            lik = A[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= lik * A[k, j]
    return True


@njit(cache=True, _nrt=False)
def lu_solve(LU, piv, b, x):
    """x = A^-1 b[:n] from ``lu_factor``'s output (b is not modified)."""
    n = LU.shape[0]
    for i in range(n):
        x[i] = b[i]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = x[k]
            x[k] = x[p]
            x[p] = tmp
    for i in range(n):
        s = x[i]
        for j in range(i):
            s -= LU[i, j] * x[j]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for j in range(i + 1, n):
            s -= LU[i, j] * x[j]
        x[i] = s / LU[i, i]


@njit(cache=True, _nrt=False)
def block_lu_factor(A, piv, bs):
    """``lu_factor`` of each bs x bs diagonal block of A in place (entries outside the blocks are ignored)."""
    n = A.shape[0]
    for b0 in range(0, n, bs):
        if not lu_factor(A[b0:b0 + bs, b0:b0 + bs], piv[b0:b0 + bs]):
            return False
    return True


@njit(cache=True, _nrt=False)
def block_lu_solve(LU, piv, b, x, bs):
    """``lu_solve`` of each bs x bs diagonal block (the same operations in the same order, on the block's rows
    in place of a view per block: the views cost more than the arithmetic at bs = 38)."""
    n = LU.shape[0]
    for b0 in range(0, n, bs):
        b1 = b0 + bs
        for i in range(b0, b1):
            x[i] = b[i]
        for k in range(b0, b1):
            p = b0 + piv[k]
            if p != k:
                tmp = x[k]
                x[k] = x[p]
                x[p] = tmp
        for i in range(b0, b1):
            s = x[i]
            for j in range(b0, i):
                s -= LU[i, j] * x[j]
            x[i] = s
        for i in range(b1 - 1, b0 - 1, -1):
            s = x[i]
            for j in range(i + 1, b1):
                s -= LU[i, j] * x[j]
            x[i] = s / LU[i, i]


@njit(cache=True, _nrt=False)
def _explicit_acceleration(lin, u, v, f, a, a_prev):
    """a_prev = a, then a = (f - C v - K u) / m: ``csr_matvec`` of C and K in one pass over the rows, each sum
    in the same order as there, and the diagonal rows from ``lin.n_sparse`` on as vectors (the same numbers:
    a sum of one product is that product)."""
    C_indptr, C_indices, C_data = lin.C_indptr, lin.C_indices, lin.C_data
    K_indptr, K_indices, K_data = lin.K_indptr, lin.K_indices, lin.K_data
    m = lin.m
    ns = lin.n_sparse
    for i in range(ns):
        cv = 0.0
        for p in range(C_indptr[i], C_indptr[i + 1]):
            cv += C_data[p] * v[C_indices[p]]
        ku = 0.0
        for p in range(K_indptr[i], K_indptr[i + 1]):
            ku += K_data[p] * u[K_indices[p]]
        a_prev[i] = a[i]
        a[i] = (f[i] - cv - ku) / m[i]
    c_diag, k_diag = lin.C_diag, lin.K_diag
    for i in range(ns, u.shape[0]):
        a_prev[i] = a[i]
        a[i] = (f[i] - c_diag[i - ns] * v[i] - k_diag[i - ns] * u[i]) / m[i]


@njit(cache=True, _nrt=False)
def _state_status(u, a, u_weight, u_max):
    """0 if the state is finite and within the divergence bound, 1 if any u or a is not finite, else 2 if some
    |u_i| u_weight_i exceeds u_max (one pass)."""
    finite = True
    bounded = True
    for i in range(u.shape[0]):
        if not (np.isfinite(u[i]) and np.isfinite(a[i])):
            finite = False
        elif abs(u[i]) * u_weight[i] > u_max:
            bounded = False
    if not finite:
        return 1
    return 0 if bounded else 2


@njit(cache=True, _nrt=False)
def _inf_norm(x):
    r = 0.0
    for i in range(x.shape[0]):
        ax = abs(x[i])
        if ax > r:
            r = ax
    return r


@njit(cache=_CACHE_FIRST_CLASS)
def _newmark_step(t1, k, stepping, lin, st, ctl, wk, force, fargs):
    """One implicit Newmark step with Newton iteration on the nonlinear force.

    Unknown u_{n+1}; a_{n+1} = (u_{n+1} - u~)/(beta dt^2), v_{n+1} = v~ + gamma dt a_{n+1}.
    Residual R = f(t, u1, v1) - m a1 - C v1 - K u1; converged when ||R||_inf <= tol * scale with
    scale = max(f_scale, ||f||, ||m a1||, ||C v1||, ||K u1||);
    f_scale (N) is the caller's gross force level (e.g. a static wheel load), so that a net force near zero
    (static equilibrium) is not mistaken for the scale. jac_mode 0: fresh Jacobian every iteration (Newton);
    1: keep the inverse step matrix across steps, refresh when convergence is slow (modified Newton).
    block_size: the step matrix is factorised by diagonal blocks of this size (entries coupling the blocks -- e.g.
    the couplers between cars -- are left to the iteration, like the modal coupling).
    Step k > 0 starts from the extrapolated acceleration; see ``NewtonControl.confirm_every`` for steps that end
    on their update. Returns (status, iterations).
    """
    extrapolate = k > 0
    beta, gamma, dt = stepping.c0, stepping.c1, stepping.dt_s
    u, v, a, a_prev = st.u, st.v, st.a, st.a_prev
    m, S0, Sd = lin.m, lin.S0, lin.Sd
    f, Ju, Jv, cv, ku, u1, v1, a1, R = wk.f, wk.Ju, wk.Jv, wk.cv, wk.ku, wk.u1, wk.v1, wk.a1, wk.R
    ut, vt, du, S_inv, piv, counters = wk.ut, wk.vt, wk.du, wk.S_inv, wk.piv, wk.counters
    tol, jac_mode, bs = ctl.tol, ctl.jac_mode, ctl.block_size
    n = u.shape[0]
    nd = S0.shape[0]
    c_a = 1.0 / (beta * dt * dt)
    c_v = gamma / (beta * dt)
    # predictors u~, v~, then the initial guess of a_{n+1}: a_n, or the linear extrapolation 2 a_n - a_{n-1}
    # (fewer iterations)
    for i in range(n):
        ut[i] = u[i] + dt * v[i] + dt * dt * (0.5 - beta) * a[i]
        vt[i] = v[i] + dt * (1.0 - gamma) * a[i]
        ag = 2.0 * a[i] - a_prev[i] if extrapolate else a[i]
        u1[i] = ut[i] + beta * dt * dt * ag
    it = 0
    prev_res = np.inf
    status = 0
    while True:
        for i in range(n):
            a1[i] = c_a * (u1[i] - ut[i])
            v1[i] = vt[i] + gamma * dt * a1[i]
        have_inv = wk.have_inv[0] != 0
        want_jac = (jac_mode == 0) or (not have_inv)
        status = force(t1, u1, v1, f, Ju, Jv, want_jac, fargs)
        counters[_I_NFEV] += 1
        if status != 0:
            return status, it
        csr_matvec(lin.C_indptr, lin.C_indices, lin.C_data, v1, cv)
        csr_matvec(lin.K_indptr, lin.K_indices, lin.K_data, u1, ku)
        scale = ctl.f_scale
        for i in range(n):
            ma = m[i] * a1[i]
            R[i] = f[i] - ma - cv[i] - ku[i]
            scale = max(scale, abs(f[i]), abs(ma), abs(cv[i]), abs(ku[i]))
        res = _inf_norm(R) / scale
        if not np.isfinite(res):
            return 1, it
        if it > 0:
            # the contraction of this iteration: decays slowly so that one good iteration cannot hide bad ones
            ratio = res / prev_res
            wk.contraction[0] = max(ratio, 0.9 * wk.contraction[0])
        if res <= tol:
            if res > counters[_I_RES]:
                counters[_I_RES] = res
            break
        if it >= ctl.max_iter:
            counters[_I_NOCONV] += 1
            if res > counters[_I_RES]:
                counters[_I_RES] = res
            break
        if jac_mode == 1 and have_inv and it > 0 and res > 0.25 * prev_res:
            # slow contraction with the stale matrix: refresh it at the current iterate
            status = force(t1, u1, v1, f, Ju, Jv, True, fargs)
            counters[_I_NFEV] += 1
            want_jac = True
        if want_jac or not have_inv:
            for i in range(nd):
                for j in range(nd):
                    S_inv[i, j] = S0[i, j] - Ju[i, j] - c_v * Jv[i, j]
            if not block_lu_factor(S_inv, piv, bs):
                return 1, it
            counters[_I_NJAC] += 1
            wk.have_inv[0] = 1
        block_lu_solve(S_inv, piv, R, du, bs)
        for i in range(nd):
            u1[i] += du[i]
        for i in range(nd, n):
            u1[i] += R[i] / Sd[i - nd]
        prev_res = res
        it += 1
        if (ctl.confirm_every > 1 and k % ctl.confirm_every != 0
                and CONTRACTION_SAFETY * wk.contraction[0] * res <= tol):
            # the update leaves a residual predicted below the tolerance: end the step on it (the outputs the
            # force function left are those of the evaluation before the update, off by that residual)
            for i in range(n):
                a1[i] = c_a * (u1[i] - ut[i])
                v1[i] = vt[i] + gamma * dt * a1[i]
            counters[_I_UNCONF] += 1
            break
    for i in range(n):
        u[i] = u1[i]
        v[i] = v1[i]
        a_prev[i] = a[i]
        a[i] = a1[i]
    return 0, it


@njit(cache=_CACHE_FIRST_CLASS)
def _zhai_step(t1, psi, phi, dt, lin, st, wk, force, fargs):
    """One step of Zhai's explicit scheme; the state is advanced in place."""
    u, v, a, a_prev = st.u, st.v, st.a, st.a_prev
    f = wk.f
    n = u.shape[0]
    dt2 = dt * dt
    for i in range(n):
        u[i] = u[i] + v[i] * dt + (0.5 + psi) * a[i] * dt2 - psi * a_prev[i] * dt2
        v[i] = v[i] + (1.0 + phi) * a[i] * dt - phi * a_prev[i] * dt
    status = force(t1, u, v, f, wk.Ju, wk.Jv, False, fargs)
    wk.counters[_I_NFEV] += 1
    if status != 0:
        return status
    _explicit_acceleration(lin, u, v, f, a, a_prev)
    return 0


@njit(cache=_CACHE_FIRST_CLASS)
def run_chunk(k0, k1, stepping, lin, st, ctl, wk, force, fargs, record, rargs):
    """Advance steps k0 .. k1-1 (step k goes from t0 + k dt to t0 + (k+1) dt); the state is updated in place.

    stepping.scheme_id 0 = Newmark (c0, c1 = beta, gamma), 1 = Zhai (psi, phi; step 0 uses psi = phi = 0).
    Returns the status (STATUS_CODES). Divergence: max_i |u_i| u_weight_i > u_max (the weights turn generalised
    coordinates, e.g. unit-mass modal ones, into displacements).
    """
    u, a = st.u, st.a
    counters = wk.counters
    dt = stepping.dt_s
    for k in range(k0, k1):
        t1 = stepping.t0_s + (k + 1) * dt
        if stepping.scheme_id == 0:
            status, it = _newmark_step(t1, k, stepping, lin, st, ctl, wk, force, fargs)
            counters[_I_ITER] += it
            if it > counters[_I_MAXIT]:
                counters[_I_MAXIT] = it
        elif k == 0:
            status = _zhai_step(t1, 0.0, 0.0, dt, lin, st, wk, force, fargs)
        else:
            status = _zhai_step(t1, stepping.c0, stepping.c1, dt, lin, st, wk, force, fargs)
        if status == 0:
            status = _state_status(u, a, ctl.u_weight, ctl.u_max)
        if status != 0:
            counters[_I_FAIL] = k
            return status if status <= 4 else 3
        counters[_I_STEPS] += 1
        record(k + 1, t1, u, st.v, a, fargs, rargs)
    return 0
