"""Weighted moments along the run dimension (seed eq. 38-39), numpy and xarray (eager and dask-chunked)."""

import math

import numpy as np
import pytest

from tbcstudy.stochastic import TruncatedGutenbergRichter, central_from_raw, moments, point_estimates, raw_from_central


def test_pem_moments_of_lognormal_response_match_closed_forms():
    # X = exp(0.5 Y) through the 9-point GH rule: verification.md C 2.1 (mean exact, kurtosis to 3e-5)
    from tbcstudy.stochastic import gauss_hermite_standard

    y, p = gauss_hermite_standard(9)
    m = moments(np.exp(0.5 * y), p)
    s2 = 0.25
    assert m.mean == pytest.approx(math.exp(s2 / 2), rel=1e-15)
    assert m.variance == pytest.approx((math.exp(s2) - 1) * math.exp(s2), rel=3e-10)
    assert m.skewness == pytest.approx((math.exp(s2) + 2) * math.sqrt(math.exp(s2) - 1), rel=1e-6)
    kurt = math.exp(4 * s2) + 2 * math.exp(3 * s2) + 3 * math.exp(2 * s2) - 3  # Pearson
    assert m.kurtosis == pytest.approx(kurt, rel=5e-5)
    assert m.kurtosis == pytest.approx(8.898159083533917, rel=1e-12)


def test_gauss_design_moments_of_the_magnitude_are_exact():
    g = TruncatedGutenbergRichter()
    x, w = point_estimates(g, 9, "gauss")
    m = moments(x, w)
    np.testing.assert_allclose(m.central[2:], [g.central_moment(q) for q in (2, 3, 4)], rtol=1e-11)
    np.testing.assert_allclose(m.raw, [g.moment(q) for q in range(5)], rtol=1e-13)
    assert m.central[0] == 1 and m.central[1] == 0


def test_moments_are_per_time_point_and_equal_weights_by_default():
    rng = np.random.default_rng(3)
    v = rng.normal(size=(7, 50))
    m = moments(v)
    np.testing.assert_allclose(m.mean, v.mean(axis=0), rtol=1e-14)
    np.testing.assert_allclose(m.variance, v.var(axis=0), rtol=1e-13)
    m2 = moments(v.T, axis=1)
    np.testing.assert_allclose(m2.central, m.central, rtol=1e-14)


def test_raw_and_central_moment_conversions_are_inverse():
    g = TruncatedGutenbergRichter()
    raw = np.array([g.moment(q) for q in range(5)])
    cen = central_from_raw(raw)
    assert cen[2] == pytest.approx(g.var(), rel=1e-9)  # cancellation: 6.4^4 vs 0.23
    np.testing.assert_allclose(raw_from_central(g.mean(), cen), raw, rtol=1e-13)


def test_failed_runs_propagate_nan_unless_skipna():
    v = np.array([[1.0, 2.0], [3.0, np.nan], [5.0, 6.0]])
    m = moments(v)
    assert np.isnan(m.mean[1]) and m.mean[0] == pytest.approx(3.0)
    assert moments(v, skipna=True).mean[1] == pytest.approx(4.0)


def _dataset():
    xr = pytest.importorskip("xarray")
    rng = np.random.default_rng(11)
    v = rng.lognormal(size=(9, 400, 3))
    da = xr.DataArray(v, dims=("run", "time", "wheel"), coords={"time": np.arange(400) * 1e-3},
                      attrs={"units": "m", "long_name": "lateral wheel-rail relative displacement"})
    w = xr.DataArray(point_estimates(TruncatedGutenbergRichter(), 9)[1], dims=["run"])
    return xr, da, w


def test_moments_along_a_dask_chunked_run_dimension_equal_the_eager_result():
    xr, da, w = _dataset()
    eager = moments(da, w, dim="run")
    lazy = moments(da.chunk({"run": 1, "time": 100}), w.chunk({"run": 1}), dim="run")
    assert lazy["central_moment"].chunks is not None  # still lazy
    lazy = lazy.compute()
    for name in ("mean", "std", "skewness", "kurtosis", "central_moment", "raw_moment"):
        # equal up to summation order (dask sums run chunks pairwise)
        np.testing.assert_allclose(lazy[name].values, eager[name].values, rtol=1e-10, atol=0)
    assert list(eager["moment"].values) == [0, 1, 2, 3, 4]
    assert eager["mean"].attrs["units"] == "m"
    np.testing.assert_allclose(eager["central_moment"].values,
                               moments(da.values, w.values).central, rtol=1e-13)


def test_moments_of_a_dataset_prefix_each_variable():
    xr, da, w = _dataset()
    ds = xr.Dataset({"lwrrd": da, "other": da * 2})
    out = moments(ds, w)
    assert {"lwrrd_mean", "other_std", "lwrrd_central_moment"} <= set(out.data_vars)
    np.testing.assert_allclose(out["other_std"], 2 * out["lwrrd_std"], rtol=1e-14)


def test_stochastic_layer_imports_neither_xarray_nor_the_solver_for_numpy_users():
    import subprocess
    import sys

    code = ("import sys, numpy as np, tbcstudy.stochastic as s; s.moments(np.ones((3, 2)));"
            "s.point_estimates(s.TruncatedGutenbergRichter()); s.attenuation_pga(7.0);"
            "bad = [m for m in sys.modules if m.split('.')[0] in ('xarray', 'dask', 'matplotlib', 'zarr') "
            "or (m.startswith('tbcstudy.') and m.split('.')[1] not in ('stochastic', 'params', '_version'))]; "
            "print(bad); sys.exit(1 if bad else 0)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
