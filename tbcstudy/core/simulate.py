"""One deterministic run of the coupled train-track-bridge system: ``simulate_core(scenario) -> Response``.

Stages (one verb each):

* :func:`rail_modes` -- the track-bridge as a modal model tabulated along the rails (``RailModes``): from the
  structure helper's FE model (``tbcstudy.core.structure``) or, for verification, closed-form simply
  supported beams (:func:`simply_supported_rail_modes`), or none (rigid structure).
* :func:`build_system` -- vehicle matrices + modes + contact + irregularity + ground motion -> the arrays of
  the compiled force function (``CoupledSystem``).
* :func:`static_state` -- the train standing on the approach track in static equilibrium (no start-up
  transient).
* :func:`simulate_core` -- the time loop (``tbcstudy.core.integrate``) and the derailment indices
  (``tbcstudy.core.indices``) -> ``Response``.

Frames: every DOF is relative to the ground (uniform support excitation, seed eq. 27); accelerations in the
output (car body, bridge) are absolute (relative + ground), displacements relative to the ground.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp

from tbcstudy.core import indices as idx
from tbcstudy.core import vehicle as veh
from tbcstudy.core.constants import G_M_PER_S2
from tbcstudy.core.contact.interface import ModelContext, allocate_kinematics, allocate_outputs
from tbcstudy.core.contact.kernel import P_B0, P_CREST, P_G, P_THR, pack_parameters
from tbcstudy.core.contact.registry import model_named
from tbcstudy.core.contact.states import DERAILED
from tbcstudy.core.integrate.coupled import (
    E_DRW,
    E_MECH,
    E_TIME,
    E_WHEEL,
    LC_ITER,
    LC_MAXIT,
    LC_MODE,
    LC_NOCONV,
    LC_PREDICT,
    LC_WHEELSET_EVALUATIONS,
    LOCAL_DYNAMIC,
    LOCAL_MAX_ITERATIONS,
    LOCAL_STATIC,
    MECHANISMS,
    N_LOCAL_CTL,
    N_REL,
    CoupledArgs,
    Derailment,
    ForceWork,
    GroundMotion,
    IrregularityTable,
    LocalTrackArrays,
    LocalTrackWork,
    RailTable,
    RecordArgs,
    Recorded,
    StopArrays,
    TrainArrays,
    coupled_chunk,
    coupled_force,
    coupled_record,
)
from tbcstudy.core.integrate.loop import LinearSystem, integrate
from tbcstudy.core.integrate.schemes import scheme_from_name
from tbcstudy.core.jit import disk_memo
from tbcstudy.core.model.build import build_model
from tbcstudy.core.model.parts import Model, Outputs, TrackBridge, Train
from tbcstudy.core.response import Response, RunStatus
from tbcstudy.core.structure.assemble import build_structure
from tbcstudy.core.structure.local_track import LocalTrack, local_track_model
from tbcstudy.core.structure.modal import DEFAULT_CUTOFF_HZ, modal_model, newmark_coefficients, point_rows

__all__ = ["RailModes", "rail_modes", "simply_supported_rail_modes", "CoupledSystem", "build_system",
           "static_state", "initial_velocity", "Response", "simulate_core", "OUTPUT_INTERVAL_S",
           "intensity_measures", "train_on_bridge_window_s"]

OUTPUT_INTERVAL_S = 5.0e-4       # outputs are stored every max(1, round(this / dt)) steps
NEWTON_CONFIRM_EVERY = 32          # Newmark: confirm at least every 32nd step (integrate.kernels.NewtonControl)
U_MAX_M = 5.0                    # a displacement (or modal coordinate times its largest shape value) beyond
#                                  this ends the run as "diverged"
RAIL_TABLE_DX_M = 0.1            # tabulation step of the mode shapes along the rails


# ---------------------------------------------------------------------------------------------------------
# Track-bridge modes along the rails


@dataclass(frozen=True)
class RailModes:
    """The linear track-bridge subsystem reduced to unit-mass modes, tabulated under the two rails.

    omega, zeta : (n_m,) rad/s, 1; gamma : (n_m, 3) participation of the (longitudinal, lateral, vertical)
    ground acceleration (modal force -gamma a_g); table : (n_x, 2 rails, 2 = lateral/vertical, n_m) mode
    shapes at the rail's running point on x0_m + j dx_m (zero off the table: rigid ground);
    mid_rows : (n_span, 2, n_m) lateral/vertical midspan girder displacement per unit modal coordinate.
    """

    omega: np.ndarray
    zeta: np.ndarray
    gamma: np.ndarray
    table: np.ndarray
    x0_m: float
    dx_m: float
    mid_rows: np.ndarray
    info: dict = field(default_factory=dict, compare=False)
    local: LocalTrack | None = None
    track_x_m: tuple = (-np.inf, np.inf)

    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    @property
    def n_local(self) -> int:
        """Local track modes per wheel."""
        return 0 if self.local is None else self.local.n_modes

    @classmethod
    def rigid(cls, n_span: int) -> RailModes:
        """No modes: rails fixed to the (moving) ground."""
        return cls(np.zeros(0), np.zeros(0), np.zeros((0, 3)), np.zeros((2, 2, 2, 0)), 0.0, 1.0,
                   np.zeros((n_span, 2, 0)), {"kind": "rigid"})


def simply_supported_rail_modes(n_span: int, span_m: float, EI_vertical_N_m2: float, mass_per_m_kg_per_m: float,
                                *, EI_lateral_N_m2: float | None = None, n_modes_per_span: int = 20,
                                zeta: float = 0.0, dx_m: float = RAIL_TABLE_DX_M) -> RailModes:
    """Closed-form modes of ``n_span`` independent simply supported Euler-Bernoulli spans, x = 0 at the start
    of span 1; both rails ride on the beam axis (no torsion). Mass-normalised: phi_j = sqrt(2/(mu L)) sin(j pi
    x / L); vertical (and, if ``EI_lateral_N_m2`` is given, lateral) bending. For verification (V1, V3)."""
    L, mu = float(span_m), float(mass_per_m_kg_per_m)
    dirs = [(1, EI_vertical_N_m2)] + ([(0, EI_lateral_N_m2)] if EI_lateral_N_m2 is not None else [])
    n_m = n_span * n_modes_per_span * len(dirs)
    x = np.arange(0.0, n_span * L + 0.5 * dx_m, dx_m)
    table = np.zeros((x.size, 2, 2, n_m))
    omega = np.zeros(n_m)
    gamma = np.zeros((n_m, 3))
    mid = np.zeros((n_span, 2, n_m))
    m = 0
    for s in range(n_span):
        xs = x - s * L
        inside = (xs >= 0.0) & (xs <= L)
        for c, EI in dirs:
            for j in range(1, n_modes_per_span + 1):
                shape = np.where(inside, math.sqrt(2.0 / (mu * L)) * np.sin(j * math.pi * np.clip(xs, 0, L) / L),
                                 0.0)
                table[:, 0, c, m] = shape
                table[:, 1, c, m] = shape
                omega[m] = (j * math.pi / L) ** 2 * math.sqrt(EI / mu)
                # Phi^T M r: integral of mu phi over the span
                gamma[m, 1 + c] = mu * math.sqrt(2.0 / (mu * L)) * L / (j * math.pi) * (1 - math.cos(j * math.pi))
                mid[s, c, m] = math.sqrt(2.0 / (mu * L)) * math.sin(j * math.pi / 2)
                m += 1
    return RailModes(omega, np.full(n_m, float(zeta)), gamma, table, 0.0, float(dx_m), mid,
                     {"kind": "simply_supported", "n_modes": n_m})


def rail_modes(scenario, *, cutoff_hz: float | None = None, dx_m: float = RAIL_TABLE_DX_M,
               local: bool | None = None) -> RailModes:
    """The track-bridge modes of ``scenario`` (a Scenario, a Model or its ``TrackBridge``) from the FE model
    (``tbcstudy.core.structure``), tabulated at the rail head, with the track's local dynamics under the wheels
    (``local``: default ``track.local_dynamics``)."""
    tb = scenario if isinstance(scenario, TrackBridge) else build_model(scenario).structure
    return _rail_modes(tb, cutoff_hz=cutoff_hz, dx_m=dx_m, local=local)


def _rail_modes_key(tb: TrackBridge, *, cutoff_hz=None, dx_m=RAIL_TABLE_DX_M, local=None):
    # what the modes depend on besides the core's code and the library (tbcstudy.core.jit.disk_memo): the
    # structure (TrackBridge is a frozen dataclass of numbers and names: its repr describes it exactly)
    return (repr(tb), cutoff_hz, float(dx_m), local)


# the FE model, its modes and the local track fit take seconds and depend on the structure only: kept on disk
# so that a fresh process (a CLI call, a dask worker) starts its first step at once
@disk_memo("rail_modes", _rail_modes_key)
def _rail_modes(tb: TrackBridge, *, cutoff_hz: float | None, dx_m: float, local: bool | None) -> RailModes:
    t0 = time.perf_counter()
    structure = build_structure(tb)
    model = modal_model(structure, cutoff_hz=DEFAULT_CUTOFF_HZ if cutoff_hz is None else cutoff_hz)
    lines = [model.rail_line[0], model.rail_line[1]]
    x_lo = min(float(model.line_x0[li][0]) for li in lines)
    x_hi = max(float(model.line_x0[li][-1] + model.line_len[li][-1]) for li in lines)
    x = np.arange(x_lo, x_hi + 1e-9, dx_m)
    with_track = tb.with_track
    head = structure.mesh.info.get("rail_head_above_axis_m", 0.0) if with_track else 0.0
    table = np.zeros((x.size, 2, 2, model.n_modes))
    for r in range(2):
        rows = point_rows(model, x, r, z_offset=head)        # (n_x, 3, n_m): lateral, vertical, roll
        table[:, r, :, :] = rows[:, :2, :]
    use_local = with_track and (tb.track.local_dynamics if local is None else local)
    lt = None
    if use_local:
        trk = tb.track.properties
        lt = local_track_model(structure, poles=trk.local_poles, half_window_m=trk.local_half_window_m,
                               head_offset_m=head)
    info = {"kind": "fe_modal", "n_modes": model.n_modes, "cutoff_hz": model.cutoff_hz,
            "build_s": time.perf_counter() - t0, **model.info}
    if lt is not None:
        info["local_track"] = {k: v for k, v in lt.info.items()}
    return RailModes(np.asarray(model.omega, float), np.asarray(model.zeta, float), np.asarray(model.gamma, float),
                     np.ascontiguousarray(table), float(x_lo), float(dx_m), np.ascontiguousarray(model.mid_rows),
                     info, lt, (float(x_lo), float(x_hi)))


# ---------------------------------------------------------------------------------------------------------
# The assembled system


@dataclass(frozen=True)
class CoupledSystem:
    """Everything the compiled loop needs for one scenario (arrays; see ``tbcstudy.core.integrate.coupled``).

    linear : LinearSystem (n = n_v + n_m); fargs : the force function's CoupledArgs; n_v, n_m, n_ws : sizes;
    train : the vehicle model; modes : RailModes; static_wheel_load_N : (n_w,) N per wheel (left, right, ...).
    """

    linear: LinearSystem
    fargs: CoupledArgs
    n_v: int
    n_m: int
    n_ws: int
    train: veh.TrainModel
    modes: RailModes
    time_s: np.ndarray
    ground_acceleration: np.ndarray
    static_wheel_load_N: np.ndarray
    contact_parameters: np.ndarray
    clearance_m: float
    bump_stops: veh.BumpStops | None = None
    record_pga_m_per_s2: np.ndarray | None = None      # (3,) peak |a| of the whole record (the run may hold part)

    @property
    def n_dof(self) -> int:
        return self.n_v + self.n_m


def _irregularity_table(model: Model):
    prof = model.irregularity.profile()
    return float(prof.x0_m), float(prof.dx_m), np.ascontiguousarray(prof.table)


def _ground(model: Model, t):
    """(acceleration (n_t, 3) on the run's axis, (3,) peak |a| of the whole record) in m/s2."""
    gm = model.excitation.motion(t)
    acc = np.ascontiguousarray(gm.acceleration)
    peak = np.max(np.abs(acc), axis=0) if gm.pga_m_per_s2 is None else np.asarray(gm.pga_m_per_s2, dtype=float)
    return acc, peak


def train_on_bridge_window_s(scenario, t_end_s: float | None = None) -> tuple[float, float]:
    """(start, end) of the time the train is on the bridge (s): from the first axle entering the first span
    (t = 0 by the time convention) to the last axle leaving the last span, or to ``t_end_s`` (the end of the
    run) if that is earlier; a standing train stays on the bridge to the end of the run. ``scenario``: a
    Scenario or its Model."""
    m = build_model(scenario)
    return _on_bridge_window_s(m.train, m.bridge.length_m, t_end_s)


def _on_bridge_window_s(train: Train, bridge_length_m: float, t_end_s: float | None) -> tuple[float, float]:
    v = train.speed_m_per_s
    leave = (bridge_length_m + train.length_m) / v if v > 0.0 else math.inf
    end = leave if t_end_s is None else min(leave, float(t_end_s))
    return 0.0, end


def intensity_measures(scenario, t_s: np.ndarray, ground_acceleration: np.ndarray,
                       record_pga_m_per_s2: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Per-run intensity measures of the applied ground motion, each (3,) in g (longitudinal, lateral, vertical).

    ``pga_in_window_g``: peak |a_g| while the train is on the bridge (:func:`train_on_bridge_window_s`, ending at
    the run's last sample); ``pga_record_g``: the record's peak (``record_pga_m_per_s2``, default the peak over
    the given samples). A record whose strong motion comes after the train has left the bridge has
    ``pga_in_window_g`` well below ``pga_record_g``. ``scenario``: a Scenario or its Model.
    """
    m = build_model(scenario)
    t = np.asarray(t_s, dtype=float)
    a = np.abs(np.asarray(ground_acceleration, dtype=float))
    t0, t1 = _on_bridge_window_s(m.train, m.bridge.length_m, float(t[-1]) if t.size else 0.0)
    eps = 1e-9 * max(1.0, abs(t1) if math.isfinite(t1) else 1.0)
    inside = (t >= t0 - eps) & (t <= t1 + eps)
    window = np.max(a[inside], axis=0) if inside.any() else np.zeros(3)
    record = np.max(a, axis=0) if record_pga_m_per_s2 is None else np.asarray(record_pga_m_per_s2, dtype=float)
    return {"pga_in_window_g": window / G_M_PER_S2, "pga_record_g": record / G_M_PER_S2}


def _writeable(a, dtype) -> np.ndarray:
    """``a`` as a C-contiguous writeable array (a copy only if needed). The disk memo hands out read-only arrays
    (tbcstudy.core.jit.disk_memo), and numba types a read-only array apart from a writeable one: without this
    a system built from memoised modes and one built from fresh modes would each compile the whole loop."""
    return np.require(a, dtype=dtype, requirements=["C", "W"])


def _local_arrays(modes: RailModes, n_wheels: int, dt: float) -> tuple[LocalTrackArrays, LocalTrackWork]:
    """The force function's local-track groups (``tbcstudy.core.integrate.coupled``, "Local track"): shapes,
    directions, bay, extent and Newmark coefficients at dt; the per-wheel states and work arrays."""
    lt = modes.local
    if lt is None:
        arrays = LocalTrackArrays(np.zeros((2, 0)), np.zeros(0, dtype=np.int64), 0, 0.0, 1.0, -np.inf, np.inf,
                                  np.zeros((11, 0)))
    else:
        # the compiled step takes the lateral modes first (coupled._local_predict: one loop per direction)
        order = np.argsort(lt.direction, kind="stable")
        omega, zeta = lt.omega[order], lt.zeta[order]
        coef = np.ascontiguousarray(np.vstack([newmark_coefficients(omega, zeta, dt), omega ** 2]))
        arrays = LocalTrackArrays(_writeable(lt.shape[:, order], float),
                                  _writeable(lt.direction[order], np.int64), int(np.sum(lt.direction == 0)),
                                  float(lt.x0_m), float(lt.bay_m), float(modes.track_x_m[0]),
                                  float(modes.track_x_m[1]), coef)
    n_l = arrays.direction.size
    ctl = np.zeros(N_LOCAL_CTL, dtype=np.int64)
    ctl[LC_MAXIT] = LOCAL_MAX_ITERATIONS
    work = LocalTrackWork(np.zeros((3, n_l, n_wheels)), np.zeros((3, n_l, n_wheels)), np.zeros((2, n_l, n_wheels)),
                          np.zeros((n_wheels, 2, 4)), np.zeros((n_wheels, 2)), np.zeros((n_wheels, 2, 2)), ctl,
                          np.zeros((n_wheels, N_REL)), np.zeros((n_wheels, 2)), np.zeros(n_wheels),
                          np.zeros((3, n_l, n_wheels)), np.zeros((6, n_wheels)))
    return arrays, work


def build_system(scenario, *, modes: RailModes | None = None, irregularity=None,
                 ground_acceleration: np.ndarray | None = None) -> CoupledSystem:
    """Assemble the coupled system of ``scenario`` (a Scenario or its Model; ``train.model = "multibody"``).

    modes : the track-bridge modes (default :func:`rail_modes` of the scenario; ``RailModes.rigid`` for a
        rigid structure); irregularity : ``(x0, dx, table)`` to override the scenario's;
        ground_acceleration : (n_t, 3) m/s2 on the run's time axis, to override the scenario's.
    """
    model = build_model(scenario)
    tr = model.train
    if tr.model != "multibody":
        raise ValueError(f"build_system: train.model = {tr.model!r}; the coupled solver needs 'multibody'")
    train = veh.build_train(tr.cars, secondary_pendulum=tr.secondary_pendulum)
    stops = veh.bump_stops(train, enabled=tr.bump_stops)
    if modes is None:
        modes = _rail_modes(model.structure, cutoff_hz=None, dx_m=RAIL_TABLE_DX_M, local=None)
    n_v, n_m, n_ws = train.n_dof, modes.n_modes, train.n_wheelsets
    n = n_v + n_m
    m = np.concatenate([np.diag(train.M).copy(), np.ones(n_m)])
    C = sp.block_diag([sp.csr_matrix(train.C), sp.diags(2.0 * modes.zeta * modes.omega)], format="csr")
    K = sp.block_diag([sp.csr_matrix(train.K), sp.diags(modes.omega ** 2)], format="csr")
    linear = LinearSystem(m, C, K)

    t = model.time_axis()
    dt = model.dt_s
    if ground_acceleration is None:
        ag, record_pga = _ground(model, t)
    else:
        ag = np.ascontiguousarray(ground_acceleration, dtype=float)
        record_pga = np.max(np.abs(ag), axis=0) if ag.size else np.zeros(3)
    if ag.shape != (t.size, 3):
        raise ValueError(f"ground_acceleration must have shape ({t.size}, 3), got {ag.shape}")
    ix0, idx_, itab = _irregularity_table(model) if irregularity is None else irregularity

    f_const = np.zeros(n)
    f_const[:n_v] = veh.gravity_load(train)
    infl = np.zeros((n, 3))
    for off in train.car_offsets:
        for start in (veh.CARBODY, veh.BOGIE1, veh.BOGIE2, *veh.WHEELSET_START):
            for d in range(3):
                dof = off + start + d
                infl[dof, d] = train.M[dof, dof]
    infl[n_v:, :] = modes.gamma

    profile = model.contact.profile
    prm = pack_parameters(profile, lwrrd_threshold_m=model.outputs.lwrrd_threshold_m)
    left, right = veh.static_wheel_loads_held(train)
    n0 = np.empty(2 * n_ws)
    n0[0::2], n0[1::2] = left, right
    contact_model = model_named(model.contact.model)
    contact = contact_model.parameters(profile, ModelContext(n0, float(model.outputs.lwrrd_threshold_m)))

    nw = 2 * n_ws
    local, local_work = _local_arrays(modes, nw, dt)
    fargs = CoupledArgs(
        train=TrainArrays(int(n_v), np.ascontiguousarray(train.wheelset_dofs, dtype=np.int64),
                          np.ascontiguousarray(train.wheelset_offset_x, dtype=float), f_const,
                          np.ascontiguousarray(infl), float(tr.speed_m_per_s)),
        rails=RailTable(int(n_m), _writeable(modes.table, float), float(modes.x0_m),
                        float(modes.dx_m)),
        irregularity=IrregularityTable(np.ascontiguousarray(itab, dtype=float), float(ix0), float(idx_)),
        ground=GroundMotion(ag, 0.0, float(dt)),
        contact=contact, kin=allocate_kinematics(n_ws), out=allocate_outputs(n_ws),
        work=ForceWork(np.zeros(nw), np.zeros(3), np.zeros((nw, 3, n_m)), np.full(1, np.nan), np.zeros((nw, N_REL))),
        local=local, local_work=local_work,
        stops=StopArrays(stops.dofs, stops.coef, stops.prm, np.zeros((stops.n_stops, 3))),
        derailment=Derailment(np.zeros(5), np.zeros(nw), float(prm[P_THR]), float(prm[P_CREST]),
                              bool(contact_model.CAN_DERAIL)))
    return CoupledSystem(linear, fargs, n_v, n_m, n_ws, train, modes, t, ag, n0, prm, profile.flange_clearance_m,
                         stops, record_pga)


# ---------------------------------------------------------------------------------------------------------
# Static equilibrium on the approach track


def _rail_rows(system: CoupledSystem, t: float) -> np.ndarray:
    """Mode-shape rows (n_w, 2, n_m) under every wheel at time t (the force function's interpolation)."""
    modes = system.modes
    x = system.fargs.train.speed_m_per_s * t - system.train.wheelset_offset_x
    rows = np.zeros((2 * system.n_ws, 2, modes.n_modes))
    n_x = modes.table.shape[0]
    for i in range(2 * system.n_ws):
        s_ = (x[i // 2] - modes.x0_m) / modes.dx_m
        if s_ < 0.0 or s_ > n_x - 1:
            continue
        j = min(int(np.floor(s_)), n_x - 2)
        w = s_ - j
        rows[i] = (1.0 - w) * modes.table[j, i % 2] + w * modes.table[j + 1, i % 2]
    return rows


def static_state(system: CoupledSystem, *, tol: float = 1e-10, max_iter: int = 60,
                 rolling: bool = True) -> tuple[np.ndarray, dict]:
    """The equilibrium at t = 0 (train on the approach under gravity), shape (n,).

    Newton on the coupled system (vehicle and modes) with the exact contact Jacobian including the rail terms,
    in the vertical plane (vertical, roll, pitch DOFs and all modes; longitudinal, lateral and yaw DOFs at 0).

    rolling : True (default) -- steady rolling at the train speed, including the steady creep forces (the
        spin creepage of the conical treads gives each wheel a small lateral creep force whose vertical
        component shifts the wheel load by ~0.2 %); the run then starts without any transient.
        False -- at rest (no creep).
    Returns (u0, info).
    """
    fa = system.fargs
    fargs = fa if rolling else fa._replace(train=fa.train._replace(speed_m_per_s=0.0))   # at rest: no creep
    jac_wheel = fa.out.jac_wheel
    n, nv, nm = system.n_dof, system.n_v, system.n_m
    K = system.linear.K.toarray()
    u = np.zeros(n)
    f = np.zeros(n)
    Ju = np.zeros((nv, nv))
    Jv = np.zeros((nv, nv))
    scale = float(np.max(np.abs(fa.train.f_const)))
    # start from the suspension's static deflection with every wheelset pressed into the rails by its static
    # Hertz compression (the Hertz stiffness is 0 at zero compression, so Newton cannot start from u = 0)
    ws = system.train.wheelset_dofs
    held = np.zeros(nv, dtype=bool)
    held[ws.ravel()] = True
    free = ~held
    n0 = system.static_wheel_load_N.reshape(-1, 2).mean(axis=1)
    delta0 = system.contact_parameters[P_G] * n0 ** (2.0 / 3.0)
    # the wheelsets follow the rails' irregularity: height, cross level and alignment under their two wheels
    coupled_force(0.0, u, np.zeros(n), f, Ju, Jv, False, fargs)
    irr = fa.kin.irr                                  # (n_w, 2): lateral, vertical under each wheel
    b0 = system.contact_parameters[P_B0]
    # and the local track's static deflection under the static load (its vertical flexibility, ~9e-9 m/N: ten
    # times the Hertz compression), so that Newton starts near the solution
    g_local = fa.local_work.lin[:, 1, 2]
    delta0 = delta0 + n0 * 0.5 * (g_local[0::2] + g_local[1::2])
    u[ws[:, 1]] = 0.5 * (irr[0::2, 0] + irr[1::2, 0])
    u[ws[:, 2]] = 0.5 * (irr[0::2, 1] + irr[1::2, 1]) - delta0
    u[ws[:, 3]] = (irr[0::2, 1] - irr[1::2, 1]) / (2.0 * b0)
    Kvv = K[:nv, :nv]
    rhs = fa.train.f_const[:nv] - Kvv[:, held] @ u[:nv][held]
    u[:nv][free] = np.linalg.solve(Kvv[np.ix_(free, free)], rhs[free])
    rows = _rail_rows(system, 0.0)                     # (n_w, 2, n_m)
    # gravity acts in the vertical plane: solve for the vertical, roll and pitch DOFs and every mode; the
    # longitudinal, lateral and yaw DOFs (which only steady creep and the profile's tiny gravitational stiffness
    # hold statically, and the train's longitudinal rigid-body motion not at all) stay at 0
    active = np.ones(n, dtype=bool)
    for off in system.train.car_offsets:
        for start in (veh.CARBODY, veh.BOGIE1, veh.BOGIE2):
            active[off + start + np.array([0, 1, 5])] = False
        for start in veh.WHEELSET_START:
            active[off + start + np.array([0, 1, 4])] = False
    it = 0
    res = np.inf
    for it in range(max_iter):  # noqa: B007 -- the count is reported
        coupled_force(0.0, u, np.zeros(n), f, Ju, Jv, True, fargs)
        r = f - K @ u
        res = float(np.max(np.abs(r[active]))) / scale
        if res < tol:
            break
        J = np.zeros((n, n))
        J[:nv, :nv] = Ju
        if nm:
            for i in range(2 * system.n_ws):
                k = i // 2
                dofs = ws[k]
                ph = rows[i]                                                 # (2, n_m)
                jw = jac_wheel[i]                                            # (5, 8): rows Fx..Myaw
                # wheel forces depend on the rail through -d/d(wheelset y, z)
                J[dofs, nv:] += -(jw[:, 0:1] * ph[0] + jw[:, 1:2] * ph[1])
                # rail forces (= -wheel Fy, Fz) scattered on the modes
                for c in range(2):
                    J[nv:, dofs[1:]] += -np.outer(ph[c], jw[1 + c, 0:4])
                    J[nv:, nv:] += np.outer(ph[c], jw[1 + c, 0] * ph[0] + jw[1 + c, 1] * ph[1])
        A = (K - J)[np.ix_(active, active)]
        u[active] += np.linalg.solve(A, r[active])
    coupled_force(0.0, u, np.zeros(n), f, Ju, Jv, False, fargs)
    r = f - K @ u
    return u, {"static_iterations": it, "static_residual": float(np.max(np.abs(r[active]))) / scale,
               "static_residual_fixed_dofs": float(np.max(np.abs(r[~active]))) / scale}


# ---------------------------------------------------------------------------------------------------------
# One run


# Response (the result of one run, shared with the moving-load path) lives in tbcstudy.core.response


def _summary(t, v, *, outputs: Outputs, lwrrd_threshold_m: float, reduced_threshold_m: float,
             lwrrd_censored=None, t_censored=None) -> dict:
    """Per-wheel indices of the computed part of a run (t, v) against ``outputs`` (the standard's limits); the
    LWRRD crossings and peaks come from the censored series over the whole output axis when a wheel derailed
    (``lwrrd_censored`` on ``t_censored``)."""
    standard = outputs.standard
    lim = outputs.limits()
    lw, tl = (v["lwrrd"], t) if lwrrd_censored is None else (lwrrd_censored, t_censored)
    qp = idx.exceedance(t, v["derailment_factor"], lim["qp_limit"])
    off = idx.exceedance(t, v["offload_factor"], lim["offload_limit"])
    return {
        "standard": standard,
        "qp_limit": lim["qp_limit"], "offload_limit": lim["offload_limit"],
        "lwrrd_threshold_m": lwrrd_threshold_m, "lwrrd_reduced_threshold_m": reduced_threshold_m,
        "lwrrd_first_crossing_s": idx.first_crossing_time(tl, lw, lwrrd_threshold_m),
        "lwrrd_reduced_first_crossing_s": idx.first_crossing_time(tl, lw, reduced_threshold_m),
        "lwrrd_peak_m": np.nanmax(lw, axis=0),
        "qp_exceedance_count": qp.count, "qp_exceedance_s": qp.duration_s, "qp_first_exceedance_s": qp.first_time_s,
        "qp_peak": qp.peak, "qp_undefined_s": qp.undefined_s,
        "offload_exceedance_count": off.count, "offload_exceedance_s": off.duration_s,
        "offload_first_exceedance_s": off.first_time_s, "offload_peak": off.peak,
        "detached_s": np.sum(v["wheel_normal_force"] <= 0.0, axis=0) * (t[1] - t[0] if t.size > 1 else 0.0),
        "contact_losses": np.sum(np.diff((v["wheel_normal_force"] <= 0.0).astype(np.int8), axis=0) == 1, axis=0),
    }


def initial_velocity(system: CoupledSystem, u0: np.ndarray) -> np.ndarray:
    """Wheelset velocities that follow the rails at t = 0: the wheels roll at V over the irregularity, so their
    vertical, roll and lateral rates must equal the rails' (V times the profile slope), or the first steps hit
    the stiff Hertz springs with ~0.1 m/s and the loads jump by 100 %. Car bodies and bogies start at rest."""
    n = system.n_dof
    v0 = np.zeros(n)
    f = np.zeros(n)
    dummy = np.zeros((1, 1))
    coupled_force(0.0, u0, v0, f, dummy, dummy, False, system.fargs)
    rate = system.fargs.kin.irr_rate                 # (n_w, 2): lateral, vertical rate of rail + irregularity
    rail_v = system.fargs.kin.rail_vel
    tot = rate + rail_v
    ws = system.train.wheelset_dofs
    b0 = system.contact_parameters[P_B0]
    v0[ws[:, 1]] = 0.5 * (tot[0::2, 0] + tot[1::2, 0])
    v0[ws[:, 2]] = 0.5 * (tot[0::2, 1] + tot[1::2, 1])
    v0[ws[:, 3]] = (tot[0::2, 1] - tot[1::2, 1]) / (2.0 * b0)
    return v0


def _u_weight(system: CoupledSystem) -> np.ndarray:
    """Per-DOF weights of the divergence check: 1 for the vehicle, max |shape| for each unit-mass mode."""
    w = np.ones(system.n_dof)
    if system.n_m:
        w[system.n_v:] = np.max(np.abs(system.modes.table), axis=(0, 1, 2))
        mid = np.max(np.abs(system.modes.mid_rows), axis=(0, 1))
        w[system.n_v:] = np.maximum(w[system.n_v:], mid)
    return w


def _failed(s, system: CoupledSystem, status: str, counters: dict, wall: float) -> Response:
    """An empty response (one time sample of NaN) carrying a failure status."""
    nw, n_car, n_span = 2 * system.n_ws, len(system.train.vehicles), system.modes.mid_rows.shape[0]
    shapes = {"lwrrd": (nw,), "derailment_factor": (nw,), "offload_factor": (nw,), "wheel_normal_force": (nw,),
              "wheel_lateral_force": (nw,), "wheel_vertical_force": (nw,), "carbody_acceleration": (n_car, 2),
              "carbody_displacement": (n_car, 2), "wheelset_lateral_displacement": (nw,),
              "bridge_displacement": (n_span, 2), "bridge_acceleration": (n_span, 2), "ground_acceleration": (3,),
              "secondary_lateral_displacement": (n_car, 2), "derailed": ()}
    variables = {k: np.full((1, *v), np.nan) for k, v in shapes.items()}
    variables["contact_state"] = np.zeros((1, nw), dtype=np.int8)
    return Response(time=np.zeros(1), variables=variables, wheel_vehicle=np.repeat(system.train.wheelset_vehicle, 2),
                    wheel_wheelset=np.tile(np.repeat(np.arange(1, 5), 2), n_car),
                    wheel_side=np.tile(np.array(["left", "right"]), system.n_ws), vehicles=system.train.vehicles,
                    status=status, counters=dict(counters), wall_time_s=wall,
                    summary=intensity_measures(s, system.time_s, system.ground_acceleration,
                                               system.record_pga_m_per_s2))


def _derailment_event(system: CoupledSystem) -> dict:
    """The derailment the compiled loop recorded (coupled.EVENT): wheel, time, mechanism, its D_rw."""
    ev = system.fargs.derailment.event
    wheel = int(ev[E_WHEEL])
    return {"wheel": wheel, "time_s": float(ev[E_TIME]), "mechanism": MECHANISMS[int(ev[E_MECH])],
            "d_rw_m": float(ev[E_DRW]), "vehicle": int(system.train.wheelset_vehicle[wheel // 2]),
            "wheelset": int(wheel // 2 % 4 + 1), "side": ("left", "right")[wheel % 2]}


def _derailment_summary(derailment: dict | None) -> dict:
    """Scalar summary entries of the derailment event (all runs carry them; P(derailment) comes from these)."""
    if derailment is None:
        return {"derailed": False, "derailment_wheel": -1, "derailment_time_s": float("nan"),
                "derailment_mechanism": "none"}
    return {"derailed": True, "derailment_wheel": derailment["wheel"], "derailment_time_s": derailment["time_s"],
            "derailment_mechanism": derailment["mechanism"], "derailment_vehicle": derailment["vehicle"],
            "derailment_wheelset": derailment["wheelset"], "derailment_side": derailment["side"],
            "derailment_d_rw_m": derailment["d_rw_m"]}


def _pad_after_derailment(variables: dict, t_all: np.ndarray, derailment: dict, threshold_m: float) -> dict:
    """Each variable on the full output axis ``t_all``: the computed rows, then NaN (contact state -1), with the
    derailed wheel's LWRRD censored at ``threshold_m`` and its state DERAILED from the event on (indices.py)."""
    n_done = next(iter(variables.values())).shape[0]
    out = {}
    for name, a in variables.items():
        full = np.full((t_all.size, *a.shape[1:]), -1 if a.dtype.kind in "iu" else np.nan, dtype=a.dtype)
        full[:n_done] = a
        out[name] = full
    wheel, t_ev = derailment["wheel"], derailment["time_s"]
    out["lwrrd"] = idx.censor_lwrrd_after_derailment(t_all, out["lwrrd"], wheel, t_ev, threshold_m)
    out["contact_state"][t_all >= t_ev, wheel] = DERAILED
    out["derailed"] = idx.derailed_indicator(t_all, t_ev)
    return out


def _record_arrays(system: CoupledSystem, n_rec: int, stride: int) -> RecordArgs:
    """The record function's output arrays, one row per stored step."""
    nw, n_car = 2 * system.n_ws, len(system.train.vehicles)
    n_span, n_stops = system.modes.mid_rows.shape[0], system.fargs.stops.dofs.shape[0]
    rec = Recorded(
        t=np.zeros(n_rec), N=np.zeros((n_rec, nw)), Q=np.zeros((n_rec, nw)), P=np.zeros((n_rec, nw)),
        lwrrd=np.zeros((n_rec, nw)), d_rw=np.zeros((n_rec, nw)), state=np.zeros((n_rec, nw), dtype=np.int8),
        y_wheelset=np.zeros((n_rec, nw)), carbody_acc=np.zeros((n_rec, n_car, 2)),
        carbody_disp=np.zeros((n_rec, n_car, 2)), bridge_disp=np.zeros((n_rec, n_span, 2)),
        bridge_acc=np.zeros((n_rec, n_span, 2)), ground_acc=np.zeros((n_rec, 3)),
        stop_disp=np.zeros((n_rec, n_stops)))
    return RecordArgs(int(stride), np.ascontiguousarray(system.train.car_offsets, dtype=np.int64),
                      _writeable(system.modes.mid_rows, float), rec)


def _reset_for_run(system: CoupledSystem) -> None:
    """A system may be reused: the local track quasi-static until the first step, no rail-force iterate or
    predictor, and the derailment latch of an earlier run cleared (coupled.EVENT)."""
    lw = system.fargs.local_work
    lw.ctl[LC_MODE] = LOCAL_STATIC
    lw.ctl[LC_ITER] = 0
    lw.ctl[LC_NOCONV] = 0
    lw.ctl[LC_PREDICT] = 0
    lw.ctl[LC_WHEELSET_EVALUATIONS] = 0
    lw.force[:] = 0.0
    system.fargs.derailment.event[:] = 0.0
    system.fargs.derailment.in_contact[:] = 0.0


def _start_dynamic(system: CoupledSystem, u0: np.ndarray, v0: np.ndarray, rargs: RecordArgs) -> np.ndarray:
    """The initial record (the force function at the initial state, which also commits the static local track
    state) and the switch to the dynamic local track; returns a0."""
    f0 = np.zeros(system.n_dof)
    dummy = np.zeros((1, 1))
    coupled_force(0.0, u0, v0, f0, dummy, dummy, False, system.fargs)
    a0 = (f0 - system.linear.C @ v0 - system.linear.K @ u0) / system.linear.m
    coupled_record(0, 0.0, u0, v0, a0, system.fargs, rargs)
    ctl = system.fargs.local_work.ctl
    ctl[LC_MODE] = LOCAL_DYNAMIC
    ctl[LC_PREDICT] = 0                        # the static solve's condensed Jacobian held the lateral track
    system.fargs.work.row_t[0] = np.nan        # predictors from the committed state
    return a0


def _variables(rec: Recorded, n_done: int, n_car: int) -> dict:
    """The computed rows of the record as the Response's variables (indices.py for Q/P and the offload)."""
    N, Q, P = rec.N[:n_done], rec.Q[:n_done], rec.P[:n_done]
    return {
        "lwrrd": rec.lwrrd[:n_done],
        "derailment_factor": idx.derailment_factor(Q, P, N),
        "offload_factor": idx.offload_factor(P),
        "wheel_normal_force": N,
        "wheel_lateral_force": Q,
        "wheel_vertical_force": P,
        "contact_state": rec.state[:n_done],
        "carbody_acceleration": rec.carbody_acc[:n_done],
        "carbody_displacement": rec.carbody_disp[:n_done],
        "wheelset_lateral_displacement": rec.y_wheelset[:n_done],
        "bridge_displacement": rec.bridge_disp[:n_done],
        "bridge_acceleration": rec.bridge_acc[:n_done],
        "ground_acceleration": rec.ground_acc[:n_done],
        # one bump stop per bogie, in car order (tbcstudy.core.vehicle.bump_stops)
        "secondary_lateral_displacement": rec.stop_disp[:n_done].reshape(n_done, n_car, 2),
        "derailed": np.zeros(n_done),
    }


def _run_counters(system: CoupledSystem, res, sinfo: dict, dt: float) -> dict:
    counters = dict(res.counters)
    counters.update(sinfo)
    ctl = system.fargs.local_work.ctl
    counters.update({"n_dof": system.n_dof, "n_vehicle_dof": system.n_v, "n_modes": system.n_m,
                     "n_local_track_modes_per_wheel": system.modes.n_local,
                     "local_track_contact_evaluations": float(ctl[LC_ITER]),
                     # the inner evaluations re-evaluate only the wheelsets not yet converged
                     "local_track_wheelset_evaluations": float(ctl[LC_WHEELSET_EVALUATIONS]),
                     "local_track_not_converged": float(ctl[LC_NOCONV]),
                     "integration_wall_time_s": res.wall_time_s})
    counters["realtime_factor"] = (counters["steps"] * dt) / max(res.wall_time_s, 1e-12)
    return counters


def _run_summary(s: Model, system: CoupledSystem, res, computed_t, computed, variables, t, derailment) -> dict:
    """Per-wheel indices, intensity measures and the derailment event of a finished run."""
    thr = s.outputs.lwrrd_threshold_m
    if computed_t.size > 1:
        summary = _summary(computed_t, computed, outputs=s.outputs, lwrrd_threshold_m=thr,
                           reduced_threshold_m=s.outputs.lwrrd_reduced_threshold_m,
                           lwrrd_censored=None if derailment is None else variables["lwrrd"],
                           t_censored=None if derailment is None else t)
    else:
        summary = {}
    if derailment is not None and summary:
        # the event's own time, not the next output sample, is when the wheel crossed the threshold
        w, t_ev = derailment["wheel"], derailment["time_s"]
        for key in ("lwrrd_first_crossing_s", "lwrrd_reduced_first_crossing_s"):
            summary[key][w] = np.fmin(summary[key][w], t_ev)
    summary["clearance_m"] = system.clearance_m
    # the run's samples (a prebuilt system may hold a longer time axis than this scenario's)
    n_run = min(int(res.counters["steps"]) + 1, system.time_s.size)
    summary.update(intensity_measures(s, system.time_s[:n_run], system.ground_acceleration[:n_run],
                                      system.record_pga_m_per_s2))
    summary["secondary_lateral_peak_m"] = float(np.max(np.abs(variables["secondary_lateral_displacement"])))
    summary.update(_derailment_summary(derailment))
    return summary


def simulate_core(scenario, *, progress: Callable[[float], None] | None = None, raise_on_failure: bool = False,
                  system: CoupledSystem | None = None, modes: RailModes | None = None,
                  output_interval_s: float = OUTPUT_INTERVAL_S, jac_mode: int = 1,
                  confirm_every: int = NEWTON_CONFIRM_EVERY) -> Response:
    """Run one scenario through the coupled solver and compute the derailment indices.

    system / modes : prebuilt parts (tests, studies that reuse the structure); progress : called with the
    fraction done; raise_on_failure : raise ``FloatingPointError`` instead of returning a failed status;
    output_interval_s : output sampling (stored every max(1, round(interval / dt)) steps);
    jac_mode : Newmark only, 0 full Newton every iteration, 1 modified Newton (default, same tolerance);
    confirm_every : Newmark only, see ``integrate`` (1 confirms every step by a force evaluation).
    """
    wall0 = time.perf_counter()
    s = build_model(scenario)
    if system is None:
        system = build_system(s, modes=modes)
    dt = s.solver.dt_s
    n_steps = s.n_steps()
    stride = max(1, round(output_interval_s / dt))
    n_rec = n_steps // stride + 1
    rargs = _record_arrays(system, n_rec, stride)
    _reset_for_run(system)
    try:
        u0, sinfo = static_state(system)
    except np.linalg.LinAlgError as exc:
        if raise_on_failure:
            raise
        u0, sinfo = np.zeros(system.n_dof), {"static_error": str(exc)}
    if not np.isfinite(sinfo.get("static_residual", np.nan)) or sinfo.get("static_residual", 1.0) > 1e-6:
        if raise_on_failure:
            raise FloatingPointError(f"no static equilibrium at t = 0: {sinfo}")
        return _failed(s, system, RunStatus.STATIC_EQUILIBRIUM_FAILED, sinfo, time.perf_counter() - wall0)
    v0 = initial_velocity(system, u0)
    a0 = _start_dynamic(system, u0, v0, rargs)
    res = integrate(scheme_from_name(s.solver.scheme), system.linear, coupled_force, system.fargs, u0, v0, dt=dt,
                    n_steps=n_steps, record=coupled_record, rargs=rargs, tol=s.solver.tolerance,
                    max_iter=s.solver.max_iterations, force_scale=float(np.max(system.static_wheel_load_N)),
                    jac_mode=jac_mode, a0=a0, confirm_every=confirm_every, n_dense=system.n_v, progress=progress,
                    u_max=U_MAX_M, u_weight=_u_weight(system), block_size=veh.DOF_PER_CAR, chunk_fn=coupled_chunk)
    # steps that reached max_iterations without the tolerance are counted ("not_converged_steps",
    # "max_residual"), not failed: the run goes on and the counters say how good it was
    status = res.status
    if status not in ("ok", "derailed") and raise_on_failure:
        raise FloatingPointError(f"simulation failed: {status} at step {res.counters['failed_step']:.0f}")
    n_done = int(res.counters["steps"]) // stride + 1
    n_car = len(system.train.vehicles)
    t = rargs.out.t[:n_done]
    variables = _variables(rargs.out, n_done, n_car)
    derailment = _derailment_event(system) if status == "derailed" else None
    computed_t, computed = t, variables
    if derailment is not None:
        # the run ended at the event: the output keeps the planned time axis, with the derailed wheel's LWRRD
        # censored at the threshold from the event on and every value that was not computed NaN (-1 for the
        # contact state); "derailed" is 1 from the event on
        t_all = np.arange(n_rec) * (stride * dt)
        t_all[:n_done] = t
        variables = _pad_after_derailment(variables, t_all, derailment, s.outputs.lwrrd_threshold_m)
        computed = {k: a[:n_done] for k, a in variables.items()}
        t = t_all
    counters = _run_counters(system, res, sinfo, dt)
    summary = _run_summary(s, system, res, computed_t, computed, variables, t, derailment)
    return Response(time=t, variables=variables, wheel_vehicle=np.repeat(system.train.wheelset_vehicle, 2),
                    wheel_wheelset=np.tile(np.repeat(np.arange(1, 5), 2), n_car),
                    wheel_side=np.tile(np.array(["left", "right"]), system.n_ws), vehicles=system.train.vehicles,
                    status=status, counters=counters, wall_time_s=time.perf_counter() - wall0, summary=summary)
