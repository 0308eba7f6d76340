"""Shared fixtures of the contact tests: the library LMA profile, its kernel parameters and a one-call helper."""

import sys
from pathlib import Path

import numpy as np
import pytest

from tbcstudy.core.contact.geometry import ContactProfile
from tbcstudy.core.contact.interface import WheelKinematics, allocate_outputs
from tbcstudy.core.contact.kernel import evaluate_contact, pack_parameters

# the test-only modules beside the tests (reference_tight: the pure tight-contact reference; linear_hertz_model:
# the plug-in check's third contact model) are imported by name
sys.path.insert(0, str(Path(__file__).resolve().parent))


@pytest.fixture(scope="session")
def profile() -> ContactProfile:
    return ContactProfile.from_library("lma", wheel_radius_m=0.46, half_contact_distance_b0_m=0.7465)


@pytest.fixture(scope="session")
def prm(profile) -> np.ndarray:
    return pack_parameters(profile, lwrrd_threshold_m=0.020)


class Evaluator:
    """Evaluate the compiled kernel for wheelsets on given rails (zeros by default)."""

    def __init__(self, prm):
        self.prm = prm

    def __call__(self, q, qd=None, rail_disp=None, rail_vel=None, irr=None, irr_rate=None, speed=0.0, prm=None):
        q = np.atleast_2d(np.asarray(q, float)).copy()
        n = q.shape[0]
        z = np.zeros((2 * n, 2))
        qd = np.zeros((n, q.shape[1])) if qd is None else np.atleast_2d(np.asarray(qd, float)).copy()
        args = [z.copy() if a is None else np.asarray(a, float).reshape(2 * n, 2).copy()
                for a in (rail_disp, rail_vel, irr, irr_rate)]
        out = allocate_outputs(n)
        evaluate_contact(WheelKinematics(q, qd, *args), float(speed), self.prm if prm is None else prm, out)
        return out


@pytest.fixture(scope="session")
def evaluate(prm) -> Evaluator:
    return Evaluator(prm)
