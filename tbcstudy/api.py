"""The public verbs on a scenario: ``simulate``, ``modes``, ``irregularity``, ``ground_motion``.

Each takes a :class:`~tbcstudy.core.model.scenario.Scenario` (or a path / mapping, loaded and validated
first), runs the core (numpy) and returns an xarray object built by the data layer. The data layer (and with
it xarray) is imported inside the verbs that return datasets: ``simulate.outputs``, ``simulate.estimate`` and
``check_record_files``, which the study service calls when it loads a study file, need only the core.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tbcstudy.core.model.build import build_model
from tbcstudy.core.model.errors import ScenarioError
from tbcstudy.core.model.scenario import Scenario, load_scenario
from tbcstudy.core.simulate import OUTPUT_INTERVAL_S, simulate_core
from tbcstudy.core.structure.modes import bridge_modes
from tbcstudy.core.vehicle import car_modes

PARTS = ("vehicle", "bridge")


def _scenario(s: Scenario | Any) -> Scenario:
    return s if isinstance(s, Scenario) else load_scenario(s)


def modes(scenario, part: str = "bridge", n: int = 10):
    """Natural frequencies (Hz) and a short description of each mode.

    ``part="vehicle"``: each distinct car of the train with its wheelsets held (mode coordinate ``vehicle``);
    ``part="bridge"``: the track-bridge structure of the scenario.
    Returns an ``xarray.Dataset`` with ``frequency`` (mode) and ``description`` (mode).
    """
    import xarray as xr

    from tbcstudy.data import schema

    s = _scenario(scenario)
    if part not in PARTS:
        raise ScenarioError("modes", "part", part, f"allowed: {', '.join(PARTS)}")
    if n < 1:
        raise ScenarioError("modes", "n", n, "allowed: >= 1")
    model = build_model(s)
    if part == "vehicle":
        freq, desc, veh = [], [], []
        for car in dict.fromkeys(model.train.cars):
            f, d = car_modes(car, secondary_pendulum=model.train.secondary_pendulum)
            freq += list(f[:n])
            desc += d[:n]
            veh += [car.name] * min(n, len(f))
        attrs = {"part": "vehicle", "boundary": "wheelsets held (rigid track)"}
    else:
        f, d = bridge_modes(model.structure, n=n)
        freq, desc, veh = list(f), list(d), None
        attrs = {"part": "bridge", "spans": s.bridge.spans, "rigid_piers": str(s.bridge.rigid_piers),
                 "track": s.track.model}
    coords: dict[str, Any] = {"mode": ("mode", np.arange(1, len(freq) + 1), {"long_name": "mode number"})}
    if veh is not None:
        coords["vehicle"] = ("mode", np.array(veh, dtype=object), {"long_name": "vehicle of the mode"})
    return xr.Dataset(
        {"frequency": ("mode", np.asarray(freq, dtype=float), schema.spec("frequency").attrs()),
         "description": ("mode", np.array(desc, dtype=object), {"long_name": "mode shape description"})},
        coords=coords, attrs=attrs)


def irregularity(scenario):
    """The rail irregularity of a scenario as an ``xarray.Dataset`` (INTERFACE.md "Inputs and modes")."""
    from tbcstudy.data.excitation import irregularity_dataset

    return irregularity_dataset(_scenario(scenario))


def ground_motion(scenario):
    """The ground motion of a scenario on its time axis as an ``xarray.Dataset``."""
    from tbcstudy.data.excitation import ground_motion_dataset

    return ground_motion_dataset(_scenario(scenario))


def simulate(scenario, *, progress=None, raise_on_failure: bool = False):
    """One deterministic run -> ``xarray.Dataset`` (INTERFACE.md "One run"); a failed run returns its status."""
    s = _scenario(scenario)
    check_record_files(s)
    if s.train.model == "moving_loads":
        from tbcstudy.data.runs import moving_loads_dataset

        return moving_loads_dataset(s)
    from tbcstudy.data.convert import response_to_dataset

    response = simulate_core(s, progress=progress, raise_on_failure=raise_on_failure)
    return response_to_dataset(response, s)


# --------------------------------------------------------------------------------------------------------------
# What a run of ``simulate`` produces and costs, before it runs: the study service checks ``outputs.variables``
# at load and bounds a study's work with these (``simulate.outputs``, ``simulate.estimate``), and refuses a
# record file that is not a regular file of a record format (``check_record_files``).

WHEEL_OUTPUTS = ("lwrrd", "derailment_factor", "offload_factor", "wheel_normal_force", "wheel_lateral_force",
                 "wheel_vertical_force", "contact_state", "wheelset_lateral_displacement")
CAR_OUTPUTS = ("carbody_acceleration", "carbody_displacement")
BRIDGE_OUTPUTS = ("bridge_displacement", "bridge_acceleration")
# Cost model of one coupled run, measured on workflows/configs/sec44.toml (4 cars) by 0.4.2: 11 017 steps of the
# default 2.5e-4 s in 0.32 s with Zhai's scheme (7.3e-6 s per step and car) and 0.61 s with Newmark (1.4e-5 s);
# the bound takes the slower scheme. The excitation arrays held on the step axis (ground acceleration, velocity,
# displacement per component, the irregularity under each wheelset) are about 80 bytes per step.
SECONDS_PER_STEP_PER_CAR = 1.4e-5
COMPILE_SECONDS = 20.0
BYTES_PER_STEP = 80


def _run_outputs(scenario) -> dict[str, int]:
    """Time-dependent outputs of one run -> values per output time sample."""
    s = _scenario(scenario)
    out = {"ground_acceleration": 3}
    out.update(dict.fromkeys(BRIDGE_OUTPUTS, 2 * s.bridge.spans))
    if s.train.model == "moving_loads":
        return out
    n_cars = len(s.train.vehicles)
    out.update(dict.fromkeys(WHEEL_OUTPUTS, 8 * n_cars))  # 4 wheelsets x 2 wheels per car
    out.update(dict.fromkeys(CAR_OUTPUTS, 2 * n_cars))
    out["secondary_lateral_displacement"] = 2 * n_cars   # one bump stop per bogie
    out["derailed"] = 1                                   # 1 from the derailment event on
    return out


def outputs(scenario, **options) -> tuple[str, ...]:
    """The names of the time-dependent variables ``simulate(scenario)`` returns."""
    return tuple(_run_outputs(scenario))


def estimate(scenario, **options) -> dict[str, float]:
    """Rough size and cost of ``simulate(scenario)`` before it runs.

    Returns ``steps`` (time steps), ``samples`` (output time samples), ``values_per_sample`` (per output name),
    ``memory_bytes`` (peak memory of the run: the step-axis excitation plus twice the outputs, which are
    converted once) and ``seconds`` (wall time after compilation, from the sec44 measurement).
    """
    s = _scenario(scenario)
    steps = s.n_steps()
    # the coupled solver keeps every stride-th step; a moving-load run keeps every step
    stride = 1 if s.train.model == "moving_loads" else max(1, round(OUTPUT_INTERVAL_S / s.solver.dt_s))
    samples = steps // stride + 1
    values = _run_outputs(s)
    n_cars = len(s.train.vehicles) if s.train.model == "multibody" else 0.25
    return {"steps": steps, "samples": samples, "values_per_sample": values,
            "memory_bytes": steps * BYTES_PER_STEP + 2 * 8 * samples * sum(values.values()),
            "seconds": steps * SECONDS_PER_STEP_PER_CAR * n_cars}


def check_record_files(scenario) -> None:
    """Every ``earthquake.record_file`` (resolved relative to the scenario file) must be a regular file named
    like a record format (PEER ``.AT2`` or a two-column ``.csv``) and parse as one; ScenarioError otherwise.

    The model's build checks and reads them (``tbcstudy.core.model.build``; nothing else is opened, so a
    scenario or study file cannot read arbitrary files into a run); a loaded scenario has passed already.
    """
    build_model(_scenario(scenario))


simulate.outputs = outputs
simulate.estimate = estimate
