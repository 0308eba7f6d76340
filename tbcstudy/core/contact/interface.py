"""The contact-model plug-in interface: what a wheel-rail contact model receives and returns.

A contact model is one module (see ``tbcstudy.core.contact.registry`` for the list) holding

* ``Params`` -- a NamedTuple of its parameters (numbers and arrays; its *type* selects the model in compiled code);
* ``parameters(profile, context) -> Params`` -- from the wheel/rail ``ContactProfile`` and a ``ModelContext``
  (static wheel loads, derailment threshold): the only place the model reads anything;
* ``CAN_DERAIL`` -- whether its wheels can leave the rail (the derailment event is watched only then);
* a compiled ``evaluate(params, kin, speed, out)`` decorated with ``@implements(Params)``: every wheel's forces,
  states and Jacobians from the wheelsets' and rails' motion (``WheelKinematics``) into ``ContactOutputs``
  (layouts in ``tbcstudy.core.contact.kernel``'s docstring). ``@implements(Params, runtime=False)`` declares that
  it never allocates, so that it is called without numba's reference counting (``contact_forces``).

Two inputs let a model do less, and a model may ignore both: ``WheelKinematics.active`` (the wheelsets whose
inputs changed) and ``WheelKinematics.jacobian`` (whether the caller reads the whole Jacobian or only the rows of
the wheel's lateral and vertical force).

Compiled callers (the coupled force function) call :func:`contact_forces`; numba resolves it, by the type of
``params``, to the registered model's ``evaluate`` at compile time, so the caller never names a model and adding
one changes no caller.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba.extending import overload

from tbcstudy.core.jit import tolerate_unloadable_cache_index

# a model registered from a module other processes cannot import must not break their cache (jit.py)
tolerate_unloadable_cache_index()

__all__ = ["WheelKinematics", "ContactOutputs", "ModelContext", "allocate_kinematics", "allocate_outputs",
           "contact_forces", "implements", "wheelset_active", "full_jacobian", "N_WHEEL_COLS",
           "N_JAC_COLS"]

# wheel_out columns (kernel docstring) and Jacobian columns d/d(y, z, phi, psi, y', z', phi', psi', x, x')
N_WHEEL_COLS = 12
N_JAC_COLS = 10


class WheelKinematics(NamedTuple):
    """Inputs of every contact model (n_ws wheelsets, n_w = 2 n_ws wheels; kernel docstring for units)."""

    q: np.ndarray           # (n_ws, 5) wheelset y, z, roll, yaw, x
    qd: np.ndarray          # (n_ws, 5) their rates
    rail_disp: np.ndarray   # (n_w, 2) rail (lateral, vertical) displacement under each wheel
    rail_vel: np.ndarray    # (n_w, 2) rail rates under each wheel
    irr: np.ndarray         # (n_w, 2) irregularity under each wheel
    irr_rate: np.ndarray    # (n_w, 2) its rate along the wheel's path
    # (n_ws,) uint8: the wheelsets to evaluate; a model leaves the outputs of the others as they are (it may also
    # evaluate them: a caller sets a wheelset inactive only when its inputs have not changed). None: every one.
    active: object = None
    # (1,) uint8: 0 when the caller reads only rows 1 and 2 (Fy, Fz) of jac_wheel and not jac_ws, so a model may
    # leave the other rows and jac_ws as they are (an explicit step, or a Newton iteration on a kept matrix, needs
    # no more: tbcstudy.core.integrate.coupled); 1 or None: every row.
    jacobian: object = None


class ContactOutputs(NamedTuple):
    """Outputs of every contact model (overwritten by each evaluation; kernel docstring for the layouts)."""

    wheel_out: np.ndarray   # (n_w, N_WHEEL_COLS) per-wheel scalars, columns W_*
    wheel_gen: np.ndarray   # (n_w, 5) force on the wheelset from each wheel (Fx, Fy, Fz, M_roll, M_yaw)
    ws_force: np.ndarray    # (n_ws, 5) the two wheels' sum
    rail_force: np.ndarray  # (n_w, 3) force on the rail = -wheel_gen[:, :3]
    state: np.ndarray       # (n_w,) int8 contact state (states.py)
    jac_wheel: np.ndarray   # (n_w, 5, N_JAC_COLS) d wheel_gen / d wheelset coordinates and rates
    jac_ws: np.ndarray      # (n_ws, 5, N_JAC_COLS) the same for ws_force


class ModelContext(NamedTuple):
    """What a model's ``parameters`` may use besides the profile."""

    static_wheel_load_N: np.ndarray     # (n_w,) per wheel, left/right of each wheelset
    lwrrd_threshold_m: float


def allocate_kinematics(n_wheelsets: int) -> WheelKinematics:
    nw = 2 * n_wheelsets
    return WheelKinematics(np.zeros((n_wheelsets, 5)), np.zeros((n_wheelsets, 5)), np.zeros((nw, 2)),
                           np.zeros((nw, 2)), np.zeros((nw, 2)), np.zeros((nw, 2)), np.ones(n_wheelsets, np.uint8),
                           np.ones(1, np.uint8))


def allocate_outputs(n_wheelsets: int) -> ContactOutputs:
    """Preallocated output arrays for ``n_wheelsets`` wheelsets (reuse them every call)."""
    nw = 2 * n_wheelsets
    return ContactOutputs(np.zeros((nw, N_WHEEL_COLS)), np.zeros((nw, 5)), np.zeros((n_wheelsets, 5)),
                          np.zeros((nw, 3)), np.zeros(nw, dtype=np.int8), np.zeros((nw, 5, N_JAC_COLS)),
                          np.zeros((n_wheelsets, 5, N_JAC_COLS)))


# params class -> (compiled evaluate, whether it needs numba's runtime)
_IMPLEMENTATIONS: dict[type, tuple[object, bool]] = {}


def implements(params_class: type, *, runtime: bool = True):
    """Register a compiled ``evaluate(params, kin, speed, out)`` as the implementation for ``params_class``;
    ``runtime=False`` when it never allocates (it is then compiled into its callers without reference counting,
    which costs more than a small model's arithmetic)."""
    def register(evaluate):
        _IMPLEMENTATIONS[params_class] = (evaluate, runtime)
        return evaluate
    return register


def wheelset_active(active, k):
    """Whether a model must evaluate wheelset k (``WheelKinematics.active``; compiled callers only)."""
    return True if active is None else bool(active[k])


@overload(wheelset_active, jit_options={"cache": True})
def _wheelset_active_overload(active, k):
    from numba.core import types

    if isinstance(active, (types.NoneType, types.Omitted)):
        return lambda active, k: True
    return lambda active, k: active[k] != 0


def full_jacobian(jacobian):
    """Whether a model must write every row of the Jacobians (``WheelKinematics.jacobian``; compiled callers
    only)."""
    return True if jacobian is None else bool(jacobian[0])


@overload(full_jacobian, jit_options={"cache": True})
def _full_jacobian_overload(jacobian):
    from numba.core import types

    if isinstance(jacobian, (types.NoneType, types.Omitted)):
        return lambda jacobian: True
    return lambda jacobian: jacobian[0] != 0


def contact_forces(params, kin, speed, out):
    """Every wheel's contact forces with the model ``params`` belongs to (compiled callers only)."""
    raise TypeError("contact_forces is resolved at compile time; call a model's evaluate from Python")


def _implementation(params, runtime: bool):
    evaluate, needs_runtime = _IMPLEMENTATIONS.get(getattr(params, "instance_class", None), (None, None))
    if evaluate is None or needs_runtime != runtime:
        return None

    def impl(params, kin, speed, out):
        evaluate(params, kin, speed, out)

    return impl


# "_nrt": the coupled force function is compiled without numba's runtime (tbcstudy.core.integrate.coupled,
# "No reference counting"); a model's evaluate that may allocate gets the runtime back, one that never does is
# called without it (numba tries both overloads; each accepts only its own kind of model)
@overload(contact_forces, jit_options={"cache": True, "_nrt": False})
def _contact_forces_without_runtime(params, kin, speed, out):
    return _implementation(params, runtime=False)


@overload(contact_forces, jit_options={"cache": True, "_nrt": True})
def _contact_forces_overload(params, kin, speed, out):
    return _implementation(params, runtime=True)
