"""Derailment is an event: when a wheel's LWRRD reaches the derailment threshold (or its rail passes the flange
crest) the run records derailed = True with the wheel, the time and the mechanism, ends there (no contact is
computed after it), reports the status "derailed" (a finished result), keeps the planned time axis, and censors
the derailed wheel's LWRRD at the threshold (so no statistics average a wheel lying beside the rail).

A single car on a rigid structure shaken laterally at 1.5 Hz, 0.25 m (2.3 g): a wheel leaves its rail within
0.6 s. With the threshold raised above the crest (50 mm) the event comes from the geometry instead.
"""

import numpy as np
import pytest

from tbcstudy.core.contact.states import DERAILED
from tbcstudy.core.model.scenario import load_scenario
from tbcstudy.core.simulate import OUTPUT_INTERVAL_S, RailModes, simulate_core


def shaken(**over):
    base = {"train": {"vehicles": ["ice3_motor"]}, "bridge": {"spans": 1}, "track": {"irregularity": "none"},
            "earthquake": {"model": "sine", "sine_direction": "lateral", "sine_frequency_hz": 1.5,
                           "sine_amplitude_m": 0.25},
            "solver": {"duration_s": 0.8, "scheme": "newmark"}}
    s = load_scenario(base)
    s = s.replace(**over) if over else s
    return s, simulate_core(s, modes=RailModes.rigid(1))


@pytest.fixture(scope="module")
def derailed():
    return shaken()


def test_wheel_past_the_flange_crest_derails_and_stops_contact(derailed):
    s, r = derailed
    assert r.status == "derailed"
    sm = r.summary
    assert sm["derailed"] is True and sm["derailment_mechanism"] in ("flange_climb", "lift_off")
    wheel, t_ev = sm["derailment_wheel"], sm["derailment_time_s"]
    assert 0 <= wheel < r["lwrrd"].shape[1] and 0.0 < t_ev < 0.8
    assert sm["derailment_d_rw_m"] >= s.indices.lwrrd_threshold_m
    # the run ended at the event: fewer steps than planned, but the output keeps the planned time axis
    assert r.counters["steps"] < s.n_steps() and r.counters["steps"] * s.solver.dt_s == pytest.approx(t_ev)
    stride = round(OUTPUT_INTERVAL_S / s.solver.dt_s)
    assert r.time.size == s.n_steps() // stride + 1 and r.time[-1] == pytest.approx(s.duration())
    after = r.time >= t_ev
    assert after.any() and (~after).any()
    np.testing.assert_array_equal(r["derailed"], after.astype(float))
    # no contact is computed after the event ...
    assert np.all(np.isnan(r["wheel_normal_force"][after])) and np.all(np.isnan(r["derailment_factor"][after]))
    # ... and the derailed wheel's LWRRD is censored at the threshold, the others are not invented
    lw = r["lwrrd"]
    assert np.all(lw[after, wheel] == s.indices.lwrrd_threshold_m)
    assert np.all(lw[~after, wheel] <= s.indices.lwrrd_threshold_m)
    others = np.arange(lw.shape[1]) != wheel
    assert np.all(np.isnan(lw[np.ix_(after, others)]))
    assert np.all(r["contact_state"][after, wheel] == DERAILED)
    assert sm["lwrrd_peak_m"][wheel] == s.indices.lwrrd_threshold_m
    assert sm["lwrrd_first_crossing_s"][wheel] <= t_ev + 1e-12


def test_a_derailed_run_is_a_finished_result_with_its_event_in_the_dataset(derailed):
    from tbcstudy.data.convert import response_to_dataset
    from tbcstudy.data.schema import is_finished

    s, r = derailed
    ds = response_to_dataset(r, s)
    assert ds.attrs["status"] == "derailed" and is_finished(ds.attrs["status"]) and not is_finished("diverged")
    assert ds.attrs["summary_derailed"] == 1
    assert ds.attrs["summary_derailment_mechanism"] == r.summary["derailment_mechanism"]
    assert "censored" in ds["lwrrd"].attrs["comment"]
    assert ds["derailed"].dims == ("time",) and float(ds["derailed"][-1]) == 1.0


def test_past_the_crest_the_geometry_derails_the_wheel_whatever_the_threshold():
    s, r = shaken(**{"indices.lwrrd_threshold_m": 0.05, "indices.lwrrd_reduced_threshold_m": 0.01})
    assert r.status == "derailed"
    from tbcstudy.core.contact.geometry import ContactProfile

    crest = ContactProfile.from_library("lma").crest_lwrrd_m
    assert crest < r.summary["derailment_d_rw_m"] < 0.05
