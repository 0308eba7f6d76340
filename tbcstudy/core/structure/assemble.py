"""Assembly (COO -> scipy.sparse) and the public ``build_structure(track_bridge) -> Structure``."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from tbcstudy.core.model.parts import TrackBridge
from tbcstudy.core.structure import elements as el
from tbcstudy.core.structure.damping import rayleigh_coefficients
from tbcstudy.core.structure.mesh import Mesh, build_mesh


@dataclass(frozen=True)
class Structure:
    """The linear track-bridge system, all DOFs (free and support), SI units.

    K, M, C : csr (n_dof, n_dof); free, support : DOF index arrays (support = prescribed ground DOFs);
    node_xyz : (n_nodes, 3) m; mesh : the :class:`Mesh` (parts, lines for moving points, midspan points);
    rayleigh : (a0, a1, f_i_hz, f_j_hz) of eq. (7); info : sizes and timings.
    """

    K: sp.csr_matrix
    M: sp.csr_matrix
    C: sp.csr_matrix
    free: np.ndarray
    support: np.ndarray
    node_xyz: np.ndarray
    mesh: Mesh
    rayleigh: tuple
    info: dict = field(default_factory=dict)

    @property
    def n_dof(self) -> int:
        return self.K.shape[0]

    def sub(self, A, rows="f", cols="f"):
        """Partition of a full matrix: rows/cols 'f' (free) or 's' (support)."""
        r = self.free if rows == "f" else self.support
        c = self.free if cols == "f" else self.support
        return A[r][:, c]


def _coo(blocks, dofs, n):
    """Sum element matrices (n_el, m, m) with DOF maps (n_el, m) into a csr (n, n)."""
    m = dofs.shape[1]
    rows = np.repeat(dofs, m, axis=1).ravel()
    cols = np.tile(dofs, (1, m)).ravel()
    return sp.coo_matrix((blocks.ravel(), (rows, cols)), shape=(n, n)).tocsr()


def assemble_parts(mesh: Mesh) -> dict:
    """Sparse K, M, C of each part: keys 'K_bridge', 'M_bridge', 'K_track', 'M_track', 'C_track'."""
    n = 6 * len(mesh.node_xyz)
    out = {k: sp.csr_matrix((n, n)) for k in ("K_bridge", "M_bridge", "K_track", "M_track", "C_track",
                                              "C_bridge_links")}
    xyz = mesh.node_xyz
    for b in mesh.beams:
        a, c = xyz[b.nodes[:, 0]], xyz[b.nodes[:, 1]]
        L = np.linalg.norm(c - a, axis=1)
        lam = el.rotation(c - a, b.ref)
        kl = el.beam_stiffness_local(L, b.E, b.G, b.A, b.Iy, b.Iz, b.J)
        ml = el.beam_mass_local(L, b.m, b.mJ)
        dofs = np.concatenate([6 * b.nodes[:, :1] + np.arange(6), 6 * b.nodes[:, 1:] + np.arange(6)], axis=1)
        out[f"K_{b.part}"] = out[f"K_{b.part}"] + _coo(el.to_global(kl, lam), dofs, n)
        out[f"M_{b.part}"] = out[f"M_{b.part}"] + _coo(el.to_global(ml, lam), dofs, n)
    for lk in mesh.links:
        dofs = np.concatenate([lk.dofs_a, lk.dofs_b], axis=1)
        out[f"K_{lk.part}"] = out[f"K_{lk.part}"] + _coo(el.link_matrices(lk.Pa, lk.Pb, lk.k6), dofs, n)
        if np.any(lk.c6):
            key = "C_track" if lk.part == "track" else "C_bridge_links"
            out[key] = out[key] + _coo(el.link_matrices(lk.Pa, lk.Pb, lk.c6), dofs, n)
    return out


def _first_frequency_hz(K, M, free) -> float:
    Kf, Mf = K[free][:, free].tocsc(), M[free][:, free].tocsc()
    # a fixed starting vector: ARPACK's random one moves the frequency (and so the Rayleigh damping and every
    # result) in the 14th digit from call to call
    vals = spla.eigsh(Kf, k=1, M=Mf, sigma=0.0, which="LM", return_eigenvectors=False, v0=np.ones(Kf.shape[0]))
    return float(np.sqrt(max(vals[0], 0.0)) / (2.0 * np.pi))


def build_structure(tb: TrackBridge, *, rigid_bearings: bool = False) -> Structure:
    """Assemble the track-bridge system ``tb`` (``build_model(scenario).structure``; see
    :mod:`tbcstudy.core.structure.mesh` for the model).

    Damping: Rayleigh (eq. 7) on the bridge with omega_i = the first natural frequency of this model and
    omega_j = 2 pi bridge.rayleigh_upper_hz, plus the track's discrete fastener and CA-mortar dampers.
    Results are cached per (tb, rigid_bearings): the object is immutable, and ``tb`` holds only what defines
    the structure (a new speed or earthquake reuses it; the train only through the approach length).
    """
    if not isinstance(tb, TrackBridge):
        raise TypeError(f"build_structure takes a TrackBridge (build_model(scenario).structure), got "
                        f"{type(tb).__name__}")
    key = (tb, bool(rigid_bearings))
    hit = _CACHE.get(key)
    if hit is None:
        hit = _build(tb, rigid_bearings)
        if len(_CACHE) >= 8:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = hit
    return hit


_CACHE: dict = {}


def _build(tb: TrackBridge, rigid_bearings):
    t0 = time.perf_counter()
    mesh = build_mesh(tb, rigid_bearings=rigid_bearings)
    parts = assemble_parts(mesh)
    K = (parts["K_bridge"] + parts["K_track"]).tocsr()
    M = (parts["M_bridge"] + parts["M_track"]).tocsr()
    n = K.shape[0]
    sup_nodes = mesh.support_nodes
    support = (6 * sup_nodes[:, None] + np.arange(6)).ravel()
    mask = np.ones(n, bool)
    mask[support] = False
    free = np.nonzero(mask)[0]
    t_asm = time.perf_counter() - t0
    zeta = tb.bridge.damping_ratio
    f_i = _first_frequency_hz(K, M, free)
    f_j = tb.bridge.rayleigh_upper_hz
    a0, a1 = rayleigh_coefficients(zeta, f_i, f_j) if zeta > 0 else (0.0, 0.0)
    C = (a0 * parts["M_bridge"] + a1 * parts["K_bridge"] + parts["C_track"] + parts["C_bridge_links"]).tocsr()
    info = dict(mesh.info)
    info.update({"n_dof": n, "n_free": len(free), "n_support_dof": len(support), "n_nodes": len(mesh.node_xyz),
                 "assembly_time_s": t_asm, "first_frequency_hz": f_i,
                 "n_beam_elements": int(sum(len(b.nodes) for b in mesh.beams)),
                 "n_links": int(sum(len(lk.k6) for lk in mesh.links))})
    return Structure(K, M, C, free, support, mesh.node_xyz, mesh, (a0, a1, f_i, f_j), info)
