"""The detailed model's two ways of doing less (interface: ``WheelKinematics.jacobian`` and ``.active``) and its
work rows kept in its ``Params``: asked for the rows (Fy, Fz) of the wheel Jacobian alone, it gives the same
forces, states and those two rows as the whole evaluation and leaves the other rows and jac_ws as they were; an
inactive wheelset's outputs are left as they were; and the reused work rows carry nothing from one call to the
next."""

import numpy as np

from tbcstudy.core.contact.interface import ModelContext, WheelKinematics, allocate_outputs
from tbcstudy.core.contact.kernel import W_DRW, W_N, evaluate, parameters


def _states(seed, n=8):
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-0.03, 0.03, n), rng.normal(3e-3, 2e-3, n), rng.normal(0, 3e-3, n),
                         rng.normal(0, 4e-3, n), np.zeros(n)])
    qd = rng.normal(0, 0.05, (n, 5))
    rails = [rng.normal(0, s, (2 * n, 2)) for s in (1e-4, 1e-2, 1e-3, 1e-2)]
    return q, qd, rails


def _evaluate(params, q, qd, rails, *, jacobian=None, active=None, out=None):
    n = q.shape[0]
    out = allocate_outputs(n) if out is None else out
    kin = WheelKinematics(q, qd, *rails, active if active is not None else np.ones(n, np.uint8),
                          np.ones(1, np.uint8) if jacobian is None else np.array([jacobian], np.uint8))
    evaluate(params, kin, 69.44, out)
    return out


def _params(profile):
    return parameters(profile, ModelContext(np.full(16, 7e4), 0.020))


def _sentinel_outputs(n):
    out = allocate_outputs(n)
    for a in (out.jac_wheel, out.jac_ws):
        a[...] = np.nan
    return out


def test_force_rows_alone_match_the_whole_evaluation_and_leave_the_rest(profile):
    params = _params(profile)
    q, qd, rails = _states(3)
    whole = _evaluate(params, q, qd, rails)
    rows = _evaluate(params, q, qd, rails, jacobian=0, out=_sentinel_outputs(q.shape[0]))
    assert np.any(whole.wheel_out[:, W_N] > 0) and np.any(whole.wheel_out[:, W_DRW] > 0)   # some on the flange
    for name in ("wheel_out", "wheel_gen", "ws_force", "rail_force", "state"):
        np.testing.assert_array_equal(getattr(rows, name), getattr(whole, name), err_msg=name)
    np.testing.assert_allclose(rows.jac_wheel[:, 1:3], whole.jac_wheel[:, 1:3], rtol=1e-13,
                               atol=1e-13 * np.abs(whole.jac_wheel[:, 1:3]).max())
    assert np.all(np.isnan(rows.jac_wheel[:, [0, 3, 4]])) and np.all(np.isnan(rows.jac_ws))
    assert np.all(np.isfinite(whole.jac_wheel)) and np.all(np.isfinite(whole.jac_ws))


def test_inactive_wheelsets_keep_their_outputs(profile):
    params = _params(profile)
    q, qd, rails = _states(4)
    first = _evaluate(params, q, qd, rails)
    kept = {name: getattr(first, name).copy() for name in first._fields}
    q2, qd2, rails2 = _states(5)
    active = np.zeros(q.shape[0], np.uint8)
    active[::2] = 1
    again = _evaluate(params, q2, qd2, rails2, active=active, out=first)
    fresh = _evaluate(params, q2, qd2, rails2)
    wheels_on = np.repeat(active.astype(bool), 2)
    for name in kept:
        per_wheel = getattr(again, name).shape[0] == 2 * q.shape[0]
        on = wheels_on if per_wheel else active.astype(bool)
        np.testing.assert_array_equal(getattr(again, name)[~on], kept[name][~on], err_msg=name)
        np.testing.assert_array_equal(getattr(again, name)[on], getattr(fresh, name)[on], err_msg=name)


def test_reused_work_rows_carry_nothing_between_calls(profile):
    params = _params(profile)
    a, b = _states(6), _states(7)
    first = _evaluate(params, *a)
    _evaluate(params, *b)
    _evaluate(params, *b, jacobian=0)
    again = _evaluate(params, *a)
    for name in first._fields:
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name), err_msg=name)
