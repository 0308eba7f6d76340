"""tbcstudy.data.excitation builds the INTERFACE.md "Inputs and modes" datasets with the schema's attributes."""

import numpy as np

from tbcstudy.core.excitation import ground_motion as gm
from tbcstudy.core.model.build import build_model
from tbcstudy.data import excitation, schema


def test_irregularity_dataset_follows_schema(make_scenario):
    s = make_scenario()
    ds = excitation.irregularity_dataset(s)
    for name in ("vertical", "lateral", "vertical_profile", "alignment", "cross_level", "gauge"):
        sp = schema.spec(name)
        assert ds[name].dims == sp.dims and ds[name].attrs == sp.attrs()
    assert list(ds.rail.values) == ["left", "right"] and ds.x.attrs["units"] == "m"
    p = build_model(s).irregularity.profile()
    np.testing.assert_array_equal(ds.vertical.values, p.table[:, :2])
    np.testing.assert_array_equal(ds.x.values, p.x)


def test_ground_motion_dataset_follows_schema(make_scenario):
    s = make_scenario()
    ds = excitation.ground_motion_dataset(s)
    for name in ("acceleration", "velocity", "displacement"):
        sp = schema.spec(name)
        assert ds[name].dims == sp.dims and ds[name].attrs == sp.attrs()
    assert list(ds.component.values) == list(gm.COMPONENTS)
    np.testing.assert_array_equal(ds.time.values, s.time_axis())
    np.testing.assert_array_equal(ds.acceleration.values, build_model(s).ground_motion().acceleration)
