"""The one time loop: scheme (data) + linear system + compiled force/record functions -> final state.

The stepping itself is compiled (:func:`tbcstudy.core.integrate.kernels.run_chunk`); this module only
prepares arrays, runs the compiled loop in chunks (so an optional ``progress`` callback can be called
between chunks) and packs the counters. See ``kernels`` for the force/record function protocol.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numba import njit

from .kernels import COUNTER_NAMES, STATUS_CODES, LinearArrays, NewtonControl, State, Stepping, Work, run_chunk
from .schemes import SCHEME_IDS, Newmark, Zhai

__all__ = ["LinearSystem", "IntegrationResult", "integrate", "initial_acceleration", "no_record"]


@dataclass(frozen=True)
class LinearSystem:
    """The constant linear part ``M a + C v + K u`` with a diagonal mass.

    m : ndarray, shape (n,), kg (or kg m^2, or 1 for mass-normalised modes); all > 0
    C, K : sparse or dense, shape (n, n)
    """

    m: np.ndarray
    C: sp.csr_matrix
    K: sp.csr_matrix

    def __post_init__(self):
        m = np.ascontiguousarray(self.m, dtype=np.float64)
        if m.ndim != 1 or not np.all(m > 0) or not np.all(np.isfinite(m)):
            raise ValueError("LinearSystem.m must be a 1-D array of positive finite masses")
        object.__setattr__(self, "m", m)
        for name in ("C", "K"):
            A = sp.csr_matrix(getattr(self, name), dtype=np.float64)
            if A.shape != (m.size, m.size):
                raise ValueError(f"LinearSystem.{name} has shape {A.shape}, expected {(m.size, m.size)}")
            A.sort_indices()
            object.__setattr__(self, name, A)

    @property
    def n(self) -> int:
        return self.m.size


@dataclass(frozen=True)
class IntegrationResult:
    u: np.ndarray
    v: np.ndarray
    a: np.ndarray
    status: str
    counters: dict = field(default_factory=dict)
    wall_time_s: float = 0.0


@njit(cache=True, _nrt=False)
def no_record(k, t, u, v, a, fargs, rargs):
    """A record function that stores nothing."""
    return None


def _csr(A: sp.csr_matrix):
    return (np.ascontiguousarray(A.indptr, dtype=np.int64), np.ascontiguousarray(A.indices, dtype=np.int64),
            np.ascontiguousarray(A.data, dtype=np.float64))


def diagonal_tail(C: sp.csr_matrix, K: sp.csr_matrix) -> int:
    """The first row from which C and K hold only their diagonal (the modal coordinates): Zhai's step takes
    those rows as vectors instead of sparse rows (``kernels._explicit_acceleration``; the same numbers)."""
    start = 0
    for A in (sp.csr_matrix(C, copy=True), sp.csr_matrix(K, copy=True)):
        A.sum_duplicates()
        A.eliminate_zeros()         # a stored zero adds nothing to the sparse row's sum either
        for i in range(A.shape[0] - 1, -1, -1):
            cols = A.indices[A.indptr[i]:A.indptr[i + 1]]
            if cols.size > 1 or (cols.size == 1 and cols[0] != i):
                start = max(start, i + 1)
                break
    return start


def initial_acceleration(system: LinearSystem, force, fargs, t0: float, u0: np.ndarray, v0: np.ndarray):
    """a0 = M^-1 (f(t0, u0, v0) - C v0 - K u0)."""
    n = system.n
    f = np.zeros(n)
    dummy = np.zeros((1, 1))
    st = force(t0, u0, v0, f, dummy, dummy, False, fargs)
    if st != 0:
        raise FloatingPointError(f"force function failed at t0 with status {st}")
    return (f - system.C @ v0 - system.K @ u0) / system.m


def integrate(scheme: Newmark | Zhai, system: LinearSystem, force, fargs: tuple, u0: np.ndarray,
              v0: np.ndarray, *, t0: float = 0.0, dt: float, n_steps: int, record=no_record,
              rargs: tuple = (), tol: float = 1e-8, force_scale: float = 1e-30, max_iter: int = 20,
              jac_mode: int = 0,
              u_max: float = 1e3, a0: np.ndarray | None = None, chunk: int = 2000, n_dense: int | None = None,
              u_weight: np.ndarray | None = None, block_size: int | None = None,
              progress: Callable[[float], None] | None = None, chunk_fn=None,
              confirm_every: int = 1) -> IntegrationResult:
    """Integrate ``M a + C v + K u = f(t, u, v)`` from t0 over ``n_steps`` steps of ``dt``.

    Parameters
    ----------
    scheme : Newmark | Zhai
    system : LinearSystem
    force, record : numba dispatchers (protocol in ``tbcstudy.core.integrate.kernels``)
    fargs, rargs : what the two functions read and write (NamedTuples or tuples of arrays), passed through
    u0, v0 : ndarray, shape (n,)
    tol, max_iter : Newton tolerance on the relative residual and iteration cap (implicit schemes)
    force_scale : N, gross force level the residual is measured against (at least; e.g. a static wheel load)
    jac_mode : 0 full Newton; 1 modified Newton (step matrix kept across steps, refreshed when slow)
    u_max, u_weight : the run is "diverged" when max |u_i| u_weight_i > u_max (weights default 1)
    progress : called with the fraction done between chunks of ``chunk`` steps
    block_size : Newmark only: factorise the dense block's step matrix by diagonal blocks of this size (default
        one block); the coupling between blocks is then resolved by the iteration
    chunk_fn : a compiled ``run_chunk`` specialised to (force, record), called as
        ``chunk_fn(k0, k1, stepping, lin, state, ctl, work, fargs, rargs)`` (e.g. ``coupled.coupled_chunk``;
        cacheable on disk); default: ``run_chunk`` with the two functions as arguments
    confirm_every : Newmark only: 1 (default) confirms every step's last Newton update by a force evaluation;
        N > 1 lets steps end on an update whose residual is predicted below the tolerance, confirming every N-th
        step (``kernels.NewtonControl``)
    n_dense : Newmark only: the Newton matrix is dense on the first ``n_dense`` DOFs (default all) and the
        constant diagonal on the rest, whose C and K must then be diagonal (see ``kernels``)

    Returns
    -------
    IntegrationResult with the final state, ``status`` ("ok", "nan", "diverged", "force_failure") and
    counters.
    """
    if dt <= 0 or not np.isfinite(dt):
        raise ValueError(f"dt = {dt!r}: must be a positive finite number of seconds")
    sid = SCHEME_IDS[scheme.name]
    n = system.n
    u = np.array(u0, dtype=np.float64, copy=True)
    v = np.array(v0, dtype=np.float64, copy=True)
    if u.shape != (n,) or v.shape != (n,):
        raise ValueError(f"u0, v0 must have shape ({n},)")
    a = initial_acceleration(system, force, fargs, t0, u, v) if a0 is None else np.array(a0, dtype=float)
    a_prev = a.copy()
    Cp, Ci, Cx = _csr(system.C)
    Kp, Ki, Kx = _csr(system.K)
    nd = n if n_dense is None else int(n_dense)
    if sid == 0:
        beta, gamma = scheme.beta, scheme.gamma
        ca, cv = 1.0 / (beta * dt * dt), gamma / (beta * dt)
        Cd, Kd = system.C[:nd, :nd].toarray(), system.K[:nd, :nd].toarray()
        S0 = np.diag(system.m[:nd] * ca) + cv * Cd + Kd
        if nd < n:
            tail = sp.csr_matrix(system.C[nd:, :] + system.K[nd:, :]).tocoo()
            head = sp.csr_matrix(system.C[:nd, nd:] + system.K[:nd, nd:])
            if np.any(tail.row + nd != tail.col) or head.nnz:
                raise ValueError("integrate: with n_dense < n the trailing DOFs must have diagonal C and K")
        Sd = (system.m[nd:] * ca + cv * system.C.diagonal()[nd:] + system.K.diagonal()[nd:]).copy()
        S_inv = np.zeros((nd, nd))
        piv = np.zeros(nd, dtype=np.int64)
    else:
        S0 = np.zeros((0, 0)) if nd < n else np.zeros((1, 1))
        Sd = np.zeros(0)
        S_inv = np.zeros((1, 1))
        piv = np.zeros(1, dtype=np.int64)
    counters = np.zeros(len(COUNTER_NAMES))
    counters[COUNTER_NAMES.index("failed_step")] = -1
    coefs = scheme.coefficients()
    w_u = np.ones(n) if u_weight is None else np.ascontiguousarray(u_weight, dtype=np.float64)
    bs = max(1, S_inv.shape[0]) if block_size is None else int(block_size)
    if sid == 0 and S_inv.shape[0] % bs:
        raise ValueError(f"integrate: block_size = {bs} does not divide the dense block ({S_inv.shape[0]} DOFs)")
    n_j = nd if sid == 0 else 1
    stepping = Stepping(sid, float(coefs[0]), float(coefs[1]), float(t0), float(dt))
    n_sparse = diagonal_tail(system.C, system.K)
    lin = LinearArrays(system.m, Cp, Ci, Cx, Kp, Ki, Kx, S0, Sd, n_sparse,
                       np.ascontiguousarray(system.C.diagonal()[n_sparse:], dtype=np.float64),
                       np.ascontiguousarray(system.K.diagonal()[n_sparse:], dtype=np.float64))
    ctl = NewtonControl(float(tol), float(force_scale), int(max_iter), int(jac_mode), bs, float(u_max), w_u,
                        int(confirm_every))
    state = State(u, v, a, a_prev)
    work = Work(S_inv, piv, np.zeros(1, dtype=np.int64), counters, np.ones(1), np.empty(n), np.zeros((n_j, n_j)),
                np.zeros((n_j, n_j)), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n),
                np.empty(n), np.empty(n), np.empty(max(nd, 1)))
    status = 0
    wall0 = time.perf_counter()
    k = 0
    while k < n_steps:
        k1 = min(n_steps, k + chunk)
        if chunk_fn is None:
            status = run_chunk(k, k1, stepping, lin, state, ctl, work, force, fargs, record, rargs)
        else:
            status = chunk_fn(k, k1, stepping, lin, state, ctl, work, fargs, rargs)
        k = k1
        if progress is not None:
            progress(k / n_steps)
        if status != 0:
            break
    wall = time.perf_counter() - wall0
    cdict = {name: float(counters[i]) for i, name in enumerate(COUNTER_NAMES)}
    steps = max(cdict["steps"], 1.0)
    cdict["iterations_per_step"] = cdict["iterations"] / steps
    return IntegrationResult(u=u, v=v, a=a, status=STATUS_CODES[int(status)], counters=cdict,
                             wall_time_s=wall)
