"""Monte-Carlo designs: plain random, Latin hypercube and scrambled Sobol samples (scipy.stats.qmc), mapped to
the inputs' distributions; per-run seeds from numpy's SeedSequence; estimates with standard errors and running
estimates for convergence curves.

Randomness enters only through explicit seeds (DESIGN.md house style 11): the same seed gives the same
design, and ``run_seeds(seed, n)[i]`` is run i's own independent stream whatever the other runs do.
Standard errors are the iid formula s/sqrt(N); for LHS and Sobol designs they are conservative (those designs
have smaller errors, which the running estimates show).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import special
from scipy.stats import qmc

from .distributions import as_distribution
from .moments import _is_xarray
from .nataf import _cholesky, normal_to

SAMPLING = ("random", "lhs", "sobol")


def run_seeds(seed, n: int) -> list[np.random.SeedSequence]:
    """n independent child SeedSequences of ``seed`` (an int, a sequence of ints or a SeedSequence)."""
    root = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return root.spawn(int(n))


def run_seed_ints(seed, n: int) -> np.ndarray:
    """One uint32 per run derived from ``run_seeds`` (to store as a (run,) variable or pass to a model)."""
    return np.array([s.generate_state(1, np.uint32)[0] for s in run_seeds(seed, n)], dtype=np.uint32)


def uniform_sample(n: int, d: int, *, method: str = "random", seed=None) -> np.ndarray:
    """(n, d) points in the open unit cube. method: "random" | "lhs" | "sobol" (scrambled)."""
    n, d = int(n), int(d)
    if n < 1 or d < 1:
        raise ValueError(f"uniform_sample: need n >= 1 and d >= 1, got n = {n}, d = {d}")
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    rng = np.random.default_rng(ss)
    if method == "random":
        u = rng.random((n, d))
    elif method == "lhs":
        u = qmc.LatinHypercube(d, rng=rng).random(n)
    elif method == "sobol":
        eng = qmc.Sobol(d, scramble=True, rng=rng)
        m = int(np.ceil(np.log2(n)))
        u = eng.random_base2(m)[:n] if 2**m == n else eng.random(n)
    else:
        raise ValueError(f"uniform_sample: method = {method!r}; allowed: {', '.join(SAMPLING)}")
    # keep strictly inside (0, 1) so that ppf stays finite
    tiny = np.finfo(float).tiny
    return np.clip(u, tiny, 1.0 - np.finfo(float).eps / 2)


def augment_lhs(u: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n - len(u), d) new points in [0, 1) that put the union with ``u`` as close to an n-point Latin
    hypercube as the strata allow: in each dimension the new points go, one each, into strata of the n-grid
    that ``u`` leaves empty (chosen at random when more are empty than points are added), uniformly inside."""
    m, d = n - u.shape[0], u.shape[1]
    out = np.empty((m, d))
    for j in range(d):
        occupied = np.unique(np.minimum((u[:, j] * n).astype(np.int64), n - 1))
        empty = np.setdiff1d(np.arange(n), occupied)
        chosen = rng.permutation(empty)[:m] if empty.size >= m else \
            np.concatenate([empty, rng.choice(n, m - empty.size, replace=False)])
        out[:, j] = (rng.permutation(chosen) + rng.random(m)) / n
    return out


def sample(distributions, n: int, *, method: str = "random", seed=None, correlation=None) -> np.ndarray:
    """Monte-Carlo input sample in physical units.

    distributions : one distribution (-> shape (n,)) or a sequence of d (-> shape (n, d))
    method : "random" | "lhs" | "sobol"
    correlation : (d, d) normal-space correlation (Gaussian copula), or None
    """
    single = not isinstance(distributions, Sequence) or isinstance(distributions, dict | str)
    dists = [as_distribution(distributions)] if single else [as_distribution(x) for x in distributions]
    d = len(dists)
    u = uniform_sample(n, d, method=method, seed=seed)
    z = special.ndtri(u)
    if correlation is not None:
        z = z @ _cholesky(correlation, d).T
    x = np.column_stack([normal_to(dist, z[:, j]) for j, dist in enumerate(dists)])
    return x[:, 0] if single else x


def mc_estimate(values, *, dim: str = "run", axis: int = 0):
    """(mean, standard error s/sqrt(N)) along the run axis; NaN runs (failed) are left out."""
    if _is_xarray(values):
        n = values.notnull().sum(dim)
        return values.mean(dim), values.std(dim, ddof=1) / np.sqrt(n)
    v = np.asarray(values, dtype=float)
    n = np.sum(np.isfinite(v), axis=axis)
    return np.nanmean(v, axis=axis), np.nanstd(v, axis=axis, ddof=1) / np.sqrt(n)


def running_estimates(values, *, dim: str = "run", axis: int = 0):
    """Running mean and running standard error after 1, 2, ..., N runs (a convergence curve).

    Returns (mean_k, se_k) with the run axis kept (entry k uses runs 0..k); se_0 is NaN.
    xarray input stays lazy (cumulative sums along ``dim``).
    """
    if _is_xarray(values):
        import xarray as xr

        k = xr.DataArray(np.arange(1, values.sizes[dim] + 1, dtype=float), dims=[dim])
        if dim in values.coords:
            k = k.assign_coords({dim: values[dim].values})
        s1 = values.cumsum(dim)
        s2 = (values**2).cumsum(dim)
        mean = s1 / k
        var = (s2 - k * mean**2) / (k - 1).where(k > 1)
        se = np.sqrt(var.clip(min=0.0) / k)
        return mean, se
    v = np.moveaxis(np.asarray(values, dtype=float), axis, 0)
    k = np.arange(1, v.shape[0] + 1, dtype=float).reshape((-1,) + (1,) * (v.ndim - 1))
    mean = np.cumsum(v, axis=0) / k
    # Welford-free but shifted by the first value to limit cancellation
    d = v - v[:1]
    m_d = np.cumsum(d, axis=0) / k
    with np.errstate(invalid="ignore", divide="ignore"):
        var = (np.cumsum(d * d, axis=0) - k * m_d**2) / (k - 1)
        se = np.sqrt(np.clip(var, 0.0, None) / k)
    se[0] = np.nan
    return np.moveaxis(mean, 0, axis), np.moveaxis(se, 0, axis)
