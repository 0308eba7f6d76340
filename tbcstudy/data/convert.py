"""Core result -> ``xarray.Dataset`` (INTERFACE.md "One run"), with the CF attributes of ``schema``.

``response_to_dataset(response, scenario)`` takes a :class:`tbcstudy.core.simulate.Response` (or any object
with the same attributes: ``time``, ``variables``, ``status``, ``counters``, ``wall_time_s`` and, for a
multibody run, ``wheel_vehicle``, ``wheel_wheelset``, ``wheel_side``, ``vehicles``) and returns a Dataset with
dims ``time``, ``wheel`` (coordinates ``vehicle``, ``wheelset``, ``side``), ``vehicle``, ``span``,
``direction`` = (lateral, vertical) and ``component`` = (longitudinal, lateral, vertical). Only variables the
response holds are written (a moving-load run has no wheel variables). Attributes: the scenario as TOML text
and its content hash, the package version, the wall time, the solver counters (``solver_<name>``), the per-run
index summary (``summary_<name>``, scalars only; arrays are written as ``(wheel,)`` variables) and ``status``.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from tbcstudy._version import __version__
from tbcstudy.core.constants import COMPONENTS, DIRECTIONS
from tbcstudy.data import schema


def run_attributes(scenario, *, status: str, wall_time_s: float, counters: dict | None = None) -> dict:
    """Attributes every run carries: the scenario as TOML text, its hash, package version, wall time, status."""
    attrs = {
        "title": "tbcstudy run",
        "Conventions": "CF-1.10",
        "scenario": scenario.to_toml(),
        "scenario_hash": scenario.content_hash(),
        "scenario_source": str(scenario.source),
        "package_version": __version__,
        "wall_time_s": float(wall_time_s),
        "status": status,
    }
    for k, v in (counters or {}).items():
        attrs[k] = v if isinstance(v, str | int | float) else str(v)
    return attrs


def _attr_value(v):
    if isinstance(v, (bool, np.bool_)):
        return int(v)
    if isinstance(v, (int, float, str, np.integer, np.floating)):
        return v.item() if isinstance(v, np.generic) else v
    return str(v)


def response_to_dataset(response, scenario=None) -> xr.Dataset:
    """The Dataset of one run (see the module docstring)."""
    t = np.asarray(response.time, dtype=float)
    tu, tl = schema.COORDS["time"]
    coords: dict = {"time": ("time", t, {"units": tu, "long_name": tl})}
    data_vars: dict = {}
    variables = dict(response.variables)
    has_wheels = "wheel_normal_force" in variables
    if has_wheels:
        nw = np.asarray(response.wheel_vehicle).size
        coords["wheel"] = ("wheel", np.arange(nw), {"long_name": "wheel index (2 * wheelset + side)"})
        # INTERFACE.md names this coordinate `vehicle`, but `vehicle` is also the car-body variables' dimension
        # and xarray forbids a non-index coordinate named like a dimension: hence `wheel_vehicle`
        coords["wheel_vehicle"] = ("wheel", np.asarray(response.wheel_vehicle, dtype=np.int64),
                                   {"long_name": "car of the wheel (0 = leading)"})
        coords["wheelset"] = ("wheel", np.asarray(response.wheel_wheelset, dtype=np.int64),
                              {"long_name": "wheelset within its car (1 = leading)"})
        coords["side"] = ("wheel", np.asarray(response.wheel_side).astype(object), {"long_name": "side of the wheel"})
    for name, arr in variables.items():
        sp = schema.spec(name)
        dims = list(sp.dims)
        attrs = sp.attrs()
        values = np.asarray(arr)
        if name == "contact_state":
            from tbcstudy.core.contact.states import flag_attrs

            values = values.astype(np.int8)
            attrs.update(flag_attrs())
        if "direction" in dims and "direction" not in coords:
            coords["direction"] = ("direction", np.array(DIRECTIONS, dtype=object), {"long_name": "direction"})
        if "component" in dims and "component" not in coords:
            coords["component"] = ("component", np.array(COMPONENTS, dtype=object),
                                   {"long_name": "ground-motion component"})
        if "bogie" in dims and "bogie" not in coords:
            coords["bogie"] = ("bogie", np.array(("front", "rear"), dtype=object), {"long_name": "bogie of the car"})
        if "span" in dims and "span" not in coords:
            coords["span"] = ("span", np.arange(1, values.shape[dims.index("span")] + 1),
                              {"long_name": "span number"})
        if "vehicle" in dims and "vehicle" not in coords:
            n_car = values.shape[dims.index("vehicle")]
            cars = list(getattr(response, "vehicles", ())) or [str(i) for i in range(n_car)]
            coords["vehicle"] = ("vehicle", np.arange(n_car), {"long_name": "car index (0 = leading)"})
            coords["vehicle_type"] = ("vehicle", np.array(cars, dtype=object), {"long_name": "library name of the car"})
        data_vars[name] = (tuple(dims), values, attrs)
    summary = dict(getattr(response, "summary", {}) or {})
    attrs: dict = {}
    for key, val in summary.items():
        arr = np.asarray(val)
        if has_wheels and arr.ndim == 1 and arr.size == len(coords["wheel"][1]):
            spec = schema.SPECS.get(key)
            meta = spec.attrs() if spec else {"units": "1", "long_name": key.replace("_", " ")}
            data_vars[key] = (("wheel",), arr.astype(float) if arr.dtype.kind in "fiu" else arr, meta)
        elif key in schema.SPECS and schema.SPECS[key].dims == ("component",) and arr.shape == (len(COMPONENTS),):
            # per-run intensity measures (pga_in_window_g, pga_record_g)
            if "component" not in coords:
                coords["component"] = ("component", np.array(COMPONENTS, dtype=object),
                                       {"long_name": "ground-motion component"})
            data_vars[key] = (("component",), arr.astype(float), schema.SPECS[key].attrs())
        elif arr.ndim == 0:
            attrs[f"summary_{key}"] = _attr_value(arr.item() if isinstance(val, np.ndarray) else val)
    ds = xr.Dataset(data_vars, coords=coords)
    counters = {f"solver_{key}": _attr_value(val) for key, val in dict(response.counters).items()}
    if scenario is not None:
        ds.attrs.update(run_attributes(scenario, status=str(response.status),
                                       wall_time_s=float(response.wall_time_s), counters=counters))
    else:
        ds.attrs.update({"package_version": __version__, "status": str(response.status),
                         "wall_time_s": float(response.wall_time_s), **counters})
    ds.attrs.update(attrs)
    if getattr(response, "reason", ""):
        ds.attrs["reason"] = str(response.reason)
    ds.attrs["frames"] = ("displacements relative to the ground; accelerations absolute (relative + ground); "
                          "x forward, y left, z up")
    ds.attrs["Conventions"] = "CF-1.10"
    return ds
