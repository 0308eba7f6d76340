"""Weighted moments of responses across runs (seed eq. 38-39), at every time point.

mean mu(t) = sum_i w_i h_i(t),  central M_q(t) = sum_i w_i (h_i(t) - mu(t))^q,  raw mu_q(t) = sum_i w_i h_i(t)^q,
with the weights normalised to sum 1 (PEM weights already do; Monte-Carlo runs get equal weights).
Central moments are computed from deviations (two-pass), never from raw moments, which cancel badly when
the mean is large compared with the spread (e.g. magnitudes around 6.4 with sd 0.42).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np


def _is_xarray(obj) -> bool:
    xr = sys.modules.get("xarray")
    return xr is not None and isinstance(obj, xr.DataArray | xr.Dataset)


@dataclass(frozen=True)
class MomentSet:
    """Moments of a numpy array along its run axis.

    raw : ndarray, shape (order + 1, ...): raw moments mu_0 = 1, mu_1 = mean, ..., mu_order
    central : ndarray, shape (order + 1, ...): central moments M_0 = 1, M_1 = 0, M_2 = variance, ...
    The trailing shape is the input's shape without the run axis.
    """

    raw: np.ndarray
    central: np.ndarray

    @property
    def order(self) -> int:
        return self.raw.shape[0] - 1

    @property
    def mean(self) -> np.ndarray:
        return self.raw[1]

    @property
    def variance(self) -> np.ndarray:
        return self.central[2]

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(self.central[2])

    @property
    def skewness(self) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.central[3] / self.central[2] ** 1.5

    @property
    def kurtosis(self) -> np.ndarray:
        """Pearson kurtosis M_4 / M_2^2 (3 for a normal; scipy's default is the excess, minus 3)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.central[4] / self.central[2] ** 2

    def central_moment(self, q: int) -> np.ndarray:
        return self.central[q]

    def raw_moment(self, q: int) -> np.ndarray:
        return self.raw[q]


def _weighted_power_sums(x: np.ndarray, w: np.ndarray, order: int) -> np.ndarray:
    """sum_i w_i x_i^q along axis 0 for q = 0 .. order, the powers by repeated multiplication: ``x**q`` calls
    the C library's pow per element, which made the moments of a 200-run sec44 study (32 wheels x 5,600 samples)
    take a minute."""
    out = np.empty((order + 1,) + x.shape[1:])
    out[0] = np.sum(w, axis=0)
    term = w * x
    for q in range(1, order + 1):
        out[q] = np.sum(term, axis=0)
        if q < order:
            term *= x
    return out


def _moment_set(raw: np.ndarray, central: np.ndarray, mean: np.ndarray) -> MomentSet:
    """The weighted sums as a MomentSet: moments 0 and 1 set exactly (1 and 0; NaN where the mean is)."""
    central[0] = raw[0] = np.where(np.isfinite(mean), 1.0, np.nan)
    central[1] = np.where(np.isfinite(mean), 0.0, np.nan)
    return MomentSet(raw, central)


def _numpy_moments(values, weights, axis: int, order: int, skipna: bool) -> MomentSet:
    v = np.moveaxis(np.asarray(values, dtype=float), axis, 0)
    n = v.shape[0]
    w = np.full(n, 1.0 / n) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape[0] != n:
        raise ValueError(f"{w.shape[0]} weights for {n} runs")
    w = w.reshape((n,) + (1,) * (v.ndim - 1))
    if skipna:
        valid = np.isfinite(v)
        w = np.where(valid, w, 0.0)
        v = np.where(valid, v, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        w = w / np.sum(w, axis=0)
        mean = np.sum(w * v, axis=0)
        dev = v - mean
        raw = _weighted_power_sums(v, w, order)
        central = _weighted_power_sums(dev, w, order)
    return _moment_set(raw, central, mean)


def blocked_moments(read_block, blocks, weights, order: int = 4) -> MomentSet:
    """``moments`` of values read block by block along the run axis: ``read_block(b)`` returns the runs of block
    ``b`` (runs first), ``blocks`` lists the blocks and ``weights`` (n_runs,) covers all of them (normalised to
    sum 1). Two passes (the raw sums, then the central sums about their mean), so each block is read twice
    whatever the length of the other axes; NaN propagates as in ``moments(..., skipna=False)``."""
    w = np.asarray(weights, dtype=float).reshape(-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        w = w / np.sum(w)
    offsets = np.cumsum([0] + [b.stop - b.start for b in blocks])
    if offsets[-1] != w.size:
        raise ValueError(f"{w.size} weights for {offsets[-1]} runs in the blocks")

    def block_weights(k, v):
        return w[offsets[k]:offsets[k + 1]].reshape((-1,) + (1,) * (v.ndim - 1))

    raw = None
    for k, b in enumerate(blocks):
        v = np.asarray(read_block(b), dtype=float)
        part = _weighted_power_sums(v, block_weights(k, v), order)
        raw = part if raw is None else raw + part
    mean = raw[1]
    central = np.zeros_like(raw)
    for k, b in enumerate(blocks):
        v = np.asarray(read_block(b), dtype=float)
        central += _weighted_power_sums(v - mean, block_weights(k, v), order)
    return _moment_set(raw, central, mean)


def _xarray_moments(values, weights, dim: str, order: int, skipna: bool):
    import xarray as xr

    if isinstance(values, xr.Dataset):
        parts = []
        for name, da in values.data_vars.items():
            if dim in da.dims:
                ds = _xarray_moments(da, weights, dim, order, skipna)
                parts.append(ds.rename({k: f"{name}_{k}" for k in ds.data_vars}))
        return xr.merge(parts)
    if dim not in values.dims:
        raise ValueError(f"moments: dimension {dim!r} not in {values.dims}")
    n = values.sizes[dim]
    if weights is None:
        w = xr.DataArray(np.full(n, 1.0 / n), dims=[dim])
    elif isinstance(weights, xr.DataArray):
        w = weights
    else:
        w = xr.DataArray(np.asarray(weights, dtype=float).reshape(-1), dims=[dim])
    if w.sizes.get(dim) != n:
        raise ValueError(f"{w.sizes.get(dim)} weights for {n} runs along {dim!r}")
    if dim in values.coords and dim not in w.coords:
        w = w.assign_coords({dim: values[dim].values})
    v = values.astype(float)
    if skipna:
        valid = v.notnull()
        w = w.where(valid, 0.0)
        v = v.fillna(0.0)
    w = w / w.sum(dim)
    mean = (w * v).sum(dim, skipna=False)
    dev = v - mean
    raw, central = [xr.ones_like(mean)], [xr.ones_like(mean), xr.zeros_like(mean)]
    term_v, term_d = w * v, w * dev * dev          # powers by repeated multiplication (_weighted_power_sums)
    for q in range(1, order + 1):
        raw.append(term_v.sum(dim, skipna=False))
        term_v = term_v * v
        if q >= 2:
            central.append(term_d.sum(dim, skipna=False))
            term_d = term_d * dev
    coord = {"moment": np.arange(order + 1)}
    raw_da = xr.concat(raw, dim="moment", coords="minimal", compat="override").assign_coords(coord)
    cen_da = xr.concat(central, dim="moment", coords="minimal", compat="override").assign_coords(coord)
    m2 = cen_da.sel(moment=2, drop=True)
    nan = xr.full_like(mean, np.nan)
    skew = cen_da.sel(moment=3, drop=True) / m2**1.5 if order >= 3 else nan
    kurt = cen_da.sel(moment=4, drop=True) / m2**2 if order >= 4 else nan
    units = values.attrs.get("units")
    name = values.attrs.get("long_name", values.name or "response")
    u = {"units": units} if units else {}
    ds = xr.Dataset({
        "mean": mean.assign_attrs(long_name=f"mean of {name}", **u),
        "std": np.sqrt(m2).assign_attrs(long_name=f"standard deviation of {name}", **u),
        "skewness": skew.assign_attrs(long_name=f"skewness of {name}", units="1"),
        "kurtosis": kurt.assign_attrs(long_name=f"Pearson kurtosis of {name}", units="1"),
        "central_moment": cen_da.assign_attrs(long_name=f"central moment of {name}"),
        "raw_moment": raw_da.assign_attrs(long_name=f"raw moment of {name}"),
    })
    ds["moment"].attrs.update(long_name="moment order", units="1")
    return ds


def moments(values, weights=None, dim: str = "run", order: int = 4, *, axis: int = 0, skipna: bool = False):
    """Weighted mean, central moments and raw moments along the run dimension (seed eq. 38-39).

    values : ndarray (runs along ``axis``) or xarray.DataArray/Dataset (runs along ``dim``; dask stays lazy)
    weights : (n_runs,) array or DataArray along ``dim``; None -> equal weights; normalised to sum 1
    order : highest moment (>= 2)
    skipna : False (default) propagates NaN from failed runs; True renormalises the weights over the finite
        runs at each point (a biased estimate for PEM designs, so it is opt-in)

    Returns
    -------
    numpy input -> MomentSet with ``raw`` and ``central`` arrays of shape (order + 1, ...) and properties
    ``mean``, ``variance``, ``std``, ``skewness``, ``kurtosis`` (Pearson).
    xarray input -> xarray.Dataset with ``mean``, ``std``, ``skewness``, ``kurtosis`` and ``central_moment``,
    ``raw_moment`` along a new dimension ``moment`` = 0..order (central 0 = 1, 1 = 0; raw 0 = 1). A Dataset input
    gives the same variables prefixed with each input variable's name (``lwrrd_mean``, ...).
    """
    order = int(order)
    if order < 2:
        raise ValueError(f"moments: order = {order}; allowed: >= 2")
    if _is_xarray(values):
        return _xarray_moments(values, weights, dim, order, skipna)
    return _numpy_moments(values, weights, axis, order, skipna)


def raw_from_central(mean, central):
    """Raw moments mu_0..mu_n from the mean and central moments M_0..M_n (arrays along the first axis)."""
    import math

    central = np.asarray(central, dtype=float)
    mean = np.asarray(mean, dtype=float)
    n = central.shape[0] - 1
    return np.stack([sum(math.comb(q, k) * mean ** (q - k) * central[k] for k in range(q + 1))
                     for q in range(n + 1)])


def central_from_raw(raw):
    """Central moments M_0..M_n from raw moments mu_0..mu_n (mu_0 may differ from 1: it is divided out)."""
    import math

    raw = np.asarray(raw, dtype=float)
    raw = raw / raw[0]
    mean = raw[1]
    n = raw.shape[0] - 1
    return np.stack([sum(math.comb(q, k) * (-mean) ** (q - k) * raw[k] for k in range(q + 1))
                     for q in range(n + 1)])
