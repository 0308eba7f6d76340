"""Variance shares of a crossed design (tbcstudy.stochastic.variance) on the Ishigami function, whose
Hoeffding-Sobol components are known in closed form (Ishigami & Homma 1990; Saltelli et al. 2008, sec. 4.9):
Y = sin X1 + a sin^2 X2 + b X3^4 sin X1, X_i ~ U(-pi, pi)."""

import itertools
import math

import numpy as np
import pytest

from tbcstudy.stochastic.variance import variance_shares

A, B = 7.0, 0.1
TRUE = {(0,): 0.5 * (1 + B * math.pi**4 / 5) ** 2, (1,): A * A / 8, (2,): 0.0,
        (0, 2): 8 * B * B * math.pi**8 / 225}
TOTAL_VAR = A * A / 8 + B * math.pi**4 / 5 + B * B * math.pi**8 / 18 + 0.5


def ishigami(x1, x2, x3):
    return np.sin(x1) + A * np.sin(x2) ** 2 + B * x3**4 * np.sin(x1)


def _legendre(n):
    z, w = np.polynomial.legendre.leggauss(n)
    return math.pi * z, w / w.sum()


def _true(s):
    return TRUE.get(s, 0.0)


def test_closed_form_components_sum_to_the_ishigami_variance():
    assert sum(TRUE.values()) == pytest.approx(TOTAL_VAR, rel=1e-14)


def test_quadrature_on_every_axis_reproduces_the_ishigami_components():
    # 40-point Gauss-Legendre integrates sin, sin^2 and x^4 sin x on [-pi, pi] to rounding
    x, w = _legendre(40)
    y = ishigami(*np.meshgrid(x, x, x, indexing="ij"))
    r = variance_shares(y, names=("x1", "x2", "x3"), random=(False, False, False), weights=(w, w, w))
    for s, c in zip(r.subsets, r.components, strict=True):
        assert c == pytest.approx(_true(s), abs=1e-9 * TOTAL_VAR)
    assert r.variance == pytest.approx(TOTAL_VAR, rel=1e-10)
    np.testing.assert_allclose(r.first_order, [TRUE[(0,)] / TOTAL_VAR, TRUE[(1,)] / TOTAL_VAR, 0.0], atol=1e-10)
    assert r.first_order[0] == pytest.approx(0.3139, abs=1e-4)   # the tabulated indices
    assert r.first_order[1] == pytest.approx(0.4424, abs=1e-4)
    assert r.total[2] == pytest.approx(0.2437, abs=1e-4)
    assert r.share(("x1", "x3")) == pytest.approx(TRUE[(0, 2)] / TOTAL_VAR, abs=1e-10)


def test_random_axes_give_unbiased_components_where_the_empirical_anova_is_biased():
    # x1 on a quadrature rule, x2 and x3 as K = 5 random draws each (the campaign's magnitude x wave x
    # irregularity design). Over 2000 independent designs the mean of each estimated component lies within
    # 4 standard errors of the closed form; the uncorrected V_{x1} carries V_{x1,x3} / K of noise, which is
    # far outside that (so the test would fail without the correction).
    x, w = _legendre(30)
    rng = np.random.default_rng(12)
    k = 5
    est, raw = [], []
    for _ in range(2000):
        x2, x3 = rng.uniform(-math.pi, math.pi, (2, k))
        y = ishigami(*np.meshgrid(x, x2, x3, indexing="ij"))
        r = variance_shares(y, names=("m", "w", "i"), random=(False, True, True), weights=(w, None, None))
        est.append(r.components)
        raw.append(r.raw)
    est, raw = np.array(est), np.array(raw)
    subsets = r.subsets
    for i, s in enumerate(subsets):
        se = est[:, i].std(ddof=1) / math.sqrt(len(est))
        assert abs(est[:, i].mean() - _true(s)) < 4 * se + 1e-12, (s, est[:, i].mean(), _true(s), se)
    i1 = subsets.index((0,))
    se_raw = raw[:, i1].std(ddof=1) / math.sqrt(len(raw))
    bias = TRUE[(0, 2)] / k
    assert raw[:, i1].mean() - TRUE[(0,)] == pytest.approx(bias, abs=4 * se_raw)
    assert bias > 6 * se_raw


def test_the_standard_error_of_the_design_mean_matches_its_scatter_over_designs():
    # magnitude-like x1 on quadrature, x2 and x3 as K = 6 and 4 random draws: the stated standard error of the
    # design's mean (sigma2_2 / 6 + sigma2_3 / 4 + sigma2_23 / 24; the x1 terms integrate out) agrees with the
    # scatter of the mean over 3000 designs, and the mean itself is unbiased (closed-form E[Y] = a / 2)
    x, w = _legendre(30)
    rng = np.random.default_rng(5)
    means, stated = [], []
    for _ in range(3000):
        x2, x3 = rng.uniform(-math.pi, math.pi, 6), rng.uniform(-math.pi, math.pi, 4)
        r = variance_shares(ishigami(*np.meshgrid(x, x2, x3, indexing="ij")), names=("m", "w", "i"),
                            random=(False, True, True), weights=(w, None, None))
        means.append(r.mean)
        stated.append(r.mean_standard_error)
    means = np.array(means)
    true_se = math.sqrt(TRUE[(1,)] / 6 + TRUE[(2,)] / 4)       # the Ishigami x2-x3 interaction is 0
    assert means.std(ddof=1) == pytest.approx(true_se, rel=0.05)
    assert np.mean(stated) == pytest.approx(true_se, rel=0.1)
    assert abs(means.mean() - A / 2) < 4 * true_se / math.sqrt(len(means))


def test_additive_function_has_no_interaction_and_total_equals_first_order():
    rng = np.random.default_rng(3)
    g1, g2 = rng.normal(size=7), rng.normal(size=9)
    y = g1[:, None] + 2.0 * g2[None, :]
    r = variance_shares(y, names=("a", "b"), random=(False, True))
    assert r.share(("a", "b")) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(r.first_order, r.total, atol=1e-12)
    # exact axis: its population variance; random axis: the unbiased sample variance
    assert r.components[0] == pytest.approx(np.var(g1), rel=1e-12)
    assert r.components[1] == pytest.approx(4.0 * np.var(g2, ddof=1), rel=1e-12)


def test_bootstrap_intervals_are_seeded_and_bracket_the_estimate():
    x, w = _legendre(9)
    rng = np.random.default_rng(5)
    x2, x3 = rng.uniform(-math.pi, math.pi, (2, 12))
    y = ishigami(*np.meshgrid(x, x2, x3, indexing="ij"))
    a = variance_shares(y, names=("m", "w", "i"), random=(False, True, True), weights=(w, None, None),
                        bootstrap=300, seed=1)
    b = variance_shares(y, names=("m", "w", "i"), random=(False, True, True), weights=(w, None, None),
                        bootstrap=300, seed=1)
    np.testing.assert_array_equal(a.bootstrap, b.bootstrap)
    iv = a.interval(0.90)
    assert iv["first_order"].shape == (3, 2)
    assert np.all(iv["first_order"][:, 0] <= iv["first_order"][:, 1])
    # the exact axis is not resampled: its own share moves only through the total variance
    assert iv["first_order"][0, 0] < a.first_order[0] < iv["first_order"][0, 1]


@pytest.mark.parametrize("bad", ["nan", "one_draw", "unequal_random_weights"])
def test_bad_designs_are_refused_with_the_axis_named(bad):
    y = np.ones((3, 4))
    kw = {"names": ("m", "seed"), "random": (False, True)}
    if bad == "nan":
        y[1, 2] = np.nan
        match = "non-finite"
    elif bad == "one_draw":
        y = np.ones((3, 1))
        match = "'seed' needs >= 2 draws"
    else:
        kw["weights"] = (None, [0.1, 0.2, 0.3, 0.4])
        match = "'seed' needs >= 2 draws of equal weight"
    with pytest.raises(ValueError, match=match):
        variance_shares(y, **kw)


def test_subsets_cover_every_interaction_once():
    r = variance_shares(np.arange(24.0).reshape(2, 3, 4), names=("a", "b", "c"), random=(False, False, False))
    assert set(r.subsets) == {s for k in (1, 2, 3) for s in itertools.combinations(range(3), k)}
