"""The estimators of the issue-16 campaigns: the Gauss rule of the magnitude law against numerical quadrature,
and the multi-stripe fragility fit with its bootstrap band on synthetic stripes of known theta and beta."""

import math

import numpy as np
import pytest
from scipy import integrate, special

from tbcstudy.stochastic import TruncatedGutenbergRichter, point_estimates
from tbcstudy.stochastic.fragility import fit_stripes


@pytest.mark.parametrize("b", [0.8, 1.0, 1.2])
def test_nine_point_gauss_rule_of_the_gr_law_integrates_degree_17_as_adaptive_quadrature(b):
    # the reference is scipy's adaptive quadrature of x^k f(x) on [6, 9], independent of the closed-form
    # moments the rule is built from; (x - 7.5)^k keeps the integrand's digits (x^17 alone loses them)
    g = TruncatedGutenbergRichter(6.0, 9.0, b)
    x, w = point_estimates(g, 9, "gauss")
    for k in range(18):
        ref, err = integrate.quad(lambda m, k=k: (m - 7.5) ** k * g.pdf(m), 6.0, 9.0, epsabs=0, epsrel=1e-13,
                                  limit=200)
        assert np.sum(w * (x - 7.5) ** k) == pytest.approx(ref, rel=1e-10, abs=1e-13 * 1.5**k)
    # degree 18 is not integrated exactly: the rule has 9 points, not more
    ref18 = integrate.quad(lambda m: (m - 7.5) ** 18 * g.pdf(m), 6.0, 9.0, epsabs=0, epsrel=1e-13, limit=200)[0]
    assert abs(np.sum(w * (x - 7.5) ** 18) / ref18 - 1) > 1e-6


def _stripes(theta, beta, levels, n, rng):
    p = special.ndtr(np.log(levels / theta) / beta)
    k = rng.binomial(n, p)
    x = np.repeat(levels, n)
    failed = np.concatenate([np.r_[np.ones(kk), np.zeros(n - kk)] for kk in k])
    return x, failed


def test_multi_stripe_fit_recovers_known_theta_and_beta_from_many_runs():
    levels = np.linspace(0.1, 1.0, 10)
    x, failed = _stripes(0.45, 0.4, levels, 4000, np.random.default_rng(7))
    r = fit_stripes(x, failed, bootstrap=0)
    assert r.status == "fitted"
    np.testing.assert_array_equal(r.trials, 4000)
    assert r.fit.theta == pytest.approx(0.45, rel=0.01)
    assert r.fit.beta == pytest.approx(0.4, rel=0.03)


def test_bootstrap_90_percent_band_of_eight_stripes_of_40_covers_the_true_curve_near_its_rate():
    # the campaign's design (8 stripes 0.1-1.0 g, 40 runs each): over 80 synthetic campaigns the 90 % band
    # at the median and at 0.7 g holds the true probability in 90 % +- 3 binomial standard errors of them
    levels = np.linspace(0.1, 1.0, 8)
    theta, beta = 0.45, 0.4
    rng = np.random.default_rng(11)
    at = np.array([theta, 0.7])
    truth = special.ndtr(np.log(at / theta) / beta)
    hits, fitted = np.zeros(2), 0
    for i in range(80):
        x, failed = _stripes(theta, beta, levels, 40, rng)
        r = fit_stripes(x, failed, bootstrap=250, seed=i)
        if r.status != "fitted":
            continue
        fitted += 1
        _, lo, hi = r.band(at, 0.90)
        hits += (lo <= truth) & (truth <= hi)
    assert fitted == 80
    rate = hits / fitted
    tol = 3 * math.sqrt(0.9 * 0.1 / fitted)
    assert np.all(np.abs(rate - 0.90) < tol), rate


def test_stripes_that_separate_or_never_fail_are_reported_not_fitted():
    levels = np.array([0.1, 0.2, 0.3])
    x = np.repeat(levels, 5)
    r = fit_stripes(x, (x > 0.15).astype(float))
    assert r.status == "separable" and r.fit is None and "0.2 g" in r.message
    assert fit_stripes(x, np.zeros_like(x)).status == "no_exceedance"
    assert fit_stripes(x, np.ones_like(x)).status == "all_exceed"
    with pytest.raises(ValueError, match="no fitted curve"):
        r.band(0.2)


def test_runs_at_zero_intensity_and_invalid_runs_are_left_out():
    x = np.array([0.0, 0.0, 0.2, 0.2, 0.4, 0.4, 0.4])
    failed = np.array([1, 1, 0, 1, 1, 0, 1], dtype=float)
    valid = np.array([True] * 6 + [False])
    r = fit_stripes(x, failed, valid=valid, bootstrap=0)
    np.testing.assert_array_equal(r.levels, [0.2, 0.4])
    np.testing.assert_array_equal(r.trials, [2, 2])
    np.testing.assert_array_equal(r.failures, [1, 1])
