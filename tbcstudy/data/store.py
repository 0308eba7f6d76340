"""Writing one run's Dataset to disk: zarr v3 (``.zarr``) or netCDF (``.nc``)."""

from __future__ import annotations

import os
import shutil
import warnings


def _netcdf_safe(ds):
    """netCDF cannot hold object (string) arrays in every engine: store them as fixed-width unicode."""
    out = ds.copy()
    for name, var in list(out.variables.items()):
        if var.dtype == object:
            out[name] = var.astype(str)
    return out


def write_dataset(ds, path: str, *, overwrite: bool = False) -> None:
    """Write ``ds`` to ``path`` (``.zarr`` -> zarr v3, ``.nc`` -> netCDF); refuse to replace a file unless told."""
    if os.path.exists(path):
        if not overwrite:
            raise FileExistsError(f"{path} exists; pass overwrite=True to replace it")
        shutil.rmtree(path) if os.path.isdir(path) else os.remove(path)
    if path.endswith(".zarr"):
        with warnings.catch_warnings():  # "consolidated metadata is not part of the v3 spec": known, wanted
            warnings.simplefilter("ignore", UserWarning)
            ds.to_zarr(path, mode="w-", zarr_format=3, consolidated=True)
    elif path.endswith(".nc"):
        _netcdf_safe(ds).to_netcdf(path)
    else:
        raise ValueError(f"{path}: allowed suffixes .zarr or .nc")
