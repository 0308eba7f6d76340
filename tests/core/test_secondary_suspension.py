"""The secondary suspension's lateral bump stops and the air springs' pendulum stiffness (issue 12, point 5)."""

import math

import numpy as np
import pytest

from tbcstudy.core import vehicle as veh
from tbcstudy.core.integrate.stops import bump_stop_forces, bump_stop_jacobian
from tbcstudy.core.model.build import read_car, read_cars

CARS = ("ice3_motor", "ice3_trailer")


@pytest.mark.parametrize("car", CARS)
def test_bump_stop_law_passes_through_the_library_table_points(car):
    e = read_car(car)
    x = e.bump_stop_table_displacement_m
    f = e.bump_stop_table_force_N
    prm = np.array([1.0, *veh.bump_stop_law(e)])
    for xi, fi in zip(x, f, strict=True):
        for sign in (1.0, -1.0):
            force, _ = veh.bump_stop_force(sign * xi, prm)
            assert force == pytest.approx(sign * fi, rel=1e-12)


@pytest.mark.parametrize("car", CARS)
def test_bump_stop_is_open_inside_the_clearance_and_c1_at_first_contact(car):
    e = read_car(car)
    prm = np.array([1.0, *veh.bump_stop_law(e)])
    c = e.bump_stop_clearance_m
    for d in (0.0, 0.5 * c, -0.999 * c, c):
        assert veh.bump_stop_force(d, prm) == (0.0, 0.0)
    # force and stiffness both tend to zero as the stop closes (no stiffness jump for Newton)
    f1, k1 = veh.bump_stop_force(c + 1e-6, prm)
    f2, k2 = veh.bump_stop_force(c + 1e-4, prm)
    assert 0.0 < f1 < 1e-5 * f2 and 0.0 < k1 < 1e-2 * k2
    # progressive: the tangent stiffness grows with the deflection
    ks = [veh.bump_stop_force(c + dd, prm)[1] for dd in (0.005, 0.02, 0.04)]
    assert ks[0] < ks[1] < ks[2]


def test_disabled_bump_stop_gives_no_force_at_any_displacement():
    e = read_car("ice3_motor")
    prm = np.array([0.0, *veh.bump_stop_law(e)])
    assert veh.bump_stop_force(0.1, prm) == (0.0, 0.0)


def test_stop_displacement_vanishes_for_rigid_motions_of_car_body_and_bogies():
    train = veh.build_train(read_cars(("ice3_motor", "ice3_trailer")))
    stops = veh.bump_stops(train)
    assert stops.n_stops == 4
    for off, name in zip(train.car_offsets, train.vehicles, strict=True):
        g = veh.car_geometry(read_car(name))
        for theta in ((1e-3, 0.0, 0.0), (0.0, 0.0, 1e-3)):
            u = np.zeros(train.n_dof)
            th = np.asarray(theta)
            for start, pos in ((veh.CARBODY, (0.0, 0.0, 0.0)), (veh.BOGIE1, (g.bogie_x[0], 0.0, g.bogie_z)),
                               (veh.BOGIE2, (g.bogie_x[1], 0.0, g.bogie_z))):
                u[off + start:off + start + 6] = np.concatenate([np.array([0.0, 0.02, 0.0]) + np.cross(th, pos),
                                                                 th])
            d = np.einsum("sj,sj->s", stops.coef, u[stops.dofs])
            np.testing.assert_allclose(d, 0.0, atol=1e-15)
    # a pure lateral shift of one car body relative to its bogies is the stops' displacement
    u = np.zeros(train.n_dof)
    u[train.car_offsets[0] + veh.CARBODY + 1] = 0.03
    d = np.einsum("sj,sj->s", stops.coef, u[stops.dofs])
    np.testing.assert_allclose(d, [0.03, 0.03, 0.0, 0.0])


def test_compiled_stop_forces_match_the_law_and_their_jacobian_matches_finite_differences():
    train = veh.build_train(read_cars(("ice3_motor", "ice3_trailer")))
    stops = veh.bump_stops(train)
    rng = np.random.default_rng(3)
    u = rng.normal(scale=1e-3, size=train.n_dof)
    # push both car bodies into their stops (left and right) with some roll and yaw
    u[train.car_offsets[0] + 1] = 0.045
    u[train.car_offsets[1] + 1] = -0.05
    out = np.zeros((stops.n_stops, 3))
    f = np.zeros(train.n_dof)
    bump_stop_forces(u, f, stops.dofs, stops.coef, stops.prm, out)
    for s in range(stops.n_stops):
        d = float(stops.coef[s] @ u[stops.dofs[s]])
        force, slope = veh.bump_stop_force(d, stops.prm[s])
        assert out[s, 0] == pytest.approx(d) and out[s, 1] == pytest.approx(force) and abs(force) > 1e3
        assert out[s, 2] == pytest.approx(slope)
    # equal and opposite on car body and bogie: the stops exert no net lateral force on the train
    lateral = [off + start + 1 for off in train.car_offsets for start in (veh.CARBODY, veh.BOGIE1, veh.BOGIE2)]
    assert abs(f[lateral].sum()) < 1e-9 * np.abs(f).max()
    # the car body is pushed back towards the centre
    assert f[train.car_offsets[0] + 1] < 0 < f[train.car_offsets[1] + 1]
    J = np.zeros((train.n_dof, train.n_dof))
    bump_stop_jacobian(J, stops.dofs, stops.coef, out)
    h = 1e-7
    for k in np.unique(stops.dofs):
        up, um = u.copy(), u.copy()
        up[k] += h
        um[k] -= h
        fp, fm = np.zeros_like(f), np.zeros_like(f)
        bump_stop_forces(up, fp, stops.dofs, stops.coef, stops.prm, np.zeros_like(out))
        bump_stop_forces(um, fm, stops.dofs, stops.coef, stops.prm, np.zeros_like(out))
        np.testing.assert_allclose(J[:, k], (fp - fm) / (2 * h), rtol=1e-5, atol=1e-6 * np.abs(J).max())


def test_stop_stiffness_stays_inside_one_cars_block_of_the_newton_matrix():
    train = veh.build_train(read_cars(("ice3_motor", "ice3_trailer", "ice3_motor")))
    stops = veh.bump_stops(train)
    blocks = stops.dofs // veh.DOF_PER_CAR
    assert (blocks == blocks[:, :1]).all()


@pytest.mark.parametrize("car", CARS)
def test_pendulum_stiffness_is_the_car_body_weight_over_the_pendulum_length(car):
    e = read_car(car)
    _, _, k_on = veh.car_matrices(e, secondary_pendulum=True)
    _, _, k_off = veh.car_matrices(e, secondary_pendulum=False)
    dk = k_on - k_off
    weight = e.car_body_mass_kg * veh.G_M_PER_S2
    # four air springs, each W/4 over L_p, laterally and longitudinally on the car body's translation
    for dof in (0, 1):
        assert dk[veh.CARBODY + dof, veh.CARBODY + dof] == pytest.approx(weight / e.secondary_pendulum_length_m)
    # no vertical term: bounce and the static wheel loads are unchanged
    assert dk[veh.CARBODY + 2, veh.CARBODY + 2] == 0.0
    np.testing.assert_allclose(dk[:, 2], 0.0, atol=1e-9 * np.abs(k_on).max())


@pytest.mark.parametrize("car", CARS)
def test_pendulum_stiffness_raises_the_car_body_upper_sway_and_yaw_frequencies(car):
    f_on, n_on = veh.car_modes(read_car(car), secondary_pendulum=True)
    f_off, n_off = veh.car_modes(read_car(car), secondary_pendulum=False)
    for name in ("car-body yaw", "car-body upper sway (roll-lateral)"):
        assert f_on[n_on.index(name)] > 1.2 * f_off[n_off.index(name)]
    assert f_on[n_on.index("car-body bounce")] == pytest.approx(f_off[n_off.index("car-body bounce")], rel=1e-9)


@pytest.mark.parametrize("car", CARS)
def test_car_body_cg_height_above_the_rail_is_the_sourced_1712_mm(car):
    # h1 is inferred from H-CRH6's CG height 1.712 m above the rail (vehicles.toml)
    e = read_car(car)
    height = e.wheel_radius_m + e.h3_m + e.h2_m + e.h1_m
    assert height == pytest.approx(1.712, abs=1e-9)
    assert math.isclose(-veh.car_geometry(e).wheelset_z + e.wheel_radius_m, height)
