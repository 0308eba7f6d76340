"""The safety map's operator rule and the crossed design's array, on synthetic data (fast)."""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load(name):
    sys.path.insert(0, str(ROOT / "workflows"))
    spec = importlib.util.spec_from_file_location(name, ROOT / "workflows" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _rows(speeds, pgas, p, p_high=None):
    rows = []
    for i, v in enumerate(speeds):
        for j, a in enumerate(pgas):
            rows.append({"speed_kmh": v, "pga_g": a, "LWRRD > 10 mm: P": p[i, j],
                         "LWRRD > 10 mm: P_high_95": (p if p_high is None else p_high)[i, j]})
    return rows


def test_speed_limit_is_the_highest_speed_with_every_slower_speed_safe():
    sm = _load("safety_map")
    speeds, pgas = np.array([150.0, 200.0, 250.0, 300.0]), np.array([0.0, 0.3, 0.6])
    p = np.array([[0.0, 0.0, 0.10],
                  [0.0, 0.05, 0.20],
                  [0.0, 0.10, 0.30],
                  [0.0, 0.00, 0.40]])   # at 0.3 g, 300 km/h looks safe again: a faster safe cell does not count
    lim = sm.speed_limits(speeds, pgas, _rows(speeds, pgas, p), event="LWRRD > 10 mm", p_max=0.05, basis="estimate")
    assert [r["restricted_speed_kmh"] for r in lim][:2] == [300.0, 200.0]
    assert np.isnan(lim[2]["restricted_speed_kmh"]) and lim[2]["advice"].startswith("stop")
    assert lim[0]["advice"] == "no restriction within the grid"
    assert lim[1]["first failing speed_kmh"] == 250.0


def test_upper_bound_basis_is_stricter_than_the_estimate():
    sm = _load("safety_map")
    speeds, pgas = np.array([150.0, 200.0]), np.array([0.2])
    p = np.array([[0.0], [0.0]])
    hi = np.array([[0.16], [0.16]])   # 0 of 20 runs: Wilson 95 % upper bound 0.16
    rows = _rows(speeds, pgas, p, hi)
    est = sm.speed_limits(speeds, pgas, rows, event="LWRRD > 10 mm", p_max=0.05, basis="estimate")
    up = sm.speed_limits(speeds, pgas, rows, event="LWRRD > 10 mm", p_max=0.05, basis="upper")
    assert est[0]["restricted_speed_kmh"] == 200.0
    assert np.isnan(up[0]["restricted_speed_kmh"])


def test_pem_error_verdict_uses_the_monte_carlo_standard_error():
    pv = _load("pem_vs_mc_real")
    good = pv._verdict({"pem": 1.1, "mc": 1.0, "mc_se": 0.1}, 2.0)
    bad = pv._verdict({"pem": 1.3, "mc": 1.0, "mc_se": 0.1}, 2.0)
    assert good["pem_error_se"] == pytest.approx(1.0) and good["verdict"] == "good enough"
    assert bad["pem_error_se"] == pytest.approx(3.0) and bad["verdict"] == "not good enough"
    assert pv._verdict({"pem": 0.0, "mc": 0.0, "mc_se": 0.0}, 2.0)["verdict"] == "-"
