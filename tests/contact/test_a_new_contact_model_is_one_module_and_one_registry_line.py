"""Issue 13's plug-in check: a third contact model (tests/contact/linear_hertz_model.py, a unilateral linearised
Hertz spring) is one module plus one registry line; the solver, the model build and the outputs are untouched."""

import linear_hertz_model
import numpy as np
import pytest

from tbcstudy.core.contact import registry, tight
from tbcstudy.core.contact.geometry import ContactProfile
from tbcstudy.core.contact.interface import ModelContext, allocate_kinematics, allocate_outputs
from tbcstudy.core.contact.kernel import W_N
from tbcstudy.core.contact.states import DETACHED
from tbcstudy.core.model.scenario import load_scenario
from tbcstudy.core.simulate import RailModes, simulate_core


@pytest.fixture
def registered(monkeypatch):
    monkeypatch.setitem(registry.MODELS, "linear_hertz", linear_hertz_model)     # the one registry line


def _evaluate(model, z_m):
    profile = ContactProfile.from_library("lma", wheel_radius_m=0.46, half_contact_distance_b0_m=0.7465)
    params = model.parameters(profile, ModelContext(np.full(2, 7.0e4), 0.02))
    kin, out = allocate_kinematics(1), allocate_outputs(1)
    kin.q[0, 1] = z_m
    model.evaluate(params, kin, 70.0, out)
    return out


def test_unilateral_linear_hertz_detaches_where_the_tight_spring_would_pull():
    lifted = _evaluate(linear_hertz_model, 1.0e-3)          # 1 mm above the static position: tight would pull
    assert np.all(_evaluate(tight, 1.0e-3).wheel_out[:, W_N] < 0.0)
    assert np.all(lifted.wheel_out[:, W_N] == 0.0) and np.all(lifted.wheel_gen == 0.0)
    assert np.all(lifted.state == DETACHED)
    # 0.1 mm below: past the static Hertz compression (G N0^(2/3) = 0.07 mm), both press on the rail
    pressed, pressed_tight = _evaluate(linear_hertz_model, -1.0e-4), _evaluate(tight, -1.0e-4)
    assert np.all(pressed.wheel_out[:, W_N] > 0.0)
    np.testing.assert_array_equal(pressed.wheel_gen, pressed_tight.wheel_gen)


def test_registered_model_runs_through_the_unchanged_solver(registered):
    # one car at rest on a rigid straight track: every wheel stays pressed, so the unilateral spring is the tight
    # model's and the runs agree; the model is selected by its registry name like the built-in ones
    base = {"train": {"vehicles": ["ice3_motor"]}, "bridge": {"spans": 1}, "track": {"irregularity": "none"},
            "earthquake": {"model": "none"}, "solver": {"duration_s": 0.05}}
    runs = {}
    for name in ("linear_hertz", "tight"):
        s = load_scenario({**base, "contact": {"model": name}})
        runs[name] = simulate_core(s, modes=RailModes.rigid(1))
    assert runs["linear_hertz"].status == "ok"
    assert np.all(runs["linear_hertz"]["wheel_normal_force"] > 0.0)
    np.testing.assert_allclose(runs["linear_hertz"]["wheel_vertical_force"], runs["tight"]["wheel_vertical_force"],
                               rtol=1e-12)
