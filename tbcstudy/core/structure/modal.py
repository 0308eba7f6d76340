"""The reduced (modal) track-bridge model used by the coupled solver and the moving-load analysis (both step it with
``tbcstudy.core.integrate``; the moving-load force model is ``tbcstudy.core.structure.moving_load``).

Why modal: a full sparse solve of the ~10^4-DOF track-bridge FE model every 1e-4 s step costs milliseconds;
the modal model costs O(n_modes) per step plus O(n_points * 12 * n_modes) for the moving contact points.

Contents (all arrays, SI units; unit modal masses, ``Phi^T M Phi = I``):

* ``omega`` (nm,) rad/s and ``zeta`` (nm,): modes with ``f <= cutoff_hz`` (:data:`DEFAULT_CUTOFF_HZ`); the
  modal damping is the diagonal of ``Phi^T C Phi`` (Rayleigh eq. 7 on the bridge, discrete track dampers);
  the largest neglected off-diagonal ratio |c_ij| / sqrt(c_ii c_jj) is stored in
  ``info["damping_offdiag_max"]`` (sec44: 0.14 among the modes below 10 Hz, 0.41 between a 14 and an 18 Hz
  mode, from the track dampers); ``c_modal`` keeps the full matrix for a solver that wants it (a constant
  nm x nm effective matrix, about 7 000 multiply-adds per step for 86 modes).
* ``line_phi``: per line (left rail, right rail; or the deck) the 12 element DOF rows of ``Phi`` per element,
  (n_elem, 12, nm), so that a mode shape is evaluated at any x by the element's shape functions.
* ``gamma`` (nm, 3): ``Phi^T (M R + M_fs T)``, the modal participation of the three uniform ground-motion components
  (longitudinal, lateral, vertical): modal force ``-gamma @ a_g`` (eq. 27 projected).
* ``mid_rows`` (n_span, 2, nm): lateral and vertical girder-axis displacement at each span's midpoint.

The moving-point operators (:func:`interpolate` / :func:`scatter` and their numba kernels) return, for a point
on rail r at x, ``[lateral, vertical, roll]`` of the running point (the rail axis, raised by ``z_offset`` if
given; with ``track.model = "none"`` the deck point at y = +/- gauge/2); ``scatter`` applies
``[F_lateral, F_vertical, M_roll]`` there and is the exact transpose of ``interpolate`` (virtual work).

Cut-off. Local rail and slab modes of the CRTS II track on its fasteners and mortar form dense bands above
about 110 Hz (rail roll), 139 Hz (rail lateral on the fasteners) and 170 Hz (rail/slab vertical); below
``DEFAULT_CUTOFF_HZ`` = 80 Hz there are only girder/pier modes (with the track riding on them). The local
quasi-static rail deflection lost by the truncation is restored by :func:`residual_flexibility`
(static correction, "modal acceleration" method): ``u = Phi q + G_res F`` with
``G_res = N^T (K^-1 - Phi Omega^-2 Phi^T) N`` at the contact points. It neglects the rail's own inertia above
the cut-off (about 60 kg/m against a 1200 kg half wheelset) and the residual coupling between points more
than one fastener bay apart (4 % of the self term at the 2.5 m bogie wheelbase).

Recipe for the coupled solver (relative motion, eq. 27; forces are those the wheels apply to the rails)::

    st = build_structure(s); m = modal_model(st); args = kernel_args(m)
    coef = newmark_coefficients(m.omega, m.zeta, dt)
    tab = residual_wheelset_table(m, residual_flexibility(st, m), z_offset=head)   # once, optional
    per step / iteration:
        interpolate2_kernel(*args, x, rail, zoff, q, qd, u, ud)      # rail motion at the contacts (n, 3)
        u_wheelset += tab(x) @ F_wheelset                             # residual_wheelset_kernel (6 x 6 each)
        u_abs = u + (x_g lateral, x_g vertical, 0)                    # coupling.absolute_point_motion
        scatter_kernel(*args, x, rail, zoff, F, f); f -= gamma @ a_g
        newmark_step(coef, f, q, qd, qdd)                             # O(n_modes)

``interpolate`` of ``qd`` is the material velocity of the rail; the convective part ``v du/dx`` of the
velocity under a moving wheel is left to the solver (finite difference of ``interpolate`` in x).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba as nb
import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from tbcstudy.core.structure import elements as el
from tbcstudy.core.structure.coupling import (
    _point_weights,
    interpolate2_kernel,
    interpolate_kernel,
    points,
    scatter_kernel,
)
from tbcstudy.core.structure.mesh import PART_CODE
from tbcstudy.core.structure.support import inertia_influence

DEFAULT_CUTOFF_HZ = 80.0


@dataclass(frozen=True)
class ModalModel:
    omega: np.ndarray
    zeta: np.ndarray
    line_x0: tuple            # per line (n_elem,)
    line_len: tuple
    line_phi: tuple           # per line (n_elem, 12, nm)
    line_ey: np.ndarray       # (n_lines, 2) offsets of the left/right running point
    line_ez: np.ndarray
    rail_line: tuple          # rail index (0 left, 1 right) -> line index
    gamma: np.ndarray         # (nm, 3)
    mid_rows: np.ndarray      # (n_span, 2, nm)
    cutoff_hz: float
    info: dict = field(default_factory=dict)
    c_modal: np.ndarray | None = None     # (nm, nm) full Phi^T C Phi (the diagonal is 2 zeta omega)

    @property
    def n_modes(self) -> int:
        return len(self.omega)

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)


def eigen(structure, n: int | None = None, *, cutoff_hz: float | None = None, n_max: int = 400):
    """Lowest modes of the free-DOF system: (omega (k,), Phi_free (n_free, k)), mass-normalised.

    Either ``n`` modes or all modes with f <= cutoff_hz. With a track, the rail and slab DOFs are condensed
    statically onto the girder and pier DOFs (Guyan; the track's own modes are all above ~100 Hz) and the
    modes are Rayleigh-Ritz modes of that basis: against a full shift-invert Lanczos solve of the sec44 model
    (13 806 DOFs, 86 modes below 80 Hz, 84 s) they agree within 0.25 % (6.5 s).
    """
    Kf = structure.sub(structure.K).tocsc()
    Mf = structure.sub(structure.M).tocsc()
    part = np.repeat(structure.mesh.node_part, 6)[structure.free]
    bmask = (part == PART_CODE["girder"]) | (part == PART_CODE["pier"])
    if not np.all(bmask):
        b, t = np.nonzero(bmask)[0], np.nonzero(~bmask)[0]
        Ktt = Kf[t][:, t].tocsc()
        lu = spla.splu(Ktt)
        Ktb = Kf[t][:, b].toarray()
        psi = np.empty_like(Ktb)
        for c0 in range(0, len(b), 64):   # SuperLU is slower per column on wide right-hand sides
            psi[:, c0:c0 + 64] = -lu.solve(np.ascontiguousarray(Ktb[:, c0:c0 + 64]))
        T = np.zeros((Kf.shape[0], len(b)))
        T[b, np.arange(len(b))] = 1.0
        T[t] = psi
        vals, Y = sla.eigh(T.T @ (Kf @ T), T.T @ (Mf @ T))
        vecs = T @ Y
    else:
        nf = Kf.shape[0]
        if nf <= 1500:
            vals, vecs = sla.eigh(Kf.toarray(), Mf.toarray())
        else:
            k = min(n if n is not None else n_max, nf - 2)
            vals, vecs = spla.eigsh(Kf, k=k, M=Mf, sigma=-1.0, which="LM", v0=np.ones(nf))   # reproducible
            order = np.argsort(vals)
            vals, vecs = vals[order], vecs[:, order]
    om = np.sqrt(np.maximum(vals, 0.0))
    keep = np.arange(len(om)) < n if n is not None else om / (2 * np.pi) <= cutoff_hz
    return om[keep], vecs[:, keep]


def _full(structure, phi_free):
    phi = np.zeros((structure.n_dof, phi_free.shape[1]))
    phi[structure.free] = phi_free
    return phi


_MODAL_CACHE: dict = {}


def modal_model(structure, *, cutoff_hz: float = DEFAULT_CUTOFF_HZ, n_modes: int | None = None) -> ModalModel:
    """The reduced model of ``structure`` (cached per structure object and cut-off)."""
    key = (id(structure), cutoff_hz, n_modes)
    hit = _MODAL_CACHE.get(key)
    if hit is not None and hit[0] is structure:
        return hit[1]
    om, phf = eigen(structure, n_modes, cutoff_hz=cutoff_hz)
    phi = _full(structure, phf)
    Cf = structure.sub(structure.C)
    cm = phf.T @ (Cf @ phf)
    diag = np.diag(cm).copy()
    zeta = diag / (2.0 * np.maximum(om, 1e-12))
    off = cm - np.diag(diag)
    denom = np.sqrt(np.outer(np.abs(diag), np.abs(diag))) + 1e-300
    offdiag_max = float(np.max(np.abs(off) / denom)) if len(om) > 1 and np.any(diag) else 0.0
    gamma = phf.T @ inertia_influence(structure)
    mesh = structure.mesh
    xs, ls, phis, eys, ezs = [], [], [], [], []
    for line in mesh.lines:
        xs.append(line.x0.copy())
        ls.append(line.length.copy())
        phis.append(np.ascontiguousarray(phi[line.dofs]))
        eys.append(line.ey)
        ezs.append(line.ez)
    rail_line = (0, 1) if len(mesh.lines) == 2 else (0, 0)
    d = mesh.deck
    e = mesh.midspan[:, 0].astype(int)
    P = el.beam_point_matrix(mesh.midspan[:, 1], d.length[e])         # (n_span, 6, 12)
    mid = np.einsum("sck,skm->scm", P[:, 1:3, :], phi[d.dofs[e]])      # lateral, vertical
    model = ModalModel(om, zeta, tuple(xs), tuple(ls), tuple(phis), np.array(eys), np.array(ezs), rail_line,
                       gamma, mid, float(cutoff_hz),
                       {"n_modes": len(om), "max_frequency_hz": float(om[-1] / (2 * np.pi)) if len(om) else 0.0,
                        "damping_offdiag_max": offdiag_max}, cm)
    _MODAL_CACHE.clear()
    _MODAL_CACHE[key] = (structure, model)
    return model


def _kernel_args(model: ModalModel):
    # padded (n_lines, width[, 12, nm]) arrays with each line's element count: the padding is never read
    n_el = np.array([len(x) for x in model.line_x0], dtype=np.int64)
    width, n_lines = int(n_el.max()), len(n_el)
    x0s = np.full((n_lines, width), np.inf)
    lns = np.ones((n_lines, width))
    phis = np.zeros((n_lines, width, 12, model.n_modes))
    for li in range(n_lines):
        x0s[li, :n_el[li]] = model.line_x0[li]
        lns[li, :n_el[li]] = model.line_len[li]
        phis[li, :n_el[li]] = model.line_phi[li]
    return (x0s, lns, n_el, phis, np.ascontiguousarray(model.line_ey, dtype=float),
            np.ascontiguousarray(model.line_ez, dtype=float), np.asarray(model.rail_line, dtype=np.int64))


_ARGS_CACHE: dict = {}


def kernel_args(model: ModalModel):
    """The line arrays in the form the numba kernels take (cached per model)."""
    hit = _ARGS_CACHE.get(id(model))
    if hit is None or hit[0] is not model:
        hit = (model, _kernel_args(model))
        _ARGS_CACHE.clear()
        _ARGS_CACHE[id(model)] = hit
    return hit[1]




def interpolate(model: ModalModel, x, rail, q, *, z_offset=0.0) -> np.ndarray:
    """[lateral, vertical, roll] (n, 3) of running points at x (m) on rail (0 left, 1 right) for modal q.

    Use with modal velocities or accelerations for point velocities/accelerations (the map is linear).
    """
    x, rail, zoff = points(x, rail, z_offset)
    out = np.zeros((x.shape[0], 3))
    interpolate_kernel(*kernel_args(model), x, rail, zoff, np.ascontiguousarray(q, dtype=float), out)
    return out


def scatter(model: ModalModel, x, rail, F, *, z_offset=0.0) -> np.ndarray:
    """Modal force (nm,) of point loads F (n, 3) = [F_lateral, F_vertical, M_roll] at the running points."""
    x, rail, zoff = points(x, rail, z_offset)
    out = np.zeros(model.n_modes)
    scatter_kernel(*kernel_args(model), x, rail, zoff, np.ascontiguousarray(F, dtype=float), out)
    return out


def point_rows(model: ModalModel, x, rail, *, z_offset=0.0) -> np.ndarray:
    """(n, 3, nm) mode-shape rows at the points: interpolation is ``rows @ q``, scatter ``rows^T F``.

    Evaluating them once per time step and reusing them in the contact iterations is the cheap option.
    """
    x, rail, zoff = points(x, rail, z_offset)
    nm = model.n_modes
    rows = np.zeros((x.shape[0], 3, nm))
    F = np.zeros((1, 3))
    col = np.zeros(nm)
    args = kernel_args(model)
    for p in range(x.shape[0]):
        for c in range(3):
            F[:] = 0.0
            F[0, c] = 1.0
            scatter_kernel(*args, x[p:p + 1], rail[p:p + 1], zoff[p:p + 1], F, col)
            rows[p, c] = col
    return rows


# ---------------------------------------------------------------------------------------------------------
# Time stepping in modal coordinates (average-acceleration Newmark, beta = 1/4, gamma = 1/2).


def newmark_coefficients(omega, zeta, dt, beta=0.25, gamma=0.5):
    """Per-mode constants (9, nm) of the Newmark update for unit modal masses:
    a0..a7 of the standard effective-stiffness form, the modal damping 2 zeta omega and 1/k_eff."""
    omega = np.asarray(omega, dtype=float)
    c = 2.0 * np.asarray(zeta, dtype=float) * omega
    a = [1.0 / (beta * dt ** 2), gamma / (beta * dt), 1.0 / (beta * dt), 1.0 / (2 * beta) - 1.0,
         gamma / beta - 1.0, dt * (gamma / (2 * beta) - 1.0), dt * (1.0 - gamma), gamma * dt]
    kinv = 1.0 / (omega ** 2 + a[0] + a[1] * c)
    return np.vstack([np.full_like(omega, ai) for ai in a] + [c, kinv])


@nb.njit(cache=True, fastmath=True)
def newmark_step(coef, f_next, q, qd, qdd):
    """Advance (q, qd, qdd) in place to the next step under the modal force f_next; O(nm)."""
    for m in range(q.shape[0]):
        a0, a1, a2, a3, a4, a5, a6, a7 = (coef[0, m], coef[1, m], coef[2, m], coef[3, m], coef[4, m],
                                          coef[5, m], coef[6, m], coef[7, m])
        c, kinv = coef[8, m], coef[9, m]
        rhs = f_next[m] + a0 * q[m] + a2 * qd[m] + a3 * qdd[m] + c * (a1 * q[m] + a4 * qd[m] + a5 * qdd[m])
        qn = rhs * kinv
        qddn = a0 * (qn - q[m]) - a2 * qd[m] - a3 * qdd[m]
        qd[m] = qd[m] + a6 * qdd[m] + a7 * qddn
        qdd[m] = qddn
        q[m] = qn


# ---------------------------------------------------------------------------------------------------------
# Static correction for the truncated modes at the rails.


def residual_flexibility(structure, model: ModalModel, *, margin_m: float = 10.0):
    """Residual (truncated-mode) static flexibility of the rails, per rail element (fastener bay).

    Returns ``G (n_elem, 2, 12, 2, 12)``: for bay e, the block of ``K^-1 - Phi Omega^-2 Phi^T`` between the 12
    DOFs of rail a's element e and rail b's element e (m/N, rad/(N m)). The residual between two running
    points in the same bay (either rail) is ``w_a G w_b^T`` with their (3, 12) point weights; points in
    different bays are treated as uncoupled (see the module docstring). Computed exactly for the bays within
    ``margin_m`` of the bridge; the approach bays, where the track on rigid ground is uniform, reuse the block
    of a reference bay in the middle of the first approach. ``None`` without a track.
    """
    mesh = structure.mesh
    if len(mesh.lines) != 2:
        return None
    lines = mesh.lines
    x0 = lines[0].x0
    ne = len(x0)
    Lb = structure.mesh.deck.x0[-1] + structure.mesh.deck.length[-1]
    near = np.nonzero((x0 + lines[0].length >= -margin_m) & (x0 <= Lb + margin_m))[0]
    ref_bay = int(np.clip(np.searchsorted(x0, 0.5 * (x0[0] - margin_m)), 2, max(2, near[0] - 3)))
    bays = np.unique(np.concatenate([near, [ref_bay]]))
    nodes = np.unique(np.concatenate([bays, bays + 1]))
    free_pos = -np.ones(structure.n_dof, dtype=np.int64)
    free_pos[structure.free] = np.arange(len(structure.free))
    Kf = structure.sub(structure.K).tocsc()
    lu = spla.splu(Kf)
    om, phf = eigen(structure, None, cutoff_hz=model.cutoff_hz)
    # columns: (rail, node, dof); the axial DOF never enters a running point's weights
    rb_, nd_, dd_ = (a.ravel() for a in np.meshgrid(np.arange(2), nodes, np.arange(1, 6), indexing="ij"))
    node_dofs = [np.concatenate([ln.dofs[:, :6], ln.dofs[-1:, 6:]]) for ln in lines]
    col_free = np.array([free_pos[node_dofs[r][n, d]] for r, n, d in zip(rb_, nd_, dd_, strict=True)])
    G = np.zeros((ne, 2, 12, 2, 12))
    bay_rows = [free_pos[lines[ra].dofs] for ra in range(2)]            # (ne, 12) free positions
    is_bay = np.zeros(ne + 1, bool)
    is_bay[bays] = True
    chunk = 64   # SuperLU's multi-RHS solve slows down per column for wide right-hand sides
    for s0 in range(0, len(col_free), chunk):
        sl = slice(s0, min(s0 + chunk, len(col_free)))
        cf = col_free[sl]
        B = np.zeros((Kf.shape[0], len(cf)))
        B[cf, np.arange(len(cf))] = 1.0
        X = lu.solve(B) - phf @ ((phf[cf] / om ** 2).T)
        for j, (rb, nd, dd) in enumerate(zip(rb_[sl], nd_[sl], dd_[sl], strict=True)):
            for e in (nd - 1, nd):
                if 0 <= e < ne and is_bay[e]:
                    kb = 6 * (nd - e) + dd
                    for ra in range(2):
                        G[e, ra, :, rb, kb] = X[bay_rows[ra][e], j]
    far = np.ones(ne, bool)
    far[near] = False
    G[far] = G[ref_bay]
    return G


@nb.njit(cache=True)
def residual_kernel(x0s, lns, n_el, eys, ezs, rail_line, G, x, rail, zoff, out):
    """out (n, 3, n, 3) residual flexibility between running points (same bay only), see
    :func:`residual_flexibility`."""
    n = x.shape[0]
    W = np.zeros((n, 3, 12))
    E = np.zeros(n, dtype=np.int64)
    w = np.zeros((3, 12))
    for p in range(n):
        li = rail_line[rail[p]]
        E[p] = _point_weights(x0s[li, :n_el[li]], lns[li, :n_el[li]], eys[li, rail[p]], ezs[li, rail[p]], x[p],
                              zoff[p], w)
        W[p] = w
    out[:] = 0.0
    for a in range(n):
        if E[a] < 0:
            continue
        for b in range(n):
            if E[b] != E[a]:
                continue
            g = G[E[a], rail[a], :, rail[b], :]
            for c in range(3):
                for d in range(3):
                    s = 0.0
                    for i in range(12):
                        if W[a, c, i] == 0.0:
                            continue
                        for k in range(12):
                            s += W[a, c, i] * g[i, k] * W[b, d, k]
                    out[a, c, b, d] = s


def residual_at_points(model: ModalModel, G, x, rail, *, z_offset=0.0) -> np.ndarray:
    """Residual flexibility matrix (n, 3, n, 3) between running points (m/N); nonzero for points in the
    same fastener bay (either rail); zeros without a track (G is None)."""
    x, rail, zoff = points(x, rail, z_offset)
    out = np.zeros((x.shape[0], 3, x.shape[0], 3))
    if G is None:
        return out
    a = kernel_args(model)
    x0s, lns, n_el, _, eys, ezs, rail_line = a
    residual_kernel(x0s, lns, n_el, eys, ezs, rail_line, G, x, rail, zoff, out)
    return out


@nb.njit(cache=True)
def step_loop(geometry, coef, x_start, rail, zoff, v, dt, n_steps, k_contact):
    """What one structural step of the coupled solver costs: per step the points advance by v dt, the rail
    displacement and velocity are interpolated at them, point forces (here a linear spring
    ``-k_contact * u``) are scattered to modal forces and the modal state is advanced. ``geometry`` is
    ``kernel_args(model)``. Returns the final q."""
    x0s, lns, n_el, phis, eys, ezs, rail_line = geometry
    nm = coef.shape[1]
    n = x_start.shape[0]
    q = np.zeros(nm)
    qd = np.zeros(nm)
    qdd = np.zeros(nm)
    f = np.zeros(nm)
    u = np.zeros((n, 3))
    ud = np.zeros((n, 3))
    F = np.zeros((n, 3))
    x = x_start.copy()
    for step in range(n_steps):
        for p in range(n):
            x[p] = x_start[p] + v * dt * (step + 1)
        interpolate2_kernel(x0s, lns, n_el, phis, eys, ezs, rail_line, x, rail, zoff, q, qd, u, ud)
        for p in range(n):
            F[p, 0] = -k_contact * u[p, 0]
            F[p, 1] = -8.0e4 - k_contact * u[p, 1]
            F[p, 2] = 0.0
        scatter_kernel(x0s, lns, n_el, phis, eys, ezs, rail_line, x, rail, zoff, F, f)
        newmark_step(coef, f, q, qd, qdd)
    return q


def residual_wheelset_table(model: ModalModel, G, *, z_offset: float = 0.0, n_xi: int = 9) -> np.ndarray:
    """Residual flexibility of a wheelset's two contact points (left and right rail at the same x), tabulated
    at ``n_xi`` points per fastener bay: (n_bay, n_xi, 6, 6) over [lat_L, vert_L, roll_L, lat_R, vert_R, roll_R].

    The solver interpolates it linearly in x with :func:`residual_wheelset_kernel` (the exact value is a
    polynomial of degree 6 in the bay coordinate; 9 points give < 1 % error, see the tests).
    """
    x0, ln = model.line_x0[0], model.line_len[0]
    ne = len(x0)
    xi = np.linspace(0.0, 1.0, n_xi)
    W = np.zeros((ne, n_xi, 2, 3, 12))
    w = np.zeros((3, 12))
    lengths = np.unique(np.round(ln, 12))
    cache = {}
    for L in lengths:        # the weights depend on the bay length only (rail lines: e_y = 0)
        arr = np.zeros((n_xi, 2, 3, 12))
        for i, s in enumerate(xi):
            for r in range(2):
                _point_weights(np.array([0.0]), np.array([L]), model.line_ey[model.rail_line[r], r],
                               model.line_ez[model.rail_line[r], r], s * L, z_offset, w)
                arr[i, r] = w
        cache[L] = arr
    for e in range(ne):
        W[e] = cache[np.round(ln[e], 12)]
    # tab[e, i, (ra, c), (rb, d)] = W[e, i, ra, c, :] G[e, ra, :, rb, :] W[e, i, rb, d, :]
    tab = np.einsum("eiack,eakbl,eibdl->eiacbd", W, G, W, optimize=True)
    return tab.reshape(ne, n_xi, 6, 6)


@nb.njit(cache=True)
def residual_wheelset_kernel(x0, ln, table, x, out):
    """out (n, 6, 6): tabulated residual flexibility of wheelsets at x (n,); zero outside the track."""
    n_xi = table.shape[1]
    ne = x0.shape[0]
    for p in range(x.shape[0]):
        for i in range(6):
            for j in range(6):
                out[p, i, j] = 0.0
        if x[p] < x0[0] or x[p] >= x0[ne - 1] + ln[ne - 1]:
            continue
        e = np.searchsorted(x0, x[p], side="right") - 1
        s = (x[p] - x0[e]) / ln[e] * (n_xi - 1)
        k = min(int(s), n_xi - 2)
        f = s - k
        for i in range(6):
            for j in range(6):
                out[p, i, j] = (1.0 - f) * table[e, k, i, j] + f * table[e, k + 1, i, j]
