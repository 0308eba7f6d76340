"""The deterministic core: numpy + scipy (+ numba) only. No dask, xarray, zarr, matplotlib; no printing.

``build_model(scenario) -> Model`` (``tbcstudy.core.model.build``) is loaded on first use, so that importing one
core module (``tbcstudy.core.params``) does not import them all.
"""

from __future__ import annotations

import importlib

# first: numba's cache directory is keyed by the core's sources before any kernel module is decorated (jit.py)
from tbcstudy.core import jit as jit

_LAZY = {"build_model": "tbcstudy.core.model.build:build_model", "Model": "tbcstudy.core.model.parts:Model"}

__all__ = list(_LAZY)


def __getattr__(name: str):
    target = _LAZY.get(name)
    if target is None:
        raise AttributeError(f"module 'tbcstudy.core' has no attribute {name!r}")
    module, attr = target.split(":")
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value
