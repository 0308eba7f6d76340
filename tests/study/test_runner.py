"""The study service on a real LocalCluster: failures recorded while the study goes on, retries, resume
without redoing anything, identical stores whatever the worker count, non-local fsspec stores, refusal of a
store made by another study."""

from __future__ import annotations

import json
import logging

import numpy as np
import pytest
import xarray as xr
from studyhelpers import assert_same_results, make_study, write_toml

from tbcstudy.study import cli
from tbcstudy.study import store as st
from tbcstudy.study.design import build_design
from tbcstudy.study.runner import run_study
from tbcstudy.study.spec import load_study
from tbcstudy.study.status import study_status


class Events(list):
    def __call__(self, state):
        self.append(dict(state))

    def runs(self):
        return [e["run"] for e in self if e["event"] == "run"]

    def start(self):
        return next(e for e in self if e["event"] == "start")


def test_failing_run_is_recorded_with_reason_while_the_others_finish(tmp_path, client):
    # the two largest magnitudes of the 5-point rule give a lateral PGA above 0.45 g
    study = load_study(make_study(samples=0, options={"fail_above_pga_g": 0.45}))
    events = Events()
    tree = run_study(study, tmp_path / "s.zarr", client=client, progress=events)
    pem = tree["pem"]
    status = pem["status"].values
    lat = pem["earthquake.pga_g.lateral"].values
    assert list(status) == [st.STATUS_FAILED if a > 0.45 else st.STATUS_OK for a in lat]
    assert (status == st.STATUS_FAILED).sum() >= 1 and (status == st.STATUS_OK).sum() >= 3
    for i in np.flatnonzero(status == st.STATUS_FAILED):
        assert "StandInFailure" in str(pem["reason"].values[i]) and "0.45 g" in str(pem["reason"].values[i])
        assert np.all(np.isnan(pem["lwrrd"].values[i]))
    assert np.all(np.isfinite(pem["lwrrd"].values[status == st.STATUS_OK]))
    assert pem["status"].attrs["flag_meanings"] == "missing ok failed"
    end = [e for e in events if e["event"] == "end"][-1]
    assert end["failed"] == (status == 2).sum() and end["remaining"] == 0
    # the summary uses the runs that finished
    assert int(tree["summary"]["runs_ok"].sel(design="pem")) == (status == 1).sum()
    assert study_status(tmp_path / "s.zarr") == {"pem": {"total": 5, "done": int((status == 1).sum()),
                                                         "failed": int((status == 2).sum()), "missing": 0}}


def test_diverged_status_of_the_simulator_is_a_failed_run(tmp_path, client):
    study = load_study(make_study(samples=0, options={"diverge_above_pga_g": 0.45}))
    tree = run_study(study, tmp_path / "s.zarr", client=client)
    reasons = [str(r) for r in tree["pem"]["reason"].values]
    assert any(r.startswith("diverged") for r in reasons)


def test_retries_reattempt_a_failed_run(tmp_path, client):
    opts = {"flaky_dir": str(tmp_path / "flaky"), "flaky_above_pga_g": 0.3}
    study = load_study(make_study(samples=0, options=opts))
    tree = run_study(study, tmp_path / "a.zarr", client=client, retries=1)
    attempts = tree["pem"]["attempts"].values
    assert np.all(tree["pem"]["status"].values == st.STATUS_OK)
    lat = tree["pem"]["earthquake.pga_g.lateral"].values
    assert list(attempts) == [2 if a > 0.3 else 1 for a in lat]


def test_rerun_with_retries_reattempts_runs_recorded_as_failed(tmp_path, client):
    opts = {"flaky_dir": str(tmp_path / "flaky"), "flaky_above_pga_g": 0.3}
    study = load_study(make_study(samples=0, options=opts))
    first = run_study(study, tmp_path / "a.zarr", client=client)
    n_failed = int((first["pem"]["status"].values == st.STATUS_FAILED).sum())
    assert n_failed >= 1
    events = Events()
    again = run_study(study, tmp_path / "a.zarr", client=client, progress=events)  # no retries: nothing to do
    assert events.runs() == [] and int((again["pem"]["status"].values == 2).sum()) == n_failed
    events = Events()
    final = run_study(study, tmp_path / "a.zarr", client=client, retries=1, progress=events)
    assert len(events.runs()) == n_failed
    assert np.all(final["pem"]["status"].values == st.STATUS_OK)


def test_rerun_of_a_finished_study_redoes_nothing(tmp_path, client):
    study = load_study(make_study())
    first = run_study(study, tmp_path / "s.zarr", client=client)
    seconds = first["mc"]["run_seconds"].values.copy()
    events = Events()
    again = run_study(study, tmp_path / "s.zarr", client=client, progress=events)
    assert events.runs() == []
    assert events.start()["done"] == 11 and events.start()["remaining"] == 0
    assert np.array_equal(again["mc"]["run_seconds"].values, seconds)
    assert_same_results(first, again)


def test_store_refuses_a_different_study(tmp_path, client):
    run_study(load_study(make_study(samples=0)), tmp_path / "s.zarr", client=client)
    other = load_study(make_study(samples=0, points=3))
    with pytest.raises(st.StoreMismatchError, match="different study file"):
        run_study(other, tmp_path / "s.zarr", client=client)
    # and the CLI says so with exit code 2
    path = write_toml(tmp_path / "other.toml", make_study(samples=0, points=3))
    assert cli.main(["study", path, "--store", str(tmp_path / "s.zarr"), "--quiet"]) == 2


def test_store_refuses_a_directory_that_is_not_a_store(tmp_path, client):
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "notes.txt").write_text("x")
    with pytest.raises(st.StoreError, match="not a zarr store"):
        run_study(load_study(make_study(samples=0)), tmp_path / "junk", client=client)


def test_store_layout_zarr_v3_run_chunks_and_attributes(tmp_path, client):
    import zarr

    study = load_study(make_study())
    tree = run_study(study, tmp_path / "s.zarr", client=client)
    assert set(tree.children) == {"pem", "mc", "summary", "density", "reliability", "fragility"}
    g = zarr.open_group(str(tmp_path / "s.zarr"), mode="r")
    assert g.metadata.zarr_format == 3 and g.metadata.consolidated_metadata is not None
    assert g["mc/lwrrd"].chunks[0] == 1 and g["mc/status"].chunks == (1,)
    assert g["mc/lwrrd"].metadata.dimension_names[:2] == ("run", "time")
    attrs = tree.attrs
    assert attrs["study_fingerprint"] == study.fingerprint() and attrs["tbcstudy_version"]
    assert "created" in attrs and "updated" in attrs and attrs["study"] == study.text
    mc = tree["mc"]
    assert list(mc["run_key"].values) == list(build_design(study, "mc").keys)
    np.testing.assert_allclose(mc["weight"].values, 1 / 6)
    np.testing.assert_allclose(tree["pem"]["weight"].values.sum(), 1.0)
    assert mc["lwrrd"].attrs["units"] == "m"
    assert tree["reliability"]["lwrrd_exceedance"].dims == ("design_lwrrd", "lwrrd_threshold", "time")
    # lazily opened: the responses are not in memory
    assert not isinstance(tree["mc"].to_dataset()["lwrrd"].variable._data, np.ndarray)


def test_store_round_trip_through_memory_filesystem(client):
    """memory:// is another fsspec filesystem; it lives in one process, so the study runs on threads."""
    from distributed import Client, LocalCluster

    study = load_study(make_study(samples=3))
    url = "memory://tbcstudy-test/roundtrip.zarr"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0",
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as threads:
        tree = run_study(study, url, client=threads)
    assert np.all(tree["pem"]["status"].values == st.STATUS_OK)
    reopened = st.open_store(url)
    xr.testing.assert_identical(reopened["pem"].to_dataset(), tree["pem"].to_dataset())
    assert study_status(url)["mc"] == {"total": 3, "done": 3, "failed": 0, "missing": 0}


def test_memory_store_with_process_workers_is_refused(client):
    with pytest.raises(st.StoreError, match="lives in this process"):
        run_study(load_study(make_study(samples=0)), "memory://tbcstudy-test/refused.zarr", client=client)


def test_store_round_trip_through_file_url(tmp_path, client):
    study = load_study(make_study(samples=0))
    url = f"file://{tmp_path}/s.zarr"
    tree = run_study(study, url, client=client)
    local = st.open_store(tmp_path / "s.zarr")
    xr.testing.assert_identical(local["pem"].to_dataset(), tree["pem"].to_dataset())


def test_status_json_format(tmp_path, client, capsys):
    run_study(load_study(make_study(options={"fail_above_pga_g": 0.45})), tmp_path / "s.zarr", client=client)
    assert cli.main(["status", str(tmp_path / "s.zarr"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"pem", "mc"}
    assert set(out["pem"]) == {"total", "done", "failed", "missing"} and out["pem"]["total"] == 5
    assert cli.main(["status", str(tmp_path / "nothing.zarr")]) == 2


def test_report_writes_figures_and_tables(tmp_path, client):
    from tbcstudy.study.report import make_report

    run_study(load_study(make_study()), tmp_path / "s.zarr", client=client)
    files = make_report(tmp_path / "s.zarr", str(tmp_path / "report"))
    names = {p.rsplit("/", 1)[-1] for p in files}
    assert {"response_mean_std.png", "density_lwrrd.png", "reliability_lwrrd.png", "first_passage_lwrrd.png",
            "fragility_lwrrd.png", "convergence_lwrrd.png", "summary.csv", "summary.md"} <= names
    md = (tmp_path / "report" / "summary.md").read_text()
    assert "| pem | lwrrd |" in md


def test_simulator_without_template_hook_is_probed_once_and_never_run_twice(tmp_path, client):
    calls = tmp_path / "calls"
    study = load_study(make_study(points=4, samples=3, simulator="studyhelpers:plain_simulate",
                                  options={"calls_dir": str(calls)}), allow_simulator=True)
    tree = run_study(study, tmp_path / "s.zarr", client=client)
    assert all(np.all(tree[m]["status"].values == st.STATUS_OK) for m in ("pem", "mc"))
    assert len(list(calls.iterdir())) == 7  # the probe run was stored, not recomputed
    reference = run_study(load_study(make_study(points=4, samples=3)), tmp_path / "ref.zarr", client=client)
    for m in ("pem", "mc"):
        assert np.array_equal(tree[m]["lwrrd"].values, reference[m]["lwrrd"].values)


def test_analyses_read_block_by_block_equal_the_whole_read(tmp_path, client, monkeypatch):
    from tbcstudy.study import analysis

    study = load_study(make_study())
    tree = run_study(study, tmp_path / "s.zarr", client=client)
    monkeypatch.setattr(analysis, "BLOCK_ELEMENTS", 500)  # one run per block
    assert len(analysis._run_blocks(tree["mc"]["lwrrd"])) == tree["mc"].sizes["run"] > 1
    blocked = analysis.compute_analyses(st.open_store(tmp_path / "s.zarr"), study)
    for group in ("summary", "reliability", "density"):
        ref = tree[group].to_dataset()
        for name in ref.data_vars:
            a, b = ref[name].values, blocked[group][name].values
            if group == "summary" and np.issubdtype(a.dtype, np.floating):
                # the moments' sums over the runs are added block by block: the same to rounding
                scale = np.nanmax(np.abs(a)) if np.isfinite(a).any() else 0.0
                np.testing.assert_allclose(b, a, rtol=1e-9, atol=1e-12 * scale, equal_nan=True, err_msg=name)
            else:
                assert np.array_equal(a, b, equal_nan=True), name


def test_report_rows_follow_variable_names_not_the_store_listing_order():
    # a zarr group lists its arrays in the filesystem's order; the report's rows must not depend on it
    from tbcstudy.study.analysis import response_names

    t = np.zeros((2, 3))
    flags = {"flag_values": [0, 1]}
    a = xr.Dataset({"lwrrd": (("run", "time"), t), "contact_state": (("run", "time"), t, flags),
                    "carbody_acceleration": (("run", "time"), t), "offload_factor": (("run", "time"), t),
                    "status": (("run",), np.zeros(2))})
    b = a[["offload_factor", "status", "carbody_acceleration", "contact_state", "lwrrd"]]
    assert response_names(a) == response_names(b) == ["carbody_acceleration", "lwrrd", "offload_factor"]
