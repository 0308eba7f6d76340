"""Compiled lateral bump stops of the secondary suspension (``tbcstudy.core.vehicle.bump_stops``).

Called from ``coupled_force`` once per force evaluation: for every stop the relative lateral displacement car
body - bogie ``d = c . u[dofs]``, the progressive law ``F(d)`` of ``tbcstudy.core.vehicle.bump_stop_law`` and
the generalised forces ``f[dofs] -= c F(d)``; for Newton the stiffness ``-c c^T F'(d)`` is added to the
dense vehicle block ``Ju`` (every stop's DOFs are those of one car, so the term stays inside the block-diagonal
Newton matrix).
"""

from __future__ import annotations

import math

from numba import njit

# columns of prm (tbcstudy.core.vehicle.STOP_*)
_ON, _CLEARANCE, _DEFLECTION_REF, _FORCE_REF, _EXPONENT = range(5)


@njit(cache=True, _nrt=False)
def bump_stop_forces(u, f, dofs, coef, prm, out):
    """Add the stops' generalised forces to f (n,).

    dofs, coef : (n_stops, n_terms) int64 / float; prm : (n_stops, 5); out : (n_stops, 3) receives, per stop,
    the relative displacement d (m), the stop force F (N; on the car body -F laterally) and dF/dd (N/m) of this
    evaluation, which :func:`bump_stop_jacobian` reads.
    """
    for s in range(dofs.shape[0]):
        d = 0.0
        for j in range(dofs.shape[1]):
            d += coef[s, j] * u[dofs[s, j]]
        out[s, 0] = d
        out[s, 1] = 0.0
        out[s, 2] = 0.0
        if prm[s, _ON] == 0.0:
            continue
        delta = abs(d) - prm[s, _CLEARANCE]
        if delta <= 0.0:
            continue
        n = prm[s, _EXPONENT]
        force = prm[s, _FORCE_REF] * (delta / prm[s, _DEFLECTION_REF]) ** n
        out[s, 2] = n * force / delta
        force = math.copysign(force, d)
        out[s, 1] = force
        for j in range(dofs.shape[1]):
            f[dofs[s, j]] -= coef[s, j] * force


@njit(cache=True, _nrt=False)
def bump_stop_jacobian(Ju, dofs, coef, out):
    """Add d(stop forces)/du = -c c^T F'(d) of the last :func:`bump_stop_forces` call to Ju (n_dense, n_dense)."""
    for s in range(dofs.shape[0]):
        slope = out[s, 2]
        if slope == 0.0:
            continue
        for a in range(dofs.shape[1]):
            ca = coef[s, a] * slope
            if ca == 0.0:
                continue
            for b in range(dofs.shape[1]):
                Ju[dofs[s, a], dofs[s, b]] -= ca * coef[s, b]
