"""Issue 5 acceptance: the Welch PSD of the stationary part of the ground motion, averaged over 200 seeds, is
within 10 % of the Clough-Penzien target between 0.5 and 20 Hz, for every site class and both the
horizontal and the vertical (S0z = 0.218 S0y) spectrum.

Tolerance: 200 seeds x 120 s with 10 s Welch segments give ~4600 segment averages per bin, a relative
standard error of ~1.5 %; the maximum over ~200 bins then stays well below 10 % (measured: <= 3.2 %).
"""

import numpy as np
import pytest
from scipy import signal

from tbcstudy.core.excitation import ground_motion as gm
from tbcstudy.core.model.build import read_site

DT = 0.01
N = 12000


@pytest.mark.parametrize("site", ["I", "II", "III", "IV"])
def test_ground_motion_welch_psd_matches_clough_penzien(site):
    horizontal = gm.CloughPenzien.for_site(read_site(site), omega_f_ratio=0.1)
    vertical = gm.CloughPenzien.for_site(read_site(site), omega_f_ratio=0.1, S0_m2_per_s3=0.218)
    for model in (horizontal, vertical):
        est = 0.0
        for seed in range(200):
            x = gm.stationary_samples(model, N, DT, np.random.default_rng(np.random.SeedSequence(seed)),
                                      cutoff_rad_per_s=2 * np.pi * 30.0)
            f, p = signal.welch(x, fs=1 / DT, nperseg=1000)
            est = est + p / 200
        sel = (f >= 0.5) & (f <= 20.0)
        ratio = est[sel] / (2 * np.pi) / model.psd(2 * np.pi * f[sel])  # per Hz -> per rad/s
        print(site, model.S0_m2_per_s3, "max |ratio - 1| =", np.abs(ratio - 1).max())
        assert np.abs(ratio - 1).max() < 0.10


def test_stationary_variance_equals_band_integral():
    model = gm.CloughPenzien.for_site(read_site("II"), 0.15)
    top = 2 * np.pi * 30.0
    x = gm.stationary_samples(model, N, DT, np.random.default_rng(3), cutoff_rad_per_s=top, n_samples=200)
    assert x.var(axis=-1).mean() == pytest.approx(model.band_variance((0.0, top)), rel=0.03)
