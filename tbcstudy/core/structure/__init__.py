"""The linear track-bridge subsystem (seed Sec. 2.3, 2.5): FE model, damping, modes, support excitation, the
modal reduction and moving-point coupling used by the coupled solver, and moving-load analysis.

Public verbs:

* ``build_structure(track_bridge) -> Structure`` (sparse K, M, C; DOF maps; mesh), ``track_bridge`` being
  ``build_model(scenario).structure``
* ``bridge_modes(track_bridge, n=10) -> (frequencies_hz, descriptions)``
* ``simulate_moving_loads(scenario) -> Response`` (``tbcstudy.core.response``; through ``core.integrate``)
* ``modal_model(structure, cutoff_hz=DEFAULT_CUTOFF_HZ) -> ModalModel`` with ``interpolate`` / ``scatter`` /
  ``point_rows`` / ``residual_flexibility`` / ``newmark_step`` for the coupled solver
* ``influence_matrix(structure)``, ``effective_load``, ``absolute_motion`` (eq. 26-27)
"""

from tbcstudy.core.structure.assemble import Structure, build_structure
from tbcstudy.core.structure.coupling import absolute_point_motion, fe_point_matrix
from tbcstudy.core.structure.damping import rayleigh_coefficients, rayleigh_ratio
from tbcstudy.core.structure.modal import (
    DEFAULT_CUTOFF_HZ,
    ModalModel,
    interpolate,
    modal_model,
    newmark_coefficients,
    newmark_step,
    point_rows,
    residual_at_points,
    residual_flexibility,
    residual_wheelset_kernel,
    residual_wheelset_table,
    scatter,
)
from tbcstudy.core.structure.modes import bridge_modes, describe_mode, structure_modes
from tbcstudy.core.structure.moving_load import (
    cancellation_speeds_m_per_s,
    hslm_layout,
    resonance_speeds_m_per_s,
    simulate_moving_loads,
    train_layout,
)
from tbcstudy.core.structure.support import (
    absolute_motion,
    effective_load,
    influence_matrix,
    rigid_body_error,
)

__all__ = [
    "DEFAULT_CUTOFF_HZ", "ModalModel", "Structure", "absolute_motion", "absolute_point_motion",
    "bridge_modes", "build_structure", "cancellation_speeds_m_per_s", "describe_mode", "effective_load",
    "fe_point_matrix", "hslm_layout", "influence_matrix", "interpolate", "modal_model",
    "newmark_coefficients", "newmark_step", "point_rows", "rayleigh_coefficients", "rayleigh_ratio",
    "residual_at_points", "residual_flexibility", "residual_wheelset_kernel", "residual_wheelset_table",
    "resonance_speeds_m_per_s", "rigid_body_error", "scatter", "simulate_moving_loads", "structure_modes",
    "train_layout",
]
