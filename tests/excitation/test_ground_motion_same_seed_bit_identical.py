"""Issue 5 acceptance: same seed -> bit-identical samples; different seed -> different; the components are
independent streams; the earthquake start shifts the record without changing it."""

import numpy as np

from tbcstudy.core.excitation import ground_motion as gm
from tbcstudy.core.model.build import build_model, read_envelope

KW = {"omega_g": 15.71, "zeta_g": 0.72, "omega_f_ratio": 0.1, "pga_g": (0.41, 0.41, 0.17), "duration_s": 20.0,
      "constants": read_envelope()}


def test_ground_motion_same_seed_bit_identical():
    t = np.arange(0, 4001) * 1e-3
    a = gm.clough_penzien_motion(t, start_s=0.0, seed=7, **KW)
    b = gm.clough_penzien_motion(t, start_s=0.0, seed=7, **KW)
    c = gm.clough_penzien_motion(t, start_s=0.0, seed=8, **KW)
    for name in ("acceleration", "velocity", "displacement"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
        assert not np.allclose(getattr(a, name), getattr(c, name))
    # the two horizontal components share the spectrum but not the phases
    assert abs(np.corrcoef(a.acceleration[:, 0], a.acceleration[:, 1])[0, 1]) < 0.3


def test_scenario_ground_motion_is_deterministic(make_scenario):
    s = make_scenario()
    a, b = build_model(s).ground_motion(), build_model(s).ground_motion()
    assert np.array_equal(a.acceleration, b.acceleration)
    c = build_model(s.replace(**{"earthquake.seed": 6})).ground_motion()
    assert not np.array_equal(a.acceleration, c.acceleration)


def test_motion_is_zero_before_the_start_and_shifted_by_it():
    dt = 1e-3
    t = np.arange(0, 6001) * dt
    base = gm.clough_penzien_motion(t, start_s=0.0, seed=3, **KW)
    late = gm.clough_penzien_motion(t, start_s=1.5, seed=3, **KW)
    k = 1500
    assert not np.any(late.acceleration[:k]) and not np.any(late.displacement[:k])
    np.testing.assert_array_equal(late.acceleration[k:], base.acceleration[:-k])
    # a start between samples: still zero before it, same record read at shifted times
    odd = gm.clough_penzien_motion(t, start_s=1.5004, seed=3, **KW)
    assert not np.any(odd.acceleration[t < 1.5004])
    assert np.abs(odd.acceleration).max() <= 0.41 * 9.80665 * (1 + 1e-12)
    shifted = np.interp(t - 1.5004, t, base.acceleration[:, 1], left=0.0)
    assert np.abs(odd.acceleration[:, 1] - shifted).max() < 0.02 * 0.41 * 9.80665  # linear-interpolation error
    # an earthquake that began before the run: the run sees the record's later part
    early = gm.clough_penzien_motion(t, start_s=-1.0, seed=3, **KW)
    np.testing.assert_array_equal(early.acceleration[:-1000], base.acceleration[1000:])
