"""Uniform earthquake support excitation, seed eq. (26)-(27).

Partition the DOFs into free ("s" in the seed's notation, here ``free``) and support DOFs (pier bases and the
rigid ground under the approach track, ``support``). With all supports moving together by the ground
displacement ``x_g = (x, y, z)`` (no rotation), the quasi-static part of the free DOFs is ``R x_g`` with the
influence matrix ``R = -K_ff^-1 K_fs T`` (T: (n_support, 3) rigid translation of the support DOFs); for a
structure with uniform supports R is the rigid-body translation. The relative motion ``u_r = u - R x_g``
obeys ``M u_r'' + C u_r' + K u_r = -(M R + M_fs T) x_g''`` (eq. 27; the damping term ``-C R x_g'`` is dropped as in the
seed; it vanishes for the stiffness part of Rayleigh damping since K R = 0 and is small otherwise).
Absolute motion (for the contact): ``u = u_r + R x_g``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla


def _unit_translation(dofs) -> np.ndarray:
    """(n, 3): motion of the DOFs (6 per node, translations first) per unit translation in x, y, z."""
    local = np.asarray(dofs) % 6
    T = np.zeros((len(local), 3))
    for c in range(3):
        T[local == c, c] = 1.0
    return T


def support_translation(structure) -> np.ndarray:
    """T (n_support, 3): support DOF motion per unit ground translation in x, y, z."""
    return _unit_translation(structure.support)


def influence_matrix(structure) -> np.ndarray:
    """R = -K_ff^-1 K_fs T, shape (n_free, 3)."""
    Kff = structure.sub(structure.K).tocsc()
    Kfs = structure.sub(structure.K, "f", "s")
    rhs = -(Kfs @ support_translation(structure))
    return np.asarray(spla.splu(Kff).solve(np.ascontiguousarray(rhs)))


def rigid_translation(structure) -> np.ndarray:
    """(n_free, 3) rigid-body translation of the free DOFs (rotations zero)."""
    return _unit_translation(structure.free)


def rigid_body_error(structure) -> float:
    """max |R - rigid translation|: zero (to round-off) when a uniform ground motion deforms nothing."""
    return float(np.max(np.abs(influence_matrix(structure) - rigid_translation(structure))))


def inertia_influence(structure, R=None) -> np.ndarray:
    """(M_ff R + M_fs T), shape (n_free, 3): the inertia load per unit ground acceleration. The consistent
    mass couples the pier base (support) DOFs to the free ones, so M_fs T is kept (eq. 27 writes M R, which is
    the same for lumped support masses)."""
    R = influence_matrix(structure) if R is None else R
    return structure.sub(structure.M) @ R + structure.sub(structure.M, "f", "s") @ support_translation(structure)


def effective_load(structure, ground_acceleration, R=None) -> np.ndarray:
    """-(M_ff R + M_fs T) a_g: (n_free,) or (n_time, n_free) for a_g (3,) or (n_time, 3) in m/s2."""
    return -(np.asarray(ground_acceleration) @ inertia_influence(structure, R).T)


def absolute_motion(relative, ground, R):
    """u = u_r + R x_g for free-DOF vectors: relative (..., n_free), ground (..., 3)."""
    return relative + np.asarray(ground) @ R.T
