"""Variance shares of a response over a crossed design: the functional ANOVA (Hoeffding-Sobol) decomposition
estimated from a full factorial of quadrature points and random draws.

The design is a product: axis 0 .. d-1 of ``y`` each hold one input factor. An *exact* axis carries a
quadrature rule of its factor (e.g. the Gauss rule of the magnitude law, ``point_estimates(..., rule="gauss")``)
whose weights are taken as the factor's measure; a *random* axis holds K_j independent draws of its factor
(e.g. K earthquake-wave seeds), weight 1 / K_j each. Every combination of the axes is one model run.

Why this design and not a pick-freeze (Saltelli) estimator: the wave and the irregularity enter the solver only
as seeds, they have no coordinates to "freeze" other than reusing the same seed, and a crossed design reuses them
by construction; it also lets the magnitude stay on the 9-point Gauss rule the PEM comparison runs anyway, and
it gives the interaction variance, not only the first-order and total indices. Its cost is the product of the
axis sizes.

Estimator. The empirical ANOVA under the design's product measure splits the weighted variance of ``y``
exactly into components V_S, one per non-empty subset S of the axes (orthogonal projections: the weighted
means of each term over any of its axes vanish). For a balanced crossed design with random axes drawn
independently, the expectation of each is (the classic expected-mean-squares of random-effects ANOVA)

    E[V_S] = sum over T >= S of  sigma2_T * prod_{j in S, random} (K_j - 1) / K_j
                                          * prod_{j in T \\ S, random} 1 / K_j
                                          * [no exact axis in T \\ S],

where sigma2_T are the true Hoeffding-Sobol variance components (an exact axis integrates its part of every
term to zero, so it leaves no noise behind). The system is triangular in the subset lattice and is solved from
the largest subsets down, which gives unbiased sigma2_T. The first-order index of a factor is
sigma2_{j} / sum_T sigma2_T and its total index sum_{T containing j} sigma2_T / sum_T sigma2_T.

Unbiased components can come out negative when a share is small against the noise; they are reported as
estimated (a negative share says "zero within the noise", not a fault). Confidence intervals come from the
pigeonhole bootstrap (Owen 2007, Ann. Appl. Stat. 1(1)): each random axis is resampled with replacement
independently, the exact axes are kept; it is conservative for crossed designs.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class VarianceShares:
    """Variance components of a crossed design.

    names : (d,) factor names, one per axis
    subsets : tuple of tuples of axis indices (every non-empty subset, by size then lexicographic)
    components : (n_subsets,) unbiased variance components sigma2_S, units of y squared
    raw : (n_subsets,) the empirical components V_S (biased by the finite random axes)
    mean : the design's estimate of E[y]
    variance : sum of ``components``: the estimate of Var[y]
    first_order, total : (d,) Sobol indices per factor
    bootstrap : (B, n_subsets) bootstrap replicates of ``components`` (empty without a bootstrap)
    random, sizes : (d,) whether each axis is a random one, and its number of points or draws
    """

    names: tuple[str, ...]
    subsets: tuple[tuple[int, ...], ...]
    components: np.ndarray
    raw: np.ndarray
    mean: float
    variance: float
    first_order: np.ndarray
    total: np.ndarray
    bootstrap: np.ndarray = field(default_factory=lambda: np.empty((0, 0)), repr=False)
    random: tuple[bool, ...] = ()
    sizes: tuple[int, ...] = ()

    @property
    def mean_standard_error(self) -> float:
        """Standard error of ``mean`` over the random axes' draws: sqrt(sum of sigma2_S / prod_{j in S} K_j)
        over the subsets S of random axes only. A term with an exact axis integrates to zero in the weighted
        mean (its weighted mean over that axis vanishes), so only the random axes' own terms leave noise: with
        8 waves and 8 irregularities, sigma2_wave / 8 + sigma2_irregularity / 8 + sigma2_interaction / 64.
        Negative components (zero within the noise) count as zero."""
        if not self.random:
            raise ValueError("no design sizes recorded: made by an older variance_shares")
        v = 0.0
        for s, c in zip(self.subsets, self.components, strict=True):
            if all(self.random[j] for j in s):
                v += max(float(c), 0.0) / float(np.prod([self.sizes[j] for j in s]))
        return math.sqrt(v)

    def share(self, subset: Sequence[str]) -> float:
        """sigma2_S / Var[y] of the subset of factors named (e.g. ``("magnitude", "wave")`` for their
        interaction)."""
        idx = tuple(sorted(self.names.index(n) for n in subset))
        return float(self.components[self.subsets.index(idx)] / self.variance)

    def interval(self, confidence: float = 0.90) -> dict[str, np.ndarray]:
        """Percentile bootstrap intervals of the shares: {"first_order": (d, 2), "total": (d, 2),
        "components": (n_subsets, 2) of sigma2_S / Var}; needs ``variance_shares(..., bootstrap=B)``."""
        if self.bootstrap.size == 0:
            raise ValueError("no bootstrap replicates: call variance_shares(..., bootstrap=1000)")
        comp = self.bootstrap
        var = comp.sum(axis=1, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = comp / var
        first = np.stack([rel[:, self.subsets.index((j,))] for j in range(len(self.names))], axis=1)
        total = np.stack([rel[:, [i for i, s in enumerate(self.subsets) if j in s]].sum(axis=1)
                          for j in range(len(self.names))], axis=1)
        a = (1.0 - confidence) / 2.0

        def q(x):
            return np.stack([np.nanquantile(x, a, axis=0), np.nanquantile(x, 1.0 - a, axis=0)], axis=-1)

        return {"first_order": q(first), "total": q(total), "components": q(rel)}

    def table(self) -> list[dict]:
        """One row per variance component: subset (names joined by ' x '), component, share of Var[y]."""
        return [{"factors": " x ".join(self.names[j] for j in s), "component": float(c),
                 "share": float(c / self.variance)} for s, c in zip(self.subsets, self.components, strict=True)]


def _subsets(d: int) -> tuple[tuple[int, ...], ...]:
    return tuple(s for k in range(1, d + 1) for s in itertools.combinations(range(d), k))


def _raw_components(y: np.ndarray, weights: Sequence[np.ndarray], subsets) -> tuple[float, np.ndarray]:
    """Grand mean and the empirical ANOVA components V_S of y under the product of the axis weights."""
    d = y.ndim

    def wmean(a, axes):
        for ax in sorted(axes, reverse=True):
            a = np.tensordot(a, weights[ax], axes=([ax], [0]))
            a = np.expand_dims(a, ax)
        return a

    # effect of a subset S: the mean over the other axes, minus every lower effect (inclusion-exclusion)
    effects: dict[tuple[int, ...], np.ndarray] = {(): wmean(y, range(d))}
    raw = np.empty(len(subsets))
    for i, s in enumerate(subsets):
        e = wmean(y, [j for j in range(d) if j not in s])
        for k in range(len(s)):
            for sub in itertools.combinations(s, k):
                e = e - effects[sub]
        effects[s] = e
        raw[i] = float(wmean(e * e, s).reshape(-1)[0])
    return float(effects[()].reshape(-1)[0]), raw


def _coefficients(subsets, sizes, random) -> np.ndarray:
    """The matrix A with E[V] = A sigma2 (module docstring)."""
    n = len(subsets)
    a = np.zeros((n, n))
    for i, s in enumerate(subsets):
        for k, t in enumerate(subsets):
            if not set(s) <= set(t):
                continue
            extra = set(t) - set(s)
            if any(not random[j] for j in extra):
                continue
            c = 1.0
            for j in s:
                if random[j]:
                    c *= (sizes[j] - 1) / sizes[j]
            for j in extra:
                c /= sizes[j]
            a[i, k] = c
    return a


def _components(y, weights, subsets, a):
    mean, raw = _raw_components(y, weights, subsets)
    return mean, raw, np.linalg.solve(a, raw)


def variance_shares(y, *, names: Sequence[str], random: Sequence[bool], weights: Sequence | None = None,
                    bootstrap: int = 0, seed=None) -> VarianceShares:
    """Unbiased Hoeffding-Sobol variance components and Sobol indices from a crossed design.

    y : array, shape (n_0, ..., n_{d-1}): the response of the run at each combination of the axes
    names : (d,) factor names
    random : (d,) True for an axis of independent random draws (weights 1 / n_j, at least 2 draws), False for
        an exact quadrature axis
    weights : (d,) per-axis weights (None entries or None: equal); a random axis must have equal weights
    bootstrap : pigeonhole-bootstrap replicates (each random axis resampled independently)
    seed : seed of the bootstrap
    Raises ValueError on NaN in y, mismatched shapes or a random axis with fewer than 2 draws.
    """
    y = np.asarray(y, dtype=float)
    d = y.ndim
    names, random = tuple(names), tuple(bool(r) for r in random)
    if len(names) != d or len(random) != d:
        raise ValueError(f"variance_shares: y has {d} axes, {len(names)} names and {len(random)} random flags")
    if not np.all(np.isfinite(y)):
        raise ValueError(f"variance_shares: y holds {int(np.sum(~np.isfinite(y)))} non-finite values; a crossed "
                         "design needs every run (drop or redo the failed ones)")
    ws = []
    for j in range(d):
        w = None if weights is None else weights[j]
        w = np.full(y.shape[j], 1.0 / y.shape[j]) if w is None else np.asarray(w, dtype=float)
        if w.shape != (y.shape[j],) or np.any(w < 0) or not np.isclose(w.sum(), 1.0):
            raise ValueError(f"variance_shares: weights of axis {names[j]!r} must be ({y.shape[j]},), >= 0 and sum "
                             "to 1")
        if random[j] and (y.shape[j] < 2 or not np.allclose(w, w[0])):
            raise ValueError(f"variance_shares: random axis {names[j]!r} needs >= 2 draws of equal weight")
        ws.append(w / w.sum())
    subsets = _subsets(d)
    a = _coefficients(subsets, y.shape, random)
    mean, raw, comp = _components(y, ws, subsets, a)
    boot = np.empty((0, len(subsets)))
    if bootstrap:
        rng = np.random.default_rng(seed)
        reps = []
        for _ in range(int(bootstrap)):
            yb = y
            for j in range(d):
                if random[j]:
                    yb = np.take(yb, rng.integers(0, y.shape[j], y.shape[j]), axis=j)
            reps.append(_components(yb, ws, subsets, a)[2])
        boot = np.array(reps)
    var = float(comp.sum())
    first = np.array([comp[subsets.index((j,))] / var for j in range(d)])
    total = np.array([sum(comp[i] for i, s in enumerate(subsets) if j in s) / var for j in range(d)])
    return VarianceShares(names, subsets, comp, raw, mean, var, first, total, boot, random,
                          tuple(int(k) for k in y.shape))


__all__ = ["VarianceShares", "variance_shares"]
