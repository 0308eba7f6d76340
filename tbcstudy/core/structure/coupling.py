"""Moving points on the rails (or the deck): interpolation of motion and scatter of point forces.

A running point is (x, rail, z_offset): rail 0 = left (y = +gauge/2), 1 = right; with the CRTS II track it lies
on that rail's beam axis (raised by z_offset, e.g. ``rail_head_above_axis_m``), with ``track.model = "none"``
on the girder deck at y = +/- gauge/2. Its motion ``[lateral, vertical, roll]`` is ``w (3, 12)`` times the
12 DOFs of the element that contains x, with the beam's cubic Hermite (bending) and linear (torsion) shape
functions and the rigid offset ``lateral = v - h theta_x``, ``vertical = w + e_y theta_x``. Forces
``[F_lateral, F_vertical, M_roll]`` are scattered with ``w^T`` (virtual work), so scatter is the exact
transpose of interpolation, for the FE DOFs (:func:`fe_point_matrix`) and the modal coordinates
(:mod:`tbcstudy.core.structure.modal`). Points outside the line (beyond the modelled track) have zero motion.

Absolute motion for the contact under an earthquake: ``u_abs = u_rel + (x_g_lateral, x_g_vertical, 0)``
because the influence matrix is the rigid-body translation (see :mod:`tbcstudy.core.structure.support`).
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, _nrt=False)
def _point_weights(x0, ln, ey, ez, x, zoff, w):
    """Element index of x on a line (or -1 outside) and the (3, 12) weights w of [lateral, vertical, roll]."""
    n = x0.shape[0]
    if x < x0[0] or x > x0[n - 1] + ln[n - 1]:
        return -1
    e = np.searchsorted(x0, x, side="right") - 1
    if e < 0:
        e = 0
    L = ln[e]
    xi = (x - x0[e]) / L
    if xi > 1.0:
        xi = 1.0
    N1 = 1 - 3 * xi ** 2 + 2 * xi ** 3
    N2 = L * (xi - 2 * xi ** 2 + xi ** 3)
    N3 = 3 * xi ** 2 - 2 * xi ** 3
    N4 = L * (-xi ** 2 + xi ** 3)
    for c in range(3):
        for k in range(12):
            w[c, k] = 0.0
    h = ez + zoff
    # lateral = v - h * theta_x ; vertical = w + ey * theta_x ; roll = theta_x
    w[0, 1], w[0, 5], w[0, 7], w[0, 11] = N1, N2, N3, N4
    w[0, 3], w[0, 9] = -h * (1 - xi), -h * xi
    w[1, 2], w[1, 4], w[1, 8], w[1, 10] = N1, -N2, N3, -N4
    w[1, 3], w[1, 9] = ey * (1 - xi), ey * xi
    w[2, 3], w[2, 9] = 1 - xi, xi
    return e


# The kernels take the lines as padded arrays (``modal.kernel_args``: x0s, lns (n_lines, width), n_el (n_lines,),
# phis (n_lines, width, 12, nm)), not typed lists, so that the moving-load step can run without numba's
# reference counting (tbcstudy.core.integrate.coupled, "No reference counting"); they allocate their (3, 12)
# weights, so they keep the runtime explicitly.
@nb.njit(cache=True, fastmath=True, _nrt=True)
def interpolate_kernel(x0s, lns, n_el, phis, eys, ezs, rail_line, x, rail, zoff, q, out):
    """out (n, 3) = [lateral, vertical, roll] at the points for modal coordinates q (nm,)."""
    w = np.zeros((3, 12))
    nm = q.shape[0]
    for p in range(x.shape[0]):
        li = rail_line[rail[p]]
        e = _point_weights(x0s[li, :n_el[li]], lns[li, :n_el[li]], eys[li, rail[p]], ezs[li, rail[p]], x[p], zoff[p], w)
        for c in range(3):
            out[p, c] = 0.0
        if e < 0:
            continue
        ph = phis[li]
        for k in range(12):
            if w[0, k] == 0.0 and w[1, k] == 0.0 and w[2, k] == 0.0:
                continue
            s = 0.0
            for m in range(nm):
                s += ph[e, k, m] * q[m]
            for c in range(3):
                out[p, c] += w[c, k] * s


@nb.njit(cache=True, fastmath=True, _nrt=True)
def scatter_kernel(x0s, lns, n_el, phis, eys, ezs, rail_line, x, rail, zoff, F, out):
    """out (nm,) = modal forces of point loads F (n, 3) = [F_lateral, F_vertical, M_roll] (N, N m)."""
    w = np.zeros((3, 12))
    nm = out.shape[0]
    for m in range(nm):
        out[m] = 0.0
    for p in range(x.shape[0]):
        li = rail_line[rail[p]]
        e = _point_weights(x0s[li, :n_el[li]], lns[li, :n_el[li]], eys[li, rail[p]], ezs[li, rail[p]], x[p], zoff[p], w)
        if e < 0:
            continue
        ph = phis[li]
        for k in range(12):
            g = w[0, k] * F[p, 0] + w[1, k] * F[p, 1] + w[2, k] * F[p, 2]
            if g == 0.0:
                continue
            for m in range(nm):
                out[m] += g * ph[e, k, m]


@nb.njit(cache=True, fastmath=True, _nrt=True)
def interpolate2_kernel(x0s, lns, n_el, phis, eys, ezs, rail_line, x, rail, zoff, q, qd, out, out_d):
    """Displacement and velocity in one pass (each mode-shape row is read once): out, out_d (n, 3)."""
    w = np.zeros((3, 12))
    nm = q.shape[0]
    for p in range(x.shape[0]):
        li = rail_line[rail[p]]
        e = _point_weights(x0s[li, :n_el[li]], lns[li, :n_el[li]], eys[li, rail[p]], ezs[li, rail[p]], x[p], zoff[p], w)
        for c in range(3):
            out[p, c] = 0.0
            out_d[p, c] = 0.0
        if e < 0:
            continue
        ph = phis[li]
        for k in range(12):
            if w[0, k] == 0.0 and w[1, k] == 0.0 and w[2, k] == 0.0:
                continue
            s = 0.0
            sd = 0.0
            for m in range(nm):
                s += ph[e, k, m] * q[m]
                sd += ph[e, k, m] * qd[m]
            for c in range(3):
                out[p, c] += w[c, k] * s
                out_d[p, c] += w[c, k] * sd


def fe_point_matrix(structure, x, rail, *, z_offset=0.0):
    """The same interpolation on the full FE DOFs: sparse (3 n, n_dof) with rows [lat, vert, roll] per point."""
    import scipy.sparse as sp

    x, rail, zoff = points(x, rail, z_offset)
    mesh = structure.mesh
    rail_line = (0, 1) if len(mesh.lines) == 2 else (0, 0)
    rows, cols, vals = [], [], []
    w = np.zeros((3, 12))
    for p in range(x.shape[0]):
        line = mesh.lines[rail_line[rail[p]]]
        e = _point_weights(line.x0, line.length, line.ey[rail[p]], line.ez[rail[p]], x[p], zoff[p], w)
        if e < 0:
            continue
        for c in range(3):
            nz = np.nonzero(w[c])[0]
            rows.extend([3 * p + c] * len(nz))
            cols.extend(line.dofs[e, nz])
            vals.extend(w[c, nz])
    return sp.csr_matrix((vals, (rows, cols)), shape=(3 * x.shape[0], structure.n_dof))




def points(x, rail, z_offset=0.0):
    """Normalised point arrays (x float, rail int64, z_offset float), broadcast to x's shape."""
    x = np.atleast_1d(np.asarray(x, dtype=float))
    rail = np.broadcast_to(np.asarray(rail, dtype=np.int64), x.shape).copy()
    zoff = np.broadcast_to(np.asarray(z_offset, dtype=float), x.shape).copy()
    return x, rail, zoff


def absolute_point_motion(relative, ground):
    """Absolute [lateral, vertical, roll] (n, 3) of running points from the relative motion (n, 3) and the
    ground displacement (or velocity, acceleration) ``ground`` (3,) = (longitudinal, lateral, vertical)."""
    out = np.array(relative, dtype=float, copy=True)
    out[..., 0] += ground[1]
    out[..., 1] += ground[2]
    return out
