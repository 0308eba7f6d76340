"""Issue 5 acceptance: each component's peak |a| equals its pga_g * 9.80665 to 1e-12 relative, after the
baseline correction (the scaling is applied last; it is linear, so it keeps the correction)."""

import numpy as np
import pytest

from tbcstudy.core.excitation import ground_motion as gm
from tbcstudy.core.model.build import build_model, read_envelope, read_site

PGA_G = np.array([0.41, 0.41, 0.17])


@pytest.mark.parametrize("site", ["I", "II", "III", "IV"])
@pytest.mark.parametrize("seed", [0, 1, 17])
def test_ground_motion_pga_matches_target_exactly(site, seed):
    st = read_site(site)
    rec = gm.clough_penzien_record(omega_g=st.omega_g_rad_per_s, zeta_g=st.zeta_g, omega_f_ratio=0.1,
                                   pga_m_per_s2=PGA_G * 9.80665, dt_s=0.002, duration_s=20.0, seed=seed,
                                   constants=read_envelope())
    peak = np.abs(rec.acceleration).max(axis=0)
    np.testing.assert_allclose(peak, PGA_G * 9.80665, rtol=1e-12, atol=0)


def test_scenario_motion_reaches_target_pga_on_the_run_axis(make_scenario):
    # 6 s run, earthquake from t = 0.5 s: the peak (near 2.2 s after the start) lies inside the run
    s = make_scenario(earthquake={"start": 0.5}, solver={"duration_s": 6.0})
    m = build_model(s).ground_motion()
    np.testing.assert_allclose(np.abs(m.acceleration).max(axis=0), PGA_G * 9.80665, rtol=1e-12, atol=0)


def test_zero_pga_component_is_zero():
    rec = gm.clough_penzien_record(omega_g=15.71, zeta_g=0.72, omega_f_ratio=0.1,
                                   pga_m_per_s2=[0.0, 3.0, 0.0], dt_s=0.01, duration_s=20.0, seed=1,
                                   constants=read_envelope())
    assert not np.any(rec.acceleration[:, [0, 2]]) and not np.any(rec.displacement[:, [0, 2]])
