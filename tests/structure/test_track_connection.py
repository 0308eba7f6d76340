"""The CRTS II slab-girder connection: a sliding layer along the girders, shear keys at the fixed-bearing ends.

The longitudinally bonded slab made the track a stiff tie between the girders and the anchored approaches, and
0.41 g of longitudinal-only shaking bent the girders vertically by up to 23 mm; with the sliding layer the
vertical response is that of the bare bridge (bearing eccentricity), about 2.6 mm.
"""

import numpy as np

import tbcstudy.core.structure as S
from tbcstudy.core import params
from tbcstudy.core.model.build import build_model
from tbcstudy.core.model.scenario import load_scenario
from tbcstudy.core.structure.mesh import build_mesh


def _links(mesh):
    return {lk.name: lk for lk in mesh.links}


def test_slab_slides_on_the_girders_and_is_keyed_at_each_fixed_bearing_end(sec44):
    trk = params.get("crts2_slab", kind="track")
    mesh = build_mesh(build_model(sec44).structure)
    links = _links(mesh)
    sp = sec44.track.fastener_spacing_m
    L = sec44.bridge.span_length_m
    ne = mesh.info["girder_elements_per_span"]
    # sliding layer: weak longitudinally (per metre, lumped over the tributary length), mortar otherwise
    mb = links["mortar_bridge"]
    trib = mb.k6[:, 2] / trk["mortar_k_vertical_N_per_m2"]
    assert np.allclose(trib[1:-1], sp)
    assert np.allclose(mb.k6[:, 0], trib * trk["sliding_layer_k_longitudinal_N_per_m2"])
    assert np.allclose(mb.k6[:, 1], trib * trk["mortar_k_lateral_N_per_m2"])
    assert trk["sliding_layer_k_longitudinal_N_per_m2"] < 0.02 * trk["mortar_k_lateral_N_per_m2"]
    mg = links["mortar_ground"]
    assert np.allclose(mg.k6[:, 0] / (mg.k6[:, 2] / trk["mortar_k_vertical_N_per_m2"]),
                       trk["approach_k_longitudinal_N_per_m2"])
    # one longitudinal shear key per girder: first slab node on the girder -> first element of that girder
    keys = links["shear_keys"]
    assert len(keys.k6) == sec44.bridge.spans
    assert np.all(keys.k6[:, 0] == trk["shear_key_k_longitudinal_N_per_m"]) and np.all(keys.k6[:, 1:] == 0)
    slab_nodes = keys.dofs_a[:, 0] // 6
    x = mesh.node_xyz[slab_nodes, 0]
    j = np.arange(sec44.bridge.spans)
    assert np.all((x >= j * L - 1e-9) & (x < j * L + sp))
    assert np.array_equal(keys.dofs_b, mesh.deck.dofs[j * ne])
    # the key acts at deck level: a pure slab-girder slip at the key stretches it, a common translation does not
    u = np.zeros((len(keys.k6), 6 + 12))
    u[:, 0] = u[:, 6] = u[:, 12] = 1.0
    D = np.concatenate([-keys.Pa, keys.Pb], axis=2)
    assert np.allclose(np.einsum("nij,nj->ni", D, u), 0.0)


def _longitudinal_shaking(track, **bridge):
    s = load_scenario({
        "train": {"model": "moving_loads", "axle_loads_kN": [0.001], "axle_positions_m": [0.0],
                  "speed_kmh": 250.0},
        "bridge": {"spans": 3, **bridge},
        "track": {"model": track, "irregularity": "none"},
        "earthquake": {"pga_g": {"longitudinal": 0.41, "lateral": 0.0, "vertical": 0.0}},
        "solver": {"dt_s": 1e-3, "duration_s": 6.0},
    })
    ag = build_model(s).ground_motion(s.time_axis()).acceleration
    out = S.simulate_moving_loads(s, ground_acceleration=ag)
    return np.abs(out["bridge_displacement"][:, :, 1]).max(axis=0)


def test_longitudinal_only_shaking_bends_the_girders_no_more_than_on_the_bare_bridge():
    # with the girders' fixed bearings 1.91 m below the centroid the longitudinal shaking bends the bare bridge
    # (about 2.6 mm); the track, sliding on the girders, must not add a large spurious bending (was 23 mm)
    with_track = _longitudinal_shaking("crts2_slab")
    bare = _longitudinal_shaking("none")
    assert np.all(with_track < 4e-3), with_track
    assert with_track.max() < 1.5 * bare.max(), (with_track, bare)
    # without the bearing eccentricity the bare bridge does not bend at all
    assert _longitudinal_shaking("none", overrides={"centroid_to_bearing_m": 0.0}).max() < 1e-6

