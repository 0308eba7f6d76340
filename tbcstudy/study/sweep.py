"""Deterministic sweeps of a study, the run coordinates of a store, and the runs as a table.

A study file may hold a ``[sweep]`` of any scalar scenario keys::

    [sweep]
    grid = { "train.speed_kmh" = [200, 250, 300], "earthquake.pga_g.lateral" = [0.1, 0.2, 0.3] }  # the product
    zip = { "earthquake.seed" = [1, 2, 3], "track.irregularity_seed" = [4, 5, 6] }   # taken together, row by row

``grid`` and ``zip`` may be used alone or together (the grid's product times the zipped rows) and alone or
crossed with ``[variables.*]``: each sweep point then gets the whole PEM rule or its own Monte-Carlo samples.
``"earthquake.pga_g" = [...]`` (a number per point) scales the three PGA components so that the lateral one
takes the value, ratios kept, as a PGA variable does. A sweep without ``[pem]`` or ``[monte_carlo]`` is one
run per point, in the store's ``sweep/`` group.

Points are ordered like ``itertools.product`` over the grid keys in the order written (the first key slowest),
then the zipped rows. A point's identity is the hash of its values, not its position, so per-run seeds are
``SeedSequence(study.seed, spawn_key=(method code, point id, index within the point))`` and a point's
Monte-Carlo samples come from ``SeedSequence(monte_carlo.seed, spawn_key=(point id,))``: adding a value to a
sweep leaves every existing run's seed, scenario and run key unchanged, and the store computes only the new
points (:func:`align_to_store`).

In a store every value a run was given is a coordinate on ``run`` with a Python-identifier name and its
``units`` (:func:`coordinate_name`: ``train.speed_kmh`` -> ``speed_kmh``, ``earthquake.pga_g.lateral`` ->
``pga_lateral_g``, ``earthquake.seed`` -> ``earthquake_seed``; a random variable keeps its own name, e.g.
``magnitude``), so that ``ds.sel``/``where``/``groupby`` work on them. :func:`unstack_sweep` turns ``run`` into
the sweep's own dimensions and :func:`peaks` adds each response's whole-run peak::

    grid = tbcstudy.unstack_sweep(tbcstudy.open_store("sweep.zarr")["sweep"], with_peaks=True)
    grid["lwrrd_peak"]                      # (speed_kmh, pga_lateral_g)
"""

from __future__ import annotations

import contextlib
import dataclasses
import itertools
import json
import keyword
import sys
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from tbcstudy.study.keys import plain, sha256_hex

MAX_POINTS = 100_000
SWEEP_KINDS = ("grid", "zip")
#: names of per-run variables of every method group, which a coordinate may not take
RESERVED = ("run", "time", "status", "reason", "run_key", "weight", "run_seconds", "attempts", "seed", "sample",
            "sweep_point")
#: single-part keys whose last part alone says too little (``earthquake.seed`` -> ``earthquake_seed``)
GENERIC_LEAVES = ("seed", "model", "start", "scheme", "standard", "tolerance", "overrides", "friction")
#: unit suffixes of scenario key names (DESIGN.md: the unit is in the name) -> CF units
UNIT_SUFFIXES = {"_m_per_s": "m s-1", "_kmh": "km h-1", "_kN": "kN", "_hz": "Hz", "_km": "km", "_kg": "kg",
                 "_Pa": "Pa", "_g": "g", "_m": "m", "_s": "s"}
REASON_CHARS = 1024  # a failure reason is stored in fixed-width strings (see store._run_inputs), cut beyond
#: responses listed first by ``tbcstudy runs`` (the safety indices); others follow when none is present
INDEX_VARIABLES = ("lwrrd", "derailment_factor", "offload_factor", "wheel_lateral_force", "carbody_acceleration")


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


# --------------------------------------------------------------------------------------------------- names


def coordinate_name(dotted: str) -> str:
    """The Python-identifier name of a scenario key's coordinate: the key without its section, the unit suffix
    last (``earthquake.pga_g.lateral`` -> ``pga_lateral_g``, ``train.speed_kmh`` -> ``speed_kmh``), the section
    kept where the last part alone is generic (``earthquake.seed`` -> ``earthquake_seed``)."""
    section, *rest = dotted.split(".")
    if not rest:
        name = section
    elif len(rest) == 1:
        name = f"{section}_{rest[0]}" if rest[0] in GENERIC_LEAVES else rest[0]
    else:
        head, tail = rest[0], rest[1:]
        suffix = next((s for s in UNIT_SUFFIXES if head.endswith(s) and len(head) > len(s)), "")
        name = "_".join([head[: len(head) - len(suffix)], *tail]) + suffix if suffix else "_".join(rest)
    name = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return f"_{name}" if name[:1].isdigit() or keyword.iskeyword(name) else name


def coordinate_names(keys) -> dict[str, str]:
    """dotted key -> coordinate name for a set of keys; two keys that would share a name keep their sections
    (``earthquake.duration_s`` and ``solver.duration_s`` -> ``earthquake_duration_s``, ``solver_duration_s``)."""
    keys = list(dict.fromkeys(keys))
    names = {k: coordinate_name(k) for k in keys}
    counts: dict[str, int] = {}
    for n in names.values():
        counts[n] = counts.get(n, 0) + 1
    return {k: (coordinate_name(k.replace(".", "_", 1)) if counts[n] > 1 else n) for k, n in names.items()}


def units_of(name: str) -> str:
    """CF units of a coordinate from its name's unit suffix; "1" for a number without one (seeds, ratios)."""
    for suffix, units in UNIT_SUFFIXES.items():
        if name.endswith(suffix) and len(name) > len(suffix):
            return units
    return "1"


# --------------------------------------------------------------------------------------------------- parsing


def _scalar_at(scenario, dotted: str):
    node: Any = scenario
    for part in dotted.split("."):
        node = getattr(node, part)
    return node


def _normalise(scenario, key: str, value, src: str, path: str):
    """The value as the scenario stores it, or StudyError naming the key path, the value and what is allowed."""
    from tbcstudy.core.model.scenario import ScenarioError
    from tbcstudy.study.design import pga_overrides
    from tbcstudy.study.spec import PGA_COMPONENTS, PGA_KEY, StudyError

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
    from tbcstudy.study.spec import StudyError, _table, _unknown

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
    n = int(np.prod([len(v) for _, v in spec.grid] or [1])) * (len(spec.zip[0][1]) if spec.zip else 1)
    if n > MAX_POINTS:
        raise StudyError(src, "sweep", spec.to_dict(), f"{n} points; allowed: <= {MAX_POINTS}")
    return spec


def check_coordinate_names(study) -> None:
    """Every per-run value gets a distinct Python-identifier coordinate: random variable names are identifiers,
    none is reserved, none takes the name of another key's coordinate (except the key it drives)."""
    from tbcstudy.study.spec import StudyError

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
    from tbcstudy.study.spec import PGA_COMPONENTS, PGA_KEY

    keys: list[str] = []
    for v in study.variables:
        keys += [f"{PGA_KEY}.{c}" for c in PGA_COMPONENTS] if v.drives == PGA_KEY else [v.drives]
    keys += list(study.seeds_drive)
    sweep = getattr(study, "sweep", None)
    for k in sweep.keys if sweep is not None else ():
        keys += [k] + ([f"{PGA_KEY}.{c}" for c in PGA_COMPONENTS] if k == PGA_KEY else [])
    return list(dict.fromkeys(keys))


# --------------------------------------------------------------------------------------------------- design


def point_id(point: Mapping[str, Any]) -> int:
    """A sweep point's identity: 64 bits of the hash of its (normalised) values, independent of its position."""
    return int(sha256_hex(plain(dict(point)))[:16], 16)


def point_overrides(scenario, point: Mapping[str, Any]) -> dict[str, Any]:
    """The scenario overrides of one sweep point (``earthquake.pga_g`` expanded to its three components)."""
    from tbcstudy.study.design import pga_overrides
    from tbcstudy.study.spec import PGA_KEY

    out: dict[str, Any] = {}
    for k, v in point.items():
        if k == PGA_KEY:
            out.update(pga_overrides(scenario, v))
    for k, v in point.items():
        if k != PGA_KEY:
            out[k] = v
    return out


def build_sweep_design(study, method: str):
    """The runs of ``method`` ("pem", "mc" or "sweep") over every sweep point, as one Design.

    Each point gets the whole PEM rule (weights summing to 1 within the point), its own Monte-Carlo samples
    (weights 1 / samples) or, for "sweep", one run of weight 1; seeds and samples depend on the point's
    identity (:func:`point_id`), not on its position.
    """
    from tbcstudy.study.design import METHOD_CODES, Design, _mc_values, _pem_values, overrides_for
    from tbcstudy.study.keys import run_key

    code = METHOD_CODES[method]
    sim = study.simulator_identity()
    values: dict[str, list] = {v.name: [] for v in study.variables}
    weights, seeds, overrides, scenarios, keys, points, samples = [], [], [], [], [], [], []
    pem_values = _pem_values(study) if method == "pem" else None  # the same rule at every point
    for p_index, point in enumerate(study.sweep.points()):
        over = point_overrides(study.scenario, point)
        base = dataclasses.replace(study, scenario=study.scenario.replace(**over))
        pid = point_id(point)
        if method == "pem":
            vals, w = pem_values
        elif method == "mc":
            vals, w = _mc_values(base, spawn_key=(pid,))
        else:
            vals, w = {}, np.ones(1)
        for j in range(len(w)):
            seed = int(np.random.SeedSequence(study.seed, spawn_key=(code, pid, j)).generate_state(1)[0])
            o = {**over, **overrides_for(base, {n: vals[n][j] for n in vals})}
            for k in study.seeds_drive:
                o[k] = seed
            s = study.scenario.replace(**o)
            for n in values:
                values[n].append(vals[n][j])
            weights.append(float(w[j]))
            seeds.append(seed)
            overrides.append(o)
            scenarios.append(s)
            keys.append(run_key(s, seed, simulator=sim))
            points.append(p_index)
            samples.append(j)
    return Design(method, {n: np.asarray(v, dtype=float) for n, v in values.items()}, np.asarray(weights),
                  np.asarray(seeds, dtype=np.int64), tuple(overrides), tuple(scenarios), tuple(keys),
                  point=np.asarray(points, dtype=np.int64), sample=np.asarray(samples, dtype=np.int64))


def reorder(design, order) -> Any:
    """The design with its runs in ``order`` (indices into it)."""
    order = np.asarray(order, dtype=int)

    def pick(x):
        return None if x is None else np.asarray(x)[order]

    return dataclasses.replace(
        design, values={k: v[order] for k, v in design.values.items()}, weights=design.weights[order],
        seeds=design.seeds[order], overrides=tuple(design.overrides[i] for i in order),
        scenarios=tuple(design.scenarios[i] for i in order), keys=tuple(design.keys[i] for i in order),
        point=pick(design.point), sample=pick(design.sample))


# --------------------------------------------------------------------------------------------------- store


@contextlib.contextmanager
def fixed_width_strings():
    """Writes of fixed-width strings without zarr's warning that their v3 encoding has no written spec yet
    (zarr-python reads what it wrote; the alternative, variable-length strings, opens as StringDType)."""
    from zarr.errors import UnstableSpecificationWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnstableSpecificationWarning)
        yield


def _string_array(values, width: int | None = None) -> np.ndarray:
    """Fixed-width unicode: round-trips through zarr v3 and opens as ``<U``, which ``where(..., drop=True)``,
    ``groupby`` and ``to_dataframe`` handle (numpy's StringDType, what variable-length strings open as, cannot
    be promoted to hold NaN)."""
    values = [str(v) for v in values]
    n = max([width or 1, *(len(v) for v in values)])
    return np.array(values, dtype=f"<U{n}")


def run_coordinates(study, design) -> dict[str, tuple]:
    """name -> (dims, values, attrs) of the (run,) coordinates of a method group: random variables, the
    scenario keys each run set (attribute ``scenario_key``), the run's seed and, with a sweep, the sweep point
    and the index within it. Each has ``units`` and a ``role``."""
    table = design.override_table()
    names = coordinate_names(scenario_keys(study) + [k for k in table if k not in scenario_keys(study)])
    coords: dict[str, tuple] = {}
    for v in study.variables:
        if names.get(v.drives) == v.name:
            continue  # the driven key's coordinate has this name and holds what the run used
        units = "g" if v.is_direct_pga else (units_of(coordinate_name(v.drives)) if v.attenuation is None else "1")
        coords[v.name] = ("run", design.values[v.name], {
            "long_name": f"random variable {v.name} ({v.distribution})", "units": units, "drives": v.drives,
            "role": "random_variable"})
    for key, values in table.items():
        name = names[key]
        values = _string_array(values, 16) if values.dtype.kind in "UO" else values
        attrs = {"long_name": f"scenario key {key} of the run", "scenario_key": key, "role": "scenario_key"}
        if values.dtype.kind in "iuf":
            attrs["units"] = units_of(name)
        coords[name] = ("run", values, attrs)
    sweep = getattr(study, "sweep", None)
    if sweep is not None and design.point is not None:
        points = sweep.points()
        for key in sweep.keys:
            if key not in table:  # earthquake.pga_g: the runs record its components; the swept value too
                coords[names[key]] = ("run", np.array([float(points[p][key]) for p in design.point]), {
                    "long_name": f"swept scenario key {key} of the run", "scenario_key": key, "units": "g",
                    "role": "scenario_key"})
    coords["seed"] = ("run", design.seeds, {"long_name": "per-run seed (SeedSequence of the study seed)",
                                            "units": "1", "role": "seed"})
    if design.point is not None:
        coords["sweep_point"] = ("run", design.point, {"long_name": "index of the run's sweep point",
                                                       "units": "1", "role": "sweep"})
        coords["sample"] = ("run", design.sample, {
            "long_name": "index of the run within its sweep point (PEM point or Monte-Carlo sample)",
            "units": "1", "role": "sweep"})
    return coords


def group_attrs(study) -> dict[str, Any]:
    """Attributes of a method group that :func:`unstack_sweep` reads (JSON text: zarr attributes are JSON):
    the sweep, its dimensions (one per grid key, named after its coordinate, and ``zip_point`` for the zipped
    rows) and the coordinates of the zipped keys."""
    sweep = getattr(study, "sweep", None)
    if sweep is None:
        return {}
    names = coordinate_names(scenario_keys(study))
    dims = [names[k] for k, _ in sweep.grid] + (["zip_point"] if sweep.zip else [])
    return {"sweep": json.dumps(plain(sweep.to_dict())), "sweep_dims": json.dumps(dims),
            "sweep_zip_coordinates": json.dumps([names[k] for k, _ in sweep.zip])}


def core_fingerprint(study) -> str | None:
    """Hash of the study with its sweep's values left out: two studies with the same core fingerprint differ
    only in the values they sweep, so one store can grow from the first to the second. None without a sweep."""
    sweep = getattr(study, "sweep", None)
    if sweep is None:
        return None
    d = study.to_dict()
    d["sweep"] = sweep.shape_dict()
    return sha256_hex(d)


def root_attrs(study) -> dict[str, Any]:
    fp = core_fingerprint(study)
    return {} if fp is None else {"study_core_fingerprint": fp}


def _stored_keys(root, method: str) -> list[str] | None:
    try:
        return [str(k) for k in np.asarray(root[f"{method}/run_key"][:])]
    except KeyError:
        return None


def align_to_store(url: str, study, designs: dict, storage_options: Mapping | None = None) -> dict:
    """The designs in the order of the runs already in ``url``, the store grown first if the study is a grown
    sweep of the one that made it.

    - same study, runs stored in another order (a store that grew): each design is put in the store's order;
    - a sweep with values added (same core fingerprint, every stored run key still in the design): the new
      runs are appended to each group as missing runs, the root attributes take the new study, and the
      designs come back stored runs first (in the store's order), then the new ones;
    - anything else: the designs unchanged (``check_store`` then refuses a different study).
    """
    from tbcstudy.study import store as st

    attrs = st.root_attrs(url, storage_options)
    if attrs is None or not attrs.get("template_complete", False) or "study_fingerprint" not in attrs:
        return designs
    root = st._open_root(url, "r", storage_options)
    stored = {m: _stored_keys(root, m) for m in designs}
    if any(v is None for v in stored.values()) or list(attrs.get("methods", [])) != list(designs):
        return designs
    same = attrs["study_fingerprint"] == study.fingerprint()
    grows = (not same and attrs.get("study_core_fingerprint") is not None
             and attrs.get("study_core_fingerprint") == core_fingerprint(study)
             and all(set(stored[m]) <= set(d.keys) for m, d in designs.items()))
    if not same and not grows:
        return designs
    if same and all(stored[m] == list(d.keys) for m, d in designs.items()):
        return designs
    out = {}
    for m, d in designs.items():
        position = {k: i for i, k in enumerate(d.keys)}
        if same and set(stored[m]) != set(d.keys):
            return designs
        old = [position[k] for k in stored[m]]
        kept = set(stored[m])
        new = [i for i, k in enumerate(d.keys) if k not in kept]
        out[m] = reorder(d, old + new)
        if new:
            _append_runs(url, study, m, out[m], len(old), storage_options)
    if grows:
        rw = st._open_root(url, "r+", storage_options)
        rw.attrs.update({"study": study.text, "study_source": study.source, "study_fingerprint": study.fingerprint(),
                         "updated": st.now(), "grown_from": [*attrs.get("grown_from", []),
                                                             attrs["study_fingerprint"]]})
    return out


def _append_runs(url: str, study, method: str, design, n_old: int, storage_options) -> None:
    """Append runs ``n_old ..`` of ``design`` to a method group: their inputs written, their responses left
    unwritten (fill values) and their status 0 (missing), so the runner computes them."""
    import dask.array as da
    import xarray as xr

    from tbcstudy.study import store as st

    n_new = len(design) - n_old
    sub = reorder(design, np.arange(n_old, len(design)))
    inputs = st._run_inputs(study, sub).assign_coords(run=np.arange(n_old, len(design)))
    existing = xr.open_zarr(url, group=method, zarr_format=3, consolidated=False,
                            storage_options=storage_options or None)
    data = {}
    for name, v in existing.data_vars.items():
        if name in inputs or "run" not in v.dims or v.dims[0] != "run":
            continue
        fill = np.nan if np.issubdtype(v.dtype, np.floating) else -1
        shape = (n_new, *v.shape[1:])
        data[name] = xr.Variable(v.dims, da.full(shape, fill, dtype=v.dtype, chunks=(1, *v.shape[1:])),
                                 dict(v.attrs))
    grown = xr.merge([inputs, xr.Dataset(data, coords={"run": inputs["run"]})], compat="override")
    attrs = dict(st._open_root(url, "r", storage_options)[method].attrs)  # an append rewrites them
    with fixed_width_strings():
        grown.to_zarr(url, group=method, append_dim="run", compute=False,
                      storage_options=storage_options or None, zarr_format=3, consolidated=False)
    g = st._open_root(url, "r+", storage_options)[method]
    g.attrs.update({**attrs, "runs": len(design), **group_attrs(study)})
    if method == "mc":
        g.attrs["samples"] = study.monte_carlo.samples


# --------------------------------------------------------------------------------------------------- reading


def _dataset(obj):
    return obj.to_dataset() if hasattr(obj, "to_dataset") else obj


def _json_attr(ds, name, default):
    value = ds.attrs.get(name)
    return default if value is None else json.loads(value) if isinstance(value, str) else value


def peaks(ds, names=None):
    """The group with ``{name}_peak`` (run,) added for each response: the largest |value| over the run (every
    dim but ``run``, NaN-aware), with the response's units. ``names`` default: every time-dependent response.
    """
    from tbcstudy.study.analysis import peak, response_names

    ds = _dataset(ds)
    out = ds.copy()
    for name in names or response_names(ds):
        p = peak(ds[name]).max("time") if "time" in ds[name].dims else np.abs(ds[name]).max(
            [d for d in ds[name].dims if d != "run"])
        label = ds[name].attrs.get("long_name", name)
        out[f"{name}_peak"] = ("run", np.asarray(p.values, dtype=float),
                               {"units": ds[name].attrs.get("units", ""), "long_name": f"peak over the run of {label}"})
    return out


def unstack_sweep(ds, *, with_peaks: bool = False):
    """``run`` replaced by the sweep's own dimensions: one per grid key (named after its coordinate, e.g.
    ``speed_kmh``, ``pga_lateral_g``), ``zip_point`` for zipped lists, and ``sample`` (the PEM point or
    Monte-Carlo sample within a sweep point) when a sweep point holds more than one run.

    ds : a method group of a store (Dataset or DataTree node) that holds a sweep. Other per-run coordinates
    (seeds, random variables, scenario keys) become coordinates on the new dimensions.
    with_peaks : add ``{name}_peak`` of every response first (:func:`peaks`)
    """
    import pandas as pd
    import xarray as xr

    ds = peaks(ds) if with_peaks else _dataset(ds)
    dims = _json_attr(ds, "sweep_dims", None)
    if dims is None:
        raise ValueError("this group holds no sweep (no sweep_dims attribute): nothing to unstack")
    zipped = _json_attr(ds, "sweep_zip_coordinates", [])
    levels, names = [], []
    for d in dims:
        if d == "zip_point":
            rows = list(zip(*(ds[c].values.tolist() for c in zipped), strict=True))
            order = {r: i for i, r in enumerate(dict.fromkeys(rows))}
            levels.append(np.array([order[r] for r in rows]))
        else:
            levels.append(np.asarray(ds[d].values))
        names.append(d)
    if int(np.max(ds["sample"].values, initial=0)) > 0:
        levels.append(np.asarray(ds["sample"].values))
        names.append("sample")
    index = pd.MultiIndex.from_arrays(levels, names=names)
    drop = [n for n in names if n in ds.coords] + [c for c in zipped if c in ds.coords]
    zip_coords = {c: ds[c] for c in zipped}
    base = ds.drop_vars(drop + ([] if "sample" in names else ["sample"]), errors="ignore")
    stacked = base.assign_coords(xr.Coordinates.from_pandas_multiindex(index, "run"))
    out = stacked.unstack("run")
    for c, v in zip_coords.items():
        rows = list(zip(*(ds[z].values.tolist() for z in zipped), strict=True))
        first = {}
        for r, value in zip(rows, v.values.tolist(), strict=True):
            first.setdefault(r, value)
        out = out.assign_coords({c: ("zip_point", np.asarray(list(first.values())), dict(v.attrs))})
    for n in names:
        if n in ds:
            out[n].attrs.update(ds[n].attrs)
    return out


# --------------------------------------------------------------------------------------------------- runs table

BOOKKEEPING = ("run_key", "weight", "status", "reason", "run_seconds", "attempts")


def _parameters(ds) -> list[str]:
    """Per-run inputs of a group: its (run,) coordinates, and for stores made before they existed, the
    dotted-name variables (skipped where a coordinate records the same scenario key)."""
    coords = [k for k, v in ds.coords.items() if v.dims == ("run",) and k != "run"]
    recorded = {ds[c].attrs.get("scenario_key") for c in coords}
    legacy = [k for k, v in ds.data_vars.items() if v.dims == ("run",) and k not in BOOKKEEPING
              and k not in recorded]
    # a fixed order (a store lists its arrays in the filesystem's order): the sweep's dimensions, the random
    # variables, the other scenario keys, then seed, sweep point and sample
    dims = [d for d in _json_attr(ds, "sweep_dims", []) if d in coords]
    rank = {"random_variable": 1, "scenario_key": 2, "seed": 3, "sweep": 4}
    tail = ("seed", "sweep_point", "sample")
    rest = sorted((c for c in coords if c not in dims),
                  key=lambda c: (rank.get(ds[c].attrs.get("role"), 1 if "drives" in ds[c].attrs else 2),
                                 tail.index(c) if c in tail else -1, c))
    return dims + rest + sorted(legacy)


def run_table(store, *, storage_options: Mapping | None = None):
    """One row per run of every method group: method, run, its parameters, status, reason, attempts, wall
    time and the whole-run peak of each safety index -> ``(pandas.DataFrame, units by column)``."""
    import pandas as pd

    from tbcstudy.study import store as st
    from tbcstudy.study.analysis import response_names

    tree = store if hasattr(store, "children") else st.open_store(store, storage_options=storage_options)
    meanings = st.RUN_STATUS          # int8 code -> "missing" | "ok" | "failed"
    frames, units = [], {}
    for method in [m for m in ("sweep", "pem", "mc") if m in tree.children]:
        ds = tree[method].to_dataset()
        params = _parameters(ds)
        responses = response_names(ds)
        indices = [n for n in INDEX_VARIABLES if n in responses] or responses
        with_peaks = peaks(ds, indices)
        cols: dict[str, Any] = {"method": np.full(ds.sizes["run"], method, dtype=object),
                                "run": ds["run"].values}
        for p in params:
            cols[p] = ds[p].values
            units[p] = ds[p].attrs.get("units", "")
        status = np.asarray(ds["status"].values)
        cols["status"] = np.array([meanings.get(int(s), str(s)) for s in status], dtype=object)
        cols["reason"] = np.array([str(r) for r in ds["reason"].values], dtype=object)
        cols["attempts"] = ds["attempts"].values
        cols["run_seconds"] = ds["run_seconds"].values
        units["run_seconds"] = "s"
        for n in indices:
            cols[f"{n}_peak"] = with_peaks[f"{n}_peak"].values
            units[f"{n}_peak"] = with_peaks[f"{n}_peak"].attrs.get("units", "")
        frames.append(pd.DataFrame(cols))
    if not frames:
        raise st.StoreError(f"{store}: no run groups (sweep/, pem/, mc/) in this store")
    return pd.concat(frames, ignore_index=True, sort=False), units


def format_table(df, units: Mapping[str, str]) -> str:
    """An aligned text table with units in the header ("lwrrd_peak (m)")."""
    shown = df.rename(columns={c: f"{c} ({units[c]})" for c in df.columns if units.get(c) not in (None, "", "1")})
    return shown.to_string(index=False, float_format=lambda x: f"{x:.6g}", na_rep="-")


def cmd_runs(args) -> int:
    """``tbcstudy runs STORE [--json|--csv] [--method M]``."""
    from tbcstudy.study import store as st

    try:
        df, units = run_table(args.store)
    except st.StoreError as exc:
        print(f"tbcstudy: error: {exc}", file=sys.stderr)
        return 2
    if args.method:
        if args.method not in set(df["method"]):
            print(f"tbcstudy: error: --method {args.method}: allowed: {', '.join(dict.fromkeys(df['method']))}",
                  file=sys.stderr)
            return 2
        df = df[df["method"] == args.method]
    if args.json:
        print(df.to_json(orient="records", double_precision=15))
    elif args.csv:
        sys.stdout.write(df.to_csv(index=False))
    else:
        print(format_table(df, units))
    return 0


def register(subparsers) -> None:
    """Add ``runs`` to an argparse subparsers object (handler in ``func``)."""
    p = subparsers.add_parser("runs", help="one row per run: parameters, status, reason, peak indices",
                              description="Lists each run of a study store with the values it was given (its "
                                          "coordinates), its status and failure reason, and the whole-run peak "
                                          "of each safety index.")
    p.add_argument("store", help="zarr store: path or fsspec URL")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="a JSON list of row objects")
    fmt.add_argument("--csv", action="store_true", help="CSV with a header row")
    p.add_argument("--method", help="only the runs of this group (sweep, pem or mc)")
    p.set_defaults(func=cmd_runs)
