"""The rail-head receptance of the coupled solver's track (girder modes + local track model) against the full,
uncondensed FE track-bridge model (issue 12, point 1: 5 % in magnitude to 200 Hz, 15 % to 500 Hz)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import tbcstudy
from tbcstudy.core.model.build import build_model, read_track
from tbcstudy.core.structure.assemble import build_structure
from tbcstudy.core.structure.local_track import (
    _reference_x,
    coupled_receptance,
    fixed_interface_receptance,
    local_track_model,
)
from tbcstudy.core.structure.modal import modal_model

CONFIGS = Path(__file__).resolve().parents[2] / "workflows" / "configs"

FREQS = np.arange(0.0, 501.0, 10.0)


@pytest.fixture(scope="module")
def track():
    s = tbcstudy.load_scenario(CONFIGS / "sec43.toml", **{"bridge.spans": 2, "track.approach_length_m": 30.0})
    st = build_structure(build_model(s).structure)
    trk = read_track("crts2_slab")
    local = local_track_model(st, poles=trk.local_poles, half_window_m=trk.local_half_window_m)
    return st, modal_model(st), local


def _relative_error(H, ref, lo, hi):
    sel = (FREQS >= lo) & (FREQS <= hi)
    return np.max(np.abs(np.abs(H[sel]) / np.abs(ref[sel]) - 1.0), axis=0)


@pytest.mark.parametrize("where", ["midspan", "approach"])
def test_coupled_rail_receptance_matches_full_fe_model(track, where):
    st, modal, local = track
    x = _reference_x(st) if where == "midspan" else -13.0
    h = st.mesh.info["rail_head_above_axis_m"]
    full = fixed_interface_receptance(st, x, [0.0, 0.5], FREQS, head_offset_m=h, clamp_girder=False)
    coupled = coupled_receptance(st, modal, local, x, [0.0, 0.5], FREQS)
    # columns: (fastener, mid-bay) x (lateral, vertical)
    assert np.all(_relative_error(coupled, full, 0.0, 200.0) < 0.05)
    assert np.all(_relative_error(coupled, full, 200.0, 500.0) < 0.15)


def test_modes_alone_miss_the_track_flexibility(track):
    """Without the local model the wheel sees a rail 6x too stiff statically (version 0.2's model)."""
    st, modal, _ = track
    x = _reference_x(st)
    h = st.mesh.info["rail_head_above_axis_m"]
    full = fixed_interface_receptance(st, x, [0.0], [0.0], head_offset_m=h, clamp_girder=False)
    modes_only = coupled_receptance(st, modal, None, x, [0.0], [0.0])
    assert np.abs(modes_only[0, 0, 1]) < 0.3 * np.abs(full[0, 0, 1])


def test_local_track_model_is_passive(track):
    """Positive residues and damping: every local mode dissipates (Im H <= 0 at every frequency)."""
    _, _, local = track
    assert np.all(local.zeta > 0.0) and np.all(local.omega > 0.0)
    H = local.receptance(np.linspace(1.0, 2000.0, 400), np.linspace(0.0, 1.0, 21))
    assert np.all(H.imag <= 0.0)


def test_local_track_shapes_are_periodic_over_the_bay(track):
    _, _, local = track
    np.testing.assert_array_equal(local.shape[0], local.shape[-1])
    np.testing.assert_allclose(local.shapes_at([0.2]), local.shapes_at([1.2]), rtol=0, atol=1e-15)
