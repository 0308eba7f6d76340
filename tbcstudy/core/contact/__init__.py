"""Wheel-rail contact (seed Sec. 2.4 and 4.2): geometry, Hertz normal force with detachment, Kalker creep with
Shen-Hedrick-Elkins saturation, contact states and the tight-contact comparison model.

Pure vectorised functions over all wheels live in geometry/creep/states and the Hertz constants in hertz
(tests/contact holds the pure references of the normal law and the tight constraint). The solver's contact
models are plug-ins (``interface``: what a model receives and returns; ``registry``: the models by name):
``kernel`` is the detailed model (``evaluate_contact``: forces, states, LWRRD and analytic Jacobians of all
wheels; its docstring gives the array layouts) and ``tight`` the always-in-contact comparison model.
"""

from tbcstudy.core.contact.creep import (
    contact_ellipse,
    creep_coefficients,
    creepages,
    hertz_mn,
    kalker_coefficients,
    linear_creep_forces,
    she_ratio,
    she_saturation,
)
from tbcstudy.core.contact.geometry import ContactProfile, lwrrd, profile_height, wheel_rail_geometry, zone_blend
from tbcstudy.core.contact.hertz import hertz_constant, hertz_G
from tbcstudy.core.contact.interface import (
    N_JAC_COLS,
    N_WHEEL_COLS,
    ContactOutputs,
    WheelKinematics,
    allocate_outputs,
)
from tbcstudy.core.contact.kernel import (
    W_ANGLE,
    W_DN,
    W_DRW,
    W_DZ,
    W_FX,
    W_FY,
    W_LWRRD,
    W_MZ,
    W_N,
    W_P,
    W_PV,
    W_Q,
    contact_forces,
    evaluate_contact,
    pack_parameters,
    scenario_contact_parameters,
)
from tbcstudy.core.contact.registry import MODELS, model_named, model_names
from tbcstudy.core.contact.states import CODES, classify

__all__ = [
    "CODES", "ContactOutputs", "ContactProfile", "N_JAC_COLS", "N_WHEEL_COLS", "W_ANGLE", "W_DN", "W_DRW", "W_DZ",
    "W_FX", "W_FY",
    "W_LWRRD", "W_MZ", "W_N", "W_P", "W_PV", "W_Q", "WheelKinematics", "allocate_outputs", "classify",
    "contact_ellipse",
    "contact_forces", "creep_coefficients", "creepages", "evaluate_contact", "hertz_G",
    "hertz_constant", "zone_blend",
    "hertz_mn", "kalker_coefficients",
    "linear_creep_forces", "lwrrd", "pack_parameters", "profile_height", "scenario_contact_parameters",
    "she_ratio", "she_saturation",
    "MODELS", "model_named", "model_names", "wheel_rail_geometry",
]
