"""Benchmark of the study service: scheduling-plus-store overhead of a campaign on a local dask cluster.

20 runs of the stand-in simulator told to sleep ~2 s (``--smoke``: 6 runs of 0.5 s) on 2 worker processes.
Prints

    parallel_efficiency: X 1        (sum of the runs' simulator times) / (workers x wall time of the runs)
    overhead_per_run_s: X s         (workers x wall - sum of simulator times) / runs

where the wall time runs from the submission of the first run to the completion of the last one, as seen by
the driver, so it includes the scheduler, each task's scenario rebuild and its two region writes of the zarr
store, but not the cluster start-up (printed as ``cluster_start_s``) nor the analysis groups computed once at
the end (``end_to_end_efficiency`` includes everything from the design to the consolidated store).
Bars (issue 8): efficiency >= 0.9, overhead < 0.2 s per run.

``--real`` (issue 15 point 3): ``--runs`` (default 200) Monte-Carlo runs of the real coupled solver on the seed's
Sec. 4.4 scenario (workflows/configs/sec44.toml; the magnitude drawn from the truncated Gutenberg-Richter law
and mapped to the PGA by attenuation, as in the seed's Sec. 4.4 and ``tbcstudy demo``) on the local cluster
into a zarr store, end to end. Prints ``runs_per_minute`` (runs / wall time of the run phase; target >= 100)
and ``end_to_end_runs_per_minute`` (from the design to the consolidated store, cluster start excluded),
``parallel_efficiency`` = (sum of the tasks' wall times, store writes included) / (workers x wall time of the
run phase) (target >= 0.9), the mean split of a run (``setup_s``: model build and static state,
``loop_s``: the time stepping, ``write_s``: its store writes), the peak resident memory of each worker
(``worker_peak_rss_mib``, target < 1024) and the variables the store holds per run.
"""

from __future__ import annotations

import argparse
import logging
import shutil
import tempfile
import time

import numpy as np


def bench(runs: int, sleep_s: float, workers: int) -> dict[str, float]:
    from distributed import Client, LocalCluster

    from tbcstudy.study.runner import run_study
    from tbcstudy.study.spec import load_study

    study = load_study({
        "name": "bench",
        "scenario": {"train": {"vehicles": ["ice3_motor", "ice3_trailer"]},
                     "earthquake": {"pga_g": {"longitudinal": 0.41, "lateral": 0.41, "vertical": 0.17}}},
        "simulator": "tbcstudy.study.standin:simulate",
        "simulator_options": {"sleep_s": sleep_s, "duration_s": 3.0},
        "variables": {"magnitude": {"distribution": "truncated_gutenberg_richter", "m0": 6.0, "mu": 9.0,
                                    "b": 1.0, "drives": "earthquake.pga_g"}},
        "monte_carlo": {"samples": runs, "seed": 1},
        "outputs": {"thresholds": {"lwrrd": [0.01]}},
    })
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    client = Client(cluster)
    # workers import the study layer once, as a long-lived cluster would have done already
    client.run(lambda: __import__("tbcstudy.study.runner") and __import__("tbcstudy.study.standin"))
    cluster_start = time.perf_counter() - t0
    tmp = tempfile.mkdtemp(prefix="tbcstudy-bench-")
    marks: dict[str, float] = {}

    def progress(state):
        marks.setdefault(state["event"], time.perf_counter())

    try:
        t1 = time.perf_counter()
        tree = run_study(study, f"{tmp}/bench.zarr", client=client, progress=progress)
        total_wall = time.perf_counter() - t1
        task_s = np.asarray(tree["mc"]["run_seconds"].values, dtype=float)
        ok = int(np.sum(tree["mc"]["status"].values == 1))
    finally:
        client.close()
        cluster.close()
        shutil.rmtree(tmp, ignore_errors=True)
    wall = marks["end"] - marks["start"]
    busy = float(np.nansum(task_s))
    return {"runs": runs, "ok": ok, "workers": workers, "cluster_start_s": cluster_start,
            "sum_task_s": busy, "wall_s": wall, "parallel_efficiency": busy / (workers * wall),
            "overhead_per_run_s": (workers * wall - busy) / runs,
            "end_to_end_wall_s": total_wall, "end_to_end_efficiency": busy / (workers * total_wall)}


def bench_real(runs: int, workers: int) -> dict:
    import tomllib
    from pathlib import Path

    from distributed import Client, LocalCluster

    from tbcstudy.core.jit import pin_blas_threads
    from tbcstudy.study.runner import run_study
    from tbcstudy.study.spec import load_study

    pin_blas_threads(1)
    root = Path(__file__).resolve().parent
    scenario = tomllib.loads((root / "configs" / "sec44.toml").read_text(encoding="utf-8"))
    study = load_study({
        "name": "bench_real_sec44_mc",
        "scenario": scenario,
        "variables": {"magnitude": {"distribution": "truncated_gutenberg_richter", "m0": 6.0, "mu": 9.0, "b": 1.0,
                                    "drives": "earthquake.pga_g",
                                    "attenuation": {"region": "eastern_active", "axis": "major",
                                                    "distance_km": 27.0}}},
        "monte_carlo": {"samples": runs, "sampling": "random", "seed": 1},
        "outputs": {"variables": ["lwrrd", "carbody_acceleration", "derailment_factor", "offload_factor",
                                  "wheel_normal_force", "contact_state"],
                    "thresholds": {"lwrrd": [0.010, 0.020]}, "density_times_s": [2.5, 2.8]},
    })
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    client = Client(cluster)
    cluster_start = time.perf_counter() - t0
    tmp = tempfile.mkdtemp(prefix="tbcstudy-bench-real-")
    marks: dict[str, float] = {}
    done: list[dict] = []

    def progress(state):
        marks.setdefault(state["event"], time.perf_counter())
        if state["event"] == "run" and state.get("run"):
            done.append(dict(state["run"]))

    def peak_rss_mib():
        import resource
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0

    try:
        t1 = time.perf_counter()
        tree = run_study(study, f"{tmp}/bench.zarr", client=client, progress=progress)
        total_wall = time.perf_counter() - t1
        ok = int(np.sum(tree["mc"]["status"].values == 1))
        stored = sorted(v for v in tree["mc"].data_vars if "time" in tree["mc"][v].dims)
        rss = client.run(peak_rss_mib)
    finally:
        client.close()
        cluster.close()
        shutil.rmtree(tmp, ignore_errors=True)
    wall = marks["end"] - marks["start"]
    task_s = np.array([r.get("task_seconds", np.nan) for r in done], dtype=float)
    sim_s = np.array([r.get("seconds", np.nan) for r in done], dtype=float)
    loop_s = np.array([r.get("loop_seconds", np.nan) for r in done], dtype=float)
    write_s = np.array([r.get("write_seconds", np.nan) for r in done], dtype=float)
    run_rss = np.array([r.get("max_rss_mib", np.nan) for r in done], dtype=float)
    return {"runs": runs, "ok": ok, "workers": workers, "cluster_start_s": cluster_start, "wall_s": wall,
            "end_to_end_wall_s": total_wall, "runs_per_minute": 60.0 * runs / wall,
            "end_to_end_runs_per_minute": 60.0 * runs / total_wall,
            "parallel_efficiency": float(np.nansum(task_s)) / (workers * wall),
            "setup_s": float(np.nanmean(sim_s - loop_s)), "setup_median_s": float(np.nanmedian(sim_s - loop_s)),
            "loop_s": float(np.nanmean(loop_s)),
            "write_s": float(np.nanmean(write_s)), "task_s": float(np.nanmean(task_s)),
            "worker_peak_rss_mib": max(list(rss.values()) + [float(np.nanmax(run_rss))]),
            "stored_variables": stored}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--smoke", action="store_true", help="6 runs of 0.5 s")
    p.add_argument("--runs", type=int, default=None, help="runs (default 20; 200 with --real)")
    p.add_argument("--sleep", type=float, default=2.0, help="simulator time per run (s)")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--real", action="store_true", help="the real solver: --runs (default 200) sec44 MC runs")
    a = p.parse_args(argv)
    if a.real:
        r = bench_real(200 if a.runs is None else a.runs, a.workers)
        print(f"runs: {r['runs']} ({r['ok']} ok) sec44 Monte-Carlo runs on {r['workers']} workers")
        for k in ("cluster_start_s", "wall_s", "end_to_end_wall_s"):
            print(f"{k}: {r[k]:.2f} s")
        print(f"runs_per_minute: {r['runs_per_minute']:.2f} 1/min")
        print(f"end_to_end_runs_per_minute: {r['end_to_end_runs_per_minute']:.2f} 1/min")
        print(f"parallel_efficiency: {r['parallel_efficiency']:.3f} 1")
        for k in ("task_s", "setup_s", "setup_median_s", "loop_s", "write_s"):
            print(f"{k}: {r[k]:.3f} s")
        print(f"worker_peak_rss_mib: {r['worker_peak_rss_mib']:.0f} MiB")
        print(f"stored_variables: {', '.join(r['stored_variables'])}")
        return 0 if r["ok"] == r["runs"] else 1
    runs, sleep = (6, 0.5) if a.smoke else (20 if a.runs is None else a.runs, a.sleep)
    r = bench(runs, sleep, a.workers)
    print(f"runs: {r['runs']} ({r['ok']} ok) on {r['workers']} workers, {sleep:g} s each")
    print(f"cluster_start_s: {r['cluster_start_s']:.2f} s")
    print(f"sum_task_s: {r['sum_task_s']:.2f} s")
    print(f"wall_s: {r['wall_s']:.2f} s")
    print(f"parallel_efficiency: {r['parallel_efficiency']:.3f} 1")
    print(f"overhead_per_run_s: {r['overhead_per_run_s']:.3f} s")
    print(f"end_to_end_wall_s: {r['end_to_end_wall_s']:.2f} s")
    print(f"end_to_end_efficiency: {r['end_to_end_efficiency']:.3f} 1")
    return 0 if r["ok"] == r["runs"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
