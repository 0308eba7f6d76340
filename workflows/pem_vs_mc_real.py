"""Issue 16 point 4: the point estimate method against Monte Carlo on the coupled solver (results/pem_vs_mc/).

Five studies of workflows/studies/, run through the study service into stores under results/pem_vs_mc/:

- ``sec44_fixed_wave_gh_mc``: the seed's Sec. 4.4 case (magnitude on the truncated Gutenberg-Richter law, the
  seed's attenuation, one wave and one irregularity scaled): the seed's 9-point Gauss-Hermite PEM and 1,000
  Monte-Carlo runs;
- ``sec44_fixed_wave_gauss``: the same with the 9-point Gauss rule of the magnitude law;
- ``sec44_random_wave_gh_mc``, ``sec44_random_wave_gauss``: both again with a random wave and irregularity in
  every run (1,000 Monte-Carlo runs);
- ``sec44_variance_crossed``: 9 Gauss magnitudes x 8 waves x 8 irregularities, for the share of the
  variance the magnitude explains (tbcstudy.stochastic.variance) and for the PEM-in-magnitude estimate
  averaged over waves.

Then ``pem_vs_mc.csv`` / ``.md``: each estimator's mean, standard deviation and exceedance probabilities of each
response's whole-run peak beside Monte Carlo (tbcstudy.study.compare), the PEM's error in Monte-Carlo standard
errors and the verdict (good enough where |error| <= ``--z``); ``variance_shares.csv`` / ``.md``; figures
``pem_error.png`` (the errors), ``variance_shares.png``, ``conditional_mean.png`` (E[peak LWRRD | magnitude])
and ``compare_<case>_<rule>.png`` (Monte-Carlo estimates against the number of runs, the PEM as a line).

    python workflows/pem_vs_mc_real.py --smoke            # 1 car, 2 spans, dt 2e-4 s; 5-point rules; ~2.5 min
    python workflows/pem_vs_mc_real.py --workers 2        # the full campaign: 2,612 runs of sec44

Re-running finishes what is missing; the stores can also be filled by ``tbcstudy study STUDY --store STORE``
(e.g. on a cluster) and this script then only analyses them.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import campaign_common as cc  # noqa: E402

SMOKE_SCENARIO = {"train.vehicles": ["ice3_motor"], "bridge.spans": 2, "solver.dt_s": 2e-4}
SMOKE_PEM, SMOKE_MC = {"points": 5}, {"samples": 6}
STUDIES = {
    "fixed_gh_mc": ("sec44_fixed_wave_gh_mc", {"pem": SMOKE_PEM, "monte_carlo": SMOKE_MC}),
    "fixed_gauss": ("sec44_fixed_wave_gauss", {"pem": SMOKE_PEM}),
    "random_gh_mc": ("sec44_random_wave_gh_mc", {"pem": SMOKE_PEM, "monte_carlo": SMOKE_MC}),
    "random_gauss": ("sec44_random_wave_gauss", {"pem": SMOKE_PEM}),
    "crossed": ("sec44_variance_crossed", {"pem": {"points": 3}, "sweep": {"grid": {
        "earthquake.seed": [1, 2], "track.irregularity_seed": [1, 2]}}}),
}
# (case, estimator label, store holding its PEM group, store holding the Monte-Carlo group)
PAIRS = (("fixed wave", "Gauss-Hermite PEM (seed)", "fixed_gh_mc", "fixed_gh_mc"),
         ("fixed wave", "Gauss rule of the G-R law", "fixed_gauss", "fixed_gh_mc"),
         ("random wave", "Gauss-Hermite PEM (seed)", "random_gh_mc", "random_gh_mc"),
         ("random wave", "Gauss rule of the G-R law", "random_gauss", "random_gh_mc"))
CROSSED_LABEL = "Gauss rule x waves x irregularities (crossed)"
RESPONSES = ("lwrrd", "carbody_acceleration", "offload_factor", "derailed")
AXES = ("magnitude", "wave", "irregularity")


def studies(smoke: bool) -> dict:
    return {k: cc.load(cc.STUDIES / f"{f}.toml", smoke={**spec, "scenario": SMOKE_SCENARIO} if smoke else None)
            for k, (f, spec) in STUDIES.items()}


def store_paths(out: Path, smoke: bool) -> dict[str, Path]:
    return {k: out / f"{f}{'_smoke' if smoke else ''}.zarr" for k, (f, _) in STUDIES.items()}


def crossed_array(tree, name: str):
    """(y (magnitude, wave, irregularity) of the whole-run peak of ``name``, magnitude points, weights,
    dropped) from the crossed design's PEM group; waves or irregularities with a failed run are dropped whole
    (a crossed design needs every combination) and counted in ``dropped``."""
    from tbcstudy.study.sweep import unstack_sweep

    g = unstack_sweep(tree["pem"], with_peaks=True, histories=False)
    y = g[f"{name}_peak"].transpose("sample", "earthquake_seed", "irregularity_seed")
    ok = (g["status"] == 1).transpose("sample", "earthquake_seed", "irregularity_seed").values
    y = np.where(ok, y.values, np.nan)
    keep_w = np.all(np.isfinite(y), axis=(0, 2))
    keep_i = np.all(np.isfinite(y[:, keep_w, :]), axis=(0, 1))
    dropped = {"waves": int(np.sum(~keep_w)), "irregularities": int(np.sum(~keep_i))}
    y = y[:, keep_w][:, :, keep_i]
    w = g["weight"].transpose("sample", "earthquake_seed", "irregularity_seed").values[:, 0, 0]
    m = g["magnitude"].transpose("sample", "earthquake_seed", "irregularity_seed").values[:, 0, 0]
    return y, np.asarray(m, dtype=float), np.asarray(w, dtype=float) / np.sum(w), dropped


def crossed_rows(tree, mc_table, thresholds: dict, z_limit: float, bootstrap: int):
    """(comparison rows of the crossed PEM-in-magnitude estimate against the random-wave Monte Carlo,
    variance-share rows, VarianceShares per response)."""
    from tbcstudy.stochastic.variance import variance_shares

    rows, shares_rows, shares = [], [], {}
    for name in RESPONSES:
        if f"{name}" not in tree["pem"]:
            continue
        y, _, w, dropped = crossed_array(tree, name)
        if min(y.shape[1:]) < 2 or np.ptp(y) == 0:
            continue  # too few complete waves, or no variance to share (e.g. no run derailed)
        r = variance_shares(y, names=AXES, random=(False, True, True), weights=(w, None, None),
                            bootstrap=bootstrap, seed=0)
        shares[name] = r
        iv = r.interval(0.90)
        for i, s in enumerate(r.subsets):
            shares_rows.append({"response": f"peak {name}", "factors": " x ".join(AXES[j] for j in s),
                                "component": float(r.components[i]), "share": float(r.components[i] / r.variance),
                                "share_low_90": float(iv["components"][i, 0]),
                                "share_high_90": float(iv["components"][i, 1]),
                                "runs": int(y.size), "waves": y.shape[1], "irregularities": y.shape[2],
                                "dropped_waves": dropped["waves"], "dropped_irregularities":
                                    dropped["irregularities"]})
        # the crossed design's own sampling error (8 waves x 8 irregularities are a sample too): the mean's from
        # its variance components, the std's from the pigeonhole bootstrap, a probability's as the mean of the
        # indicator
        sd_boot = np.sqrt(np.clip(r.bootstrap.sum(axis=1), 0.0, None)) if r.bootstrap.size else np.zeros(0)
        estimates = {"mean": (r.mean, r.mean_standard_error),
                     "std": (math.sqrt(max(r.variance, 0.0)), float(np.std(sd_boot, ddof=1)) if sd_boot.size > 1
                             else math.nan)}
        for c in thresholds.get(name, []):
            ind = (y > c).astype(float)
            p_se = (variance_shares(ind, names=AXES, random=(False, True, True), weights=(w, None, None))
                    .mean_standard_error if np.ptp(ind) > 0 else 0.0)
            estimates[f"P(peak > {c:g})"] = (float(np.einsum("i,ijk->", w, ind) / np.prod(y.shape[1:])), p_se)
        for quantity, (value, pem_se) in estimates.items():
            ref = mc_table[(mc_table.variable == name) & (mc_table.quantity == quantity)
                           & (mc_table.pem_estimator == "weighted points")]
            if ref.empty:
                continue
            ref = ref.iloc[0]
            rows.append(_verdict({"case": "random wave", "estimator": CROSSED_LABEL, "variable": name,
                                  "units": ref.units, "quantity": quantity, "pem": value, "mc": ref.mc,
                                  "mc_low": ref.mc_low, "mc_high": ref.mc_high, "mc_se": ref.mc_se,
                                  "pem_se": pem_se, "pem_runs": int(y.size), "mc_runs": int(ref.mc_runs)}, z_limit))
    return rows, shares_rows, shares


def _verdict(row: dict, z_limit: float) -> dict:
    """pem_error_se = (PEM - MC) / SE, SE = the Monte-Carlo standard error, combined with the estimate's own
    (``pem_se``) where it has one (the crossed design, a sample of waves and irregularities itself)."""
    pem_se = row.get("pem_se", 0.0)
    pem_se = pem_se if pem_se is not None and math.isfinite(pem_se) else 0.0
    se = math.hypot(row["mc_se"], pem_se)
    z = (row["pem"] - row["mc"]) / se if se and se > 0 else math.nan
    row["pem_error_se"] = z
    row["pem_rel_error"] = (row["pem"] - row["mc"]) / abs(row["mc"]) if row["mc"] else math.nan
    row["verdict"] = ("good enough" if abs(z) <= z_limit else "not good enough") if math.isfinite(z) else "-"
    return row


def comparison_rows(table, case: str, estimator: str, z_limit: float) -> list[dict]:
    rows = []
    for r in table.to_dict("records"):
        if r["quantity"] in ("mean(t)", "std(t)"):
            label = estimator + ", largest over time"
        elif r["pem_estimator"] != "weighted points":
            label = f"{estimator}, {r['pem_estimator']}"
        else:
            label = estimator
        row = {"case": case, "estimator": label, **{k: r[k] for k in ("variable", "units", "quantity", "pem", "mc",
                                                                       "mc_low", "mc_high", "mc_se", "pem_runs",
                                                                       "mc_runs")}}
        row = _verdict(row, z_limit)
        if r["quantity"] in ("mean(t)", "std(t)"):
            # compare's largest |error| / se over time: where every run is nearly equal (before the wave
            # arrives) the per-time se is ~0 and the ratio says nothing, so these rows get no verdict
            row["pem_error_se"] = r["pem_error_se"]
            row["verdict"] = "-"
        rows.append(row)
    return rows


def analyse(trees: dict, study_objs: dict, out: Path, *, z_limit: float, bootstrap: int, smoke: bool) -> dict:
    import pandas as pd

    from tbcstudy.plots import campaign as plots
    from tbcstudy.study.compare import collect, compare_figures, compare_store, paired_tree

    out.mkdir(parents=True, exist_ok=True)
    rows, files, tables = [], [], {}
    for case, estimator, pem_key, mc_key in PAIRS:
        tree = paired_tree(trees[pem_key], trees[mc_key])
        data = collect(tree)
        table = compare_store(tree, collected=data, bootstrap=bootstrap)
        tables[(case, pem_key)] = table
        rows += comparison_rows(table, case, estimator, z_limit)
        tag = f"{case.split()[0]}_{'gh' if 'gh' in pem_key else 'gauss'}"
        for f in compare_figures(tree, str(out / f"compare_{tag}"), collected=data):
            target = out / f"compare_{tag}.png"
            Path(f).replace(target)
            files.append(str(target))
        (out / f"compare_{tag}").rmdir()
    thresholds = {k: list(v) for k, v in study_objs["fixed_gh_mc"].outputs.thresholds.items()}
    crows, srows, shares = crossed_rows(trees["crossed"], tables[("random wave", "random_gh_mc")], thresholds,
                                        z_limit, bootstrap)
    rows += crows
    df = pd.DataFrame(rows)
    df.to_csv(out / "pem_vs_mc.csv", index=False)   # with the moment-history rows; the .md and figure without
    cols = ["case", "estimator", "variable", "quantity", "pem", "pem_se", "mc", "mc_low", "mc_high", "pem_error_se",
            "verdict", "pem_runs", "mc_runs"]
    note = "smoke, to be replaced: " if smoke else ""
    header = (f"# PEM against Monte Carlo on the coupled solver ({note}sec44)\n\n"
              f"Good enough: |PEM - MC| <= {z_limit:g} standard errors: the Monte-Carlo one, combined with the "
              "estimate's own (`pem_se`) for the crossed design, whose waves and irregularities are a sample "
              "too; `pem_se` is empty for the 9-point rules, whose error is what is measured. Made by "
              f"`python workflows/pem_vs_mc_real.py{' --smoke' if smoke else ''}`.\n\n")
    df = df[~df.quantity.isin(["mean(t)", "std(t)"])].reset_index(drop=True)
    lw = df[df.variable == "lwrrd"]
    (out / "pem_vs_mc.md").write_text(header + "## Peak LWRRD (m)\n\n" + cc.markdown(lw.to_dict("records"), cols)
                                      + "\n## All responses\n\n" + cc.markdown(df.to_dict("records"), cols),
                                      encoding="utf-8")
    sdf = pd.DataFrame(srows)
    sdf.to_csv(out / "variance_shares.csv", index=False)
    (out / "variance_shares.md").write_text(
        f"# Variance shares of the whole-run peaks ({note}sec44_variance_crossed)\n\n"
        "Unbiased Hoeffding-Sobol components of the crossed design (tbcstudy.stochastic.variance), shares of the "
        "total variance with 90 % pigeonhole-bootstrap intervals; a negative share is zero within the noise.\n\n"
        + cc.markdown(srows, ["response", "factors", "share", "share_low_90", "share_high_90", "component", "runs"]),
        encoding="utf-8")
    files += [str(out / n) for n in ("pem_vs_mc.csv", "pem_vs_mc.md", "variance_shares.csv", "variance_shares.md")]
    title = " (smoke, to be replaced)" if smoke else ""
    files.append(plots.save(plots.pem_error_figure(df, z_limit=z_limit, title="PEM error in Monte-Carlo standard "
                                                   f"errors, sec44{title}"), out / "pem_error.png"))
    if shares:
        files.append(plots.save(plots.variance_share_figure(shares, title=f"Share of the variance of the whole-run "
                                                            f"peaks, sec44{title}"), out / "variance_shares.png"))
        y, m, w, _ = crossed_array(trees["crossed"], "lwrrd")
        fixed = trees["fixed_gauss"]["pem"]
        from tbcstudy.study.sweep import peaks

        fp = peaks(fixed, ["lwrrd"])
        files.append(plots.save(plots.conditional_mean_figure(
            m, y, fixed_magnitude=np.asarray(fp["magnitude"].values), fixed_peak=np.asarray(fp["lwrrd_peak"].values),
            title=f"Peak LWRRD against the magnitude, sec44{title}", scale=1e3, ylabel="peak LWRRD (mm)"),
            out / "conditional_mean.png"))
    summary = {}
    for case, estimator, pem_key, _ in PAIRS:
        sel = df[(df.case == case) & (df.estimator == estimator) & (df.variable == "lwrrd")]
        for q in ("mean", "std"):
            r = sel[sel.quantity == q]
            if not r.empty:
                tag = f"{case.split()[0]}_{'gh' if 'gh' in pem_key else 'gauss'}_lwrrd_{q}"
                summary[f"{tag}_mm"] = 1e3 * float(r.pem.iloc[0])
                summary[f"{tag}_error_se"] = float(r.pem_error_se.iloc[0])
        mc = sel[sel.quantity == "mean"]
        if not mc.empty:
            summary[f"{case.split()[0]}_mc_lwrrd_mean_mm"] = 1e3 * float(mc.mc.iloc[0])
    if "lwrrd" in shares:
        for j, a in enumerate(AXES):
            summary[f"lwrrd_first_order_share_{a}"] = float(shares["lwrrd"].first_order[j])
    summary["files"] = files
    return summary


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--smoke", action="store_true", help="1 car, 2 spans, dt 2e-4 s, 5-point rules, 6 Monte-Carlo runs")
    p.add_argument("--out", type=Path, default=cc.RESULTS / "pem_vs_mc", help="stores, tables and figures")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--scheduler", help="address of an existing dask scheduler")
    p.add_argument("--z", type=float, default=2.0, help="good enough: |PEM - MC| <= Z Monte-Carlo standard errors")
    p.add_argument("--bootstrap", type=int, default=1000, help="bootstrap resamples (std and variance shares)")
    p.add_argument("--analyse-only", action="store_true", help="do not run: analyse the stores as they are")
    a = p.parse_args(argv)
    from tbcstudy.study.design import run_count

    objs = studies(a.smoke)
    paths = store_paths(a.out, a.smoke)
    if a.analyse_only:
        from tbcstudy.study.store import open_store

        trees = {k: open_store(str(v)) for k, v in paths.items()}
    else:
        with cc.client(a.workers, a.scheduler) as c:
            trees = {k: cc.run(objs[k], paths[k], c) for k in STUDIES}
    summary = analyse(trees, objs, a.out, z_limit=a.z, bootstrap=a.bootstrap if not a.smoke else 200,
                      smoke=a.smoke)
    for k, v in summary.items():
        if k != "files":
            print(f"{k}: {v:.6g}")
    full = studies(False) if a.smoke else objs
    runs = {k: sum(run_count(full[k], m) for m in full[k].methods) for k in STUDIES}
    cost = cc.run_cost(trees["fixed_gh_mc"], objs["fixed_gh_mc"])
    for line in cc.cost_lines("pem_vs_mc", cost, sum(runs.values()), cc.full_cost(cost, full["fixed_gh_mc"]),
                              a.workers):
        print(line)
    for f in summary["files"]:
        print(f"wrote {f}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
