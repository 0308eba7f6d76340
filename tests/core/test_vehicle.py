"""The 38-DOF car (seed Sec. 2.2, Appendix 1) and the train assembly."""

import numpy as np
import pytest

from tbcstudy.core import vehicle as veh
from tbcstudy.core.model.build import read_car, read_cars

CARS = ("ice3_motor", "ice3_trailer")
# parameters.toml [A.vertical_Z14]: recomputed car-body bounce and pitch (Hz) of the 2-D vertical model
Z14_BOUNCE_PITCH = {"ice3_motor": (0.842, 0.975), "ice3_trailer": (0.754, 0.836)}


@pytest.mark.parametrize("car", CARS)
def test_car_matrices_are_symmetric_and_38_dof(car):
    M, C, K = veh.car_matrices(read_car(car))
    for A in (M, C, K):
        assert A.shape == (38, 38)
        np.testing.assert_allclose(A, A.T, rtol=0, atol=1e-9 * np.abs(A).max())


@pytest.mark.parametrize("car", CARS)
def test_free_car_has_six_rigid_body_modes_plus_one_pitch_mechanism_per_bogie(car):
    # With nothing held: 6 rigid-body modes, and each bogie with its two wheelsets can pitch about the line of
    # its secondary springs at no cost (a wheelset has no pitch DOF; only the rail would resist it) -> 8.
    _, _, K = veh.car_matrices(read_car(car))
    w = np.linalg.eigvalsh(K)
    tol = 1e-9 * w.max()
    assert w.min() > -tol, "K must be positive semi-definite"
    assert int((w < tol).sum()) == 8


def _rigid_motion(train, u, theta):
    """Nodal vector of a rigid-body motion of the whole train (translation u, small rotation theta)."""
    e_list = [read_car(v) for v in train.vehicles]
    q = np.zeros(train.n_dof)
    for off, cx, e in zip(train.car_offsets, train.car_centre_x, e_list, strict=True):
        g = veh.car_geometry(e)
        bodies = [(veh.CARBODY, (cx, 0, 0), False)]
        bodies += [(s, (cx + bx, 0, g.bogie_z), False) for s, bx in zip((veh.BOGIE1, veh.BOGIE2), g.bogie_x,
                                                                          strict=True)]
        bodies += [(s, (cx + wx, 0, g.wheelset_z), True) for s, wx in zip(veh.WHEELSET_START, g.wheelset_x,
                                                                            strict=True)]
        for start, pos, is_w in bodies:
            six = np.concatenate([u + np.cross(theta, np.asarray(pos)), theta])
            comps = veh.WHEELSET_COMPONENTS if is_w else range(6)
            for j, c in enumerate(comps):
                q[off + start + j] = six[c]
    return q


def test_rigid_body_motions_of_a_coupled_train_cost_no_energy():
    train = veh.build_train(read_cars(("ice3_motor", "ice3_trailer", "ice3_motor")))
    scale = np.abs(train.K).max()
    for u, th in [((1, 0, 0), (0, 0, 0)), ((0, 1, 0), (0, 0, 0)), ((0, 0, 1), (0, 0, 0)),
                  ((0, 0, 0), (1e-3, 0, 0)), ((0, 0, 0), (0, 1e-3, 0)), ((0, 0, 0), (0, 0, 1e-3))]:
        q = _rigid_motion(train, np.asarray(u, float), np.asarray(th, float))
        assert np.abs(train.K @ q).max() < 1e-9 * scale * np.abs(q).max()


def test_train_zero_modes_are_rigid_modes_of_each_car_plus_bogie_pitch_mechanisms():
    # longitudinal couplers only: each car keeps y, z, roll, pitch, yaw (5 n) + one common x, + 2 per car
    n = 3
    train = veh.build_train(read_cars(("ice3_motor", "ice3_trailer", "ice3_motor")))
    w = np.linalg.eigvalsh(train.K)
    assert int((w < 1e-9 * w.max()).sum()) == 5 * n + 1 + 2 * n


@pytest.mark.parametrize("car", CARS)
def test_stiffness_is_positive_definite_with_wheelsets_held(car):
    _, _, K = veh.car_matrices(read_car(car))
    w = np.linalg.eigvalsh(K[:18, :18])
    assert w.min() > 0


@pytest.mark.parametrize("car", CARS)
def test_carbody_bounce_and_pitch_match_z14_within_2_percent(car):
    # Z14 is a 2-D vertical model: it has no horizontal secondary stiffness. In 3-D the car-body pitch couples
    # with the secondary's longitudinal stiffness through h1 (the CG above the secondary plane), and the air
    # springs' pendulum stiffness raises that stiffness (motor car pitch -3 %), so the vertical model is
    # compared without it (the pendulum adds nothing vertically: tests/core/test_secondary_suspension.py).
    freq, names = veh.car_modes(read_car(car), secondary_pendulum=False)
    bounce = freq[names.index("car-body bounce")]
    pitch = freq[names.index("car-body pitch")]
    ref_bounce, ref_pitch = Z14_BOUNCE_PITCH[car]
    assert abs(bounce / ref_bounce - 1) < 0.02
    assert abs(pitch / ref_pitch - 1) < 0.02


@pytest.mark.parametrize("car", CARS)
def test_every_held_mode_has_a_name_and_positive_frequency(car):
    freq, names = veh.car_modes(read_car(car))
    assert len(freq) == 18 and (freq > 0.1).all()
    assert all(n.startswith(("car-body", "bogie")) for n in names)


def test_static_wheel_loads_sum_to_train_weight_and_match_static_shares():
    vehicles = ("ice3_motor", "ice3_trailer", "ice3_trailer", "ice3_motor")
    train = veh.build_train(read_cars(vehicles))
    left, right = veh.static_wheel_loads_held(train)
    weight = sum(np.diag(train.M)[off + s] for off in train.car_offsets
                 for s in (veh.CARBODY, veh.BOGIE1, veh.BOGIE2, *veh.WHEELSET_START)) * veh.G_M_PER_S2
    assert abs((left.sum() + right.sum()) / weight - 1) < 1e-10
    # statics by hand: body weight to the two bogies (symmetric car), bogie weight to its two wheelsets
    for share, (l, r) in zip(train.static_wheel_load_N, zip(left, right, strict=True), strict=True):
        assert abs(l / share - 1) < 0.005 and abs(r / share - 1) < 0.005


def test_train_layout_spaces_cars_by_their_lengths():
    train = veh.build_train(read_cars(("ice3_motor", "ice3_trailer")))
    m, t = read_car("ice3_motor"), read_car("ice3_trailer")
    assert train.wheelset_offset_x[0] == 0.0
    assert np.all(np.diff(train.wheelset_offset_x) > 0)
    np.testing.assert_allclose(train.car_centre_x[0] - train.car_centre_x[1],
                               0.5 * (m.car_length_m + t.car_length_m))
    np.testing.assert_allclose(train.wheelset_offset_x[1], 2 * m.Lt_m)
