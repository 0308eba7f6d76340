"""Issue 13's plug-in check: a third contact model (tests/contact/linear_hertz_model.py, a unilateral linearised
Hertz spring) is one module plus one registry line; the solver, the model build and the outputs are untouched."""

import os
import subprocess
import sys
from pathlib import Path

import linear_hertz_model
import numpy as np
import pytest

from tbcstudy.core.contact import tight
from tbcstudy.core.contact.geometry import ContactProfile
from tbcstudy.core.contact.interface import ModelContext, allocate_kinematics, allocate_outputs
from tbcstudy.core.contact.kernel import W_N
from tbcstudy.core.contact.states import DETACHED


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


_SOLVER_RUN = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import linear_hertz_model
from tbcstudy.core.contact import registry
from tbcstudy.core.model.scenario import load_scenario
from tbcstudy.core.simulate import RailModes, simulate_core
registry.MODELS["linear_hertz"] = linear_hertz_model          # the one registry line
base = {"train": {"vehicles": ["ice3_motor"]}, "bridge": {"spans": 1}, "track": {"irregularity": "none"},
        "earthquake": {"model": "none"}, "solver": {"duration_s": 0.05}}
runs = {name: simulate_core(load_scenario({**base, "contact": {"model": name}}), modes=RailModes.rigid(1))
        for name in ("linear_hertz", "tight")}
np.savez(sys.argv[2], status=runs["linear_hertz"].status, N=runs["linear_hertz"]["wheel_normal_force"],
         P=runs["linear_hertz"]["wheel_vertical_force"], P_tight=runs["tight"]["wheel_vertical_force"])
"""


@pytest.mark.slow
def test_registered_model_runs_through_the_unchanged_solver(tmp_path):
    # one car on a rigid straight track: every wheel stays pressed, so the unilateral spring is the tight model's
    # and the runs agree; the model is selected by its registry name like the built-in ones. In a process of its
    # own with its own numba cache: the coupled functions compiled for a class only this test can import must
    # not land in the cache other processes read (tbcstudy.core.jit.tolerate_unloadable_cache_index)
    env = dict(os.environ, TBCSTUDY_JIT_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("NUMBA_CACHE_DIR", None)
    out = tmp_path / "runs.npz"
    proc = subprocess.run([sys.executable, "-c", _SOLVER_RUN, str(Path(__file__).resolve().parent), str(out)],
                          env=env, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    r = np.load(out)
    assert str(r["status"]) == "ok"
    assert np.all(r["N"] > 0.0)
    np.testing.assert_allclose(r["P"], r["P_tight"], rtol=1e-12)
