"""build_model(scenario): the library read once into frozen, validated parts that the builders take."""

import dataclasses

import numpy as np
import pytest

from tbcstudy.core import params
from tbcstudy.core.excitation import ground_motion as gm
from tbcstudy.core.model import build
from tbcstudy.core.model.build import build_model, read_envelope, read_site
from tbcstudy.core.model.errors import ScenarioError
from tbcstudy.core.model.parts import Car, Model, Train
from tbcstudy.core.model.scenario import EarthquakeSpec, SolverSpec, load_scenario
from tbcstudy.core.structure.assemble import build_structure

SEC44 = "workflows/configs/sec44.toml"


def test_solver_spec_with_a_negative_step_and_an_unknown_scheme_fails_at_construction():
    with pytest.raises(ScenarioError, match=r"solver\.dt_s = -1\.0: allowed: > 0\.0"):
        SolverSpec(dt_s=-1, scheme="rk4")
    with pytest.raises(ScenarioError, match=r"solver\.scheme = 'rk4': allowed: 'newmark', 'zhai'"):
        SolverSpec(scheme="rk4")
    assert SolverSpec(dt_s=5e-5).dt_s == 5e-5


def test_loading_a_scenario_reads_each_library_entry_at_most_once(monkeypatch):
    for reader in (build.read_car, build.read_pier, build.read_bearing, build.read_track, build.read_rail,
                   build.read_irregularity_psd, build.read_site, build.read_envelope, build.read_standard,
                   build.read_contact_profile, build.read_load_model, build._girder_entry):
        reader.cache_clear()
    build._CACHE.clear()
    seen = []
    real_get = params.get
    monkeypatch.setattr(params, "get", lambda name, kind=None: seen.append(name) or real_get(name, kind))
    s = load_scenario(SEC44)           # four cars, two of them the same: the load builds the model
    m = build_model(s)
    build_model(s.replace(**{"train.speed_kmh": 300.0}))   # another model, the same entries: no new look-up
    looked_up = [n for n in seen if not n.startswith("site_")]   # site_classes() lists the site entries
    assert sorted(set(looked_up)) == sorted(looked_up), f"entries read twice: {looked_up}"
    assert {"ice3_motor", "ice3_trailer", "box_girder_32m", "crts2_slab", "chn60", "lma"} <= set(looked_up)
    assert isinstance(m, Model) and m.train.vehicles == s.train.vehicles


def test_the_speed_is_converted_once_and_a_new_speed_reuses_the_structure():
    s = load_scenario(SEC44)
    m, fast = build_model(s), build_model(s.replace(**{"train.speed_kmh": 300.0}))
    assert m.train.speed_m_per_s == s.train.speed_kmh / 3.6
    assert fast.train.speed_m_per_s == 300.0 / 3.6
    assert fast.structure == m.structure and build_structure(fast.structure) is build_structure(m.structure)
    # the duration follows from the converted speed and the train's own geometry
    assert m.duration_s == pytest.approx((m.bridge.length_m + m.train.length_m) / m.train.speed_m_per_s, rel=0)


def test_builders_take_model_parts_not_the_scenario():
    s = load_scenario(SEC44)
    with pytest.raises(TypeError, match="TrackBridge"):
        build_structure(s)
    m = build_model(s)
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.train.speed_m_per_s = 0.0
    assert build_model(m) is m


def test_parts_are_checked_at_construction_naming_field_value_and_range():
    car = build.read_car("ice3_motor")
    with pytest.raises(ValueError, match=r"Car\.wheelset_mass_kg = -1\.0: allowed: > 0"):
        dataclasses.replace(car, wheelset_mass_kg=-1.0)
    with pytest.raises(ValueError, match=r"Car\.k1z_N_per_m = nan"):
        dataclasses.replace(car, k1z_N_per_m=float("nan"))
    with pytest.raises(ValueError, match=r"Train\.speed_m_per_s = -1"):
        Train("multibody", (car,), -1.0, (0.0,), (1.0,))
    with pytest.raises(ValueError, match="unknown parameters"):
        Car.from_values("x", {**params.get("ice3_motor").values(), "mass_kg": 1.0})


def test_excitation_models_are_one_closed_family_each_validated_at_construction():
    assert EarthquakeSpec.__dataclass_fields__["model"].metadata["choices"] == gm.EXCITATION_MODELS
    assert set(gm.EXCITATION_MODELS) == {"clough_penzien", "record", "sine", "none"}
    t = np.arange(101) * 0.01
    for exc in (gm.NoExcitation(), gm.SineExcitation(1.0, 0.01, "vertical", 0.2),
                gm.CloughPenzienExcitation(read_site("II"), read_envelope(), (0.1, 0.2, 0.05), seed=3)):
        motion = exc.motion(t)
        assert motion.acceleration.shape == (101, 3) and motion.model == exc.name
    with pytest.raises(ValueError, match=r"SineExcitation\.frequency_hz = -1\.0: allowed > 0"):
        gm.SineExcitation(-1.0, 0.01, "lateral")
    with pytest.raises(ValueError, match=r"SineExcitation\.direction = 'up'"):
        gm.SineExcitation(1.0, 0.01, "up")
    with pytest.raises(ValueError, match=r"omega_f_ratio = 0\.5: allowed 0\.1 to 0\.2"):
        gm.CloughPenzienExcitation(read_site("II"), read_envelope(), (0.1, 0.1, 0.1), seed=1, omega_f_ratio=0.5)
    with pytest.raises(ValueError, match=r"pga_g = \(0\.1, -0\.1, 0\.0\)"):
        gm.CloughPenzienExcitation(read_site("II"), read_envelope(), (0.1, -0.1, 0.0), seed=1)


def test_the_scenario_motion_is_its_excitation_objects_motion():
    s = load_scenario(SEC44, **{"solver.duration_s": 0.2})
    m = build_model(s)
    assert isinstance(m.excitation, gm.CloughPenzienExcitation)
    assert m.excitation.start_s == s.earthquake_start_s() and m.excitation.pga_g == s.earthquake.pga_g.as_tuple()
    np.testing.assert_array_equal(m.ground_motion().acceleration, m.excitation.motion(s.time_axis()).acceleration)


def test_build_model_is_exported_from_the_core_and_the_package_root():
    import tbcstudy.core

    assert tbcstudy.build_model is build_model and tbcstudy.core.build_model is build_model
    assert tbcstudy.ScenarioError is ScenarioError
