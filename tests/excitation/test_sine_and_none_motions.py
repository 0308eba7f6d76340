"""The shaking-rig sine (seed Sec. 4.1) is the closed form; model "none" is zero; bad inputs name the key."""

import dataclasses

import numpy as np
import pytest

from tbcstudy.core.model.build import build_model
from tbcstudy.core.model.scenario import ScenarioError


def test_sine_motion_matches_closed_form(make_scenario):
    s = make_scenario(earthquake={"model": "sine", "sine_frequency_hz": 0.8, "sine_amplitude_m": 0.105,
                                  "sine_direction": "lateral", "start": 0.5})
    m = build_model(s).ground_motion()
    w = 2 * np.pi * 0.8
    tau = m.t_s - 0.5
    on = tau >= 0
    np.testing.assert_allclose(m.displacement[on, 1], 0.105 * np.sin(w * tau[on]), rtol=0, atol=1e-15)
    np.testing.assert_allclose(m.acceleration[on, 1], -w ** 2 * m.displacement[on, 1], rtol=1e-12, atol=1e-15)
    assert not np.any(m.acceleration[~on]) and not np.any(m.acceleration[:, [0, 2]])
    # consistent derivatives: the velocity is the trapezoidal integral of a (to O(dt^2))
    v_num = m.velocity[on, 1][0] + np.concatenate([[0], np.cumsum(0.5 * (m.acceleration[on, 1][1:]
                                                                          + m.acceleration[on, 1][:-1]) * 1e-4)])
    np.testing.assert_allclose(v_num, m.velocity[on, 1], rtol=0, atol=1e-7)


def test_no_earthquake_is_zero(make_scenario):
    m = build_model(make_scenario(earthquake={"model": "none"})).ground_motion()
    assert m.acceleration.shape == (30001, 3) and not np.any(m.acceleration) and not np.any(m.displacement)


def test_validation_names_the_key_path(make_scenario):
    s = make_scenario()
    # a section is checked when it is constructed, the model's library rules when the model is built
    with pytest.raises(ScenarioError, match=r"earthquake\.omega_f_ratio = 0\.3"):
        dataclasses.replace(s.earthquake, omega_f_ratio=0.3)
    with pytest.raises(ScenarioError, match=r"earthquake\.omega_f_ratio = 0\.3"):
        make_scenario(earthquake={"omega_f_ratio": 0.3})
    with pytest.raises(ScenarioError, match=r"track\.irregularity = 'german_medium'.*german_low"):
        dataclasses.replace(s.track, irregularity="german_medium")
    bad = dataclasses.replace(s, track=dataclasses.replace(s.track, irregularity_wavelength_m=(0.05, 80.0)))
    with pytest.raises(ScenarioError, match=r"track\.irregularity_wavelength_m"):
        build_model(bad)
    with pytest.raises(ScenarioError, match=r"track\.irregularity_wavelength_m"):
        make_scenario(track={"irregularity_wavelength_m": [0.05, 80.0]})
