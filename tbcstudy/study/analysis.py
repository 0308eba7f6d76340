"""The study's analysis groups, computed by the driver from the run groups at the end of a study.

- ``summary/``: weighted moments per time of every response, per method (seed eq. 38-39; PEM weights, equal
  Monte-Carlo weights) over the runs that finished ok: ``{var}_mean``, ``_std``, ``_skewness``, ``_kurtosis``
  (design, time, ...) with ``design`` = "pem" | "mc" (not "method": that is a keyword of ``.sel``), and
  ``runs_ok`` (design). The other groups use ``design_{var}`` dims.
- ``density/``: for each variable with thresholds, its *peak* (the largest |value| over every dim except run
  and time, e.g. the worst wheel) at the ``outputs.density_times_s`` and over the whole run ("peak"): the
  polynomial (seed eq. 40-41) and maximum-entropy densities from the weighted moments, and the MC histogram.
- ``reliability/``: P(peak(t) > threshold) per time (``_exceedance``), its complement ``_reliability``, the
  first-passage curve P(max_{s<=t} peak(s) > threshold) and the whole-run first-passage probability; from the
  weighted runs (indicator estimate) and, for every method, from the polynomial density at each time.
- ``fragility/``: lognormal fragility of "peak over the run > threshold" against the run's lateral PGA (g),
  by binomial maximum likelihood, one trial per run, with a case-bootstrap band; where the runs cannot identify
  the curve (no exceedance, all exceeding, separable), its status says why and a one-sided binomial bound says
  what they do tell. ``outputs.intensity_measure`` chooses that PGA: "pga" the record's (the run's
  ``earthquake.pga_g.lateral``), "pga_in_window" the peak while the train is on the bridge (the run's
  ``pga_in_window_g``, lateral).

Every variable of every group carries ``units`` and ``long_name`` (``tbcstudy.data.schema.complete_attrs``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import xarray as xr

from tbcstudy.study import store as st

INTENSITY = "pga_lateral_g"                # the run coordinate of the lateral PGA (g)
INTENSITY_KEY = "earthquake.pga_g.lateral"  # its dotted-name variable, in stores made before the coordinates
WINDOW_INTENSITY = "pga_in_window_g"        # (run, component) output of the simulator
INTENSITY_LABELS = {"pga": "lateral peak ground acceleration",
                    "pga_in_window": "lateral peak ground acceleration while the train is on the bridge"}


def intensity(ds: xr.Dataset) -> np.ndarray | None:
    """Each run's lateral PGA (g), from its coordinate or, in an older store, its dotted-name variable."""
    for name in (INTENSITY, INTENSITY_KEY):
        if name in ds.variables:
            return np.asarray(ds[name].values, dtype=float)
    return None


def run_intensity(ds: xr.Dataset, measure: str = "pga") -> np.ndarray | None:
    """(run,) intensity of each run in g for the fragility (``outputs.intensity_measure``), None if absent."""
    if measure == "pga_in_window":
        if WINDOW_INTENSITY not in ds:
            return None
        return np.asarray(ds[WINDOW_INTENSITY].sel(component="lateral").values, dtype=float)
    return intensity(ds)


def _ok_runs(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    status = np.asarray(ds["status"].values)
    ok = np.flatnonzero(status == st.STATUS_OK)
    w = np.asarray(ds["weight"].values, dtype=float)[ok]
    w = w / w.sum() if ok.size and w.sum() != 0 else w
    return ok, w


def response_names(ds: xr.Dataset) -> list[str]:
    """Time-dependent responses with moments, sorted by name (a store's listing order is the filesystem's, so
    reports would change from run to run); flags (``flag_values``, e.g. contact_state) are categories."""
    return sorted(k for k, v in ds.data_vars.items() if v.dims[:2] == ("run", "time") and "flag_values" not in v.attrs)


BLOCK_ELEMENTS = 2**24  # values read at once (128 MB of float64): the run groups of a real study do not fit


def _run_blocks(da: xr.DataArray):
    """Slices of the run axis so that one block of ``da`` holds at most BLOCK_ELEMENTS values. The store chunks
    a response by run (``store._response_template``: one chunk holds a run's whole time axis), so blocks of runs
    read each chunk once; blocks of time steps read every chunk once per block (11 times for sec44's wheels,
    which made the analysis of a 1,000-run store take 4 minutes)."""
    per_run = max(1, da.size // max(1, da.sizes.get("run", 1)))
    step = max(1, BLOCK_ELEMENTS // per_run)
    n = da.sizes.get("run", 1)
    return [slice(i, min(i + step, n)) for i in range(0, n, step)]


def peak(da: xr.DataArray) -> xr.DataArray:
    """max |value| over every dim except run and time (NaN-aware), read block by block along the runs."""
    other = [d for d in da.dims if d not in ("run", "time")]
    if not other:
        return np.abs(da).load()
    parts = [np.abs(da.isel(run=b).load()).max(other) for b in _run_blocks(da)]
    return parts[0] if len(parts) == 1 else xr.concat(parts, dim="run")


def _moments(values: np.ndarray, w: np.ndarray, order: int):
    from tbcstudy import stochastic

    return stochastic.moments(values, w, order=order, axis=0)


def _run_moments(da: xr.DataArray, w: np.ndarray, order: int):
    """Weighted moments over the runs of the stored ``da`` (runs first), read by blocks of runs."""
    from tbcstudy import stochastic

    return stochastic.blocked_moments(lambda b: da.isel(run=b).values, _run_blocks(da), w, order)


def _summary(groups: Mapping[str, xr.Dataset]) -> xr.Dataset:
    parts = []
    for method, ds in groups.items():
        ok, w = _ok_runs(ds)
        data = {}
        for name in response_names(ds):
            da = ds[name]
            if ok.size == 0 or not np.issubdtype(da.dtype, np.floating):
                continue  # flags such as contact_state have no moments
            m = _run_moments(da.isel(run=ok), w, 4)
            dims, attrs = da.dims[1:], da.attrs
            units = attrs.get("units", "")
            label = attrs.get("long_name", name)
            data[f"{name}_mean"] = (dims, m.mean, {"units": units, "long_name": f"mean of {label}"})
            data[f"{name}_std"] = (dims, m.std, {"units": units, "long_name": f"standard deviation of {label}"})
            data[f"{name}_skewness"] = (dims, m.skewness, {"units": "1", "long_name": f"skewness of {label}"})
            data[f"{name}_kurtosis"] = (dims, m.kurtosis, {"units": "1",
                                                                "long_name": f"Pearson kurtosis of {label}"})
        coords = {k: v for k, v in ds.coords.items() if "run" not in v.dims}
        part = xr.Dataset(data, coords=coords)
        part["runs_ok"] = xr.DataArray(ok.size)
        parts.append(part.expand_dims(design=np.array([method], dtype=object)))
    out = xr.concat(parts, dim="design", data_vars="all", coords="minimal", compat="override", join="outer")
    out.attrs["description"] = "weighted moments per time over the runs that finished ok (seed eq. 38-39)"
    return out


def _support(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A support [a, b] per column around the values: 25 % of the range beyond each end, a >= 0 for >= 0 data."""
    lo, hi = np.nanmin(values, axis=0), np.nanmax(values, axis=0)
    r = np.maximum(hi - lo, 1e-12 * np.maximum(1.0, np.abs(hi)))
    a = lo - 0.25 * r
    a = np.where(lo >= 0, np.maximum(a, 0.0), a)
    return a, hi + 0.25 * r


def _density_fit(values: np.ndarray, w: np.ndarray, order: int, kind: str):
    """Density objects for columns of ``values`` (runs, points)."""
    from tbcstudy import stochastic

    m = _moments(values, w, order)
    a, b = _support(values)
    if kind == "polynomial":
        return stochastic.polynomial_pdf(m.raw, (a, b), order)
    return stochastic.maxent_pdf(m.raw, (a, b), order, n_quad=128)  # 128 nodes: ample for order <= 12, and fast


DIAGNOSTICS = {  # density/ variables with a (design, point) value each: name suffix -> (long name, units)
    "polynomial_negative_mass": ("probability mass where the polynomial density is negative", "1"),
    "polynomial_min_pdf": ("smallest value of the polynomial density on its support", None),
    "polynomial_moment_residual": ("largest relative error of the polynomial density's moments mu_0..mu_n", "1"),
    "maxent_converged": ("maximum-entropy solve converged (1) or not (0)", "1"),
    "maxent_moment_residual": ("largest relative error of the maximum-entropy density's moments mu_0..mu_n", "1"),
}


def _ok_peaks(groups, variables) -> dict[tuple[str, str], xr.DataArray]:
    """``peak`` of every thresholded variable over each group's ok runs, read once for the three analyses that
    use it (density, reliability, fragility)."""
    out = {}
    for method, ds in groups.items():
        ok, _ = _ok_runs(ds)
        for name in variables:
            if name in ds and ok.size:
                out[(method, name)] = peak(ds[name].isel(run=ok))
    return out


def _density(groups, study, variables, peaks=None) -> xr.Dataset:
    peaks = _ok_peaks(groups, variables) if peaks is None else peaks
    from tbcstudy import stochastic
    from tbcstudy.data.schema import inverse_units

    order = study.outputs.density_order
    data, coords = {}, {}
    labels = [f"t={t:g}s" for t in study.outputs.density_times_s] + ["peak"]
    excluded: dict[str, int] = {}
    for name in variables:
        per_method_values = {}
        for method, ds in groups.items():
            ok, w = _ok_runs(ds)
            if name not in ds or ok.size < 2:
                continue
            q = peaks[(method, name)]
            cols = [q.sel(time=t, method="nearest").values for t in study.outputs.density_times_s]
            cols.append(q.max("time").values)
            vals = np.column_stack(cols)
            # a run that derailed before a density time has no value there (NaN after the event): the densities
            # are of the runs still on the rails (conditional on no derailment), their count in the attributes
            keep = np.all(np.isfinite(vals), axis=1)
            excluded[method] = int((~keep).sum())
            if keep.sum() < 2:
                continue
            per_method_values[method] = (vals[keep], w[keep] / np.sum(w[keep]))
        if not per_method_values:
            continue
        allv = np.concatenate([v for v, _ in per_method_values.values()])
        a, b = _support(allv)
        x = np.linspace(0, 1, 201)[None, :] * (b - a)[:, None] + a[:, None]  # (point, x)
        methods = list(per_method_values)
        poly = np.full((len(methods), len(labels), x.shape[1]), np.nan)
        maxent = np.full_like(poly, np.nan)
        diag = {k: np.full((len(methods), len(labels)), np.nan) for k in DIAGNOSTICS}
        diag["maxent_converged"][:] = 0
        chosen = np.full((len(methods), len(labels)), "none", dtype=object)
        for j, method in enumerate(methods):
            values, w = per_method_values[method]
            if np.all(np.nanmax(values, axis=0) > np.nanmin(values, axis=0)):
                dp = _density_fit(values, w, order, "polynomial")
                dm = _density_fit(values, w, order, "maxent")
                poly[j] = dp.pdf(x.T).T
                maxent[j] = dm.pdf(x.T).T
                qp, qm = stochastic.quality(dp), stochastic.quality(dm)
                diag["polynomial_negative_mass"][j] = qp.negative_mass
                diag["polynomial_min_pdf"][j] = qp.min_pdf
                diag["polynomial_moment_residual"][j] = qp.moment_residual
                diag["maxent_converged"][j] = qm.converged
                diag["maxent_moment_residual"][j] = qm.moment_residual
                chosen[j] = stochastic.recommend(dp, dm)[0]
        units = groups[methods[0]][name].attrs.get("units", "")
        inv = inverse_units(units)
        mdim = "design_" + name
        data[f"{name}_x"] = (("point", f"{name}_xi"), x, {"units": units, "long_name": f"peak {name}"})
        data[f"{name}_polynomial_pdf"] = ((mdim, "point", f"{name}_xi"), poly, {
            "units": inv, "moments_matched": order,
            "long_name": f"polynomial density of peak {name} (seed eq. 40-41, matches mu_0..mu_{order}; "
                         "may be negative)"})
        data[f"{name}_maxent_pdf"] = ((mdim, "point", f"{name}_xi"), maxent, {
            "units": inv, "moments_matched": order,
            "long_name": f"maximum-entropy density of peak {name} (matches mu_0..mu_{order}; positive)"})
        for k, (long_name, u) in DIAGNOSTICS.items():
            vals = diag[k].astype(np.int8) if k == "maxent_converged" else diag[k]
            data[f"{name}_{k}"] = ((mdim, "point"), vals, {"units": u or inv, "long_name": long_name})
        codes = np.vectorize(stochastic.RECOMMENDATIONS.index, otypes=[np.int8])(chosen)
        data[f"{name}_recommended"] = ((mdim, "point"), codes, {
            "units": "1", "long_name": "density recommended for reading (see flag_meanings)",
            "flag_values": np.arange(len(stochastic.RECOMMENDATIONS), dtype=np.int8),
            "flag_meanings": " ".join(stochastic.RECOMMENDATIONS)})
        coords[mdim] = np.array(methods, dtype=object)
        if "mc" in per_method_values:
            values, _ = per_method_values["mc"]
            edges = np.stack([np.histogram_bin_edges(values[:, k], bins=30) for k in range(values.shape[1])])
            hist = np.stack([np.histogram(values[:, k], bins=edges[k], density=True)[0]
                             for k in range(values.shape[1])])
            data[f"{name}_histogram"] = (("point", f"{name}_bin"), hist, {
                "units": inv, "long_name": f"Monte-Carlo histogram density of peak {name}"})
            data[f"{name}_bin_edges"] = (("point", f"{name}_edge"), edges, {
                "units": units, "long_name": f"histogram bin edges of peak {name}"})
    ds = xr.Dataset(data, coords={"point": np.array(labels, dtype=object), **coords})
    ds.attrs["description"] = ("densities of each thresholded variable's peak (max |value| over all dims but "
                               "run and time) at outputs.density_times_s and over the whole run ('peak'), with "
                               "their diagnostics and the density recommended for reading; runs with no value "
                               "at a density time (ended at a derailment before it) are left out of all of them")
    ds.attrs["runs_left_out_derailed"] = int(sum(excluded.values()))
    return ds


def _reliability(groups, study, variables, peaks=None) -> xr.Dataset:
    peaks = _ok_peaks(groups, variables) if peaks is None else peaks
    from tbcstudy import stochastic

    exceedance, first_passage = stochastic.exceedance, stochastic.first_passage
    order = study.outputs.density_order
    data, coords = {}, {}
    for name in variables:
        thr = np.asarray(study.outputs.thresholds[name], dtype=float)
        units = next((g[name].attrs.get("units") for g in groups.values() if name in g), None) or "1"
        coords[f"{name}_threshold"] = (f"{name}_threshold", thr, {"units": units,
                                                                  "long_name": f"threshold of peak {name}"})
        methods, out = [], {k: [] for k in ("p", "lo", "hi", "dens", "fpc", "fp")}
        time = None
        for method, ds in groups.items():
            ok, w = _ok_runs(ds)
            if name not in ds or ok.size == 0:
                continue
            q = peaks[(method, name)].values  # (run, time)
            time = ds["time"].values
            e = exceedance(q, thr, w, method="count", axis=0)
            out["p"].append(e.probability)
            out["lo"].append(e.lower)
            out["hi"].append(e.upper)
            out["dens"].append(exceedance(q, thr, w, method="polynomial", order=order, axis=0).probability
                               if ok.size > 1 else np.full_like(e.probability, np.nan))
            out["fpc"].append(first_passage(q, thr, w, cumulative=True, axis=0, time_axis=1).probability)
            out["fp"].append(first_passage(q, thr, w, axis=0, time_axis=1).probability)
            methods.append(method)
        if not methods:
            continue
        mdim, tdim = "design_" + name, f"{name}_threshold"
        coords[mdim] = np.array(methods, dtype=object)
        dims = (mdim, tdim, "time")
        p = np.stack(out["p"])
        data[f"{name}_exceedance"] = (dims, p, {"units": "1", "long_name": f"P(peak {name}(t) > threshold), "
                                                                           "weighted count of the runs"})
        data[f"{name}_exceedance_lower"] = (dims, np.stack(out["lo"]), {"units": "1",
                                            "long_name": "lower end of the 95 % Wilson interval"})
        data[f"{name}_exceedance_upper"] = (dims, np.stack(out["hi"]), {"units": "1",
                                            "long_name": "upper end of the 95 % Wilson interval"})
        data[f"{name}_reliability"] = (dims, 1.0 - p, {"units": "1", "long_name": f"P(peak {name}(t) <= threshold)"})
        data[f"{name}_exceedance_density"] = (dims, np.stack(out["dens"]), {
            "units": "1", "long_name": f"P(peak {name}(t) > threshold) from the polynomial density (order {order})"})
        data[f"{name}_first_passage_curve"] = (dims, np.stack(out["fpc"]), {
            "units": "1", "long_name": f"P(max over [0, t] of peak {name} > threshold)"})
        data[f"{name}_first_passage"] = ((mdim, tdim), np.stack(out["fp"]), {
            "units": "1", "long_name": f"P(peak {name} over the whole run > threshold)"})
        coords["time"] = time
    ds = xr.Dataset(data, coords=coords)
    ds.attrs["description"] = "exceedance, reliability and first-passage probabilities of thresholded peaks"
    return ds


FRAGILITY_BOOTSTRAP = 200  # case-bootstrap refits per curve: the 5 % and 95 % quantiles from 10 curves each
FRAGILITY_BAND = 0.90
BOUND_CONFIDENCE = 0.95


def assess(im: np.ndarray, failed: np.ndarray, grid: np.ndarray) -> dict:
    """The fragility of one (design, threshold): ``stochastic.assess_fragility`` evaluated on ``grid``."""
    from tbcstudy import stochastic

    a = stochastic.assess_fragility(im, failed, bootstrap=FRAGILITY_BOOTSTRAP, seed=0,
                                    bound_confidence=BOUND_CONFIDENCE, what="PGA")
    nan = np.full(grid.shape, np.nan)
    out = {"status": a.status, "message": a.message, "exceedances": a.exceedances, "trials": a.trials,
           "median": math.nan, "beta": math.nan, "curve": nan, "lower": nan, "upper": nan, "bound": nan,
           "bound_kind": a.bound.kind if a.bound is not None else "none"}
    if a.fit is not None:
        p, lo, hi = a.fit.band(grid, FRAGILITY_BAND, method="bootstrap") if a.fit.bootstrap_samples is not None \
            and len(a.fit.bootstrap_samples) >= 10 else (a.fit.probability(grid), nan, nan)
        out.update(median=a.fit.theta, beta=a.fit.beta, curve=p, lower=lo, upper=hi)
    if a.bound is not None:
        out["bound"] = np.asarray(a.bound(grid), dtype=float)
    return out


def _fragility(groups, study, variables, peaks=None) -> xr.Dataset:
    peaks = _ok_peaks(groups, variables) if peaks is None else peaks
    data, coords = {}, {}
    measure = getattr(study.outputs, "intensity_measure", "pga")
    ims = {m: run_intensity(ds, measure) for m, ds in groups.items()}
    ims = {m: im for m, im in ims.items() if im is not None}
    all_im = np.concatenate([im[np.isfinite(im)] for im in ims.values()]) if ims else np.zeros(0)
    if all_im.size == 0:
        source = WINDOW_INTENSITY if measure == "pga_in_window" else INTENSITY_KEY
        return xr.Dataset(attrs={"description": f"no {source} per run: no fragility",
                                 "intensity_measure": measure})
    grid = np.linspace(0.0, 1.2 * float(np.max(all_im)), 121)[1:]
    coords["intensity"] = ("intensity", grid, {"units": "g", "long_name": INTENSITY_LABELS[measure]})
    band = f"{100 * FRAGILITY_BAND:g} % case-bootstrap band ({FRAGILITY_BOOTSTRAP} resamples)"
    for name in variables:
        thr = np.asarray(study.outputs.thresholds[name], dtype=float)
        tdim, mdim = f"{name}_threshold", "design_" + name
        units = next((g[name].attrs.get("units") for g in groups.values() if name in g), None) or "1"
        coords[tdim] = (tdim, thr, {"units": units, "long_name": f"threshold of peak {name}"})
        methods, fits = [], []
        for method, ds in groups.items():
            ok, _ = _ok_runs(ds)
            if name not in ds or ok.size == 0 or method not in ims:
                continue
            # a lognormal fragility needs IM > 0: a run without motion while on the bridge carries no information
            informative = np.isfinite(ims[method][ok]) & (ims[method][ok] > 0.0)
            ok = ok[informative]
            if ok.size == 0:
                continue
            im = ims[method][ok]
            pk = peaks[(method, name)].isel(run=np.flatnonzero(informative)).max("time").values
            fits.append([assess(im, (pk > c).astype(float), grid) for c in thr])
            methods.append(method)
        if not methods:
            continue
        coords[mdim] = np.array(methods, dtype=object)

        def col(k, fits=fits, dtype=None):
            return np.array([[f[k] for f in per] for per in fits], dtype=dtype)

        dims = (mdim, tdim, "intensity")
        event = f"P(peak {name} over the run > threshold | lateral PGA)"
        data[f"{name}_median"] = ((mdim, tdim), col("median"), {
            "units": "g", "long_name": "fragility median PGA (maximum likelihood; NaN if not identifiable)"})
        data[f"{name}_beta"] = ((mdim, tdim), col("beta"), {
            "units": "1", "long_name": "fragility lognormal standard deviation (NaN if not identifiable)"})
        data[f"{name}_fragility"] = (dims, col("curve"), {"units": "1", "long_name": f"{event}, lognormal MLE"})
        data[f"{name}_fragility_lower"] = (dims, col("lower"), {"units": "1", "long_name": f"{band}, lower"})
        data[f"{name}_fragility_upper"] = (dims, col("upper"), {"units": "1", "long_name": f"{band}, upper"})
        data[f"{name}_fragility_status"] = ((mdim, tdim), col("status", dtype=object), {
            "units": "1", "long_name": "fitted, or why the curve is not identifiable (no_exceedance, all_exceed, "
                                       "single_intensity, separable, fit_failed)"})
        data[f"{name}_fragility_message"] = ((mdim, tdim), col("message", dtype=object), {
            "units": "1", "long_name": "what the runs say about the fragility, in one sentence"})
        data[f"{name}_exceedances"] = ((mdim, tdim), col("exceedances"), {
            "units": "1", "long_name": "runs whose peak exceeded the threshold"})
        data[f"{name}_trials"] = ((mdim, tdim), col("trials"), {"units": "1", "long_name": "runs used (ok)"})
        data[f"{name}_fragility_bound"] = (dims, col("bound"), {
            "units": "1", "long_name": f"one-sided {100 * BOUND_CONFIDENCE:g} % binomial bound on {event} where "
                                       "the curve is not identifiable (upper with no exceedance, lower with all)"})
        data[f"{name}_fragility_bound_kind"] = ((mdim, tdim), col("bound_kind", dtype=object), {
            "units": "1", "long_name": "kind of the bound (upper, lower, none)"})
    ds = xr.Dataset(data, coords=coords)
    ds.attrs["description"] = ("lognormal fragility by binomial maximum likelihood, one trial per run, with a "
                               f"{band}; where no run (or every run) exceeds, a one-sided binomial bound instead")
    ds.attrs["intensity_measure"] = measure
    return ds


def compute_analyses(tree: xr.DataTree, study) -> dict[str, xr.Dataset]:
    groups = {m: tree[m].to_dataset() for m in study.methods if m in tree.children}
    variables = [v for v in study.outputs.thresholds if all(v in g for g in groups.values())]
    from tbcstudy.data.schema import complete_attrs

    peaks = _ok_peaks(groups, variables)
    out = {"summary": _summary(groups), "density": _density(groups, study, variables, peaks),
           "reliability": _reliability(groups, study, variables, peaks),
           "fragility": _fragility(groups, study, variables, peaks)}
    return {k: complete_attrs(ds) for k, ds in out.items()}
