"""WHAT is simulated: the typed model objects the builders take (DESIGN.md "core/model/", house style 1 and 14).

Each part is a frozen dataclass in SI units with the unit in the field name, checked at construction (a
``ValueError`` naming the field, the value and what is allowed). :func:`tbcstudy.core.model.build.build_model`
reads the parameter library once into these parts and resolves every scenario default (pier height, approach
length, girder overrides), so a builder never looks an entry up and never sees the scenario:

* :class:`Car`, :class:`LoadModel` -> :class:`Train` (vehicles or axle loads, speed) -> ``core.vehicle``;
* :class:`Girder`, :class:`Pier`, :class:`Bearing` -> :class:`Bridge`; :class:`TrackProperties`, :class:`Rail`
  -> :class:`Track`; both -> :class:`TrackBridge` -> ``core.structure``;
* :class:`Contact` (the wheel-rail profile and the contact model's name), :class:`Outputs` (the standard's
  limits and the LWRRD thresholds);
* the excitations (``core.excitation``: the irregularity and the ground-motion family) and the solver settings
  (``SolverSpec`` of the scenario file) complete :class:`Model`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar

import numpy as np

from tbcstudy.core.constants import G_M_PER_S2
from tbcstudy.core.contact.registry import MODEL_NAMES

__all__ = ["Car", "LoadModel", "Train", "Girder", "Pier", "Bearing", "Bridge", "TrackProperties", "Rail",
           "Track", "TrackBridge", "Contact", "Outputs", "Model", "train_layout"]


def _finite(x: Any) -> bool:
    if isinstance(x, bool):
        return True
    if isinstance(x, int | float):
        return math.isfinite(x)
    if isinstance(x, tuple):
        return all(_finite(v) for v in x)
    return True


class _Part:
    """Checks of a library part: every number finite, the ``POSITIVE`` fields > 0, the ``NON_NEGATIVE`` >= 0."""

    POSITIVE: ClassVar[tuple[str, ...]] = ()
    NON_NEGATIVE: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self):
        cls = type(self).__name__
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, list):
                object.__setattr__(self, f.name, v := tuple(v))
            if not _finite(v):
                raise ValueError(f"{cls}.{f.name} = {v!r}: allowed: a finite number")
        for name in self.POSITIVE:
            v = getattr(self, name)
            if v is not None and not v > 0.0:
                raise ValueError(f"{cls}.{name} = {v!r}: allowed: > 0")
        for name in self.NON_NEGATIVE:
            v = getattr(self, name)
            if v is not None and not v >= 0.0:
                raise ValueError(f"{cls}.{name} = {v!r}: allowed: >= 0")

    @classmethod
    def from_values(cls, name: str, values: dict[str, Any]):
        """The part from a library entry's values (``name`` the entry); a missing required value or an unknown
        one is a ValueError naming it."""
        known = {f.name for f in fields(cls)} - {"name"}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ValueError(f"{cls.__name__} {name!r}: unknown parameters {unknown}; allowed: {sorted(known)}")
        try:
            return cls(name=name, **values)
        except TypeError as exc:
            raise ValueError(f"{cls.__name__} {name!r}: {exc}") from None


# ---------------------------------------------------------------------------------------------------------------
# Train


@dataclass(frozen=True)
class Car(_Part):
    """One 38-DOF car (tbcstudy/params/vehicles.toml): masses, suspension per side, geometry (see
    ``core.vehicle`` for the axes and the lever arms h1, h2, h3, b1, b2, Lc, Lt)."""

    name: str
    car_body_mass_kg: float
    car_body_roll_inertia_kg_m2: float
    car_body_pitch_inertia_kg_m2: float
    car_body_yaw_inertia_kg_m2: float
    bogie_mass_kg: float
    bogie_roll_inertia_kg_m2: float
    bogie_pitch_inertia_kg_m2: float
    bogie_yaw_inertia_kg_m2: float
    wheelset_mass_kg: float
    wheelset_roll_inertia_kg_m2: float
    wheelset_yaw_inertia_kg_m2: float
    k1x_N_per_m: float
    k1y_N_per_m: float
    k1z_N_per_m: float
    c1x_N_s_per_m: float
    c1y_N_s_per_m: float
    c1z_N_s_per_m: float
    k2x_N_per_m: float
    k2y_N_per_m: float
    k2z_N_per_m: float
    c2x_N_s_per_m: float
    c2y_N_s_per_m: float
    c2z_N_s_per_m: float
    h1_m: float
    h2_m: float
    h3_m: float
    b1_m: float
    b2_m: float
    half_contact_distance_b0_m: float
    Lc_m: float
    Lt_m: float
    wheel_radius_m: float
    car_length_m: float
    coupler_stiffness_N_per_m: float
    coupler_damping_N_s_per_m: float
    bump_stop_clearance_m: float
    bump_stop_table_displacement_m: tuple
    bump_stop_table_force_N: tuple
    secondary_pendulum_length_m: float

    POSITIVE: ClassVar[tuple[str, ...]] = (
        "car_body_mass_kg", "car_body_roll_inertia_kg_m2", "car_body_pitch_inertia_kg_m2",
        "car_body_yaw_inertia_kg_m2", "bogie_mass_kg", "bogie_roll_inertia_kg_m2", "bogie_pitch_inertia_kg_m2",
        "bogie_yaw_inertia_kg_m2", "wheelset_mass_kg", "wheelset_roll_inertia_kg_m2",
        "wheelset_yaw_inertia_kg_m2", "b1_m", "b2_m", "half_contact_distance_b0_m", "Lc_m", "Lt_m",
        "wheel_radius_m", "car_length_m", "secondary_pendulum_length_m")
    NON_NEGATIVE: ClassVar[tuple[str, ...]] = (
        "k1x_N_per_m", "k1y_N_per_m", "k1z_N_per_m", "c1x_N_s_per_m", "c1y_N_s_per_m", "c1z_N_s_per_m",
        "k2x_N_per_m", "k2y_N_per_m", "k2z_N_per_m", "c2x_N_s_per_m", "c2y_N_s_per_m", "c2z_N_s_per_m",
        "coupler_stiffness_N_per_m", "coupler_damping_N_s_per_m", "bump_stop_clearance_m")

    @property
    def wheelset_x_m(self) -> tuple[float, float, float, float]:
        """The four wheelset centres relative to the car-body centre (m), leading first."""
        lc, lt = self.Lc_m, self.Lt_m
        return (lc + lt, lc - lt, -lc + lt, -lc - lt)

    @property
    def static_wheel_load_N(self) -> float:
        """Static load of one wheel of this (symmetric) car: an eighth of its weight (N)."""
        return G_M_PER_S2 * (self.car_body_mass_kg / 8.0 + self.bogie_mass_kg / 4.0 + self.wheelset_mass_kg / 2.0)


def train_layout(cars: tuple[Car, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(car-centre x, wheelset x) relative to the first axle at x = 0 (the train runs towards +x); adjacent
    car centres are the mean of the two car lengths apart."""
    centres = [0.0]
    for a, b in zip(cars, cars[1:], strict=False):
        centres.append(centres[-1] - 0.5 * (a.car_length_m + b.car_length_m))
    centres = np.asarray(centres)
    axles = np.concatenate([c + np.asarray(car.wheelset_x_m) for c, car in zip(centres, cars, strict=True)])
    shift = axles[0]
    return centres - shift, axles - shift


@dataclass(frozen=True)
class LoadModel(_Part):
    """An EN 1991-2 HSLM-A train (tbcstudy/params/hslm.toml)."""

    name: str
    n_coaches: int
    coach_length_m: float
    bogie_axle_spacing_m: float
    axle_load_kN: float
    power_car_axles_m: tuple
    power_car_to_end_coach_m: float
    end_coach_bogie_axle_spacing_m: float

    POSITIVE: ClassVar[tuple[str, ...]] = ("n_coaches", "coach_length_m", "bogie_axle_spacing_m", "axle_load_kN",
                                           "end_coach_bogie_axle_spacing_m")

    def axle_layout(self) -> tuple[np.ndarray, np.ndarray]:
        """Axle offsets behind the first axle (m) and axle loads (N): power car, end coach, N + 1 articulated
        bogies at spacing D with axle spacing d, end coach, power car, mirror-symmetric."""
        N, D, d, P = int(self.n_coaches), self.coach_length_m, self.bogie_axle_spacing_m, self.axle_load_kN * 1e3
        pc = np.asarray(self.power_car_axles_m, dtype=float)
        first_end = pc[-1] + self.power_car_to_end_coach_m
        de = self.end_coach_bogie_axle_spacing_m
        end_bogie = np.array([first_end, first_end + de])
        centre0 = first_end + de / 2.0
        centres = centre0 + D * np.arange(1, N + 2)
        art = np.column_stack([centres - d / 2.0, centres + d / 2.0]).ravel()
        front = np.concatenate([pc, end_bogie, art])
        rear_centre = centres[-1] + D          # the rear end coach's bogie, D behind the last articulated bogie
        rear_end = np.array([rear_centre - de / 2.0, rear_centre + de / 2.0])
        rear_pc = rear_end[-1] + self.power_car_to_end_coach_m + (pc - pc[0])
        x = np.concatenate([front, rear_end, rear_pc])
        return x - x[0], np.full(x.shape, P)


@dataclass(frozen=True)
class Train:
    """The train as simulated: ``model`` "multibody" (the ``cars``) or "moving_loads" (axle forces only).

    axle_offsets_m : each axle's distance behind the first axle (m, first 0); axle_loads_N : the static (or
    given) load of each axle (N, downward); speed_m_per_s : constant forward speed (0: the train stands).
    """

    model: str
    cars: tuple[Car, ...]
    speed_m_per_s: float
    axle_offsets_m: tuple[float, ...]
    axle_loads_N: tuple[float, ...]
    secondary_pendulum: bool = True
    bump_stops: bool = True

    MODELS: ClassVar[tuple[str, ...]] = ("multibody", "moving_loads")

    def __post_init__(self):
        if self.model not in self.MODELS:
            raise ValueError(f"Train.model = {self.model!r}: allowed: {', '.join(self.MODELS)}")
        if self.model == "multibody" and not self.cars:
            raise ValueError("Train.cars = (): allowed: at least one car for the multibody model")
        if not (math.isfinite(self.speed_m_per_s) and self.speed_m_per_s >= 0.0):
            raise ValueError(f"Train.speed_m_per_s = {self.speed_m_per_s!r}: allowed: >= 0")
        if len(self.axle_offsets_m) != len(self.axle_loads_N) or not self.axle_offsets_m:
            raise ValueError(f"Train.axle_offsets_m ({len(self.axle_offsets_m)}) and axle_loads_N "
                             f"({len(self.axle_loads_N)}): allowed: one load per axle, at least one axle")
        if self.axle_offsets_m[0] != 0.0:
            raise ValueError(f"Train.axle_offsets_m[0] = {self.axle_offsets_m[0]!r}: allowed: 0.0 (first axle)")

    @property
    def vehicles(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.cars)

    @property
    def length_m(self) -> float:
        """Distance from the first to the last axle (m)."""
        return float(self.axle_offsets_m[-1])


# ---------------------------------------------------------------------------------------------------------------
# Bridge and track


@dataclass(frozen=True)
class Girder(_Part):
    """A simply supported girder's section (tbcstudy/params/bridge.toml), the scenario's overrides applied."""

    name: str
    E_Pa: float
    poisson_ratio: float
    area_m2: float
    I_vertical_m4: float
    I_lateral_m4: float
    torsion_J_m4: float
    mass_per_m_kg_per_m: float
    centroid_to_deck_m: float
    centroid_to_bearing_m: float
    bearing_half_spacing_m: float
    mass_polar_inertia_kg_m2_per_m: float | None = None
    # reference values of the library entry (kept for the record, not used by the model)
    span_length_m: float | None = None
    element_length_m: float | None = None
    damping_ratio: float | None = None
    f1_vertical_reference_hz: float | None = None
    frequencies_reference_hz: tuple | None = None

    POSITIVE: ClassVar[tuple[str, ...]] = ("E_Pa", "area_m2", "I_vertical_m4", "I_lateral_m4", "torsion_J_m4",
                                           "mass_per_m_kg_per_m", "mass_polar_inertia_kg_m2_per_m")

    @property
    def polar_inertia_kg_m2_per_m(self) -> float:
        """The library's value, or the section's (I_vertical + I_lateral) / A times the mass per metre."""
        if self.mass_polar_inertia_kg_m2_per_m is not None:
            return self.mass_polar_inertia_kg_m2_per_m
        return self.mass_per_m_kg_per_m * (self.I_vertical_m4 + self.I_lateral_m4) / self.area_m2


@dataclass(frozen=True)
class Pier(_Part):
    name: str
    E_Pa: float
    poisson_ratio: float
    I_transverse_m4: float
    I_longitudinal_m4: float
    area_m2: float
    torsion_J_m4: float
    mass_per_m_kg_per_m: float
    n_elements: int
    height_m: float

    POSITIVE: ClassVar[tuple[str, ...]] = ("E_Pa", "I_transverse_m4", "I_longitudinal_m4", "area_m2",
                                           "torsion_J_m4", "mass_per_m_kg_per_m", "n_elements", "height_m")


@dataclass(frozen=True)
class Bearing(_Part):
    """Elastic bearings (springs per bearing) or, with ``relative_stiffness`` given, "rigid" penalty supports
    (at the girder axis with ``at_girder_axis``)."""

    name: str
    k_vertical_N_per_m: float | None = None
    k_lateral_N_per_m: float | None = None
    k_longitudinal_fixed_N_per_m: float | None = None
    k_longitudinal_movable_N_per_m: float = 0.0
    relative_stiffness: float | None = None
    at_girder_axis: bool = False

    NON_NEGATIVE: ClassVar[tuple[str, ...]] = ("k_vertical_N_per_m", "k_lateral_N_per_m",
                                               "k_longitudinal_fixed_N_per_m", "k_longitudinal_movable_N_per_m")
    POSITIVE: ClassVar[tuple[str, ...]] = ("relative_stiffness",)

    def __post_init__(self):
        super().__post_init__()
        if self.relative_stiffness is None and None in (self.k_vertical_N_per_m, self.k_lateral_N_per_m,
                                                        self.k_longitudinal_fixed_N_per_m):
            raise ValueError(f"Bearing {self.name!r}: allowed: either relative_stiffness (rigid supports) or "
                             "k_vertical_N_per_m, k_lateral_N_per_m and k_longitudinal_fixed_N_per_m")

    @property
    def rigid(self) -> bool:
        return self.relative_stiffness is not None


@dataclass(frozen=True)
class Bridge:
    """The bridge as simulated: ``spans`` equal simply supported girders on piers (or rigid supports)."""

    spans: int
    span_length_m: float
    girder: Girder
    pier: Pier
    bearing: Bearing
    pier_height_m: float
    rigid_piers: bool = False
    damping_ratio: float = 0.05
    rayleigh_upper_hz: float = 30.0
    element_length_m: float = 3.2

    def __post_init__(self):
        for name in ("spans", "span_length_m", "pier_height_m", "rayleigh_upper_hz", "element_length_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"Bridge.{name} = {v!r}: allowed: > 0")
        if not (0.0 <= self.damping_ratio < 1.0):
            raise ValueError(f"Bridge.damping_ratio = {self.damping_ratio!r}: allowed: 0 <= zeta < 1")
        if self.element_length_m > self.span_length_m:
            raise ValueError(f"Bridge.element_length_m = {self.element_length_m!r}: allowed: at most the span "
                             f"length {self.span_length_m} m")

    @property
    def length_m(self) -> float:
        return self.spans * self.span_length_m


@dataclass(frozen=True)
class TrackProperties(_Part):
    """A ballastless slab track (tbcstudy/params/track.toml), with the starting poles of its local dynamics."""

    name: str
    gauge_m: float
    fastener_spacing_m: float
    fastener_k_vertical_N_per_m: float
    fastener_k_lateral_N_per_m: float
    fastener_c_vertical_N_s_per_m: float
    fastener_c_lateral_N_s_per_m: float
    fastener_k_longitudinal_N_per_m: float
    fastener_k_roll_N_m_per_rad: float
    fastener_height_m: float
    rail_head_above_axis_m: float
    slab_mass_per_m_kg_per_m: float
    slab_I_vertical_m4: float
    slab_I_lateral_m4: float
    slab_E_Pa: float
    slab_poisson_ratio: float
    slab_width_m: float
    slab_thickness_m: float
    mortar_k_vertical_N_per_m2: float
    mortar_k_lateral_N_per_m2: float
    mortar_k_longitudinal_N_per_m2: float
    approach_k_longitudinal_N_per_m2: float
    sliding_layer_k_longitudinal_N_per_m2: float
    shear_key_k_longitudinal_N_per_m: float
    mortar_c_vertical_N_s_per_m2: float
    mortar_c_lateral_N_s_per_m2: float
    track_height_m: float
    local_half_window_m: float
    local_lateral_frequencies_hz: tuple
    local_lateral_damping: tuple
    local_vertical_frequencies_hz: tuple
    local_vertical_damping: tuple

    POSITIVE: ClassVar[tuple[str, ...]] = ("gauge_m", "fastener_spacing_m", "slab_width_m", "slab_thickness_m",
                                           "slab_E_Pa", "local_half_window_m")

    @property
    def local_poles(self) -> dict:
        """The starting poles of the local track model: {direction: (f_hz, zeta)}."""
        return {d: (getattr(self, f"local_{d}_frequencies_hz"), getattr(self, f"local_{d}_damping"))
                for d in ("lateral", "vertical")}


@dataclass(frozen=True)
class Rail(_Part):
    name: str
    E_Pa: float
    poisson_ratio: float
    G_Pa: float
    mass_per_m_kg_per_m: float
    I_vertical_m4: float
    I_lateral_m4: float
    area_m2: float
    torsion_J_m4: float

    POSITIVE: ClassVar[tuple[str, ...]] = ("E_Pa", "G_Pa", "mass_per_m_kg_per_m", "I_vertical_m4", "I_lateral_m4",
                                           "area_m2", "torsion_J_m4")


@dataclass(frozen=True)
class Track:
    """The track as simulated: its properties, the rail, the fastener spacing and the approach length (m)
    modelled in front of the bridge (and behind it); ``local_dynamics``: the rail's local dynamics under each
    wheel (``core.structure.local_track``)."""

    properties: TrackProperties
    rail: Rail
    fastener_spacing_m: float
    approach_length_m: float
    local_dynamics: bool = True

    def __post_init__(self):
        if not (math.isfinite(self.fastener_spacing_m) and self.fastener_spacing_m > 0.0):
            raise ValueError(f"Track.fastener_spacing_m = {self.fastener_spacing_m!r}: allowed: > 0")
        if not (math.isfinite(self.approach_length_m) and self.approach_length_m >= 0.0):
            raise ValueError(f"Track.approach_length_m = {self.approach_length_m!r}: allowed: >= 0")

    @property
    def name(self) -> str:
        return self.properties.name


@dataclass(frozen=True)
class TrackBridge:
    """What the structure builder needs: the bridge, the track (None: wheels and loads act on the girder) and
    the gauge of the two running lines (the track's, or the library's slab-track gauge without a track)."""

    bridge: Bridge
    track: Track | None
    gauge_m: float

    @property
    def with_track(self) -> bool:
        return self.track is not None


# ---------------------------------------------------------------------------------------------------------------
# Contact, outputs, the whole model


@dataclass(frozen=True)
class Contact:
    """The wheel-rail contact: ``model`` a name of ``core.contact.registry`` ("detailed", "tight", ...) and the
    profile (a ``core.contact.geometry.ContactProfile`` with the scenario's friction and the train's wheel
    radius)."""

    model: str
    profile: Any

    MODELS: ClassVar[Sequence[str]] = MODEL_NAMES

    def __post_init__(self):
        if self.model not in self.MODELS:
            raise ValueError(f"Contact.model = {self.model!r}: allowed: {', '.join(self.MODELS)}")


@dataclass(frozen=True)
class Outputs:
    """What the derailment indices are judged against: the standard's limits (tbcstudy/params/standards.toml)
    and the LWRRD thresholds (m) of the scenario."""

    standard: str
    qp_limit: float
    offload_limit: float
    lwrrd_limit_m: float
    lwrrd_threshold_m: float
    lwrrd_reduced_threshold_m: float

    def __post_init__(self):
        for name in ("qp_limit", "offload_limit", "lwrrd_limit_m", "lwrrd_threshold_m", "lwrrd_reduced_threshold_m"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"Outputs.{name} = {v!r}: allowed: > 0")
        if self.lwrrd_reduced_threshold_m > self.lwrrd_threshold_m:
            raise ValueError(f"Outputs.lwrrd_reduced_threshold_m = {self.lwrrd_reduced_threshold_m!r}: allowed: at "
                             f"most lwrrd_threshold_m ({self.lwrrd_threshold_m})")

    def limits(self) -> dict[str, float]:
        return {"qp_limit": self.qp_limit, "offload_limit": self.offload_limit, "lwrrd_limit_m": self.lwrrd_limit_m}


@dataclass(frozen=True)
class Model:
    """One run, typed: every part a builder takes, read from the library once (``build_model``).

    solver : the scenario's ``SolverSpec`` (validated at construction); irregularity : a
    ``core.excitation.irregularity.Irregularity``; excitation : one of the ground-motion family of
    ``core.excitation.ground_motion`` (``EXCITATIONS``); duration_s : the simulated time; source : the scenario
    file (for error messages).
    """

    train: Train
    structure: TrackBridge
    contact: Contact
    irregularity: Any
    excitation: Any
    solver: Any
    outputs: Outputs
    duration_s: float
    source: str = "<model>"

    @property
    def bridge(self) -> Bridge:
        return self.structure.bridge

    @property
    def track(self) -> Track | None:
        return self.structure.track

    @property
    def dt_s(self) -> float:
        return float(self.solver.dt_s)

    def n_steps(self) -> int:
        return int(math.ceil(self.duration_s / self.solver.dt_s - 1e-9))

    def time_axis(self) -> np.ndarray:
        return np.arange(self.n_steps() + 1) * self.solver.dt_s

    def ground_motion(self, t=None):
        """The ground motion (``GroundMotion``) on ``t`` (default the run's time axis)."""
        return self.excitation.motion(self.time_axis() if t is None else np.asarray(t, dtype=float))
