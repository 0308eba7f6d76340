"""The study store: one zarr v3 hierarchy per study, on a local path or any fsspec URL.

Layout (INTERFACE.md "Study file and store")::

    /                 attrs: study (the study file text), study_fingerprint, study_source, tbcstudy_version,
                      created, updated, simulator, scenario (base scenario TOML), template_complete
    pem/, mc/, sweep/ run x time x ... responses; per-run inputs as (run,) coordinates with identifier names
                      and units (run_coordinates, below: random variables, the scenario keys they
                      set, seed, sweep point), the same scenario keys as dotted-name variables (0.2.0's), run_key,
                      weight, status (int8, flag_meanings), reason (fixed-width strings), run_seconds, attempts;
                      chunk run = 1
    summary/, density/, reliability/, fragility/   written by the driver at the end

The driver writes the template once; each run's task writes its own ``run`` region (responses first, its
status last, so a run killed mid-write reads as missing and is redone). Metadata is consolidated once at the
end, by the driver.

Commit markers (each a single, atomic write of the root ``zarr.json``): ``template_complete`` after the whole
template is written (a store without it holds nothing of value and is rewritten, whatever study made it);
``analysis_complete`` after every analysis group is written (cleared, together with the consolidated metadata,
before a driver changes anything); the consolidated metadata last. The driver's lock file
(``.tbcstudy-lock``, :mod:`tbcstudy.study.lock`) lives beside them and is never part of the zarr hierarchy.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
import zarr

from tbcstudy.core.response import STORE_CODES, RunStatus
from tbcstudy.data.schema import RUN_STATUS, complete_attrs
from tbcstudy.study.coords import coordinate_name, coordinate_names, units_of
from tbcstudy.study.design import METHOD_NAMES
from tbcstudy.study.keys import canonical_json, plain, sha256_hex
from tbcstudy.study.spec import scenario_keys

# the store's int8 codes of the core's run statuses (tbcstudy.core.response.STORE_CODES)
STATUS_MISSING, STATUS_OK, STATUS_FAILED = (STORE_CODES[s] for s in (RunStatus.MISSING, RunStatus.OK, RunStatus.FAILED))
FLAG_VALUES = np.array(sorted(RUN_STATUS), dtype=np.int8)
FLAG_MEANINGS = " ".join(RUN_STATUS[k] for k in sorted(RUN_STATUS))
RUN_VARIABLES = ("status", "reason", "run_seconds", "attempts")  # written by each run's task
ANALYSIS_GROUPS = ("summary", "density", "reliability", "fragility")
_ZARR = {"zarr_format": 3, "consolidated": False}


class StoreError(ValueError):
    """A store that cannot be used (missing, unreadable, not a tbcstudy store)."""


class StoreMismatchError(StoreError):
    """The store was made by a different study: refused, never mixed."""


def now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def store_url(store: str | os.PathLike) -> str:
    """A path or URL as the string zarr and fsspec take ("results/x.zarr", "memory://x", "s3://b/x.zarr").

    ``file://`` URLs become plain paths (zarr's local store creates directories; fsspec's would not)."""
    url = os.fspath(store) if isinstance(store, Path) else str(store)
    url = url[len("file://"):] if url.startswith("file://") else url
    # absolute, so that the path means the same on workers started in other directories (remote schedulers)
    return url if "://" in url else os.path.abspath(url)


def is_process_local(url: str) -> bool:
    """True for filesystems that live in one process's memory (other worker processes cannot see them)."""
    return url.startswith("memory://")


def _open_root(url: str, mode: str = "r", storage_options: Mapping | None = None):
    return zarr.open_group(url, mode=mode, zarr_format=3, storage_options=storage_options or None,
                           use_consolidated=False)


def root_attrs(url: str, storage_options: Mapping | None = None) -> dict[str, Any] | None:
    """The root attributes, or None if there is no zarr group at ``url``."""
    try:
        return dict(_open_root(url, "r", storage_options).attrs)
    except (FileNotFoundError, zarr.errors.GroupNotFoundError, zarr.errors.NodeTypeValidationError):
        return None


def _dataset_is_empty(url: str, storage_options: Mapping | None) -> bool:
    """True if the location holds nothing but the driver's lock files (a store the driver is about to make)."""
    if "://" in url and not url.startswith("file://"):
        return False
    path = url[len("file://"):] if url.startswith("file://") else url
    return os.path.isdir(path) and not [n for n in os.listdir(path) if not n.startswith(LOCK_PREFIX)]


LOCK_PREFIX = ".tbcstudy-lock"


def check_store(url: str, study, designs: Mapping[str, Any] | None = None,
                storage_options: Mapping | None = None) -> bool:
    """True if ``url`` holds a complete store of this study, False if there is nothing there yet.

    Raises StoreMismatchError if the store was made by a different study file (or by a tbcstudy version whose
    run keys differ), StoreError if ``url`` holds something that is not a tbcstudy store.
    """
    attrs = root_attrs(url, storage_options)
    if attrs is None:
        path = url[len("file://"):] if url.startswith("file://") else url
        if "://" not in url or url.startswith("file://"):
            if os.path.exists(path) and not _dataset_is_empty(url, storage_options):
                raise StoreError(f"{url}: exists and is not a zarr store; choose another --store")
        return False
    fp = attrs.get("study_fingerprint")
    if fp is None:
        raise StoreError(f"{url}: a zarr store that tbcstudy did not make (no study_fingerprint attribute); "
                         "choose another --store")
    if not attrs.get("template_complete", False):
        return False  # a half-made template (its driver died, or its study was wrong): nothing is kept
    if fp != study.fingerprint():
        if grow_plan(url, study, designs, storage_options, attrs=attrs):
            return True
        raise StoreMismatchError(
            f"{url}: this store was made by a different study file ({attrs.get('study_source', '?')}, "
            f"fingerprint {fp[:12]}, created {attrs.get('created', '?')}); the study {study.source} has "
            f"fingerprint {study.fingerprint()[:12]}. Refusing to mix them: use another --store or delete "
            "this one.")
    if designs:
        root = _open_root(url, "r", storage_options)
        for method, design in designs.items():
            stored = [str(k) for k in np.asarray(root[f"{method}/run_key"][:])]
            if stored != list(design.keys):
                raise StoreMismatchError(
                    f"{url}: the run keys of {method}/ differ from this study's although the study file is the "
                    f"same: the store was made by tbcstudy {attrs.get('tbcstudy_version', '?')} (this is "
                    f"{_version()}) or another simulator. Refusing to mix them: use another --store.")
    return True


def _version() -> str:
    from tbcstudy._version import __version__

    return __version__


def _response_template(result: xr.Dataset, n_runs: int, variables) -> xr.Dataset:
    """(run, ...) lazy arrays of fill values shaped like one run's responses; only metadata is written."""
    import dask.array as da

    out = {}
    for name in variables:
        v = result[name]
        if np.issubdtype(v.dtype, np.floating):
            dtype, fill = np.float64, np.nan
        elif np.issubdtype(v.dtype, np.integer):
            dtype, fill = v.dtype, -1
        else:
            raise StoreError(f"simulator output {name!r} has dtype {v.dtype}: responses are numbers")
        data = da.full((n_runs, *v.shape), fill, dtype=dtype, chunks=(1, *v.shape))
        attrs = dict(v.attrs)
        out[name] = xr.Variable(("run", *v.dims), data, attrs)
    coords = {k: c.variable for k, c in result.coords.items()}
    return xr.Dataset(out, coords=coords)


# per-run (component,) intensity measures kept beside the responses whenever the simulator gives them (the
# fragility may be fitted against them: outputs.intensity_measure)
RUN_INTENSITY_VARIABLES = ("pga_in_window_g", "pga_record_g")


def response_variables(result: xr.Dataset, wanted) -> list[str]:
    """The simulator outputs kept in the store: ``wanted`` (outputs.variables) or every time-dependent one,
    plus the per-run intensity measures (RUN_INTENSITY_VARIABLES) the simulator produces."""
    extra = [k for k in RUN_INTENSITY_VARIABLES if k in result.data_vars]
    if wanted is None:
        return [k for k, v in result.data_vars.items() if "time" in v.dims] + extra
    missing = [w for w in wanted if w not in result.data_vars]
    if missing:
        raise StoreError(f"outputs.variables {missing} are not produced by the simulator (it produces "
                         f"{list(result.data_vars)})")
    return list(wanted) + [k for k in extra if k not in wanted]


def _run_inputs(study, design) -> xr.Dataset:
    n = len(design)
    data = {}
    # the dotted-name variables of 0.2.0, kept for their readers; the (run,) coordinates with identifier names
    # (run_coordinates) hold the same values and are what ds.sel / where / groupby use
    for key, values in design.override_table().items():
        units = "g" if key.startswith("earthquake.pga_g") else ""
        values = _string_array(values, 16) if values.dtype.kind in "UO" else values
        data[key] = ("run", values, {"long_name": f"scenario key {key} of the run", "units": units})
    data["run_key"] = ("run", _string_array(design.keys, 64),
                       {"long_name": "content hash of (scenario after overrides, version, seed, simulator)"})
    data["weight"] = ("run", design.weights, {"long_name": f"{METHOD_NAMES[design.method]} weight",
                                              "units": "1"})
    data["status"] = ("run", np.zeros(n, np.int8), {"long_name": "run status", "flag_values": FLAG_VALUES,
                                                    "flag_meanings": FLAG_MEANINGS})
    data["reason"] = ("run", _string_array([""] * n, REASON_CHARS), {"long_name": "why the run failed"})
    data["run_seconds"] = ("run", np.full(n, np.nan), {"long_name": "simulator wall time", "units": "s"})
    data["attempts"] = ("run", np.zeros(n, np.int16), {"long_name": "attempts made"})
    coords = {"run": ("run", np.arange(n), {"long_name": "run index"}), **run_coordinates(study, design)}
    return xr.Dataset(data, coords=coords)


def create_store(url: str, study, designs: Mapping[str, Any], result: xr.Dataset,
                 storage_options: Mapping | None = None, *, between=None) -> None:
    """Write the root attributes and each method's template (metadata and per-run inputs only).

    result : one run's output (or the simulator's template) giving the responses' variables, dims and coords.
    between : optional callable(method) called after each method's group is written (fault-injection tests)
    """
    _clear_keeping_lock(url, storage_options)
    root = _open_root(url, "a", storage_options)
    root.attrs.update({
        "title": f"tbcstudy study {study.name}", "study": study.text, "study_source": study.source,
        "study_fingerprint": study.fingerprint(), "tbcstudy_version": _version(), "created": now(),
        "updated": now(), "simulator": study.simulator, "scenario": study.scenario.to_toml(),
        "methods": list(designs), "template_complete": False, "Conventions": "CF-1.10",
        **sweep_root_attrs(study),
        **_provenance(study),
    })
    variables = response_variables(result, study.outputs.variables)
    for method, design in designs.items():
        ds = xr.merge([_run_inputs(study, design), _response_template(result, len(design), variables)])
        ds = complete_attrs(ds)  # every variable of a store has units and a long name (data/schema.py)
        ds.attrs.update({"method": method, "runs": len(design)})
        if method == "pem":
            ds.attrs.update({"rule": study.pem.rule, "points_per_variable": study.pem.points})
        elif method == "mc":
            ds.attrs.update({"sampling": study.monte_carlo.sampling, "samples": study.monte_carlo.samples,
                             "sampling_seed": study.monte_carlo.seed})
        ds.attrs.update(sweep_group_attrs(study))
        encoding = {k: {"chunks": (1,)} for k in RUN_VARIABLES}
        with fixed_width_strings():
            ds.to_zarr(url, group=method, mode="w", compute=False, encoding=encoding,
                       storage_options=storage_options or None, **_ZARR)
        if between is not None:
            between(method)
    root = _open_root(url, "r+", storage_options)
    root.attrs["template_complete"] = True


def _provenance(study) -> dict[str, Any]:
    """Root attributes that say how the study was admitted and changed: kept beside the study text."""
    return {"growth_fingerprint": study.growth_fingerprint(), "simulator_trust": study.simulator_trust(),
            "scenario_overrides": canonical_json(dict(study.scenario_overrides)), "analysis_complete": False}


def _clear_keeping_lock(url: str, storage_options: Mapping | None) -> None:
    """Remove whatever a half-made template left, but not the driver's lock file (zarr's mode "w" would)."""
    import shutil

    if "://" not in url or url.startswith("file://"):
        path = url[len("file://"):] if url.startswith("file://") else url
        os.makedirs(path, exist_ok=True)
        for name in os.listdir(path):
            if name.startswith(LOCK_PREFIX):
                continue
            full = os.path.join(path, name)
            shutil.rmtree(full) if os.path.isdir(full) and not os.path.islink(full) else os.remove(full)
        return
    import fsspec

    fs, root = fsspec.core.url_to_fs(url, **dict(storage_options or {}))
    if not fs.exists(root):
        return
    for entry in fs.ls(root, detail=False):
        if not entry.rstrip("/").rsplit("/", 1)[-1].startswith(LOCK_PREFIX):
            fs.rm(entry, recursive=True)


@contextlib.contextmanager
def quiet_lock():
    """A context in which zarr does not warn about the driver's lock file while it lists the hierarchy."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=r"Object at \.tbcstudy-lock", category=UserWarning)
        yield


def is_consolidated(url: str, storage_options: Mapping | None = None) -> bool:
    """True if the root metadata holds consolidated metadata (read from the root ``zarr.json`` itself)."""
    import json

    try:
        if "://" not in url or url.startswith("file://"):
            path = os.path.join(url[len("file://"):] if url.startswith("file://") else url, "zarr.json")
            with open(path, encoding="utf-8") as fh:
                meta = json.load(fh)
        else:
            import fsspec

            fs, root = fsspec.core.url_to_fs(url, **dict(storage_options or {}))
            meta = json.loads(fs.cat_file(root.rstrip("/") + "/zarr.json"))
    except (OSError, ValueError):
        return False
    return meta.get("consolidated_metadata") is not None


def drop_consolidated(url: str, storage_options: Mapping | None = None) -> None:
    """Remove the consolidated metadata and clear ``analysis_complete`` before a driver changes the store, so
    that a driver killed afterwards never leaves a listing (or an analysis) that no longer describes the
    store."""
    import json

    if "://" not in url or url.startswith("file://"):
        path = os.path.join(url[len("file://"):] if url.startswith("file://") else url, "zarr.json")
        with open(path, encoding="utf-8") as fh:
            meta = json.load(fh)
        had = meta.pop("consolidated_metadata", None) is not None
        if not had and not meta.get("attributes", {}).get("analysis_complete", False):
            return
        meta.setdefault("attributes", {})["analysis_complete"] = False
        tmp = f"{path}.tmp-{os.getpid()}"
        with open(tmp, "w", encoding="utf-8") as fh:
            json.dump(meta, fh, indent=2)
        os.replace(tmp, path)  # atomic: a reader sees the old or the new root, never half of one
        return
    import fsspec

    fs, root = fsspec.core.url_to_fs(url, **dict(storage_options or {}))
    path = root.rstrip("/") + "/zarr.json"
    meta = json.loads(fs.cat_file(path))
    meta.pop("consolidated_metadata", None)
    meta.setdefault("attributes", {})["analysis_complete"] = False
    fs.pipe_file(path, json.dumps(meta, indent=2).encode())


# --------------------------------------------------------------------------------------------------- growth
def grow_plan(url: str, study, designs: Mapping[str, Any] | None, storage_options: Mapping | None = None, *,
              attrs: Mapping[str, Any] | None = None) -> dict[str, tuple[int, int]]:
    """{method: (stored runs, runs of the study)} if the store can grow into ``study``: it differs from the
    stored study only in the Monte-Carlo size and every stored run key is the same run of the new design (the
    stored runs are its first runs). {} if the studies are the same size; StoreMismatchError otherwise."""
    attrs = dict(attrs if attrs is not None else root_attrs(url, storage_options) or {})
    if attrs.get("study_fingerprint") == study.fingerprint():
        return {}
    stored_growth = attrs.get("growth_fingerprint")
    if stored_growth is None or stored_growth != study.growth_fingerprint() or not designs:
        return {}
    root = _open_root(url, "r", storage_options)
    plan = {}
    for method, design in designs.items():
        group = root[method]
        # the group's committed size: a growth killed midway has resized arrays beyond it
        committed = int(group.attrs.get("runs", group["run_key"].shape[0]))
        stored = [str(k) for k in np.asarray(group["run_key"][:committed])]
        new = list(design.keys)
        if stored == new:
            if group["run_key"].shape[0] == committed and method == "mc":
                plan[method] = (committed, committed)  # grown before a kill: the study is committed again
            continue
        if len(new) < len(stored) or new[: len(stored)] != stored:
            hint = ""
            if method == "mc" and study.monte_carlo.sampling == "lhs" and len(new) > len(stored):
                hint = (f" A Latin hypercube grows by nesting: add nested = [{len(stored)}] to [monte_carlo] "
                        "(its first points are then the stored design).")
            elif len(new) < len(stored):
                hint = " A design does not shrink."
            raise StoreMismatchError(
                f"{url}: the study {study.source} changes only the number of Monte-Carlo samples "
                f"({len(stored)} -> {len(new)}), but its first {min(len(stored), len(new))} runs are not the "
                f"stored ones.{hint} Use another --store to start afresh.")
        # the store's time axis was sized by the longest stored run: an added run may not last longer
        try:
            longest_new = max(s.duration() for s in design.scenarios[len(stored):])
            longest_old = max(s.duration() for s in design.scenarios[:len(stored)])
        except Exception:  # noqa: BLE001 -- a duration the solver decides: checked by each run instead
            longest_new = longest_old = 0.0
        if longest_new > longest_old * (1 + 1e-12):
            raise StoreMismatchError(f"{url}: the added {method} runs last up to {longest_new:.6g} s, longer than "
                                     f"the stored ones ({longest_old:.6g} s) that sized the store's time axis: use "
                                     "another --store")
        plan[method] = (len(stored), len(new))
    return plan


def grow_store(url: str, study, designs: Mapping[str, Any], plan: Mapping[str, tuple[int, int]],
               storage_options: Mapping | None = None, *, between=None) -> None:
    """Extend the run groups of ``plan`` to the new design sizes: every (run, ...) array is resized, the new
    runs' inputs written (and the weights of all runs, 1/N), their status left missing; the study's text and
    fingerprint are updated last, so a driver killed midway leaves a store the same command grows again
    (each step can be repeated)."""
    root = _open_root(url, "r+", storage_options)
    so = storage_options or None
    for method, (old, new) in plan.items():
        group = root[method]
        for _name, arr in group.arrays():
            dims = tuple(arr.metadata.dimension_names or ())
            if dims[:1] == ("run",) and arr.shape[0] != new:
                arr.resize((new, *arr.shape[1:]))
        inputs = _run_inputs(study, designs[method])
        fresh = inputs[[k for k in inputs.data_vars if k not in RUN_VARIABLES and k != "weight"]]
        fresh.isel(run=slice(old, new)).to_zarr(url, group=method, region={"run": slice(old, new)},
                                                storage_options=so, **_ZARR)
        inputs[["weight"]].to_zarr(url, group=method, region={"run": slice(0, new)}, storage_options=so, **_ZARR)
        status = np.asarray(group["status"][old:new])
        for k in np.flatnonzero(status == STATUS_MISSING):
            i = old + int(k)
            marker = inputs[list(RUN_VARIABLES)].isel(run=slice(i, i + 1)).drop_vars("run")
            marker.to_zarr(url, group=method, region={"run": slice(i, i + 1)}, storage_options=so, **_ZARR)
        group.attrs.update({"runs": new, "samples": study.monte_carlo.samples if method == "mc" else new})
        if between is not None:
            between(method)
    root = _open_root(url, "r+", storage_options)
    root.attrs.update({"study": study.text, "study_source": study.source, "study_fingerprint": study.fingerprint(),
                       "growth_fingerprint": study.growth_fingerprint(), "updated": now(),
                       "grown_from": {m: old for m, (old, _) in plan.items()}})


def store_shape(url: str, method: str, storage_options: Mapping | None = None) -> tuple[np.ndarray, list[str]]:
    """(time coordinate, response variable names) of a method's group."""
    g = _open_root(url, "r", storage_options)[method]
    time = np.asarray(g["time"][:])
    names = [k for k, a in g.arrays() if "run" in (a.metadata.dimension_names or ())
             and ("time" in (a.metadata.dimension_names or ()) or k in RUN_INTENSITY_VARIABLES)]
    return time, names


def read_status(url: str, method: str, storage_options: Mapping | None = None) -> np.ndarray:
    """int8 status per run (0 missing, 1 ok, 2 failed), read directly from the store."""
    return np.asarray(_open_root(url, "r", storage_options)[f"{method}/status"][:], dtype=np.int8)


def read_run_table(url: str, method: str, storage_options: Mapping | None = None) -> dict[str, np.ndarray]:
    g = _open_root(url, "r", storage_options)[method]
    return {k: np.asarray(g[k][:]) for k in ("status", "reason", "attempts", "run_seconds")}


def write_run(url: str, method: str, index: int, result: xr.Dataset | None, *, status: int, reason: str,
              seconds: float, attempts: int, storage_options: Mapping | None = None) -> None:
    """Write one run's region: its responses (if any), then its status (the commit marker)."""
    region = {"run": slice(index, index + 1)}
    so = storage_options or None
    # fixed-width since the run coordinates; a store made before keeps its variable-length strings
    stored = _open_root(url, "r", storage_options)[f"{method}/reason"].dtype
    reason_array = (_string_array([reason[:REASON_CHARS]], REASON_CHARS) if np.dtype(stored).kind == "U"
                    else np.array([reason], dtype=object))
    if result is not None:
        result.to_zarr(url, group=method, region=region, storage_options=so, **_ZARR)
    marker = xr.Dataset({
        "status": ("run", np.array([status], np.int8)),
        "reason": ("run", reason_array),
        "run_seconds": ("run", np.array([seconds], np.float64)),
        "attempts": ("run", np.array([attempts], np.int16)),
    })
    with fixed_width_strings():
        marker.to_zarr(url, group=method, region=region, storage_options=so, **_ZARR)


def fit_to_store(result: xr.Dataset, time: np.ndarray, names: list[str]) -> xr.Dataset:
    """One run's output as a (run = 1) region of the store: the kept variables, padded with NaN in time if the
    run is shorter than the store's time axis. Raises ValueError if it does not fit."""
    t = np.asarray(result["time"].values)
    if t.size > time.size or not np.allclose(t, time[: t.size], rtol=0, atol=1e-9 * max(1.0, time[-1])):
        raise ValueError(f"the run's time axis ({t.size} steps to {t[-1]:.6g} s) does not match the store's "
                         f"({time.size} steps to {time[-1]:.6g} s)")
    out = {}
    for name in names:
        if name not in result:
            raise ValueError(f"the run did not produce {name!r}")
        v = result[name].variable
        data = np.asarray(v.values)
        if t.size < time.size and "time" in v.dims:
            pad = [(0, 0)] * data.ndim
            pad[v.dims.index("time")] = (0, time.size - t.size)
            fill = np.nan if np.issubdtype(data.dtype, np.floating) else -1
            data = np.pad(data, pad, constant_values=fill)
        out[name] = xr.Variable(("run", *v.dims), data[None, ...])
    return xr.Dataset(out)


def write_group(url: str, path: str, ds: xr.Dataset, storage_options: Mapping | None = None) -> None:
    """(Re)write an analysis group (summary/, density/, ...) as a whole."""
    ds.to_zarr(url, group=path, mode="w", storage_options=storage_options or None, **_ZARR)


def finish_store(url: str, storage_options: Mapping | None = None, *, analysed: bool = True) -> None:
    """Stamp the update time (and ``analysis_complete``) and consolidate the metadata (once, by the driver,
    at the end)."""
    root = _open_root(url, "r+", storage_options)
    root.attrs.update({"updated": now(), "analysis_complete": bool(analysed)})
    with warnings.catch_warnings(), fixed_width_strings():  # "consolidated metadata is not part of the v3
        warnings.simplefilter("ignore", UserWarning)          # spec": known, wanted; and the lock file beside it
        zarr.consolidate_metadata(root.store, path=root.path or None, zarr_format=3)


def open_store(url: str | os.PathLike, *, storage_options: Mapping | None = None) -> xr.DataTree:
    """The store as an ``xarray.DataTree``, lazily (no response data is read until used).

    url : local path or fsspec URL ("file://...", "memory://...", "s3://bucket/x.zarr" with storage_options)
    """
    url = store_url(url)
    attrs = root_attrs(url, storage_options)
    if attrs is None:
        raise StoreError(f"{url}: no study store here")
    try:
        consolidated = _open_root(url, "r", storage_options).metadata.consolidated_metadata is not None
    except Exception:  # noqa: BLE001 -- a store without a readable root is reported by open_datatree
        consolidated = False
    with quiet_lock():
        tree = xr.open_datatree(url, engine="zarr", consolidated=consolidated, zarr_format=3,
                                storage_options=storage_options or None)
    return tree


# ------------------------------------------------------------------------------------------------------------
# Fixed-width strings, the (run,) coordinates of a method group, and the attributes a sweep adds

REASON_CHARS = 1024  # a failure reason is stored in fixed-width strings (see _run_inputs), cut beyond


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


def sweep_group_attrs(study) -> dict[str, Any]:
    """Attributes of a method group that :func:`tbcstudy.study.sweep.unstack_sweep` reads (JSON text: zarr
    attributes are JSON): the sweep, its dimensions (one per grid key, named after its coordinate, and
    ``zip_point`` for the zipped rows) and the coordinates of the zipped keys."""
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


def sweep_root_attrs(study) -> dict[str, Any]:
    """Root attributes a sweep adds: its core fingerprint (what :func:`tbcstudy.study.sweep.align_to_store`
    compares to let a store grow)."""
    fp = core_fingerprint(study)
    return {} if fp is None else {"study_core_fingerprint": fp}
