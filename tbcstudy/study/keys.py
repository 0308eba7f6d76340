"""Content-hashed run keys.

A run key identifies one deterministic run by what it computes, not by where it sits in a design: the sha256 of
the canonical JSON of (the scenario after overrides, the package version, the run's seed, the simulator). Two
studies that contain the same run give it the same key, and a dask task submitted with ``key=`` its run key is
recognised by the scheduler if it is already running.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

KEY_PREFIX = "tbcrun-"


def plain(obj: Any) -> Any:
    """Nested mappings / sequences / numpy scalars -> plain JSON types (dict, list, int, float, str, bool, None).

    Tuples become lists and mapping keys become strings, so equal content always gives equal JSON.
    """
    if isinstance(obj, Mapping):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [plain(v) for v in obj.tolist()]
    if isinstance(obj, np.generic):
        return plain(obj.item())
    if isinstance(obj, bool) or obj is None or isinstance(obj, int | str):
        return obj
    if isinstance(obj, float):
        if not math.isfinite(obj):
            raise ValueError(f"cannot hash a non-finite number ({obj!r})")
        return obj
    if hasattr(obj, "to_dict"):
        return plain(obj.to_dict())
    raise TypeError(f"cannot hash an object of type {type(obj).__name__}")


def canonical_json(obj: Any) -> str:
    """Sorted keys, no whitespace, shortest round-trip float repr: equal content <=> equal text."""
    return json.dumps(plain(obj), sort_keys=True, separators=(",", ":"), ensure_ascii=True, allow_nan=False)


def sha256_hex(obj: Any) -> str:
    return hashlib.sha256(canonical_json(obj).encode("ascii")).hexdigest()


def run_key(scenario: Any, seed: int, *, version: str | None = None, simulator: Any = None) -> str:
    """The run key: sha256 hex of {scenario (its ``to_dict()``), version, seed, simulator}.

    scenario : a Scenario (anything with ``to_dict()``) or its canonical mapping.
    seed : int, the per-run seed drawn from the study's SeedSequence.
    version : package version; default ``tbcstudy._version.__version__``.
    simulator : the simulator spec and options (a mapping); part of the key so that a stand-in's results are
        never mistaken for the real simulator's.
    """
    if version is None:
        from tbcstudy._version import __version__ as version
    return sha256_hex({"scenario": scenario, "version": version, "seed": int(seed), "simulator": simulator})


def task_key(key: str, attempt: int = 0) -> str:
    """The dask key of a run's task (``attempt`` > 0 for retries, so a retry is a fresh task)."""
    return f"{KEY_PREFIX}{key}" if attempt == 0 else f"{KEY_PREFIX}{key}-retry{attempt}"
