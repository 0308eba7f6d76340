"""``tbcstudy report STORE``: an HTML page, PNG figures and summary tables (CSV and Markdown) of a study store.

What is shown is decided here, as data (``FigureSpec``: arrays, labels and a caption); the drawing is
``tbcstudy.plots.report`` (DESIGN.md: the study layer never imports matplotlib; ``make_report`` takes the
drawer as an argument and, by default, looks up ``tbcstudy.plots.report.draw_figures`` by name).

Figures: response peak mean +- std against time per method; densities at the chosen times and of the whole-run
peak (polynomial and maximum entropy, negative regions marked, the recommended one drawn solid) over the
Monte-Carlo histogram; reliability curves; first-passage probabilities; fragility curves (the maximum-likelihood
curve with its bootstrap band, or, where the runs cannot identify it, a one-sided binomial bound) with the runs
as ticks; PEM-vs-MC convergence of the mean whole-run peak.

Tables: ``summary`` (one row per method and response), ``density`` (the densities' diagnostics), ``fragility``
(status, counts, fit or bound) and, for a store holding both designs of the same variables, ``comparison``
(PEM against Monte Carlo, ``pem_mc_comparison``). Every file is a function of the store's results: no dates,
no wall times, floats printed to fixed significant digits, PNGs without a Software chunk, so a report
redrawn from the same runs is the same bytes.
"""

from __future__ import annotations

import base64
import csv
import html
import importlib
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from tbcstudy.study import store as st
from tbcstudy.study.analysis import INTENSITY_KEY, peak, response_names

CSV_DIGITS = 6  # significant digits in CSV: well above what the runs resolve, well below rounding noise
TEXT_DIGITS = 4  # in Markdown and HTML
FRAGILITY_SHORT = {  # the summary table's cell; the fragility table has the sentence and the bound
    "fitted": "fitted", "no_exceedance": "not identifiable: no run exceeded (upper bound: fragility table)",
    "all_exceed": "not identifiable: every run exceeded (lower bound: fragility table)",
    "single_intensity": "not identifiable: one intensity", "separable": "not identifiable: separable runs",
    "fit_failed": "fit failed"}


@dataclass(frozen=True)
class FigureSpec:
    """One figure of a report as data: ``kind`` selects the layout in ``tbcstudy.plots.report``."""

    name: str  # file name, e.g. "density_lwrrd.png"
    kind: str  # mean_std | density | curves | fragility | convergence
    caption: str
    data: dict = field(repr=False)


# ------------------------------------------------------------------------------------------------ helpers
def fmt(v, digits: int = CSV_DIGITS) -> str:
    """A table cell: floats to ``digits`` significant digits ("" for NaN), the rest as text."""
    if isinstance(v, bool | np.bool_):
        return "yes" if v else "no"
    if isinstance(v, int | np.integer):
        return str(int(v))
    if isinstance(v, float | np.floating):
        v = float(v)
        if math.isnan(v):
            return ""
        if v == 0.0:
            return "0"
        return f"{v:.{digits}g}"
    return "" if v is None else str(v)


def _label(name: str, da=None) -> str:
    try:
        from tbcstudy.data import schema

        return "peak " + schema.spec(name).label()
    except KeyError:
        attrs = da.attrs if da is not None else {}
        units = attrs.get("units") or ""
        long_name = attrs.get("long_name") or name
        return f"peak {long_name} ({units})" if units else f"peak {long_name}"


def _units(ds, name) -> str:
    return str(ds[name].attrs.get("units", "") or "")


def _weighted_ok(ds):
    status = np.asarray(ds["status"].values)
    ok = np.flatnonzero(status == st.STATUS_OK)
    w = np.asarray(ds["weight"].values, dtype=float)[ok]
    return ok, (w / w.sum() if ok.size and w.sum() != 0 else w)


def _methods(tree) -> list[str]:
    return [m for m in ("pem", "mc") if m in tree.children]


def _group(tree, name):
    return tree[name].to_dataset() if name in tree.children else None


def _nanmax(q, axis):
    with np.errstate(invalid="ignore"):
        finite = np.isfinite(q)
        return np.where(finite.any(axis=axis), np.max(np.where(finite, q, -np.inf), axis=axis), np.nan)


@dataclass
class _Peaks:
    """Per method: time, weights, intensities and, per response, the peak over all dims but run and time."""

    time: np.ndarray
    weights: np.ndarray
    intensity: np.ndarray | None
    q: dict[str, np.ndarray]  # name -> (run_ok, time)

    def whole_run(self, name) -> np.ndarray:
        return _nanmax(self.q[name], axis=1)


def _read_peaks(groups: Mapping, names: Sequence[str]) -> dict[str, _Peaks]:
    out = {}
    for m, ds in groups.items():
        ok, w = _weighted_ok(ds)
        if not ok.size:
            continue
        im = np.asarray(ds[INTENSITY_KEY].values, dtype=float)[ok] if INTENSITY_KEY in ds else None
        out[m] = _Peaks(np.asarray(ds["time"].values), w, im,
                        {n: np.asarray(peak(ds[n].isel(run=ok)).values, dtype=float) for n in names if n in ds})
    return out


# --------------------------------------------------------------------------------------------- provenance
def _design_text(ds) -> str:
    a = ds.attrs
    if a.get("method") == "pem":
        return f"point estimates, rule {a.get('rule', '?')}, {a.get('points_per_variable', '?')} points per variable"
    if a.get("method") == "mc":
        return (f"Monte Carlo, {a.get('sampling', '?')} sampling, {a.get('samples', '?')} samples, "
                f"sampling seed {a.get('sampling_seed', '?')}")
    return str(a.get("method", ""))


def provenance(tree) -> dict:
    """What was run, with which version, study and scenario, and how it went: run counts by status and every
    failed run with its reason and the run's intensity. No dates or wall times (they live in the store)."""
    from tbcstudy._version import __version__

    a = dict(tree.attrs)
    out = {"title": str(a.get("title", "tbcstudy study")), "store_version": str(a.get("tbcstudy_version", "?")),
           "report_version": __version__, "simulator": str(a.get("simulator", "?")),
           # the file's name, not its path: the same study run from another checkout gives the same page
           "study": str(a.get("study", "")), "study_source": os.path.basename(str(a.get("study_source", ""))),
           "scenario": str(a.get("scenario", "")), "designs": {}, "counts": {}, "failed": []}
    for m in _methods(tree):
        ds = tree[m].to_dataset()
        status = np.asarray(ds["status"].values)
        out["designs"][m] = _design_text(ds)
        out["counts"][m] = {"total": int(status.size), "ok": int(np.sum(status == st.STATUS_OK)),
                            "failed": int(np.sum(status == st.STATUS_FAILED)),
                            "missing": int(np.sum(status == st.STATUS_MISSING))}
        reasons = np.asarray(ds["reason"].values)
        im = np.asarray(ds[INTENSITY_KEY].values, dtype=float) if INTENSITY_KEY in ds else None
        for i in np.flatnonzero(status == st.STATUS_FAILED):
            out["failed"].append({"method": m, "run": int(i), "lateral PGA (g)": float(im[i]) if im is not None
                                  else math.nan, "reason": str(reasons[i])})
    return out


# ------------------------------------------------------------------------------------------------- tables
def _meaning(da) -> str:
    """The flag_meanings word of a scalar CF flag variable (e.g. density/{name}_recommended)."""
    meanings = str(da.attrs.get("flag_meanings", "")).split()
    values = [int(v) for v in np.atleast_1d(da.attrs.get("flag_values", range(len(meanings))))]
    v = int(da.values)
    return meanings[values.index(v)] if v in values else str(v)


def _density_at_peak(dens, name, method):
    """(recommended, negative mass, max-ent converged) of the whole-run-peak density, or None."""
    if dens is None or f"{name}_recommended" not in dens:
        return None
    mdim = f"design_{name}"
    if method not in [str(v) for v in dens[mdim].values]:
        return None
    sel = {mdim: method, "point": "peak"}
    return (_meaning(dens[f"{name}_recommended"].sel(sel)),
            float(dens[f"{name}_polynomial_negative_mass"].sel(sel).values),
            bool(dens[f"{name}_maxent_converged"].sel(sel).values))


def summary_rows(tree) -> list[dict]:
    """One row per method and response: runs by status, moments of the whole-run peak, first-passage
    probabilities, the whole-run-peak density's diagnostics and, per threshold, the fragility (median, or why
    it cannot be given and the bound that can)."""
    rows = []
    rel, frag, dens = _group(tree, "reliability"), _group(tree, "fragility"), _group(tree, "density")
    for method in _methods(tree):
        ds = tree[method].to_dataset()
        ok, w = _weighted_ok(ds)
        status = np.asarray(ds["status"].values)
        for name in response_names(ds):
            row = {"method": method, "variable": name, "units": _units(ds, name),
                   "runs": int(status.size), "ok": int(ok.size), "failed": int(np.sum(status == st.STATUS_FAILED)),
                   "missing": int(np.sum(status == st.STATUS_MISSING))}
            if ok.size:
                pk = _nanmax(np.asarray(peak(ds[name].isel(run=ok)).values, dtype=float), axis=1)
                mean = float(np.sum(w * pk))
                row["peak_mean"] = mean
                row["peak_std"] = float(np.sqrt(np.sum(w * (pk - mean) ** 2)))
                row["peak_max"] = float(np.max(pk))
            if rel is not None and f"{name}_first_passage" in rel:
                fp = rel[f"{name}_first_passage"].sel({f"design_{name}": method})
                for thr, p in zip(rel[f"{name}_threshold"].values, fp.values, strict=True):
                    row[f"P(peak>{thr:g})"] = float(p)
            d = _density_at_peak(dens, name, method)
            if d is not None:
                row["density_recommended"], row["polynomial_negative_mass"], row["maxent_converged"] = d
            if frag is not None and f"{name}_median" in frag:
                sel = {f"design_{name}": method}
                for j, thr in enumerate(frag[f"{name}_threshold"].values):
                    row[f"fragility_median_g({thr:g})"] = float(frag[f"{name}_median"].sel(sel).values[j])
                    if f"{name}_fragility_status" in frag:
                        status_ = str(frag[f"{name}_fragility_status"].sel(sel).values[j])
                        row[f"fragility({thr:g})"] = FRAGILITY_SHORT.get(status_, status_)
            rows.append(row)
    return rows


RESIDUAL_FLOOR = 1e-12  # relative moment errors below this are rounding: their digits change from run to run


def _residual(v) -> float | str:
    v = float(v)
    return f"< {RESIDUAL_FLOOR:g}" if np.isfinite(v) and v < RESIDUAL_FLOOR else v


def density_rows(tree) -> list[dict]:
    """The diagnostics of every density from moments in the store (variable x design x point)."""
    dens = _group(tree, "density")
    from tbcstudy.stochastic import recommendation_reason

    rows: list[dict] = []
    if dens is None:
        return rows
    for name in sorted(k[: -len("_recommended")] for k in dens.data_vars if k.endswith("_recommended")):
        mdim = f"design_{name}"
        order = dens[f"{name}_polynomial_pdf"].attrs.get("moments_matched", "")
        unit = dens[f"{name}_polynomial_min_pdf"].attrs.get("units", "")
        for method in [str(v) for v in dens[mdim].values]:
            for point in [str(p) for p in dens["point"].values]:
                sel = {mdim: method, "point": point}

                def val(k, sel=sel, name=name):
                    return dens[f"{name}_{k}"].sel(sel).values.item()

                choice = _meaning(dens[f"{name}_recommended"].sel(sel))
                neg = float(val("polynomial_negative_mass"))
                rows.append({
                    "variable": name, "method": method, "point": point, "moments_matched": order,
                    "recommended": choice,
                    "polynomial_negative_mass": float(val("polynomial_negative_mass")),
                    f"polynomial_min_pdf ({unit})": float(val("polynomial_min_pdf")),
                    "polynomial_moment_residual": _residual(val("polynomial_moment_residual")),
                    "maxent_converged": bool(val("maxent_converged")),
                    "maxent_moment_residual": _residual(val("maxent_moment_residual")),
                    "why": recommendation_reason(choice, neg)})
    return rows


def fragility_rows(tree) -> list[dict]:
    """Per variable, design and threshold: status, exceedances of trials, the fit or what can be said."""
    frag = _group(tree, "fragility")
    rows: list[dict] = []
    if frag is None:
        return rows
    for name in sorted(k[: -len("_fragility_status")] for k in frag.data_vars if k.endswith("_fragility_status")):
        mdim, tdim = f"design_{name}", f"{name}_threshold"
        units = frag[tdim].attrs.get("units", "")
        for method in [str(v) for v in frag[mdim].values]:
            for j, thr in enumerate(frag[tdim].values):
                sel = {mdim: method}
                rows.append({
                    "variable": name, "method": method, f"threshold ({units})": float(thr),
                    "status": str(frag[f"{name}_fragility_status"].sel(sel).values[j]),
                    "exceedances": int(frag[f"{name}_exceedances"].sel(sel).values[j]),
                    "trials": int(frag[f"{name}_trials"].sel(sel).values[j]),
                    "median (g)": float(frag[f"{name}_median"].sel(sel).values[j]),
                    "beta": float(frag[f"{name}_beta"].sel(sel).values[j]),
                    "what the runs say": str(frag[f"{name}_fragility_message"].sel(sel).values[j])})
    return rows


def _random_variables(ds) -> list[str]:
    return sorted(str(k) for k, v in ds.data_vars.items() if v.dims == ("run",)
                  and str(v.attrs.get("long_name", "")).startswith("random variable"))


def pem_mc_comparison(tree, *, thresholds: Mapping[str, Sequence[float]] | None = None,
                      confidence: float = 0.95) -> list[dict]:
    """PEM against Monte Carlo on the whole-run peak of every response both designs hold: mean, standard
    deviation and, per threshold, P(peak > threshold). Each row gives the PEM value, the Monte-Carlo estimate with
    its ``confidence`` interval (mean: normal, +- z s/sqrt(n); std: normal approximation s/sqrt(2(n-1)); P: Wilson)
    and whether the PEM value lies inside it. Empty unless the store holds both designs of the same random
    variables.

    thresholds : variable -> thresholds (default: those of the store's reliability/ group)
    """
    from scipy import special

    from tbcstudy.stochastic import wilson_interval

    if not {"pem", "mc"} <= set(tree.children):
        return []
    pem, mc = tree["pem"].to_dataset(), tree["mc"].to_dataset()
    if _random_variables(pem) != _random_variables(mc):
        return []
    if thresholds is None:
        rel = _group(tree, "reliability")
        thresholds = {} if rel is None else {
            k[: -len("_threshold")]: [float(t) for t in rel[k].values] for k in rel.coords if k.endswith("_threshold")}
    names = [n for n in response_names(pem) if n in response_names(mc)]
    peaks = _read_peaks({"pem": pem, "mc": mc}, names)
    if set(peaks) != {"pem", "mc"}:
        return []
    z = float(special.ndtri(0.5 + confidence / 2))
    rows = []
    for n in names:
        units = _units(pem, n)
        qp, wp = peaks["pem"].whole_run(n), peaks["pem"].weights
        qm = peaks["mc"].whole_run(n)
        qm = qm[np.isfinite(qm)]
        k = qm.size
        pm, ps = float(np.sum(wp * qp)), float(np.sqrt(np.sum(wp * (qp - np.sum(wp * qp)) ** 2)))
        mm = float(np.mean(qm)) if k else math.nan
        ms = float(np.std(qm, ddof=1)) if k > 1 else math.nan
        se_m = ms / math.sqrt(k) if k > 1 else math.nan
        se_s = ms / math.sqrt(2 * (k - 1)) if k > 1 else math.nan
        cells = [("mean of peak", units, pm, mm, mm - z * se_m, mm + z * se_m),
                 ("std of peak", units, ps, ms, ms - z * se_s, ms + z * se_s)]
        for t in thresholds.get(n, ()):
            p_pem = float(np.sum(wp * (qp > t)))
            kk = int(np.sum(qm > t))
            lo, hi = wilson_interval(kk, k, confidence)
            cells.append((f"P(peak > {t:g} {units})".replace(" 1)", ")"), "1", p_pem, kk / k if k else math.nan,
                          float(lo), float(hi)))
        for quantity, u, vp, vm, lo, hi in cells:
            rows.append({"variable": n, "quantity": quantity, "units": u, "PEM": vp, "Monte Carlo": vm,
                         f"MC {100 * confidence:g} % low": lo, f"MC {100 * confidence:g} % high": hi,
                         "PEM inside": bool(lo <= vp <= hi) if np.isfinite([lo, hi, vp]).all() else None,
                         "PEM runs": int(qp.size), "MC runs": int(k)})
    return rows


def _keys(rows) -> list[str]:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    return keys


def _write_csv(path, rows) -> str:
    keys = _keys(rows)
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(keys)
        for r in rows:
            w.writerow([fmt(r.get(k)) for k in keys])
    return path


def _md_table(rows) -> str:
    keys = _keys(rows)
    cell = lambda v: fmt(v, TEXT_DIGITS).replace("|", "\\|")
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    lines += ["| " + " | ".join(cell(r.get(k)) for k in keys) + " |" for r in rows]
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------------------- figures
def _title(m: str) -> str:
    return m.upper() if m in ("pem", "mc") else m


def figure_specs(tree) -> list[FigureSpec]:
    """The report's figures as data (what ``tbcstudy.plots.report.render`` draws)."""
    from tbcstudy.data.schema import inverse_units

    specs: list[FigureSpec] = []
    methods = _methods(tree)
    if not methods:
        return specs
    groups = {m: tree[m].to_dataset() for m in methods}
    names = response_names(groups[methods[0]])
    peaks = _read_peaks(groups, names)
    if peaks and names:
        panels = []
        for n in names:
            series = []
            for m, pk in peaks.items():
                q, w = pk.q[n], pk.weights
                mean = np.sum(w[:, None] * q, axis=0)
                std = np.sqrt(np.sum(w[:, None] * (q - mean) ** 2, axis=0))
                series.append({"label": _title(m), "time": pk.time, "mean": mean, "std": std})
            units = _units(groups[methods[0]], n) or "1"
            panels.append({"ylabel": f"peak {n} ({units})", "title": _label(n, groups[methods[0]][n]),
                           "series": series})
        specs.append(FigureSpec("response_mean_std.png", "mean_std", (
            "Mean ± one standard deviation over the runs that finished ok of each response's peak (its largest "
            "magnitude over wheels, cars or directions) against time; PEM moments use the design weights, "
            "Monte-Carlo runs count equally."), {"panels": panels}))

    dens, rel, frag = _group(tree, "density"), _group(tree, "reliability"), _group(tree, "fragility")
    thresholded = [n for n in names if rel is not None and f"{n}_exceedance" in rel]
    for n in thresholded:
        label = _label(n, groups[methods[0]][n])
        units = _units(groups[methods[0]], n)
        if dens is not None and f"{n}_x" in dens:
            specs.append(_density_spec(n, label, units, inverse_units(units), dens, groups, peaks))
        time, thr = rel["time"].values, rel[f"{n}_threshold"].values
        for var, fname, ylabel, caption in (
                (f"{n}_reliability", f"reliability_{n}.png", "reliability P(peak <= threshold)",
                 f"Reliability R(t) = P(peak {n}(t) <= threshold) at each time, from the weighted runs (a "
                 "weighted count) and, for PEM, from the polynomial density of the moments at each time."),
                (f"{n}_first_passage_curve", f"first_passage_{n}.png", "first-passage probability",
                 f"First-passage probability P(max over [0, t] of peak {n} > threshold): the weighted share of "
                 "runs whose running maximum has crossed the threshold by time t.")):
            ys = {}
            for m in [str(v) for v in rel[f"design_{n}"].values]:
                for j, c in enumerate(thr):
                    ys[f"{_title(m)} threshold {c:g} {units}"] = rel[var].sel({f"design_{n}": m}).values[j]
                    if var.endswith("_reliability") and m == "pem":
                        ys[f"PEM density, threshold {c:g} {units}"] = 1.0 - rel[f"{n}_exceedance_density"].sel(
                            {f"design_{n}": m}).values[j]
            flat = [float(v) for v in {float(np.nanmax(y)) for y in ys.values()} | {float(np.nanmin(y))
                                                                                 for y in ys.values()}]
            if len(flat) == 1:  # a constant 0 or 1 is a result, not a broken figure: say so
                caption += (f" Every curve is {flat[0]:g} throughout: "
                            + ("no run exceeded a threshold." if (flat[0] == 1.0) == var.endswith("_reliability")
                               else "every run exceeded the thresholds."))
            specs.append(FigureSpec(fname, "curves", caption, {"x": time, "ys": ys, "xlabel": "time (s)",
                                                               "ylabel": ylabel, "title": label,
                                                               "ylim": (-0.03, 1.03)}))
        if frag is not None and f"{n}_fragility" in frag:
            specs.append(_fragility_spec(n, label, units, frag, peaks))
        if "mc" in peaks and "pem" in peaks:
            q = peaks["mc"].whole_run(n)
            q = q[np.isfinite(q)]
            k = np.arange(1, q.size + 1)
            running = np.cumsum(q) / k
            sd = np.array([np.std(q[:i], ddof=1) if i > 1 else np.nan for i in k])
            ref = float(np.sum(peaks["pem"].weights * peaks["pem"].whole_run(n)))
            specs.append(FigureSpec(f"convergence_{n}.png", "convergence", (
                f"Monte-Carlo running mean of the whole-run peak {n} (± 2 standard errors) against the number of "
                f"samples, and the PEM estimate from {peaks['pem'].weights.size} runs (dashed)."),
                {"n": k, "running": running, "band": 2 * sd / np.sqrt(k), "reference": {"PEM": ref},
                 "ylabel": f"mean {label}", "title": "PEM vs Monte-Carlo convergence"}))
    return specs


def _density_spec(n, label, units, inv, dens, groups, peaks) -> FigureSpec:
    mdim = f"design_{n}"
    has_diag = f"{n}_recommended" in dens
    panels, picks = [], []
    order = dens[f"{n}_polynomial_pdf"].attrs.get("moments_matched", "")
    for k, p in enumerate(str(v) for v in dens["point"].values):
        pdfs, recommended = {}, []
        for m in [str(v) for v in dens[mdim].values]:
            sel = {mdim: m}
            poly_label, me_label = f"{_title(m)} polynomial", f"{_title(m)} max-entropy"
            if has_diag:
                neg = float(dens[f"{n}_polynomial_negative_mass"].sel(sel).values[k])
                conv = bool(dens[f"{n}_maxent_converged"].sel(sel).values[k])
                poly_label += f" (negative mass {fmt(neg, 2)})"
                me_label += " (converged)" if conv else " (NOT converged)"
                choice = _meaning(dens[f"{n}_recommended"].sel(sel).isel(point=k))
                if choice == "polynomial":
                    poly_label = poly_label[:-1] + "; recommended)"
                    recommended.append(poly_label)
                elif choice == "maxent":
                    me_label = me_label[:-1] + "; recommended)"
                    recommended.append(me_label)
                pick = {"polynomial": "polynomial", "maxent": "max-entropy"}.get(choice, "none (no usable density)")
                picks.append(f"{_title(m)} at {p}: {pick}")
            pdfs[poly_label] = dens[f"{n}_polynomial_pdf"].sel(sel).values[k]
            pdfs[me_label] = dens[f"{n}_maxent_pdf"].sel(sel).values[k]
        samples = None
        if "mc" in peaks:
            q = peaks["mc"].q[n]
            samples = _nanmax(q, axis=1) if p == "peak" else q[:, int(np.argmin(np.abs(
                peaks["mc"].time - float(p[2:-1]))))]
        panels.append({"x": dens[f"{n}_x"].values[k], "pdfs": pdfs, "samples": samples, "xlabel": label,
                       "ylabel": f"probability density ({inv})", "title": "whole-run peak" if p == "peak" else p,
                       "recommended": recommended if has_diag else None})
    rec = (" Recommended (drawn solid, the other dashed): " + "; ".join(picks) + ". The density table gives "
           "the reasons."
           if picks else " (This store predates the density diagnostics: re-run the study to write them.)")
    caption = (f"Densities of the peak {n} from its first {order} moments: the seed's best-square polynomial "
               f"(eq. 40-41) and the maximum-entropy density, per design, over the Monte-Carlo histogram where "
               f"there is one. Both match the moments; the polynomial can go negative (shaded in its colour, its "
               f"negative probability mass in the legend), the maximum-entropy density cannot.{rec}")
    return FigureSpec(f"density_{n}.png", "density", caption, {"panels": panels})


def _fragility_spec(n, label, units, frag, peaks) -> FigureSpec:
    mdim, tdim = f"design_{n}", f"{n}_threshold"
    has_status = f"{n}_fragility_status" in frag
    panels, sentences = [], []
    grid = frag["intensity"].values
    for j, c in enumerate(frag[tdim].values):
        designs, notes = [], []
        for m in [str(v) for v in frag[mdim].values]:
            sel = {mdim: m}
            d = {"name": _title(m), "curve": frag[f"{n}_fragility"].sel(sel).values[j],
                 "lower": frag[f"{n}_fragility_lower"].sel(sel).values[j],
                 "upper": frag[f"{n}_fragility_upper"].sel(sel).values[j]}
            if has_status:
                msg = str(frag[f"{n}_fragility_message"].sel(sel).values[j])
                notes.append(f"{_title(m)}: {msg}")
                sentences.append(f"{_title(m)}, threshold {c:g} {units}: {msg}.")
                kind = str(frag[f"{n}_fragility_bound_kind"].sel(sel).values[j])
                if kind != "none":
                    d["bound"], d["bound_kind"] = frag[f"{n}_fragility_bound"].sel(sel).values[j], kind
            pk = peaks.get(m)
            if pk is not None and pk.intensity is not None:
                d["ticks"] = (pk.intensity, (pk.whole_run(n) > c).astype(float))
            designs.append(d)
        panels.append({"title": f"threshold {c:g} {units}", "designs": designs, "notes": notes})
    caption = (f"Fragility of the event 'peak {n} over the run > threshold' against the run's lateral PGA, one "
               "trial per run. Where runs both exceed and do not, the lognormal curve is fitted by binomial "
               "maximum likelihood with a 90 % case-bootstrap band; where none (or every run) exceeds, the curve "
               "is not identifiable and the dashed step is the one-sided 95 % binomial bound that the runs do "
               "give (each run an independent trial, fragility non-decreasing in PGA). Ticks: the runs, at 1 if "
               "they exceeded, 0 if not. " + " ".join(sentences))
    return FigureSpec(f"fragility_{n}.png", "fragility", caption,
                      {"intensity": grid, "panels": panels, "xlabel": "lateral PGA (g)"})


# -------------------------------------------------------------------------------------------------- HTML
_CSS = """
body { font-family: sans-serif; max-width: 1100px; margin: 1.5em auto; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.5em 0 1em; }
th, td { border: 1px solid #bbb; padding: 2px 6px; text-align: left; vertical-align: top; white-space: nowrap; }
td.text { white-space: normal; min-width: 18em; max-width: 36em; } div.wide { overflow-x: auto; }
th { background: #eee; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
pre { background: #f6f6f6; border: 1px solid #ddd; padding: 0.6em; overflow-x: auto; font-size: 0.8em; }
figure { margin: 1em 0 2em; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; margin-top: 0.3em; } .warn { color: #a00; } .note { color: #555; }
"""


def _html_table(rows) -> str:
    if not rows:
        return "<p class='note'>(none)</p>"
    keys = _keys(rows)
    out = ["<div class=wide><table>", "<tr>" + "".join(f"<th>{html.escape(k)}</th>" for k in keys) + "</tr>"]
    for r in rows:
        cells = []
        for k in keys:
            v = r.get(k)
            num = isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool | np.bool_)
            text = fmt(v, TEXT_DIGITS)
            cls = " class=num" if num else (" class=text" if len(text) > 24 else "")
            cells.append(f"<td{cls}>{html.escape(text)}</td>")
        out.append("<tr>" + "".join(cells) + "</tr>")
    out.append("</table></div>")
    return "\n".join(out)


def _img_src(path: str, out_dir: str, embed: bool) -> str:
    if embed:
        with open(path, "rb") as fh:
            return "data:image/png;base64," + base64.b64encode(fh.read()).decode("ascii")
    return html.escape(os.path.relpath(path, out_dir).replace(os.sep, "/"))


def render_html(prov: dict, tables: Sequence[tuple[str, str, list[dict]]], figures: Sequence[tuple[str, str]],
                out_dir: str, *, embed: bool = False) -> str:
    """The report page: provenance, tables (title, intro, rows), figures (path, caption). No scripts, no
    network: styles inline, images beside the page (relative links) or, with ``embed``, as data URIs."""
    e = html.escape
    counts = [{"design": m, "how": prov["designs"].get(m, ""), **c} for m, c in prov["counts"].items()]
    failed = prov["failed"]
    versions = f"tbcstudy {e(prov['store_version'])}"
    if prov["report_version"] != prov["store_version"]:
        versions += f" (this page drawn by tbcstudy {e(prov['report_version'])})"
    parts = ["<!DOCTYPE html>", "<html lang='en'>", "<head>", "<meta charset='utf-8'>",
             "<meta http-equiv='Content-Security-Policy' content=\"default-src 'none'; img-src 'self' data: file:; "
             "style-src 'unsafe-inline'\">",
             f"<title>{e(prov['title'])}</title>", f"<style>{_CSS}</style>", "</head>", "<body>",
             f"<h1>{e(prov['title'])}</h1>",
             f"<p>Made by {versions} with the simulator <code>{e(prov['simulator'])}</code>"
             + (f" from <code>{e(prov['study_source'])}</code>" if prov["study_source"] else "") + ".</p>",
             "<h2 id='runs'>Runs</h2>", _html_table(counts)]
    if failed:
        parts += [f"<p class='warn'>{len(failed)} run(s) failed. Failed runs are data: they are left out of every "
                  "estimate below and redone only when the study is run again with <code>--retries N</code>.</p>",
                  _html_table(failed)]
    else:
        parts.append("<p>No run failed.</p>")
    if any(c["missing"] for c in prov["counts"].values()):
        parts.append("<p class='warn'>Some runs are missing: re-run the same <code>tbcstudy study</code> command "
                     "to finish them; the estimates below use the runs that finished ok.</p>")
    for title, intro, rows in tables:
        anchor = title.lower().split()[0]
        if not rows and title.startswith("Comparison"):
            parts += [f"<h2 id='{e(anchor)}'>{e(title)}</h2>", "<p class='note'>This store does not hold both a PEM "
                      "and a Monte-Carlo design of the same random variables: nothing to compare.</p>"]
            continue
        parts += [f"<h2 id='{e(anchor)}'>{e(title)}</h2>", f"<p>{e(intro)}</p>" if intro else "", _html_table(rows)]
    parts.append("<h2 id='figures'>Figures</h2>")
    for k, (path, caption) in enumerate(figures, 1):
        src = _img_src(path, out_dir, embed)
        parts.append(f"<figure id='fig{k}'><img src='{src}' alt='{e(os.path.basename(path))}'>"
                     f"<figcaption><b>Figure {k}.</b> {e(caption)}</figcaption></figure>")
    parts += ["<h2 id='study'>Study file</h2>", f"<pre>{e(prov['study'])}</pre>",
              "<h2 id='scenario'>Base scenario</h2>", f"<pre>{e(prov['scenario'])}</pre>",
              "<p class='note'>Dates and wall times are in the store's attributes and run_seconds; they are left out "
              "here so that this page is a function of the results alone.</p>", "</body>", "</html>"]
    return "\n".join(p for p in parts if p) + "\n"


# --------------------------------------------------------------------------------------------- the verb
def _default_drawer() -> Callable[[Sequence[FigureSpec], str], list[str]]:
    # looked up by name so that importing tbcstudy.study never imports matplotlib (DESIGN.md layering)
    return importlib.import_module("tbcstudy.plots.report").draw_figures


def make_report(url, out_dir: str, *, storage_options: Mapping | None = None, embed_images: bool = False,
                draw: Callable[[Sequence[FigureSpec], str], list[str]] | None = None) -> list[str]:
    """Write the report of the store at ``url`` into ``out_dir``; returns the files written.

    Files: the figures (PNG), summary.csv and, where the store has them, density.csv, fragility.csv and
    comparison.csv; summary.md (every table), index.html (the page; figures beside it, or embedded as data
    URIs with ``embed_images``). ``draw(specs, out_dir) -> paths`` renders the figures (default:
    ``tbcstudy.plots.report.draw_figures``).
    """
    tree = st.open_store(url, storage_options=storage_options)
    os.makedirs(out_dir, exist_ok=True)
    specs = figure_specs(tree)
    paths = (draw or _default_drawer())(specs, out_dir)
    files = list(paths)
    prov = provenance(tree)
    tables = [
        ("Summary", "One row per design and response; peaks are the largest magnitude over wheels, cars or "
         "directions, moments over the runs that finished ok (PEM: design weights).", summary_rows(tree)),
        ("Comparison of PEM and Monte Carlo", "Whole-run peak of each response: the PEM estimate against the "
         "Monte-Carlo estimate and its 95 % interval.", pem_mc_comparison(tree)),
        ("Density diagnostics", "Every density from moments with how far it can be trusted: the polynomial's "
         "negative probability mass, how well each reproduces the moments it was built from, whether the "
         "maximum-entropy solve converged, and which one to read.", density_rows(tree)),
        ("Fragility", "Per design and threshold: the lognormal fit where the runs identify it, otherwise why not "
         "and the one-sided 95 % binomial bound they do give.", fragility_rows(tree)),
    ]
    for table, fname in zip(tables, ("summary.csv", "comparison.csv", "density.csv", "fragility.csv"), strict=True):
        rows = table[2]
        if rows:
            files.append(_write_csv(os.path.join(out_dir, fname), rows))
    md_path = os.path.join(out_dir, "summary.md")
    with open(md_path, "w", encoding="utf-8") as fh:
        fh.write(f"# {prov['title']}\n\n")
        for title, intro, rows in tables:
            if rows:
                fh.write(f"## {title}\n\n{intro}\n\n{_md_table(rows)}\n")
    files.append(md_path)
    captions = {s.name: s.caption for s in specs}
    html_path = os.path.join(out_dir, "index.html")
    with open(html_path, "w", encoding="utf-8") as fh:
        fh.write(render_html(prov, tables, [(p, captions.get(os.path.basename(p), "")) for p in paths], out_dir,
                             embed=embed_images))
    files.append(html_path)
    return files
