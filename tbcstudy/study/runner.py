"""``run_study``: a study's runs scheduled by dask, each written by its own task into the store.

The driver loads and checks the study, builds the designs and bounds their work (all before touching the
store), takes the store's lock (one driver per store), checks (creates, or grows) the store, joins or starts
the dask cluster, submits one task per run that the store does not hold yet (dask ``key=`` its run key), shows
progress, and at the end writes the analysis groups and consolidates the metadata. Completion is read from the
store, so a relaunch after a crash - of a run, a worker, or the driver itself - redoes exactly what is
missing. Results never travel through the scheduler: a task returns a small status dict.

Errors before the first run are bad input (StudyError and its kinds: exit code 2 in the CLI): a study file or
scenario, too much work (:mod:`tbcstudy.study.bounds`), a store that cannot be written or is held by another
driver, an unreachable scheduler, a first run that fails on bad input. Errors after it (the scheduler or the
store going away) stop the driver with the runs done kept (exit code 1); the same command then finishes.

Fault-injection hook (tests only): with ``TBCSTUDY_FAULT_PAUSE=PHASE`` (``design``, ``template``, ``grow``,
``runs:N`` after N runs, ``analysis``, ``consolidation``) and ``TBCSTUDY_FAULT_FILE=PATH`` the driver writes
its pid to PATH when it reaches PHASE and waits there until PATH is removed (or the driver is killed).
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from tbcstudy.data.schema import is_finished
from tbcstudy.study import bounds
from tbcstudy.study import store as st
from tbcstudy.study.design import build_design
from tbcstudy.study.keys import task_key
from tbcstudy.study.lock import StoreLock
from tbcstudy.study.spec import Study, StudyError, load_study, resolve_simulator
from tbcstudy.study.sweep import align_to_store

log = logging.getLogger(__name__)

SCHEDULER_TIMEOUT_S = 10.0
FAULT_PAUSE_ENV, FAULT_FILE_ENV = "TBCSTUDY_FAULT_PAUSE", "TBCSTUDY_FAULT_FILE"
_fired: set[str] = set()


class ProbeFailed(RuntimeError):
    """The first run failed, so the store's layout is unknown and nothing was stored; the message is the
    simulator's own. ``bad_input`` is True when the simulator rejected its input (exit code 2)."""

    def __init__(self, message: str, bad_input: bool = False):
        self.bad_input = bad_input
        super().__init__(message)


class SchedulerUnreachable(StudyError):
    """``--scheduler`` (or DASK_SCHEDULER_ADDRESS) is malformed or does not answer (exit code 2)."""


class DriverStopped(RuntimeError):
    """The scheduler or the store went away mid-study; the runs done are kept (exit code 1)."""


# --------------------------------------------------------------------------------------------------- faults
def fault_point(phase: str, count: int | None = None) -> None:
    """Pause here if TBCSTUDY_FAULT_PAUSE names this phase (see the module docstring); a no-op otherwise."""
    want = os.environ.get(FAULT_PAUSE_ENV)
    if not want or want in _fired:
        return
    name, _, n = want.partition(":")
    if name != phase or (n and (count is None or count < int(n))):
        return
    _fired.add(want)
    path = os.environ[FAULT_FILE_ENV]
    with open(f"{path}.tmp", "w", encoding="ascii") as fh:
        fh.write(str(os.getpid()))
    os.replace(f"{path}.tmp", path)
    while os.path.exists(path):
        time.sleep(0.02)


# ------------------------------------------------------------------------------------------------ the tasks
@dataclass(frozen=True)
class RunTask:
    """Everything a worker needs for one run (picklable plain data; the scenario is rebuilt on the worker).

    ``url`` and ``scenario_base_dir`` are absolute (or URLs): a worker started in another directory, or on
    another machine with the same shared filesystem, finds the store and the scenario's files."""

    url: str
    method: str
    index: int
    key: str
    scenario: dict
    scenario_source: str
    scenario_base_dir: str
    simulator: str
    options: dict
    names: tuple[str, ...]
    attempt: int
    storage_options: dict | None


def execute_run(task: RunTask) -> dict[str, Any]:
    """Run the simulator for one run and write its region of the store; return a small status dict.

    An exception or a status of the simulator other than "ok" or "derailed" (a finished result: the run ended
    at the derailment event) is recorded as a failed run with its reason; only an error writing the store
    propagates (the driver then stops: the store is full, read-only or gone).
    """
    from tbcstudy.core.model.scenario import from_mapping

    t0 = time.perf_counter()
    region, reason, sim_s = None, "", float("nan")
    try:
        scenario = from_mapping(task.scenario, source=task.scenario_source, base_dir=task.scenario_base_dir)
        simulate = resolve_simulator(task.simulator)
        ts = time.perf_counter()
        result = simulate(scenario, **task.options)
        sim_s = time.perf_counter() - ts
        status_text = str(result.attrs.get("status", "ok"))
        try:
            # the store's time axis is read here, not shipped with every task (it can be 10^5 floats)
            time_axis, _ = st.store_shape(task.url, task.method, task.storage_options)
            region = st.fit_to_store(result, time_axis, list(task.names))
        except ValueError as exc:
            status_text = f"output does not fit the store: {exc}" if is_finished(status_text) else status_text
        if not is_finished(status_text):
            # a failed run's status and, for status "failed", what failed (data.convert's "reason" attribute)
            reason = ": ".join(x for x in (status_text, str(result.attrs.get("reason", ""))) if x)
    except Exception as exc:  # noqa: BLE001 -- any failure of one run is recorded, the study goes on
        reason = f"{type(exc).__name__}: {exc}"
        if not np.isfinite(sim_s):
            sim_s = time.perf_counter() - t0
    status = st.STATUS_FAILED if reason else st.STATUS_OK
    tw = time.perf_counter()
    st.write_run(task.url, task.method, task.index, region, status=status, reason=reason, seconds=sim_s,
                 attempts=task.attempt + 1, storage_options=task.storage_options)
    t1 = time.perf_counter()
    # the cost split the service benchmark reports (the simulator's own time-stepping wall time, if it says)
    loop_s = float(result.attrs.get("solver_integration_wall_time_s", float("nan"))) if region is not None \
        else float("nan")
    return {"method": task.method, "index": task.index, "key": task.key, "status": status, "reason": reason,
            "seconds": sim_s, "task_seconds": t1 - t0, "attempt": task.attempt + 1, "loop_seconds": loop_s,
            "write_seconds": t1 - tw, "max_rss_mib": _max_rss_mib()}


def _max_rss_mib() -> float:
    """This process's peak resident memory so far (MiB; NaN where the platform does not say)."""
    try:
        import resource
    except ImportError:
        return float("nan")
    kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / (1024.0 * 1024.0) if sys.platform == "darwin" else kb / 1024.0   # bytes on macOS, KiB on Linux


def _probe(simulator: str, scenario: dict, source: str, base_dir: str, options: dict):
    """One run on a worker: ("ok", dataset) or ("error", (message, bad input?)) - an exception is returned,
    not raised, because exceptions with their own constructor arguments do not always survive pickling."""
    from tbcstudy.core.model.scenario import from_mapping

    try:
        return "ok", resolve_simulator(simulator)(from_mapping(scenario, source=source, base_dir=base_dir), **options)
    except Exception as exc:  # noqa: BLE001 -- reported to the driver as the simulator's own message
        bad = hasattr(exc, "key") and hasattr(exc, "allowed")  # ScenarioError / StudyError: names key and value
        return "error", (str(exc) if bad else f"{type(exc).__name__}: {exc}", bad)


def _by_duration(designs) -> list[tuple[str, int]]:
    """(method, index) of every run, longest simulated duration first (the store's time axis must hold it)."""
    runs = [(m, i) for m, d in designs.items() for i in range(len(d))]
    try:
        durations = [designs[m].scenarios[i].duration() for m, i in runs]
    except Exception:  # noqa: BLE001 -- a duration that needs the solver: keep the design order
        return runs
    order = np.argsort(-np.asarray(durations), kind="stable")
    return [runs[k] for k in order]


def _template(study: Study, designs, client, phase):
    """(one run's output, (method, index, seconds) of that run or None): the simulator's cheap ``template``
    hook if it has one, else a real run of the longest scenario on a worker, whose output comes back once and
    is written into its own region (so it is not computed twice)."""
    simulate = study.load_simulator()
    options = dict(study.simulator_options)
    candidates = _by_duration(designs)
    hook = getattr(simulate, "template", None)
    if callable(hook):
        m, i = candidates[0]
        return hook(designs[m].scenarios[i], **options), None
    errors, bad = [], []
    for m, i in candidates[:3]:
        phase("probe", f"first run ({m} run {i}, the longest) on a worker, to learn the store's layout; it "
                       "includes compiling the simulator (about 20 s for the coupled solver)")
        s = designs[m].scenarios[i]
        t0 = time.perf_counter()
        kind, out = client.submit(_probe, study.simulator, s.to_dict(), s.source, s.base_dir, options,
                                  pure=False).result()
        if kind == "error":
            errors.append(f"{m} run {i}: {out[0]}")
            bad.append(out[1])
            if out[1]:
                break  # the simulator rejected its input: the same input fails every run
            continue
        if is_finished(str(out.attrs.get("status", "ok"))):   # a derailed run is a result with the full time axis
            return out, (m, i, time.perf_counter() - t0)
        errors.append(f"{m} run {i}: {out.attrs.get('status')}")
    raise ProbeFailed("the first run failed, so nothing was stored (the store's layout comes from a run): "
                      + "; ".join(errors), bad_input=any(bad))


# -------------------------------------------------------------------------------------------------- cluster
@contextlib.contextmanager
def script_not_reimported():
    """While our LocalCluster lives, spawned worker processes do not re-run the user's ``__main__`` script.

    multiprocessing's spawn start method re-imports the parent's main module in every child (by its file, or
    by its module name for ``python -m``), so an unguarded script that calls ``run_study`` would run again in
    each worker. The kernels live in package modules (DESIGN.md), so the workers never need ``__main__``:
    hiding its file and spec from multiprocessing while the cluster starts and restarts workers is safe."""
    main = sys.modules.get("__main__")
    if main is None or getattr(main, "__file__", None) is None:
        yield
        return
    saved_file, saved_spec = main.__file__, getattr(main, "__spec__", None)
    del main.__file__
    main.__spec__ = None
    try:
        yield
    finally:
        main.__file__, main.__spec__ = saved_file, saved_spec


def _refuse_reimport() -> None:
    """run_study called while a worker process re-imports a script (a cluster the user made in an unguarded
    script): say what to do instead of starting clusters inside workers."""
    main = sys.modules.get("__main__")
    if getattr(main, "__name__", None) == "__mp_main__":
        raise RuntimeError("run_study was called while a dask worker process re-imported your script (the spawn "
                           "start method runs the main script again in each worker). Put the code that starts "
                           "the cluster and the study under `if __name__ == \"__main__\":`, or let run_study "
                           "start the cluster itself (no client= argument).")


def check_scheduler_address(address: str, source: str = "--scheduler") -> str:
    """The address if it is a well-formed dask address (scheme://host:port); SchedulerUnreachable otherwise."""
    from distributed.comm import parse_address, parse_host_port
    from distributed.comm.registry import backends

    try:
        scheme, loc = parse_address(address)
        if scheme not in backends:
            raise ValueError(f"unknown scheme {scheme!r}")
        if scheme in ("tcp", "tls", "ws", "wss"):
            host, port = parse_host_port(loc)
            if not host or not port:
                raise ValueError("no port")
    except (ValueError, TypeError) as exc:
        raise SchedulerUnreachable(source, "address", address, f"a dask scheduler address such as "
                                   f"tcp://host:8786 ({exc})") from None
    return address


def _client(client, workers: int, scheduler: str | None, url: str, stack: contextlib.ExitStack):
    """The given client, one joined to ``scheduler``/DASK_SCHEDULER_ADDRESS (reachable within
    SCHEDULER_TIMEOUT_S, else SchedulerUnreachable), or one of a new LocalCluster(n_workers=workers,
    threads_per_worker=1, processes=True); what this call creates is closed by ``stack``."""
    from distributed import Client, LocalCluster

    if client is not None:
        return client
    source = "--scheduler" if scheduler else "DASK_SCHEDULER_ADDRESS"
    address = scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS")
    if address:
        check_scheduler_address(address, source)
        try:
            joined = Client(address, timeout=SCHEDULER_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise SchedulerUnreachable(source, "address", address, f"no dask scheduler answered within "
                                       f"{SCHEDULER_TIMEOUT_S:.0f} s ({type(exc).__name__}: {exc})") from None
        stack.callback(joined.close)
        return joined
    # A memory:// store lives in this process only: worker processes could not see it, so use threads.
    processes = not st.is_process_local(url)
    if processes:
        stack.enter_context(script_not_reimported())
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=processes,
                           dashboard_address=":0", silence_logs=logging.ERROR)
    stack.callback(cluster.close)
    own = Client(cluster)
    stack.callback(own.close)
    return own


class _WorkerWatch:
    """Polls the scheduler's worker list so that a lost worker is reported (dask replaces it and re-runs its
    task quietly otherwise)."""

    def __init__(self, client, every_s: float = 1.0):
        self.client, self.every_s = client, every_s
        self.lost: list[str] = []
        self._seen: set[str] = set()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="tbcstudy-worker-watch", daemon=True)

    def _workers(self) -> set[str]:
        return set(self.client.scheduler_info(n_workers=-1).get("workers", {}))

    def start(self):
        try:
            self._seen = self._workers()
        except Exception:  # noqa: BLE001 -- no worker list: nothing to watch
            return self
        self._thread.start()
        return self

    def _loop(self):
        while not self._stop.wait(self.every_s):
            try:
                now = self._workers()
            except Exception:  # noqa: BLE001 -- the scheduler is going away: the driver reports that
                return
            self.lost += sorted(self._seen - now)
            self._seen = now

    def take(self) -> list[str]:
        out, self.lost = self.lost, []
        return out

    def stop(self):
        self._stop.set()


# ---------------------------------------------------------------------------------------------------- study
def _phase_reporter(progress, t0: float):
    def phase(name: str, message: str, **extra):
        if progress is not None:
            progress({"event": "phase", "phase": name, "message": message,
                      "elapsed_s": time.perf_counter() - t0, **extra})
    return phase


def _n_workers(client) -> int:
    try:
        return max(1, len(client.scheduler_info(n_workers=-1).get("workers", {})))
    except Exception:  # noqa: BLE001 -- an ETA without the worker count
        return 1


def run_study(study: Study | str | os.PathLike | Mapping, store: str | os.PathLike, *, client=None,
              workers: int = 2, scheduler: str | None = None, retries: int = 0,
              progress: Callable[[dict], None] | None = None,
              storage_options: Mapping | None = None, analyse: bool = True, force: bool = False,
              allow_simulator: bool = False):
    """Run (or finish, or grow) a study into ``store`` and return the store as an ``xarray.DataTree``.

    study : a Study, a study file path or a mapping
    store : local path or fsspec URL (zarr v3); a store of a different study is refused (StoreMismatchError);
        a store of the same study with fewer Monte-Carlo samples grows (only the new runs are computed)
    client : an existing ``distributed.Client`` to use (not closed here)
    workers : workers of the LocalCluster started when neither ``client`` nor ``scheduler`` is given (>= 1)
    scheduler : address of an existing dask scheduler (default: $DASK_SCHEDULER_ADDRESS if set)
    retries : extra attempts for a run that fails (also re-attempts runs recorded as failed earlier; without
        it a failed run is kept as data and not redone)
    progress : callable receiving dicts: ``{"event": "phase", "phase", "message", "elapsed_s"}`` while the
        driver prepares and finishes (design, lock, cluster, probe, template, analysis, consolidation), and
        ``{"event": "start" | "run" | "retry" | "worker_lost" | "end", "total", "done", "failed",
        "remaining", "elapsed_s", "eta_s", "dashboard", "run", "workers_lost"}`` around the runs
    storage_options : fsspec options for the store (e.g. credentials of an object store)
    analyse : write summary/, density/, reliability/, fragility/ at the end (default True)
    force : run a study past the work bounds of :mod:`tbcstudy.study.bounds`
    allow_simulator : run a simulator that is not registered (a study given as a path or mapping)
    """
    _refuse_reimport()
    t0 = time.perf_counter()
    phase = _phase_reporter(progress, t0)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise StudyError("run_study", "workers", workers, "allowed: an integer >= 1")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise StudyError("run_study", "retries", retries, "allowed: an integer >= 0")
    study = load_study(study, allow_simulator=allow_simulator)
    url = st.store_url(store)
    so = dict(storage_options) if storage_options else None
    runs = bounds.check_run_count(study, force=force)
    phase("design", "building the design: " + ", ".join(f"{m} {n:,} runs" for m, n in runs.items()),
          runs=runs)
    designs = {m: build_design(study, m, progress=lambda i, n, m=m: phase(
        "design", f"building the design: {m} {i:,} of {n:,} runs")) for m in study.methods}
    est = bounds.estimate_work(study, designs)
    bounds.check_work(study, est, force=force)
    fault_point("design")
    local_path = None if "://" in url else url
    made_dir = local_path is not None and not os.path.exists(local_path)
    lock = StoreLock(url, so)
    phase("lock", f"taking the store's lock ({url})")
    lock.acquire()
    try:
        with contextlib.ExitStack() as stack:
            # a store that grew (a sweep with values added) keeps its runs in place: the designs follow its
            # order, and a grown sweep's new runs are appended (under the lock); Monte-Carlo growth is grow_plan's
            designs = align_to_store(url, study, designs, so)
            exists = st.check_store(url, study, designs, so)
            plan = st.grow_plan(url, study, designs, so) if exists else {}
            phase("cluster", f"joining the dask scheduler at {scheduler or os.environ.get('DASK_SCHEDULER_ADDRESS')}"
                  if scheduler or os.environ.get("DASK_SCHEDULER_ADDRESS") else
                  (f"starting {workers} local dask worker(s)" if client is None else "using the given dask client"))
            client = _client(client, workers, scheduler, url, stack)
            if st.is_process_local(url) and any(pid != os.getpid() for pid in client.run(os.getpid).values()):
                raise st.StoreError(f"{url}: a memory:// store lives in this process only and the dask workers run "
                                    "in other processes; use a cluster with processes=False or a shared filesystem")
            if exists:
                st.drop_consolidated(url, so)
            if plan:
                phase("grow", "growing the store: " + ", ".join(f"{m} {a} -> {b} runs" for m, (a, b) in plan.items()))
                st.grow_store(url, study, designs, plan, so, between=lambda m: fault_point("grow"))
            if not exists:
                result, probe = _template(study, designs, client, phase)
                if not est.known:
                    names = st.response_variables(result, study.outputs.variables)
                    bounds.probe_store_bytes(study, est, sum(result[n].nbytes for n in names), force=force)
                phase("template", "writing the store's template")
                st.create_store(url, study, designs, result, so, between=lambda m: fault_point("template"))
                if probe is not None:
                    method, index, seconds = probe
                    time_axis, names = st.store_shape(url, method, so)
                    st.write_run(url, method, index, st.fit_to_store(result, time_axis, names), status=st.STATUS_OK,
                                 reason="", seconds=seconds, attempts=1, storage_options=so)
            _run_missing(study, designs, url, so, client, retries, progress)
            if analyse:
                _write_analyses(url, study, so, phase)
            fault_point("consolidation")
            phase("consolidate", "consolidating the store's metadata")
            st.finish_store(url, so, analysed=analyse)
    finally:
        lock.release()
        if made_dir:
            with contextlib.suppress(OSError):
                os.rmdir(local_path)  # only if nothing but the lock was ever written: a failed start leaves nothing
    return st.open_store(url, storage_options=so)


def _write_analyses(url, study, so, phase) -> None:
    """summary/, density/, reliability/, fragility/, each rewritten whole; ``analysis_complete`` is set only
    after the last (by finish_store)."""
    import xarray as xr

    from tbcstudy.study.analysis import compute_analyses

    phase("analysis", "computing the analysis groups (moments, densities, reliability, fragility)")
    with st.quiet_lock():
        tree = xr.open_datatree(url, engine="zarr", consolidated=False, zarr_format=3, storage_options=so or None)
        results = compute_analyses(tree, study)
    for path, ds in results.items():
        phase("analysis", f"writing {path}/")
        st.write_group(url, path, ds, so)
        fault_point("analysis")


def _prior_seconds(tables) -> float | None:
    """The median wall time of the runs already in the store (a resumed study's ETA before a run ends)."""
    secs = np.concatenate([np.asarray(t["run_seconds"], dtype=float)[np.asarray(t["status"]) == st.STATUS_OK]
                           for t in tables] or [np.zeros(0)])
    secs = secs[np.isfinite(secs)]
    return float(np.median(secs)) if secs.size else None


def _is_cancelled(exc: BaseException) -> bool:
    from distributed.client import FutureCancelledError

    return isinstance(exc, FutureCancelledError) or type(exc).__name__ in ("CancelledError", "CommClosedError")


def _run_missing(study, designs, url, so, client, retries, progress):
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    simulator, options = study.simulator, dict(study.simulator_options)
    todo: list[RunTask] = []
    done = failed = total = 0
    budget: dict[tuple[str, int], int] = {}
    tables = []
    for method, design in designs.items():
        _, names = st.store_shape(url, method, so)
        table = st.read_run_table(url, method, so)
        tables.append(table)
        status, attempts = table["status"], table["attempts"].astype(int)
        total += len(design)
        for i in range(len(design)):
            if status[i] == st.STATUS_OK:
                done += 1
                continue
            if status[i] == st.STATUS_FAILED and retries <= 0:
                failed += 1
                continue
            budget[(method, i)] = retries if status[i] == st.STATUS_FAILED else 1 + retries
            s = design.scenarios[i]
            todo.append(RunTask(url, method, i, design.keys[i], s.to_dict(), s.source,
                                os.path.abspath(s.base_dir), simulator, options, tuple(names), int(attempts[i]), so))
    dashboard = getattr(client, "dashboard_link", None)
    n_workers = _n_workers(client)
    prior = _prior_seconds(tables)
    t0 = time.perf_counter()
    finished_now = 0
    kept_failed = failed
    watch = _WorkerWatch(client).start() if todo else None
    lost_total = 0

    def eta(remaining):
        if remaining == 0:
            return 0.0
        if finished_now:
            return (time.perf_counter() - t0) / finished_now * remaining
        if prior is not None:  # a resumed study: the stored runs' wall time, as many at once as there are workers
            return prior * math.ceil(remaining / n_workers)
        return None

    def report(event, run=None, **extra):
        if progress is None:
            return
        remaining = total - done - failed
        progress({"event": event, "total": total, "done": done, "failed": failed, "remaining": remaining,
                  "elapsed_s": time.perf_counter() - t0, "eta_s": eta(remaining), "dashboard": dashboard,
                  "run": run, "workers": n_workers, "workers_lost": lost_total, "failed_kept": kept_failed,
                  "retries": retries, **extra})

    def lost_workers():
        nonlocal lost_total
        for address in watch.take() if watch is not None else []:
            lost_total += 1
            report("worker_lost", worker=address)

    report("start")
    if not todo:
        report("end")
        return
    by_key = {}
    futures = []
    for task in todo:
        f = client.submit(execute_run, task, key=task_key(task.key, task.attempt), pure=False)
        by_key[f.key] = task
        futures.append(f)
    queue = as_completed(futures)
    stop: str | None = None
    try:
        for fut in queue:
            task = by_key.pop(fut.key)
            lost_workers()
            try:
                res = fut.result()
            except KilledWorker as exc:  # the run killed every worker it was given: a property of the run
                reason = f"KilledWorker: {exc}"
                _record_lost(task.url, task.method, task.index, task.attempt, reason, so)
                res = {"method": task.method, "index": task.index, "key": task.key, "status": st.STATUS_FAILED,
                       "reason": reason, "seconds": float("nan"), "task_seconds": float("nan"),
                       "attempt": task.attempt + 1}
            except Exception as exc:  # noqa: BLE001 -- the scheduler went away, or the store cannot be written
                if _is_cancelled(exc) or getattr(client, "status", "running") not in ("running", "connecting"):
                    stop = (f"the dask scheduler went away ({type(exc).__name__}: {exc})" if str(exc) else
                            f"the dask scheduler went away ({type(exc).__name__})")
                else:
                    stop = f"the store cannot be written ({type(exc).__name__}: {exc})"
                break
            fut.release()
            slot = (task.method, task.index)
            budget[slot] -= 1
            if res["status"] == st.STATUS_FAILED and budget[slot] > 0:
                retry = RunTask(**{**task.__dict__, "attempt": task.attempt + 1})
                f = client.submit(execute_run, retry, key=task_key(retry.key, retry.attempt), pure=False)
                by_key[f.key] = retry
                queue.add(f)
                report("retry", res)
                continue
            finished_now += 1
            if res["status"] == st.STATUS_OK:
                done += 1
            else:
                failed += 1
            report("run", res)
            fault_point("runs", done + failed)
    finally:
        if watch is not None:
            watch.stop()
    if stop is not None:
        with contextlib.suppress(Exception):
            client.cancel([f for f in futures if not f.done()])
        counts = {m: st.read_run_table(url, m, so)["status"] for m in designs} if "store" not in stop else None
        kept = sum(int(np.sum(s == st.STATUS_OK)) for s in counts.values()) if counts else done
        raise DriverStopped(f"{url}: stopped: {stop}. The {kept} runs done are kept; `tbcstudy status {url}` shows "
                            "what is missing, and the same command finishes the study.")
    lost_workers()
    report("end")


def _record_lost(url, method, index, attempt, reason, storage_options):
    try:
        st.write_run(url, method, index, None, status=st.STATUS_FAILED, reason=reason, seconds=float("nan"),
                     attempts=attempt + 1, storage_options=storage_options)
    except Exception:  # noqa: BLE001 -- the store itself is failing; the run stays missing and is redone
        log.warning("could not record the failure of %s run %d", method, index)
