"""Test reference (pure vectorised functions; the solver's compiled law is in ``tbcstudy.core.contact.kernel``):
Hertz normal contact with detachment (seed eq. 12; Zhai's simplified constant, verification V4), acting on
the normal approach, with the Hertz constant of the contact's own curvatures where the profile says so.

The law. A wheel whose profile point above the knife-edge rail overlaps it by ``dZ`` along the wheel-vertical
axis (geometry.py: POSITIVE = COMPRESSION) at a contact angle delta has the normal approach ``dn = dZ cos(delta)``
(the distance from the rail point to the profile along the profile normal: exact for a straight profile; on an
arc of radius R, where delta is taken at the rail point rather than at its foot on the arc, it is off by
(dn / R) tan^2(delta) relative to first order, low on a concave root and high on a convex tip: 0.6-1.3 % of dn at
60 deg for 0.07 mm of approach on the library flange). Hertz's law acts on it::

    N = (dn / G)^(3/2)   for dn > 0,  0 otherwise           (normal force, along the profile normal)
    V = (2/5) G^(-3/2) dn^(5/2)                              (elastic energy; N = dV / d dn)

so N grows as cos^(3/2)(delta), not as the vertical overlap would give ((dZ / G)^(3/2) / cos(delta), which is
cos^(-5/2)(delta) too stiff: x5.7 at 60 deg, x14.6 at 70 deg). On the tread (delta0 = atan 0.05) the two differ
by 0.3 %.

The Hertz constant ``G`` (m/N^(2/3), approach = G P^(2/3)) of two bodies with principal relative curvatures
A <= B (A + B = half the sum of the four principal curvatures, here A = 1/(2 R_roll) along the rail and
B = (1/r_wheel + 1/r_rail)/2 across it, positive = convex; Johnson 1985, Sec. 4.2) follows from the Hertz
pressure p = p0 sqrt(1 - x^2/a^2 - y^2/b^2) on the ellipse a >= b, e^2 = 1 - b^2/a^2, whose normal displacement
inside the ellipse is (L - M x^2 - N y^2)/E* with (Johnson 1985, eq. 3.46-3.48 with 1/E* = sum (1 - nu^2)/E)::

    L = pi p0 b K(e),  M = pi p0 b (K - E) / (e^2 a^2),  N = pi p0 b ((a/b)^2 E - K) / (e^2 a^2)

(K, E the complete elliptic integrals of modulus e). Matching the gap A x^2 + B y^2 of the undeformed bodies:

    B / A = ((a/b)^2 E(e) - K(e)) / (K(e) - E(e))           (fixes e)
    a^3  = 3 P (K - E) / (2 pi E* A e^2),  b = a sqrt(1 - e^2)
    approach = p0 b K / E* = 3 P K / (2 pi a E*)   =>   G = approach / P^(2/3)

with P = (2/3) pi p0 a b. A = B gives the sphere, approach = (9 P^2 / (16 E*^2 R))^(1/3). :func:`hertz_constant`
(``tbcstudy.core.contact.hertz``) evaluates this; the flange zones of the profile use it with the wheel's flange
radii and the rail's gauge-corner radius (geometry.ContactProfile.zone_hertz_constants), the tread keeps Zhai's
simplified constant of the worn LM tread (``hertz_G``; the exact Hertz value of the tread's nominal radii is
5.2e-8 against Zhai's 4.2e-8: worn profiles conform more).
"""

from __future__ import annotations

import numpy as np

from tbcstudy.core.contact.geometry import zone_blend
from tbcstudy.core.contact.hertz import hertz_constant, hertz_G

__all__ = ["hertz_G", "hertz_constant", "normal_approach", "hertz_force", "hertz_stiffness", "hertz_compression",
           "hertz_potential", "hertz_factor", "normal_force"]


def normal_approach(dz, contact_angle):
    """dn = dZ cos(delta) (m): the normal approach of a vertical overlap dZ (m) at contact angle delta (rad)."""
    return np.asarray(dz, dtype=float) * np.cos(np.asarray(contact_angle, dtype=float))


def hertz_force(dz, G):
    """(dz/G)^(3/2) for dz > 0, exactly 0 otherwise (N); dz : m, any shape (pass the normal approach for N)."""
    dz = np.asarray(dz, dtype=float)
    return np.where(dz > 0.0, np.maximum(dz, 0.0) / G, 0.0) ** 1.5


def hertz_stiffness(dz, G):
    """Linearised stiffness dP/d(dZ) = 1.5/G (dZ/G)^(1/2) for dZ > 0, 0 otherwise (N/m)."""
    dz = np.asarray(dz, dtype=float)
    return 1.5 / G * np.sqrt(np.maximum(dz, 0.0) / G)


def hertz_compression(force, G):
    """The compression carrying ``force``: dZ = G P^(2/3) (m); 0 for P <= 0."""
    return G * np.maximum(np.asarray(force, dtype=float), 0.0) ** (2.0 / 3.0)


def hertz_potential(dz, G):
    """Elastic energy stored in the contact, V = (2/5) G^(-3/2) dZ^(5/2) (J); 0 while detached (pass the normal
    approach dn and the zone's G)."""
    dz = np.maximum(np.asarray(dz, dtype=float), 0.0)
    return 0.4 * np.asarray(G, dtype=float) ** -1.5 * dz ** 2.5


def hertz_factor(d_rw, profile):
    """k = G^(-3/2) (N/m^(3/2)) at D_rw (m): the zones' constants (profile.zone_hertz_constants) blended
    linearly in u across the zone boundaries (geometry.zone_blend), as the kernel does."""
    k = np.asarray(profile.zone_hertz_constants(), dtype=float) ** -1.5
    left, right, t, _ = zone_blend(d_rw, profile)
    return (1.0 - t) * k[left] + t * k[right]


def normal_force(geometry, profile):
    """N (N) of every wheel of a ``geometry.WheelRailGeometry``: Hertz on the normal approach with the zone's
    (blended) constant, exactly 0 beyond the flange crest or without compression."""
    dn = np.nan_to_num(np.asarray(geometry.dn, dtype=float), nan=0.0)
    return hertz_factor(geometry.d_rw, profile) * np.maximum(dn, 0.0) ** 1.5
