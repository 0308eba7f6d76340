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

Where the parts live (the study layer's one-way order; each module imports only those above it here)::

    keys, coords          run keys and hashes; the coordinate-name rules (coordinate_name, units_of, RESERVED)
    spec                  the study file, with the [sweep] table (SweepSpec, parse_sweep, scenario_keys)
    design                the runs, with the sweep's (build_sweep_design, point_id, reorder)
    store                 the zarr layout, with the fixed-width strings, run_coordinates and the sweep attributes
    analysis              the analysis groups
    sweep (this module)   growing a store (align_to_store), unstack_sweep / peaks, the runs table, `tbcstudy runs`

Every name this module had in 0.3.0 is still importable from it.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Mapping
from typing import Any

import numpy as np

from tbcstudy.study import store as st
from tbcstudy.study.analysis import peak, response_names

# the parts of a sweep that live below this module, re-exported under their 0.3.0 names
from tbcstudy.study.coords import (  # noqa: F401
    GENERIC_LEAVES,
    RESERVED,
    UNIT_SUFFIXES,
    coordinate_name,
    coordinate_names,
    units_of,
)
from tbcstudy.study.design import build_sweep_design, point_id, point_overrides, reorder  # noqa: F401
from tbcstudy.study.spec import (  # noqa: F401
    MAX_POINTS,
    SWEEP_KINDS,
    SweepSpec,
    check_coordinate_names,
    parse_sweep,
    scenario_keys,
)
from tbcstudy.study.store import (  # noqa: F401
    REASON_CHARS,
    core_fingerprint,
    fixed_width_strings,
    run_coordinates,
)
from tbcstudy.study.store import sweep_group_attrs as group_attrs
from tbcstudy.study.store import sweep_root_attrs as root_attrs  # noqa: F401

#: responses listed first by ``tbcstudy runs`` (the safety indices); others follow when none is present
INDEX_VARIABLES = ("lwrrd", "derailment_factor", "offload_factor", "wheel_lateral_force", "carbody_acceleration")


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

    ds = _dataset(ds)
    out = ds.copy()
    for name in names or response_names(ds):
        p = peak(ds[name]).max("time") if "time" in ds[name].dims else np.abs(ds[name]).max(
            [d for d in ds[name].dims if d != "run"])
        label = ds[name].attrs.get("long_name", name)
        out[f"{name}_peak"] = ("run", np.asarray(p.values, dtype=float),
                               {"units": ds[name].attrs.get("units", ""), "long_name": f"peak over the run of {label}"})
    return out


def unstack_sweep(ds, *, with_peaks: bool = False, histories: bool = True):
    """``run`` replaced by the sweep's own dimensions: one per grid key (named after its coordinate, e.g.
    ``speed_kmh``, ``pga_lateral_g``), ``zip_point`` for zipped lists, and ``sample`` (the PEM point or
    Monte-Carlo sample within a sweep point) when a sweep point holds more than one run.

    ds : a method group of a store (Dataset or DataTree node) that holds a sweep. Other per-run coordinates
    (seeds, random variables, scenario keys) become coordinates on the new dimensions.
    with_peaks : add ``{name}_peak`` of every response first (:func:`peaks`)
    histories : False drops every time-dependent variable first (e.g. keep only the peaks: far less to read)

    The group is read into memory before it is unstacked: unstacking reorders ``run``, and on a lazily opened
    store xarray would make that a vectorised zarr selection, one Python step per element (measured: more than
    10 minutes for 576 sec44 runs, against seconds to read them).
    """
    import pandas as pd
    import xarray as xr

    ds = peaks(ds) if with_peaks else _dataset(ds)
    if not histories and "time" in ds.dims:
        ds = ds.drop_dims("time")
    ds = ds.load()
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
