"""The study commands end to end: ``study`` (exit 0, or 1 with failed runs, progress and dashboard on stderr),
``status --json``, ``report``; joining an existing scheduler by address or DASK_SCHEDULER_ADDRESS."""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import time

import numpy as np
from studyhelpers import make_study, write_toml

from tbcstudy.study import cli
from tbcstudy.study import store as st
from tbcstudy.study.runner import run_study
from tbcstudy.study.spec import load_study


def test_study_status_report_commands(tmp_path, capsys):
    path = write_toml(tmp_path / "s.toml", make_study(points=3, samples=3))
    store = str(tmp_path / "s.zarr")
    assert cli.main(["study", path, "--store", store, "--workers", "2"]) == 0
    err = capsys.readouterr().err
    assert "dask dashboard: http" in err and "done 6" in err and "remaining 0" in err and "ETA" in err
    assert cli.main(["status", store, "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {
        "pem": {"total": 3, "done": 3, "failed": 0, "missing": 0},
        "mc": {"total": 3, "done": 3, "failed": 0, "missing": 0}}
    assert cli.main(["report", store, "--out", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "summary.csv").exists() and (tmp_path / "rep" / "density_lwrrd.png").exists()


def test_study_command_exits_1_naming_the_failed_run(tmp_path, capsys):
    path = write_toml(tmp_path / "s.toml", make_study(points=5, samples=0, options={"fail_above_pga_g": 0.45}))
    assert cli.main(["study", path, "--store", "memory://cli-fail/s.zarr"]) == 1
    captured = capsys.readouterr()
    assert "run failed: pem run 4" in captured.err and "StandInFailure" in captured.err
    assert "failed: pem run 4: StandInFailure" in captured.out


def test_console_script_runs_the_study_commands(tmp_path):
    path = write_toml(tmp_path / "s.toml", make_study(points=2, samples=0))
    store = str(tmp_path / "s.zarr")
    run = subprocess.run([sys.executable, "-m", "tbcstudy", "study", path, "--store", store, "--quiet"],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    run = subprocess.run([sys.executable, "-m", "tbcstudy", "status", store, "--json"], capture_output=True,
                         text=True, timeout=60)
    assert json.loads(run.stdout)["pem"]["done"] == 2


def test_run_study_joins_an_existing_scheduler(tmp_path, monkeypatch):
    from distributed import LocalCluster

    study = load_study(make_study(points=3, samples=0))
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster:
        tree = run_study(study, tmp_path / "a.zarr", scheduler=cluster.scheduler_address)
        monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster.scheduler_address)
        again = run_study(load_study(make_study(points=4, samples=0)), tmp_path / "b.zarr")
        assert len(cluster.scheduler.workers) == 1  # the cluster outlived both studies
    assert np.all(tree["pem"]["status"].values == st.STATUS_OK)
    assert np.all(again["pem"]["status"].values == st.STATUS_OK)
    assert "DASK_SCHEDULER_ADDRESS" in os.environ


def test_study_command_says_what_it_is_doing_from_the_first_second(tmp_path, capsys):
    path = write_toml(tmp_path / "s.toml", make_study(points=2, samples=2))
    assert cli.main(["study", path, "--store", str(tmp_path / "s.zarr"), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.startswith("[")]
    phases = ["building the design: pem 2 runs, mc 2 runs", "taking the store's lock", "starting 1 local dask",
              "writing the store's template", "computing the analysis groups", "writing summary/",
              "consolidating the store's metadata"]
    positions = [next(i for i, ln in enumerate(lines) if p in ln) for p in phases]
    assert positions == sorted(positions), lines  # in the order the driver goes through them
    assert err.index("study test: store") < err.index("building the design")


def test_failed_runs_are_explained_with_the_retries_hint_wherever_a_user_meets_them(tmp_path, capsys):
    path = write_toml(tmp_path / "s.toml", make_study(points=5, samples=0, options={"fail_above_pga_g": 0.45}))
    store = str(tmp_path / "s.zarr")
    assert cli.main(["study", path, "--store", store, "--workers", "1"]) == 1
    captured = capsys.readouterr()
    assert "the same command with --retries N re-attempts it" in captured.err
    assert "state: complete, failed runs kept" in captured.out and "--retries N" in captured.out
    assert cli.main(["study", path, "--store", store, "--workers", "1"]) == 1  # a plain re-run redoes nothing
    assert "failed earlier and are kept: re-run with --retries N" in capsys.readouterr().err
    assert cli.main(["status", store]) == 0
    assert "--retries N re-attempts" in capsys.readouterr().out
    assert cli.main(["status", store, "--json", "--state"]) == 0
    state = json.loads(capsys.readouterr().out)["state"]
    assert state["state"] == "complete, failed runs kept" and state["failed"] >= 1


def test_study_help_explains_retries_and_demo_help_says_what_it_runs_and_where(capsys):
    import pytest

    from tbcstudy.cli import main

    with pytest.raises(SystemExit):
        main(["study", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "NOT redone by a plain re-run: add --retries N" in text and "--dry-run" in text and "--set" in text
    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "Sec. 4.4" in text and "9 Gauss-Hermite runs" in text and "OUT/demo.zarr" in text
    assert "OUT/demo_report/" in text


def test_eta_after_a_resume_comes_from_the_stored_runs_before_any_new_run_ends(tmp_path, client):
    from tbcstudy.study import store as st_

    study = load_study(make_study(points=5, samples=0, options={"sleep_s": 0.2}))
    url = tmp_path / "s.zarr"

    class Stop(BaseException):
        pass

    def stop_after_two(state):
        if state["event"] == "run" and state["done"] >= 2:
            raise Stop

    try:
        run_study(study, url, client=client, progress=stop_after_two)
    except Stop:
        pass
    # the runs the stopped driver had already handed out would go on and write their regions while the count is
    # read here; restarting the workers ends them, so the count read and the one the resumed driver starts from
    # are the same (a killed run left its region unwritten: it is missing, not lost)
    client.restart()
    table = st_.read_run_table(str(url), "pem")
    ok = table["status"] == st_.STATUS_OK
    events = []
    run_study(study, url, client=client, progress=events.append)
    start = next(e for e in events if e["event"] == "start")
    remaining = start["remaining"]
    assert remaining == 5 - int(ok.sum()) > 0
    # median stored wall time x rounds of `workers` runs: not the elapsed time of a driver that just started
    expected = float(np.median(table["run_seconds"][ok])) * -(-remaining // start["workers"])
    assert start["eta_s"] == pytest_approx(expected)
    end = next(e for e in events if e["event"] == "end")
    assert end["eta_s"] == 0.0


def pytest_approx(x):
    import pytest

    return pytest.approx(x, rel=1e-12)


def test_report_warns_about_missing_analysis_groups(tmp_path, client, capsys):
    url = tmp_path / "s.zarr"
    run_study(load_study(make_study(points=3, samples=0)), url, client=client, analyse=False)
    assert cli.main(["report", str(url), "--out", str(tmp_path / "rep")]) == 0
    err = capsys.readouterr().err
    assert "warning: the store is analysis incomplete" in err and "summary/" in err and "fragility/" in err


def test_workers_started_in_another_directory_find_a_relative_store(tmp_path, monkeypatch):
    """An external scheduler with two `dask worker` processes started in / : the relative --store and the
    scenario's directory are made absolute before the tasks leave the driver."""
    import socket

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen(["dask", "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--dashboard-address", ":0"], cwd="/", env=env, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL)]
    try:
        time.sleep(2)
        procs += [subprocess.Popen(["dask", "worker", address, "--nthreads", "1", "--no-dashboard"], cwd="/",
                                   env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
        path = write_toml(tmp_path / "s.toml", make_study(points=3, samples=3))
        monkeypatch.chdir(tmp_path)
        assert cli.main(["study", "s.toml", "--store", "rel/s.zarr", "--scheduler", address, "--quiet"]) == 0
        tree = st.open_store(tmp_path / "rel" / "s.zarr")
        assert all(np.all(tree[m]["status"].values == st.STATUS_OK) for m in ("pem", "mc"))
        reference = run_study(load_study(path), tmp_path / "ref.zarr", scheduler=address)
        from studyhelpers import assert_same_results

        assert_same_results(reference, tree)
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            p.wait(20)
