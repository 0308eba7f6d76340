"""tbcstudy: seismic running-safety assessment of high-speed trains on bridges.

The public verbs are loaded lazily so that ``import tbcstudy.core`` stays free of dask, xarray, zarr and
matplotlib (the layering rule of DESIGN.md).
"""

from __future__ import annotations

import importlib

from tbcstudy._version import __version__

# public name -> "module:attribute"
_LAZY = {
    "load_scenario": "tbcstudy.core.model.scenario:load_scenario",
    "Scenario": "tbcstudy.core.model.scenario:Scenario",
    "ScenarioError": "tbcstudy.core.model.errors:ScenarioError",
    "build_model": "tbcstudy.core.model.build:build_model",
    "Model": "tbcstudy.core.model.parts:Model",
    "modes": "tbcstudy.api:modes",
    "simulate": "tbcstudy.api:simulate",
    "irregularity": "tbcstudy.api:irregularity",
    "ground_motion": "tbcstudy.api:ground_motion",
    "run_study": "tbcstudy.study.runner:run_study",
    "open_store": "tbcstudy.study.store:open_store",
    "load_study": "tbcstudy.study.spec:load_study",
    "unstack_sweep": "tbcstudy.study.sweep:unstack_sweep",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'tbcstudy' has no attribute {name!r}")
    module, attr = target.split(":")
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value


def __dir__():
    return sorted(__all__)
