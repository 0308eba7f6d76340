"""Point-estimate designs (seed Sec. 2.8): which input values to run, and with what weights.

Rules for one variable, ``point_estimates(distribution, n, rule)``:

- ``"gauss_hermite"`` (the seed's PEM): the n-point Gauss-Hermite rule in the standard normal Y,
  y_i = sqrt(2) x_GH,i, p_i = w_GH,i / sqrt(pi), mapped by X = F^-1(Phi(y)) (eq. 37). Exact for polynomials
  of degree <= 2n-1 *in Y*; for the truncated G-R magnitude F^-1(Phi(y)) saturates at M_u and is far from
  polynomial, so moments of the response are only approximate (verification.md C 2.3).
- ``"gauss"``: the n-point Gauss rule of the distribution itself (Golub-Welsch on its three-term recurrence,
  obtained by the discretised Stieltjes procedure): the same n runs, exact for polynomials of degree <= 2n-1
  *in X*.
- ``"hong"`` (n = 3, Hong's 2m+1 scheme) and ``"rosenblueth"`` (n = 2, with skewness): classic moment-matching
  estimates, kept for comparison; they can put points outside the support, which is refused.

For several variables, ``point_design(distributions, ...)`` builds the tensor rule or a Smolyak sparse rule,
independent or correlated through a Gaussian copula (Gauss-Hermite only).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ._quadrature import hermgauss_standard, leggauss
from .distributions import as_distribution
from .nataf import _cholesky, normal_to

RULES = ("gauss_hermite", "gauss", "hong", "rosenblueth")


class OutsideSupportError(ValueError):
    """A design would run the model at an impossible input value."""


def gauss_hermite_standard(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n-point rule for E[g(Y)], Y ~ N(0, 1): y = sqrt(2) x_GH, p = w_GH / sqrt(pi) (sum 1)."""
    y, p = hermgauss_standard(int(n))
    return y.copy(), p.copy()


def _support(dist) -> tuple[float, float]:
    try:
        a, b = dist.support()
    except (AttributeError, TypeError):
        a, b = -np.inf, np.inf
    return float(a), float(b)


def check_support(points, distribution, name: str = "x") -> None:
    """Raise OutsideSupportError if any point lies outside the distribution's support."""
    a, b = _support(distribution)
    pts = np.atleast_1d(np.asarray(points, dtype=float))
    bad = pts[(pts < a) | (pts > b) | ~np.isfinite(pts)]
    if bad.size:
        raise OutsideSupportError(
            f"point estimate {name} = {bad[0]:.6g} lies outside the support [{a:.6g}, {b:.6g}] of "
            f"{_describe(distribution)}; the model would be run at an impossible input value. "
            f"Use rule='gauss' or rule='gauss_hermite', whose points always lie inside the support.")


def _describe(dist) -> str:
    d = getattr(dist, "dist", None)
    if d is not None and hasattr(d, "name"):
        return f"{d.name}{tuple(getattr(dist, 'args', ()))}{dict(getattr(dist, 'kwds', {})) or ''}"
    return repr(dist)


# --- the distribution's own Gauss rule ------------------------------------------------------------------

def _discretised_measure(dist, n_quad: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights (sum 1) of a fine discretisation of the distribution, for the Stieltjes procedure.

    Bounded support: Gauss-Legendre on [a, b] with the pdf (smooth densities; the G-R case is exact to
    rounding). Unbounded: Gauss-Hermite in the standard normal Y of the Nataf map.
    """
    a, b = _support(dist)
    if np.isfinite(a) and np.isfinite(b):
        z, w = leggauss(n_quad)
        x = a + (z + 1.0) * (b - a) / 2.0
        w = w * (b - a) / 2.0 * np.asarray(dist.pdf(x), dtype=float)
    else:
        y, w = gauss_hermite_standard(min(n_quad, 250))
        x = normal_to(dist, y)
        keep = np.isfinite(x)
        x, w = x[keep], w[keep]
    w = w / w.sum()
    return x, w


def recurrence(dist, n: int, n_quad: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """Three-term recurrence (alpha_0..alpha_{n-1}, beta_1..beta_{n-1}) of the orthonormal polynomials of
    ``dist`` by the discretised Stieltjes procedure (in centred, scaled coordinates for stability)."""
    x, w = _discretised_measure(dist, n_quad)
    c = np.sum(w * x)
    s = np.sqrt(np.sum(w * (x - c) ** 2))
    xs = (x - c) / s
    alpha = np.zeros(n)
    beta = np.zeros(n)
    p_prev = np.zeros_like(xs)
    p = np.ones_like(xs)
    for k in range(n):
        alpha[k] = np.sum(w * xs * p * p)
        q = (xs - alpha[k]) * p - (beta[k] * p_prev if k else 0.0)
        if k + 1 < n:
            beta[k + 1] = np.sqrt(np.sum(w * q * q))
            p_prev, p = p, q / beta[k + 1]
    return c + s * alpha, s * beta[1:]


def gauss_rule(distribution, n: int, n_quad: int = 400) -> tuple[np.ndarray, np.ndarray]:
    """The n-point Gauss rule of ``distribution`` (Golub-Welsch): exact for E[x^k], k <= 2n - 1."""
    dist = as_distribution(distribution)
    alpha, beta = recurrence(dist, n, n_quad)
    jac = np.diag(alpha) + np.diag(beta, 1) + np.diag(beta, -1)
    nodes, vecs = np.linalg.eigh(jac)
    weights = vecs[0, :] ** 2
    return nodes, weights / weights.sum()


# --- one variable -----------------------------------------------------------------------------------------

def _standardised_moments(dist) -> tuple[float, float, float, float]:
    m, v, s, k = (float(x) for x in dist.stats(moments="mvsk"))
    return m, math.sqrt(v), s, k + 3.0  # Pearson kurtosis


def point_estimates(distribution, n: int = 9, rule: str = "gauss_hermite") -> tuple[np.ndarray, np.ndarray]:
    """Point-estimate design for one variable: ``(points, weights)`` in physical units, weights summing to 1.

    distribution : scipy frozen distribution, TruncatedGutenbergRichter, or a mapping (see as_distribution)
    n : number of points (model runs); the seed uses 9
    rule : "gauss_hermite" (seed, default) | "gauss" | "hong" (n = 3) | "rosenblueth" (n = 2)
    Raises OutsideSupportError if a point would fall outside the support.
    """
    dist = as_distribution(distribution)
    n = int(n)
    if n < 1:
        raise ValueError(f"point_estimates: n = {n}; allowed: n >= 1")
    if rule == "gauss_hermite":
        y, w = gauss_hermite_standard(n)
        x = normal_to(dist, y)
    elif rule == "gauss":
        x, w = gauss_rule(dist, n)
    elif rule == "hong":
        if n != 3:
            raise ValueError("rule='hong' is the 2m+1 scheme for one variable: n must be 3")
        mu, sd, l3, l4 = _standardised_moments(dist)
        r = math.sqrt(l4 - 0.75 * l3 * l3)
        x1, x2 = l3 / 2 + r, l3 / 2 - r
        w1, w2 = 1.0 / (x1 * (x1 - x2)), -1.0 / (x2 * (x1 - x2))
        x = mu + sd * np.array([x2, 0.0, x1])
        w = np.array([w2, 1.0 - 1.0 / (l4 - l3 * l3), w1])
    elif rule == "rosenblueth":
        if n != 2:
            raise ValueError("rule='rosenblueth' is the two-point estimate: n must be 2")
        mu, sd, g, _ = _standardised_moments(dist)
        r = math.sqrt(1.0 + g * g / 4.0)
        p_plus = 0.5 * (1.0 - (g / 2.0) / r)
        x = mu + sd * np.array([g / 2 - r, g / 2 + r])
        w = np.array([1.0 - p_plus, p_plus])
    else:
        raise ValueError(f"point_estimates: rule = {rule!r}; allowed: {', '.join(RULES)}")
    check_support(x, dist)
    return np.asarray(x, dtype=float), np.asarray(w, dtype=float) / np.sum(w)


# --- several variables --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Design:
    """A multi-variable design. ``points`` (n_points, n_vars) physical values, ``weights`` (n_points,)
    summing to 1 (Smolyak weights can be negative), ``standard`` (n_points, n_vars) the independent standard
    normal coordinates for Gauss-Hermite designs (None otherwise). Unpacks as ``points, weights``."""

    points: np.ndarray
    weights: np.ndarray
    names: tuple[str, ...]
    rule: str
    kind: str
    standard: np.ndarray | None = None
    correlation: np.ndarray | None = field(default=None, repr=False)

    def __iter__(self):
        return iter((self.points, self.weights))

    def __len__(self) -> int:
        return len(self.weights)


def _rule_1d(dist, n, rule):
    """(physical points, weights, standard-normal points or None) for one variable."""
    if rule == "gauss_hermite":
        y, w = gauss_hermite_standard(n)
        return normal_to(dist, y), w, y
    x, w = point_estimates(dist, n, rule)
    return x, w, None


def _smolyak_terms(d: int, level: int):
    """Multi-indices i (each >= 1) and combination coefficients of the Smolyak rule A(level + d - 1, d)."""
    q = level + d - 1
    for i in itertools.product(range(1, level + 1), repeat=d):
        s = sum(i)
        if max(d, q - d + 1) <= s <= q:
            yield i, (-1) ** (q - s) * math.comb(d - 1, q - s)


def point_design(distributions: Sequence, *, n: int | Sequence[int] = 9, rule: str = "gauss_hermite",
                 kind: str = "tensor", level: int | None = None, correlation=None,
                 names: Sequence[str] | None = None) -> Design:
    """Point-estimate design over several variables.

    distributions : d distributions
    n : points per variable for ``kind="tensor"`` (int or one per variable)
    rule : one-variable rule ("gauss_hermite" | "gauss")
    kind : "tensor" (n^d points) | "smolyak" (sparse; ``level`` k uses 1..k-point rules and is exact for
        polynomials of total degree <= 2k - 1 in the rule's variables)
    correlation : (d, d) normal-space correlation (Gaussian copula); Gauss-Hermite designs only
    Raises OutsideSupportError if a point falls outside a support.
    """
    dists = [as_distribution(x) for x in distributions]
    d = len(dists)
    if d == 0:
        raise ValueError("point_design needs at least one distribution")
    names = tuple(names) if names is not None else tuple(f"x{j}" for j in range(d))
    if len(names) != d:
        raise ValueError(f"{len(names)} names for {d} distributions")
    if rule not in ("gauss_hermite", "gauss"):
        raise ValueError(f"point_design: rule = {rule!r}; allowed: gauss_hermite, gauss")
    if correlation is not None and rule != "gauss_hermite":
        raise ValueError("a correlated design needs rule='gauss_hermite' (the copula lives in normal space)")
    if kind == "tensor":
        ns = [int(n)] * d if np.ndim(n) == 0 else [int(v) for v in n]
        if len(ns) != d:
            raise ValueError(f"n has {len(ns)} entries for {d} variables")
        terms = [(tuple(ns), 1)]
    elif kind == "smolyak":
        k = int(level if level is not None else (n if np.ndim(n) == 0 else max(n)))
        if k < 1:
            raise ValueError(f"smolyak level = {k}; allowed: >= 1")
        terms = list(_smolyak_terms(d, k))
    else:
        raise ValueError(f"point_design: kind = {kind!r}; allowed: tensor, smolyak")

    # accumulate in the rule's own coordinates (standard normal for GH, physical for gauss), merging duplicates
    acc: dict[tuple, float] = {}
    coords: dict[tuple, np.ndarray] = {}
    cache: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
    for idx, coef in terms:
        rules = []
        for j, nj in enumerate(idx):
            if (j, nj) not in cache:
                x, w, y = _rule_1d(dists[j], nj, rule)
                cache[(j, nj)] = (y if rule == "gauss_hermite" else x, w)
            rules.append(cache[(j, nj)])
        for combo in itertools.product(*[range(len(r[1])) for r in rules]):
            pt = np.array([rules[j][0][c] for j, c in enumerate(combo)])
            wt = coef * math.prod(rules[j][1][c] for j, c in enumerate(combo))
            key = tuple(np.round(pt, 12))
            acc[key] = acc.get(key, 0.0) + wt
            coords[key] = pt
    keys = [k for k in acc if abs(acc[k]) > 1e-15]
    base = np.array([coords[k] for k in keys])
    weights = np.array([acc[k] for k in keys])
    weights = weights / weights.sum()
    if rule == "gauss_hermite":
        z = base if correlation is None else base @ _cholesky(correlation, d).T
        points = np.column_stack([normal_to(dists[j], z[:, j]) for j in range(d)])
        standard = base
    else:
        points, standard = base, None
    for j in range(d):
        check_support(points[:, j], dists[j], names[j])
    return Design(points, weights, names, rule, kind, standard,
                  None if correlation is None else np.asarray(correlation, dtype=float))


__all__ = ["point_estimates", "point_design", "gauss_rule", "gauss_hermite_standard", "recurrence",
           "check_support", "Design", "OutsideSupportError"]
