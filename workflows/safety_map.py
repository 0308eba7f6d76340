"""Issue 16 point 6: a running-safety map of sec43 over train speed and lateral PGA (results/safety_map/).

Runs ``workflows/studies/sec43_safety_map.toml`` through the study service (speed 150-350 km/h x lateral PGA
0-0.8 g, 20 runs per cell, each with its own earthquake wave and rail irregularity) and writes:

- ``safety_map.png``: P(detachment), P(LWRRD > 10 mm) and P(derailment) per cell as filled contours, with the
  operator's speed limit drawn on the panel of the criterion's event;
- ``cells.csv``: per cell the runs, the events and their fractions with 95 % Wilson intervals;
- ``speed_limits.csv`` / ``.md``: the speed an operator should restrict to at each PGA of the grid.

The criterion is a parameter: ``--event`` (default "LWRRD > 10 mm"), ``--p-max`` (default 0.05) and
``--basis`` ("estimate": the cell's fraction <= p_max, default; "upper": its 95 % Wilson upper bound <= p_max,
which with 20 runs a cell can only meet when p_max > 0.16). The restricted speed at a PGA is the highest grid
speed v such that every grid speed up to v meets the criterion there (an operator slows down, so a speed counts
as safe only if every slower one is too); "stop" when even the lowest speed fails.

    python workflows/safety_map.py --smoke            # 2 spans, dt 2e-4 s, 2 speeds x 2 PGAs x 3 runs
    python workflows/safety_map.py --workers 2        # the full campaign: 900 runs of sec43
    python workflows/safety_map.py --analyse-only --p-max 0.1 --basis upper   # another criterion, no runs
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import campaign_common as cc  # noqa: E402

SMOKE = ("sec43_safety_map", {"monte_carlo": {"samples": 3}, "scenario": {"bridge.spans": 2, "solver.dt_s": 2e-4},
                              "sweep": {"grid": {"train.speed_kmh": [200.0, 300.0], "earthquake.pga_g": [0.0, 0.6]}}})
EVENTS = {"detachment": ("offload_factor", 0.999), "LWRRD > 10 mm": ("lwrrd", 0.010),
          "derailment": ("derailed", 0.5)}


def cells(tree) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """(speeds, PGAs, one row per cell: runs ok, events, fraction and 95 % Wilson interval per event)."""
    from tbcstudy import stochastic
    from tbcstudy.study.sweep import peaks

    g = peaks(tree["mc"], [r for r, _ in EVENTS.values()])
    ok = np.asarray(g["status"].values) == 1
    speed = np.asarray(g["speed_kmh"].values, dtype=float)
    pga = np.asarray(g["pga_g"].values, dtype=float)
    speeds, pgas = np.unique(speed), np.unique(pga)
    rows = []
    for v in speeds:
        for a in pgas:
            m = (speed == v) & (pga == a)
            n = int(np.sum(m & ok))
            row = {"speed_kmh": float(v), "pga_g": float(a), "runs": int(m.sum()), "runs_ok": n}
            for event, (resp, c) in EVENTS.items():
                k = int(np.sum(np.asarray(g[f"{resp}_peak"].values)[m & ok] > c))
                lo, hi = (float(x) for x in stochastic.wilson_interval(k, max(n, 1), 0.95))
                row.update({f"{event}: events": k, f"{event}: P": k / n if n else np.nan,
                            f"{event}: P_low_95": lo if n else np.nan, f"{event}: P_high_95": hi if n else np.nan})
            rows.append(row)
    return speeds, pgas, rows


def probability_grid(speeds, pgas, rows, event: str, column: str = "P") -> np.ndarray:
    """(n_speed, n_pga) of a per-cell column of an event."""
    out = np.full((speeds.size, pgas.size), np.nan)
    for r in rows:
        out[np.searchsorted(speeds, r["speed_kmh"]), np.searchsorted(pgas, r["pga_g"])] = r[f"{event}: {column}"]
    return out


def speed_limits(speeds, pgas, rows, *, event: str, p_max: float, basis: str) -> list[dict]:
    """Per PGA: the highest grid speed v with every grid speed <= v meeting P(event) <= p_max (``basis``: the
    cell's fraction, or its 95 % Wilson upper bound); NaN ("stop") when the lowest speed fails."""
    p = probability_grid(speeds, pgas, rows, event, "P" if basis == "estimate" else "P_high_95")
    out = []
    for j, a in enumerate(pgas):
        meets = p[:, j] <= p_max   # NaN (no finished run) never meets
        k = int(np.argmin(meets)) if not meets.all() else speeds.size
        limit = float(speeds[k - 1]) if k > 0 else np.nan
        out.append({"pga_g": float(a), "restricted_speed_kmh": limit,
                    "advice": "no restriction within the grid" if k == speeds.size else
                    ("stop (even the lowest speed fails)" if k == 0 else f"restrict to {limit:g} km/h"),
                    f"P at that speed ({basis})": float(p[k - 1, j]) if k > 0 else np.nan,
                    "first failing speed_kmh": float(speeds[k]) if k < speeds.size else np.nan})
    return out


def analyse(tree, out: Path, *, event: str, p_max: float, basis: str, smoke: bool) -> dict:
    import pandas as pd

    from tbcstudy.plots import campaign as plots

    out.mkdir(parents=True, exist_ok=True)
    speeds, pgas, rows = cells(tree)
    limits = speed_limits(speeds, pgas, rows, event=event, p_max=p_max, basis=basis)
    pd.DataFrame(rows).to_csv(out / "cells.csv", index=False)
    pd.DataFrame(limits).to_csv(out / "speed_limits.csv", index=False)
    note = " (smoke, to be replaced)" if smoke else ""
    crit = f"P({event}) <= {p_max:g} ({'cell fraction' if basis == 'estimate' else '95 % Wilson upper bound'})"
    cols = ["pga_g", "restricted_speed_kmh", "advice", f"P at that speed ({basis})", "first failing speed_kmh"]
    cell_cols = ["speed_kmh", "pga_g", "runs_ok", *[f"{e}: P" for e in EVENTS]]
    (out / "speed_limits.md").write_text(
        f"# Speed restriction by lateral PGA, sec43{note}\n\nCriterion: {crit} at every speed up to the limit. "
        f"Made by `python workflows/safety_map.py{' --smoke' if smoke else ''}` (--event, --p-max, --basis).\n\n"
        + cc.markdown(limits, cols) + "\n## Cells\n\n" + cc.markdown(rows, cell_cols, floats=".3g"), encoding="utf-8")
    probs = {e: probability_grid(speeds, pgas, rows, e) for e in EVENTS}
    lim = {"on": event, "speed": [r["restricted_speed_kmh"] for r in limits], "pga": list(pgas)}
    n = int(np.median([r["runs_ok"] for r in rows]))
    fig = plots.safety_map_figure(speeds, pgas, probs, limits=lim, criterion_label=f"speed limit: {crit}",
                                  title=f"sec43 safety map: {len(rows)} cells x {n} runs, random wave and "
                                        f"irregularity{note}")
    files = [plots.save(fig, out / "safety_map.png")]
    files += [str(out / f) for f in ("cells.csv", "speed_limits.csv", "speed_limits.md")]
    summary = {f"p_{e.split()[0].lower()}_max": float(np.nanmax(p)) for e, p in probs.items()}
    for r in limits:
        summary[f"restricted_speed_kmh_at_{r['pga_g']:g}g"] = r["restricted_speed_kmh"]
    summary["files"] = files
    return summary


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--smoke", action="store_true", help="2 spans, dt 2e-4 s, 2 speeds x 2 PGAs x 3 runs")
    p.add_argument("--out", type=Path, default=cc.RESULTS / "safety_map", help="store, tables and figures")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scheduler", help="address of an existing dask scheduler")
    p.add_argument("--event", default="LWRRD > 10 mm", choices=list(EVENTS), help="the criterion's event")
    p.add_argument("--p-max", type=float, default=0.05, help="largest acceptable probability of the event")
    p.add_argument("--basis", default="estimate", choices=("estimate", "upper"),
                   help="compare the cell's fraction (estimate) or its 95 %% Wilson upper bound (upper) with p-max")
    p.add_argument("--analyse-only", action="store_true", help="do not run: analyse the store as it is")
    a = p.parse_args(argv)
    if not 0.0 < a.p_max < 1.0:
        print(f"safety_map.py: error: --p-max {a.p_max}: allowed: between 0 and 1", file=sys.stderr)
        return 2
    from tbcstudy.study.design import run_count

    name, spec = SMOKE
    study = cc.load(cc.STUDIES / f"{name}.toml", smoke=spec if a.smoke else None)
    store = a.out / f"{name}{'_smoke' if a.smoke else ''}.zarr"
    if a.analyse_only:
        from tbcstudy.study.store import open_store

        tree = open_store(str(store))
    else:
        with cc.client(a.workers, a.scheduler) as c:
            tree = cc.run(study, store, c)
    summary = analyse(tree, a.out, event=a.event, p_max=a.p_max, basis=a.basis, smoke=a.smoke)
    for k, v in summary.items():
        if k != "files":
            print(f"{k}: {v:.6g}")
    full = cc.load(cc.STUDIES / f"{name}.toml")
    cost = cc.run_cost(tree, study)
    for line in cc.cost_lines("safety_map", cost, run_count(full, "mc"), cc.full_cost(cost, full), a.workers):
        print(line)
    for f in summary["files"]:
        print(f"wrote {f}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
