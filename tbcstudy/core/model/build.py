"""``build_model(scenario) -> Model``: the scenario file and the parameter library, read once, as typed parts.

This is the one module (beside ``core.params`` itself) that looks library entries up: every builder below it
(``core.vehicle``, ``core.structure``, ``core.excitation``, the input half of ``core.simulate``) takes the
parts of :mod:`tbcstudy.core.model.parts` it needs. Every scenario default is resolved here (the pier height,
the approach length, the girder overrides, the earthquake start, the duration) and every cross-field rule that
needs the library is checked here, before any computation, as a :class:`ScenarioError` naming the file, the key
path, the value and what is allowed.

The scenario is read by attribute (the sections of ``core.model.scenario``), so this module does not import the
file reader, which calls :func:`build_model` to validate a scenario at load.
"""

from __future__ import annotations

import math
import os
import stat
from functools import cache
from typing import Any

from tbcstudy.core import params
from tbcstudy.core.contact.geometry import ContactProfile
from tbcstudy.core.contact.hertz import hertz_G
from tbcstudy.core.excitation import ground_motion as gm
from tbcstudy.core.excitation import records as _records
from tbcstudy.core.excitation.irregularity import GermanPSD, Irregularity
from tbcstudy.core.model.errors import ScenarioError
from tbcstudy.core.model.parts import (
    Bearing,
    Bridge,
    Car,
    Contact,
    Girder,
    LoadModel,
    Model,
    Outputs,
    Pier,
    Rail,
    Track,
    TrackBridge,
    TrackProperties,
    Train,
    train_layout,
)

__all__ = ["build_model", "read_car", "read_cars", "read_load_model", "read_girder", "read_pier", "read_bearing",
           "read_track", "read_rail", "read_irregularity_psd", "read_site", "read_envelope", "read_standard",
           "max_contact_dt_s", "APPROACH_MARGIN_M", "RAIL", "NO_TRACK_GAUGE_FROM"]

APPROACH_MARGIN_M = 50.0      # default approach length = the train's length plus this (track.approach_length_m)
RAIL = "chn60"                # the rail of the slab track (the library's only rail)
NO_TRACK_GAUGE_FROM = "crts2_slab"   # track.model = "none": the running lines keep this track's gauge


# ---------------------------------------------------------------------------------------------------------------
# Library readers: one entry -> one typed part (cached: entries are immutable)


def _part(cls, name: str, kind: str, **overrides):
    return cls.from_values(name, {**params.get(name, kind=kind).values(), **overrides})


@cache
def read_car(name: str) -> Car:
    return _part(Car, name, "vehicle")


def read_cars(names) -> tuple[Car, ...]:
    return tuple(read_car(n) for n in names)


@cache
def read_load_model(hslm: str) -> LoadModel:
    """The HSLM train ``hslm`` ("A1".."A10")."""
    return _part(LoadModel, f"hslm_{hslm.lower()}", "load_model")


@cache
def _girder_entry(name: str) -> params.Entry:
    return params.get(name, kind="bridge")


def read_girder(name: str, overrides: dict | None = None, *, source: str = "<scenario>") -> Girder:
    """The girder ``name`` with ``overrides`` (parameter -> value) applied; each override must name one of the
    entry's parameters (ScenarioError naming ``bridge.overrides.<name>`` otherwise)."""
    e = _girder_entry(name)
    for key, value in dict(overrides or {}).items():
        if key not in e:
            raise ScenarioError(source, f"bridge.overrides.{key}", value,
                                f"not a parameter of girder {name!r}; allowed: {', '.join(e.parameters)}")
    return Girder.from_values(name, {**e.values(), **dict(overrides or {})})


@cache
def read_pier(name: str) -> Pier:
    return _part(Pier, name, "pier")


@cache
def read_bearing(name: str) -> Bearing:
    return _part(Bearing, name, "bearing")


@cache
def read_track(name: str) -> TrackProperties:
    return _part(TrackProperties, name, "track")


@cache
def read_rail(name: str = RAIL) -> Rail:
    return _part(Rail, name, "rail")


@cache
def read_irregularity_psd(name: str) -> GermanPSD:
    e = params.get(name, kind="irregularity")
    return GermanPSD(e["Av_m2_rad_per_m"], e["Aa_m2_rad_per_m"], e["Ag_m2_rad_per_m"], e["Omega_c_rad_per_m"],
                     e["Omega_r_rad_per_m"], e["Omega_s_rad_per_m"], e["b_m"])


def site_classes() -> tuple[str, ...]:
    return tuple(params.get(n).metadata.get("site_class") for n in params.names("site"))


@cache
def read_site(site_class: str) -> gm.Site:
    e = params.get(f"site_{site_class}", kind="site")
    return gm.Site(site_class, float(e["omega_g_rad_per_s"]), float(e["zeta_g"]))


@cache
def read_envelope(name: str = "clough_penzien_envelope") -> gm.CloughPenzienEnvelope:
    e = params.get(name, kind="envelope")
    return gm.CloughPenzienEnvelope(e["decay_a_1_per_s"], e["decay_b_1_per_s"], e["S0z_over_S0y"],
                                    e["cutoff_frequency_hz"], int(e["baseline_basis_functions"]),
                                    e["omega_f_ratio_min"], e["omega_f_ratio_max"])


@cache
def read_standard(name: str) -> dict[str, float]:
    """Limits of a standard: ``qp_limit``, ``offload_limit``, ``lwrrd_limit_m``."""
    e = params.get(name, kind="standard")
    return {"qp_limit": float(e["qp_limit_1"]), "offload_limit": float(e["offload_limit_1"]),
            "lwrrd_limit_m": float(e.get("lwrrd_limit_m", 0.020))}


@cache
def read_contact_profile(name: str, wheel_radius_m: float, half_contact_distance_b0_m: float,
                         friction: float | None) -> ContactProfile:
    return ContactProfile.from_library(name, wheel_radius_m=wheel_radius_m,
                                       half_contact_distance_b0_m=half_contact_distance_b0_m, friction=friction)


def max_contact_dt_s(vehicles) -> float:
    """The largest dt that resolves the wheel-rail contact: 1/20 of the Hertz contact period.

    vehicles : car names or :class:`Car` parts. The period uses the linearised Hertz stiffness at the static
    wheel load (G of the worn LMA wheel, Zhai's simplified formula) and half a wheelset's mass; 20 steps per
    period keeps the average-acceleration scheme's period error below 1 % (its relative period elongation is
    (omega dt)^2 / 12).
    """
    worst = math.inf
    for car in {read_car(v) if isinstance(v, str) else v for v in vehicles}:
        g_hertz = float(hertz_G(car.wheel_radius_m))
        load = car.static_wheel_load_N
        k_lin = 1.5 / g_hertz ** 1.5 * (g_hertz * load ** (2.0 / 3.0)) ** 0.5
        period = 2.0 * math.pi * math.sqrt(0.5 * car.wheelset_mass_kg / k_lin)
        worst = min(worst, period / 20.0)
    return worst


# ---------------------------------------------------------------------------------------------------------------
# The scenario -> Model


def _train(s) -> Train:
    t = s.train
    speed_m_per_s = t.speed_kmh / 3.6
    if t.model == "moving_loads" and t.hslm is not None:
        offsets, loads = read_load_model(t.hslm).axle_layout()
        return Train("moving_loads", (), speed_m_per_s, tuple(map(float, offsets)), tuple(map(float, loads)))
    if t.model == "moving_loads" and t.axle_loads_kN is not None:
        return Train("moving_loads", (), speed_m_per_s, tuple(float(x) for x in t.axle_positions_m),
                     tuple(float(p) * 1e3 for p in t.axle_loads_kN))
    # the library vehicles (multibody, or their static axle loads as moving loads)
    cars = read_cars(t.vehicles)
    _, axles = train_layout(cars)
    loads = [2.0 * c.static_wheel_load_N for c in cars for _ in range(4)]
    return Train(t.model, cars, speed_m_per_s, tuple(map(float, -axles)), tuple(loads),
                 secondary_pendulum=t.secondary_pendulum_stiffness, bump_stops=t.bump_stops)


def _structure(s, train: Train) -> TrackBridge:
    b, tr = s.bridge, s.track
    pier = read_pier(b.pier)
    girder = read_girder(b.girder, b.overrides, source=s.source)
    bridge = Bridge(b.spans, b.span_length_m, girder, pier, read_bearing(b.bearing),
                    pier.height_m if b.pier_height_m is None else float(b.pier_height_m), b.rigid_piers,
                    b.damping_ratio, b.rayleigh_upper_hz, b.element_length_m)
    if tr.model == "none":
        return TrackBridge(bridge, None, read_track(NO_TRACK_GAUGE_FROM).gauge_m)
    props = read_track(tr.model)
    approach = train.length_m + APPROACH_MARGIN_M if tr.approach_length_m is None else float(tr.approach_length_m)
    track = Track(props, read_rail(), tr.fastener_spacing_m, approach, tr.local_dynamics)
    return TrackBridge(bridge, track, props.gauge_m)


def _duration_s(s, train: Train, bridge: Bridge) -> float:
    d = s.solver.duration_s
    if d == "until_train_leaves_bridge":
        if train.speed_m_per_s <= 0.0:
            raise ScenarioError(s.source, "solver.duration_s", d,
                                "a train standing still never leaves the bridge: give a number of seconds")
        return (bridge.length_m + train.length_m) / train.speed_m_per_s
    return float(d)


def _irregularity(s, train: Train, bridge: Bridge, duration_s: float) -> Irregularity:
    tr = s.track
    allowed = ("none", *params.names("irregularity"))
    if tr.irregularity not in allowed:
        raise ScenarioError(s.source, "track.irregularity", tr.irregularity, f"allowed: {', '.join(allowed)}")
    # the wheels start on the approach (the whole train on the profile at t = 0) and the first axle ends past
    # the bridge end by the train length, or at speed x duration for a given duration
    approach = train.length_m + APPROACH_MARGIN_M if tr.approach_length_m is None else float(tr.approach_length_m)
    first_axle_end = max(bridge.length_m + train.length_m, train.speed_m_per_s * duration_s)
    psd = None if tr.irregularity == "none" else read_irregularity_psd(tr.irregularity)
    try:
        return Irregularity(tr.irregularity, psd, tuple(tr.irregularity_wavelength_m), tr.irregularity_seed,
                            -approach, first_axle_end)
    except ValueError as exc:
        raise ScenarioError(s.source, "track.irregularity_wavelength_m", list(tr.irregularity_wavelength_m),
                            str(exc).split(": ", 1)[-1]) from None


def _resolve(s, path: str) -> str:
    resolve = getattr(s, "resolve_path", None)
    return resolve(path) if resolve is not None else path


RECORD_SUFFIXES = (".at2", ".csv")


def _record_path(src: str, key: str, path: str, resolved: str) -> str:
    """The record file's real path, if it is a regular file named like a record format (PEER ``.AT2`` or a
    two-column ``.csv``): nothing else is opened, so a scenario or study file cannot read arbitrary files
    (``/etc/passwd``, ``/proc/self/environ``) into a run's ground motion and its store."""
    full = os.path.realpath(resolved)
    if not full.lower().endswith(RECORD_SUFFIXES):
        raise ScenarioError(src, key, path, "a record file named *.AT2 (PEER) or *.csv (two columns: time s, "
                            f"acceleration); resolved to {full}")
    try:
        mode = os.stat(full).st_mode
    except OSError as exc:
        raise ScenarioError(src, key, path, f"no such file ({full}: {exc.strerror}; relative paths are relative "
                            "to the scenario file)") from None
    if not stat.S_ISREG(mode):
        raise ScenarioError(src, key, path, f"not a regular file ({full})")
    return full


def _excitation(s):
    eq = s.earthquake
    start = 0.0 if eq.start == "train_enters_bridge" else float(eq.start)
    src = s.source
    if eq.model == "none":
        return gm.NoExcitation()
    if eq.model == "sine":
        try:
            return gm.SineExcitation(eq.sine_frequency_hz, eq.sine_amplitude_m, eq.sine_direction, start)
        except ValueError as exc:
            field = str(exc).split(" = ", 1)[0].split(".")[-1]
            raise ScenarioError(src, f"earthquake.sine_{field}", getattr(eq, f"sine_{field}", None),
                                str(exc).split(": ", 1)[-1]) from None
    pga = tuple(float(v) for v in eq.pga_g.as_tuple())
    if eq.model == "record":
        files = dict(eq.record_file or {})
        if not files:
            raise ScenarioError(src, "earthquake.record_file", eq.record_file,
                                "earthquake.model = 'record' needs a record file (PEER .AT2 or two-column CSV) per "
                                f"component, e.g. {{lateral = 'x.AT2'}}; components: {', '.join(gm.COMPONENTS)}")
        records = {}
        for comp, path in files.items():
            full = _record_path(src, f"earthquake.record_file.{comp}", path, _resolve(s, path))
            try:
                records[comp] = _records.read_record(full, eq.record_unit)
            except _records.RecordError as exc:
                raise ScenarioError(src, f"earthquake.record_file.{comp}", path, str(exc)) from None
        return gm.RecordExcitation(records, pga, start)
    sites = site_classes()
    if eq.site_class not in sites:
        raise ScenarioError(src, "earthquake.site_class", eq.site_class, f"allowed: {', '.join(sites)}")
    env = read_envelope()
    if not (env.omega_f_ratio_min <= eq.omega_f_ratio <= env.omega_f_ratio_max):
        raise ScenarioError(src, "earthquake.omega_f_ratio", eq.omega_f_ratio,
                            f"allowed: {env.omega_f_ratio_min} to {env.omega_f_ratio_max} (seed Sec. 2.7)")
    return gm.CloughPenzienExcitation(read_site(eq.site_class), env, pga, int(eq.seed), eq.omega_f_ratio,
                                      float(eq.duration_s), start)


def _contact(s, train: Train) -> Contact:
    # the contact kernel takes one parameter vector for all wheels: the profile's G depends on the wheel
    # radius, so it is the first car's (the ICE-3 cars share their wheels)
    radius, b0 = ((train.cars[0].wheel_radius_m, train.cars[0].half_contact_distance_b0_m) if train.cars
                  else (ContactProfile.wheel_radius_m, ContactProfile.half_contact_distance_b0_m))
    return Contact(s.contact.model, read_contact_profile(s.contact.wheel_profile, radius, b0, s.contact.friction))


def _outputs(s) -> Outputs:
    ix = s.indices
    return Outputs(ix.standard, **read_standard(ix.standard), lwrrd_threshold_m=ix.lwrrd_threshold_m,
                   lwrrd_reduced_threshold_m=ix.lwrrd_reduced_threshold_m)


def _build(s) -> Model:
    train = _train(s)
    if train.model == "multibody":
        limit = max_contact_dt_s(train.cars)
        if s.solver.dt_s > limit:
            raise ScenarioError(s.source, "solver.dt_s", s.solver.dt_s,
                                f"too coarse to resolve the wheel-rail contact: allowed <= {limit:.3g} s "
                                "(1/20 of the Hertz contact period of the lightest wheelset)")
    structure = _structure(s, train)
    duration = _duration_s(s, train, structure.bridge)
    return Model(train, structure, _contact(s, train), _irregularity(s, train, structure.bridge, duration),
                 _excitation(s), s.solver, _outputs(s), duration, str(getattr(s, "source", "<scenario>")))


_CACHE: dict = {}


def build_model(scenario: Any) -> Model:
    """The typed model of ``scenario`` (a ``Scenario``; a ``Model`` is returned as it is).

    The library is read once per entry; a scenario's model is cached (by its content and where its files are
    resolved), so converting again at each public entry point costs a dictionary look-up.
    """
    if isinstance(scenario, Model):
        return scenario
    key = (scenario.content_hash(), str(getattr(scenario, "source", "")), str(getattr(scenario, "base_dir", "")))
    hit = _CACHE.get(key)
    if hit is None:
        hit = _build(scenario)
        if len(_CACHE) >= 64:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = hit
    return hit
