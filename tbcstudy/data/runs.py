"""One run's provenance attributes and the moving-load run as a Dataset (INTERFACE.md "One run")."""

from __future__ import annotations

import time
import traceback

import numpy as np
import xarray as xr

from tbcstudy.data import schema

DIRECTIONS = ("lateral", "vertical")
COMPONENTS = ("longitudinal", "lateral", "vertical")


def run_attributes(scenario, *, status: str, wall_time_s: float, counters: dict | None = None) -> dict:
    """Attributes every run carries: the scenario as TOML text, its hash, package version, wall time, status."""
    from tbcstudy import __version__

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


def _variable(name: str, data) -> tuple:
    spec = schema.spec(name)
    return spec.dims, np.asarray(data, dtype=spec.dtype), spec.attrs()


def _coords(time_s, n_span: int) -> dict:
    return {
        "time": ("time", np.asarray(time_s, dtype=float), {"units": "s", "long_name": "time",
                                                            "standard_name": "time"}),
        "span": ("span", np.arange(1, n_span + 1), {"long_name": "span number"}),
        "direction": ("direction", np.array(DIRECTIONS, dtype=object), {"long_name": "direction"}),
        "component": ("component", np.array(COMPONENTS, dtype=object), {"long_name": "ground motion component"}),
    }


def moving_loads_dataset(scenario) -> xr.Dataset:
    """``train.model = "moving_loads"``: constant axle forces crossing the bridge -> bridge responses."""
    from tbcstudy.core.model.build import build_model
    from tbcstudy.core.structure.moving_load import simulate_moving_loads

    s = scenario
    t0 = time.perf_counter()
    t_axis = s.time_axis()
    record_pga = None
    try:
        gm = build_model(s).ground_motion(t_axis)
        ag, record_pga = gm.acceleration, gm.pga_m_per_s2
        earthquake = None if s.earthquake.model == "none" else ag
        out = simulate_moving_loads(s, ground_acceleration=earthquake)
        status = "ok"
        for name in ("bridge_displacement", "bridge_acceleration"):
            if not np.isfinite(out[name]).all():
                status = f"failed: NaN in {name}"
    except (ValueError, FloatingPointError, np.linalg.LinAlgError) as exc:
        n = len(t_axis)
        nan = np.full((n, s.bridge.spans, 2), np.nan)
        out = {"time": t_axis, "bridge_displacement": nan, "bridge_acceleration": nan,
               "axle_offsets_m": np.zeros(0), "axle_loads_N": np.zeros(0), "frequencies_hz": np.zeros(0)}
        ag = np.full((n, 3), np.nan)
        status = f"failed: {type(exc).__name__}: {exc}".splitlines()[0]
        traceback.clear_frames(exc.__traceback__)
    data = {name: _variable(name, out[name]) for name in ("bridge_displacement", "bridge_acceleration")}
    data["ground_acceleration"] = _variable("ground_acceleration", ag)
    from tbcstudy.core.simulate import intensity_measures

    for name, value in intensity_measures(s, t_axis, np.nan_to_num(ag), record_pga).items():
        data[name] = _variable(name, value)
    attrs = run_attributes(s, status=status, wall_time_s=time.perf_counter() - t0,
                           counters={"steps": len(out["time"]) - 1, "axles": len(out["axle_loads_N"]),
                                     "modes": len(out["frequencies_hz"])})
    return xr.Dataset(data, coords=_coords(out["time"], s.bridge.spans), attrs=attrs)
