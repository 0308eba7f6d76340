"""Regression of workflows/fig11_rig.py --smoke (seed Sec. 4.1 rig): pinned wheel-force peaks.

The numbers were printed by the workflow on 2026-12-14; a change beyond 2 % means the vehicle, the contact or
the sine excitation changed behaviour and must be explained.
"""

import importlib.util
from pathlib import Path

import pytest

WORKFLOW = Path(__file__).resolve().parents[2] / "workflows" / "fig11_rig.py"
# 0.5 Hz re-pinned 144.297 -> 148.765 for the secondary's bump stops and pendulum stiffness (on by default) and
# the re-sourced c1z, c2z and car-body CG height (0.8 Hz moved 109.125 -> 108.663, within the 2 %)
# 0.3.0 (the rail's local dynamics under each wheel, the flange on its normal, the stops): 0.8 Hz 109.125 -> 158.559,
# 0.5 Hz 148.765 -> 170.844 kN (the smoke run's peaks include the first seconds on the local track)
# 0.4.0: re-pinned 158.559 -> 109.084 and 170.844 -> 148.846 kN. 0.3.0's numbers were not a solution: the standing
# train's local-track iteration never converged (92 % of the steps at the Newton cap, residual 0.2); with the
# iteration's backtracking every step converges, and the peaks return to within 0.1 % of 0.2.0's rigid-rail ones
PINNED = {"peak_vertical_force_kN_0.8Hz": 109.084, "peak_vertical_force_kN_0.5Hz": 148.846}


@pytest.mark.slow
def test_fig11_rig_smoke_reproduces_pinned_wheel_force_peaks(tmp_path):
    spec = importlib.util.spec_from_file_location("fig11_rig", WORKFLOW)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.run(smoke=True, out=tmp_path)
    for key, value in PINNED.items():
        assert out[key] == pytest.approx(value, rel=0.02), key
    assert (tmp_path / "fig11_rig_smoke.png").exists()
