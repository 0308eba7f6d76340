"""The solver's workflows run with --smoke and print their numbers (DESIGN.md 10: examples are tests)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _run(script, *args, tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "workflows" / script), "--smoke", *args],
                         capture_output=True, text=True, timeout=900, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    vals = {}
    for line in out.stdout.splitlines():
        if ": " in line:
            k, v = line.split(": ", 1)
            vals[k.strip()] = v.split()[0]
    return vals


def test_bench_solver_smoke_prints_its_metrics(tmp_path):
    v = _run("bench_solver.py", "--scheme", "zhai", "--no-startup", tmp_path=tmp_path)
    for key in ("n_dof", "steps", "iterations_per_step", "wall_time_s", "realtime_factor", "peak_memory_MiB",
                "cost_structure_us_per_step", "cost_contact_us_per_step", "cost_solve_us_per_step"):
        assert key in v
    # every part costs something, and the timed parts plus the rest account for the measured total
    parts = {k: float(x) for k, x in v.items() if k.startswith("cost_") and k != "cost_total_us_per_step"}
    assert all(x >= 0.0 for x in parts.values()) and parts["cost_contact_us_per_step"] > 0.0
    assert sum(parts.values()) >= 0.99 * float(v["cost_total_us_per_step"])
    assert v["status"] == "ok"
    assert int(v["n_dof"]) == 152 + int(v["n_modes"])


def test_fig13_smoke_reproduces_pinned_indices_without_derailment(tmp_path):
    # numbers printed by `python workflows/fig13_indices.py --smoke` on 0.3.0 (the rail's local dynamics under
    # each wheel, the flange on its normal, the secondary's bump stops and pendulum stiffness, re-sourced c1z,
    # c2z and CG height): peak LWRRD 7.049 (0.2.0) -> 13.361 mm, car-body lateral 4.100 -> 8.563 and vertical
    # 2.183 -> 2.322 m s-2, 0 -> 10 contact losses on the plotted wheelset (detachment and recontact at 0.41 g)
    v = _run("fig13_indices.py", "--out", str(tmp_path), tmp_path=tmp_path)
    assert float(v["status_ok"]) == 1.0
    assert float(v["peak_lwrrd_mm"]) == pytest.approx(13.361, rel=0.03)   # past 10 mm, below the 20 mm threshold
    assert float(v["peak_carbody_lateral_acc_m_s2"]) == pytest.approx(8.563, rel=0.03)
    assert float(v["peak_carbody_vertical_acc_m_s2"]) == pytest.approx(2.322, rel=0.03)
    assert float(v["contact_losses"]) > 0
    assert (tmp_path / "fig13_indices_smoke.png").exists()


def test_fig13_at_a_higher_pga_shows_detachment_and_recontact_on_the_plotted_wheelset(tmp_path):
    # --pga scales the three components (ratios kept); at 0.6 g this wave sample throws a wheel off and back on
    v = _run("fig13_indices.py", "--out", str(tmp_path), "--pga", "0.6", tmp_path=tmp_path)
    assert float(v["status_ok"]) == 1.0
    assert float(v["pga_lateral_g"]) == pytest.approx(0.6)
    assert float(v["min_normal_force_kN"]) == 0.0
    assert float(v["contact_losses"]) >= 1
    # before the envelope's peak (2.23 s): the car body strikes its bump stops first and the real track lets the
    # wheel go earlier (0.3.0: 1.51 s; 1.806 s with the stops on a rigid rail; 2.0-2.6 s with neither)
    assert 1.4 < float(v["first_detachment_s"]) < 2.6
    assert (tmp_path / "fig13_indices_pga0.60_smoke.png").exists()


def test_fig12_smoke_bridge_response_is_the_same_for_both_contact_models(tmp_path):
    v = _run("fig12_contact_models.py", "--out", str(tmp_path), tmp_path=tmp_path)
    assert float(v["detailed_status_ok"]) == 1.0 and float(v["tight_status_ok"]) == 1.0
    # seed Sec. 4.2: "the bridge response histories of the two contact models are identical"
    assert float(v["bridge_displacement_rel_diff"]) < 0.05


def test_solver_acceptance_smoke_prints_static_share_within_half_a_percent(tmp_path):
    v = _run("solver_acceptance.py", tmp_path=tmp_path)
    for scheme in ("newmark", "zhai"):
        assert float(v[f"static_share_max_rel_deviation_{scheme}"]) < 5e-3
        assert float(v[f"static_share_lwrrd_max_m_{scheme}"]) == 0.0
