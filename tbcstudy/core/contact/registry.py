"""The contact models the solver can use, by the name ``contact.model`` takes in a scenario file.

A new model is one module following ``tbcstudy.core.contact.interface`` plus one line here (or, from a script or
test, one ``MODELS[name] = module`` before the scenario is built).
"""

from __future__ import annotations

from collections.abc import Sequence
from types import ModuleType

from tbcstudy.core.contact import kernel as detailed
from tbcstudy.core.contact import tight
from tbcstudy.core.contact.interface import ContactOutputs, ModelContext, WheelKinematics, contact_forces

__all__ = ["MODELS", "MODEL_NAMES", "model_named", "model_names", "contact_forces", "ContactOutputs", "ModelContext",
           "WheelKinematics"]

MODELS: dict[str, ModuleType] = {
    "detailed": detailed,       # knife-edge point contact, two-arc flange, Hertz with detachment, Kalker + SHE
    "tight": tight,             # seed Sec. 4.2: always in contact, linearised Hertz, linear creep
}


def model_names() -> tuple[str, ...]:
    return tuple(MODELS)


class _LiveNames(Sequence):
    """The registered names as a sequence that follows ``MODELS`` (the scenario's allowed ``contact.model``
    values), so that a model registered after import is accepted like the built-in ones."""

    def __getitem__(self, i):
        return tuple(MODELS)[i]

    def __len__(self) -> int:
        return len(MODELS)

    def __repr__(self) -> str:
        return repr(tuple(MODELS))


MODEL_NAMES = _LiveNames()


def model_named(name: str) -> ModuleType:
    """The model module registered as ``name`` (ValueError naming the allowed ones otherwise)."""
    try:
        return MODELS[name]
    except KeyError:
        raise ValueError(f"contact.model = {name!r}: allowed {sorted(MODELS)}") from None
