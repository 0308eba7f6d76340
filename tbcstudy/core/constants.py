"""Physical constants and the names of the axes every layer shares, declared once.

The core is the lowest layer (DESIGN.md), so ``data``, ``stochastic``, ``study`` and ``plots`` import these from
here rather than keeping their own copies.
"""

from __future__ import annotations

__all__ = ["G_M_PER_S2", "COMPONENTS", "DIRECTIONS"]

G_M_PER_S2 = 9.80665          # standard gravity (CGPM 1901; ISO 80000-3), m/s^2: PGA in g converts with it
# ground-motion components, in the order of the x (forward), y (left), z (up) axes
COMPONENTS = ("longitudinal", "lateral", "vertical")
# the two directions of rail, bridge and car-body responses (y, z)
DIRECTIONS = ("lateral", "vertical")
