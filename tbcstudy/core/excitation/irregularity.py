"""Rail irregularity: the German track spectra (seed eq. 28, Table 4) and harmonic synthesis (seed Sec. 2.6).

Conventions
-----------
* Coordinates: x forward along the line, y to the left, z up (project convention).
* The PSDs are **one-sided in Omega (rad/m)**: a long sample's variance equals the integral of S over the band
  ``[2 pi / lambda_max, 2 pi / lambda_min]`` (``track.irregularity_wavelength_m``, default [1, 80] m).
  Synthesis: ``r(x) = sum_k sqrt(2 S(Omega_k) dOmega) cos(Omega_k x + phi_k)``, see
  :mod:`tbcstudy.core.excitation.spectral` (lines on an FFT grid, ``S dOmega`` as the exact bin integral).
* The four components (seed eq. 28): ``vertical_profile`` r_v (m, + up), ``alignment`` r_a (m, + left),
  ``cross_level`` r_c (rad, + = left rail higher: a positive rotation about +x with y left, z up) and
  ``gauge`` r_g (m, + = gauge wider than nominal).
* Left and right rails (seed eq. 29 in its usual reading, see ``seed_tables.toml [eq29_left_right_rails]``)::

      z_L = r_v + b r_c      z_R = r_v - b r_c          (b = half distance between the rails, 0.75 m)
      y_L = r_a + r_g / 2    y_R = r_a - r_g / 2

  so a positive ``z`` raises that rail's top and a positive ``y`` moves that rail to the left.
* Each component has its own phase stream, spawned from ``SeedSequence(seed, spawn_key=(DOMAIN,))`` in the
  order of ``COMPONENTS``: same seed -> bit-identical profile.

Solver-facing representation
----------------------------
:class:`IrregularityProfile` holds the rails on a uniform grid ``x_j = x0_m + j dx_m`` as one C-contiguous
float64 ``table`` of shape (n_x, 8) with the columns of ``TABLE_COLUMNS``::

    0 z_left   1 z_right   2 y_left   3 y_right   (m)
    4 dz_left/dx   5 dz_right/dx   6 dy_left/dx   7 dy_right/dx   (m/m; multiply by the speed for m/s)

The slopes are the exact derivatives of the cosine sums, not finite differences. Values at arbitrary wheel
positions come from linear interpolation between grid rows (``interpolate_table``, a numba kernel that takes
the plain arrays ``x0, dx, table`` so a compiled solver kernel can call it directly); positions outside the grid
take the end rows.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np
from scipy import integrate

from tbcstudy.core.excitation import spectral

COMPONENTS = ("vertical_profile", "alignment", "cross_level", "gauge")
TABLE_COLUMNS = ("z_left", "z_right", "y_left", "y_right",
                 "dz_left_dx", "dz_right_dx", "dy_left_dx", "dy_right_dx")
DOMAIN = 0x1E6  # seed-sequence tag of the irregularity (the earthquake uses another)
DEFAULT_DX_M = 0.025
DEFAULT_MARGIN_M = 50.0
MIN_PERIOD_WAVELENGTHS = 20.0  # the FFT period spans >= 20 of the longest wavelengths (>= 20 lines per octave
#                                at the band's low end), whatever the sample length


@dataclass(frozen=True)
class GermanPSD:
    """Parameters of the German track spectra (seed eq. 28); S in m^2/(rad/m), cross level in rad^2/(rad/m)."""

    Av_m2_rad_per_m: float
    Aa_m2_rad_per_m: float
    Ag_m2_rad_per_m: float
    Omega_c_rad_per_m: float
    Omega_r_rad_per_m: float
    Omega_s_rad_per_m: float
    b_m: float = 0.75

    def __post_init__(self):
        for f in ("Av_m2_rad_per_m", "Aa_m2_rad_per_m", "Ag_m2_rad_per_m"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v >= 0.0):
                raise ValueError(f"GermanPSD.{f} = {v!r}: allowed >= 0")
        for f in ("Omega_c_rad_per_m", "Omega_r_rad_per_m", "Omega_s_rad_per_m", "b_m"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"GermanPSD.{f} = {v!r}: allowed > 0")

    def _base(self, w):
        w2 = np.asarray(w, dtype=float) ** 2
        return self.Omega_c_rad_per_m ** 2 / ((w2 + self.Omega_r_rad_per_m ** 2) * (w2 + self.Omega_c_rad_per_m ** 2))

    def vertical_profile(self, omega):
        """S_v(Omega), m^2/(rad/m)."""
        return self.Av_m2_rad_per_m * self._base(omega)

    def alignment(self, omega):
        """S_a(Omega), m^2/(rad/m)."""
        return self.Aa_m2_rad_per_m * self._base(omega)

    def cross_level(self, omega):
        """S_c(Omega), rad^2/(rad/m)."""
        w2 = np.asarray(omega, dtype=float) ** 2
        return (self.Av_m2_rad_per_m / self.b_m ** 2) * w2 * self._base(omega) / (w2 + self.Omega_s_rad_per_m ** 2)

    def gauge(self, omega):
        """S_g(Omega), m^2/(rad/m)."""
        w2 = np.asarray(omega, dtype=float) ** 2
        return self.Ag_m2_rad_per_m * w2 * self._base(omega) / (w2 + self.Omega_s_rad_per_m ** 2)

    def density(self, component: str) -> Callable[[np.ndarray], np.ndarray]:
        if component not in COMPONENTS:
            raise ValueError(f"irregularity component {component!r}: allowed {', '.join(COMPONENTS)}")
        return getattr(self, component)

    def band_variance(self, component: str, band_rad_per_m: tuple[float, float]) -> float:
        """Integral of S over the band: the variance of a long one-sided-convention sample."""
        val, _ = integrate.quad(self.density(component), *band_rad_per_m, limit=200, epsabs=0.0, epsrel=1e-12)
        return float(val)


def wavenumber_band(wavelength_m: tuple[float, float]) -> tuple[float, float]:
    """(shortest, longest) wavelength in m -> (Omega_lo, Omega_hi) in rad/m."""
    lo, hi = float(wavelength_m[0]), float(wavelength_m[1])
    if not (0.0 < lo < hi):
        raise ValueError(f"wavelength band {wavelength_m!r}: need 0 < shortest < longest")
    return 2.0 * np.pi / hi, 2.0 * np.pi / lo


def synthesize_components(psd: GermanPSD, band_rad_per_m: tuple[float, float], length_m: float, dx_m: float,
                          seed: int | np.random.SeedSequence, *, x0_m: float = 0.0, n_samples: int | None = None,
                          derivative: bool = False):
    """The four irregularity components on ``x_j = x0_m + j dx_m`` covering ``length_m``.

    Returns ``r`` of shape (4, n_x) (or (4, n_samples, n_x)) in the order of COMPONENTS; with ``derivative``
    also ``dr/dx`` of the same shape. The phases depend on (seed, dx_m, the FFT period), not on ``x0_m``: a
    profile shifted in x is the same realisation read elsewhere.
    """
    if not (dx_m > 0.0 and length_m > 0.0):
        raise ValueError(f"length_m = {length_m!r} and dx_m = {dx_m!r} must be > 0")
    lo, hi = band_rad_per_m
    if hi >= np.pi / dx_m:
        raise ValueError(f"dx_m = {dx_m} m cannot resolve the shortest wavelength {2 * np.pi / hi:.4g} m "
                         f"(need dx_m < {np.pi / hi:.4g} m, half of it)")
    n = int(np.floor(length_m / dx_m + 1e-9)) + 1
    n_period = spectral.n_period_for(n, dx_m, MIN_PERIOD_WAVELENGTHS * 2.0 * np.pi / lo)
    n_lines = n_period // 2
    d_omega = 2.0 * np.pi / (n_period * dx_m)
    children = spectral.seed_sequence(seed, DOMAIN).spawn(len(COMPONENTS))
    out, dout = [], []
    for comp, child in zip(COMPONENTS, children, strict=True):
        powers = spectral.line_powers(psd.density(comp), band_rad_per_m, d_omega, n_lines)
        phases = spectral.random_phases(np.random.default_rng(child), n_lines, n_samples)
        res = spectral.synthesize(powers, phases, n_period, n, dx_m, offset=x0_m, derivative=derivative)
        if derivative:
            out.append(res[0])
            dout.append(res[1])
        else:
            out.append(res)
    r = np.stack(out)
    return (r, np.stack(dout)) if derivative else r


def rails_from_components(r: np.ndarray, b_m: float) -> np.ndarray:
    """Seed eq. 29 (usual reading): components (4, ...) -> rails (4, ...) = z_L, z_R, y_L, y_R."""
    rv, ra, rc, rg = r
    return np.stack([rv + b_m * rc, rv - b_m * rc, ra + 0.5 * rg, ra - 0.5 * rg])


@dataclass(frozen=True)
class IrregularityProfile:
    """Left/right rail irregularities and slopes on a uniform grid (see the module docstring for the table).

    x0_m, dx_m : grid origin and spacing (m); table : (n_x, 8) float64, columns TABLE_COLUMNS;
    components : (4, n_x), r_v (m), r_a (m), r_c (rad), r_g (m) in the order of COMPONENTS.
    """

    x0_m: float
    dx_m: float
    table: np.ndarray
    components: np.ndarray
    name: str = "none"
    seed: int | None = None
    wavelength_m: tuple[float, float] = (1.0, 80.0)
    b_m: float = 0.75
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        if self.table.ndim != 2 or self.table.shape[1] != len(TABLE_COLUMNS) or self.table.shape[0] < 2:
            raise ValueError(f"IrregularityProfile.table must have shape (n_x >= 2, 8), got {self.table.shape}")
        if not self.table.flags.c_contiguous or self.table.dtype != np.float64:
            raise ValueError("IrregularityProfile.table must be C-contiguous float64")
        if not self.dx_m > 0.0:
            raise ValueError(f"IrregularityProfile.dx_m = {self.dx_m!r}: allowed > 0")

    @property
    def n_x(self) -> int:
        return self.table.shape[0]

    @property
    def x(self) -> np.ndarray:
        """Grid positions (m), shape (n_x,)."""
        return self.x0_m + self.dx_m * np.arange(self.n_x)

    @property
    def x_end_m(self) -> float:
        return self.x0_m + self.dx_m * (self.n_x - 1)

    def evaluate(self, x) -> np.ndarray:
        """All eight table columns at wheel positions x (m), shape (n,) -> (n, 8); vectorised numpy."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        s = (x - self.x0_m) / self.dx_m
        j = np.clip(np.floor(s).astype(np.int64), 0, self.n_x - 2)
        w = np.clip(s - j, 0.0, 1.0)[:, None]
        return (1.0 - w) * self.table[j] + w * self.table[j + 1]

    def vertical(self, x) -> np.ndarray:
        """(z_left, z_right) at x, shape (n, 2), m."""
        return self.evaluate(x)[:, 0:2]

    def lateral(self, x) -> np.ndarray:
        """(y_left, y_right) at x, shape (n, 2), m."""
        return self.evaluate(x)[:, 2:4]

    def vertical_slope(self, x) -> np.ndarray:
        """d(z_left, z_right)/dx at x, shape (n, 2); times the speed gives the vertical rail velocity seen."""
        return self.evaluate(x)[:, 4:6]

    def lateral_slope(self, x) -> np.ndarray:
        """d(y_left, y_right)/dx at x, shape (n, 2)."""
        return self.evaluate(x)[:, 6:8]

    def arrays(self) -> tuple[float, float, np.ndarray]:
        """(x0, dx, table): the plain arrays for a compiled kernel calling :func:`interpolate_table`."""
        return float(self.x0_m), float(self.dx_m), self.table


@numba.njit(cache=True, nogil=True)
def interpolate_table(x0, dx, table, x, out):  # pragma: no cover - compiled; tested against evaluate()
    """Linear interpolation of ``table`` (n_x, n_col) on ``x0 + j dx`` at ``x`` (n,) into ``out`` (n, n_col).

    Positions outside the grid take the end rows. Pure, allocation-free: callable from a numba kernel.
    """
    n_x, n_col = table.shape
    for i in range(x.shape[0]):
        s = (x[i] - x0) / dx
        j = int(np.floor(s))
        if j < 0:
            j = 0
        elif j > n_x - 2:
            j = n_x - 2
        w = s - j
        if w < 0.0:
            w = 0.0
        elif w > 1.0:
            w = 1.0
        for c in range(n_col):
            out[i, c] = (1.0 - w) * table[j, c] + w * table[j + 1, c]
    return out


def make_profile(psd: GermanPSD | None, band_wavelength_m: tuple[float, float], x0_m: float, length_m: float,
                 dx_m: float = DEFAULT_DX_M, seed: int | np.random.SeedSequence = 1, *,
                 name: str = "") -> IrregularityProfile:
    """An :class:`IrregularityProfile` from explicit parameters; ``psd=None`` gives a perfect (zero) track."""
    n = int(np.floor(length_m / dx_m + 1e-9)) + 1
    b = 0.75 if psd is None else psd.b_m
    if psd is None:
        comps = np.zeros((len(COMPONENTS), n))
        table = np.zeros((n, len(TABLE_COLUMNS)))
        return IrregularityProfile(float(x0_m), float(dx_m), table, comps, name or "none", None,
                                   tuple(band_wavelength_m), b)
    band = wavenumber_band(band_wavelength_m)
    r, dr = synthesize_components(psd, band, length_m, dx_m, seed, x0_m=x0_m, derivative=True)
    table = np.ascontiguousarray(np.concatenate([rails_from_components(r, b), rails_from_components(dr, b)]).T)
    seed_meta = int(seed) if not isinstance(seed, np.random.SeedSequence) else None
    return IrregularityProfile(float(x0_m), float(dx_m), table, r, name, seed_meta, tuple(band_wavelength_m), b)


@dataclass(frozen=True)
class Irregularity:
    """The rail irregularity of a run: ``name`` ("none" or a library spectrum), its ``psd`` (None: a perfect
    track), the wavelength band (m), the phase seed, and the stretch of line the wheels visit: from
    ``x_start_m`` (minus the approach length, so the whole train stands on the profile at t = 0) to
    ``first_axle_end_m`` (the first axle's final position)."""

    name: str
    psd: GermanPSD | None
    wavelength_m: tuple[float, float]
    seed: int
    x_start_m: float
    first_axle_end_m: float

    def __post_init__(self):
        band = tuple(float(v) for v in self.wavelength_m)
        if len(band) != 2 or not (0.0 < band[0] < band[1]):
            raise ValueError(f"Irregularity.wavelength_m = {list(self.wavelength_m)!r}: allowed [shortest, "
                             "longest] with 0 < shortest < longest (m)")
        if band[0] <= 4.0 * DEFAULT_DX_M:
            raise ValueError(f"Irregularity.wavelength_m = {list(band)!r}: the shortest wavelength must exceed "
                             f"{4 * DEFAULT_DX_M} m (the profile is sampled every {DEFAULT_DX_M} m)")
        object.__setattr__(self, "wavelength_m", band)
        if (self.psd is None) != (self.name == "none"):
            raise ValueError(f"Irregularity.name = {self.name!r} with psd {self.psd!r}: allowed: 'none' exactly "
                             "without a spectrum")
        if not (np.isfinite(self.x_start_m) and np.isfinite(self.first_axle_end_m)
                and self.x_start_m < self.first_axle_end_m):
            raise ValueError(f"Irregularity.x_start_m = {self.x_start_m!r}, first_axle_end_m = "
                             f"{self.first_axle_end_m!r}: allowed finite, start before end")

    def extent(self, margin_m: float = DEFAULT_MARGIN_M) -> tuple[float, float]:
        """(x_start, x_end) in m that every wheel visits during the run, plus ``margin_m`` at the far end."""
        return self.x_start_m, self.first_axle_end_m + margin_m

    def profile(self, *, dx_m: float = DEFAULT_DX_M, margin_m: float = DEFAULT_MARGIN_M) -> IrregularityProfile:
        """The profile over every position a wheel visits (:meth:`extent`)."""
        x_start, x_end = self.extent(margin_m)
        return make_profile(self.psd, self.wavelength_m, x_start, x_end - x_start, dx_m, self.seed,
                            name=self.name)


def irregularity_profile(irregularity: Irregularity, *, dx_m: float = DEFAULT_DX_M,
                         margin_m: float = DEFAULT_MARGIN_M) -> IrregularityProfile:
    """The run's rail irregularity over every position a wheel visits (:meth:`Irregularity.profile`)."""
    return irregularity.profile(dx_m=dx_m, margin_m=margin_m)
