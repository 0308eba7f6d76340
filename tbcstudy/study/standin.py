"""A cheap stand-in simulator with the contract of ``tbcstudy.simulate`` (INTERFACE.md "One run").

It lets the study service be built and tested without the coupled solver: each car is a damped 2-DOF
(lateral, vertical) oscillator on its suspension driven by an enveloped sine ground acceleration whose
amplitude is the scenario's ``earthquake.pga_g`` components. From it the stand-in derives ``lwrrd``,
``wheel_normal_force`` and ``carbody_acceleration`` with the dims of the real output. It is deterministic (a
pure function of the scenario and its options) and takes milliseconds unless told to sleep.

Select it in a study file with ``simulator = "tbcstudy.study.standin:simulate"``; ``[simulator_options]`` are
its keyword arguments (``sleep_s``, ``fail_above_pga_g``, ``diverge_above_pga_g``, ``flaky_dir``, ...).
Not a physical model: the numbers only need to vary smoothly and monotonically with the PGA.
"""

from __future__ import annotations

import hashlib
import math
import os
import time

import numpy as np
import xarray as xr

from tbcstudy.core.constants import DIRECTIONS
from tbcstudy.core.constants import G_M_PER_S2 as G
from tbcstudy.data import schema

SIDES = ("left", "right")
WHEELSETS_PER_CAR = 4
STATIC_WHEEL_LOAD_N = 7.0e4


class StandInFailure(RuntimeError):
    """The stand-in was told to fail for this scenario."""


def _pga(scenario) -> tuple[float, float, float]:
    p = scenario.earthquake.pga_g
    return float(p.longitudinal), float(p.lateral), float(p.vertical)


def _n_cars(scenario) -> int:
    t = scenario.train
    return max(1, len(t.vehicles)) if t.model == "multibody" else 1


def _coords(scenario, t):
    n_cars = _n_cars(scenario)
    vehicle = np.repeat(np.arange(n_cars), WHEELSETS_PER_CAR * 2)
    wheelset = np.tile(np.repeat(np.arange(WHEELSETS_PER_CAR), 2), n_cars)
    side = np.tile(np.array(SIDES, dtype=object), n_cars * WHEELSETS_PER_CAR)
    return {
        "time": ("time", t, {"units": "s", "long_name": "time"}),
        "vehicle": ("vehicle", np.arange(n_cars)),
        "direction": ("direction", np.array(DIRECTIONS, dtype=object)),
        "wheel": ("wheel", np.arange(vehicle.size)),
        "wheel_vehicle": ("wheel", vehicle),
        "wheelset": ("wheel", wheelset),
        "side": ("wheel", side),
    }


def _time_axis(scenario, duration_s, dt_s):
    if duration_s is None:
        d = scenario.solver.duration_s
        duration_s = float(d) if not isinstance(d, str) else 3.0
    n = int(math.ceil(duration_s / dt_s - 1e-9))
    return np.arange(n + 1) * dt_s


def _response(scenario, t, envelope_s):
    """Relative displacement x (time, car, direction) of each car's 2-DOF by average-acceleration Newmark."""
    _, lat, ver = _pga(scenario)
    n_cars = _n_cars(scenario)
    speed = float(scenario.train.speed_kmh) / 3.6
    seed = int(scenario.earthquake.seed)
    phase = 2.0 * math.pi * ((seed * 0.6180339887498949) % 1.0)
    f_exc = np.array([1.1, 1.6])  # Hz, lateral / vertical excitation
    amp = np.array([lat, ver]) * G
    rise, hold = envelope_s
    env = np.clip(t / rise, 0.0, 1.0) ** 2 * np.exp(-np.clip(t - rise - hold, 0.0, None) / rise)
    # a car further back sees the motion later (by its distance / speed), like a train entering the bridge
    delay = np.arange(n_cars) * 25.0 / max(speed, 1.0)
    tt = t[:, None, None] - delay[None, :, None]
    ag = amp * np.where(tt > 0, np.interp(tt, t, env), 0.0) * np.sin(2 * np.pi * f_exc * tt + phase)
    f_car = np.array([0.9, 1.3]) * (1.0 + 0.03 * np.arange(n_cars))[:, None]  # Hz (car, direction)
    w, zeta = 2 * np.pi * f_car, 0.08
    dt = t[1] - t[0]
    k, c = w * w, 2 * zeta * w
    keff = k + 2 * c / dt + 4 / dt**2
    x = np.zeros((t.size, n_cars, 2))
    v = np.zeros((n_cars, 2))
    a = -ag[0]
    for i in range(1, t.size):
        rhs = -ag[i] + (4 / dt**2 + 2 * c / dt) * x[i - 1] + (4 / dt + c) * v + a
        x[i] = rhs / keff
        v_new = 2 * (x[i] - x[i - 1]) / dt - v
        a = 4 * (x[i] - x[i - 1]) / dt**2 - 4 * v / dt - a
        v = v_new
    acc_abs = -(c * np.gradient(x, dt, axis=0) + k * x)
    return x, acc_abs


def _should_flake(scenario, flaky_dir) -> bool:
    os.makedirs(flaky_dir, exist_ok=True)
    marker = os.path.join(flaky_dir, hashlib.sha256(scenario.to_toml().encode()).hexdigest()[:16])
    try:
        fd = os.open(marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return False
    os.close(fd)
    return True


def simulate(scenario, *, sleep_s: float = 0.0, dt_s: float = 0.01, duration_s: float | None = None,
             envelope_s: tuple[float, float] = (0.8, 1.0), fail_above_pga_g: float | None = None,
             diverge_above_pga_g: float | None = None, flaky_dir: str | None = None,
             flaky_above_pga_g: float = 0.0, crash_dir: str | None = None) -> xr.Dataset:
    """One stand-in run: an xarray.Dataset with ``lwrrd``, ``wheel_normal_force`` (time, wheel) and
    ``carbody_acceleration`` (time, vehicle, direction), attributes ``status``, ``scenario``, ``wall_time_s``.

    sleep_s : s, extra wall time (to model an expensive run in scheduling tests)
    dt_s, duration_s : the stand-in's own time axis (default 0.01 s; duration from solver.duration_s if a number,
        else 3 s) so it stays cheap whatever the scenario's solver settings
    fail_above_pga_g : raise StandInFailure when the lateral PGA exceeds this (g)
    diverge_above_pga_g : return status "diverged" and NaN responses when the lateral PGA exceeds this (g)
    flaky_dir : fail the first attempt at each scenario with lateral PGA > flaky_above_pga_g (a marker file
        in this directory remembers the attempt across processes), succeed afterwards
    crash_dir : like ``flaky_dir`` but the first attempt kills its whole process (``os._exit``), as a worker
        dying mid-task would
    """
    start = time.perf_counter()
    _, lat, _ = _pga(scenario)
    if fail_above_pga_g is not None and lat > fail_above_pga_g:
        raise StandInFailure(f"stand-in told to fail: lateral PGA {lat:.4g} g > {fail_above_pga_g} g")
    if flaky_dir is not None and lat > flaky_above_pga_g and _should_flake(scenario, flaky_dir):
        raise StandInFailure("stand-in flaky failure (first attempt)")
    if crash_dir is not None and lat > flaky_above_pga_g and _should_flake(scenario, crash_dir):
        os._exit(13)
    if sleep_s > 0:
        time.sleep(sleep_s)
    t = _time_axis(scenario, duration_s, dt_s)
    x, acc = _response(scenario, t, envelope_s)
    status = "ok"
    if diverge_above_pga_g is not None and lat > diverge_above_pga_g:
        status = f"diverged: stand-in told to diverge at lateral PGA {lat:.4g} g"
        x = np.full_like(x, np.nan)
        acc = np.full_like(acc, np.nan)
    n_cars = x.shape[1]
    ws = 1.0 + 0.05 * np.tile(np.repeat(np.arange(WHEELSETS_PER_CAR), 2), n_cars)
    car = np.repeat(np.arange(n_cars), WHEELSETS_PER_CAR * 2)
    sign = np.tile([1.0, -1.0], n_cars * WHEELSETS_PER_CAR)
    y = 0.05 * x[:, car, 0] * ws  # wheelset lateral displacement relative to the rail, m
    lwrrd = np.clip(sign * y + 8.0 * y * y, 0.0, None)
    roll = 0.6 * acc[:, car, 0] / G * sign
    normal = np.clip(STATIC_WHEEL_LOAD_N * (1.0 - acc[:, car, 1] / G * 0.5 - roll), 0.0, None)
    ds = xr.Dataset(
        {
            "lwrrd": (("time", "wheel"), lwrrd, schema.spec("lwrrd").attrs()),
            "wheel_normal_force": (("time", "wheel"), normal, schema.spec("wheel_normal_force").attrs()),
            "carbody_acceleration": (("time", "vehicle", "direction"), acc,
                                     schema.spec("carbody_acceleration").attrs()),
        },
        coords=_coords(scenario, t),
    )
    ds.attrs.update({
        "status": status, "simulator": "tbcstudy.study.standin:simulate", "scenario": scenario.to_toml(),
        "content_hash": scenario.content_hash(), "wall_time_s": time.perf_counter() - start,
    })
    return ds


def template(scenario, **options) -> xr.Dataset:
    """The output's structure (variables, dims, coords) without sleeping or failing."""
    options = {k: v for k, v in options.items() if k in ("dt_s", "duration_s", "envelope_s")}
    return simulate(scenario, **options)


def outputs(scenario, **options) -> tuple[str, ...]:
    """The time-dependent variables a stand-in run returns."""
    return ("lwrrd", "wheel_normal_force", "carbody_acceleration")


def estimate(scenario, *, dt_s: float = 0.01, duration_s: float | None = None, sleep_s: float = 0.0,
             **options) -> dict:
    """Size and cost of one stand-in run (same keys as ``tbcstudy.api.estimate``)."""
    samples = _time_axis(scenario, duration_s, dt_s).size
    n_cars = _n_cars(scenario)
    values = {"lwrrd": 2 * WHEELSETS_PER_CAR * n_cars, "wheel_normal_force": 2 * WHEELSETS_PER_CAR * n_cars,
              "carbody_acceleration": 2 * n_cars}
    return {"steps": samples - 1, "samples": samples, "values_per_sample": values,
            "memory_bytes": 4 * 8 * samples * sum(values.values()), "seconds": float(sleep_s) + 0.01}


simulate.template = template
simulate.outputs = outputs
simulate.estimate = estimate
