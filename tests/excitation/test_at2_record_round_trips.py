"""Issue 5 acceptance: an .AT2 file written by the test is read back (NPTS, DT, values in g -> m/s^2) and, as
earthquake.model = "record", drives the run scaled to the requested PGA."""

import dataclasses

import numpy as np
import pytest

from tbcstudy.core.excitation import records
from tbcstudy.core.model.build import build_model
from tbcstudy.core.model.scenario import ScenarioError


def _signal(dt=0.01, n=1500):
    t = np.arange(n) * dt
    return t, 0.3 * np.sin(2 * np.pi * 1.7 * t) * np.exp(-0.3 * t) * (1 - np.exp(-2 * t))


def test_at2_record_round_trips(tmp_path):
    t, a_g = _signal()
    path = records.write_at2(tmp_path / "x.AT2", a_g, 0.01, title="TEST, STATION, 090")
    rec = records.read_at2(path)
    assert rec.t_s.size == a_g.size and rec.dt_s == pytest.approx(0.01, rel=1e-12)
    np.testing.assert_allclose(rec.acceleration_m_per_s2, a_g * 9.80665, rtol=1e-7, atol=1e-12)
    assert rec.header[1] == "TEST, STATION, 090"
    exact = records.read_at2(records.write_at2(tmp_path / "y.at2", a_g, 0.01, digits=16))
    np.testing.assert_allclose(exact.acceleration_m_per_s2, a_g * 9.80665, rtol=1e-15)


def test_at2_old_nga_header_and_csv_are_read(tmp_path):
    p = tmp_path / "old.AT2"
    p.write_text("PEER STRONG MOTION DATABASE RECORD\nEVENT\nACCELERATION TIME HISTORY IN UNITS OF G\n"
                 "    5    0.0200    NPTS, DT\n  .1E-01  .2E-01 -.1E-01\n  .0E+00  .5E-02\n")
    rec = records.read_at2(p)
    np.testing.assert_allclose(rec.acceleration_m_per_s2, np.array([0.01, 0.02, -0.01, 0.0, 0.005]) * 9.80665)
    assert rec.dt_s == pytest.approx(0.02)
    c = tmp_path / "r.csv"
    c.write_text("time_s,acc\n0.0,0.0\n0.01,50.0\n0.02,-100.0\n")
    rc = records.read_csv(c, "cm/s2")
    np.testing.assert_allclose(rc.acceleration_m_per_s2, [0.0, 0.5, -1.0])
    with pytest.raises(records.RecordError, match="NPTS"):
        bad = tmp_path / "bad.AT2"
        bad.write_text("a\nb\nc\nd\n1 2 3\n")
        records.read_at2(bad)


def test_record_scenario_is_scaled_to_the_requested_pga(tmp_path, make_scenario):
    t, a_g = _signal()
    lat = records.write_at2(tmp_path / "lat.AT2", a_g, 0.01)
    ver = tmp_path / "ver.csv"
    np.savetxt(ver, np.column_stack([t, 0.5 * a_g * 9.80665]), delimiter=",", header="t,a")
    s = make_scenario(earthquake={"model": "record", "record_file": {"lateral": str(lat), "vertical": str(ver)},
                                  "record_unit": "m/s2", "start": 0.25},
                      solver={"duration_s": 16.0})
    m = build_model(s).ground_motion()
    peak = np.abs(m.acceleration).max(axis=0)
    np.testing.assert_allclose(peak[1:], [0.41 * 9.80665, 0.17 * 9.80665], rtol=1e-12)
    assert peak[0] == 0.0  # no longitudinal file
    assert not np.any(m.acceleration[m.t_s < 0.25])
    # shape preserved: the scaled record is a multiple of the file's record (small baseline term aside)
    ref = np.interp(m.t_s - 0.25, t, a_g, left=0.0, right=0.0)
    on = (m.t_s > 0.25) & (m.t_s < 15.0)
    assert np.corrcoef(ref[on], m.acceleration[on, 1])[0, 1] > 0.999
    assert abs(m.velocity[-1, 1]) < 1e-9 and abs(m.displacement[-1, 1]) < 1e-9
    # a record file that is missing or unreadable is an input error naming the key path and the value
    broken = dataclasses.replace(s, earthquake=dataclasses.replace(
        s.earthquake, record_file={"lateral": str(tmp_path / "missing.AT2")}))
    with pytest.raises(ScenarioError, match=r"earthquake\.record_file\.lateral.*missing\.AT2"):
        build_model(broken)
    junk = tmp_path / "junk.AT2"
    junk.write_text("not\na\nrecord\nat all\n1.0 2.0\n")
    broken = dataclasses.replace(s, earthquake=dataclasses.replace(s.earthquake, record_file={"lateral": str(junk)}))
    with pytest.raises(ScenarioError, match=r"earthquake\.record_file\.lateral.*NPTS"):
        build_model(broken).ground_motion()
    none = dataclasses.replace(s, earthquake=dataclasses.replace(s.earthquake, record_file=None))
    with pytest.raises(ScenarioError, match=r"earthquake\.record_file"):
        build_model(none)
