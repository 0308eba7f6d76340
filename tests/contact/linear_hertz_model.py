"""A third contact model written as a newcomer would (issue 13's plug-in check): the tight model's linearised
Hertz spring made unilateral -- a wheel whose linearised normal force would pull on the rail is detached and
carries nothing. One module following ``tbcstudy.core.contact.interface``; registering it is one line
(``registry.MODELS["linear_hertz"] = linear_hertz_model``)."""

from __future__ import annotations

from typing import NamedTuple

from numba import njit

from tbcstudy.core.contact import tight
from tbcstudy.core.contact.interface import ModelContext, implements
from tbcstudy.core.contact.kernel import W_N, W_P, W_PV, W_Q
from tbcstudy.core.contact.states import DETACHED

CAN_DERAIL = False


class Params(NamedTuple):
    linear: tight.Params


def parameters(profile, context: ModelContext) -> Params:
    return Params(tight.parameters(profile, context))


@implements(Params)
@njit(cache=False)
def evaluate(params, kin, speed, out):
    tight.evaluate(params.linear, kin, speed, out)
    wheel_out, wheel_gen, ws_force, rail_force, state, jac_wheel, jac_ws = out
    for i in range(wheel_out.shape[0]):
        if wheel_out[i, W_N] < 0.0:           # it would pull: the wheel has left the rail
            wheel_out[i, W_N] = 0.0
            wheel_out[i, W_Q] = 0.0
            wheel_out[i, W_P] = 0.0
            wheel_out[i, W_PV] = 0.0
            state[i] = DETACHED
            for c in range(5):
                wheel_gen[i, c] = 0.0
                for b in range(jac_wheel.shape[2]):
                    jac_wheel[i, c, b] = 0.0
            for c in range(3):
                rail_force[i, c] = 0.0
    for k in range(ws_force.shape[0]):
        for c in range(5):
            ws_force[k, c] = wheel_gen[2 * k, c] + wheel_gen[2 * k + 1, c]
            for b in range(jac_ws.shape[2]):
                jac_ws[k, c, b] = jac_wheel[2 * k, c, b] + jac_wheel[2 * k + 1, c, b]

