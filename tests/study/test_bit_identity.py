"""A run gives the same bytes from ``tbcstudy simulate`` and inside a study on the dask workers (issue 15 point 5):
both run BLAS on one thread (the CLI pins it before numpy loads, the workers start with it pinned), so the model
build's eigen-solves and dense solves sum in the same order."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / "workflows" / "configs" / "sec44.toml"
DURATION_S = 0.05      # 500 steps of the seed's Sec. 4.4 scenario: the whole model build, a short loop


def _set_env(name, value):
    old = os.environ.get(name)
    if value is None:
        os.environ.pop(name, None)
    else:
        os.environ[name] = value
    return old


# memo "1": the FE modes come from the disk memo (tbcstudy.core.jit.disk_memo), shared by both processes: the
# static state's dense solves, the excitation and the loop are compared. memo "0" (slow: each process builds
# the FE model and solves its eigenproblem, minutes on a loaded machine): the model build is compared too.
@pytest.mark.parametrize("memo", ["1", pytest.param("0", marks=pytest.mark.slow)])
def test_simulate_and_a_one_run_study_give_the_same_bytes(tmp_path, client, memo):
    import xarray as xr

    from tbcstudy.study.runner import run_study
    from tbcstudy.study.spec import load_study

    env = dict(os.environ, TBCSTUDY_DISK_MEMO=memo)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    out = tmp_path / "cli.nc"
    # a first, short run fills numba's disk cache: code compiled in the process that runs it and the same code
    # loaded from the cache differ in the last bits (1e-12 relative, measured), so both sides must run cached
    # code -- as every run after a machine's first does
    for duration, target in ((0.001, tmp_path / "warm.nc"), (DURATION_S, out)):
        cli = subprocess.run([sys.executable, "-m", "tbcstudy", "simulate", str(CONFIG), "--set",
                              f"solver.duration_s={duration}", "--out", str(target)], env=env, capture_output=True,
                             text=True, timeout=1800)
        assert cli.returncode == 0, cli.stderr[-3000:]

    scenario = tomllib.loads(CONFIG.read_text(encoding="utf-8"))
    scenario["solver"]["duration_s"] = DURATION_S
    study = load_study({"name": "bit_identity", "scenario": scenario,
                        "sweep": {"zip": {"train.speed_kmh": [scenario["train"]["speed_kmh"]]}}})
    old = client.run(_set_env, "TBCSTUDY_DISK_MEMO", memo)
    try:
        tree = run_study(study, tmp_path / "s.zarr", client=client)
    finally:
        for worker, value in old.items():
            client.run(_set_env, "TBCSTUDY_DISK_MEMO", value, workers=[worker])
    run = tree["sweep"]
    assert int(run["status"].values[0]) == 1, str(run["reason"].values[0])
    with xr.open_dataset(out) as ds:
        ref = ds.load()
    names = [v for v in run.data_vars if "time" in run[v].dims]
    assert len(names) >= 8 and {"lwrrd", "wheel_normal_force", "carbody_acceleration"} <= set(names)
    assert ref.sizes["time"] > 100
    for name in names:
        a = np.asarray(ref[name].transpose(*run[name].dims[1:]).values)
        b = np.asarray(run[name].values[0])
        assert a.shape == b.shape and a.dtype == b.dtype, name
        assert np.array_equal(a, b, equal_nan=True), (name, float(np.nanmax(np.abs(a - b))))
    # not vacuous: the responses moved (the contact forces are the static wheel loads plus the dynamics)
    assert np.nanmax(np.abs(np.diff(ref["wheel_normal_force"].values, axis=0))) > 0.0
    assert np.nanmax(np.abs(ref["carbody_acceleration"].values)) > 0.0
