"""Hertz constants, defined once: Zhai's simplified constant of the worn tread and the exact constant of two
curved bodies (Johnson 1985, Sec. 4.2, eq. 3.46-3.48; the derivation is in the docstring of the test reference
tests/contact/reference_normal.py)."""

from __future__ import annotations

import functools
import math

import numpy as np

from tbcstudy.core import params

__all__ = ["hertz_G", "hertz_constant"]


def hertz_G(wheel_radius_m, coefficient: float | None = None, exponent: float | None = None, *,
            profile: str = "lma"):
    """Zhai's simplified Hertz constant ``G = coefficient * R^exponent`` (m/N^(2/3)); the coefficient and exponent
    default to the library profile's (tbcstudy/params/contact.toml, [lma]: the worn LM tread)."""
    if coefficient is None or exponent is None:
        lib_coefficient, lib_exponent = _tread_law(profile)
        coefficient = lib_coefficient if coefficient is None else coefficient
        exponent = lib_exponent if exponent is None else exponent
    return coefficient * np.asarray(wheel_radius_m, dtype=float) ** exponent


@functools.cache
def _tread_law(profile: str) -> tuple[float, float]:
    e = params.get(profile, kind="contact")
    return float(e["hertz_G_coefficient"]), float(e["hertz_G_exponent"])


def hertz_constant(curvature_a_per_m: float, curvature_b_per_m: float, E_Pa: float = 2.06e11,
                   nu: float = 0.3) -> tuple[float, float, float]:
    """Hertz constant and semi-axis factors of two elastic bodies of the same material (module docstring).

    curvature_a_per_m, curvature_b_per_m : the relative curvatures A and B (1/m, > 0), i.e. half the sums of the
    two bodies' principal curvatures in the two directions (convex positive).
    Returns (G, a_factor, b_factor): approach = G P^(2/3) (m, P in N), and the semi-axes along the A and B
    directions are a_factor P^(1/3) and b_factor P^(1/3) (m).
    """
    from scipy.optimize import brentq
    from scipy.special import ellipe, ellipk

    A, B = float(curvature_a_per_m), float(curvature_b_per_m)
    if not (A > 0.0 and B > 0.0 and math.isfinite(A) and math.isfinite(B)):
        raise ValueError(f"hertz_constant: relative curvatures A = {A!r}, B = {B!r} 1/m; both must be finite and "
                         "> 0 (a conformal or concave contact is not Hertzian)")
    e_star = E_Pa / (2.0 * (1.0 - nu * nu))
    lo, hi = min(A, B), max(A, B)
    ratio = hi / lo
    if ratio - 1.0 < 1e-10:
        r = 0.5 / lo
        a = (3.0 * r / (4.0 * e_star)) ** (1.0 / 3.0)
        return (9.0 / (16.0 * e_star ** 2 * r)) ** (1.0 / 3.0), a, a

    def mismatch(m):  # m = e^2, the parameter of scipy's elliptic integrals
        k, e = ellipk(m), ellipe(m)
        return (e / (1.0 - m) - k) / (k - e) - ratio

    m = brentq(mismatch, 1e-14, 1.0 - 1e-16, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    k, e = float(ellipk(m)), float(ellipe(m))
    a = (3.0 * (k - e) / (2.0 * math.pi * e_star * lo * m)) ** (1.0 / 3.0)   # along the smaller curvature
    b = a * math.sqrt(1.0 - m)
    g = 3.0 * k / (2.0 * math.pi * a * e_star)
    return (g, a, b) if A <= B else (g, b, a)
