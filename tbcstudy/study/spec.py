"""Study files: TOML (or a mapping) -> a frozen, validated :class:`Study` (INTERFACE.md "Study file").

Every error is a :class:`StudyError` raised before any run starts; its message names the file, the dotted key
path, the value and what is allowed (exit code 2 in the CLI). Format::

    scenario = "sec44.toml"              # path relative to this file, or an inline [scenario] table
    simulator = "tbcstudy.api:simulate"  # optional: "package.module:function", same contract as simulate()
    seed = 1                             # optional: entropy of the per-run SeedSequence
    seeds_drive = []                     # optional: scenario keys set to each run's seed (e.g. "earthquake.seed")
    [simulator_options]                  # optional keyword arguments of the simulator
    [variables.magnitude]
    distribution = "truncated_gutenberg_richter"   # | "normal" | "lognormal" | "uniform"
    m0 = 6.0
    mu = 9.0
    b = 1.0
    drives = "earthquake.pga_g"          # via attenuation_pga; any other scalar scenario key is set directly
    attenuation = { region = "eastern_active", axis = "major", distance_km = 27.0 }   # or "none": the variable
                                         # is then the lateral PGA itself, in g (uniform or lognormal, >= 0)
    [pem]
    points = 9
    rule = "gauss_hermite"               # | "gauss"
    [monte_carlo]
    samples = 500
    sampling = "random"                  # | "lhs" | "sobol"
    seed = 1
    nested = []                          # lhs only: the earlier sizes of a grown design, e.g. [100] for 100 -> 200
    [outputs]
    variables = ["lwrrd", "carbody_acceleration"]   # default: every time-dependent variable of the simulator
    thresholds = { lwrrd = [0.010, 0.020] }
    density_times_s = [2.5]              # times of the densities (the whole-run peak is always done)
    intensity_measure = "pga"            # the fragility's intensity: "pga" (the run's lateral earthquake.pga_g,
                                         # the record's peak) | "pga_in_window" (the lateral pga_in_window_g of
                                         # the run: the peak while the train is on the bridge)

    [sweep]                              # optional: deterministic values, alone or crossed with the variables
    grid = { "train.speed_kmh" = [200, 250, 300] }          # the product of the lists
    zip = { "earthquake.seed" = [1, 2], "track.irregularity_seed" = [3, 4] }   # equal lengths, row by row

A study needs random variables with [pem], random variables or ``seeds_drive`` with [monte_carlo], or a
[sweep] (alone: one run per sweep point; see tbcstudy.study.sweep).

Parameters of the other distributions: normal (mean, std), lognormal (median, beta = std of ln x),
uniform (lower, upper).

The simulator is code the study runs: a *registered* simulator is a function of a ``tbcstudy.*`` module or an
entry point in the group ``tbcstudy.simulators``; any other ``module:function`` is refused unless the caller
allows it explicitly (``--allow-simulator``, ``load_study(..., allow_simulator=True)``), and the store records
which it was. A study file is read as UTF-8 TOML; TOML dates and times are refused (no study or scenario key
takes one).
"""

from __future__ import annotations

import dataclasses
import importlib
import itertools
import keyword
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from tbcstudy.core.constants import COMPONENTS
from tbcstudy.core.model.errors import ScenarioError  # a leaf: the [sweep] values are checked by the scenario
from tbcstudy.study.coords import RESERVED, coordinate_names
from tbcstudy.study.keys import canonical_json, plain, sha256_hex

DEFAULT_SIMULATOR = "tbcstudy.api:simulate"
PGA_KEY = "earthquake.pga_g"
PGA_COMPONENTS = COMPONENTS            # the three components of earthquake.pga_g

DISTRIBUTIONS = {
    "truncated_gutenberg_richter": {"m0": 6.0, "mu": 9.0, "b": 1.0},
    "normal": {"mean": None, "std": None},
    "lognormal": {"median": None, "beta": None},
    "uniform": {"lower": None, "upper": None},
}
PEM_RULES = ("gauss_hermite", "gauss")
SAMPLINGS = ("random", "lhs", "sobol")
INTENSITY_MEASURES = ("pga", "pga_in_window")
ATTENUATION_DEFAULT = {"region": "eastern_active", "axis": "major", "distance_km": 27.0}
ATTENUATION_REGIONS = ("xinjiang", "qingzang", "eastern_active", "moderate_seismic")
TOP_KEYS = ("name", "description", "scenario", "simulator", "simulator_options", "seed", "seeds_drive",
            "variables", "pem", "monte_carlo", "outputs", "sweep")


class StudyError(ValueError):
    """Bad study input: names the file, the key path, the value and what is allowed."""

    def __init__(self, source: str, key: str, value: Any, allowed: str):
        self.source, self.key, self.value, self.allowed = source, key, value, allowed
        super().__init__(f"{source}: {key} = {value!r}: {allowed}")


@dataclass(frozen=True)
class RandomVariable:
    """One random input: its distribution and the scenario key it drives."""

    name: str
    distribution: str
    parameters: Mapping[str, float]
    drives: str
    attenuation: Mapping[str, Any] | None = None   # None: not the PGA; empty: the PGA itself (no attenuation)

    @property
    def is_direct_pga(self) -> bool:
        """True when the variable is the lateral PGA in g itself (``attenuation = "none"``)."""
        return self.drives == PGA_KEY and self.attenuation is not None and not self.attenuation

    def frozen(self):
        """A scipy.stats-like frozen distribution (pdf, cdf, ppf, moment, rvs): ``stochastic.as_distribution``."""
        from tbcstudy.stochastic import as_distribution

        return as_distribution({"distribution": self.distribution, **self.parameters})

    def to_dict(self) -> dict[str, Any]:
        d = {"distribution": self.distribution, **self.parameters, "drives": self.drives}
        if self.attenuation is not None:
            d["attenuation"] = dict(self.attenuation) if self.attenuation else "none"
        return d


@dataclass(frozen=True)
class PEMSpec:
    points: int = 9
    rule: str = "gauss_hermite"


@dataclass(frozen=True)
class MonteCarloSpec:
    samples: int = 500
    sampling: str = "random"
    seed: int = 1
    nested: tuple[int, ...] = ()   # lhs: earlier sizes of the design, each a Latin hypercube of its own


@dataclass(frozen=True)
class OutputsSpec:
    variables: tuple[str, ...] | None = None
    thresholds: Mapping[str, tuple[float, ...]] = field(default_factory=lambda: MappingProxyType({}))
    density_times_s: tuple[float, ...] = ()
    density_order: int = 4
    intensity_measure: str = "pga"

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"thresholds": {k: list(v) for k, v in self.thresholds.items()},
                             "density_times_s": list(self.density_times_s), "density_order": self.density_order}
        if self.variables is not None:
            d["variables"] = list(self.variables)
        if self.intensity_measure != "pga":  # the default is left out: existing stores keep their fingerprint
            d["intensity_measure"] = self.intensity_measure
        return d


@dataclass(frozen=True)
class Study:
    """A validated study: base scenario, random variables, designs and outputs.

    ``text`` is the study file as written (or the canonical JSON of a mapping) and goes into the store;
    ``fingerprint()`` is the hash of the normalised content (scenario resolved), used to refuse a store that a
    different study made.
    """

    scenario: Any
    variables: tuple[RandomVariable, ...]
    pem: PEMSpec | None
    monte_carlo: MonteCarloSpec | None
    outputs: OutputsSpec
    simulator: str = DEFAULT_SIMULATOR
    simulator_options: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    seed: int = 0
    seeds_drive: tuple[str, ...] = ()
    name: str = "study"
    description: str = ""
    source: str = "<mapping>"
    text: str = ""
    sweep: Any = None   # a SweepSpec (the [sweep] table, below), or None
    allow_simulator: bool = field(default=False, compare=False)   # a non-registered simulator was allowed
    scenario_overrides: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}), compare=False)

    @property
    def methods(self) -> tuple[str, ...]:
        methods = tuple(m for m, spec in (("pem", self.pem), ("mc", self.monte_carlo)) if spec is not None)
        return methods or (("sweep",) if self.sweep is not None else ())

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "name": self.name, "scenario": self.scenario.to_dict(), "simulator": self.simulator,
            "simulator_options": plain(self.simulator_options), "seed": self.seed,
            "seeds_drive": list(self.seeds_drive),
            "variables": {v.name: v.to_dict() for v in self.variables},
            "outputs": self.outputs.to_dict(),
        }
        if self.pem is not None:
            d["pem"] = {"points": self.pem.points, "rule": self.pem.rule}
        if self.monte_carlo is not None:
            d["monte_carlo"] = {"samples": self.monte_carlo.samples, "sampling": self.monte_carlo.sampling,
                                "seed": self.monte_carlo.seed}
            if self.monte_carlo.nested:  # absent when empty, so the fingerprints of 0.2.0 stores still match
                d["monte_carlo"]["nested"] = list(self.monte_carlo.nested)
        if self.sweep is not None:  # only then: the fingerprints of studies without a sweep stay as they were
            d["sweep"] = self.sweep.to_dict()
        return d

    def fingerprint(self) -> str:
        return sha256_hex(self.to_dict())

    def growth_fingerprint(self) -> str:
        """The fingerprint without the Monte-Carlo size (``samples``, ``nested``): equal for two studies that
        differ only in how many samples they draw, so a store can grow from one to the other."""
        d = self.to_dict()
        if "monte_carlo" in d:
            d["monte_carlo"] = {k: v for k, v in d["monte_carlo"].items() if k not in ("samples", "nested")}
        return sha256_hex(d)

    def simulator_trust(self) -> str:
        """How the simulator was admitted: "registered" or "allowed explicitly" (recorded in the store)."""
        return "allowed explicitly (--allow-simulator)" if self.allow_simulator else "registered"

    def simulator_identity(self) -> dict[str, Any]:
        return {"simulator": self.simulator, "options": plain(self.simulator_options)}

    def load_simulator(self):
        """The simulator callable ``f(scenario, **simulator_options) -> xarray.Dataset``."""
        return resolve_simulator(self.simulator, self.source)


def resolve_simulator(spec: str, source: str = "<study>"):
    module, _, attr = spec.partition(":")
    try:
        obj = importlib.import_module(module)
        for part in attr.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError) as exc:
        raise StudyError(source, "simulator", spec, f"cannot be imported ({exc})") from None
    if not callable(obj):
        raise StudyError(source, "simulator", spec, "is not callable")
    return obj


SIMULATOR_ENTRY_POINTS = "tbcstudy.simulators"


def registered_simulators() -> dict[str, str]:
    """Entry points of the group ``tbcstudy.simulators``: name -> "module:function"."""
    from importlib.metadata import entry_points

    return {ep.name: ep.value for ep in entry_points(group=SIMULATOR_ENTRY_POINTS)}


def check_simulator(spec: Any, source: str, *, allow: bool = False) -> str:
    """The "module:function" of a study's simulator, refused (StudyError, before anything is imported) unless
    it is registered - a function defined in a ``tbcstudy.*`` module, or an entry point of the group
    ``tbcstudy.simulators`` (by name or value) - or ``allow`` is set."""
    entry = registered_simulators()
    if isinstance(spec, str) and spec in entry:
        spec = entry[spec]
    if not isinstance(spec, str) or ":" not in spec:
        raise StudyError(source, "simulator", spec, "'package.module:function' or the name of an entry point of "
                         f"the group {SIMULATOR_ENTRY_POINTS!r}")
    module = spec.partition(":")[0]
    if spec in entry.values() or allow:
        resolve_simulator(spec, source)
        return spec
    if module == "tbcstudy" or module.startswith("tbcstudy."):
        obj = resolve_simulator(spec, source)
        # an attribute path such as "tbcstudy.study.runner:os.system" leaves the package: not registered
        if str(getattr(obj, "__module__", "")).startswith("tbcstudy"):
            return spec
    raise StudyError(source, "simulator", spec,
                     "not a registered simulator (a function of a tbcstudy.* module or an entry point of the "
                     f"group {SIMULATOR_ENTRY_POINTS!r}); it would run code from {module!r}: pass "
                     "--allow-simulator (allow_simulator=True in Python) if you trust it")


def read_toml(path: str | os.PathLike, source: str | None = None) -> tuple[str, dict]:
    """(text, table) of a TOML file: StudyError naming the file if it cannot be read, is not UTF-8, is not
    valid TOML or holds a TOML date or time (no key takes one)."""
    p = Path(path)
    src = source or str(p)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise StudyError(src, "<file>", str(p), f"cannot be read ({exc.strerror})") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise StudyError(src, "<file>", str(p), f"not UTF-8 text (byte {exc.start}: {raw[exc.start:exc.start + 1]!r}"
                         "); save it as UTF-8") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(src, "<file>", str(p), f"not valid TOML ({exc})") from None
    check_plain(data, src)
    return text, data


def check_plain(data: Any, source: str, path: str = "") -> None:
    """StudyError at the first TOML date / time (or other non-JSON value) in a parsed table, naming its key."""
    import datetime as _dt

    if isinstance(data, Mapping):
        for k, v in data.items():
            check_plain(v, source, f"{path}.{k}" if path else str(k))
    elif isinstance(data, list | tuple):
        for i, v in enumerate(data):
            check_plain(v, source, f"{path}[{i}]")
    elif isinstance(data, _dt.date | _dt.time):
        raise StudyError(source, path, data.isoformat(), "a TOML date or time is not a value of any key: write a "
                         "number (quote it to make it a string)")
    elif not (data is None or isinstance(data, bool | int | float | str)):
        raise StudyError(source, path, data, "expected a number, string, boolean, list or table")


# ---------------------------------------------------------------------------------------------------------------


def _number(v, src, key, *, lo=None, hi=None, lo_open=False, integer=False):
    if isinstance(v, bool) or not isinstance(v, int | float) or (integer and not isinstance(v, int)):
        raise StudyError(src, key, v, "expected an integer" if integer else "expected a number")
    if not math.isfinite(v):
        raise StudyError(src, key, v, "expected a finite number")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise StudyError(src, key, v, f"allowed: {'>' if lo_open else '>='} {lo}" + (f", <= {hi}" if hi else ""))
    if hi is not None and v > hi:
        raise StudyError(src, key, v, f"allowed: <= {hi}")
    return int(v) if integer else float(v)


def _choice(v, choices, src, key):
    if v not in choices:
        raise StudyError(src, key, v, f"allowed: {', '.join(map(repr, choices))}")
    return v


def _table(v, src, key):
    if not isinstance(v, Mapping):
        raise StudyError(src, key, v, "expected a table")
    return v


def _unknown(table: Mapping, allowed, src, path):
    for k in table:
        if k not in allowed:
            where = f"[{path}]" if path else "the top level"
            raise StudyError(src, f"{path}.{k}" if path else k, table[k],
                             f"unknown key; allowed keys of {where}: {', '.join(allowed)}")


def _lookup(mapping: Mapping, dotted: str):
    node: Any = mapping
    for part in dotted.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise KeyError(dotted)
        node = node[part]
    return node


def _load_scenario(value, src, base_dir):
    """The base scenario; its ``base_dir`` (where relative record files are found) is absolute: the scenario
    file's directory, or the study file's for an inline [scenario], so it means the same on every worker."""
    from tbcstudy.core.model.scenario import ScenarioError, from_mapping

    base_dir = os.path.abspath(base_dir)
    if isinstance(value, Mapping):
        check_plain(value, src, "scenario")
        try:
            return from_mapping(json_copy(value), source=src, base_dir=base_dir)
        except ScenarioError as exc:
            raise StudyError(src, f"scenario.{exc.key}", exc.value, exc.allowed) from None
    if not isinstance(value, str):
        raise StudyError(src, "scenario", value, "a path to a scenario file or an inline [scenario] table")
    path = value if os.path.isabs(value) else os.path.join(base_dir, value)
    if not os.path.isfile(path):
        raise StudyError(src, "scenario", value, f"no such scenario file ({path})")
    _, data = read_toml(path)
    try:
        return from_mapping(data, source=path, base_dir=os.path.dirname(os.path.abspath(path)))
    except ScenarioError as exc:
        raise StudyError(src, f"scenario ({exc.source}) {exc.key}", exc.value, exc.allowed) from None


def json_copy(value):
    import json

    return json.loads(json.dumps(value))


def _apply_overrides(scenario, overrides: Mapping[str, Any], src: str):
    """The base scenario after ``--set KEY=VALUE`` overrides (dotted scenario keys), validated."""
    from tbcstudy.core.model.scenario import ScenarioError

    for key, value in overrides.items():
        check_plain(value, "--set", key)
        try:
            scenario = scenario.replace(**{key: value})
        except ScenarioError as exc:
            raise StudyError("--set", exc.key, exc.value, exc.allowed) from None
    return scenario


def _check_scenario_inputs(scenario, src: str) -> None:
    """Record files (a regular file of a record format, resolved relative to the scenario file) and the
    excitation inputs, before any run."""
    from tbcstudy.api import check_record_files
    from tbcstudy.core.model.scenario import ScenarioError

    try:
        check_record_files(scenario)
    except ScenarioError as exc:
        where = f"scenario ({exc.source}) {exc.key}" if exc.source != src else f"scenario.{exc.key}"
        raise StudyError(src, where, exc.value, exc.allowed) from None


def _check_outputs(study, simulate) -> None:
    """``outputs.variables`` and ``outputs.thresholds`` against the outputs the simulator declares
    (its ``outputs(scenario, **options)`` hook), at load; a simulator without the hook is checked on its first
    run, before the store is made."""
    hook = getattr(simulate, "outputs", None)
    if not callable(hook):
        return
    produced = list(hook(study.scenario, **dict(study.simulator_options)))
    wanted = study.outputs.variables
    for i, name in enumerate(wanted or ()):
        if name not in produced:
            raise StudyError(study.source, f"outputs.variables[{i}]", name,
                             f"not an output of the simulator {study.simulator}; allowed: {', '.join(produced)}")
    for name in study.outputs.thresholds:
        if name not in produced:
            raise StudyError(study.source, f"outputs.thresholds.{name}", list(study.outputs.thresholds[name]),
                             f"{name!r} is not an output of the simulator {study.simulator}; allowed: "
                             f"{', '.join(produced)}")


def _check_support(study) -> None:
    """A bounded variable's extreme values must give valid scenarios too: a sampled value out of range is
    reported against the study key that produced it (e.g. ``variables.pga.upper``), not the scenario key."""
    ends = {"uniform": ("lower", "upper"), "truncated_gutenberg_richter": ("m0", "mu")}
    for v in study.variables:
        for p in ends.get(v.distribution, ()):
            x = float(v.parameters[p])
            try:
                study.scenario.replace(**overrides_for(study, {v.name: x}))
            except ValueError as exc:
                raise StudyError(study.source, f"variables.{v.name}.{p}", x,
                                 f"at this end of its range the variable sets a value the scenario rejects "
                                 f"({exc})") from None


def _variable(name, table, scenario, src) -> RandomVariable:
    path = f"variables.{name}"
    table = _table(table, src, path)
    dist = _choice(table.get("distribution"), tuple(DISTRIBUTIONS), src, f"{path}.distribution")
    defaults = DISTRIBUTIONS[dist]
    _unknown(table, ("distribution", *defaults, "drives", "attenuation"), src, path)
    params: dict[str, float] = {}
    for p, default in defaults.items():
        if p not in table and default is None:
            raise StudyError(src, f"{path}.{p}", None, f"required for distribution {dist!r}")
        params[p] = _number(table.get(p, default), src, f"{path}.{p}")
    if dist == "truncated_gutenberg_richter":
        if params["mu"] <= params["m0"]:
            raise StudyError(src, f"{path}.mu", params["mu"], f"allowed: > m0 = {params['m0']}")
        _number(params["b"], src, f"{path}.b", lo=0.0, lo_open=True)
    elif dist == "normal":
        _number(params["std"], src, f"{path}.std", lo=0.0, lo_open=True)
    elif dist == "lognormal":
        _number(params["median"], src, f"{path}.median", lo=0.0, lo_open=True)
        _number(params["beta"], src, f"{path}.beta", lo=0.0, lo_open=True)
    elif params["upper"] <= params["lower"]:
        raise StudyError(src, f"{path}.upper", params["upper"], f"allowed: > lower = {params['lower']}")
    drives = table.get("drives")
    if not isinstance(drives, str):
        raise StudyError(src, f"{path}.drives", drives, "the dotted scenario key this variable sets, "
                                                        "e.g. 'earthquake.pga_g' or 'train.speed_kmh'")
    attenuation = None
    base = scenario.to_dict()
    if drives == PGA_KEY and table.get("attenuation") == "none":
        attenuation = MappingProxyType({})
        low = params.get("lower", 0.0) if dist == "uniform" else (0.0 if dist == "lognormal" else -1.0)
        if low < 0.0:
            raise StudyError(src, f"{path}.distribution", dist, "a PGA taken directly (attenuation = 'none') must "
                             "be non-negative: uniform with lower >= 0, or lognormal")
    elif drives == PGA_KEY:
        att = dict(ATTENUATION_DEFAULT)
        att.update(_table(table.get("attenuation", {}), src, f"{path}.attenuation"))
        _unknown(att, tuple(ATTENUATION_DEFAULT), src, f"{path}.attenuation")
        _choice(att["region"], ATTENUATION_REGIONS, src, f"{path}.attenuation.region")
        _choice(att["axis"], ("major", "minor"), src, f"{path}.attenuation.axis")
        att["distance_km"] = _number(att["distance_km"], src, f"{path}.attenuation.distance_km", lo=0.0)
        attenuation = MappingProxyType(att)
    else:
        if "attenuation" in table:
            raise StudyError(src, f"{path}.attenuation", table["attenuation"],
                             f"only used with drives = {PGA_KEY!r}")
        try:
            current = _lookup(base, drives)
        except KeyError:
            raise StudyError(src, f"{path}.drives", drives, "not a key of the scenario") from None
        if isinstance(current, bool) or not isinstance(current, int | float):
            raise StudyError(src, f"{path}.drives", drives,
                             f"a random variable drives a scalar number; the scenario has {current!r}")
    if drives == PGA_KEY and max(_lookup(base, f"{PGA_KEY}.{c}") for c in PGA_COMPONENTS) <= 0.0:
        raise StudyError(src, f"{path}.drives", drives,
                         "the base scenario's earthquake.pga_g is all zero: no ratios to keep")
    return RandomVariable(name, dist, MappingProxyType(params), drives, attenuation)


def _outputs(table, src) -> OutputsSpec:
    table = _table(table, src, "outputs")
    _unknown(table, ("variables", "thresholds", "density_times_s", "density_order", "intensity_measure"), src,
             "outputs")
    variables = table.get("variables")
    if variables is not None:
        if not isinstance(variables, list) or not all(isinstance(v, str) for v in variables) or not variables:
            raise StudyError(src, "outputs.variables", variables, "a non-empty list of output variable names")
        variables = tuple(variables)
    thresholds = {}
    for name, values in _table(table.get("thresholds", {}), src, "outputs.thresholds").items():
        key = f"outputs.thresholds.{name}"
        if isinstance(values, int | float) and not isinstance(values, bool):
            values = [values]
        if not isinstance(values, list) or not values:
            raise StudyError(src, key, values, "a list of thresholds in the variable's units")
        thresholds[name] = tuple(_number(v, src, f"{key}[{i}]") for i, v in enumerate(values))
        if variables is not None and name not in variables:
            raise StudyError(src, key, values, f"{name!r} is not in outputs.variables {list(variables)}")
    times = table.get("density_times_s", [])
    if not isinstance(times, list):
        raise StudyError(src, "outputs.density_times_s", times, "a list of times in seconds")
    times = tuple(_number(t, src, f"outputs.density_times_s[{i}]", lo=0.0) for i, t in enumerate(times))
    order = _number(table.get("density_order", 4), src, "outputs.density_order", lo=1, hi=12, integer=True)
    im = table.get("intensity_measure", "pga")
    if im not in INTENSITY_MEASURES:
        raise StudyError(src, "outputs.intensity_measure", im, f"allowed: {', '.join(map(repr, INTENSITY_MEASURES))}")
    return OutputsSpec(variables, MappingProxyType(thresholds), times, order, im)


def load_study(path_or_mapping: str | os.PathLike | Mapping[str, Any], *, overrides: Mapping[str, Any] | None = None,
               allow_simulator: bool = False) -> Study:
    """Load and validate a study file (TOML) or mapping into a frozen :class:`Study`.

    overrides : dotted scenario keys -> values applied to the study's base scenario (``--set KEY=VALUE``)
    allow_simulator : run a simulator that is not registered (see the module docstring)

    Raises StudyError (a ValueError) naming file, key path, value and what is allowed.
    """
    if isinstance(path_or_mapping, Study):
        return path_or_mapping
    if isinstance(path_or_mapping, Mapping):
        src, base_dir, data = "<mapping>", ".", dict(path_or_mapping)
        check_plain(data, src)
        text = canonical_json(data)
    else:
        p = Path(path_or_mapping)
        src, base_dir = str(p), str(p.parent)
        text, data = read_toml(p)
    _unknown(data, TOP_KEYS, src, "")
    if "scenario" not in data:
        raise StudyError(src, "scenario", None, "required: a scenario file path or an inline [scenario] table")
    scenario = _load_scenario(data["scenario"], src, base_dir)
    if overrides:
        scenario = _apply_overrides(scenario, overrides, src)
    _check_scenario_inputs(scenario, src)

    simulator = check_simulator(data.get("simulator", DEFAULT_SIMULATOR), src, allow=allow_simulator)
    options = _table(data.get("simulator_options", {}), src, "simulator_options")

    variables_t = _table(data.get("variables", {}), src, "variables")
    if not variables_t and "sweep" not in data and not ("monte_carlo" in data and data.get("seeds_drive")):
        raise StudyError(src, "variables", {}, "at least one random variable, e.g. [variables.magnitude] (or a "
                                               "[sweep], or seeds_drive with [monte_carlo])")
    variables = tuple(_variable(n, t, scenario, src) for n, t in variables_t.items())
    driven = [v.drives for v in variables]
    for d in driven:
        if driven.count(d) > 1:
            raise StudyError(src, "variables", d, "each scenario key is driven by one variable only")

    pem = mc = None
    if "pem" in data:
        t = _table(data["pem"], src, "pem")
        _unknown(t, ("points", "rule"), src, "pem")
        pem = PEMSpec(_number(t.get("points", 9), src, "pem.points", lo=1, hi=50, integer=True),
                      _choice(t.get("rule", "gauss_hermite"), PEM_RULES, src, "pem.rule"))
        if not variables:
            raise StudyError(src, "pem", dict(t), "a PEM needs at least one random variable ([variables.*])")
        if pem.points ** len(variables) > 100_000:
            raise StudyError(src, "pem.points", pem.points, "the tensor grid over all variables is too large")
    if "monte_carlo" in data:
        t = _table(data["monte_carlo"], src, "monte_carlo")
        _unknown(t, ("samples", "sampling", "seed", "nested"), src, "monte_carlo")
        mc = MonteCarloSpec(
            _number(t.get("samples", 500), src, "monte_carlo.samples", lo=1, hi=10_000_000, integer=True),
            _choice(t.get("sampling", "random"), SAMPLINGS, src, "monte_carlo.sampling"),
            _number(t.get("seed", 1), src, "monte_carlo.seed", lo=0, integer=True))
        mc = _nested(mc, t.get("nested", []), src)
    if pem is None and mc is None and "sweep" not in data:
        raise StudyError(src, "pem", None, "a study needs a [pem] and/or a [monte_carlo] table, or a [sweep]")
    if pem is None and mc is None and variables:
        raise StudyError(src, "variables", list(variables_t), "random variables need a [pem] and/or a "
                                                              "[monte_carlo] table to be sampled")

    seed = _number(data.get("seed", mc.seed if mc else 0), src, "seed", lo=0, integer=True)
    seeds_drive = data.get("seeds_drive", [])
    if not isinstance(seeds_drive, list) or not all(isinstance(k, str) for k in seeds_drive):
        raise StudyError(src, "seeds_drive", seeds_drive, "a list of integer scenario keys, e.g. ['earthquake.seed']")
    base = scenario.to_dict()
    for i, k in enumerate(seeds_drive):
        try:
            cur = _lookup(base, k)
        except KeyError:
            raise StudyError(src, f"seeds_drive[{i}]", k, "not a key of the scenario") from None
        if isinstance(cur, bool) or not isinstance(cur, int):
            raise StudyError(src, f"seeds_drive[{i}]", k, "an integer seed key of the scenario")
    sweep = None
    if "sweep" in data:
        sweep = parse_sweep(data["sweep"], scenario, src, driven=driven, seeds_drive=seeds_drive)
    name = data.get("name", Path(src).stem if src != "<mapping>" else "study")
    if not isinstance(name, str):
        raise StudyError(src, "name", name, "a string")
    study = Study(scenario=scenario, variables=variables, pem=pem, monte_carlo=mc,
                  outputs=_outputs(data.get("outputs", {}), src), simulator=simulator,
                  simulator_options=MappingProxyType(dict(options)), seed=seed, seeds_drive=tuple(seeds_drive),
                  name=name, description=str(data.get("description", "")), source=src, text=text, sweep=sweep,
                  allow_simulator=allow_simulator and simulator not in _registered_specs(simulator, src),
                  scenario_overrides=MappingProxyType(dict(overrides or {})))
    check_coordinate_names(study)
    # Check every driven key against the scenario's own validation now, at a central value of its variable,
    # so a bad key is found before the first run.
    for v in variables:
        try:
            scenario.replace(**overrides_for(study, {v.name: float(v.frozen().median())}))
        except ValueError as exc:
            raise StudyError(src, f"variables.{v.name}.drives", v.drives, f"rejected by the scenario: {exc}") \
                from None
    _check_support(study)
    _check_outputs(study, study.load_simulator())
    return study


def _registered_specs(simulator: str, src: str) -> tuple[str, ...]:
    """(simulator,) if it is registered without ``allow_simulator``, else ()."""
    try:
        return (check_simulator(simulator, src, allow=False),)
    except StudyError:
        return ()


def _nested(mc: MonteCarloSpec, nested, src) -> MonteCarloSpec:
    """``monte_carlo.nested``: the earlier, increasing sizes of a grown Latin-hypercube design."""
    if not isinstance(nested, list):
        raise StudyError(src, "monte_carlo.nested", nested, "a list of the design's earlier sizes, e.g. [100]")
    sizes = tuple(_number(n, src, f"monte_carlo.nested[{i}]", lo=1, integer=True) for i, n in enumerate(nested))
    if sizes and mc.sampling != "lhs":
        raise StudyError(src, "monte_carlo.nested", list(nested), "only for sampling = 'lhs' (random and sobol "
                         "designs grow by adding samples: their first samples stay the same)")
    for i, n in enumerate(sizes):
        if (i and n <= sizes[i - 1]) or n >= mc.samples:
            raise StudyError(src, f"monte_carlo.nested[{i}]", n, f"increasing sizes below samples = {mc.samples}")
    return MonteCarloSpec(mc.samples, mc.sampling, mc.seed, sizes)


# ------------------------------------------------------------------------------------------------------------
# The scenario overrides of one run from its variables' values


def _base_value(scenario, dotted: str):
    node: Any = scenario.to_dict()
    for part in dotted.split("."):
        node = node[part]
    return node


def pga_overrides(scenario, pga_g: float) -> dict[str, float]:
    """The three PGA components scaled so the reference (lateral) component equals ``pga_g``, ratios kept."""
    base = {c: float(_base_value(scenario, f"{PGA_KEY}.{c}")) for c in PGA_COMPONENTS}
    ref = base["lateral"] if base["lateral"] > 0.0 else max(base.values())
    factor = float(pga_g) / ref
    return {f"{PGA_KEY}.{c}": base[c] * factor for c in PGA_COMPONENTS}


def overrides_for(study: Study, values: dict[str, float]) -> dict[str, Any]:
    """Scenario overrides (dotted key -> value) of one run from its variables' values."""
    from tbcstudy import stochastic

    attenuation_pga = stochastic.attenuation_pga

    out: dict[str, Any] = {}
    for v in study.variables:
        x = float(values[v.name])
        if v.drives == PGA_KEY:
            a = x if v.is_direct_pga else float(attenuation_pga(x, **dict(v.attenuation)))
            out.update(pga_overrides(study.scenario, a))
        else:
            current = _base_value(study.scenario, v.drives)
            out[v.drives] = int(round(x)) if isinstance(current, int) else x
    return out


# ------------------------------------------------------------------------------------------------------------
# The [sweep] table: deterministic values of scalar scenario keys (the runs over them: design.build_sweep_design)

MAX_POINTS = 100_000
SWEEP_KINDS = ("grid", "zip")


@dataclass(frozen=True)
class SweepSpec:
    """A validated ``[sweep]``: (dotted key, values) pairs of the grid and of the zipped lists.

    Values are normalised to what the scenario stores (``200`` -> ``200.0`` for a float key), so equal sweeps
    give equal points, seeds and run keys however they were written.
    """

    grid: tuple[tuple[str, tuple], ...] = ()
    zip: tuple[tuple[str, tuple], ...] = ()

    @property
    def keys(self) -> tuple[str, ...]:
        return tuple(k for k, _ in self.grid) + tuple(k for k, _ in self.zip)

    def points(self) -> list[dict[str, Any]]:
        """One mapping (dotted key -> value) per sweep point, in the store's order."""
        axes = [[((k, v),) for v in values] for k, values in self.grid]
        if self.zip:
            n = len(self.zip[0][1])
            axes.append([tuple((k, values[i]) for k, values in self.zip) for i in range(n)])
        return [dict(itertools.chain.from_iterable(combo)) for combo in itertools.product(*axes)]

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {}
        if self.grid:
            d["grid"] = {k: list(v) for k, v in self.grid}
        if self.zip:
            d["zip"] = {k: list(v) for k, v in self.zip}
        return d

    def shape_dict(self) -> dict[str, Any]:
        """The sweep without its values: what may not change when a sweep grows."""
        return {"grid": [k for k, _ in self.grid], "zip": [k for k, _ in self.zip]}


def _scalar_at(scenario, dotted: str):
    node: Any = scenario
    for part in dotted.split("."):
        node = getattr(node, part)
    return node


def _normalise(scenario, key: str, value, src: str, path: str):
    """The value as the scenario stores it, or StudyError naming the key path, the value and what is allowed."""
    if not isinstance(value, bool | int | float | str):
        raise StudyError(src, path, value, "a sweep value is a number, a string or a boolean")
    if key == PGA_KEY:
        if isinstance(value, str):
            raise StudyError(src, path, value, "the lateral PGA in g, a number >= 0 (the three components keep "
                                               "the base scenario's ratios)")
        if max(float(getattr(scenario.earthquake.pga_g, c)) for c in PGA_COMPONENTS) <= 0.0:
            raise StudyError(src, path, value, "the base scenario's earthquake.pga_g is all zero: no ratios to "
                                               "keep; sweep earthquake.pga_g.lateral (or another component)")
        overrides = pga_overrides(scenario, float(value))
    else:
        overrides = {key: value}
    try:
        s = scenario.replace(**overrides)
    except ScenarioError as exc:
        where = "" if exc.key == key else f" ({exc.key})"
        raise StudyError(src, path, value, f"rejected by the scenario{where}: {exc.allowed}") from None
    if key == PGA_KEY:
        return float(value)
    stored = _scalar_at(s, key)
    if isinstance(stored, tuple | list | dict) or dataclasses.is_dataclass(stored):
        raise StudyError(src, path, value, f"{key} is not a scalar key of the scenario; a sweep sets numbers, "
                                           "strings or booleans (e.g. train.speed_kmh, earthquake.pga_g.lateral)")
    return stored


def _flatten(table: Mapping, prefix: str = "") -> dict[str, Any]:
    """Nested tables to dotted keys: TOML reads ``train.speed_kmh = [...]`` (unquoted) as a nested table."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def parse_sweep(table, scenario, src: str, *, driven=(), seeds_drive=()) -> SweepSpec:
    """Validate a ``[sweep]`` table against the base scenario; StudyError names file, key path, value, allowed.

    driven : scenario keys set by the study's random variables; seeds_drive : keys set to each run's seed.
    Neither may be swept (nor a key inside or above one of them).
    """
    table = _table(table, src, "sweep")
    _unknown(table, SWEEP_KINDS, src, "sweep")
    if not any(table.get(k) for k in SWEEP_KINDS):
        raise StudyError(src, "sweep", dict(table), "a non-empty grid = {key = [values]} and/or zip = {...}")
    parts: dict[str, tuple[tuple[str, tuple], ...]] = {}
    seen: dict[str, str] = {}
    for kind in SWEEP_KINDS:
        entries = []
        for key, values in _flatten(_table(table.get(kind, {}), src, f"sweep.{kind}")).items():
            path = f'sweep.{kind}."{key}"'
            if key in seen:
                raise StudyError(src, path, values, f"already swept in sweep.{seen[key]}; a key is swept once")
            for other in (*driven, *seeds_drive):
                if key == other or key.startswith(other + ".") or other.startswith(key + "."):
                    by = "a random variable (drives)" if other in driven else "seeds_drive"
                    raise StudyError(src, path, values, f"{other!r} is set by {by}; sweep another key")
            if not isinstance(values, list) or not values:
                raise StudyError(src, path, values, "a non-empty list of values, e.g. [200.0, 250.0, 300.0]")
            norm = tuple(_normalise(scenario, key, v, src, f"{path}[{i}]") for i, v in enumerate(values))
            if len(set(norm)) < len(norm):
                dup = next(v for v in norm if norm.count(v) > 1)
                raise StudyError(src, path, values, f"{dup!r} appears twice; each value once")
            if kind == "zip" and entries and len(norm) != len(entries[0][1]):
                first, n = entries[0][0], len(entries[0][1])
                raise StudyError(src, path, values, f"zipped lists have equal lengths: {len(norm)} values here, "
                                                    f"{n} in sweep.zip.\"{first}\"")
            seen[key] = kind
            entries.append((key, norm))
        parts[kind] = tuple(entries)
    spec = SweepSpec(grid=parts["grid"], zip=parts["zip"])
    n = math.prod(len(v) for _, v in spec.grid) * (len(spec.zip[0][1]) if spec.zip else 1)
    if n > MAX_POINTS:
        raise StudyError(src, "sweep", spec.to_dict(), f"{n} points; allowed: <= {MAX_POINTS}")
    return spec


def check_coordinate_names(study) -> None:
    """Every per-run value gets a distinct Python-identifier coordinate: random variable names are identifiers,
    none is reserved, none takes the name of another key's coordinate (except the key it drives)."""
    keys = scenario_keys(study)
    names = coordinate_names(keys)
    for v in study.variables:
        path = f"variables.{v.name}"
        if not v.name.isidentifier() or keyword.iskeyword(v.name):
            raise StudyError(study.source, path, v.name, "a random variable's name is a Python identifier "
                                                         "(letters, digits, _), e.g. magnitude")
        if v.name in RESERVED:
            raise StudyError(study.source, path, v.name, f"reserved; not one of {', '.join(RESERVED)}")
        clash = [k for k, n in names.items() if n == v.name and k != v.drives]
        if clash:
            raise StudyError(study.source, path, v.name, f"is the coordinate name of scenario key {clash[0]!r}; "
                                                         "choose another name")
    for k, n in names.items():
        if n in RESERVED:
            raise StudyError(study.source, k, n, f"its coordinate name is reserved ({', '.join(RESERVED)})")


def scenario_keys(study) -> list[str]:
    """The dotted scenario keys a run of the study may set: PGA components, driven keys, seed keys, swept keys."""
    keys: list[str] = []
    for v in study.variables:
        keys += [f"{PGA_KEY}.{c}" for c in PGA_COMPONENTS] if v.drives == PGA_KEY else [v.drives]
    keys += list(study.seeds_drive)
    sweep = getattr(study, "sweep", None)
    for k in sweep.keys if sweep is not None else ():
        keys += [k] + ([f"{PGA_KEY}.{c}" for c in PGA_COMPONENTS] if k == PGA_KEY else [])
    return list(dict.fromkeys(keys))
