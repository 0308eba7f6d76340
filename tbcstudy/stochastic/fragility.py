"""Lognormal fragility curves P(failure | IM = x) = Phi(ln(x / theta) / beta) by binomial maximum likelihood
(Baker 2015, Earthquake Spectra 31(1)), with delta-method and bootstrap confidence bands.

The fit is the probit GLM P = Phi(c0 + c1 ln x) solved by Newton's method on the (concave) log-likelihood;
theta = exp(-c0/c1), beta = 1/c1. The covariance of (ln theta, beta) is the inverse observed information.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy import special

from .moments import _is_xarray


def _loglik_terms(c, x, k, n):
    """log-likelihood (without binomial constants), gradient and Hessian in (c0, c1)."""
    eta = c[0] + c[1] * x
    log_p = special.log_ndtr(eta)
    log_q = special.log_ndtr(-eta)
    ll = np.sum(k * log_p + (n - k) * log_q)
    log_phi = -0.5 * eta * eta - 0.5 * np.log(2 * np.pi)
    r_p = np.exp(log_phi - log_p)  # phi/Phi
    r_q = np.exp(log_phi - log_q)  # phi/(1-Phi)
    d1 = k * r_p - (n - k) * r_q
    d2 = k * (-eta * r_p - r_p * r_p) - (n - k) * (-eta * r_q + r_q * r_q)
    X = np.column_stack([np.ones_like(x), x])
    grad = X.T @ d1
    hess = (X * d2[:, None]).T @ X
    return ll, grad, hess


def _fit_probit(x, k, n, max_iter: int = 100):
    """Newton with backtracking; returns (c0, c1, loglik, hessian) or raises RuntimeError."""
    p_hat = np.clip((k + 0.5) / (n + 1.0), 1e-3, 1 - 1e-3)
    A = np.column_stack([np.ones_like(x), x])
    c = np.linalg.lstsq(A, special.ndtri(p_hat), rcond=None)[0]
    if not c[1] > 0:
        c = np.array([-np.mean(x) / max(np.std(x), 0.1), 1.0 / max(np.std(x), 0.1)])
    ll, g, H = _loglik_terms(c, x, k, n)
    for _ in range(max_iter):
        try:
            step = -np.linalg.solve(H, g)
        except np.linalg.LinAlgError:
            step = g * 1e-3
        if g @ step <= 0:  # not an ascent direction: fall back to the gradient
            step = g * 1e-3
        t = 1.0
        while t > 1e-12:
            cn = c + t * step
            lln, gn, Hn = _loglik_terms(cn, x, k, n)
            if np.isfinite(lln) and lln >= ll - 1e-12 * abs(ll):
                break
            t /= 2.0
        converged = np.max(np.abs(cn - c)) < 1e-12 * (1 + np.max(np.abs(c)))
        c, ll, g, H = cn, lln, gn, Hn
        if converged or np.max(np.abs(g)) < 1e-10:
            break
    if not (c[1] > 0 and np.all(np.isfinite(c))):
        raise RuntimeError("fragility fit did not converge (data may be separable: all zeros below and "
                           "all failures above some level)")
    return c, ll, H


@dataclass(frozen=True)
class Fragility:
    """A fitted lognormal fragility curve.

    theta : median capacity (units of the intensity measure)
    beta : lognormal standard deviation
    covariance : (2, 2) covariance of (ln theta, beta) from the observed information
    neg_log_likelihood : including the binomial constants
    """

    theta: float
    beta: float
    covariance: np.ndarray
    neg_log_likelihood: float
    intensity: np.ndarray = field(repr=False)
    failures: np.ndarray = field(repr=False)
    trials: np.ndarray = field(repr=False)
    bootstrap_samples: np.ndarray | None = field(default=None, repr=False)  # (B, 2): theta, beta

    @property
    def se_ln_theta(self) -> float:
        return float(np.sqrt(self.covariance[0, 0]))

    @property
    def se_beta(self) -> float:
        return float(np.sqrt(self.covariance[1, 1]))

    def probability(self, intensity):
        """P(failure | IM = intensity)."""
        x = np.asarray(intensity, dtype=float)
        with np.errstate(divide="ignore"):
            return special.ndtr((np.log(x) - np.log(self.theta)) / self.beta)[()]

    __call__ = probability

    def band(self, intensity, confidence: float = 0.95, method: str = "delta"):
        """(p, lower, upper) at ``intensity``.

        method : "delta" (normal band on z = (ln x - ln theta)/beta with gradient (-1/beta, -z/beta), mapped
            through Phi) | "bootstrap" (percentiles of the bootstrap curves; fit with ``bootstrap=B``)
        """
        x = np.asarray(intensity, dtype=float)
        p = self.probability(x)
        al = 1.0 - confidence
        if method == "delta":
            with np.errstate(divide="ignore"):
                z = (np.log(x) - np.log(self.theta)) / self.beta
            g0, g1 = -1.0 / self.beta, -z / self.beta
            c = self.covariance
            var = g0 * g0 * c[0, 0] + 2 * g0 * g1 * c[0, 1] + g1 * g1 * c[1, 1]
            half = special.ndtri(1 - al / 2) * np.sqrt(var)
            return p, special.ndtr(z - half)[()], special.ndtr(z + half)[()]
        if method == "bootstrap":
            if self.bootstrap_samples is None or len(self.bootstrap_samples) == 0:
                raise ValueError("no bootstrap samples: fit with fit_fragility(..., bootstrap=1000)")
            th, be = self.bootstrap_samples[:, 0], self.bootstrap_samples[:, 1]
            with np.errstate(divide="ignore"):
                curves = special.ndtr((np.log(x)[..., None] - np.log(th)) / be)
            return p, np.quantile(curves, al / 2, axis=-1)[()], np.quantile(curves, 1 - al / 2, axis=-1)[()]
        raise ValueError(f"band: method = {method!r}; allowed: delta, bootstrap")


def fit_fragility(intensity, failures, trials, *, bootstrap: int = 0, seed=None,
                  bootstrap_scheme: str = "binomial") -> Fragility:
    """Lognormal fragility by binomial maximum likelihood (Baker 2015, eq. 11).

    intensity : (n_levels,) intensity measure per level (> 0), e.g. PGA in g
    failures : (n_levels,) number of failed runs at each level
    trials : (n_levels,) runs at each level (or a scalar for all)
    bootstrap : number of bootstrap refits; enables ``band(method="bootstrap")``
    seed : seed of the bootstrap (int or SeedSequence)
    bootstrap_scheme : "binomial" (failures resampled ~ Binomial(trials, failures/trials) per level: for
        stripes of many runs) | "cases" (levels resampled with replacement: for one run per intensity, where the
        binomial scheme would redraw the same 0/1 every time). Resamples that cannot be fitted (no failure, all
        failures, separable) are left out of the band.
    """
    if bootstrap_scheme not in ("binomial", "cases"):
        raise ValueError(f"fit_fragility: bootstrap_scheme = {bootstrap_scheme!r}; allowed: binomial, cases")
    x = np.asarray(intensity, dtype=float).reshape(-1)
    k = np.asarray(failures, dtype=float).reshape(-1)
    n = np.broadcast_to(np.asarray(trials, dtype=float), x.shape).copy()
    if x.shape != k.shape:
        raise ValueError(f"intensity has {x.size} levels, failures {k.size}")
    if np.any(x <= 0) or np.any(~np.isfinite(x)):
        raise ValueError("fit_fragility: intensity must be finite and > 0 (lognormal model)")
    if np.any(k < 0) or np.any(k > n) or np.any(n < 1):
        raise ValueError("fit_fragility: need 0 <= failures <= trials and trials >= 1 at every level")
    lx = np.log(x)
    c, ll, H = _fit_probit(lx, k, n)
    const = np.sum(special.gammaln(n + 1) - special.gammaln(k + 1) - special.gammaln(n - k + 1))
    cov_c = np.linalg.inv(-H)
    J = np.array([[-1.0 / c[1], c[0] / c[1] ** 2], [0.0, -1.0 / c[1] ** 2]])  # d(ln theta, beta)/d(c0, c1)
    cov = J @ cov_c @ J.T
    boot = None
    if bootstrap:
        rng = np.random.default_rng(seed)
        out = []
        for _ in range(int(bootstrap)):
            if bootstrap_scheme == "cases":
                pick = rng.integers(0, x.size, x.size)
                lb, kb, nb = lx[pick], k[pick], n[pick]
                if kb.sum() == 0 or kb.sum() == nb.sum() or _separable(lb, kb, nb):
                    continue
            else:
                lb, kb, nb = lx, rng.binomial(n.astype(np.int64), k / n).astype(float), n
            try:
                cb, _, _ = _fit_probit(lb, kb, nb)
            except (RuntimeError, np.linalg.LinAlgError):
                continue
            out.append((np.exp(-cb[0] / cb[1]), 1.0 / cb[1]))
        boot = np.array(out).reshape(-1, 2)
    return Fragility(float(np.exp(-c[0] / c[1])), float(1.0 / c[1]), cov, float(-(ll + const)), x, k, n, boot)


def _separable(x, k, n) -> bool:
    """(Quasi-)complete separation: no level with a survivor lies above a level with a failure. The likelihood
    then grows without bound as beta -> 0, so there is no maximum-likelihood curve."""
    survived, failed = x[k < n], x[k > 0]
    return bool(survived.size and failed.size and np.max(survived) <= np.min(failed))


@dataclass(frozen=True)
class FragilityBound:
    """What runs without exceedance (or with nothing but exceedances) say about a monotone fragility curve.

    With no exceedance among the runs at intensity >= a (there are n(a) of them) and a fragility that does not
    decrease with intensity, P(no exceedance) <= (1 - p(a))^n(a); the one-sided ``confidence`` upper bound is
    p(a) <= 1 - (1 - confidence)^(1/n(a)) (0 of n: 1 - 0.05^(1/n) at 95 %). With every run at intensity <= a
    exceeding (m(a) of them), p(a) >= (1 - confidence)^(1/m(a)). Each run is taken as an independent trial at its
    intensity.

    kind : "upper" | "lower"
    levels : (n_levels,) the tried intensities, increasing
    runs : (n_levels,) n(a) (upper) or m(a) (lower) at each level
    bound : (n_levels,) the bound at each level
    """

    kind: str
    confidence: float
    levels: np.ndarray
    runs: np.ndarray
    bound: np.ndarray

    def __call__(self, intensity):
        """The bound at any intensity (NaN where the runs say nothing: above the largest tried intensity for an
        upper bound, below the smallest for a lower one)."""
        x = np.asarray(intensity, dtype=float)
        al = 1.0 - self.confidence
        runs = np.append(self.runs, 0) if self.kind == "upper" else np.insert(self.runs, 0, 0)
        if self.kind == "upper":  # n(x): the runs at the first tried level >= x and above
            n = runs[np.searchsorted(self.levels, x.reshape(-1), side="left")]
            out = np.where(n > 0, 1.0 - al ** (1.0 / np.maximum(n, 1)), np.nan)
        else:  # m(x): the runs at the last tried level <= x and below
            n = runs[np.searchsorted(self.levels, x.reshape(-1), side="right")]
            out = np.where(n > 0, al ** (1.0 / np.maximum(n, 1)), np.nan)
        return out.reshape(x.shape)[()]

    def describe(self, unit: str = "g", what: str = "intensity") -> str:
        """One sentence, e.g. 'P <= 0.283 (95 % one-sided) at intensity <= 0.21 g, and <= 0.95 at 0.5 g'."""
        c = f"{100 * self.confidence:g} % one-sided"
        if self.kind == "upper":
            return (f"P <= {self.bound[0]:.3g} ({c}) at {what} <= {self.levels[0]:.3g} {unit}, and <= "
                    f"{self.bound[-1]:.3g} at {self.levels[-1]:.3g} {unit}, the largest tried")
        return (f"P >= {self.bound[-1]:.3g} ({c}) at {what} >= {self.levels[-1]:.3g} {unit}, and >= "
                f"{self.bound[0]:.3g} at {self.levels[0]:.3g} {unit}, the smallest tried")


def fragility_bound(intensity, failed, *, confidence: float = 0.95) -> FragilityBound:
    """The one-sided binomial bound of ``FragilityBound`` from runs that all agree (none or all exceeded).

    intensity : (n_runs,) intensity of each run (> 0); failed : (n_runs,) 0/1 per run, all equal
    """
    x = np.asarray(intensity, dtype=float).reshape(-1)
    f = np.asarray(failed, dtype=float).reshape(-1) > 0.5
    if x.size == 0 or x.shape != f.shape:
        raise ValueError(f"fragility_bound: need one 0/1 per run, got {x.size} intensities and {f.size} outcomes")
    if f.any() and not f.all():
        raise ValueError("fragility_bound: some runs exceeded and some did not: fit the curve (fit_fragility)")
    levels = np.unique(x)
    al = 1.0 - confidence
    if not f.any():
        runs = np.array([int(np.sum(x >= a)) for a in levels])
        return FragilityBound("upper", confidence, levels, runs, 1.0 - al ** (1.0 / runs))
    runs = np.array([int(np.sum(x <= a)) for a in levels])
    return FragilityBound("lower", confidence, levels, runs, al ** (1.0 / runs))


FRAGILITY_STATUS = ("fitted", "no_exceedance", "all_exceed", "single_intensity", "separable", "fit_failed")


@dataclass(frozen=True)
class FragilityAssessment:
    """What a set of runs (one trial each) says about a lognormal fragility curve.

    status : one of FRAGILITY_STATUS; only "fitted" has ``fit`` (with bootstrap samples); "no_exceedance" and
        "all_exceed" have ``bound``
    message : one sentence for a report
    """

    status: str
    message: str
    exceedances: int
    trials: int
    fit: Fragility | None = None
    bound: FragilityBound | None = None

    @property
    def identifiable(self) -> bool:
        return self.status == "fitted"


def assess_fragility(intensity, failed, *, bootstrap: int = 200, seed=0, bound_confidence: float = 0.95,
                     unit: str = "g", what: str = "intensity") -> FragilityAssessment:
    """Fit the lognormal curve when the runs identify it, otherwise say why not and what can be said.

    intensity : (n_runs,) intensity per run (> 0); failed : (n_runs,) 0/1 per run (NaN runs are dropped)
    bootstrap : case-bootstrap refits for the fitted curve's band (``fit.band(..., method="bootstrap")``)
    seed : bootstrap seed (fixed by default, so that a report is a function of its runs)
    unit, what : the intensity's unit and name in the message ("g", "PGA")
    """
    x = np.asarray(intensity, dtype=float).reshape(-1)
    f = np.asarray(failed, dtype=float).reshape(-1)
    keep = np.isfinite(x) & np.isfinite(f) & (x > 0)
    x, f = x[keep], (f[keep] > 0.5).astype(float)
    k, n = int(f.sum()), int(f.size)
    if n == 0:
        return FragilityAssessment("fit_failed", "no runs with an intensity > 0", 0, 0)
    if k == 0:
        b = fragility_bound(x, f, confidence=bound_confidence)
        return FragilityAssessment("no_exceedance", f"not identifiable: 0 of {n} runs exceeded; "
                                   + b.describe(unit, what), k, n, bound=b)
    if k == n:
        b = fragility_bound(x, f, confidence=bound_confidence)
        return FragilityAssessment("all_exceed", f"not identifiable: all {n} runs exceeded; " + b.describe(unit, what),
                                   k, n, bound=b)
    if np.unique(x).size < 2:
        return FragilityAssessment("single_intensity", f"not identifiable: {k} of {n} runs exceeded, all at "
                                   f"{x[0]:.3g} {unit} (a curve needs two intensities)", k, n)
    ones = np.ones_like(x)
    if _separable(np.log(x), f, ones):
        lo, hi = np.max(x[f == 0]), np.min(x[f == 1])
        return FragilityAssessment("separable", f"not identifiable: {k} of {n} runs exceeded, none at or below "
                                   f"{lo:.3g} {unit} and every one at or above {hi:.3g} {unit} (the data allow a step "
                                   "anywhere in between)", k, n)
    try:
        fit = fit_fragility(x, f, ones, bootstrap=bootstrap, seed=seed, bootstrap_scheme="cases")
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        return FragilityAssessment("fit_failed", f"fit failed ({exc}); {k} of {n} runs exceeded", k, n)
    used = 0 if fit.bootstrap_samples is None else len(fit.bootstrap_samples)
    return FragilityAssessment("fitted", f"{k} of {n} runs exceeded; median {fit.theta:.3g} {unit}, beta "
                               f"{fit.beta:.3g} ({used} of {bootstrap} bootstrap resamples fitted)", k, n, fit=fit)


def group_by_intensity(intensity, failed, *, valid=None, decimals: int | None = 6, bins=None):
    """Group runs by intensity level: (levels, failures, trials) for ``fit_fragility``.

    intensity : (n_runs,) intensity per run (ndarray or DataArray along the run dim)
    failed : (n_runs,) bool or 0/1 per run (e.g. ``lwrrd.max("time") > 0.02``); NaN entries are dropped
    valid : (n_runs,) bool, runs to keep (e.g. ``status == ok``); a comparison turns NaN into False, so pass
        this (or a float ``failed`` with NaN) to leave failed simulations out
    decimals : levels are the unique intensities rounded to this many decimals (multiple-stripe analysis)
    bins : alternatively, bin edges; each bin's level is the geometric mean of its runs' intensities
    """
    x = np.asarray(intensity.values if _is_xarray(intensity) else intensity, dtype=float).reshape(-1)
    f = np.asarray(failed.values if _is_xarray(failed) else failed, dtype=float).reshape(-1)
    keep = np.isfinite(x) & np.isfinite(f)
    if valid is not None:
        keep &= np.asarray(valid.values if _is_xarray(valid) else valid, dtype=bool).reshape(-1)
    x, f = x[keep], f[keep] > 0.5
    if bins is not None:
        idx = np.digitize(x, np.asarray(bins, dtype=float))
        levels, fails, trials = [], [], []
        for i in np.unique(idx):
            m = idx == i
            levels.append(float(np.exp(np.mean(np.log(x[m])))))
            fails.append(int(f[m].sum()))
            trials.append(int(m.sum()))
        return np.array(levels), np.array(fails), np.array(trials)
    key = np.round(x, decimals) if decimals is not None else x
    levels, inv = np.unique(key, return_inverse=True)
    fails = np.bincount(inv, weights=f.astype(float), minlength=len(levels)).astype(int)
    trials = np.bincount(inv, minlength=len(levels))
    return levels, fails, trials


@dataclass(frozen=True)
class StripeFragility:
    """A multi-stripe fragility: runs at a few fixed intensities (stripes), many runs each (Baker 2015, sec. 4).

    levels, failures, trials : (n_stripes,) per stripe
    status : one of FRAGILITY_STATUS ("fitted": ``fit`` holds the binomial MLE with its bootstrap samples)
    message : one sentence for a table or a figure
    """

    levels: np.ndarray
    failures: np.ndarray
    trials: np.ndarray
    status: str
    message: str
    fit: Fragility | None = None

    def fraction(self) -> np.ndarray:
        return self.failures / self.trials

    def band(self, intensity, confidence: float = 0.90):
        """(p, lower, upper) of the fitted curve with its bootstrap band (percentiles of the refitted curves)."""
        if self.fit is None:
            raise ValueError(f"no fitted curve ({self.status}): {self.message}")
        return self.fit.band(intensity, confidence, method="bootstrap")


def fit_stripes(intensity, failed, *, valid=None, bootstrap: int = 1000, seed=0, decimals: int = 6,
                unit: str = "g") -> StripeFragility:
    """Lognormal fragility of per-run outcomes at a few intensity stripes: binomial MLE (Baker 2015, eq. 11)
    with the binomial (parametric) bootstrap per stripe, which suits stripes of many runs.

    intensity : (n_runs,) stripe intensity of each run (> 0); runs at intensity 0 are left out (no curve value)
    failed : (n_runs,) 0/1 (or bool) per run; NaN entries are dropped
    valid : (n_runs,) bool, runs to keep (e.g. status == ok)
    Where the stripes cannot identify a curve (no failure, all failures, separable stripes) the status says
    why and ``fit`` is None.
    """
    x = np.asarray(intensity, dtype=float).reshape(-1)
    f = np.asarray(failed, dtype=float).reshape(-1)
    keep = np.isfinite(x) & (x > 0) & np.isfinite(f)
    if valid is not None:
        keep &= np.asarray(valid, dtype=bool).reshape(-1)
    levels, k, n = group_by_intensity(x[keep], f[keep], decimals=decimals)
    k, n = k.astype(float), n.astype(float)
    total, fails = int(n.sum()), int(k.sum())
    if total == 0:
        return StripeFragility(levels, k, n, "fit_failed", "no runs with an intensity > 0")
    if fails == 0:
        return StripeFragility(levels, k, n, "no_exceedance", f"not identifiable: 0 of {total} runs exceeded")
    if fails == total:
        return StripeFragility(levels, k, n, "all_exceed", f"not identifiable: all {total} runs exceeded")
    if levels.size < 2:
        return StripeFragility(levels, k, n, "single_intensity", f"not identifiable: one stripe "
                               f"({levels[0]:.3g} {unit})")
    if _separable(np.log(levels), k, n):
        return StripeFragility(levels, k, n, "separable", "not identifiable: every stripe below "
                               f"{np.min(levels[k > 0]):.3g} {unit} has no failure and every one from it up fails "
                               "completely (a step anywhere in between fits)")
    try:
        fit = fit_fragility(levels, k, n, bootstrap=bootstrap, seed=seed, bootstrap_scheme="binomial")
    except (RuntimeError, np.linalg.LinAlgError) as exc:
        return StripeFragility(levels, k, n, "fit_failed", f"fit failed ({exc})")
    used = 0 if fit.bootstrap_samples is None else len(fit.bootstrap_samples)
    return StripeFragility(levels, k, n, "fitted", f"{fails} of {total} runs exceeded; median {fit.theta:.3g} "
                           f"{unit}, beta {fit.beta:.3g} ({used} of {bootstrap} bootstrap refits)", fit)
