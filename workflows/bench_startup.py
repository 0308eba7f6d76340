"""Benchmark of the cold start (issue 15 point 2): how long a fresh process takes to its first time step.

Runs ``python -m tbcstudy simulate workflows/configs/sec44.toml --set solver.duration_s=0.01`` (100 steps: the
loop itself takes milliseconds, so the process's wall time is its time to the first step plus the summary) in
a fresh process twice against an empty cache directory (``TBCSTUDY_JIT_CACHE_DIR``, see
``tbcstudy.core.jit``): the first compiles numba's kernels and builds the FE model and its modes, the second
loads both from the disk cache. Then a fresh dask worker process (a 1-worker LocalCluster sharing that cache
directory) makes the same run as its first task. Prints

    first_run_cold_s: X s          empty cache: compile + model build + run
    first_run_warm_cache_s: X s    second process, warm cache: the whole command, summary included
    first_step_warm_cache_s: X s   a third process, warm cache: to the end of the 100 steps (target: < 3 s)
    worker_first_run_s: X s        a fresh dask worker's first run, warm cache (import + run, in the task)
    worker_second_run_s: X s       the same worker's next run (what every further run pays)

``--keep-cache DIR`` uses (and keeps) DIR instead of a temporary directory, e.g. to measure warm only.
"""

from __future__ import annotations

import argparse
import logging
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / "workflows" / "configs" / "sec44.toml"
SETS = {"solver.duration_s": 0.01}


def _cli_run(env: dict) -> float:
    cmd = [sys.executable, "-m", "tbcstudy", "simulate", str(CONFIG)]
    for k, v in SETS.items():
        cmd += ["--set", f"{k}={v}"]
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {out.returncode}:\n{out.stderr[-2000:]}")
    return wall


# the CLI with its progress bar's first call timed: the loop reports progress after its first chunk, which for
# 100 steps is the whole loop (milliseconds), so this is the time to the first step without the summary
_TIMED_CLI = """
import sys, time
from tbcstudy import cli
first = []
update = cli._ProgressBar.update
def timed(self, fraction):
    if not first:
        first.append(time.time())
    update(self, fraction)
cli._ProgressBar.update = timed
code = cli.main(sys.argv[1:])
print("FIRST_PROGRESS", first[0] if first else float("nan"))
raise SystemExit(code)
"""


def _cli_first_step(env: dict) -> float:
    cmd = [sys.executable, "-c", _TIMED_CLI, "simulate", str(CONFIG)]
    for k, v in SETS.items():
        cmd += ["--set", f"{k}={v}"]
    t0 = time.time()
    out = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {out.returncode}:\n{out.stderr[-2000:]}")
    line = next(x for x in out.stdout.splitlines() if x.startswith("FIRST_PROGRESS"))
    return float(line.split()[1]) - t0


def _worker_run(config: str, sets: dict) -> dict:
    t0 = time.perf_counter()
    from tbcstudy.api import simulate
    from tbcstudy.core.model.scenario import load_scenario

    t1 = time.perf_counter()
    simulate(load_scenario(config, **sets))
    return {"import_s": t1 - t0, "run_s": time.perf_counter() - t1}


def bench(cache_dir: str) -> dict[str, float]:
    env = dict(os.environ, TBCSTUDY_JIT_CACHE_DIR=cache_dir)
    env.pop("NUMBA_CACHE_DIR", None)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    cold = _cli_run(env)
    warm = _cli_run(env)
    first_step = _cli_first_step(env)
    from distributed import Client, LocalCluster

    os.environ.update(TBCSTUDY_JIT_CACHE_DIR=cache_dir, PYTHONPATH=env["PYTHONPATH"])
    os.environ.pop("NUMBA_CACHE_DIR", None)
    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                           silence_logs=logging.ERROR)
    client = Client(cluster)
    try:
        first = client.submit(_worker_run, str(CONFIG), SETS, pure=False).result()
        second = client.submit(_worker_run, str(CONFIG), SETS, pure=False).result()
    finally:
        client.close()
        cluster.close()
    return {"first_run_cold_s": cold, "first_run_warm_cache_s": warm, "first_step_warm_cache_s": first_step,
            "worker_first_run_s": first["import_s"] + first["run_s"],
            "worker_second_run_s": second["import_s"] + second["run_s"]}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--keep-cache", metavar="DIR", help="cache directory to use and keep (default: a new temporary one)")
    args = p.parse_args(argv)
    cache = args.keep_cache or tempfile.mkdtemp(prefix="tbcstudy-jit-")
    try:
        res = bench(cache)
    finally:
        if not args.keep_cache:
            shutil.rmtree(cache, ignore_errors=True)
    for k, v in res.items():
        print(f"{k}: {v:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
