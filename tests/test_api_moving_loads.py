"""simulate() with train.model = "moving_loads" through the data layer (INTERFACE.md "One run")."""

import numpy as np

import tbcstudy
from tbcstudy.core.model.build import build_model, read_cars
from tbcstudy.core.structure.moving_load import train_layout
from tbcstudy.core.vehicle import static_axle_loads_N
from tbcstudy.core.vehicle import train_layout as vehicle_layout

SCENARIO = {
    "train": {"model": "moving_loads", "axle_loads_kN": [170.0, 170.0], "axle_positions_m": [0.0, 3.0],
              "speed_kmh": 200.0},
    "bridge": {"spans": 1},
    "track": {"model": "none", "irregularity": "none"},
    "earthquake": {"model": "none"},
    "solver": {"dt_s": 1e-3},
}


def test_moving_load_run_has_bridge_variables_with_cf_attributes_and_provenance():
    s = tbcstudy.load_scenario(SCENARIO)
    ds = tbcstudy.simulate(s)
    assert ds.attrs["status"] == "ok"
    assert ds.attrs["scenario_hash"] == s.content_hash()
    assert "moving_loads" in ds.attrs["scenario"]
    for name in ("bridge_displacement", "bridge_acceleration"):
        assert ds[name].dims == ("time", "span", "direction")
        assert ds[name].attrs["units"] and ds[name].attrs["long_name"]
    assert "lwrrd" not in ds  # no vehicle dynamics, no wheel variables
    # a downward load deflects the midspan downward (z up), and the run ends when the last axle leaves
    assert float(ds["bridge_displacement"].sel(direction="vertical").min()) < 0
    assert ds["time"].values[-1] >= (32.0 + 3.0) / (200 / 3.6) - 1e-9


def test_library_train_layout_is_the_multibody_layout():
    s = tbcstudy.load_scenario({"train": {"model": "moving_loads", "vehicles": ["ice3_motor", "ice3_trailer"]}})
    offsets, loads = train_layout(build_model(s).train)
    cars = read_cars(("ice3_motor", "ice3_trailer"))
    np.testing.assert_array_equal(offsets, -vehicle_layout(cars)[1])
    np.testing.assert_allclose(offsets, s.axle_offsets_m)
    np.testing.assert_allclose(loads, static_axle_loads_N(cars))
