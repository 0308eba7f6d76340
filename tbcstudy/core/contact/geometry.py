"""Wheel-rail contact geometry: the simplified LMA profile (seed Fig. 6d) against a knife-edge rail.

Conventions (whole package): x forward, y to the left, z up. Wheel ``side`` s = +1 is the left wheel at
y = +b0, s = -1 the right wheel at y = -b0. Wheelset DOFs (y, z, phi, psi): lateral, vertical (m), roll about
+x (rad, positive lifts the left wheel) and yaw about +z (rad). Rail inputs under a wheel are the rail's
lateral/vertical displacement *plus* the irregularity there (the "rail + irregularity" point).

The knife-edge rail is a point P_r. In the wheelset frame (axle axis after roll and yaw, seed eq. 11
direction cosines l_y = cos(phi) cos(psi), l_z = sin(phi)) the vector d = P_r - C_w from the wheelset
centre has the axle component eta and the wheel-vertical component zeta::

    dy = s b0 + y_rail - y,      dz = z_rail - r0 - z
    eta  = cos(phi) cos(psi) dy + sin(phi) dz
    zeta = -sin(phi) dy + cos(phi) dz
    u    = b0 - s eta            # lateral offset of the rail from the nominal contact point, towards the flange
    D_rw = u - C_wr              # LWRRD before clipping (seed eq. 45-46); LWRRD = max(D_rw, 0) (eq. 47)
    dZ   = zeta + r0 + h(u)      # normal compression (seed eq. 13), POSITIVE = COMPRESSION, <= 0 detached

``h(u)`` is the rise of the wheel radius at the contact (profile below). To first order in the rotations this
is the seed's eq. 13, dZ = h(D) - z + z_rail - s b0 phi, with zones by D_rw as in eq. 13-14, and
D_rw = s (y - y_rail + r0 phi) - C_wr: eq. 45-46 evaluated at the contact point, which a roll phi moves by r0 phi
relative to the wheelset centre (the cos(phi) cos(psi) factors of eq. 45-46 are the exact projection above).
The LWRRD is thus the geometric position of the rail on the profile. dZ is the overlap along the wheel-vertical
axis; Hertz acts on the normal approach dn = dZ cos(delta) (tests/contact/reference_normal.py).

Profile h(u) (C1: height and contact angle continuous everywhere; curvature jumps between zones)::

    tread      D_rw <= 0                         h = tan(delta0) u,   contact angle delta0
    arc 1      0 < D_rw <= L1                    concave flange root, radius R1, angle delta0 -> theta
    flank      L1 < D_rw <= L1 + Lf              straight flank at the flange angle theta
    arc 2      L1 + Lf < D_rw <= crest           convex flank/tip, radius R2, angle theta -> 0 (climbing)
    beyond     D_rw > crest = L1 + Lf + L2       the wheel has left the rail head: no contact (derailed)

with L1 = R1 (sin theta - sin delta0) and L2 = R2 sin theta (the seed's Fig. 6d is Lf = 0). On an arc the
contact angle alpha follows sin(alpha) = sin(alpha_start) + kappa (u - u_start) with kappa = +1/R1 (root) or
-1/R2 (tip), so h' = tan(alpha), h'' = kappa / cos^3(alpha), and c = cos(alpha) has c' = -kappa tan(alpha),
c'' = -kappa^2 / cos^3(alpha). The contact angle delta = atan(h'(u)) >= 0 on both wheels; the contact normal on
the wheel points up and towards the track centre.

Hertz zones (tread, root arc, flank, tip arc) have their own Hertz constant and contact ellipse (hertz.py,
:meth:`ContactProfile.zone_hertz_constants`); within +- ``hertz_blend_half_width_m`` of a zone boundary the
neighbours' values are blended linearly in u (:func:`zone_blend`), so the force stays continuous where the
curvature jumps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from tbcstudy.core import params
from tbcstudy.core.contact.hertz import hertz_constant, hertz_G

ZONE_TREAD, ZONE_ARC1, ZONE_ARC2, ZONE_TOP, ZONE_FLANK = 0, 1, 2, 3, 4
# the order of the per-zone Hertz constants and creep factors (zone_hertz_constants, kernel parameter blocks)
HERTZ_ZONES = (ZONE_TREAD, ZONE_ARC1, ZONE_FLANK, ZONE_ARC2)


@dataclass(frozen=True)
class ContactProfile:
    """The wheel profile and contact materials for one wheel type, SI units (unit in the field name).

    Build it from the library with :meth:`from_library`; the flange radii follow from the lateral extents
    of the arcs, ``L1 = R1 (sin theta - sin delta0)`` and ``L2 = R2 sin theta``; ``flange_flank_extent_m`` is
    the straight flank at theta between them.
    """

    wheel_radius_m: float = 0.46
    half_contact_distance_b0_m: float = 0.7465
    flange_clearance_m: float = 0.009
    tread_slope: float = 0.05
    flange_angle_rad: float = math.radians(70.0)
    flange_root_extent_m: float = 0.014293
    flange_tip_extent_m: float = 0.014426
    hertz_G_m_per_N2_3: float = float(hertz_G(0.46))
    friction: float = 0.3
    E_Pa: float = 2.06e11
    nu: float = 0.3
    wheel_transverse_radius_m: float = 0.5
    rail_transverse_radius_m: float = 0.3
    min_creep_speed_m_per_s: float = 1.0
    flange_flank_extent_m: float = 0.002147
    rail_gauge_corner_radius_m: float = 0.013
    hertz_blend_half_width_m: float = 0.0005

    def __post_init__(self):
        checks = {
            "wheel_radius_m": (self.wheel_radius_m, 0.2, 0.8),
            "half_contact_distance_b0_m": (self.half_contact_distance_b0_m, 0.4, 1.0),
            "flange_clearance_m": (self.flange_clearance_m, 0.0, 0.05),
            "tread_slope": (self.tread_slope, 0.0, 0.5),
            "flange_angle_rad": (self.flange_angle_rad, math.atan(self.tread_slope) + 1e-3, math.radians(85.0)),
            "flange_root_extent_m": (self.flange_root_extent_m, 1e-4, 0.05),
            "flange_tip_extent_m": (self.flange_tip_extent_m, 1e-4, 0.05),
            "flange_flank_extent_m": (self.flange_flank_extent_m, 0.0, 0.05),
            "hertz_G_m_per_N2_3": (self.hertz_G_m_per_N2_3, 1e-9, 1e-6),
            "friction": (self.friction, 1e-6, 1.0),
            "E_Pa": (self.E_Pa, 1e9, 1e12),
            "nu": (self.nu, 0.0, 0.5),
            "wheel_transverse_radius_m": (self.wheel_transverse_radius_m, 1e-3, 1e3),
            "rail_transverse_radius_m": (self.rail_transverse_radius_m, 1e-3, 1e3),
            "rail_gauge_corner_radius_m": (self.rail_gauge_corner_radius_m, 1e-3, 0.1),
            "min_creep_speed_m_per_s": (self.min_creep_speed_m_per_s, 1e-6, 100.0),
        }
        for name, (val, lo, hi) in checks.items():
            if not (isinstance(val, (int, float)) and lo <= val <= hi):
                raise ValueError(f"ContactProfile.{name} = {val!r}; allowed range [{lo:.6g}, {hi:.6g}]")
        # the blend bands must fit inside the zones they join
        spans = [self.flange_clearance_m, self.flange_root_extent_m, self.flange_tip_extent_m]
        if self.flange_flank_extent_m > 0.0:
            spans.append(self.flange_flank_extent_m)
        w_max = 0.5 * min(spans)
        w = self.hertz_blend_half_width_m
        if not (isinstance(w, (int, float)) and 0.0 <= w <= w_max):
            raise ValueError(f"ContactProfile.hertz_blend_half_width_m = {w!r}; allowed range [0, {w_max:.6g}] "
                             "(half the shortest of C_wr, L1, Lf, L2)")
        if self.flange_radius_R1_m <= self.rail_gauge_corner_radius_m:
            raise ValueError(f"ContactProfile: flange root radius R1 = {self.flange_radius_R1_m:.6g} m must exceed "
                             f"the rail gauge-corner radius {self.rail_gauge_corner_radius_m:.6g} m (a conformal "
                             "root contact is not Hertzian)")

    @property
    def tread_angle_rad(self) -> float:
        return math.atan(self.tread_slope)

    @property
    def flange_radius_R1_m(self) -> float:
        return self.flange_root_extent_m / (math.sin(self.flange_angle_rad) - math.sin(self.tread_angle_rad))

    @property
    def flange_radius_R2_m(self) -> float:
        return self.flange_tip_extent_m / math.sin(self.flange_angle_rad)

    @property
    def max_angle_end_lwrrd_m(self) -> float:
        """D_rw where the flange angle starts to fall (end of the flank): climbing begins beyond it."""
        return self.flange_root_extent_m + self.flange_flank_extent_m

    @property
    def crest_lwrrd_m(self) -> float:
        """D_rw of the flange crest: beyond it the wheel has left the rail head (derailed)."""
        return self.flange_root_extent_m + self.flange_flank_extent_m + self.flange_tip_extent_m

    @property
    def climbing_lwrrd_m(self) -> float:
        """D_rw of the flange crest, the geometric climbing point (same as :attr:`crest_lwrrd_m`)."""
        return self.crest_lwrrd_m

    @property
    def flange_height_m(self) -> float:
        """Height of the flange crest above the nominal rolling circle (m)."""
        th, d0 = self.flange_angle_rad, self.tread_angle_rad
        return (self.tread_slope * self.flange_clearance_m
                + self.flange_radius_R1_m * (math.cos(d0) - math.cos(th))
                + self.flange_flank_extent_m * math.tan(th)
                + self.flange_radius_R2_m * (1.0 - math.cos(th)))

    def zone_transverse_radii(self) -> tuple[tuple[float, float], ...]:
        """(wheel, rail) transverse radii in m of the Hertz zones (tread, root arc, flank, tip arc); convex
        positive, concave negative, straight infinite."""
        gc = self.rail_gauge_corner_radius_m
        return ((self.wheel_transverse_radius_m, self.rail_transverse_radius_m),
                (-self.flange_radius_R1_m, gc), (math.inf, gc), (self.flange_radius_R2_m, gc))

    def zone_hertz_constants(self) -> tuple[float, float, float, float]:
        """G (m/N^(2/3)) of the zones (tread, root arc, flank, tip arc): Zhai's constant on the tread, the Hertz
        constant of the curvatures (hertz.hertz_constant) on the flange. The rolling-direction curvature is
        1/(2 r0) with the nominal radius r0 (at the crest the radius is 6 % larger: G changes by < 1 %)."""
        a_c = 0.5 / self.wheel_radius_m
        out = [self.hertz_G_m_per_N2_3]
        for rw, rr in self.zone_transverse_radii()[1:]:
            out.append(hertz_constant(a_c, 0.5 * (1.0 / rw + 1.0 / rr), self.E_Pa, self.nu)[0])
        return tuple(out)

    @classmethod
    def from_library(cls, name: str = "lma", *, wheel_radius_m: float = 0.46,
                     half_contact_distance_b0_m: float = 0.7465, friction: float | None = None) -> ContactProfile:
        """The profile ``name`` (kind "contact") for a wheel of radius ``wheel_radius_m`` (G depends on it).

        The library gives the flange's radii, flank and height with their derived extents; every derived value
        is checked against its formula (ParameterLibraryError names the key)."""
        e = params.get(name, kind="contact")
        d0 = math.atan(e["tread_slope"])
        th = math.radians(e["flange_angle_theta_R1R2_deg"])
        r1, r2, lf = e["flange_radius_R1_m"], e["flange_radius_R2_m"], e["flange_flank_extent_Lf_m"]
        cwr, lam = e["flange_clearance_C_wr_m"], e["tread_slope"]
        derived = {
            "flange_root_extent_L1_m": r1 * (math.sin(th) - math.sin(d0)),
            "flange_tip_extent_L2_m": r2 * math.sin(th),
            "flange_radius_R1_m": ((e["flange_height_m"] - lam * cwr - lf * math.tan(th) - r2 * (1.0 - math.cos(th)))
                                   / (math.cos(d0) - math.cos(th))),
        }
        for key, value in derived.items():
            if abs(e[key] - value) > 1e-6:
                raise params.ParameterLibraryError(
                    f"{e.file} [{name}].{key} = {e[key]} disagrees with the flange geometry (derived {value:.6g})")
        return cls(
            wheel_radius_m=wheel_radius_m,
            half_contact_distance_b0_m=half_contact_distance_b0_m,
            flange_clearance_m=cwr,
            tread_slope=lam,
            flange_angle_rad=th,
            flange_root_extent_m=e["flange_root_extent_L1_m"],
            flange_tip_extent_m=e["flange_tip_extent_L2_m"],
            flange_flank_extent_m=lf,
            hertz_G_m_per_N2_3=float(hertz_G(wheel_radius_m, e["hertz_G_coefficient"], e["hertz_G_exponent"])),
            friction=e["friction_coefficient"] if friction is None else friction,
            E_Pa=e["E_Pa"],
            nu=e["nu"],
            wheel_transverse_radius_m=e["wheel_transverse_radius_r_w_m"],
            rail_transverse_radius_m=e["rail_transverse_radius_r_r_m"],
            rail_gauge_corner_radius_m=e["rail_gauge_corner_radius_m"],
            hertz_blend_half_width_m=e["hertz_blend_half_width_m"],
            min_creep_speed_m_per_s=e["min_creep_speed_m_per_s"],
        )


def profile_height(u, profile: ContactProfile):
    """Wheel-radius rise h(u), its slopes h'(u) = tan(delta) and h''(u), and the zone code.

    u : ndarray, m, lateral offset of the knife-edge rail from the nominal contact point towards the flange.
    Returns (h, dh, d2h, zone) with h in m, dh in 1, d2h in 1/m, zone int8 (ZONE_* codes; ZONE_TOP beyond the
    crest, where the wheel is off the rail head: h is then the crest height and dh = d2h = 0, but there is no
    contact).
    """
    u = np.asarray(u, dtype=float)
    p = profile
    lam, cwr = p.tread_slope, p.flange_clearance_m
    d0, th = p.tread_angle_rad, p.flange_angle_rad
    r1, r2 = p.flange_radius_R1_m, p.flange_radius_R2_m
    l1, lf, l2 = p.flange_root_extent_m, p.flange_flank_extent_m, p.flange_tip_extent_m
    d = u - cwr
    h_end1 = lam * cwr + r1 * (math.cos(d0) - math.cos(th))
    h_endf = h_end1 + lf * math.tan(th)
    s1 = np.clip(math.sin(d0) + d / r1, -1.0, 1.0)
    c1 = np.sqrt(1.0 - s1 * s1)
    s2 = np.clip(math.sin(th) - (d - l1 - lf) / r2, 0.0, 1.0)
    c2 = np.sqrt(1.0 - s2 * s2)
    conds = [d <= 0.0, d <= l1, d <= l1 + lf, d <= l1 + lf + l2]
    zone = np.select(conds, [ZONE_TREAD, ZONE_ARC1, ZONE_FLANK, ZONE_ARC2], ZONE_TOP)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.select(conds, [lam * u, lam * cwr + r1 * (math.cos(d0) - c1), h_end1 + math.tan(th) * (d - l1),
                              h_endf + r2 * (c2 - math.cos(th))], h_endf + r2 * (1.0 - math.cos(th)))
        dh = np.select(conds, [lam, s1 / c1, math.tan(th), s2 / c2], 0.0)
        d2h = np.select(conds, [0.0, 1.0 / (r1 * c1 ** 3), 0.0, -1.0 / (r2 * c2 ** 3)], 0.0)
    return h, dh, d2h, zone.astype(np.int8)


def zone_blend(d_rw, profile: ContactProfile):
    """Which Hertz zones' parameters apply at D_rw (m), and how they are blended.

    Returns (left, right, t, dt_dd): indices into HERTZ_ZONES (0 tread, 1 root arc, 2 flank, 3 tip arc), the
    weight t of ``right`` (value = (1 - t) left + t right) and its slope in 1/m; inside a zone left = right,
    t = 0; within +- hertz_blend_half_width_m of a boundary t rises linearly from 0 to 1 across it.
    """
    d = np.asarray(d_rw, dtype=float)
    p = profile
    l1, lf, w = p.flange_root_extent_m, p.flange_flank_extent_m, p.hertz_blend_half_width_m
    own = np.select([d <= 0.0, d <= l1, d <= l1 + lf], [0, 1, 2], 3)
    left, right = own.copy(), own.copy()
    t = np.zeros_like(d)
    slope = np.zeros_like(d)
    if w > 0.0:
        bounds = [(0.0, 0, 1), (l1, 1, 2 if lf > 0.0 else 3)] + ([(l1 + lf, 2, 3)] if lf > 0.0 else [])
        for b, zl, zr in bounds:
            inside = np.abs(d - b) < w
            left = np.where(inside, zl, left)
            right = np.where(inside, zr, right)
            t = np.where(inside, (d - b + w) / (2.0 * w), t)
            slope = np.where(inside, 1.0 / (2.0 * w), slope)
    return left, right, t, slope


class WheelRailGeometry(NamedTuple):
    u: np.ndarray           # m, rail offset from the nominal contact point towards the flange
    d_rw: np.ndarray        # m, LWRRD before clipping (eq. 45-46)
    lwrrd: np.ndarray       # m, max(d_rw, 0) (eq. 47)
    dz: np.ndarray          # m, vertical overlap, positive = compression (eq. 13)
    contact_angle: np.ndarray  # rad, delta = atan(h'(u)) >= 0
    zone: np.ndarray        # int8 profile zone
    dn: np.ndarray          # m, normal approach dZ cos(delta); NaN beyond the crest (no contact)


def wheel_rail_geometry(y, z, phi, psi, rail_y, rail_z, side, profile: ContactProfile) -> WheelRailGeometry:
    """Per-wheel geometry for arrays over all wheels (broadcast together).

    y, z, phi, psi : wheelset DOFs of each wheel's wheelset (m, m, rad, rad).
    rail_y, rail_z : rail displacement + irregularity under the wheel (m), lateral and vertical.
    side : +1 left wheel, -1 right wheel.
    """
    p = profile
    r0, b0 = p.wheel_radius_m, p.half_contact_distance_b0_m
    s = np.asarray(side, dtype=float)
    dy = s * b0 + np.asarray(rail_y, float) - np.asarray(y, float)
    dz = np.asarray(rail_z, float) - r0 - np.asarray(z, float)
    c, sn, cp = np.cos(phi), np.sin(phi), np.cos(psi)
    eta = c * cp * dy + sn * dz
    zeta = -sn * dy + c * dz
    u = b0 - s * eta
    h, dh, _, zone = profile_height(u, p)
    d_rw = u - p.flange_clearance_m
    overlap = zeta + r0 + h
    angle = np.arctan(dh)
    dn = np.where(zone == ZONE_TOP, np.nan, overlap * np.cos(angle))
    return WheelRailGeometry(u, d_rw, np.maximum(d_rw, 0.0), overlap, angle, zone, dn)


def lwrrd(d_rw):
    """Seed eq. 47: the LWRRD is the relative displacement clipped at 0 (m)."""
    return np.maximum(np.asarray(d_rw, dtype=float), 0.0)
