"""The demo's embedded study is the seed's Sec. 4.4 study on exactly workflows/configs/sec44.toml; a store of another
version is kept, not mixed or overwritten."""

import os

from tbcstudy.core.model.scenario import load_scenario
from tbcstudy.demo import demo_study_path
from tbcstudy.study.spec import load_study


def test_demo_study_scenario_equals_sec44_config(configs):
    study = load_study(demo_study_path())
    assert study.scenario == load_scenario(configs / "sec44.toml")
    assert study.pem is not None and study.pem.points == 9 and study.pem.rule == "gauss_hermite"


def test_workflow_study_equals_the_demo_study(configs):
    demo = load_study(demo_study_path())
    wf = load_study(configs.parent / "studies" / "sec44_pem.toml")
    assert wf.scenario == demo.scenario and wf.variables == demo.variables and wf.outputs == demo.outputs


def test_demo_keeps_a_store_of_another_version_and_runs_into_a_fresh_one(tmp_path, monkeypatch):
    # the study service refuses to mix versions; the demo then moves the old store aside (never deletes it)
    from tbcstudy import demo
    from tbcstudy.study import report, runner, status
    from tbcstudy.study.store import StoreMismatchError

    old = tmp_path / "demo.zarr"
    old.mkdir()
    (old / "zarr.json").write_text("{}")
    (tmp_path / "demo.zarr.old1").mkdir()              # an earlier one already kept: the next suffix is used
    calls = []

    def fake_run_study(study, store, **kw):
        calls.append(store)
        if len(calls) == 1:
            raise StoreMismatchError(f"{store}: made by tbcstudy 0.1.0")
        os.makedirs(store)

    monkeypatch.setattr(runner, "run_study", fake_run_study)
    monkeypatch.setattr(status, "study_status", lambda store: {"pem": {"total": 9, "done": 9, "failed": 0,
                                                                       "missing": 0}})
    monkeypatch.setattr(status, "failures", lambda store: [])
    monkeypatch.setattr(report, "make_report", lambda store, out: [])
    assert demo.run_demo(str(tmp_path)) == 0
    assert calls == [str(old), str(old)]
    assert (tmp_path / "demo.zarr.old2" / "zarr.json").read_text() == "{}"
    assert old.is_dir() and not (old / "zarr.json").exists()
