"""Scenario files: TOML -> frozen, validated dataclasses (INTERFACE.md "Scenario file").

Every error is raised before any computation as :class:`ScenarioError`, whose message names the file, the dotted
key path, the offending value and what is allowed. A section constructed directly (``SolverSpec(dt_s=-1)``) is
checked the same way. Loading a scenario also builds its typed model (:func:`tbcstudy.core.model.build.build_model`:
the library entries it names, read once), so the rules that need the library are checked at load too; the
builders take that model, not the scenario.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from types import MappingProxyType
from typing import Any

from tbcstudy.core import params
from tbcstudy.core.constants import COMPONENTS, DIRECTIONS, G_M_PER_S2
from tbcstudy.core.excitation.ground_motion import EXCITATION_MODELS
from tbcstudy.core.model.build import build_model, max_contact_dt_s
from tbcstudy.core.model.errors import ScenarioError
from tbcstudy.core.model.parts import Contact, Train

__all__ = ["ScenarioError", "Scenario", "load_scenario", "from_mapping", "parse_set_options", "max_contact_dt_s",
           "SECTIONS", "G_M_PER_S2"]

SITE_CLASSES = ("I", "II", "III", "IV")
STANDARDS = ("china", "europe", "japan", "usa")
HSLM_NAMES = tuple(f"A{i}" for i in range(1, 11))


# ---------------------------------------------------------------------------------------------------------------
# Field declarations: each section field carries how it is checked (kind, choices, range) in its metadata.


def _f(default, *, kind, choices=None, lo=None, hi=None, lo_open=False, doc="", allow_none=False):
    meta = {"kind": kind, "choices": choices, "lo": lo, "hi": hi, "lo_open": lo_open, "doc": doc,
            "allow_none": allow_none}
    if isinstance(default, list | dict):
        return field(default_factory=lambda d=default: type(d)(d), metadata=meta)
    return field(default=default, metadata=meta)


class _Section:
    """Every field checked against its declaration at construction (``SolverSpec(dt_s=-1)`` raises
    ScenarioError naming the section, the field, the value and the allowed range); values are normalised
    (numbers to float or int, lists to tuples)."""

    def __post_init__(self):
        section = SECTION_NAMES.get(type(self).__name__, type(self).__name__)
        for f in fields(self):
            if "kind" not in f.metadata:
                continue
            v = _check_value(getattr(self, f.name), f.metadata, type(self).__name__, f"{section}.{f.name}")
            object.__setattr__(self, f.name, v)


@dataclass(frozen=True)
class PGA(_Section):
    """Peak ground accelerations of the three components, in g."""

    longitudinal: float = _f(0.41, kind="float", lo=0.0, hi=3.0)
    lateral: float = _f(0.41, kind="float", lo=0.0, hi=3.0)
    vertical: float = _f(0.17, kind="float", lo=0.0, hi=3.0)

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.longitudinal, self.lateral, self.vertical)


@dataclass(frozen=True)
class TrainSpec(_Section):
    model: str = _f("multibody", kind="str", choices=Train.MODELS)
    vehicles: tuple = _f(("ice3_motor", "ice3_trailer", "ice3_trailer", "ice3_motor"), kind="names:vehicle")
    speed_kmh: float = _f(250.0, kind="float", lo=0.0, hi=600.0)
    hslm: str | None = _f(None, kind="str", choices=HSLM_NAMES, allow_none=True)
    axle_loads_kN: tuple | None = _f(None, kind="floats", lo=0.0, allow_none=True)
    axle_positions_m: tuple | None = _f(None, kind="floats", lo=0.0, allow_none=True)
    bump_stops: bool = _f(True, kind="bool", doc="lateral bump stops of the secondary suspension (multibody)")
    secondary_pendulum_stiffness: bool = _f(True, kind="bool",
                                            doc="the air springs' geometric (pendulum) stiffness (multibody)")

    @property
    def speed_m_per_s(self) -> float:
        return self.speed_kmh / 3.6


@dataclass(frozen=True)
class BridgeSpec(_Section):
    spans: int = _f(3, kind="int", lo=1, hi=200)
    span_length_m: float = _f(32.0, kind="float", lo=1.0, hi=200.0, lo_open=True)
    girder: str = _f("box_girder_32m", kind="name:bridge")
    pier: str = _f("pier_32m_hsr", kind="name:pier")
    bearing: str = _f("bearing_32m_hsr", kind="name:bearing")
    pier_height_m: float | None = _f(None, kind="float", lo=0.5, hi=150.0, allow_none=True,
                                     doc="None: the calibrated default of the pier library entry")
    rigid_piers: bool = _f(False, kind="bool")
    damping_ratio: float = _f(0.05, kind="float", lo=0.0, hi=0.5)
    rayleigh_upper_hz: float = _f(30.0, kind="float", lo=0.1, hi=1000.0, lo_open=True,
                                  doc="omega_j / 2 pi of eq. 7: the highest excitation frequency of interest")
    element_length_m: float = _f(3.2, kind="float", lo=0.05, hi=3.2)
    overrides: dict = _f({}, kind="overrides", doc="girder parameter -> value, e.g. {E_Pa = 3.3e10}")

    @property
    def length_m(self) -> float:
        return self.spans * self.span_length_m


@dataclass(frozen=True)
class TrackSpec(_Section):
    model: str = _f("crts2_slab", kind="str", choices=("crts2_slab", "none"))
    irregularity: str = _f("german_low", kind="str", choices=("german_low", "german_high", "none"))
    irregularity_seed: int = _f(1, kind="int", lo=0)
    irregularity_wavelength_m: tuple = _f((1.0, 80.0), kind="band", lo=0.01, hi=1000.0)
    fastener_spacing_m: float = _f(0.65, kind="float", lo=0.3, hi=1.0)
    approach_length_m: float | None = _f(None, kind="float", lo=0.0, hi=5000.0, allow_none=True,
                                         doc="None: the train length plus 50 m")
    local_dynamics: bool = _f(True, kind="bool",
                              doc="the rail's local dynamics under each wheel (tbcstudy.core.structure.local_track); "
                                  "false: the wheels run on the modal (girder-following, locally rigid) track")


@dataclass(frozen=True)
class EarthquakeSpec(_Section):
    model: str = _f("clough_penzien", kind="str", choices=EXCITATION_MODELS)
    site_class: str = _f("II", kind="str", choices=SITE_CLASSES)
    pga_g: PGA = field(default_factory=PGA, metadata={"kind": "pga"})
    seed: int = _f(1, kind="int", lo=0)
    start: Any = _f("train_enters_bridge", kind="start")
    omega_f_ratio: float = _f(0.1, kind="float", lo=0.1, hi=0.2, doc="omega_f / omega_g (seed: 0.1-0.2)")
    duration_s: float = _f(20.0, kind="float", lo=0.1, hi=600.0, lo_open=True,
                           doc="length of the synthesized ground motion (its envelope time)")
    record_file: dict | None = _f(None, kind="record", allow_none=True,
                                  doc="component -> path of a PEER .AT2 or two-column CSV")
    record_unit: str = _f("g", kind="str", choices=("g", "m/s2", "cm/s2"))
    sine_frequency_hz: float = _f(0.8, kind="float", lo=0.0, hi=100.0, lo_open=True)
    sine_amplitude_m: float = _f(0.105, kind="float", lo=0.0, hi=2.0)
    sine_direction: str = _f("lateral", kind="str", choices=DIRECTIONS)


@dataclass(frozen=True)
class ContactSpec(_Section):
    model: str = _f("detailed", kind="str", choices=Contact.MODELS)
    friction: float = _f(0.3, kind="float", lo=0.0, hi=1.0, lo_open=True)
    wheel_profile: str = _f("lma", kind="str", choices=("lma",))


@dataclass(frozen=True)
class IndicesSpec(_Section):
    standard: str = _f("china", kind="str", choices=STANDARDS)
    lwrrd_threshold_m: float = _f(0.020, kind="float", lo=0.0, hi=0.1, lo_open=True,
                                  doc="derailment threshold of the LWRRD (seed Sec. 3.3: 20 mm); reaching it is a "
                                      "derailment event that ends the run")
    lwrrd_reduced_threshold_m: float = _f(0.010, kind="float", lo=0.0, hi=0.1, lo_open=True,
                                          doc="the seed's reduced LWRRD threshold (Sec. 4.3: 10 mm), reported only")


# The solver's defaults (issue 15): Zhai's explicit scheme at 2.5e-4 s. Against implicit Newmark at 5e-5 s it
# moves peak LWRRD by at most 8.4e-4 and the car-body acceleration by 2.2e-4 (results/step_size.md, made by
# workflows/solver_acceptance.py; README "Solver"), and it runs 1.8 times faster than Newmark at the same step.
# 2.5e-4 s is below the model's own contact limit (build.max_contact_dt_s, 2.79e-4 s for the ICE-3) and keeps the
# 2 kHz output grid (stride 2).
DEFAULT_DT_S = 2.5e-4
DEFAULT_SCHEME = "zhai"


@dataclass(frozen=True)
class SolverSpec(_Section):
    dt_s: float = _f(DEFAULT_DT_S, kind="float", lo=0.0, hi=0.01, lo_open=True,
                     doc="time step; the default is chosen by the step-size study of "
                         "workflows/solver_acceptance.py (halving it moves peak LWRRD and car-body "
                         "acceleration by < 0.1 %); 1e-4 s resolves the wheel-load impact peaks better")
    duration_s: Any = _f("until_train_leaves_bridge", kind="duration")
    scheme: str = _f(DEFAULT_SCHEME, kind="str", choices=("newmark", "zhai"),
                     doc="zhai (default: explicit, one force evaluation a step; the track's local dynamics "
                         "under the wheels stay implicit inside it) or newmark (implicit, Newton iteration)")
    tolerance: float = _f(1.0e-5, kind="float", lo=0.0, hi=1.0, lo_open=True)
    max_iterations: int = _f(20, kind="int", lo=1, hi=1000)


SECTIONS = {
    "train": TrainSpec, "bridge": BridgeSpec, "track": TrackSpec, "earthquake": EarthquakeSpec,
    "contact": ContactSpec, "indices": IndicesSpec, "solver": SolverSpec,
}
SECTION_NAMES = {cls.__name__: name for name, cls in SECTIONS.items()} | {"PGA": "earthquake.pga_g"}


# ---------------------------------------------------------------------------------------------------------------
# Checking one value against its declaration.


def _check_number(v, meta, src, key, *, integer=False):
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ScenarioError(src, key, v, "expected an integer" if integer else "expected a number")
    if integer and not (isinstance(v, int) or float(v).is_integer()):
        raise ScenarioError(src, key, v, "expected an integer")
    v = int(v) if integer else float(v)
    if not math.isfinite(v):
        raise ScenarioError(src, key, v, "expected a finite number")
    lo, hi = meta.get("lo"), meta.get("hi")
    if lo is not None and (v < lo or (meta.get("lo_open") and v == lo)):
        op = ">" if meta.get("lo_open") else ">="
        rng = f"{op} {lo}" + (f" and <= {hi}" if hi is not None else "")
        raise ScenarioError(src, key, v, f"allowed: {rng}")
    if hi is not None and v > hi:
        raise ScenarioError(src, key, v, f"allowed: <= {hi}" + (f" and >= {lo}" if lo is not None else ""))
    return v


def _check_value(v, meta, src, key):
    kind = meta["kind"]
    if v is None:
        if meta.get("allow_none"):
            return None
        raise ScenarioError(src, key, v, "a value is required")
    if kind == "float":
        return _check_number(v, meta, src, key)
    if kind == "int":
        return _check_number(v, meta, src, key, integer=True)
    if kind == "bool":
        if not isinstance(v, bool):
            raise ScenarioError(src, key, v, "expected true or false")
        return v
    if kind == "str":
        if not isinstance(v, str) or (meta["choices"] and v not in meta["choices"]):
            raise ScenarioError(src, key, v, f"allowed: {', '.join(map(repr, meta['choices']))}")
        return v
    if kind.startswith("name:"):
        lib_kind = kind.split(":", 1)[1]
        allowed = params.names(lib_kind)
        if v not in allowed:
            raise ScenarioError(src, key, v, f"allowed {lib_kind} names from the parameter library: "
                                             f"{', '.join(allowed) or '(none)'}")
        return v
    if kind == "names:vehicle":
        if isinstance(v, str) or not isinstance(v, list | tuple) or not v:
            raise ScenarioError(src, key, v, "expected a non-empty list of vehicle names")
        allowed = params.names("vehicle")
        for i, name in enumerate(v):
            if name not in allowed:
                raise ScenarioError(src, f"{key}[{i}]", name,
                                    f"allowed vehicle names from the parameter library: {', '.join(allowed)}")
        return tuple(v)
    if kind == "floats":
        if isinstance(v, str) or not isinstance(v, list | tuple) or not v:
            raise ScenarioError(src, key, v, "expected a non-empty list of numbers")
        return tuple(_check_number(x, meta, src, f"{key}[{i}]") for i, x in enumerate(v))
    if kind == "band":
        if isinstance(v, str) or not isinstance(v, list | tuple) or len(v) != 2:
            raise ScenarioError(src, key, v, "expected [shortest, longest] wavelength in m")
        band = tuple(_check_number(x, meta, src, f"{key}[{i}]") for i, x in enumerate(v))
        if band[0] >= band[1]:
            raise ScenarioError(src, key, list(v), "the shortest wavelength must be below the longest")
        return band
    if kind == "start":
        if v == "train_enters_bridge":
            return v
        if isinstance(v, str):
            raise ScenarioError(src, key, v, "allowed: 'train_enters_bridge' or a time in seconds")
        return _check_number(v, {"lo": -1e4, "hi": 1e4}, src, key)
    if kind == "duration":
        if v == "until_train_leaves_bridge":
            return v
        if isinstance(v, str):
            raise ScenarioError(src, key, v, "allowed: 'until_train_leaves_bridge' or a number of seconds > 0")
        return _check_number(v, {"lo": 0.0, "lo_open": True, "hi": 1e4}, src, key)
    if kind == "pga":
        if isinstance(v, PGA):
            return v
        if isinstance(v, int | float) and not isinstance(v, bool):
            x = _check_number(v, {"lo": 0.0, "hi": 3.0}, src, key)
            return PGA(x, x, x)
        if not isinstance(v, Mapping):
            raise ScenarioError(src, key, v, "expected {longitudinal = g, lateral = g, vertical = g}")
        return _build(PGA, v, src, key)
    if kind == "record":
        if isinstance(v, str):  # one file for every component (INTERFACE.md: record_file = "x.AT2")
            return MappingProxyType(dict.fromkeys(COMPONENTS, v))
        if not isinstance(v, Mapping):
            raise ScenarioError(src, key, v, f"expected a table component -> file path, components {COMPONENTS}")
        out = {}
        for comp, path in v.items():
            if comp not in COMPONENTS:
                raise ScenarioError(src, f"{key}.{comp}", path, f"allowed components: {', '.join(COMPONENTS)}")
            if not isinstance(path, str):
                raise ScenarioError(src, f"{key}.{comp}", path, "expected a file path")
            out[comp] = path
        return MappingProxyType(out)
    if kind == "overrides":
        if not isinstance(v, Mapping):
            raise ScenarioError(src, key, v, "expected a table of girder parameter -> number")
        out = {}
        for name, x in v.items():
            out[name] = _check_number(x, {}, src, f"{key}.{name}")
        return MappingProxyType(out)
    raise AssertionError(f"unknown field kind {kind}")  # a programming error, not user input


def _build(cls, mapping: Mapping[str, Any], src: str, path: str):
    known = {f.name: f for f in fields(cls)}
    unknown = [k for k in mapping if k not in known]
    if unknown:
        k = unknown[0]
        raise ScenarioError(src, f"{path}.{k}", mapping[k], f"unknown key; allowed keys of [{path}]: "
                                                            f"{', '.join(known)}")
    kwargs = {}
    for name, f in known.items():
        if name in mapping:
            kwargs[name] = _check_value(mapping[name], f.metadata, src, f"{path}.{name}")
    return cls(**kwargs)


# ---------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Scenario:
    """One deterministic run: train, bridge, track, earthquake, contact, indices and solver settings."""

    train: TrainSpec = field(default_factory=TrainSpec)
    bridge: BridgeSpec = field(default_factory=BridgeSpec)
    track: TrackSpec = field(default_factory=TrackSpec)
    earthquake: EarthquakeSpec = field(default_factory=EarthquakeSpec)
    contact: ContactSpec = field(default_factory=ContactSpec)
    indices: IndicesSpec = field(default_factory=IndicesSpec)
    solver: SolverSpec = field(default_factory=SolverSpec)
    source: str = field(default="<mapping>", compare=False)
    base_dir: str = field(default=".", compare=False)

    # -- serialisation -------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """Canonical plain mapping (lists, no None), the input of :meth:`content_hash` and TOML output."""
        return {name: _plain(getattr(self, name)) for name in SECTIONS}

    def to_toml(self) -> str:
        return _to_toml(self.to_dict())

    def content_hash(self) -> str:
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

    def replace(self, **dotted: Any) -> Scenario:
        """A new validated scenario with ``{"section.key": value}`` (or ``section__key=value``) replaced."""
        data = self.to_dict()
        for key, value in dotted.items():
            _set_dotted(data, key.replace("__", "."), value, self.source)
        return from_mapping(data, source=self.source, base_dir=self.base_dir)

    # -- derived quantities (from the typed model, built once per scenario) ------------------------------
    def model(self):
        """The typed model of this scenario (:func:`tbcstudy.core.model.build.build_model`)."""
        return build_model(self)

    @property
    def axle_offsets_m(self) -> tuple[float, ...]:
        """Each axle's distance behind the first axle (m), from the vehicles' geometry or the load model."""
        return build_model(self).train.axle_offsets_m

    @property
    def train_length_m(self) -> float:
        """Distance from the first to the last axle (m)."""
        return build_model(self).train.length_m

    def duration(self) -> float:
        """Simulated time (s); 'until_train_leaves_bridge' = the last axle leaves the last span."""
        return build_model(self).duration_s

    def n_steps(self) -> int:
        return build_model(self).n_steps()

    def time_axis(self):
        return build_model(self).time_axis()

    def earthquake_start_s(self) -> float:
        s = self.earthquake.start
        return 0.0 if s == "train_enters_bridge" else float(s)

    def approach_length_m(self) -> float:
        track = build_model(self).track
        if track is not None:
            return track.approach_length_m
        a = self.track.approach_length_m
        return build_model(self).train.length_m + 50.0 if a is None else float(a)

    def resolve_path(self, path: str) -> str:
        return path if os.path.isabs(path) else os.path.join(self.base_dir, path)


def _plain(obj):
    if dataclasses.is_dataclass(obj):
        return {f.name: _plain(getattr(obj, f.name)) for f in fields(obj) if getattr(obj, f.name) is not None}
    if isinstance(obj, Mapping):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, tuple | list):
        return [_plain(v) for v in obj]
    return obj


def _set_dotted(data: dict, key: str, value: Any, src: str) -> None:
    parts = key.split(".")
    if parts[0] not in SECTIONS or len(parts) < 2:
        raise ScenarioError(src, key, value, f"unknown key; sections: {', '.join(SECTIONS)}")
    node = data
    for p in parts[:-1]:
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}
        elif not isinstance(nxt, dict):
            raise ScenarioError(src, key, value, f"{p} is not a table")
        node = nxt
    node[parts[-1]] = value


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else ("nan" if math.isnan(v) else ("inf" if v > 0 else "-inf"))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _to_toml(data: Mapping[str, Any]) -> str:
    lines = []
    for section, table in data.items():
        lines.append(f"[{section}]")
        for k, v in table.items():
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


def _parse_override_value(text: str) -> Any:
    """A ``--set key=VALUE`` value: TOML syntax (numbers, true/false, lists, quoted strings) or a bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def from_mapping(data: Mapping[str, Any], *, source: str = "<mapping>", base_dir: str = ".") -> Scenario:
    if not isinstance(data, Mapping):
        raise ScenarioError(source, "<top>", type(data).__name__, "expected a table of sections")
    unknown = [k for k in data if k not in SECTIONS]
    if unknown:
        raise ScenarioError(source, unknown[0], data[unknown[0]],
                            f"unknown section; allowed: {', '.join(SECTIONS)}")
    built = {}
    for name, cls in SECTIONS.items():
        table = data.get(name, {})
        if not isinstance(table, Mapping):
            raise ScenarioError(source, name, table, "expected a table")
        built[name] = _build(cls, table, source, name)
    scenario = Scenario(**built, source=source, base_dir=base_dir)
    _check_consistency(scenario)
    return scenario


def _check_consistency(s: Scenario) -> None:
    """Cross-field rules, checked before any computation."""
    src = s.source
    t = s.train
    if t.model == "moving_loads":
        given = [t.hslm is not None, t.axle_loads_kN is not None]
        if t.axle_loads_kN is not None or t.axle_positions_m is not None:
            if t.axle_loads_kN is None or t.axle_positions_m is None:
                raise ScenarioError(src, "train.axle_positions_m", t.axle_positions_m,
                                    "axle_loads_kN and axle_positions_m are given together")
            if len(t.axle_loads_kN) != len(t.axle_positions_m):
                raise ScenarioError(src, "train.axle_positions_m", list(t.axle_positions_m),
                                    f"one position per axle load ({len(t.axle_loads_kN)} loads)")
            if t.axle_positions_m[0] != 0.0 or any(b < a for a, b in zip(t.axle_positions_m,
                                                                         t.axle_positions_m[1:], strict=False)):
                raise ScenarioError(src, "train.axle_positions_m", list(t.axle_positions_m),
                                    "distances behind the first axle: starting at 0.0, non-decreasing")
        if all(given):
            raise ScenarioError(src, "train.hslm", t.hslm, "give either hslm or axle_loads_kN, not both")
    else:
        for key in ("hslm", "axle_loads_kN", "axle_positions_m"):
            if getattr(t, key) is not None:
                raise ScenarioError(src, f"train.{key}", getattr(t, key),
                                    "only used with train.model = 'moving_loads'")
    if t.model == "multibody" and t.speed_kmh == 0.0 and s.solver.duration_s == "until_train_leaves_bridge":
        raise ScenarioError(src, "solver.duration_s", s.solver.duration_s,
                            "a train with speed_kmh = 0 never leaves the bridge: give a number of seconds")
    if s.earthquake.model == "record":
        rec = s.earthquake.record_file
        if not rec:
            raise ScenarioError(src, "earthquake.record_file", rec,
                                "earthquake.model = 'record' needs a record file per component")
        for comp, path in rec.items():
            full = s.resolve_path(path)
            if not os.path.isfile(full):
                raise ScenarioError(src, f"earthquake.record_file.{comp}", path, f"no such file ({full})")
    if s.indices.lwrrd_reduced_threshold_m > s.indices.lwrrd_threshold_m:
        raise ScenarioError(src, "indices.lwrrd_reduced_threshold_m", s.indices.lwrrd_reduced_threshold_m,
                            f"at most indices.lwrrd_threshold_m ({s.indices.lwrrd_threshold_m} m)")
    if s.bridge.element_length_m > s.bridge.span_length_m:
        raise ScenarioError(src, "bridge.element_length_m", s.bridge.element_length_m,
                            f"at most the span length ({s.bridge.span_length_m} m)")
    # the rules that need the library (girder overrides, the contact time step, the train geometry, the
    # excitation's entries and record files) are checked by building the typed model now
    build_model(s)


def load_scenario(path_or_mapping: str | os.PathLike | Mapping[str, Any], **overrides: Any) -> Scenario:
    """Load and validate a scenario from a TOML file or a mapping; ``overrides`` are dotted keys.

    >>> s = load_scenario("workflows/configs/sec44.toml", **{"train.speed_kmh": 300.0})
    """
    if isinstance(path_or_mapping, Mapping):
        source, base_dir, data = "<mapping>", ".", dict(path_or_mapping)
    else:
        p = Path(path_or_mapping)
        source, base_dir = str(p), str(p.parent)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise ScenarioError(source, "<file>", str(p), f"cannot be read ({exc.strerror})") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(source, "<file>", str(p), f"not valid TOML ({exc})") from None
    data = json.loads(json.dumps(data))  # deep copy into plain lists/dicts before overrides
    for key, value in overrides.items():
        _set_dotted(data, key.replace("__", "."), value, source)
    return from_mapping(data, source=source, base_dir=base_dir)


def parse_set_options(items: list[str], source: str = "--set") -> dict[str, Any]:
    """``["a.b=1", ...]`` from the CLI -> ``{"a.b": 1}`` with TOML-typed values."""
    out = {}
    for item in items or []:
        if "=" not in item:
            raise ScenarioError(source, item, item, "expected KEY=VALUE, e.g. train.speed_kmh=300")
        key, text = item.split("=", 1)
        out[key.strip()] = _parse_override_value(text.strip())
    return out
