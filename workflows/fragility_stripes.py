"""Issue 16 point 5: multi-stripe fragility of sec43 against the lateral PGA (results/fragility/).

Runs, through the study service, ``workflows/studies/sec43_fragility_stripes.toml`` (10 PGA stripes 0.1-1.0 g
x 40 runs, random wave and irregularity in every run) and the Latin-hypercube study of today,
``sec43_detachment_mc.toml`` (160 runs, PGA uniform on 0.2-0.8 g). For three events per run - detachment
(|offload factor| > 0.999), LWRRD > 10 mm, derailment (the event) - it fits the lognormal fragility:

- stripes: binomial maximum likelihood over the stripes (Baker 2015, ``tbcstudy.stochastic.fragility.
  fit_stripes``) with the parametric (binomial) bootstrap's 90 % band;
- Latin hypercube: one trial per run (``assess_fragility``) with the case bootstrap's 90 % band;

and writes ``fragility.png`` (one panel per event, both fits), ``fragility.csv`` / ``.md`` (median, beta and
their 90 % bootstrap intervals per event and method) and ``stripes.csv`` (runs and events per stripe).

    python workflows/fragility_stripes.py --smoke        # 2 spans, dt 2e-4 s, 3 stripes x 4 runs + 8 LHS runs
    python workflows/fragility_stripes.py --workers 2    # the full campaign: 400 + 160 runs of sec43
    python workflows/fragility_stripes.py --lhs-store results/sec43_detachment.zarr   # reuse a made LHS store
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import campaign_common as cc  # noqa: E402

SMOKE_SCENARIO = {"bridge.spans": 2, "solver.dt_s": 2e-4}
STRIPES = ("sec43_fragility_stripes", {"monte_carlo": {"samples": 4},
                                       "sweep": {"grid": {"earthquake.pga_g": [0.2, 0.5, 0.8]}}})
LHS = ("sec43_detachment_mc", {"monte_carlo": {"samples": 8}})
# event name -> (response, threshold): "peak over the run > threshold"
EVENTS = {"detachment": ("offload_factor", 0.999), "LWRRD > 10 mm": ("lwrrd", 0.010),
          "derailment": ("derailed", 0.5)}
CONFIDENCE = 0.90


def outcomes(tree, method: str = "mc") -> dict:
    """Per run of a method group: lateral PGA (g), ok flag and 0/1 per event."""
    from tbcstudy.study.analysis import intensity
    from tbcstudy.study.sweep import peaks

    g = peaks(tree[method], [r for r, _ in EVENTS.values()])
    out = {"pga": intensity(g), "ok": np.asarray(g["status"].values) == 1}
    for event, (resp, c) in EVENTS.items():
        out[event] = (np.asarray(g[f"{resp}_peak"].values, dtype=float) > c).astype(float)
    return out


def _ci(fit, j):
    b = fit.bootstrap_samples
    if b is None or len(b) == 0:
        return np.nan, np.nan
    a = (1 - CONFIDENCE) / 2
    return float(np.quantile(b[:, j], a)), float(np.quantile(b[:, j], 1 - a))


def analyse(stripes_tree, lhs_tree, out: Path, *, bootstrap: int, smoke: bool) -> dict:
    import pandas as pd

    from tbcstudy.plots import campaign as plots
    from tbcstudy.stochastic import assess_fragility
    from tbcstudy.stochastic.fragility import fit_stripes

    out.mkdir(parents=True, exist_ok=True)
    s = outcomes(stripes_tree)
    lhs = outcomes(lhs_tree) if lhs_tree is not None else None
    rows, panels, stripe_rows, summary = [], [], {}, {}
    for event in EVENTS:
        fs = fit_stripes(s["pga"], s[event], valid=s["ok"], bootstrap=bootstrap, seed=0)
        for lev, k, n in zip(fs.levels, fs.failures, fs.trials, strict=True):
            stripe_rows.setdefault(float(lev), {"pga_g": float(lev), "runs": int(n)})[event] = int(k)
        fits = [("stripes", fs.status, fs.message, fs.fit, int(fs.trials.sum()), int(fs.failures.sum()))]
        la = None
        if lhs is not None:
            ok = lhs["ok"]
            la = assess_fragility(lhs["pga"][ok], lhs[event][ok], bootstrap=bootstrap, seed=0, what="PGA")
            fits.append(("Latin hypercube", la.status, la.message, la.fit, la.trials, la.exceedances))
        for method, status, message, fit, n, k in fits:
            row = {"event": event, "method": method, "runs": n, "events": k, "status": status,
                   "theta_g": np.nan, "theta_low_90": np.nan, "theta_high_90": np.nan, "beta": np.nan,
                   "beta_low_90": np.nan, "beta_high_90": np.nan, "message": message}
            if fit is not None:
                (tl, th), (bl, bh) = _ci(fit, 0), _ci(fit, 1)
                row.update(theta_g=fit.theta, theta_low_90=tl, theta_high_90=th, beta=fit.beta, beta_low_90=bl,
                           beta_high_90=bh)
                key = f"{'stripes' if method == 'stripes' else 'lhs'}_{event.split()[0].lower()}"
                summary[f"{key}_theta_g"], summary[f"{key}_beta"] = fit.theta, fit.beta
            rows.append(row)
        panels.append({"title": event, "stripes": fs, "lhs": la,
                       "lhs_intensity": None if lhs is None else lhs["pga"][lhs["ok"]],
                       "lhs_failed": None if lhs is None else lhs[event][lhs["ok"]]})
        summary[f"stripes_{event.split()[0].lower()}_events"] = float(fs.failures.sum())
    df = pd.DataFrame(rows)
    df.to_csv(out / "fragility.csv", index=False)
    pd.DataFrame(list(stripe_rows.values())).to_csv(out / "stripes.csv", index=False)
    note = " (smoke, to be replaced)" if smoke else ""
    cols = ["event", "method", "runs", "events", "status", "theta_g", "theta_low_90", "theta_high_90", "beta",
            "beta_low_90", "beta_high_90"]
    (out / "fragility.md").write_text(
        f"# Fragility of sec43 against the lateral PGA{note}\n\nMade by `python workflows/fragility_stripes.py"
        f"{' --smoke' if smoke else ''}`. Lognormal MLE; 90 % bootstrap intervals (binomial bootstrap for the "
        "stripes, case bootstrap for the Latin hypercube).\n\n" + cc.markdown(df.to_dict("records"), cols)
        + "\n## Runs and events per stripe\n\n"
        + cc.markdown(list(stripe_rows.values()), ["pga_g", "runs", *EVENTS]), encoding="utf-8")
    runs = f"{len(s['pga'])} stripe runs" + ("" if lhs is None else f" and {len(lhs['pga'])} Latin-hypercube runs")
    fig = plots.fragility_figure(panels, title=f"sec43: fragility against the lateral PGA, {runs}{note}")
    files = [plots.save(fig, out / "fragility.png")]
    files += [str(out / n) for n in ("fragility.csv", "fragility.md", "stripes.csv")]
    summary["files"] = files
    return summary


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--smoke", action="store_true", help="2 spans, dt 2e-4 s, 3 stripes x 4 runs, 8 LHS runs")
    p.add_argument("--out", type=Path, default=cc.RESULTS / "fragility", help="stores, tables and figures")
    p.add_argument("--lhs-store", type=Path, help="store of sec43_detachment_mc.toml (default OUT/"
                   "sec43_detachment_mc.zarr); run (or finished) there unless --analyse-only")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scheduler", help="address of an existing dask scheduler")
    p.add_argument("--bootstrap", type=int, default=1000)
    p.add_argument("--analyse-only", action="store_true", help="do not run: analyse the stores as they are")
    a = p.parse_args(argv)
    from tbcstudy.study.design import run_count

    tag = "_smoke" if a.smoke else ""
    studies = {k: cc.load(cc.STUDIES / f"{f}.toml", smoke={**spec, "scenario": SMOKE_SCENARIO} if a.smoke else None)
               for k, (f, spec) in (("stripes", STRIPES), ("lhs", LHS))}
    paths = {"stripes": a.out / f"{STRIPES[0]}{tag}.zarr", "lhs": a.lhs_store or a.out / f"{LHS[0]}{tag}.zarr"}
    if a.analyse_only:
        from tbcstudy.study.store import open_store

        trees = {k: open_store(str(v)) for k, v in paths.items()}
    else:
        with cc.client(a.workers, a.scheduler) as c:
            trees = {k: cc.run(studies[k], paths[k], c) for k in ("stripes", "lhs")}
    summary = analyse(trees["stripes"], trees["lhs"], a.out, bootstrap=200 if a.smoke else a.bootstrap,
                      smoke=a.smoke)
    for k, v in summary.items():
        if k != "files":
            print(f"{k}: {v:.6g}")
    full = {k: cc.load(cc.STUDIES / f"{f}.toml") for k, (f, _) in (("stripes", STRIPES), ("lhs", LHS))}
    runs = sum(run_count(full[k], m) for k in full for m in full[k].methods)
    cost = cc.run_cost(trees["stripes"], studies["stripes"])
    for line in cc.cost_lines("fragility", cost, runs, cc.full_cost(cost, full["stripes"]), a.workers):
        print(line)
    for f in summary["files"]:
        print(f"wrote {f}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
