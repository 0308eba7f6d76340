"""What one run returns, whichever force model it ran: ``Response`` (named arrays + status + counters) and the one
status vocabulary, ``RunStatus``, that the core, the data layer and the study share.

A leaf module (numpy only) so that every solver path (``tbcstudy.core.simulate`` for the coupled train,
``tbcstudy.core.structure.moving_load`` for moving loads) and every layer above can import it without a circle.

Status codes. The compiled loop returns small integers (:data:`KERNEL_CODES`, ``tbcstudy.core.integrate.kernels``);
a study store keeps one int8 per run with CF ``flag_meanings`` "missing ok failed" (:data:`STORE_CODES`): there
"ok" means *finished* -- a derailed run is a result, stored as ok with its event -- and every failure is "failed"
with its reason beside it. Those three integers are the ones stores written by 0.3.0 hold, so they stay.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

import numpy as np

__all__ = ["RunStatus", "KERNEL_CODES", "STORE_CODES", "store_code", "is_finished", "Response"]


class RunStatus(enum.StrEnum):
    """Outcome of one run. A ``str``: ``RunStatus.OK == "ok"``, and attributes store the plain value."""

    OK = "ok"
    DERAILED = "derailed"                  # a wheel left the rail: the run ended at the event (a result)
    NAN = "nan"                            # the state became non-finite
    DIVERGED = "diverged"                  # a displacement beyond the loop's u_max
    FORCE_FAILURE = "force_failure"        # the force function returned an error code
    STATIC_EQUILIBRIUM_FAILED = "static_equilibrium_failed"
    FAILED = "failed"                      # an error before or while stepping (``Response.reason`` says which)
    MISSING = "missing"                    # a study's run that has not run (yet)

    @property
    def finished(self) -> bool:
        """True for a run that produced its result (ok, or derailed), False for a failure or a missing run."""
        return self in (RunStatus.OK, RunStatus.DERAILED)


# the compiled loop's return codes (kernels.run_chunk; 4 is the coupled force function's derailment)
KERNEL_CODES = {0: RunStatus.OK, 1: RunStatus.NAN, 2: RunStatus.DIVERGED, 3: RunStatus.FORCE_FAILURE,
                4: RunStatus.DERAILED}
# a study store's int8 status per run (flag_values 0 1 2, flag_meanings "missing ok failed")
STORE_CODES = {RunStatus.MISSING: 0, RunStatus.OK: 1, RunStatus.FAILED: 2}


def store_code(status: str) -> int:
    """The store's int8 code of a run's status: missing 0, finished (ok, derailed) 1, any failure 2."""
    s = str(status)
    if s == RunStatus.MISSING:
        return STORE_CODES[RunStatus.MISSING]
    return STORE_CODES[RunStatus.OK] if is_finished(s) else STORE_CODES[RunStatus.FAILED]


def is_finished(status: str) -> bool:
    """True for the status of a run that finished (ok, or derailed: a result), False for a failure."""
    try:
        return RunStatus(str(status)).finished
    except ValueError:          # a free-text failure (e.g. "output does not fit the store: ...")
        return False


@dataclass(frozen=True)
class Response:
    """The result of one run: named arrays (INTERFACE.md "One run"), a status and the solver counters.

    Shapes: ``time`` (n_t,); wheel variables (n_t, n_wheel) with wheel = 2 * wheelset + side (0 left, 1 right)
    and coordinates ``wheel_vehicle``, ``wheel_wheelset`` (within its car, 1..4), ``wheel_side``;
    ``carbody_acceleration`` / ``carbody_displacement`` (n_t, n_vehicle, 2 = lateral, vertical);
    ``bridge_displacement`` / ``bridge_acceleration`` (n_t, n_span, 2); ``ground_acceleration`` (n_t, 3).
    Accelerations are absolute, displacements relative to the ground. ``summary`` holds per-wheel indices
    (first LWRRD threshold crossing, exceedances of the standard's limits, peaks) and the derailment event
    (``derailed``, ``derailment_wheel``, ``derailment_time_s``, ``derailment_mechanism`` "flange_climb" or
    "lift_off", ...). A derailed run (status "derailed") ends at the event; its arrays keep the planned time
    axis, NaN (contact state -1) where nothing was computed, with the derailed wheel's LWRRD censored at the
    threshold and ``derailed`` (time,) 1 from the event on.

    A moving-load run (``model = "moving_loads"``) has the bridge and ground variables only, empty wheel
    coordinates and no vehicles. ``reason`` says why a run with status ``FAILED`` failed ("" otherwise).
    """

    time: np.ndarray
    variables: dict
    wheel_vehicle: np.ndarray
    wheel_wheelset: np.ndarray
    wheel_side: np.ndarray
    vehicles: tuple
    status: RunStatus
    counters: dict
    wall_time_s: float
    summary: dict = field(default_factory=dict)
    model: str = "multibody"
    reason: str = ""

    def __post_init__(self):
        object.__setattr__(self, "status", RunStatus(self.status))

    def __getitem__(self, name: str) -> np.ndarray:
        return self.variables[name]

    def __getattr__(self, name: str):
        variables = object.__getattribute__(self, "variables")
        if name in variables:
            return variables[name]
        raise AttributeError(name)
