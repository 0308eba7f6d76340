"""Sweeps of scenario keys (grid, zip, crossed with PEM and Monte Carlo), run coordinates you can select on,
a sweep that grows computing only its new points, and ``tbcstudy runs``."""

from __future__ import annotations

import copy
import csv
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from studyhelpers import SCENARIO, make_study, write_toml

import tbcstudy
from tbcstudy import cli
from tbcstudy.study import store as st
from tbcstudy.study.design import build_design
from tbcstudy.study.keys import run_key
from tbcstudy.study.runner import run_study
from tbcstudy.study.spec import StudyError, load_study
from tbcstudy.study.sweep import coordinate_name, coordinate_names, peaks, units_of, unstack_sweep

ROOT = Path(__file__).resolve().parents[2]
STANDIN = "tbcstudy.study.standin:simulate"


def sweep_study(grid=None, zip_=None, *, points=0, samples=0, options=None, **extra) -> dict:
    """A study of the stand-in with a [sweep]; random magnitude only if PEM points or MC samples are asked."""
    study = make_study(points=points, samples=samples, options=options, **extra)
    if not points and not samples:
        del study["variables"]
    study["sweep"] = {k: v for k, v in (("grid", grid), ("zip", zip_)) if v}
    return study


# ------------------------------------------------------------------------------------------- the design


def test_grid_sweep_is_the_product_of_its_lists_first_key_slowest():
    study = load_study(sweep_study({"train.speed_kmh": [200, 300], "earthquake.pga_g.lateral": [0.1, 0.2, 0.3]}))
    d = build_design(study, "sweep")
    assert study.methods == ("sweep",) and len(d) == 6
    got = [(s.train.speed_kmh, s.earthquake.pga_g.lateral) for s in d.scenarios]
    assert got == [(200.0, 0.1), (200.0, 0.2), (200.0, 0.3), (300.0, 0.1), (300.0, 0.2), (300.0, 0.3)]
    # only the swept component changes: the other two keep the base scenario's values
    assert {s.earthquake.pga_g.vertical for s in d.scenarios} == {SCENARIO["earthquake"]["pga_g"]["vertical"]}
    assert list(d.point) == list(range(6)) and list(d.sample) == [0] * 6
    assert np.allclose(d.weights, 1.0) and len(set(d.keys)) == 6


def test_zip_sweep_pairs_the_lists_position_by_position_and_crosses_the_grid():
    study = load_study(sweep_study({"train.speed_kmh": [200, 300]},
                                   {"earthquake.seed": [4, 5, 6], "track.irregularity_seed": [7, 8, 9]}))
    d = build_design(study, "sweep")
    got = [(s.train.speed_kmh, s.earthquake.seed, s.track.irregularity_seed) for s in d.scenarios]
    assert got == [(v, e, e + 3) for v in (200.0, 300.0) for e in (4, 5, 6)]


def test_pga_sweep_scales_the_three_components_keeping_their_ratios():
    d = build_design(load_study(sweep_study({"earthquake.pga_g": [0.2, 0.4]})), "sweep")
    base = SCENARIO["earthquake"]["pga_g"]
    for s, target in zip(d.scenarios, (0.2, 0.4), strict=True):
        assert s.earthquake.pga_g.lateral == pytest.approx(target)
        assert s.earthquake.pga_g.vertical / s.earthquake.pga_g.lateral == pytest.approx(
            base["vertical"] / base["lateral"])


def test_each_sweep_point_gets_the_whole_pem_rule_with_its_own_seeds():
    study = load_study(sweep_study({"train.speed_kmh": [200, 300]}, points=3, seeds_drive=["earthquake.seed"]))
    alone = build_design(load_study(make_study(points=3, samples=0)), "pem")
    d = build_design(study, "pem")
    assert len(d) == 6 and list(d.sample) == [0, 1, 2, 0, 1, 2]
    for p in (0, 1):
        sel = d.point == p
        assert np.allclose(d.values["magnitude"][sel], alone.values["magnitude"])  # the same rule everywhere
        assert d.weights[sel].sum() == pytest.approx(1.0)
    assert len(set(d.seeds.tolist())) == 6  # each run its own seed ...
    assert [s.earthquake.seed for s in d.scenarios] == list(d.seeds)  # ... which drives the earthquake


def test_each_sweep_point_draws_its_own_monte_carlo_samples():
    study = load_study(sweep_study({"train.speed_kmh": [200, 300]}, samples=4))
    d = build_design(study, "mc")
    a, b = d.values["magnitude"][d.point == 0], d.values["magnitude"][d.point == 1]
    assert a.size == b.size == 4 and not np.allclose(a, b)
    assert np.all((6.0 <= d.values["magnitude"]) & (d.values["magnitude"] <= 9.0))
    again = build_design(load_study(sweep_study({"train.speed_kmh": [200, 300]}, samples=4)), "mc")
    assert again.keys == d.keys  # a pure function of the study


@pytest.mark.parametrize("method, points, samples", [("sweep", 0, 0), ("pem", 3, 0), ("mc", 0, 3)])
def test_adding_a_sweep_value_keeps_every_existing_run_key(method, points, samples):
    small = load_study(sweep_study({"train.speed_kmh": [200, 300], "bridge.damping_ratio": [0.02, 0.05]},
                                   points=points, samples=samples))
    grown = load_study(sweep_study({"train.speed_kmh": [200, 250, 300], "bridge.damping_ratio": [0.02, 0.05]},
                                   points=points, samples=samples))
    k_small, k_grown = build_design(small, method).keys, build_design(grown, method).keys
    assert set(k_small) < set(k_grown) and len(k_grown) == len(k_small) * 3 // 2


def test_a_study_without_a_sweep_keeps_the_run_keys_of_its_position_seeds():
    # 0.2.0's rule, written out independently: seed of run i = SeedSequence(seed, spawn_key=(method code, i))
    study = load_study(make_study(points=3, samples=2))
    for code, method in enumerate(("pem", "mc")):
        d = build_design(study, method)
        for i, (o, key) in enumerate(zip(d.overrides, d.keys, strict=True)):
            seed = int(np.random.SeedSequence(study.seed, spawn_key=(code, i)).generate_state(1)[0])
            assert key == run_key(study.scenario.replace(**o), seed, simulator=study.simulator_identity())
    assert "sweep" not in study.to_dict()


# ------------------------------------------------------------------------------------------- validation

BAD = [
    ({"grid": {"train.speeed_kmh": [200]}}, ['sweep.grid."train.speeed_kmh"[0]', "unknown key", "speed_kmh"]),
    ({"grid": {"bogus.key": [1]}}, ['sweep.grid."bogus.key"[0]', "sections"]),
    ({"zip": {"earthquake.seed": [1, 2, 3], "track.irregularity_seed": [1, 2]}},
     ['sweep.zip."track.irregularity_seed"', "[1, 2]", "equal lengths", "2 values here, 3 in"]),
    ({"grid": {"train.speed_kmh": ["fast"]}}, ['sweep.grid."train.speed_kmh"[0]', "'fast'", "rejected"]),
    ({"grid": {"train.speed_kmh": []}}, ['sweep.grid."train.speed_kmh"', "[]", "non-empty list"]),
    ({"grid": {"train.speed_kmh": 250}}, ['sweep.grid."train.speed_kmh"', "250", "non-empty list"]),
    ({"grid": {"train.speed_kmh": [200, 200.0]}}, ['sweep.grid."train.speed_kmh"', "appears twice"]),
    ({"grid": {"train.speed_kmh": [-5]}}, ['sweep.grid."train.speed_kmh"[0]', "-5", ">= 0"]),
    ({"grid": {"train.vehicles": [["ice3_motor"]]}}, ['sweep.grid."train.vehicles"[0]', "number, a string"]),
    ({"grid": {"earthquake.pga_g.lateral": [0.1]}}, ['sweep.grid."earthquake.pga_g.lateral"', "drives"]),
    ({"grid": {"train.speed_kmh": [200]}, "zip": {"train.speed_kmh": [200]}}, ["already swept"]),
    ({"stripes": {}}, ["sweep.stripes", "allowed keys of [sweep]: grid, zip"]),
    ({}, ["sweep", "non-empty grid"]),
]


@pytest.mark.parametrize("sweep, expected", BAD, ids=[str(i) for i in range(len(BAD))])
def test_bad_sweeps_are_refused_at_load_naming_file_key_value_and_allowed(tmp_path, capsys, sweep, expected):
    study = make_study(points=3, samples=0)  # magnitude drives earthquake.pga_g
    study["sweep"] = sweep
    path = write_toml(tmp_path / "bad.toml", study)
    with pytest.raises(StudyError) as exc:
        load_study(path)
    msg = str(exc.value)
    assert msg.startswith(path) and all(e in msg for e in expected), msg
    assert cli.main(["study", path, "--store", str(tmp_path / "s.zarr")]) == 2
    err = capsys.readouterr().err
    assert path in err and expected[0] in err
    assert not (tmp_path / "s.zarr").exists()  # refused before any computation


def test_random_variable_names_must_be_identifiers_for_their_coordinates():
    study = make_study(points=3, samples=0)
    study["variables"] = {"my-magnitude": study["variables"]["magnitude"]}
    with pytest.raises(StudyError, match=r"variables\.my-magnitude.*Python identifier"):
        load_study(study)


def test_coordinate_names_are_python_identifiers_with_the_unit_last():
    cases = {"train.speed_kmh": ("speed_kmh", "km h-1"), "earthquake.pga_g.lateral": ("pga_lateral_g", "g"),
             "earthquake.seed": ("earthquake_seed", "1"), "track.irregularity_seed": ("irregularity_seed", "1"),
             "bridge.damping_ratio": ("damping_ratio", "1"), "solver.dt_s": ("dt_s", "s"),
             "bridge.span_length_m": ("span_length_m", "m")}
    for key, (name, units) in cases.items():
        assert coordinate_name(key) == name and name.isidentifier() and units_of(name) == units
    both = coordinate_names(["earthquake.duration_s", "solver.duration_s"])
    assert both == {"earthquake.duration_s": "earthquake_duration_s", "solver.duration_s": "solver_duration_s"}


# ------------------------------------------------------------------------------------------- stores


def test_run_values_are_identifier_coordinates_with_units(tmp_path, client):
    study = load_study(sweep_study({"train.speed_kmh": [200, 300]}, points=3, seeds_drive=["earthquake.seed"]))
    tree = run_study(study, tmp_path / "s.zarr", client=client)
    pem = tbcstudy.open_store(tmp_path / "s.zarr")["pem"].to_dataset()
    expected = {"speed_kmh": "km h-1", "pga_lateral_g": "g", "pga_vertical_g": "g", "pga_longitudinal_g": "g",
                "earthquake_seed": "1", "magnitude": "1", "seed": "1", "sweep_point": "1", "sample": "1"}
    for name, units in expected.items():
        assert name in pem.coords and pem[name].dims == ("run",), name
        assert pem[name].attrs["units"] == units, name
    assert pem["speed_kmh"].attrs["scenario_key"] == "train.speed_kmh"
    assert list(pem["speed_kmh"].values) == [200.0] * 3 + [300.0] * 3
    assert np.array_equal(pem["earthquake_seed"].values, pem["seed"].values)
    assert np.array_equal(pem.sel(run=pem.speed_kmh == 300).magnitude.values, pem.magnitude.values[3:])
    # the dotted names of 0.2.0 stay readable for their readers
    assert np.array_equal(tree["pem"]["earthquake.pga_g.lateral"].values, pem["pga_lateral_g"].values)


def test_store_opened_with_xarray_supports_where_drop_groupby_and_to_dataframe(tmp_path, client):
    study = load_study(sweep_study({"train.speed_kmh": [200, 300], "earthquake.pga_g.lateral": [0.1, 0.2, 0.4]},
                                   options={"fail_above_pga_g": 0.3}))
    run_study(study, tmp_path / "s.zarr", client=client)
    opened = {"open_store": tbcstudy.open_store(tmp_path / "s.zarr")["sweep"].to_dataset(),
              "open_dataset": xr.open_dataset(tmp_path / "s.zarr", engine="zarr", group="sweep", zarr_format=3)}
    for how, ds in opened.items():
        assert ds["reason"].dtype.kind == "U" and ds["run_key"].dtype.kind == "U", how
        big = ds.where(ds.pga_lateral_g > 0.3, drop=True)
        assert list(big.run.values) == [2, 5], how
        assert all("StandInFailure" in str(r) for r in big.reason.values), how
        assert np.all(big.status.values == st.STATUS_FAILED), how
        mean = ds.where(ds.status == st.STATUS_OK, drop=True).groupby("speed_kmh").mean()
        assert list(mean.speed_kmh.values) == [200.0, 300.0] and mean["lwrrd"].dims[0] == "speed_kmh", how
        ok = ds.status.values == st.STATUS_OK
        slow = ok & (ds.speed_kmh.values == 200.0)
        assert np.allclose(mean["lwrrd"].sel(speed_kmh=200.0).values, ds["lwrrd"].values[slow].mean(axis=0)), how
        df = ds[["reason", "status", "run_key"]].to_dataframe()
        assert len(df) == 6 and {"speed_kmh", "pga_lateral_g", "reason"} <= set(df.columns), how
        assert df["reason"].str.contains("StandInFailure").sum() == 2, how


def test_unstack_sweep_puts_the_peaks_on_the_grid_dimensions(tmp_path, client):
    study = load_study(sweep_study({"train.speed_kmh": [200, 300], "earthquake.pga_g.lateral": [0.1, 0.2, 0.3]}))
    run_study(study, tmp_path / "s.zarr", client=client)
    ds = peaks(tbcstudy.open_store(tmp_path / "s.zarr")["sweep"])
    grid = unstack_sweep(ds)
    lw = grid["lwrrd_peak"]
    assert lw.dims == ("speed_kmh", "pga_lateral_g") and lw.attrs["units"] == "m"
    assert list(lw.speed_kmh.values) == [200.0, 300.0] and list(lw.pga_lateral_g.values) == [0.1, 0.2, 0.3]
    for i in range(ds.sizes["run"]):
        run = ds.isel(run=i)
        cell = lw.sel(speed_kmh=float(run.speed_kmh), pga_lateral_g=float(run.pga_lateral_g))
        assert float(cell) == float(np.nanmax(np.abs(run["lwrrd"].values)))
    assert np.all(np.diff(lw.values, axis=1) > 0)  # the stand-in's LWRRD grows with the lateral PGA


def test_unstack_sweep_crossed_with_a_design_keeps_a_sample_dimension(tmp_path, client):
    study = load_study(sweep_study({"train.speed_kmh": [200, 300]}, {"earthquake.seed": [1, 2]}, points=3))
    run_study(study, tmp_path / "s.zarr", client=client)
    grid = unstack_sweep(peaks(tbcstudy.open_store(tmp_path / "s.zarr")["pem"]))
    assert grid["lwrrd_peak"].dims == ("speed_kmh", "zip_point", "sample")
    assert grid["lwrrd_peak"].shape == (2, 2, 3) and list(grid["earthquake_seed"].values) == [1, 2]
    assert grid["magnitude"].dims == ("speed_kmh", "zip_point", "sample")


def test_a_grown_sweep_computes_only_the_new_points(tmp_path, client):
    calls = tmp_path / "calls"

    def study(speeds, **extra):
        return sweep_study({"train.speed_kmh": speeds, "earthquake.pga_g.lateral": [0.1, 0.2]},
                           simulator="studyhelpers:plain_simulate",
                           options={"calls_dir": str(calls)}, **extra)

    def n_calls():
        return len(os.listdir(calls)) if calls.exists() else 0

    url = tmp_path / "s.zarr"
    first = run_study(load_study(study([200, 300]), allow_simulator=True), url, client=client)
    assert n_calls() == 4  # the probe run is written, not repeated
    old = {k: first["sweep"]["lwrrd"].values[i] for i, k in enumerate(first["sweep"]["run_key"].values)}
    grown = run_study(load_study(study([200, 250, 300]), allow_simulator=True), url, client=client)
    assert n_calls() == 6  # the two points of 250 km/h only
    g = grown["sweep"]
    assert g.sizes["run"] == 6 and np.all(g["status"].values == st.STATUS_OK)
    assert set(g["speed_kmh"].values[4:]) == {250.0}  # new runs appended, the old ones in place
    for i, k in enumerate(g["run_key"].values):
        if k in old:
            assert np.array_equal(g["lwrrd"].values[i], old[k])
    grown_design = build_design(load_study(study([200, 250, 300]), allow_simulator=True), "sweep")
    assert set(g["run_key"].values) == set(grown_design.keys)
    run_study(load_study(study([200, 250, 300]), allow_simulator=True), url, client=client)
    assert n_calls() == 6  # the grown store resumes: nothing to redo
    assert unstack_sweep(peaks(tbcstudy.open_store(url)["sweep"]))["lwrrd_peak"].shape == (3, 2)
    with pytest.raises(st.StoreMismatchError):  # anything but the sweep's values changed: still refused
        run_study(load_study(study([200, 250, 300], seed=5), allow_simulator=True), url, client=client)


def test_a_sweep_from_python_is_three_lines_in_a_script(tmp_path):
    shutil.copy(ROOT / "workflows" / "configs" / "sec43.toml", tmp_path / "sec43.toml")
    # the README's three lines, with the stand-in simulator so that the test takes seconds; the main guard is
    # there because dask's worker processes re-import a script they were spawned from
    script = tmp_path / "sweep_script.py"
    script.write_text(
        "import tbcstudy\n"
        "if __name__ == '__main__':\n"
        "    tree = tbcstudy.run_study({'scenario': 'sec43.toml', 'simulator': 'tbcstudy.study.standin:simulate',\n"
        "                               'sweep': {'grid': {'train.speed_kmh': [200, 250, 300],\n"
        "                                                  'earthquake.pga_g.lateral': [0.1, 0.2, 0.3]}}},\n"
        "                              'sweep.zarr')\n"
        "    grid = tbcstudy.unstack_sweep(tree['sweep'], with_peaks=True)\n"
        "    print(grid.lwrrd_peak.dims)\n", encoding="utf-8")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, env=env,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "('speed_kmh', 'pga_lateral_g')" in run.stdout
    status = json.loads(subprocess.run([sys.executable, "-m", "tbcstudy", "status", "sweep.zarr", "--json"],
                                       cwd=tmp_path, capture_output=True, text=True, env=env, timeout=120).stdout)
    assert status == {"sweep": {"total": 9, "done": 9, "failed": 0, "missing": 0}}


def test_runs_command_lists_each_run_with_parameters_status_reason_and_peaks(tmp_path, client, capsys):
    study = load_study(sweep_study({"train.speed_kmh": [200, 300], "earthquake.pga_g.lateral": [0.1, 0.4]},
                                   options={"fail_above_pga_g": 0.3}))
    store = str(tmp_path / "s.zarr")
    tree = run_study(study, store, client=client)
    assert cli.main(["runs", store, "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert len(rows) == 4 and [r["run"] for r in rows] == [0, 1, 2, 3]
    for r, i in zip(rows, range(4), strict=True):
        assert r["speed_kmh"] == float(tree["sweep"]["speed_kmh"].values[i])
        assert r["pga_lateral_g"] == float(tree["sweep"]["pga_lateral_g"].values[i])
        if r["pga_lateral_g"] > 0.3:
            assert r["status"] == "failed" and "StandInFailure" in r["reason"] and r["lwrrd_peak"] is None
        else:
            assert r["status"] == "ok" and r["reason"] == ""
            assert r["lwrrd_peak"] == pytest.approx(float(np.nanmax(tree["sweep"]["lwrrd"].values[i])), rel=1e-12)
    assert cli.main(["runs", store, "--csv"]) == 0
    table = list(csv.DictReader(io.StringIO(capsys.readouterr().out)))
    assert [t["status"] for t in table] == [r["status"] for r in rows]
    assert list(table[0])[:4] == ["method", "run", "speed_kmh", "pga_lateral_g"]
    assert cli.main(["runs", store]) == 0
    text = capsys.readouterr().out.splitlines()
    assert "speed_kmh (km h-1)" in text[0] and "lwrrd_peak (m)" in text[0] and len(text) == 5
    assert cli.main(["runs", str(tmp_path / "nothing.zarr")]) == 2
    assert "no study store" in capsys.readouterr().err


def test_seeds_alone_make_a_monte_carlo_design_crossed_with_a_sweep():
    # random wave and irregularity only (no random variable): what multi-stripe fragility and safety maps use
    study = copy.deepcopy(sweep_study({"earthquake.pga_g.lateral": [0.1, 0.2]},
                                      seeds_drive=["earthquake.seed", "track.irregularity_seed"]))
    study["monte_carlo"] = {"samples": 5}
    d = build_design(load_study(study), "mc")
    assert len(d) == 10 and d.values == {}
    assert len({s.earthquake.seed for s in d.scenarios}) == 10
    assert all(s.track.irregularity_seed == s.earthquake.seed for s in d.scenarios)


def test_string_and_boolean_sweep_values_are_coordinates_you_can_select_on(tmp_path, client):
    study = load_study(sweep_study({"track.irregularity": ["german_low", "german_high"],
                                    "bridge.rigid_piers": [True, False]}))
    run_study(study, tmp_path / "s.zarr", client=client)
    ds = tbcstudy.open_store(tmp_path / "s.zarr")["sweep"].to_dataset()
    assert ds["irregularity"].dtype.kind == "U" and ds["rigid_piers"].dtype == bool
    high = ds.where(ds.irregularity == "german_high", drop=True)
    assert list(high.run.values) == [2, 3] and list(high.rigid_piers.values) == [True, False]
    grid = unstack_sweep(ds, with_peaks=True)
    assert grid["lwrrd_peak"].dims == ("irregularity", "rigid_piers")
    assert set(grid.irregularity.values) == {"german_low", "german_high"}



def test_unstacking_a_stored_sweep_without_histories_keeps_the_same_peaks(tmp_path, client):
    study = load_study(sweep_study({"train.speed_kmh": [200.0, 300.0], "earthquake.seed": [1, 2, 3]}))
    run_study(study, tmp_path / "s.zarr", client=client)
    node = tbcstudy.open_store(tmp_path / "s.zarr")["sweep"]           # lazily opened, as the campaigns read it
    full = unstack_sweep(node, with_peaks=True)
    light = unstack_sweep(node, with_peaks=True, histories=False)
    assert "time" not in light.dims and "lwrrd" not in light and "time" in full.dims
    assert light["lwrrd_peak"].dims == ("speed_kmh", "earthquake_seed") == full["lwrrd_peak"].dims
    np.testing.assert_array_equal(light["lwrrd_peak"].values, full["lwrrd_peak"].values)
    # the same run lands in the same cell: the peak of run (300 km/h, seed 2) read from the stacked group
    ds = node.to_dataset()
    run = int(np.flatnonzero((ds.speed_kmh.values == 300.0) & (ds.earthquake_seed.values == 2))[0])
    stacked = peaks(ds, ["lwrrd"])["lwrrd_peak"].values[run]
    assert light["lwrrd_peak"].sel(speed_kmh=300.0, earthquake_seed=2).item() == stacked


# 0.3.0's public names of tbcstudy.study.sweep, which now live in coords, spec, design and store (re-exported)
SWEEP_NAMES_0_3_0 = (
    "MAX_POINTS", "SWEEP_KINDS", "RESERVED", "GENERIC_LEAVES", "UNIT_SUFFIXES", "REASON_CHARS", "INDEX_VARIABLES",
    "SweepSpec", "coordinate_name", "coordinate_names", "units_of", "parse_sweep", "check_coordinate_names",
    "scenario_keys", "point_id", "point_overrides", "build_sweep_design", "reorder", "fixed_width_strings",
    "run_coordinates", "group_attrs", "core_fingerprint", "root_attrs", "align_to_store", "peaks", "unstack_sweep",
    "BOOKKEEPING", "run_table", "format_table", "cmd_runs", "register")


def test_the_sweep_module_keeps_every_name_it_had_and_each_is_the_one_its_home_module_defines():
    from tbcstudy.study import coords, design, spec, sweep

    missing = [n for n in SWEEP_NAMES_0_3_0 if not hasattr(sweep, n)]
    assert not missing, missing
    # the same objects, not copies that could drift: the parts of a sweep each live in one module
    assert sweep.parse_sweep is spec.parse_sweep and sweep.SweepSpec is spec.SweepSpec
    assert sweep.coordinate_name is coords.coordinate_name and sweep.build_sweep_design is design.build_sweep_design
    assert sweep.run_coordinates is st.run_coordinates and sweep.root_attrs is st.sweep_root_attrs
    assert sweep.group_attrs is st.sweep_group_attrs and tbcstudy.unstack_sweep is sweep.unstack_sweep
