"""The deterministic core: numpy + scipy (+ numba) only. No dask, xarray, zarr, matplotlib; no printing."""

# first: numba's cache directory is keyed by the core's sources before any kernel module is decorated (jit.py)
from tbcstudy.core import jit as jit
