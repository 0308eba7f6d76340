"""Scenario files: frozen, validated, errors that name the file, the key path, the value and what is allowed."""

import dataclasses

import numpy as np
import pytest

from tbcstudy.core.excitation.records import write_at2
from tbcstudy.core.model.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    max_contact_dt_s,
    parse_set_options,
)

PAPER_CONFIGS = ("sec41", "sec42", "sec43", "sec44")


@pytest.mark.parametrize("name", PAPER_CONFIGS)
def test_paper_scenarios_load_and_validate(configs, name):
    s = load_scenario(configs / f"{name}.toml")
    assert isinstance(s, Scenario)
    assert s.source.endswith(f"{name}.toml")


def test_sec44_matches_the_seed(configs):
    s = load_scenario(configs / "sec44.toml")
    assert s.train.vehicles == ("ice3_motor", "ice3_trailer", "ice3_trailer", "ice3_motor")
    assert s.bridge.spans == 3 and s.train.speed_kmh == 250.0
    assert s.earthquake.pga_g.as_tuple() == (0.41, 0.41, 0.17)
    assert s.earthquake_start_s() == 0.0


def test_scenario_is_frozen():
    s = load_scenario({})
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.train.speed_kmh = 1.0  # type: ignore[misc]


def test_replace_returns_a_new_validated_scenario():
    s = load_scenario({})
    t = s.replace(**{"earthquake.pga_g.lateral": 0.3, "train.speed_kmh": 300.0})
    assert t.earthquake.pga_g.lateral == 0.3 and t.train.speed_kmh == 300.0
    assert s.earthquake.pga_g.lateral == 0.41
    with pytest.raises(ScenarioError, match="train.speed_kmh"):
        s.replace(**{"train.speed_kmh": -5.0})


def test_toml_round_trip_preserves_content_hash(tmp_path):
    s = load_scenario({"bridge": {"spans": 5}, "earthquake": {"start": 1.5}})
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    t = load_scenario(path)
    assert t == s and t.content_hash() == s.content_hash()
    assert s.replace(**{"bridge.spans": 4}).content_hash() != s.content_hash()


def test_duration_until_train_leaves_bridge_counts_bridge_and_train_length():
    s = load_scenario({"train": {"vehicles": ["ice3_motor"], "speed_kmh": 360.0}, "bridge": {"spans": 2}})
    assert s.duration() == pytest.approx((64.0 + s.train_length_m) / 100.0)
    assert s.time_axis()[-1] >= s.duration() - 1e-12


def test_set_options_parse_toml_values():
    assert parse_set_options(["train.speed_kmh=300", "track.model=none", "a.b=[1, 2]", "c.d=true"]) == {
        "train.speed_kmh": 300, "track.model": "none", "a.b": [1, 2], "c.d": True}


def _error(mapping, **over) -> ScenarioError:
    with pytest.raises(ScenarioError) as info:
        load_scenario(mapping, **over)
    return info.value


def test_unknown_key_is_rejected_with_its_path():
    err = _error({"train": {"sped_kmh": 250.0}})
    assert err.key == "train.sped_kmh" and "allowed keys" in str(err) and "speed_kmh" in str(err)


def test_unknown_section_is_rejected():
    err = _error({"trian": {}})
    assert err.key == "trian" and "allowed" in str(err)


def test_wrong_type_is_rejected():
    err = _error({"bridge": {"spans": "three"}})
    assert err.key == "bridge.spans" and "integer" in str(err)


def test_negative_speed_is_rejected_with_the_allowed_range():
    err = _error({"train": {"speed_kmh": -10.0}})
    assert err.key == "train.speed_kmh" and err.value == -10.0 and ">= 0.0" in str(err)


def test_unknown_site_class_is_rejected():
    err = _error({"earthquake": {"site_class": "V"}})
    assert err.key == "earthquake.site_class" and "'IV'" in str(err)


def test_unknown_vehicle_name_is_rejected_with_library_names():
    err = _error({"train": {"vehicles": ["ice3_motor", "ice4_motor"]}})
    assert err.key == "train.vehicles[1]" and "ice3_trailer" in str(err)


def test_dt_too_coarse_for_the_contact_is_rejected():
    limit = max_contact_dt_s(("ice3_motor",))
    assert 1e-4 < limit < 1e-3
    err = _error({"solver": {"dt_s": 2 * limit}})
    assert err.key == "solver.dt_s" and "contact" in str(err)


def test_out_of_range_omega_f_ratio_is_rejected():
    err = _error({"earthquake": {"omega_f_ratio": 0.5}})
    assert err.key == "earthquake.omega_f_ratio" and "<= 0.2" in str(err)


def test_missing_record_file_is_rejected_before_computing(tmp_path):
    err = _error({"earthquake": {"model": "record", "record_file": {"lateral": "nope.AT2"}}})
    assert err.key == "earthquake.record_file.lateral" and "no such file" in str(err)


def test_bad_wavelength_band_is_rejected():
    err = _error({"track": {"irregularity_wavelength_m": [80.0, 1.0]}})
    assert err.key == "track.irregularity_wavelength_m"


def test_moving_load_keys_are_rejected_for_a_multibody_train():
    err = _error({"train": {"hslm": "A4"}})
    assert err.key == "train.hslm" and "moving_loads" in str(err)


def test_mismatched_axle_lists_are_rejected():
    err = _error({"train": {"model": "moving_loads", "axle_loads_kN": [170.0, 170.0], "axle_positions_m": [0.0]}})
    assert err.key == "train.axle_positions_m"


def test_unknown_girder_override_is_rejected():
    err = _error({"bridge": {"overrides": {"E_GPa": 30.0}}})
    assert err.key == "bridge.overrides.E_GPa"


def test_error_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("[train]\nspeed_kmh = -1.0\n")
    err = _error(p)
    assert str(p) in str(err) and "train.speed_kmh" in str(err) and "-1.0" in str(err)


def test_invalid_toml_is_reported_with_the_file(tmp_path):
    p = tmp_path / "broken.toml"
    p.write_text("[train\n")
    err = _error(p)
    assert str(p) in str(err) and "TOML" in str(err)


def test_record_file_as_one_string_applies_to_every_component(tmp_path):
    # the model is built at load, so the record must parse (a dummy file is an error naming the key path)
    (tmp_path / "bad.AT2").write_text("dummy")
    with pytest.raises(ScenarioError, match=r"earthquake\.record_file\.longitudinal"):
        load_scenario({"earthquake": {"model": "record", "record_file": str(tmp_path / "bad.AT2")}})
    rec = write_at2(tmp_path / "x.AT2", np.sin(np.arange(200) * 0.1), 0.01)
    s = load_scenario({"earthquake": {"model": "record", "record_file": str(rec)}})
    assert dict(s.earthquake.record_file) == {c: str(rec) for c in ("longitudinal", "lateral", "vertical")}


@pytest.mark.parametrize("name", PAPER_CONFIGS)
def test_paper_scenarios_state_the_secondary_suspension_options_explicitly(configs, name):
    import tomllib

    train = tomllib.loads((configs / f"{name}.toml").read_text())["train"]
    assert train["bump_stops"] is True and train["secondary_pendulum_stiffness"] is True


def test_secondary_suspension_options_are_on_by_default():
    s = load_scenario({})
    assert s.train.bump_stops is True and s.train.secondary_pendulum_stiffness is True


@pytest.mark.parametrize("key", ["bump_stops", "secondary_pendulum_stiffness"])
def test_non_boolean_secondary_suspension_option_is_rejected_with_file_key_and_allowed(tmp_path, key):
    p = tmp_path / "stops.toml"
    p.write_text(f'[train]\n{key} = "yes"\n')
    err = _error(p)
    assert err.key == f"train.{key}" and err.value == "yes"
    assert str(p) in str(err) and "true or false" in str(err)


def test_rigid_bearing_is_a_library_name_and_a_misspelt_one_lists_it():
    assert load_scenario({"bridge": {"bearing": "rigid"}}).bridge.bearing == "rigid"
    err = _error({"bridge": {"bearing": "rigd"}})
    assert err.key == "bridge.bearing" and "rigid" in str(err) and "bearing_32m_hsr" in str(err)
