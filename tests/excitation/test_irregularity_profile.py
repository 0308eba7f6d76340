"""The solver-facing profile: rails per seed eq. 29, exact slopes, interpolation kernels, coverage, seeds."""

import numpy as np
import pytest
from scipy import signal

from tbcstudy.core.excitation import irregularity as irr
from tbcstudy.core.model.build import build_model, read_irregularity_psd


@pytest.fixture(scope="module")
def profile():
    psd = read_irregularity_psd("german_low")
    return irr.make_profile(psd, (1.0, 80.0), -100.0, 400.0, 0.025, 11, name="german_low")


def test_rails_follow_eq29_usual_reading(profile):
    rv, ra, rc, rg = profile.components
    t = profile.table
    np.testing.assert_allclose(t[:, 0], rv + 0.75 * rc, rtol=0, atol=1e-18)
    np.testing.assert_allclose(t[:, 1], rv - 0.75 * rc, rtol=0, atol=1e-18)
    np.testing.assert_allclose(t[:, 2], ra + 0.5 * rg, rtol=0, atol=1e-18)
    np.testing.assert_allclose(t[:, 3], ra - 0.5 * rg, rtol=0, atol=1e-18)
    # cross level recovered from the rails: (z_L - z_R) / (2b); gauge: y_L - y_R
    np.testing.assert_allclose((t[:, 0] - t[:, 1]) / 1.5, rc, atol=1e-15)
    np.testing.assert_allclose(t[:, 2] - t[:, 3], rg, atol=1e-15)


def test_slopes_are_derivatives_of_the_rails(profile):
    # central differences on the 25 mm grid agree with the exact slopes to O((Omega dx)^2) of the 1 m line
    t, dx = profile.table, profile.dx_m
    fd = (t[2:, :4] - t[:-2, :4]) / (2 * dx)
    err = np.abs(fd - t[1:-1, 4:]).max(axis=0) / np.abs(t[:, 4:]).max(axis=0)
    assert np.all(err < 0.01), err


def test_numba_kernel_matches_numpy_interpolation_and_grid_values(profile):
    rng = np.random.default_rng(1)
    x = rng.uniform(profile.x0_m - 5.0, profile.x_end_m + 5.0, 1000)
    out = np.empty((x.size, 8))
    x0, dx, table = profile.arrays()
    irr.interpolate_table(x0, dx, table, x, out)
    np.testing.assert_allclose(out, profile.evaluate(x), rtol=0, atol=1e-17)
    xs = profile.x[[0, 17, 5000, -1]]
    np.testing.assert_allclose(profile.evaluate(xs), profile.table[[0, 17, 5000, -1]], rtol=1e-11, atol=1e-20)
    # outside the grid: end rows
    np.testing.assert_array_equal(profile.evaluate([x0 - 10.0])[0], table[0])
    assert profile.vertical(x).shape == profile.lateral_slope(x).shape == (1000, 2)


def test_irregularity_same_seed_identical_different_seed_differs():
    psd = read_irregularity_psd("german_high")
    a = irr.make_profile(psd, (1.0, 80.0), -50.0, 300.0, 0.05, 4)
    b = irr.make_profile(psd, (1.0, 80.0), -50.0, 300.0, 0.05, 4)
    c = irr.make_profile(psd, (1.0, 80.0), -50.0, 300.0, 0.05, 5)
    assert np.array_equal(a.table, b.table)
    assert not np.allclose(a.table, c.table)
    # the components of one profile are independent streams
    assert abs(np.corrcoef(a.components[0], a.components[1])[0, 1]) < 0.3


def test_welch_psd_of_synthesized_profile_matches_target():
    # seed Fig. 7 check, averaged over 100 seeds: within 10 % between 2 and 60 m wavelength (measured <= 6.5 %;
    # 100 seeds x ~14 segments of 205 m give a ~3 % standard error per bin)
    psd = read_irregularity_psd("german_low")
    band = irr.wavenumber_band((1.0, 80.0))
    dx = 0.1
    est = 0.0
    for seed in range(100):
        r = irr.synthesize_components(psd, band, 1600.0, dx, seed)
        f, p = signal.welch(r, fs=1 / dx, nperseg=2048, axis=-1)
        est = est + p / 100
    omega = 2 * np.pi * f
    sel = (omega > 2 * np.pi / 60.0) & (omega < 2 * np.pi / 2.0)
    for j, comp in enumerate(irr.COMPONENTS):
        ratio = est[j, sel] / (2 * np.pi) / psd.density(comp)(omega[sel])
        print(comp, "max |Welch/target - 1| =", np.abs(ratio - 1).max())
        assert np.abs(ratio - 1).max() < 0.10, (comp, np.abs(ratio - 1).max())


def test_scenario_profile_covers_the_whole_run(make_scenario):
    s = make_scenario()
    p = build_model(s).irregularity.profile()
    assert p.x0_m <= -s.train_length_m - 49.999
    assert p.x_end_m >= s.bridge.spans * s.bridge.span_length_m + s.train_length_m
    assert p.x_end_m >= s.train.speed_m_per_s * s.duration()
    assert p.seed == 3 and p.name == "german_low"
    flat = build_model(make_scenario(track={"irregularity": "none"})).irregularity.profile()
    assert not np.any(flat.table)
    longer = build_model(make_scenario(track={"approach_length_m": 300.0})).irregularity.profile()
    assert longer.x0_m == -300.0


def test_profile_at_a_given_x_does_not_depend_on_the_extent():
    # the realisation is a function of x (phases fixed by seed, dx and the FFT period), so a longer approach
    # or another span count reads the same track where the two overlap
    psd = read_irregularity_psd("german_low")
    a = irr.make_profile(psd, (1.0, 80.0), -100.0, 400.0, 0.025, 2)
    b = irr.make_profile(psd, (1.0, 80.0), -300.0, 900.0, 0.025, 2)
    x = np.linspace(-90.0, 290.0, 777)
    np.testing.assert_allclose(a.evaluate(x), b.evaluate(x), rtol=0, atol=1e-12)
