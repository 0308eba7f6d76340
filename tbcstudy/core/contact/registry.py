"""The contact models the solver can use, by the name ``contact.model`` takes in a scenario file.

A new model is one module following ``tbcstudy.core.contact.interface`` plus one line here (or, from a script or
test, one ``MODELS[name] = module`` before the scenario is built).
"""

from __future__ import annotations

from types import ModuleType

from tbcstudy.core.contact import kernel as detailed
from tbcstudy.core.contact import tight
from tbcstudy.core.contact.interface import ContactOutputs, ModelContext, WheelKinematics, contact_forces

__all__ = ["MODELS", "model_named", "model_names", "contact_forces", "ContactOutputs", "ModelContext",
           "WheelKinematics"]

MODELS: dict[str, ModuleType] = {
    "detailed": detailed,       # knife-edge point contact, two-arc flange, Hertz with detachment, Kalker + SHE
    "tight": tight,             # seed Sec. 4.2: always in contact, linearised Hertz, linear creep
}


def model_names() -> tuple[str, ...]:
    return tuple(MODELS)


def model_named(name: str) -> ModuleType:
    """The model module registered as ``name`` (ValueError naming the allowed ones otherwise)."""
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"contact.model = {name!r}: allowed {sorted(MODELS)}") from None
