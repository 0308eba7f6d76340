"""The moving-load run as a Dataset (INTERFACE.md "One run"); ``run_attributes`` lives in ``data.convert``."""

from __future__ import annotations

import xarray as xr

from tbcstudy.data.convert import response_to_dataset, run_attributes

__all__ = ["moving_loads_dataset", "run_attributes"]


def moving_loads_dataset(scenario) -> xr.Dataset:
    """``train.model = "moving_loads"``: the core's moving-load run (constant axle forces crossing the bridge,
    through the same time loop as the coupled solver) converted like every run (``data.convert``)."""
    from tbcstudy.core.structure.moving_load import simulate_moving_loads

    return response_to_dataset(simulate_moving_loads(scenario), scenario)
