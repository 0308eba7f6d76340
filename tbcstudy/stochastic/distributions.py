"""Input distributions: the truncated Gutenberg-Richter magnitude (seed eq. 34-35) and the attenuation law
(seed eq. 36, Table 5) that maps a magnitude to a peak ground acceleration.

Works on floats, numpy arrays and xarray objects (numpy ufuncs dispatch to xarray and keep dask lazy).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import special, stats

from tbcstudy.params import table as _param_table

#: standard gravity in gal (cm s-2), to turn the attenuation law's gal into g (CGPM 1901)
GAL_PER_G = 980.665


class TruncatedGutenbergRichter:
    """Doubly truncated Gutenberg-Richter magnitude on [m0, mu] (seed eq. 34-35).

    f(m) = t exp(-t (m - m0)) / (1 - exp(-t L)),  t = b ln 10,  L = mu - m0.

    A frozen-distribution-like object with the scipy.stats interface (``pdf``, ``logpdf``, ``cdf``, ``sf``,
    ``ppf``, ``isf``, ``moment``, ``mean``, ``var``, ``std``, ``median``, ``stats``, ``support``, ``rvs``,
    ``expect``, ``interval``) implemented in closed form; ``frozen()`` gives the equivalent scipy object
    ``truncexpon(b=t L, loc=m0, scale=1/t)``. ``moment(n)`` is the raw (non-central) moment, as in scipy;
    ``stats(moments="k")`` is the excess kurtosis, as in scipy.

    Parameters
    ----------
    m0 : float, lower magnitude limit (seed: 6)
    mu : float, upper magnitude limit M_u (seed: 9)
    b : float, Gutenberg-Richter b-value (> 0; not stated in the seed, default 1.0)
    """

    def __init__(self, m0: float = 6.0, mu: float = 9.0, b: float = 1.0):
        m0, mu, b = float(m0), float(mu), float(b)
        if not (np.isfinite(m0) and np.isfinite(mu)) or mu <= m0:
            raise ValueError(f"TruncatedGutenbergRichter: need finite m0 < mu, got m0 = {m0}, mu = {mu}")
        if not (np.isfinite(b) and b > 0.0):
            raise ValueError(f"TruncatedGutenbergRichter: b = {b}; allowed: b > 0")
        self.m0, self.mu, self.b = m0, mu, b
        self.t = b * math.log(10.0)
        self.L = mu - m0
        self._norm = -math.expm1(-self.t * self.L)  # 1 - exp(-tL)

    # --- identity -------------------------------------------------------------------------------------
    name = "truncated_gutenberg_richter"

    def __repr__(self) -> str:
        return f"TruncatedGutenbergRichter(m0={self.m0}, mu={self.mu}, b={self.b})"

    def __eq__(self, other) -> bool:
        return isinstance(other, TruncatedGutenbergRichter) and (self.m0, self.mu, self.b) == (
            other.m0, other.mu, other.b)

    def __hash__(self) -> int:
        return hash((type(self).__name__, self.m0, self.mu, self.b))

    def support(self) -> tuple[float, float]:
        return self.m0, self.mu

    def frozen(self):
        """The equivalent scipy.stats frozen distribution."""
        return stats.truncexpon(b=self.t * self.L, loc=self.m0, scale=1.0 / self.t)

    # --- densities ------------------------------------------------------------------------------------
    def pdf(self, m):
        m = np.asarray(m, dtype=float)
        inside = (m >= self.m0) & (m <= self.mu)
        out = self.t * np.exp(-self.t * (np.where(inside, m, self.m0) - self.m0)) / self._norm
        return np.where(inside, out, 0.0)[()]

    def logpdf(self, m):
        with np.errstate(divide="ignore"):
            return np.log(self.pdf(m))

    def cdf(self, m):
        m = np.clip(np.asarray(m, dtype=float), self.m0, self.mu)
        return (-np.expm1(-self.t * (m - self.m0)) / self._norm)[()]

    def sf(self, m):
        # (e^{-t(m-m0)} - e^{-tL}) / (1 - e^{-tL}), written to keep digits in the upper tail
        m = np.clip(np.asarray(m, dtype=float), self.m0, self.mu)
        return (np.exp(-self.t * (m - self.m0)) * -np.expm1(-self.t * (self.mu - m)) / self._norm)[()]

    def logcdf(self, m):
        with np.errstate(divide="ignore"):
            return np.log(self.cdf(m))

    def logsf(self, m):
        with np.errstate(divide="ignore"):
            return np.log(self.sf(m))

    def ppf(self, q):
        q = np.asarray(q, dtype=float)
        out = self.m0 - np.log1p(-q * self._norm) / self.t
        return np.where((q >= 0) & (q <= 1), out, np.nan)[()]

    def isf(self, q):
        # F^-1(1 - q) = m0 - ln(e^{-tL} + q (1 - e^{-tL})) / t: accurate for small q (upper tail)
        q = np.asarray(q, dtype=float)
        out = self.m0 - np.log(np.exp(-self.t * self.L) + q * self._norm) / self.t
        return np.where((q >= 0) & (q <= 1), out, np.nan)[()]

    # --- moments --------------------------------------------------------------------------------------
    def _u_moment(self, k: int) -> float:
        """E[(m - m0)^k] = k! P(k+1, tL) / (t^k (1 - e^{-tL})), via the regularised incomplete gamma (stable)."""
        if k == 0:
            return 1.0
        return math.exp(special.gammaln(k + 1) - k * math.log(self.t)) * special.gammainc(
            k + 1, self.t * self.L) / self._norm

    def moment(self, order: int) -> float:
        """Raw moment E[m^order] (scipy convention)."""
        n = int(order)
        if n < 0 or n != order:
            raise ValueError(f"moment order must be a non-negative integer, got {order!r}")
        # binomial expansion around m0: every term is positive (m0 > 0) so there is no cancellation
        return float(sum(math.comb(n, k) * self.m0 ** (n - k) * self._u_moment(k) for k in range(n + 1)))

    def central_moment(self, order: int) -> float:
        """E[(m - E m)^order] (via the moments of u = m - m0, whose mean is small)."""
        n = int(order)
        c = self._u_moment(1)
        return float(sum(math.comb(n, k) * (-c) ** (n - k) * self._u_moment(k) for k in range(n + 1)))

    def mean(self) -> float:
        tl = self.t * self.L
        return self.m0 + 1.0 / self.t - self.L * math.exp(-tl) / self._norm

    def var(self) -> float:
        return self.central_moment(2)

    def std(self) -> float:
        return math.sqrt(self.var())

    def median(self) -> float:
        return float(self.ppf(0.5))

    def stats(self, moments: str = "mv"):
        """Like scipy: 'm' mean, 'v' variance, 's' skewness, 'k' excess kurtosis."""
        v = self.var()
        out = {"m": self.mean(), "v": v, "s": self.central_moment(3) / v**1.5,
               "k": self.central_moment(4) / v**2 - 3.0}
        res = tuple(out[c] for c in moments)
        return res[0] if len(res) == 1 else res

    def mgf(self, s):
        """E[exp(s m)] in closed form (with the s = t limit)."""
        s = np.asarray(s, dtype=float)
        t, L = self.t, self.L
        d = t - s
        with np.errstate(divide="ignore", invalid="ignore"):
            # (1 - e^{-dL}) / d  -> L as d -> 0
            ratio = np.where(np.abs(d) * L < 1e-12, L, -np.expm1(-d * L) / np.where(d == 0, 1.0, d))
        return (t * np.exp(s * self.m0) * ratio / self._norm)[()]

    def interval(self, confidence: float):
        a = (1.0 - confidence) / 2.0
        return float(self.ppf(a)), float(self.isf(a))

    def entropy(self) -> float:
        return float(self.frozen().entropy())

    def expect(self, func: Callable | None = None, n: int = 200) -> float:
        """E[func(m)] by n-point Gauss-Legendre quadrature on [m0, mu] (smooth func)."""
        from ._quadrature import leggauss

        x, w = leggauss(n)
        m = self.m0 + (x + 1.0) * self.L / 2.0
        g = m if func is None else np.asarray(func(m), dtype=float)
        return float(np.sum(w * self.L / 2.0 * self.pdf(m) * g))

    # --- sampling -------------------------------------------------------------------------------------
    def rvs(self, size=None, random_state=None):
        """Inverse-transform samples; ``random_state`` is an int, SeedSequence, Generator or None."""
        rng = random_state if isinstance(random_state, np.random.Generator) else np.random.default_rng(
            random_state)
        return self.ppf(rng.random(size))


# ---------------------------------------------------------------------------------------------------------
# Attenuation (seed eq. 36, Table 5)

ATTENUATION_REGIONS = ("xinjiang", "qingzang", "eastern_active", "moderate_seismic")
ATTENUATION_AXES = ("major", "minor")


def attenuation_coefficients(region: str = "eastern_active", axis: str = "major") -> dict[str, float]:
    """Table 5 coefficients A, B, C, D, E (and distance_km, gal_per_g) from the parameter library's attenuation
    file (``tbcstudy/params/attenuation.toml``, read through the leaf ``tbcstudy.params.table``: the sources stay
    with the values there, see :func:`attenuation_sources`)."""
    if region not in ATTENUATION_REGIONS:
        raise ValueError(f"attenuation region {region!r} is not in seed Table 5; allowed: "
                         f"{', '.join(ATTENUATION_REGIONS)}")
    if axis not in ATTENUATION_AXES:
        raise ValueError(f"attenuation axis {axis!r}; allowed: {', '.join(ATTENUATION_AXES)}")
    e = _attenuation_entry(region, axis)
    return {k: float(e[k]["value"]) for k in ("A", "B", "C", "D_km", "E", "distance_km", "gal_per_g")}


def _attenuation_entry(region: str, axis: str) -> dict:
    return _param_table("attenuation")[f"attenuation_{region}_{axis}"]


def attenuation_sources(region: str = "eastern_active", axis: str = "major") -> dict[str, str]:
    """Where each Table 5 coefficient of ``region`` / ``axis`` comes from: {name: "source (status)"}."""
    e = _attenuation_entry(region, axis)
    return {k: f"{v['source']} ({v.get('status', 'sourced')})" for k, v in e.items() if isinstance(v, dict)}


def attenuation_pga(magnitude, region: str = "eastern_active", axis: str = "major", distance_km: float = 27.0):
    """Peak ground acceleration in g from the elliptical attenuation law (seed eq. 36, Table 5).

    lg a_E = A + B m + C lg(R + D exp(E m)), a_E in gal (converted to g with standard gravity),
    R = ``distance_km`` (the seed keeps R = 27 km).

    magnitude : float, ndarray or xarray.DataArray (lazy dask arrays stay lazy)
    region : "xinjiang" | "qingzang" | "eastern_active" | "moderate_seismic"
    axis : "major" | "minor"
    """
    c = attenuation_coefficients(region, axis)
    r = float(distance_km)
    if not r > 0:
        raise ValueError(f"attenuation_pga: distance_km = {distance_km}; allowed: > 0")
    m = magnitude if hasattr(magnitude, "dims") else np.asarray(magnitude, dtype=float)
    lg_gal = c["A"] + c["B"] * m + c["C"] * np.log10(r + c["D_km"] * np.exp(c["E"] * m))
    out = 10.0**lg_gal / c["gal_per_g"]
    return out[()] if isinstance(out, np.ndarray) else out


def as_distribution(spec):
    """A distribution object from a scipy frozen distribution, a TruncatedGutenbergRichter, or a mapping
    ``{"distribution": "truncated_gutenberg_richter", "m0": ..., "mu": ..., "b": ...}``, a study file's
    ``{"distribution": "normal", "mean": ..., "std": ...}`` / ``"lognormal"`` (median, beta) / ``"uniform"``
    (lower, upper), or ``{"distribution": "norm", "loc": ..., "scale": ...}`` (any scipy.stats name).

    The one factory of distributions: the study layer's variables (``study.spec.RandomVariable.frozen``) use it.
    """
    if hasattr(spec, "ppf") and hasattr(spec, "cdf"):
        return spec
    if isinstance(spec, dict):
        kw = dict(spec)
        name = kw.pop("distribution", None)
        for k in ("drives", "attenuation"):
            kw.pop(k, None)
        if name in ("truncated_gutenberg_richter", "TruncatedGutenbergRichter"):
            return TruncatedGutenbergRichter(**kw)
        # the study file's parameterisations (study.spec.DISTRIBUTIONS), in physical terms
        if name == "normal" and set(kw) == {"mean", "std"}:
            return stats.norm(loc=kw["mean"], scale=kw["std"])
        if name == "lognormal" and set(kw) == {"median", "beta"}:
            return stats.lognorm(s=kw["beta"], scale=kw["median"])
        if name == "uniform" and set(kw) == {"lower", "upper"}:
            return stats.uniform(loc=kw["lower"], scale=kw["upper"] - kw["lower"])
        gen = getattr(stats, str(name), None)
        if not isinstance(gen, stats.rv_continuous | stats.rv_discrete):
            raise ValueError(f"unknown distribution {name!r}; use 'truncated_gutenberg_richter' or a "
                             f"scipy.stats name (e.g. 'norm', 'lognorm', 'uniform')")
        return gen(**kw)
    raise TypeError(f"not a distribution: {spec!r}")
