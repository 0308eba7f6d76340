"""blocked_moments (the analysis' reader of stores larger than memory) equals moments of the whole array."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

from tbcstudy.stochastic import blocked_moments, moments


@settings(max_examples=40, deadline=None)
@given(n=hs.integers(2, 30), block=hs.integers(1, 31), seed=hs.integers(0, 2**31 - 1))
def test_moments_read_by_blocks_of_runs_equal_the_whole_read(n, block, seed):
    rng = np.random.default_rng(seed)
    v = rng.lognormal(0.0, 0.5, size=(n, 7, 3)) * 1e-2 + 5e-3
    w = rng.uniform(0.1, 1.0, n)
    blocks = [slice(i, min(i + block, n)) for i in range(0, n, block)]
    whole = moments(v, w, order=4, axis=0)
    parts = blocked_moments(lambda b: v[b], blocks, w, order=4)
    for attr in ("mean", "std", "skewness", "kurtosis"):
        np.testing.assert_allclose(getattr(parts, attr), getattr(whole, attr), rtol=1e-10, atol=1e-14, err_msg=attr)


def test_nan_in_one_run_makes_that_time_nan_as_the_whole_read_does():
    v = np.ones((4, 5))
    v[2, 3] = np.nan
    m = blocked_moments(lambda b: v[b], [slice(0, 2), slice(2, 4)], np.ones(4))
    assert np.isnan(m.mean[3]) and np.isnan(m.std[3]) and np.all(np.isfinite(m.mean[[0, 1, 2, 4]]))


def test_blocks_that_miss_runs_are_refused():
    with pytest.raises(ValueError, match="3 weights for 2 runs"):
        blocked_moments(lambda b: np.ones((b.stop - b.start, 2)), [slice(0, 2)], np.ones(3))
