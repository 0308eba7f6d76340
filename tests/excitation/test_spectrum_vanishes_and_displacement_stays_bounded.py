"""Issue 5 acceptance: the Clough-Penzien spectrum vanishes at omega -> 0 (like omega^4, so no displacement
drift is built into the process) and the baseline-corrected displacement stays bounded: back at rest at the
end of the record, small over the quiet tail, a few decimetres at most."""

import numpy as np
import pytest

from tbcstudy.core.excitation import ground_motion as gm
from tbcstudy.core.model.build import read_envelope, read_site


@pytest.mark.parametrize("site", ["I", "II", "III", "IV"])
def test_clough_penzien_spectrum_vanishes_like_omega4_at_zero(site):
    m = gm.CloughPenzien.for_site(read_site(site), 0.1)
    assert m.psd(0.0) == 0.0
    w = np.array([1e-4, 1e-3, 1e-2])
    ratio = m.psd(w) / w ** 4
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-3)
    assert m.psd(1e-3) < 1e-10 * m.psd(m.omega_g_rad_per_s)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_baseline_corrected_displacement_stays_bounded(seed):
    kw = {"omega_g": 15.71, "zeta_g": 0.72, "omega_f_ratio": 0.1, "pga_m_per_s2": [4.0, 4.0, 1.7],
          "dt_s": 0.002, "duration_s": 20.0, "seed": seed, "constants": read_envelope()}
    rec = gm.clough_penzien_record(**kw)
    raw = gm.clough_penzien_record(**kw, baseline=False)
    d, v = rec.displacement, rec.velocity
    dmax = np.abs(d).max(axis=0)
    # at rest at the end (the constraints of the correction): velocity and displacement ~ rounding
    assert np.all(np.abs(v[-1]) < 1e-12) and np.all(np.abs(d[-1]) < 1e-12 * np.maximum(dmax, 1.0))
    # the last 5 s (envelope < 5 % of its peak) hold little displacement: no drift
    tail = rec.t_s > 15.0
    assert np.all(np.abs(d[tail]).max(axis=0) < 0.5 * dmax)
    # bounded: a few decimetres at 0.41 g on site II; without the correction the record ends moving and
    # displaced (the drift the correction removes)
    assert np.all(dmax < 0.5)
    assert np.all(np.abs(raw.velocity[-1]) > 1e-3) and np.all(np.abs(raw.displacement[-1]) > 1e-2)
    print(seed, "max |d| corrected", dmax, "uncorrected end", raw.displacement[-1])


def test_correction_keeps_the_motion_starting_from_rest():
    rec = gm.clough_penzien_record(omega_g=11.42, zeta_g=0.8, omega_f_ratio=0.2, pga_m_per_s2=[3.0, 3.0, 1.0],
                                   dt_s=0.005, duration_s=20.0, seed=4, constants=read_envelope())
    assert np.all(rec.acceleration[0] == 0.0) and np.all(rec.velocity[0] == 0.0)
