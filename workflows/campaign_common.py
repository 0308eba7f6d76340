"""What the three campaign workflows of issue 16 share (pem_vs_mc_real.py, fragility_stripes.py,
safety_map.py): loading a study file at full or smoke size, one dask client for all of a workflow's studies
(each worker process compiles the solver once, not once per study), the cost per run measured in a store, and
the markdown of a table.

Not a workflow itself. The studies run through the service (``tbcstudy.run_study``), so every store they write
is the one ``tbcstudy study STUDY.toml --store STORE`` writes, and either command finishes what the other left.
"""

from __future__ import annotations

import contextlib
import copy
import math
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
STUDIES = HERE / "studies"
RESULTS = HERE.parent / "results"


def load(path: Path, *, smoke: dict | None = None):
    """The study at ``path``; with ``smoke`` (keys: "scenario": dotted overrides of the base scenario, "pem",
    "monte_carlo", "sweep": tables replacing or updating the file's) the same study at a tiny size, as a
    mapping (its scenario path made absolute)."""
    from tbcstudy.study.spec import load_study

    if smoke is None:
        return load_study(path)
    data = tomllib.loads(Path(path).read_text(encoding="utf-8"))
    data = copy.deepcopy(data)
    data["scenario"] = str((Path(path).parent / data["scenario"]).resolve())
    data["name"] = data.get("name", Path(path).stem) + "_smoke"
    for table in ("pem", "monte_carlo"):
        if table in smoke:
            data[table] = {**data.get(table, {}), **smoke[table]}
    if "sweep" in smoke:
        data["sweep"] = smoke["sweep"]
    return load_study(data, overrides=smoke.get("scenario", {}))


@contextlib.contextmanager
def client(workers: int, scheduler: str | None):
    """A dask client for every study of a workflow: a new LocalCluster(workers, 1 thread each, processes) or
    the scheduler at ``scheduler``; closed at the end."""
    from distributed import Client, LocalCluster

    if scheduler:
        c = Client(scheduler)
        try:
            yield c
        finally:
            c.close()
        return
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as c:
        yield c


def run(study, store: Path, c, *, quiet: bool = False):
    """Run (or finish) ``study`` into ``store`` on the client ``c``; returns the store's DataTree."""
    from tbcstudy.study.cli import ProgressBar
    from tbcstudy.study.runner import run_study

    store.parent.mkdir(parents=True, exist_ok=True)
    return run_study(study, str(store), client=c, progress=None if quiet else ProgressBar())


def run_cost(tree, study) -> dict[str, float]:
    """Wall time per run measured in a store (the runs that finished, every method group) and the simulator's
    own estimate for the study's base scenario, so a smoke store's cost can be scaled to the full scenario:
    full cost ~ measured * estimate(full) / estimate(smoke)."""
    from tbcstudy import api

    secs = []
    for m in ("pem", "mc", "sweep"):
        if m in tree.children:
            g = tree[m]
            ok = np.asarray(g["status"].values) == 1
            s = np.asarray(g["run_seconds"].values, dtype=float)[ok]
            secs.append(s[np.isfinite(s)])
    secs = np.concatenate(secs) if secs else np.zeros(0)
    est = api.estimate(study.scenario)
    return {"runs": int(secs.size), "median_s": float(np.median(secs)) if secs.size else math.nan,
            "mean_s": float(np.mean(secs)) if secs.size else math.nan, "estimate_s": float(est["seconds"]),
            "steps": int(est["steps"])}


def full_cost(smoke_cost: dict, full_study) -> float:
    """Seconds per run of the full study's scenario projected from a smoke measurement: the measured median
    times the ratio of the simulator's estimates (time steps x cars)."""
    from tbcstudy import api

    est = api.estimate(full_study.scenario)["seconds"]
    return float(smoke_cost["median_s"] * est / smoke_cost["estimate_s"]) if smoke_cost["estimate_s"] else math.nan


def markdown(rows: list[dict], columns: list[str], *, floats: str = ".4g") -> str:
    """A markdown table of ``rows`` (dicts) with ``columns``."""
    def cell(v):
        if isinstance(v, float):
            return "-" if not math.isfinite(v) else format(v, floats)
        return str(v)

    lines = ["| " + " | ".join(columns) + " |", "|" + "|".join("---" for _ in columns) + "|"]
    lines += ["| " + " | ".join(cell(r.get(c, "")) for c in columns) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def cost_lines(name: str, cost: dict, full_runs: int, per_run_full_s: float, workers: int = 2) -> list[str]:
    """Printed lines: measured cost per run and the projected full campaign (key: value, for the tests)."""
    hours = full_runs * per_run_full_s / 3600.0 / max(workers, 1)
    # "measured": the store's own runs (the smoke store under --smoke, the campaign's otherwise)
    return [f"{name}_measured_runs: {cost['runs']}", f"{name}_measured_seconds_per_run: {cost['median_s']:.3f}",
            f"{name}_full_runs: {full_runs}", f"{name}_full_seconds_per_run_projected: {per_run_full_s:.2f}",
            f"{name}_full_hours_on_{workers}_workers_projected: {hours:.2f}"]
