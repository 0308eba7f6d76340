"""Moving-load analysis (``train.model = "moving_loads"``): constant axle forces crossing at constant speed.

Axle layouts: EN 1991-2 HSLM-A (``train.hslm``), explicit ``axle_loads_kN`` / ``axle_positions_m``, or the
static axle loads of the library vehicles (``(car body + 2 bogies) / 4 + wheelset`` mass times g, per axle).
Each axle force is split equally between the two rails (or the two deck points with ``track.model = "none"``)
and acts downward. The response is computed by modal superposition (:mod:`tbcstudy.core.structure.modal`)
through the one time loop of the coupled solver, :func:`tbcstudy.core.integrate.loop.integrate`, with the
scenario's ``solver.scheme`` (Newmark or Zhai), one step per ``solver.dt_s``: the axle loads are a compiled force
model of that loop (:func:`moving_load_force`) and the midspan outputs its record function
(:func:`moving_load_record`). The result is a :class:`tbcstudy.core.response.Response` like the coupled solver's.
"""

from __future__ import annotations

import math
import time

import numba as nb
import numpy as np

from tbcstudy.core.integrate.kernels import run_chunk
from tbcstudy.core.integrate.loop import LinearSystem, integrate
from tbcstudy.core.integrate.schemes import scheme_from_name
from tbcstudy.core.jit import CACHE, static
from tbcstudy.core.model.build import build_model
from tbcstudy.core.model.parts import LoadModel, Train
from tbcstudy.core.response import Response, RunStatus
from tbcstudy.core.structure.assemble import build_structure
from tbcstudy.core.structure.coupling import scatter_kernel
from tbcstudy.core.structure.modal import DEFAULT_CUTOFF_HZ, kernel_args, modal_model

# a midspan displacement beyond this (m) ends the run as "diverged" (an explicit scheme beyond its stability limit)
U_MAX_M = 5.0


def hslm_layout(load_model: LoadModel) -> tuple[np.ndarray, np.ndarray]:
    """Axle offsets behind the first axle (m) and axle loads (N) of an HSLM train
    (``tbcstudy.core.model.build.read_load_model("A1")``; layout in :meth:`LoadModel.axle_layout`)."""
    return load_model.axle_layout()


def train_layout(train: Train) -> tuple[np.ndarray, np.ndarray]:
    """(offsets behind the first axle in m, axle loads in N) of the train, first axle first: the HSLM layout,
    the given axle loads, or the library vehicles' own layout and static axle loads."""
    return np.asarray(train.axle_offsets_m, dtype=float), np.asarray(train.axle_loads_N, dtype=float)


def resonance_speeds_m_per_s(f1_hz: float, spacing_m: float, orders=(1, 2, 3, 4)) -> np.ndarray:
    """v_i = f1 d / i (verification.md V2; EN 1991-2 v_i = n0 lambda_i)."""
    return np.array([f1_hz * spacing_m / i for i in orders])


def cancellation_speeds_m_per_s(f1_hz: float, span_m: float, orders=(1, 2, 3)) -> np.ndarray:
    """Single-span cancellation v = 2 f1 L / (2 i + 1), i = 1, 2, ... (the free vibration after one force
    vanishes at alpha = 1/3, 1/5, ..., verification.md V1)."""
    return np.array([2.0 * f1_hz * span_m / (2 * i + 1) for i in orders])



# ---------------------------------------------------------------------------------------------------------
# The force model of integrate(): constant axle forces on the unit-mass modes (+ uniform support excitation)

# fargs of moving_load_force, by position (x0s .. rail_line are modal.kernel_args):
# (x0s, lns, n_el, phis, eys, ezs, rail_line, behind (n_p,) m behind the first axle, rail (n_p,), zoff (n_p,),
#  F (n_p, 3) N, x (n_p,) work, gamma (n_m, 3), ag (n_g, 3) m/s2 (n_g = 0: no ground motion),
#  fp = [speed m/s, ground dt s, t of the cached force s], f_cached (n_m,))
_I_AG, _I_FP, _I_FCACHE = 13, 14, 15


@nb.njit(cache=True, _nrt=False)
def moving_load_force(t, u, v, f, Ju, Jv, want_jac, fargs):
    """Modal force (n_m,) at time t: the scattered axle forces minus ``gamma @ a_g(t)``; independent of u, v, so
    the (empty) Jacobians are left as they are and a repeated evaluation at the same t (a Newmark iteration)
    copies the cached force."""
    (x0s, lns, n_el, phis, eys, ezs, rail_line, behind, rail, zoff, F, x, gamma, ag, fp, f_cached) = fargs
    nm = f.shape[0]
    if t == fp[2]:
        for m in range(nm):
            f[m] = f_cached[m]
        return 0
    for p in range(x.shape[0]):
        x[p] = fp[0] * t - behind[p]
    scatter_kernel(x0s, lns, n_el, phis, eys, ezs, rail_line, x, rail, zoff, F, f)
    if ag.shape[0] > 0:
        k = min(int(t / fp[1] + 0.5), ag.shape[0] - 1)
        for m in range(nm):
            f[m] -= gamma[m, 0] * ag[k, 0] + gamma[m, 1] * ag[k, 1] + gamma[m, 2] * ag[k, 2]
    for m in range(nm):
        f_cached[m] = f[m]
    fp[2] = t
    return 0


@nb.njit(cache=True, _nrt=False)
def moving_load_record(k, t, u, v, a, fargs, rargs):
    """Midspan displacement (relative) and acceleration (absolute: + a_g) of every span at step k (every step).

    rargs = (mid_rows (n_span, 2, n_m), acceleration mask (n_m,), disp (n_t, n_span, 2), acc (n_t, n_span, 2))."""
    mid, mask, disp, acc = rargs
    ag = fargs[_I_AG]
    nm = u.shape[0]
    for sp in range(mid.shape[0]):
        for c in range(2):
            sd = 0.0
            sa = 0.0
            for m in range(nm):
                sd += mid[sp, c, m] * u[m]
                sa += mid[sp, c, m] * a[m] * mask[m]
            disp[k, sp, c] = sd
            acc[k, sp, c] = sa + (ag[k, 1 + c] if ag.shape[0] > 0 else 0.0)
    return None


# the callbacks as static() values: a dispatcher passed as a plain value would embed its process address in the
# compiled code, which numba refuses to cache ("uses dynamic globals"; tbcstudy.core.jit.static)
_FORCE, _RECORD = static(moving_load_force), static(moving_load_record)


@nb.njit(cache=CACHE, _nrt=False)
def moving_load_chunk(k0, k1, stepping, lin, state, ctl, work, fargs, rargs):
    """``kernels.run_chunk`` specialised to the moving-load force/record functions (cached on disk and reused by
    every run, where ``run_chunk`` called with the functions as arguments would compile per call site)."""
    return run_chunk(k0, k1, stepping, lin, state, ctl, work, _FORCE, fargs, _RECORD, rargs)


def _failed(s, reason: str, wall0: float) -> Response:
    """A run that could not be built or run: NaN outputs on the scenario's time axis, status FAILED + reason."""
    t = s.time_axis()
    nan = np.full((t.size, s.bridge.spans, 2), np.nan)
    variables = {"bridge_displacement": nan, "bridge_acceleration": nan.copy(),
                 "ground_acceleration": np.full((t.size, 3), np.nan)}
    return Response(time=t, variables=variables, wheel_vehicle=np.zeros(0, dtype=np.int64),
                    wheel_wheelset=np.zeros(0, dtype=np.int64), wheel_side=np.zeros(0, dtype=object), vehicles=(),
                    status=RunStatus.FAILED, counters={"steps": t.size - 1, "axles": 0, "modes": 0},
                    wall_time_s=time.perf_counter() - wall0, model="moving_loads", reason=reason)


def simulate_moving_loads(scenario, *, ground_acceleration=None, cutoff_hz: float | None = None,
                          acceleration_cutoff_hz: float | None = None, rigid_bearings: bool = False,
                          raise_on_failure: bool = False, progress=None) -> Response:
    """Constant axle forces crossing the bridge at ``train.speed_kmh`` -> :class:`Response` (``model =
    "moving_loads"``).

    ground_acceleration : optional (n_time, 3) m/s2 uniform support acceleration (longitudinal, lateral,
        vertical) on the run's time axis; default the scenario's earthquake (none for ``earthquake.model =
        "none"``). The outputs are absolute accelerations and displacements relative to the ground.
    cutoff_hz : modal cut-off (default :data:`tbcstudy.core.structure.modal.DEFAULT_CUTOFF_HZ`).
    acceleration_cutoff_hz : modes kept in ``bridge_acceleration`` (default all retained modes; EN 1990 A2
        asks for max(30 Hz, 1.5 f0, f3)).
    rigid_bearings : stiff bearings (verification against closed forms).
    raise_on_failure : raise instead of returning a failed status; progress : called with the fraction done.

    ``variables``: ``bridge_displacement`` and ``bridge_acceleration`` (n_t, span, direction = [lateral,
    vertical]) at each span's midpoint on the girder axis (m, m/s2) and ``ground_acceleration`` (n_t, 3);
    ``summary``: the intensity measures, ``axle_offsets_m``, ``axle_loads_N``, ``frequencies_hz`` (retained
    modes); ``counters``: the loop's, ``axles`` and ``modes``. Bad input or a singular model gives status
    ``FAILED`` with ``reason``; a run that blows up (an explicit scheme beyond its stability limit) ``DIVERGED``
    or ``NAN``, with NaN after the failed step.
    """
    wall0 = time.perf_counter()
    try:
        return _simulate_moving_loads(scenario, ground_acceleration, cutoff_hz, acceleration_cutoff_hz,
                                      rigid_bearings, raise_on_failure, progress, wall0)
    except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
        if raise_on_failure:
            raise
        return _failed(scenario, f"{type(exc).__name__}: {exc}".splitlines()[0], wall0)


def _simulate_moving_loads(s, ground_acceleration, cutoff_hz, acceleration_cutoff_hz, rigid_bearings,
                           raise_on_failure, progress, wall0) -> Response:
    from tbcstudy.core.simulate import intensity_measures

    m = build_model(s)
    offsets, loads = train_layout(m.train)
    dt = m.dt_s
    nt = int(math.ceil(m.duration_s / dt - 1e-9)) + 1
    t_axis = np.arange(nt) * dt
    if ground_acceleration is None:
        gm = m.ground_motion(t_axis)
        ag, record_pga = np.ascontiguousarray(gm.acceleration, dtype=float), gm.pga_m_per_s2
        moving = s.earthquake.model != "none"
    else:
        ag, record_pga, moving = np.ascontiguousarray(ground_acceleration, dtype=float), None, True
        if ag.shape != (nt, 3):
            raise ValueError(f"ground_acceleration must have shape ({nt}, 3), got {ag.shape}")
    structure = build_structure(m.structure, rigid_bearings=rigid_bearings)
    model = modal_model(structure, cutoff_hz=DEFAULT_CUTOFF_HZ if cutoff_hz is None else cutoff_hz)
    nm, n_span = model.n_modes, model.mid_rows.shape[0]
    na = offsets.shape[0]
    # each axle: half its load downward on each rail (deck point) at the same x
    F = np.zeros((2 * na, 3))
    F[:, 1] = -0.5 * np.repeat(loads, 2)
    fp = np.array([m.train.speed_m_per_s, dt, np.nan])
    fargs = (*kernel_args(model), np.repeat(offsets, 2), np.tile(np.array([0, 1], dtype=np.int64), na),
             np.zeros(2 * na), F, np.zeros(2 * na), np.ascontiguousarray(model.gamma, dtype=float),
             ag if moving else np.zeros((0, 3)), fp, np.zeros(nm))
    mask = np.ones(nm)
    if acceleration_cutoff_hz is not None:
        mask = (model.frequencies_hz <= acceleration_cutoff_hz).astype(float)
    disp = np.full((nt, n_span, 2), np.nan)
    acc = np.full((nt, n_span, 2), np.nan)
    rargs = (np.ascontiguousarray(model.mid_rows, dtype=float), mask, disp, acc)
    # unit modal masses, diagonal modal damping and stiffness: every DOF is on the constant-diagonal part of the
    # Newton matrix (n_dense = 0), which makes each implicit step exact after one update
    linear = LinearSystem(np.ones(nm), np.diag(2.0 * model.zeta * model.omega), np.diag(model.omega ** 2))
    u0 = np.zeros(nm)
    a0 = np.zeros(nm)
    moving_load_force(0.0, u0, u0, a0, np.zeros((0, 0)), np.zeros((0, 0)), False, fargs)   # q = 0: a0 = f(0)
    moving_load_record(0, 0.0, u0, u0, a0, fargs, rargs)
    u_weight = np.max(np.abs(model.mid_rows), axis=(0, 1)) if nm else np.ones(0)
    res = integrate(scheme_from_name(s.solver.scheme), linear, moving_load_force, fargs, u0, u0.copy(), dt=dt,
                    n_steps=nt - 1, rargs=rargs, tol=s.solver.tolerance, max_iter=s.solver.max_iterations,
                    a0=a0, n_dense=0, jac_mode=1, u_max=U_MAX_M, u_weight=u_weight, progress=progress,
                    chunk_fn=moving_load_chunk)
    if res.status != RunStatus.OK and raise_on_failure:
        raise FloatingPointError(f"moving-load run failed: {res.status} at step {res.counters['failed_step']:.0f}")
    counters = dict(res.counters)
    counters.update({"axles": na, "modes": nm, "integration_wall_time_s": res.wall_time_s})
    summary = intensity_measures(s, t_axis, np.nan_to_num(ag), record_pga)
    summary.update({"axle_offsets_m": offsets, "axle_loads_N": loads, "frequencies_hz": model.frequencies_hz})
    return Response(time=t_axis, variables={"bridge_displacement": disp, "bridge_acceleration": acc,
                                            "ground_acceleration": ag},
                    wheel_vehicle=np.zeros(0, dtype=np.int64), wheel_wheelset=np.zeros(0, dtype=np.int64),
                    wheel_side=np.zeros(0, dtype=object), vehicles=(), status=res.status, counters=counters,
                    wall_time_s=time.perf_counter() - wall0, summary=summary, model="moving_loads")
