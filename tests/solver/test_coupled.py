"""The coupled train-track-bridge solver on cheap structures (rigid, closed-form simply supported spans).

Acceptance points of the solver issue that do not need the full FE track-bridge model; the FE-model cases
(sec43 dt halving, Newmark vs Zhai at 0.41 g) are in ``test_paper_scenarios.py`` (slow).
"""

import numpy as np
import pytest

from tbcstudy.core import params
from tbcstudy.core.model.scenario import load_scenario
from tbcstudy.core.simulate import RailModes, build_system, simply_supported_rail_modes, simulate_core

GIRDER = params.get("box_girder_32m", kind="bridge")


def _scenario(**over):
    base = {"train": {"vehicles": ["ice3_motor"]}, "bridge": {"spans": 1},
            "track": {"irregularity": "none"}, "earthquake": {"model": "none"},
            "solver": {"duration_s": 0.8, "scheme": "newmark"}}
    s = load_scenario(base)
    return s.replace(**over) if over else s


def _girder_modes(spans=1, zeta=0.05):
    return simply_supported_rail_modes(spans, 32.0, GIRDER["E_Pa"] * GIRDER["I_vertical_m4"],
                                       GIRDER["mass_per_m_kg_per_m"],
                                       EI_lateral_N_m2=GIRDER["E_Pa"] * GIRDER["I_lateral_m4"], n_modes_per_span=8,
                                       zeta=zeta)


@pytest.mark.parametrize("scheme", ["newmark", "zhai"])
def test_wheel_loads_equal_static_share_without_excitation(scheme):
    # issue acceptance: no earthquake, no irregularity -> each wheel's mean vertical force is its static share
    # within 0.5 %, and LWRRD stays 0 (train crossing a flexible span)
    s = _scenario(**{"solver.scheme": scheme})
    r = simulate_core(s, modes=_girder_modes())
    assert r.status == "ok"
    p0 = build_system(s, modes=RailModes.rigid(1)).static_wheel_load_N
    mean = r["wheel_vertical_force"].mean(axis=0)
    np.testing.assert_allclose(mean, p0, rtol=5e-3)
    assert np.all(r["lwrrd"] == 0.0)
    assert np.all(r["contact_state"] == 0)
    # the girder did deflect under the train (the coupling is live)
    assert r["bridge_displacement"][:, 0, 1].min() < -1e-4


def test_static_start_has_no_transient_on_a_rigid_track():
    # the train starts in static equilibrium: on a rigid perfect track nothing moves at all
    r = simulate_core(_scenario(**{"solver.duration_s": 0.3}), modes=RailModes.rigid(1))
    p = r["wheel_vertical_force"]
    assert np.max(np.abs(p / p[0] - 1.0)) < 1e-6
    assert np.max(np.abs(r["carbody_acceleration"])) < 1e-4


def test_newmark_and_zhai_agree_on_a_train_crossing_an_irregular_span():
    out = {}
    for scheme in ("newmark", "zhai"):
        s = _scenario(**{"solver.scheme": scheme, "track.irregularity": "german_high"})
        out[scheme] = simulate_core(s, modes=_girder_modes())
    a, b = out["newmark"], out["zhai"]
    for name in ("carbody_acceleration", "wheel_vertical_force", "bridge_displacement"):
        pa, pb = np.max(np.abs(a[name])), np.max(np.abs(b[name]))
        assert abs(pa - pb) <= 0.03 * pa, name


def _shaken(scheme="newmark", **over):
    # a rigid structure shaken vertically at 5 Hz, 40 mm: 4 g peak, enough to throw the wheels off the rails
    s = _scenario(**{"solver.scheme": scheme, "solver.duration_s": 0.6, "earthquake.model": "sine",
                     "earthquake.sine_direction": "vertical", "earthquake.sine_frequency_hz": 5.0,
                     "earthquake.sine_amplitude_m": 0.04, **over})
    return simulate_core(s, modes=RailModes.rigid(1))


@pytest.fixture(scope="module")
def shaken():
    return _shaken()


def test_qp_is_nan_exactly_where_the_normal_force_is_zero(shaken):
    r = shaken
    N = r["wheel_normal_force"]
    qp = r["derailment_factor"]
    assert np.any(N == 0.0)
    assert np.array_equal(np.isnan(qp), N <= 0.0)


def test_strong_vertical_shaking_shows_detachment_and_recontact(shaken):
    N = shaken["wheel_normal_force"]
    off = N <= 0.0
    lost = np.diff(off.astype(int), axis=0)
    assert np.any(lost == 1) and np.any(lost == -1)  # wheels leave and come back
    assert np.all(shaken["contact_state"][off] == 2)
    assert shaken.status == "ok"
    # offload factor is 1 while a wheel is off its rail
    assert np.all(shaken["offload_factor"][off] == 1.0)


def test_rigid_structure_moves_the_rails_exactly_with_the_ground():
    # shaken as a rigid body, the rails have no motion relative to the ground: the wheel-rail relative motion
    # comes only from the vehicle's own response; a quasi-static vertical ground acceleration changes every wheel
    # load by the same factor (1 + a_z / g), with no spurious dynamic contact force
    s = _scenario(**{"solver.duration_s": 1.0, "earthquake.model": "sine", "earthquake.sine_direction": "vertical",
                     "earthquake.sine_frequency_hz": 0.1, "earthquake.sine_amplitude_m": 1.0})
    sysm = build_system(s, modes=RailModes.rigid(1))
    r = simulate_core(s, system=sysm)
    az = r["ground_acceleration"][:, 2]
    ratio = r["wheel_vertical_force"] / sysm.static_wheel_load_N
    expect = 1.0 + az / 9.80665
    # tolerance: the quasi-static error (f / f_bounce)^2 ~ 1 % of the 4 % load change, plus the car-body bounce
    # excited by the start-up jerk omega^3 A (about jerk / omega_bounce / g = 0.4 % of the load)
    assert np.max(np.abs(ratio - expect[:, None])) < 4e-3
    # the rails themselves never move relative to the ground: the contact sees only the vehicle's response
    assert np.all(r["bridge_displacement"] == 0.0)


def test_rail_rates_are_material_laterally_and_along_the_wheel_path_vertically():
    # kernel docstring "Rail rates": the lateral creepage needs the rail's material velocity Phi_y q'; the
    # vertical one the rate of the rail top along the moving wheel, Phi_z q' + V Phi_z,x q -- the time
    # derivative of the vertical rail displacement under the wheel, checked by a central difference along a
    # state moving as u + t v; both rails, every wheel
    from tbcstudy.core.integrate.coupled import coupled_force

    s = _scenario(**{"train.vehicles": ["ice3_motor", "ice3_trailer"], "bridge.spans": 2})
    sysm = build_system(s, modes=_girder_modes(spans=2))
    fa = sysm.fargs
    rng = np.random.default_rng(7)
    n, nv = sysm.n_dof, sysm.n_v
    u0, v = np.zeros(n), np.zeros(n)
    u0[nv:] = rng.normal(scale=1e-3, size=n - nv)
    v[nv:] = rng.normal(scale=1e-2, size=n - nv)
    f, J = np.zeros(n), np.zeros((1, 1))
    t, h = 0.9013, 1e-7                    # every wheel on the spans, none on a table node (slopes jump there)
    disp = []
    for tk in (t - h, t + h):
        coupled_force(tk, u0 + (tk - t) * v, v, f, J, J, False, fa)
        disp.append(fa.kin.rail_disp.copy())
    coupled_force(t, u0, v, f, J, J, False, fa)
    rate, rows = fa.kin.rail_vel.copy(), fa.work.phirow
    assert np.all(np.abs(disp[0]) > 0.0)
    fd = (disp[1] - disp[0]) / (2.0 * h)
    np.testing.assert_allclose(rate[:, 1], fd[:, 1], rtol=1e-6, atol=1e-9 * np.max(np.abs(fd[:, 1])))
    np.testing.assert_allclose(rate[:, 0], rows[:, 0, :] @ v[nv:], rtol=1e-12)
    # the convective part is not small here: the material velocity alone misses the vertical rate clearly
    assert np.max(np.abs(rows[:, 1, :] @ v[nv:] - fd[:, 1])) > 0.1 * np.max(np.abs(fd[:, 1]))


@pytest.mark.parametrize("seed", [2190162137, 3666666198])
def test_static_state_with_the_local_track_converges_for_rough_irregularity_samples(configs, seed):
    """Two irregularity samples of the sec43 fragility study whose static state at t = 0 once failed (a zero
    Newton determinant of the rail-force iteration, then no convergence from a rigid-rail starting point)."""
    from tbcstudy.core.simulate import static_state

    s = load_scenario(configs / "sec43.toml", **{"earthquake.model": "none", "track.irregularity_seed": seed})
    _, info = static_state(build_system(s))
    assert info["static_residual"] < 1e-9 and info["static_iterations"] < 10
