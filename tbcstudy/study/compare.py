"""``tbcstudy compare STORE``: the point estimate method against Monte Carlo, for a store holding both designs
of the same random variables, or (``--mc OTHER``, :func:`paired_tree`) the PEM of one store against the Monte
Carlo of another store of the same scenario.

For each response's whole-run peak (the largest |value| over every dim but ``run`` and over time, as in
``analysis.peak``) and, with a sweep, for each sweep point:

- ``mean`` and ``std``: the PEM's weighted moments (seed eq. 38-39) beside the Monte-Carlo estimates with
  their confidence intervals: normal for the mean (mean +- z s / sqrt(n)), bootstrap percentile for the
  standard deviation (``bootstrap`` resamples, seeded, so the table is reproducible);
- ``P(peak > c)`` for the study's thresholds: the PEM's weighted indicator and its polynomial-density estimate
  (the seed's route from moments to probabilities) beside the Monte-Carlo fraction with its Wilson interval;
- ``mean(t)`` and ``std(t)``: the moment histories of the per-time peak; ``pem`` and ``mc`` hold the largest
  value over time, ``pem_rel_error`` the largest |PEM - MC| over time relative to the largest |MC|, and
  ``pem_error_se`` the largest |PEM - MC| over time in units of the Monte-Carlo standard error at that time,
  over the times where that standard error is at least ``INFORMATIVE_SE_SHARE`` of its largest (elsewhere
  every run is the same to rounding).

``pem_error_se`` is (PEM - MC) / (Monte-Carlo standard error): the standard error is s / sqrt(n) for the mean,
the bootstrap standard deviation for the std, and the Wilson half-width / z for a probability (never zero,
also when no run exceeded). |pem_error_se| below about 2 means the Monte-Carlo runs cannot tell the PEM from
the truth; above it, the PEM's error is larger than the Monte-Carlo noise.
"""

from __future__ import annotations

import importlib
import json
import math
import os
import sys
import tomllib
from collections.abc import Mapping

import numpy as np
from scipy import special

from tbcstudy.study import store as st
from tbcstudy.study.analysis import peak, response_names

COLUMNS = ("variable", "units", "quantity", "pem_estimator", "pem", "mc", "mc_low", "mc_high", "mc_se",
           "pem_error_se", "pem_rel_error", "pem_runs", "mc_runs")


class CompareError(ValueError):
    """A store that cannot be compared (no PEM or no Monte-Carlo design, different variables, too few runs)."""


def _z(confidence: float) -> float:
    return float(special.ndtri(0.5 + confidence / 2.0))


def random_variables(ds) -> dict[str, str]:
    """name -> the scenario key it drives, of a method group's random variables."""
    return {k: str(v.attrs["drives"]) for k, v in ds.variables.items() if "drives" in v.attrs}


def _groups(tree, url: str):
    present = [m for m in ("sweep", "pem", "mc") if m in tree.children]
    if "pem" not in present or "mc" not in present:
        raise CompareError(f"{url}: holds the design(s) {present or 'none'}; compare needs a PEM (pem/) and a "
                           "Monte-Carlo (mc/) design of the same variables: a study with [pem] and [monte_carlo]")
    pem, mc = tree["pem"].to_dataset(), tree["mc"].to_dataset()
    rp, rm = random_variables(pem), random_variables(mc)
    if rp != rm or not rp:
        raise CompareError(f"{url}: the PEM's random variables {rp} and the Monte-Carlo's {rm} differ; compare "
                           "needs both designs of the same variables")
    return pem, mc


def paired_tree(pem_store, mc_store, *, storage_options: Mapping | None = None):
    """An in-memory tree with the PEM design (pem/) of ``pem_store`` and the Monte-Carlo design (mc/) of
    ``mc_store`` (paths, URLs or opened stores), for :func:`collect`, :func:`compare_store` and
    :func:`compare_figures`: e.g. a Gauss-rule PEM study against the Monte Carlo a Gauss-Hermite study ran.
    Both must hold the same base scenario with the same overrides (the root attributes ``scenario`` and
    ``scenario_overrides``), else CompareError; the outputs table (thresholds) is the Monte-Carlo store's."""
    import xarray as xr

    trees = {}
    for role, store, group in (("PEM", pem_store, "pem"), ("Monte-Carlo", mc_store, "mc")):
        if hasattr(store, "children"):          # an opened store (DataTree)
            url, tree = f"<{role} tree>", store
        else:
            url = st.store_url(store)
            tree = st.open_store(url, storage_options=storage_options)
        if group not in tree.children:
            raise CompareError(f"{url}: holds the design(s) {list(tree.children) or 'none'}; as the {role} store "
                               f"it needs a {group}/ design")
        trees[group] = (url, tree)
    (pem_url, pem_tree), (mc_url, mc_tree) = trees["pem"], trees["mc"]
    for key in ("scenario", "scenario_overrides"):
        if str(pem_tree.attrs.get(key, "")) != str(mc_tree.attrs.get(key, "")):
            raise CompareError(f"{pem_url} and {mc_url}: their root attribute {key!r} differs; the PEM and the "
                               "Monte Carlo compared must be of the same base scenario")
    return xr.DataTree.from_dict({"/": xr.Dataset(attrs=dict(mc_tree.attrs)), "pem": pem_tree["pem"].to_dataset(),
                                  "mc": mc_tree["mc"].to_dataset()})


def study_outputs(attrs: Mapping) -> dict:
    """The ``[outputs]`` table of the study text stored in a store's root attributes (TOML or JSON)."""
    text = attrs.get("study", "")
    for parse in (json.loads, tomllib.loads):
        try:
            data = parse(text)
        except (ValueError, tomllib.TOMLDecodeError):
            continue
        if isinstance(data, Mapping):
            return dict(data.get("outputs", {}))
    return {}


def _ok(ds, idx):
    status = np.asarray(ds["status"].values)[idx]
    ok = idx[status == st.STATUS_OK]
    w = np.asarray(ds["weight"].values, dtype=float)[ok]
    return ok, (w / w.sum() if ok.size and w.sum() != 0 else w)


def _points(pem, mc):
    """(label columns, PEM run indices, MC run indices) per sweep point, or one entry without a sweep."""
    if "sweep_point" not in pem.coords or "sweep_point" not in mc.coords:
        yield {}, np.arange(pem.sizes["run"]), np.arange(mc.sizes["run"])
        return
    dims = json.loads(pem.attrs.get("sweep_dims", "[]")) if isinstance(pem.attrs.get("sweep_dims"), str) else []
    zipped = json.loads(pem.attrs.get("sweep_zip_coordinates", "[]"))
    names = [d for d in dims if d != "zip_point"] + list(zipped)
    pp, mp = np.asarray(pem["sweep_point"].values), np.asarray(mc["sweep_point"].values)
    for p in np.unique(pp):
        ip, im = np.flatnonzero(pp == p), np.flatnonzero(mp == p)
        label = {"sweep_point": int(p), **{n: pem[n].values[ip[0]].item() for n in names if n in pem.coords}}
        yield label, ip, im


def _bootstrap_std(x: np.ndarray, n_boot: int, seed: int, confidence: float):
    """(lower, upper, standard error) of the sample standard deviation by the percentile bootstrap."""
    rng = np.random.default_rng(seed)
    stds = np.empty(n_boot)
    per = max(1, 2_000_000 // max(x.size, 1))  # resamples per block: bounded memory for large n
    for i in range(0, n_boot, per):
        k = min(per, n_boot - i)
        stds[i:i + k] = np.std(x[rng.integers(0, x.size, (k, x.size))], axis=1, ddof=1)
    a = (1.0 - confidence) / 2.0
    return float(np.quantile(stds, a)), float(np.quantile(stds, 1.0 - a)), float(np.std(stds, ddof=1))


def _row(variable, units, quantity, estimator, pem, mc, lo, hi, se, n_pem, n_mc, **extra):
    with np.errstate(divide="ignore", invalid="ignore"):
        z = (pem - mc) / se if se > 0 else math.nan
        rel = (pem - mc) / abs(mc) if mc != 0 else math.nan
    row = {"variable": variable, "units": units, "quantity": quantity, "pem_estimator": estimator,
           "pem": float(pem), "mc": float(mc), "mc_low": float(lo), "mc_high": float(hi), "mc_se": float(se),
           "pem_error_se": float(z), "pem_rel_error": float(rel), "pem_runs": int(n_pem), "mc_runs": int(n_mc)}
    row.update(extra)
    return row


# the largest error in standard errors over time skips the times whose Monte-Carlo standard error is below this
# share of its largest: there (before the wave arrives) every run is the same to rounding, and a difference of
# rounding over a standard error of rounding says nothing about the PEM (and changed from 16.8 to 31.6 SE between
# two versions whose runs agree within 1e-9)
INFORMATIVE_SE_SHARE = 1.0e-6


def _informative_se(se: np.ndarray) -> float:
    """The standard error above which a time enters the largest error in standard errors (0 if none is finite)."""
    finite = se[np.isfinite(se)]
    return INFORMATIVE_SE_SHARE * float(finite.max()) if finite.size else 0.0


def _history_rows(name, units, qp, wp, qm, z, n_pem, n_mc):
    """Rows of the moment histories of the per-time peak (runs, time), over the times where every run of
    both designs is finite (shorter runs are NaN-padded in time)."""
    finite = np.all(np.isfinite(qp), axis=0) & np.all(np.isfinite(qm), axis=0)
    if not finite.any():
        return []
    qp, qm = qp[:, finite], qm[:, finite]
    n = qm.shape[0]
    pm = wp @ qp
    ps = np.sqrt(np.maximum(wp @ (qp - pm) ** 2, 0.0))
    mm, ms = qm.mean(axis=0), qm.std(axis=0, ddof=1)
    # standard errors per time: s / sqrt(n) for the mean, s sqrt((kurtosis - 1) / (4 n)) for the std
    c = qm - mm
    with np.errstate(divide="ignore", invalid="ignore"):
        kurt = np.mean(c**4, axis=0) / np.mean(c**2, axis=0) ** 2
        se_mean = ms / math.sqrt(n)
        se_std = ms * np.sqrt(np.maximum(kurt - 1.0, 0.0) / (4.0 * n))
    rows = []
    for quantity, p, m, se in (("mean(t)", pm, mm, se_mean), ("std(t)", ps, ms, se_std)):
        d = np.abs(p - m)
        scale = np.max(np.abs(m))
        valid = se > _informative_se(se)
        rows.append({"variable": name, "units": units, "quantity": quantity, "pem_estimator": "weighted points",
                     "pem": float(np.max(p)), "mc": float(np.max(m)), "mc_low": math.nan, "mc_high": math.nan,
                     "mc_se": float(np.nanmax(se)) if np.isfinite(se).any() else math.nan,
                     "pem_error_se": float(np.max(d[valid] / se[valid])) if valid.any() else math.nan,
                     "pem_rel_error": float(np.max(d) / scale) if scale > 0 else math.nan,
                     "pem_runs": int(n_pem), "mc_runs": int(n_mc)})
    return rows


def collect(store, *, storage_options: Mapping | None = None) -> dict:
    """What the table and the figure are made of, read from the store once: the study's outputs table and,
    per sweep point (one without a sweep), its label, the normalised PEM weights of the runs that finished ok
    and the per-time peak (runs, time) of each response in both designs."""
    url = st.store_url(store) if not hasattr(store, "children") else "<tree>"
    tree = store if hasattr(store, "children") else st.open_store(url, storage_options=storage_options)
    pem, mc = _groups(tree, url)
    names = [n for n in response_names(pem) if n in response_names(mc)]
    points = []
    for label, ip, im in _points(pem, mc):
        okp, wp = _ok(pem, ip)
        okm, _ = _ok(mc, im)
        if okp.size == 0 or okm.size < 2:
            where = f" at sweep point {label}" if label else ""
            raise CompareError(f"{url}: {okp.size} PEM and {okm.size} Monte-Carlo runs finished ok{where}; a "
                               "comparison needs >= 1 and >= 2 (see `tbcstudy runs` for the failures)")
        histories = {n: (peak(pem[n].isel(run=okp)).values, peak(mc[n].isel(run=okm)).values) for n in names}
        points.append({"label": label, "weights": wp, "histories": histories})
    units = {n: pem[n].attrs.get("units", "") for n in names}
    return {"outputs": study_outputs(tree.attrs), "names": names, "units": units, "points": points}


def compare_store(store, *, confidence: float = 0.95, bootstrap: int = 2000, seed: int = 0,
                  storage_options: Mapping | None = None, collected: dict | None = None):
    """The comparison table of a store (one row per point, variable and quantity; see the module docstring)
    -> ``pandas.DataFrame``. Raises CompareError (no PEM or MC design, other variables, too few runs) or
    StoreError (no store). ``collected``: the output of :func:`collect`, to read the store only once."""
    import pandas as pd

    from tbcstudy import stochastic

    data = collected or collect(store, storage_options=storage_options)
    outputs = data["outputs"]
    thresholds = {k: [float(x) for x in (v if isinstance(v, list) else [v])]
                  for k, v in dict(outputs.get("thresholds", {})).items()}
    order = int(outputs.get("density_order", 4))
    z = _z(confidence)
    rows = []
    for point in data["points"]:
        label, wp = point["label"], point["weights"]
        for name in data["names"]:
            units = data["units"][name]
            qp, qm = point["histories"][name]  # (run, time)
            xp, xm = np.nanmax(qp, axis=1), np.nanmax(qm, axis=1)
            n_pem = xp.size
            n = xm.size
            pm_, ps_ = float(wp @ xp), float(math.sqrt(max(wp @ (xp - wp @ xp) ** 2, 0.0)))
            mm_, ms_ = float(xm.mean()), float(xm.std(ddof=1))
            se = ms_ / math.sqrt(n)
            rows.append(_row(name, units, "mean", "weighted points", pm_, mm_, mm_ - z * se, mm_ + z * se, se,
                             n_pem, n, **label))
            lo, hi, se_s = _bootstrap_std(xm, bootstrap, seed, confidence)
            rows.append(_row(name, units, "std", "weighted points", ps_, ms_, lo, hi, se_s, n_pem, n, **label))
            for c in thresholds.get(name, []):
                k = int(np.sum(xm > c))
                lo, hi = (float(v) for v in stochastic.wilson_interval(k, n, confidence))
                lo, hi = (0.0 if k == 0 else lo), (1.0 if k == n else hi)  # exact ends, not round-off
                se_p = (hi - lo) / (2.0 * z)
                quantity = f"P(peak > {c:g})"
                rows.append(_row(name, "1", quantity, "weighted points", float(wp @ (xp > c)), k / n, lo, hi, se_p,
                                 n_pem, n, **label))
                if n_pem > 1 and np.ptp(xp) > 0:
                    dens = stochastic.exceedance(xp, [c], wp, method="polynomial", order=order).probability
                    rows.append(_row(name, "1", quantity, f"polynomial density (order {order})",
                                     float(np.ravel(dens)[0]), k / n, lo, hi, se_p, n_pem, n, **label))
            for r in _history_rows(name, units, qp, wp, qm, z, n_pem, n):
                rows.append({**r, **label})
    df = pd.DataFrame(rows)
    first = [c for c in df.columns if c not in COLUMNS]
    return df[first + [c for c in COLUMNS if c in df.columns]]


def running_estimates(x: np.ndarray, confidence: float = 0.95) -> dict[str, np.ndarray]:
    """The Monte-Carlo mean and standard deviation of the first n runs, n = 2 .. len(x), with their confidence
    bands: normal for the mean; for the std the distribution-free delta method, s sqrt((kurtosis - 1)/(4 n))
    (a bootstrap for every n would cost n times more)."""
    x = np.asarray(x, dtype=float)
    z = _z(confidence)
    n = np.arange(1, x.size + 1, dtype=float)
    s1, s2, s3, s4 = (np.cumsum(x**p) for p in (1, 2, 3, 4))
    mean = s1 / n
    m2 = s2 / n - mean**2
    m4 = s4 / n - 4 * mean * s3 / n + 6 * mean**2 * s2 / n - 3 * mean**4
    keep = n >= 2
    n, mean, m2, m4 = n[keep], mean[keep], np.maximum(m2[keep], 0.0), np.maximum(m4[keep], 0.0)
    std = np.sqrt(m2 * n / (n - 1))
    with np.errstate(divide="ignore", invalid="ignore"):
        kurt = np.where(m2 > 0, m4 / m2**2, 1.0)
    se_mean = std / np.sqrt(n)
    se_std = std * np.sqrt(np.maximum(kurt - 1.0, 0.0) / (4.0 * n))
    return {"n": n.astype(int), "mean": mean, "mean_low": mean - z * se_mean, "mean_high": mean + z * se_mean,
            "std": std, "std_low": std - z * se_std, "std_high": std + z * se_std}


def compare_figures(store, out_dir: str, *, confidence: float = 0.95, storage_options: Mapping | None = None,
                    collected: dict | None = None):
    """The comparison figures (``tbcstudy.plots.compare.compare_figures``) of a store; returns the file paths.

    The study layer never imports matplotlib (DESIGN.md): the drawing module is found by name, as the report's.
    """
    data = collected or collect(store, storage_options=storage_options)
    # by name: matplotlib is an optional dependency of the study layer (tests/test_layering.py allow-list)
    draw = importlib.import_module("tbcstudy.plots.compare").compare_figures
    return draw(data, out_dir, confidence=confidence)


def format_table(df) -> str:
    return df.to_string(index=False, float_format=lambda x: f"{x:.5g}", na_rep="-")


def cmd_compare(args) -> int:
    """``tbcstudy compare STORE [--mc STORE] [--csv|--json] [--out DIR]``: exit 2 without both designs."""
    if not 0.0 < args.confidence < 1.0:
        print(f"tbcstudy: error: --confidence {args.confidence}: allowed: between 0 and 1", file=sys.stderr)
        return 2
    if args.bootstrap < 100:
        print(f"tbcstudy: error: --bootstrap {args.bootstrap}: allowed: >= 100", file=sys.stderr)
        return 2
    try:
        source = paired_tree(args.store, args.mc) if args.mc else args.store
        data = collect(source)
        df = compare_store(source, confidence=args.confidence, bootstrap=args.bootstrap, collected=data)
        files = compare_figures(source, args.out, confidence=args.confidence, collected=data) if args.out \
            else []
    except (CompareError, st.StoreError) as exc:
        print(f"tbcstudy: error: {exc}", file=sys.stderr)
        return 2
    if args.out:
        path = os.path.join(args.out, "compare.csv")
        df.to_csv(path, index=False)
        files.append(path)
    if args.json:
        print(df.to_json(orient="records", double_precision=15))
    elif args.csv:
        sys.stdout.write(df.to_csv(index=False))
    else:
        print(format_table(df))
    for f in files:
        print(f"wrote {f}", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    """Add ``compare`` to an argparse subparsers object (handler in ``func``)."""
    p = subparsers.add_parser(
        "compare", help="PEM against Monte Carlo for a store holding both designs",
        description="Mean, standard deviation and threshold exceedance of each response's whole-run peak, and the "
                    "moment histories, PEM beside Monte Carlo with its confidence intervals and the PEM's error in "
                    "Monte-Carlo standard errors. With --mc the Monte Carlo comes from a second store of the same "
                    "scenario. Exit 2 if the store lacks one of the designs.")
    p.add_argument("store", help="zarr store: path or fsspec URL")
    p.add_argument("--mc", metavar="STORE", help="take the Monte-Carlo design from this store (same base scenario) "
                   "and the PEM from STORE")
    fmt = p.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="a JSON list of row objects")
    fmt.add_argument("--csv", action="store_true", help="CSV with a header row")
    p.add_argument("--out", help="directory for the figures (compare*.png) and compare.csv")
    p.add_argument("--confidence", type=float, default=0.95, help="confidence level of the intervals (0.95)")
    p.add_argument("--bootstrap", type=int, default=2000, help="bootstrap resamples for the std (2000)")
    p.set_defaults(func=cmd_compare)
