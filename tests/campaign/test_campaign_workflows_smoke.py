"""The issue-16 campaign workflows run end to end with --smoke on the coupled solver, through the study
service, and print their numbers (DESIGN.md 10: examples are tests). Each compiles the solver in its worker
(1-2 min), hence slow. The pinned values are the smoke runs of this branch (1 car, 2 spans, dt 2e-4 s; Zhai's
scheme, the default since 0.4.2, which moved them by up to 0.15 % from Newmark's): they check the plumbing
(designs, seeds, stores, estimators), not the physics of the full campaigns."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow


def _run(script, tmp_path):
    out = subprocess.run([sys.executable, str(ROOT / "workflows" / script), "--smoke", "--workers", "1", "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=1200, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-3000:]
    vals = {}
    for line in out.stdout.splitlines():
        if ": " in line:
            k, v = line.split(": ", 1)
            vals[k.strip()] = float(v.split()[0])
    return vals


def test_pem_vs_mc_real_smoke_compares_both_rules_and_splits_the_variance(tmp_path):
    v = _run("pem_vs_mc_real.py", tmp_path)
    # fixed wave: 5-point Gauss-Hermite and Gauss rules beside 6 Monte-Carlo runs
    assert v["fixed_gh_lwrrd_mean_mm"] == pytest.approx(0.212638, rel=1e-3)
    assert v["fixed_gauss_lwrrd_mean_mm"] == pytest.approx(0.200771, rel=1e-3)
    assert v["fixed_mc_lwrrd_mean_mm"] == pytest.approx(0.443246, rel=1e-3)
    # a random wave and irregularity raise the mean peak LWRRD of the same magnitudes
    assert v["random_mc_lwrrd_mean_mm"] == pytest.approx(2.13506, rel=1e-3)
    assert v["random_gauss_lwrrd_mean_mm"] == pytest.approx(2.49251, rel=1e-3)
    # unbiased shares of 3 magnitudes x 2 waves x 2 irregularities (noisy: one may be negative)
    assert v["lwrrd_first_order_share_magnitude"] == pytest.approx(0.30263, abs=1e-3)
    assert v["lwrrd_first_order_share_wave"] == pytest.approx(0.399917, abs=1e-3)
    assert v["pem_vs_mc_measured_runs"] == 11
    assert v["pem_vs_mc_full_runs"] == 9 + 1000 + 9 + 9 + 1000 + 9 + 9 * 8 * 8
    for f in ("pem_vs_mc.csv", "pem_vs_mc.md", "variance_shares.csv", "pem_error.png", "variance_shares.png",
              "conditional_mean.png", "compare_fixed_gh.png", "compare_random_gauss.png"):
        assert (tmp_path / f).exists(), f
    md = (tmp_path / "pem_vs_mc.md").read_text()
    assert "smoke, to be replaced" in md and "good enough" in md


def test_fragility_stripes_smoke_fits_stripes_beside_the_latin_hypercube(tmp_path):
    v = _run("fragility_stripes.py", tmp_path)
    assert v["stripes_detachment_events"] == 4
    assert v["stripes_detachment_theta_g"] == pytest.approx(0.632762, rel=1e-3)
    assert v["stripes_detachment_beta"] == pytest.approx(0.344895, rel=1e-3)
    assert v["lhs_detachment_theta_g"] == pytest.approx(0.713457, rel=1e-3)
    assert v["stripes_derailment_events"] == 0
    assert v["fragility_full_runs"] == 10 * 40 + 160
    for f in ("fragility.png", "fragility.csv", "fragility.md", "stripes.csv"):
        assert (tmp_path / f).exists(), f


def test_safety_map_smoke_gives_probabilities_and_a_speed_limit_per_pga(tmp_path):
    v = _run("safety_map.py", tmp_path)
    assert v["p_detachment_max"] == 1.0
    assert v["p_lwrrd_max"] == pytest.approx(1 / 3)
    assert v["restricted_speed_kmh_at_0g"] == 300.0
    assert v["safety_map_full_runs"] == 5 * 9 * 20
    for f in ("safety_map.png", "cells.csv", "speed_limits.csv", "speed_limits.md"):
        assert (tmp_path / f).exists(), f
