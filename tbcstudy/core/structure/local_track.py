"""Local track dynamics under a wheel: the rail on its discrete fasteners, slab and mortar, above the modal cut-off.

Why. The modal model of :mod:`tbcstudy.core.structure.modal` condenses the rails and the slab onto the girder and
pier DOFs (Guyan) and keeps the modes below 80 Hz. A wheel on it sees the girder and the track riding rigidly on
it: the track's own flexibility (the rail bending between and over the fasteners, the pads, the slab on its
mortar, about 1e8 N/m vertically) and the rail's local mass are lost, the wheel runs on an effectively rigid
rail and the P2 resonance moves from about 45 Hz to about 70 Hz.

Method: Craig-Bampton substructuring of the track-bridge system. The girder and pier DOFs are the interface;
the track DOFs (rails and slab) are ``u_t = Psi u_b + u_t^fixed``: the static constraint modes ``Psi`` (the
Guyan part, kept in the modal model) plus the track's *fixed-interface* motion, i.e. the motion of the track on
a clamped girder (or on the rigid ground of the approaches). At zero frequency the split is exact (the point
flexibility is ``Psi^T K_red^-1 Psi + (K_tt^-1)_point``, the Schur-complement identity); at higher frequencies
it neglects the girder's mass coupling to the fixed-interface track motion, a few per cent because the girder
is 500 times heavier per metre than the rail (measured: tests/structure/test_track_receptance.py).

The fixed-interface motion at the wheel is represented by its point receptance: for each direction
(lateral, vertical at the rail head) a sum of real modes with positive residues,

    H_loc(omega, xi) = sum_k phi_k(xi)^2 / (omega_k^2 - omega^2 + 2 i zeta_k omega_k omega),

fitted to the receptance of a window of the FE track (rails, fasteners, slab and mortar of
``tbcstudy.core.structure.mesh``, +/- ``half_window_m`` around the point, the girder clamped) at positions xi in
the fastener bay (0 = over a fastener, 0.5 = mid-bay). Such a sum is the receptance of a set of unit-mass
oscillators driven by the wheel force through ``phi_k(xi)``, and the rail displacement under the wheel is
``sum_k phi_k(xi) eta_k``: passive by construction (positive residues, positive damping), and the force and the
displacement use the same ``phi`` (virtual work), so the coupled solver integrates each wheel's ``eta`` as a few
more diagonal DOFs beside the girder modes. ``phi`` follows the wheel through the bay (parametric excitation
by the discrete supports). Poles (omega_k, zeta_k) are fitted by variable projection (residues by non-negative
least squares inside); the library stores the poles fitted to the default CRTS II track
(``tbcstudy/params/track.toml``, ``local_*``), and :func:`local_track_model` refits them only when the residues
alone do not reach the tolerance for a changed track.

Neglected (and measured by the tests): the vertical-lateral cross receptance at one rail head (3-9 % of the
direct term below 150 Hz), the coupling between wheels through the rail (4 % of the static self term at the
2.5 m bogie wheelbase) and between the two rails of a wheelset through the slab.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse.linalg as spla
from scipy.optimize import least_squares, nnls

from tbcstudy.core.constants import DIRECTIONS
from tbcstudy.core.structure.coupling import fe_point_matrix
from tbcstudy.core.structure.mesh import PART_CODE
from tbcstudy.core.structure.modal import point_rows

__all__ = ["LocalTrack", "fixed_interface_receptance", "fit_local_modes", "local_track_model", "coupled_receptance",
           "modal_receptance", "DIRECTIONS", "FIT_BAND_HZ", "TOLERANCE"]

FIT_BAND_HZ = 500.0          # receptance fitted on 0..500 Hz (above, a finite window's reflections dominate)
ZETA_RANGE = (0.05, 1.5)     # fitted damping ratios stay in this range: no lightly damped spurious local mode
FIT_STEP_HZ = 5.0
XI_HALF = np.linspace(0.0, 0.5, 6)     # positions in the bay computed (the bay is symmetric about mid-bay)
# fit tolerances on the relative magnitude error, (up to 200 Hz, 200..500 Hz): below the acceptance
# (5 %, 15 % for the coupled model against the full FE) by the Craig-Bampton split's own error
TOLERANCE = {"lateral": (0.04, 0.10), "vertical": (0.02, 0.04)}


@dataclass(frozen=True)
class LocalTrack:
    """Fixed-interface track receptance under one wheel as real modes (module docstring).

    omega, zeta : (n_l,) rad/s, 1; direction : (n_l,) int, 0 lateral, 1 vertical (force and displacement at the
    rail head); shape : (n_xi, n_l) ``phi_k(xi)`` (sqrt(m/N) per unit modal mass) on ``xi = j / (n_xi - 1)``
    through a fastener bay, periodic (``shape[0] == shape[-1]``); bay_m : fastener spacing; x0_m : x of a
    fastener (xi = 0); info : fit errors and provenance.
    """

    omega: np.ndarray
    zeta: np.ndarray
    direction: np.ndarray
    shape: np.ndarray
    bay_m: float
    x0_m: float
    info: dict = field(default_factory=dict, compare=False)

    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    def shapes_at(self, xi) -> np.ndarray:
        """phi_k at positions xi (n,) in the bay (any real: taken modulo 1), (n, n_l); linear interpolation."""
        xi = np.mod(np.atleast_1d(np.asarray(xi, dtype=float)), 1.0)
        grid = np.linspace(0.0, 1.0, self.shape.shape[0])
        return np.stack([np.interp(xi, grid, self.shape[:, k]) for k in range(self.n_modes)], axis=-1)

    def receptance(self, freqs_hz, xi) -> np.ndarray:
        """Point receptance (n_f, n_xi, 2) m/N, [lateral, vertical], of the local model."""
        w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)
        phi = self.shapes_at(xi)                                         # (n_xi, n_l)
        b = 1.0 / (self.omega ** 2 - w[:, None] ** 2 + 2j * self.zeta * self.omega * w[:, None])   # (n_f, n_l)
        out = np.zeros((w.size, phi.shape[0], 2), dtype=complex)
        for d in range(2):
            sel = self.direction == d
            out[:, :, d] = b[:, sel] @ (phi[:, sel] ** 2).T
        return out


def _track_dofs(structure) -> np.ndarray:
    part = np.repeat(structure.mesh.node_part, 6)
    return np.isin(part, [PART_CODE["rail_left"], PART_CODE["rail_right"], PART_CODE["slab"]])


def fixed_interface_receptance(structure, x_ref_m: float, xi, freqs_hz, *, head_offset_m: float,
                               half_window_m: float = 25.0, rail: int = 0, clamp_girder: bool = True) -> np.ndarray:
    """Rail-head point receptance (n_f, n_xi, 2) m/N [lateral, vertical] at ``x_ref_m + xi * bay``.

    clamp_girder True: the fixed-interface track (rails and slab within +/- half_window_m, everything else
    clamped; the module docstring's ``u_t^fixed``). False: the full, uncondensed FE model (all free DOFs), the
    reference of the verification tests.
    """
    bay = structure.mesh.info["fastener_spacing_m"]
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    pts = x_ref_m + xi * bay
    if clamp_girder:
        xnode = np.repeat(structure.node_xyz[:, 0], 6)
        free = np.zeros(structure.n_dof, dtype=bool)
        free[structure.free] = True
        dofs = np.nonzero(free & _track_dofs(structure) & (np.abs(xnode - x_ref_m) <= half_window_m))[0]
    else:
        dofs = structure.free
    K = structure.K[dofs][:, dofs].tocsc()
    M = structure.M[dofs][:, dofs].tocsc()
    C = structure.C[dofs][:, dofs].tocsc()
    P = fe_point_matrix(structure, pts, rail, z_offset=head_offset_m)[:, dofs]    # rows (point, lat/vert/roll)
    rows = np.sort(np.concatenate([np.arange(0, 3 * pts.size, 3), np.arange(1, 3 * pts.size, 3)]))
    P = P[rows]
    PT = np.asarray(P.T.todense(), dtype=complex)
    out = np.zeros((np.size(freqs_hz), pts.size, 2), dtype=complex)
    for i, f in enumerate(np.atleast_1d(freqs_hz)):
        w = 2.0 * np.pi * float(f)
        X = spla.splu((K - (w * w) * M + (1j * w) * C).tocsc()).solve(PT)
        Hd = np.einsum("ij,ji->i", P.toarray(), X)                       # diagonal: point receptances
        out[i, :, 0] = Hd[0::2]
        out[i, :, 1] = Hd[1::2]
    return out


def modal_receptance(rows: np.ndarray, omega: np.ndarray, zeta: np.ndarray, freqs_hz) -> np.ndarray:
    """Point receptance (n_f, n_p, n_c) of a modal model with mode-shape rows (n_p, n_c, n_m) at the points."""
    w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)
    b = 1.0 / (omega ** 2 - w[:, None] ** 2 + 2j * zeta * omega * w[:, None])      # (n_f, n_m)
    return np.einsum("pcm,fm->fpc", rows ** 2, b)


# ---------------------------------------------------------------------------------------------------------
# Fit: real modes with positive residues (variable projection)


def _basis(omega, zeta, w):
    return 1.0 / (omega[None] ** 2 - w[:, None] ** 2 + 2j * zeta[None] * omega[None] * w[:, None])


def _residues(B, H):
    """Non-negative residues (n_xi, n_k) minimising the relative complex error of B r against each H[:, j]."""
    R = np.zeros((H.shape[1], B.shape[1]))
    res = []
    for j in range(H.shape[1]):
        wgt = 1.0 / np.abs(H[:, j])
        Bw = B * wgt[:, None]
        A = np.vstack([Bw.real, Bw.imag])
        b = np.concatenate([(H[:, j] * wgt).real, (H[:, j] * wgt).imag])
        R[j], _ = nnls(A, b, maxiter=50 * B.shape[1])
        res.append(A @ R[j] - b)
    return R, np.concatenate(res)


def _unpack(p):
    n = p.size // 2
    lo, hi = ZETA_RANGE
    return 2.0 * np.pi * np.exp(p[:n]), lo + (hi - lo) / (1.0 + np.exp(-p[n:]))


def _pack(f_hz, zeta):
    lo, hi = ZETA_RANGE
    z = np.clip((np.asarray(zeta, float) - lo) / (hi - lo), 1e-6, 1 - 1e-6)
    return np.concatenate([np.log(np.asarray(f_hz, float)), np.log(z / (1.0 - z))])


def band_errors(H_fit: np.ndarray, H: np.ndarray, freqs_hz) -> tuple[float, float]:
    """Largest relative magnitude error |H_fit - H| / |H| on 0..200 Hz and on 200..500 Hz."""
    f = np.asarray(freqs_hz)
    e = np.abs(H_fit - H) / np.abs(H)
    return float(e[f <= 200.0].max()), float(e[(f > 200.0) & (f <= 500.0)].max())


def fit_local_modes(freqs_hz, H: np.ndarray, f0_hz, zeta0, *, refine: bool = True, max_nfev: int = 300):
    """Real-mode fit of receptances H (n_f, n_xi) sharing poles: returns (omega, zeta, residues (n_xi, n_k)).

    f0_hz, zeta0 : starting (or, with refine False, final) poles; refine : adjust them by variable projection
    (scipy least_squares on log f and a logistic damping in ``ZETA_RANGE``, residues by NNLS inside).
    """
    w = 2.0 * np.pi * np.asarray(freqs_hz, dtype=float)
    p = _pack(f0_hz, zeta0)
    if refine:
        p = least_squares(lambda q: _residues(_basis(*_unpack(q), w), H)[1], p, max_nfev=max_nfev).x
    omega, zeta = _unpack(p)
    order = np.argsort(omega)
    omega, zeta = omega[order], zeta[order]
    R, _ = _residues(_basis(omega, zeta, w), H)
    return omega, zeta, R


# ---------------------------------------------------------------------------------------------------------
# The model of a structure


_CACHE: dict = {}


def _reference_x(structure) -> float:
    """A fastener near the middle of a span in the middle of the bridge (away from the girder joints; the
    fixed-interface track is the same on the approaches, on rigid ground)."""
    bay = structure.mesh.info["fastener_spacing_m"]
    deck = structure.mesh.deck
    spans = len(structure.mesh.girder_nodes)
    length = deck.x0[-1] + deck.length[-1] - deck.x0[0]
    x_mid = deck.x0[0] + (spans // 2 + 0.5) * length / spans
    return round(x_mid / bay) * bay


def local_track_model(structure, *, poles: dict, half_window_m: float = 25.0, head_offset_m: float | None = None,
                      refit: str = "auto") -> LocalTrack | None:
    """The fitted local track model of ``structure`` (None without a track).

    poles : {"lateral": (f_hz list, zeta list), "vertical": (...)} starting poles (the library's ``local_*``);
    refit : "auto" -- refine the poles only if the residues alone miss :data:`TOLERANCE`; "never"; "always".
    Cached per track (the fixed-interface receptance depends only on the track, not on the bridge).
    """
    mesh = structure.mesh
    if len(mesh.lines) != 2:
        return None
    info = mesh.info
    h = info["rail_head_above_axis_m"] if head_offset_m is None else float(head_offset_m)
    bay = info["fastener_spacing_m"]
    key = (repr(info.get("track_key")), float(bay), float(h), float(half_window_m), repr(poles), refit)
    hit = _CACHE.get(key)
    if hit is not None:
        return hit
    x_ref = _reference_x(structure)
    freqs = np.arange(0.0, FIT_BAND_HZ + 0.5 * FIT_STEP_HZ, FIT_STEP_HZ)
    H = fixed_interface_receptance(structure, x_ref, XI_HALF, freqs, head_offset_m=h, half_window_m=half_window_m)
    w = 2.0 * np.pi * freqs
    omegas, zetas, dirs, shapes, fit_info = [], [], [], [], {}
    for d, name in enumerate(DIRECTIONS):
        f0, z0 = (np.asarray(v, dtype=float) for v in poles[name])
        tol = TOLERANCE[name]
        om, ze, R = fit_local_modes(freqs, H[:, :, d], f0, z0, refine=(refit == "always"))
        errs = [band_errors(_basis(om, ze, w) @ R[j], H[:, j, d], freqs) for j in range(len(XI_HALF))]
        err = tuple(float(max(e[i] for e in errs)) for i in range(2))
        refitted = False
        if refit == "auto" and (err[0] > tol[0] or err[1] > tol[1]):
            om, ze, R = fit_local_modes(freqs, H[:, :, d], f0, z0, refine=True)
            errs = [band_errors(_basis(om, ze, w) @ R[j], H[:, j, d], freqs) for j in range(len(XI_HALF))]
            err = tuple(float(max(e[i] for e in errs)) for i in range(2))
            refitted = True
        keep = R.max(axis=0) > 0.0
        phi_half = np.sqrt(R[:, keep])                                     # (6, n_k) on xi = 0 .. 0.5
        phi = np.concatenate([phi_half, phi_half[-2::-1]], axis=0)         # mirrored: xi = 0 .. 1 (11 points)
        omegas.append(om[keep])
        zetas.append(ze[keep])
        dirs.append(np.full(int(keep.sum()), d))
        shapes.append(phi)
        fit_info[name] = {"max_error_0_200_hz": err[0], "max_error_200_500_hz": err[1], "refitted": refitted,
                          "n_modes": int(keep.sum()), "static_flexibility_m_per_N": float(H[0, 0, d].real)}
    model = LocalTrack(np.concatenate(omegas), np.concatenate(zetas), np.concatenate(dirs).astype(np.int64),
                       np.ascontiguousarray(np.concatenate(shapes, axis=1)), float(bay), 0.0,
                       {"half_window_m": float(half_window_m), "x_reference_m": float(x_ref),
                        "head_offset_m": float(h), "fit_band_hz": FIT_BAND_HZ, **fit_info})
    if len(_CACHE) >= 4:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = model
    return model


def coupled_receptance(structure, modal, local: LocalTrack | None, x_m: float, xi, freqs_hz, *, rail: int = 0,
                       head_offset_m: float | None = None) -> np.ndarray:
    """The rail-head point receptance (n_f, n_xi, 2) m/N [lateral, vertical] that a wheel sees in the coupled
    solver at ``x_m + xi * bay``: the girder/pier modes (with the track condensed on them) plus the local track
    model. Compare with ``fixed_interface_receptance(..., clamp_girder=False)``, the full FE model."""

    bay = structure.mesh.info["fastener_spacing_m"]
    h = structure.mesh.info["rail_head_above_axis_m"] if head_offset_m is None else float(head_offset_m)
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    rows = point_rows(modal, x_m + xi * bay, rail, z_offset=h)[:, :2, :]
    H = modal_receptance(rows, modal.omega, modal.zeta, freqs_hz)
    if local is not None:
        H = H + local.receptance(freqs_hz, (x_m - local.x0_m) / local.bay_m + xi)
    return H
