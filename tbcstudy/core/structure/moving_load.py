"""Moving-load analysis (``train.model = "moving_loads"``): constant axle forces crossing at constant speed.

Axle layouts: EN 1991-2 HSLM-A (``train.hslm``), explicit ``axle_loads_kN`` / ``axle_positions_m``, or the
static axle loads of the library vehicles (``(car body + 2 bogies) / 4 + wheelset`` mass times g, per axle).
Each axle force is split equally between the two rails (or the two deck points with ``track.model = "none"``)
and acts downward. The response is computed by modal superposition (:mod:`tbcstudy.core.structure.modal`)
with the average-acceleration Newmark scheme, one step per ``solver.dt_s``.
"""

from __future__ import annotations

import math

import numpy as np

from tbcstudy.core.model.build import build_model
from tbcstudy.core.model.parts import LoadModel, Train
from tbcstudy.core.structure.assemble import build_structure
from tbcstudy.core.structure.modal import DEFAULT_CUTOFF_HZ, modal_model, run_moving_forces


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


def simulate_moving_loads(scenario, *, ground_acceleration=None, cutoff_hz: float | None = None,
                          acceleration_cutoff_hz: float | None = None, rigid_bearings: bool = False) -> dict:
    """Constant axle forces crossing the bridge at ``train.speed_kmh``.

    ground_acceleration : optional (n_time, 3) m/s2 uniform support acceleration (longitudinal, lateral,
        vertical) on the run's time axis; the outputs are then absolute.
    cutoff_hz : modal cut-off (default :data:`tbcstudy.core.structure.modal.DEFAULT_CUTOFF_HZ`).
    acceleration_cutoff_hz : modes kept in ``bridge_acceleration`` (default all retained modes; EN 1990 A2
        asks for max(30 Hz, 1.5 f0, f3)).
    rigid_bearings : stiff bearings (verification against closed forms).

    Returns numpy arrays: ``time`` (nt,), ``bridge_displacement`` and ``bridge_acceleration``
    (nt, span, direction = [lateral, vertical]) at each span's midpoint on the girder axis (m, m/s2),
    ``axle_offsets_m``, ``axle_loads_N``, ``frequencies_hz`` (retained modes).
    """
    m = build_model(scenario)
    structure = build_structure(m.structure, rigid_bearings=rigid_bearings)
    model = modal_model(structure, cutoff_hz=DEFAULT_CUTOFF_HZ if cutoff_hz is None else cutoff_hz)
    offsets, loads = train_layout(m.train)
    v = m.train.speed_m_per_s
    duration = m.duration_s
    dt = m.dt_s
    nt = int(math.ceil(duration / dt - 1e-9)) + 1
    time = np.arange(nt) * dt
    ag = None
    if ground_acceleration is not None:
        ag = np.asarray(ground_acceleration, dtype=float)
        if ag.shape != (nt, 3):
            raise ValueError(f"ground_acceleration must have shape ({nt}, 3), got {ag.shape}")
    disp, acc = run_moving_forces(model, offsets, loads, v, dt, nt, ground_acceleration=ag,
                                  acceleration_cutoff_hz=acceleration_cutoff_hz)
    return {"time": time, "bridge_displacement": disp, "bridge_acceleration": acc,
            "axle_offsets_m": offsets, "axle_loads_N": loads, "frequencies_hz": model.omega / (2 * np.pi)}
