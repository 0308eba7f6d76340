"""The 38-DOF rail vehicle (seed Sec. 2.2, Table 2, Appendix 1) and its assembly into a train.

DOF order per car (38): car body [x, y, z, roll, pitch, yaw], front bogie [6], rear bogie [6], wheelsets 1-4
[x, y, z, roll, yaw] (a wheelset's pitch is its spin and is not a DOF). Axes: x forward, y to the left, z up;
rotations right-handed about x (roll), y (pitch), z (yaw). Wheelset 1 is the leading one.

Instead of typing the Appendix-1 matrices term by term, every suspension element is a spring (and dashpot)
between two points of two rigid bodies; its stiffness matrix is ``B^T k B`` with ``B`` the small-rotation map
of the two bodies' DOFs to the relative displacement of the points. This gives exactly the lever-arm terms of
eq. 53-58 (h1, h2, h3, b1, b2, Lc, Lt), and makes symmetry and positive semi-definiteness hold by
construction.

Two parts of the secondary suspension are options of the scenario (``train.secondary_pendulum_stiffness``,
``train.bump_stops``, both on by default): the air springs' geometric (pendulum) stiffness, a linear spring
added to ``K`` (:func:`secondary_pendulum_stiffness_N_per_m`), and the lateral bump stops between car body and
bogie, a nonlinear force evaluated in the compiled force function (:func:`bump_stops`,
``tbcstudy.core.integrate.stops``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tbcstudy.core.constants import G_M_PER_S2
from tbcstudy.core.model.parts import Car
from tbcstudy.core.model.parts import train_layout as _train_layout

DOF_PER_CAR = 38
BODY_DOF = 6
WHEELSET_DOF = 5
N_WHEELSETS = 4
# index of each body's first DOF inside a car
CARBODY, BOGIE1, BOGIE2 = 0, 6, 12
WHEELSET_START = (18, 23, 28, 33)
# the wheelset's 5 DOFs within the 6 rigid-body components x, y, z, roll, pitch, yaw
WHEELSET_COMPONENTS = (0, 1, 2, 3, 5)
DOF_NAMES_BODY = ("x", "y", "z", "roll", "pitch", "yaw")
DOF_NAMES_WHEELSET = ("x", "y", "z", "roll", "yaw")


@dataclass(frozen=True)
class CarGeometry:
    """Positions (m) of the bodies of one car relative to its car-body centre of gravity."""

    bogie_x: tuple[float, float]          # front, rear bogie centre
    wheelset_x: tuple[float, ...]         # 4 wheelset centres
    bogie_z: float                        # bogie CG
    wheelset_z: float                     # axle centre
    secondary_z: float                    # secondary suspension plane
    primary_z: float                      # primary suspension plane (axle-centre height)


def car_geometry(e: Car) -> CarGeometry:
    lc = e.Lc_m
    h1, h2, h3 = e.h1_m, e.h2_m, e.h3_m
    secondary_z = -h1
    bogie_z = secondary_z - h2
    primary_z = bogie_z - h3
    return CarGeometry(
        bogie_x=(lc, -lc),
        wheelset_x=e.wheelset_x_m,
        bogie_z=bogie_z, wheelset_z=primary_z, secondary_z=secondary_z, primary_z=primary_z,
    )


def _point_map(r: np.ndarray) -> np.ndarray:
    """3x6 map from a rigid body's (u, theta) to the displacement of point r: u + theta x r."""
    x, y, z = r
    return np.array([
        [1.0, 0.0, 0.0, 0.0, z, -y],
        [0.0, 1.0, 0.0, -z, 0.0, x],
        [0.0, 0.0, 1.0, y, -x, 0.0],
    ])


def _body_columns(start: int, is_wheelset: bool) -> tuple[np.ndarray, np.ndarray]:
    """(global DOF indices, columns of the 6-component point map they take)."""
    if is_wheelset:
        return start + np.arange(WHEELSET_DOF), np.array(WHEELSET_COMPONENTS)
    return start + np.arange(BODY_DOF), np.arange(BODY_DOF)


@dataclass(frozen=True)
class Spring:
    """A 3-axis spring-damper between point ``r_a`` of body a and ``r_b`` of body b (car-body coordinates)."""

    body_a: int
    a_is_wheelset: bool
    cg_a: tuple[float, float, float]
    body_b: int
    b_is_wheelset: bool
    cg_b: tuple[float, float, float]
    point: tuple[float, float, float]
    k: tuple[float, float, float]
    c: tuple[float, float, float]


def _spring_B(s: Spring, n_dof: int) -> np.ndarray:
    B = np.zeros((3, n_dof))
    p = np.asarray(s.point)
    for start, is_w, cg, sign in ((s.body_a, s.a_is_wheelset, s.cg_a, 1.0),
                                  (s.body_b, s.b_is_wheelset, s.cg_b, -1.0)):
        idx, cols = _body_columns(start, is_w)
        B[:, idx] += sign * _point_map(p - np.asarray(cg))[:, cols]
    return B


def secondary_pendulum_stiffness_N_per_m(e: Car) -> float:
    """Geometric (pendulum) stiffness of one air spring, horizontal (N/m): ``k_p = W_s / L_p``.

    An air spring carries its share of the car body's weight, ``W_s = m_c g / 4`` (two air springs per bogie,
    a symmetric car: the static solve gives each exactly a quarter). When its top moves horizontally by ``d``
    relative to its bottom, the load's line of action tilts about an effective pivot at the distance ``L_p``
    (``secondary_pendulum_length_m``) like a hanging pendulum's, by the angle ``d / L_p``: the horizontal
    component of the carried load is then ``W_s d / L_p`` against the motion (small angles), i.e. a restoring
    stiffness ``W_s / L_p`` in both horizontal directions that a linear spring model does not carry (it keeps
    the vertical spring forces vertical whatever the relative displacement). It adds to the bellows' shear
    stiffness ``k2x``, ``k2y``, taken as load-independent springs (vehicles.toml); vertically it adds nothing.
    """
    return G_M_PER_S2 * e.car_body_mass_kg / 4.0 / e.secondary_pendulum_length_m


def car_springs(e: Car, offset: int = 0, *, secondary_pendulum: bool = True) -> list[Spring]:
    """The suspension elements of one car whose first DOF is ``offset``.

    secondary_pendulum : add the air springs' geometric stiffness (:func:`secondary_pendulum_stiffness_N_per_m`)
        to their longitudinal and lateral stiffness.
    """
    g = car_geometry(e)
    k1 = (e.k1x_N_per_m, e.k1y_N_per_m, e.k1z_N_per_m)
    c1 = (e.c1x_N_s_per_m, e.c1y_N_s_per_m, e.c1z_N_s_per_m)
    kp = secondary_pendulum_stiffness_N_per_m(e) if secondary_pendulum else 0.0
    k2 = (e.k2x_N_per_m + kp, e.k2y_N_per_m + kp, e.k2z_N_per_m)
    c2 = (e.c2x_N_s_per_m, e.c2y_N_s_per_m, e.c2z_N_s_per_m)
    b1, b2 = e.b1_m, e.b2_m
    body_cg = (0.0, 0.0, 0.0)
    springs = []
    for j, (bogie, bx) in enumerate(zip((BOGIE1, BOGIE2), g.bogie_x, strict=True)):
        bogie_cg = (bx, 0.0, g.bogie_z)
        for side in (1.0, -1.0):
            springs.append(Spring(offset + CARBODY, False, body_cg, offset + bogie, False, bogie_cg,
                                  (bx, side * b2, g.secondary_z), k2, c2))
        for w in (2 * j, 2 * j + 1):
            wx = g.wheelset_x[w]
            ws_cg = (wx, 0.0, g.wheelset_z)
            for side in (1.0, -1.0):
                springs.append(Spring(offset + bogie, False, bogie_cg, offset + WHEELSET_START[w], True, ws_cg,
                                      (wx, side * b1, g.primary_z), k1, c1))
    return springs


def _assemble(springs: list[Spring], n_dof: int) -> tuple[np.ndarray, np.ndarray]:
    K = np.zeros((n_dof, n_dof))
    C = np.zeros((n_dof, n_dof))
    for s in springs:
        B = _spring_B(s, n_dof)
        K += B.T @ (np.asarray(s.k)[:, None] * B)
        C += B.T @ (np.asarray(s.c)[:, None] * B)
    return K, C


def car_mass_diagonal(e: Car) -> np.ndarray:
    """Diagonal of the 38x38 car mass matrix (eq. 51-52)."""
    body = [e.car_body_mass_kg] * 3 + [e.car_body_roll_inertia_kg_m2, e.car_body_pitch_inertia_kg_m2,
                                          e.car_body_yaw_inertia_kg_m2]
    bogie = [e.bogie_mass_kg] * 3 + [e.bogie_roll_inertia_kg_m2, e.bogie_pitch_inertia_kg_m2,
                                        e.bogie_yaw_inertia_kg_m2]
    ws = [e.wheelset_mass_kg] * 3 + [e.wheelset_roll_inertia_kg_m2, e.wheelset_yaw_inertia_kg_m2]
    return np.array(body + bogie + bogie + ws * N_WHEELSETS, dtype=float)


def car_matrices(e: Car, *, secondary_pendulum: bool = True
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, C, K) of one car, each (38, 38), SI units; ``secondary_pendulum`` as in :func:`car_springs`."""
    K, C = _assemble(car_springs(e, secondary_pendulum=secondary_pendulum), DOF_PER_CAR)
    return np.diag(car_mass_diagonal(e)), C, K


@dataclass(frozen=True)
class TrainModel:
    """Matrices and DOF maps of a train of cars (block-diagonal cars plus couplers)."""

    vehicles: tuple[str, ...]         # the cars' library names
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    car_offsets: np.ndarray           # (n_cars,) first DOF of each car
    car_centre_x: np.ndarray          # (n_cars,) x of each car-body CG relative to the first axle (<= 0)
    wheelset_dofs: np.ndarray         # (n_wheelsets, 5) global DOF indices of x, y, z, roll, yaw
    wheelset_offset_x: np.ndarray     # (n_wheelsets,) each wheelset's distance behind the first axle (>= 0)
    wheelset_vehicle: np.ndarray      # (n_wheelsets,) car index
    static_wheel_load_N: np.ndarray   # (n_wheelsets,) static load of each wheel (left = right)
    cars: tuple[Car, ...] = ()        # the cars' parameters, in train order

    @property
    def n_dof(self) -> int:
        return self.M.shape[0]

    @property
    def n_wheelsets(self) -> int:
        return self.wheelset_dofs.shape[0]


def train_layout(cars: tuple[Car, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(car-centre x, wheelset x) relative to the first axle at x = 0 (the train runs towards +x)."""
    return _train_layout(tuple(cars))


def static_wheel_load_N(e: Car) -> float:
    """Static load of one wheel of a symmetric car (N): an eighth of the car's weight."""
    return e.static_wheel_load_N


def static_axle_loads_N(cars: tuple[Car, ...]) -> np.ndarray:
    """Static load of each axle of the train (N), in axle order."""
    return np.concatenate([np.full(N_WHEELSETS, 2.0 * c.static_wheel_load_N) for c in cars])


def build_train(cars: tuple[Car, ...] | list[Car], *, secondary_pendulum: bool = True) -> TrainModel:
    """Block-diagonal car matrices plus longitudinal couplers between adjacent car bodies;
    ``secondary_pendulum`` as in :func:`car_springs`."""
    entries = tuple(cars)
    vehicles = tuple(c.name for c in entries)
    n_cars = len(entries)
    n = DOF_PER_CAR * n_cars
    M = np.zeros((n, n))
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    for i, e in enumerate(entries):
        sl = slice(i * DOF_PER_CAR, (i + 1) * DOF_PER_CAR)
        Mi, Ci, Ki = car_matrices(e, secondary_pendulum=secondary_pendulum)
        M[sl, sl], C[sl, sl], K[sl, sl] = Mi, Ci, Ki
    centres, axles = train_layout(entries)
    couplers = []
    for i in range(n_cars - 1):
        a, b = entries[i], entries[i + 1]
        # the coupler plane lies halfway between the two car centres; it acts along x at car-body CG height
        x_joint = 0.5 * (centres[i] + centres[i + 1])
        k = 0.5 * (a.coupler_stiffness_N_per_m + b.coupler_stiffness_N_per_m)
        c = 0.5 * (a.coupler_damping_N_s_per_m + b.coupler_damping_N_s_per_m)
        couplers.append(Spring(i * DOF_PER_CAR, False, (centres[i], 0.0, 0.0), (i + 1) * DOF_PER_CAR, False,
                               (centres[i + 1], 0.0, 0.0), (x_joint, 0.0, 0.0), (k, 0.0, 0.0), (c, 0.0, 0.0)))
    Kc, Cc = _assemble(couplers, n)
    K += Kc
    C += Cc
    ws_dofs = np.array([[i * DOF_PER_CAR + WHEELSET_START[w] + j for j in range(WHEELSET_DOF)]
                        for i in range(n_cars) for w in range(N_WHEELSETS)])
    return TrainModel(
        vehicles=vehicles, M=M, C=C, K=K,
        car_offsets=np.arange(n_cars) * DOF_PER_CAR, car_centre_x=centres,
        wheelset_dofs=ws_dofs, wheelset_offset_x=-axles,
        wheelset_vehicle=np.repeat(np.arange(n_cars), N_WHEELSETS),
        static_wheel_load_N=np.concatenate([np.full(N_WHEELSETS, static_wheel_load_N(e)) for e in entries]),
        cars=entries,
    )


# ---------------------------------------------------------------------------------------------------------------
# Lateral bump stops of the secondary suspension (nonlinear: evaluated in the compiled force function)

# columns of BumpStops.prm
STOP_ON, STOP_CLEARANCE, STOP_DEFLECTION_REF, STOP_FORCE_REF, STOP_EXPONENT = range(5)
N_STOP_PRM = 5


@dataclass(frozen=True)
class BumpStops:
    """One lateral bump stop per bogie, between the car body and the bogie frame at the bogie centre in the
    secondary suspension plane.

    dofs, coef : (n_stops, 12) the relative lateral displacement car body - bogie at the stop is
    ``d = sum_j coef[s, j] u[dofs[s, j]]`` (m; the car body's y, roll and yaw and the bogie's y and roll, the
    rest zero); prm : (n_stops, N_STOP_PRM) per stop [on (1/0), clearance (m), reference deflection beyond the
    clearance (m), force at it (N), exponent]; vehicle, bogie : (n_stops,) car index and bogie (0 front, 1 rear).
    The stop's force on the car body is ``-F(d)`` laterally (and ``+F(d)`` on the bogie), see
    :func:`bump_stop_force`.
    """

    dofs: np.ndarray
    coef: np.ndarray
    prm: np.ndarray
    vehicle: np.ndarray
    bogie: np.ndarray

    @property
    def n_stops(self) -> int:
        return int(self.dofs.shape[0])


def bump_stop_law(e: Car) -> tuple[float, float, float, float]:
    """(clearance m, reference deflection m, reference force N, exponent) of the car's lateral bump stop.

    The library gives the clearance ``c`` and two points ``(x1, F1)``, ``(x2, F2)`` of the force against the
    total relative displacement; the law through them is the progressive power law
    ``F = F2 (delta / delta2)^n`` of the deflection ``delta = |d| - c`` (``delta_i = x_i - c``,
    ``n = ln(F2/F1) / ln(delta2/delta1)``). With ``n > 1`` the force and its slope vanish at first contact, so
    the law is C1 (Newton sees no jump in the stiffness); n = 2.86 for the Manchester benchmark table.
    """
    c = float(e.bump_stop_clearance_m)
    x = [float(v) for v in e.bump_stop_table_displacement_m]
    f = [float(v) for v in e.bump_stop_table_force_N]
    d1, d2 = x[0] - c, x[1] - c
    if len(x) != 2 or len(f) != 2 or not (0.0 < d1 < d2) or not (0.0 < f[0] < f[1]):
        raise ValueError(
            f"{e.name}: bump_stop_table_displacement_m = {x}, bump_stop_table_force_N = {f}, clearance {c}: "
            "need two points beyond the clearance with increasing displacement and force")
    n = math.log(f[1] / f[0]) / math.log(d2 / d1)
    if n <= 1.0:
        raise ValueError(f"{e.name}: the bump-stop table gives the exponent {n:.3g}; a C1 "
                                           "progressive law needs > 1")
    return c, d2, f[1], n


def bump_stop_force(d: float, prm: np.ndarray) -> tuple[float, float]:
    """(F, dF/dd) of one stop at the relative lateral displacement d (m); the reference implementation of the
    compiled ``tbcstudy.core.integrate.stops`` kernel (same law, :func:`bump_stop_law`)."""
    if prm[STOP_ON] == 0.0:
        return 0.0, 0.0
    delta = abs(d) - prm[STOP_CLEARANCE]
    if delta <= 0.0:
        return 0.0, 0.0
    n = prm[STOP_EXPONENT]
    s = delta / prm[STOP_DEFLECTION_REF]
    force = prm[STOP_FORCE_REF] * s ** n
    return math.copysign(force, d), n * force / delta


def bump_stops(train: TrainModel, *, enabled: bool = True) -> BumpStops:
    """The train's lateral bump stops (one per bogie, :class:`BumpStops`); ``enabled = False`` keeps their
    geometry (the relative displacement is still recorded) with no force."""
    dofs, coef, prm, car, bog = [], [], [], [], []
    for i, e in enumerate(train.cars):
        g = car_geometry(e)
        off = int(train.car_offsets[i])
        law = bump_stop_law(e)
        for j, (bogie, bx) in enumerate(zip((BOGIE1, BOGIE2), g.bogie_x, strict=True)):
            s = Spring(off + CARBODY, False, (0.0, 0.0, 0.0), off + bogie, False, (bx, 0.0, g.bogie_z),
                       (bx, 0.0, g.secondary_z), (0.0, 1.0, 0.0), (0.0, 0.0, 0.0))
            row = _spring_B(s, train.n_dof)[1]
            idx = np.concatenate([off + CARBODY + np.arange(BODY_DOF), off + bogie + np.arange(BODY_DOF)])
            dofs.append(idx)
            coef.append(row[idx])
            prm.append([1.0 if enabled else 0.0, *law])
            car.append(i)
            bog.append(j)
    return BumpStops(np.asarray(dofs, dtype=np.int64), np.asarray(coef, dtype=float), np.asarray(prm, dtype=float),
                     np.asarray(car, dtype=np.int64), np.asarray(bog, dtype=np.int64))


def gravity_load(train: TrainModel) -> np.ndarray:
    """Nodal gravity forces (N), shape (n_dof,): -m g on every z DOF."""
    f = np.zeros(train.n_dof)
    for off in train.car_offsets:
        for start in (CARBODY, BOGIE1, BOGIE2, *WHEELSET_START):
            f[off + start + 2] = -train.M[off + start, off + start] * G_M_PER_S2
    return f


def static_wheel_loads_held(train: TrainModel) -> tuple[np.ndarray, np.ndarray]:
    """Static gravity solve with every wheelset DOF held.

    Returns ``(left, right)`` wheel loads (N, positive = the rail pushes up), each (n_wheelsets,): the held
    wheelsets' reactions (vertical force and roll moment split over the two contact points at +/- b0) plus
    the wheelset's own weight.
    """
    held = np.zeros(train.n_dof, dtype=bool)
    held[train.wheelset_dofs.ravel()] = True
    free = ~held
    f = gravity_load(train)
    u = np.zeros(train.n_dof)
    u[free] = np.linalg.solve(train.K[np.ix_(free, free)], f[free])
    # reaction r on the held DOFs: K u = f + r  ->  r = K u - f
    r = train.K @ u - f
    left = np.empty(train.n_wheelsets)
    right = np.empty(train.n_wheelsets)
    for w, dofs in enumerate(train.wheelset_dofs):
        b0 = train.cars[train.wheelset_vehicle[w]].half_contact_distance_b0_m
        fz, mroll = r[dofs[2]], r[dofs[3]]
        # a left wheel force P_L at y = +b0 gives roll moment +b0 P_L
        left[w] = 0.5 * (fz + mroll / b0)
        right[w] = 0.5 * (fz - mroll / b0)
    return left, right


# ---------------------------------------------------------------------------------------------------------------
# Modes with the wheelsets held, each named after its dominant motion.

_MOTION_NAMES = {"x": "longitudinal", "y": "lateral", "z": "bounce", "roll": "roll", "pitch": "pitch",
                 "yaw": "yaw"}


def _describe_mode(shape: np.ndarray, mass_diag: np.ndarray) -> str:
    """Name a mode of one car with held wheelsets (18 free DOFs: body, bogie 1, bogie 2) by kinetic energy."""
    energy = mass_diag * shape ** 2
    energy = energy / energy.sum()
    per_body = energy.reshape(3, 6)
    body_share = per_body.sum(axis=1)
    if body_share[0] >= 0.5:
        comp = per_body[0] / per_body[0].sum()
        order = np.argsort(comp)[::-1]
        main = DOF_NAMES_BODY[order[0]]
        second = DOF_NAMES_BODY[order[1]]
        if {main, second} == {"y", "roll"} and comp[order[1]] > 0.1:
            # lateral and roll couple through h1: sway about a low or a high centre
            y, roll = shape[1], shape[3]
            return "car-body lower sway (lateral-roll)" if y * roll < 0 else "car-body upper sway (roll-lateral)"
        name = f"car-body {_MOTION_NAMES[main]}"
        if comp[order[1]] > 0.2:
            name += f"-{_MOTION_NAMES[second]}"
        return name
    bogie_energy = per_body[1] + per_body[2]
    main = int(np.argmax(bogie_energy))
    s1, s2 = shape[6 + main], shape[12 + main]
    phase = "in phase" if s1 * s2 > 0 else "anti-phase"
    if min(per_body[1, main], per_body[2, main]) < 0.1 * max(per_body[1, main], per_body[2, main]):
        phase = "front" if per_body[1, main] > per_body[2, main] else "rear"
    return f"bogie {_MOTION_NAMES[DOF_NAMES_BODY[main]]} ({phase})"


def car_modes(e: Car, *, secondary_pendulum: bool = True) -> tuple[np.ndarray, list[str]]:
    """Natural frequencies (Hz, ascending) and names of one car's modes with its wheelsets held (bump stops
    open: a mode is a small motion about the static state)."""
    from scipy.linalg import eigh

    M, _, K = car_matrices(e, secondary_pendulum=secondary_pendulum)
    free = np.arange(18)
    w2, shapes = eigh(K[np.ix_(free, free)], M[np.ix_(free, free)])
    freq = np.sqrt(np.clip(w2, 0.0, None)) / (2.0 * np.pi)
    mass_diag = np.diag(M)[free]
    return freq, [_describe_mode(shapes[:, i], mass_diag) for i in range(len(freq))]
