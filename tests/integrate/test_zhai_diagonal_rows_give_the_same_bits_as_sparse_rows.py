"""Zhai's step takes the trailing rows of C and K that hold only their diagonal (the modal coordinates) as
vectors instead of sparse rows (``kernels._explicit_acceleration``). That is an implementation choice, so it
must give the same bits as the sparse rows: the same system integrates to the same state when every row is
taken as a sparse row."""

import numpy as np
import scipy.sparse as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from tbcstudy.core.integrate import LinearSystem, Zhai, integrate, loop
from tbcstudy.core.integrate.loop import diagonal_tail


@njit
def _cubic_spring_on_first_dof(t, u, v, f, Ju, Jv, want_jac, fargs):
    # a nonlinear force on the coupled head and a harmonic load on every DOF, so all rows move
    for i in range(u.shape[0]):
        f[i] = np.sin((i + 1) * 3.0 * t)
    f[0] -= 4.0e3 * u[0] ** 3
    return 0


def _system() -> LinearSystem:
    # DOFs 0-2 coupled (a chain of springs and dampers), 3-5 diagonal (mode-like)
    k = np.array([[200.0, -80.0, 0.0], [-80.0, 260.0, -90.0], [0.0, -90.0, 150.0]])
    K = sp.csr_matrix(sp.block_diag([k, np.diag([50.0, 400.0, 900.0])]))
    C = sp.csr_matrix(sp.block_diag([0.01 * k, np.diag([0.2, 0.5, 0.9])]))
    return LinearSystem(np.array([1.0, 2.0, 1.5, 1.0, 1.0, 1.0]), C, K)


def _run(system):
    u0 = np.array([1e-2, -2e-2, 5e-3, 1e-3, -2e-3, 3e-3])
    return integrate(Zhai(), system, _cubic_spring_on_first_dof, (np.zeros(1),), u0, np.zeros(6), dt=1e-3,
                     n_steps=2000)


def test_diagonal_rows_as_vectors_give_the_same_state_as_sparse_rows(monkeypatch):
    system = _system()
    assert diagonal_tail(system.C, system.K) == 3        # the block's stored zeros do not count
    vectors = _run(system)
    asked = []
    monkeypatch.setattr(loop, "diagonal_tail", lambda C, K: asked.append(1) or C.shape[0])   # all rows sparse
    sparse = _run(system)
    assert asked                                          # the loop took its rows from the patched function
    assert vectors.status == sparse.status == "ok"
    np.testing.assert_array_equal(vectors.u, sparse.u)
    np.testing.assert_array_equal(vectors.v, sparse.v)
    np.testing.assert_array_equal(vectors.a, sparse.a)
    assert np.abs(vectors.u[3:]).max() > 1e-4             # the diagonal rows did move


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 12), st.data())
def test_diagonal_tail_starts_after_the_last_row_with_an_off_diagonal_entry(n, data):
    dense = []
    for _ in range(2):
        mask = np.array(data.draw(st.lists(st.booleans(), min_size=n * n, max_size=n * n))).reshape(n, n)
        dense.append(np.where(mask, 1.0, 0.0) + np.eye(n))
    tail = diagonal_tail(sp.csr_matrix(dense[0]), sp.csr_matrix(dense[1]))
    off = [np.any(np.abs(m - np.diag(np.diag(m))) > 0, axis=1) for m in dense]
    rows_with_off = np.flatnonzero(off[0] | off[1])
    assert tail == (rows_with_off.max() + 1 if rows_with_off.size else 0)
