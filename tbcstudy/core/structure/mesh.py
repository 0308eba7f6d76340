"""The track-bridge mesh: nodes, beam groups and link groups built from a scenario.

Coordinates: x forward along the line (x = 0 at the start of span 1), y to the left, z up; z = 0 is the girder
centroid axis. Model (seed Sec. 2.3):

* girders: one simply supported 3-D beam per span (``bridge.element_length_m`` or shorter), Table 9 section;
* bearings: two per girder end under the webs (offset ``bearing_half_spacing_m`` laterally and
  ``centroid_to_bearing_m`` below the axis), longitudinally fixed at the girder's start, movable at its end;
  ``bridge.bearing = "rigid"`` (bridge.toml [rigid]) puts stiff supports at the girder axis instead, the
  textbook simply supported beam with ``rigid_piers`` and ``track.model = "none"``;
* piers: cantilevers on a rigid base under every girder joint including both bridge ends (the 3 spans are a
  piece of a longer viaduct); ``bridge.rigid_piers`` replaces them by rigid ground points;
* CRTS II track (``track.model = "crts2_slab"``): two rail beams on discrete fasteners at the fastener spacing
  (one rail element per fastener bay), a continuous slab beam with nodes at the fasteners, the CA-mortar layer
  lumped at the slab nodes (tributary length) and attached to the girder by its shape functions at the same x;
  on the approaches before and after the bridge the same track lies on rigid ground (mortar to ground
  vertically, laterally and in roll; longitudinally ``approach_k_longitudinal_N_per_m2``: the approaches stand
  for the adjoining spans of the viaduct, on which the continuous base plate slides too; the abutment anchors of
  the base plate are outside the model);
* slab-girder longitudinal connection on the bridge (CRTS II: base plate on a sliding layer, shear keys at each
  girder's fixed-bearing end): vertically, laterally and in roll the mortar layer as above; longitudinally only
  the weak linearised sliding layer ``sliding_layer_k_longitudinal_N_per_m2`` (per metre, lumped like the
  mortar) plus one concentrated spring ``shear_key_k_longitudinal_N_per_m`` per girder, from the first slab
  node on the girder (its fixed-bearing end) to the deck point of that girder at the same x;
* ``track.model = "none"``: no track; loads and wheels act on the girder deck at y = +/- gauge/2.

Approach length: ``track.approach_length_m`` or the train length + 50 m on each side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tbcstudy.core.model.parts import TrackBridge
from tbcstudy.core.structure import elements as el

PARTS = ("girder", "pier", "rail_left", "rail_right", "slab", "ground")
PART_CODE = {p: i for i, p in enumerate(PARTS)}
RAILS = ("left", "right")

# rigid bearings (verification cases): stiffness relative to 48 E I / L^3 of the girder
_RIGID_FACTOR = 1.0e6


@dataclass(frozen=True)
class BeamGroup:
    name: str
    part: str                  # "bridge" or "track" (Rayleigh damping applies to "bridge")
    nodes: np.ndarray          # (n, 2) int
    E: np.ndarray
    G: np.ndarray
    A: np.ndarray
    Iy: np.ndarray
    Iz: np.ndarray
    J: np.ndarray
    m: np.ndarray
    mJ: np.ndarray
    ref: np.ndarray            # (n, 3) vector in the local x-y plane


@dataclass(frozen=True)
class LinkGroup:
    name: str
    part: str
    dofs_a: np.ndarray         # (n, ma) int
    Pa: np.ndarray             # (n, 6, ma)
    dofs_b: np.ndarray         # (n, mb) int
    Pb: np.ndarray             # (n, 6, mb)
    k6: np.ndarray             # (n, 6)
    c6: np.ndarray             # (n, 6)


@dataclass(frozen=True)
class Line:
    """Beam elements along x on which moving points are located (a rail, or the girder deck).

    x0, length : (n,) element start and length (m), sorted by x0; dofs : (n, 12) global DOFs;
    ey, ez : (2,) offset of the left/right running point from the element axis (m).
    """

    name: str
    x0: np.ndarray
    length: np.ndarray
    dofs: np.ndarray
    ey: np.ndarray
    ez: np.ndarray


@dataclass(frozen=True)
class Mesh:
    node_xyz: np.ndarray       # (n_nodes, 3) m
    node_part: np.ndarray      # (n_nodes,) int, index into PARTS
    beams: tuple
    links: tuple
    support_nodes: np.ndarray  # nodes whose 6 DOFs are prescribed (ground)
    lines: tuple               # (left rail, right rail) or (deck,)
    girder_nodes: tuple        # per span: node indices along x
    girder_elements: tuple     # per span: (n_el, 2) node pairs
    midspan: np.ndarray        # (n_span, 2): girder element index (into the deck element list), xi
    deck: Line                 # girder elements of all spans
    pier_nodes: tuple          # per pier: node indices base -> top (empty with rigid piers)
    info: dict = field(default_factory=dict)


def build_mesh(tb: TrackBridge, *, rigid_bearings: bool = False) -> Mesh:
    """Nodes, elements and links of the track-bridge system ``tb`` (the bridge and, unless None, the track).

    rigid_bearings : replace the bearing springs by stiff ones (verification against closed forms).
    """
    bridge, track = tb.bridge, tb.track
    g = bridge.girder
    n_span = bridge.spans
    Lspan = bridge.span_length_m
    ne = max(1, math.ceil(Lspan / bridge.element_length_m - 1e-9))
    Egir = g.E_Pa
    Ggir = Egir / (2.0 * (1.0 + g.poisson_ratio))
    with_track = track is not None
    trk = track.properties if with_track else None
    gauge = float(tb.gauge_m)

    xyz: list = []
    part: list = []

    def add_nodes(pts, p):
        start = len(xyz)
        xyz.extend(map(tuple, np.atleast_2d(pts)))
        part.extend([PART_CODE[p]] * len(np.atleast_2d(pts)))
        return np.arange(start, start + len(np.atleast_2d(pts)))

    beams, links = [], []
    # ---- girders -------------------------------------------------------------------------------------------
    girder_nodes, girder_elems = [], []
    for j in range(n_span):
        xs = j * Lspan + np.linspace(0.0, Lspan, ne + 1)
        ids = add_nodes(np.column_stack([xs, np.zeros_like(xs), np.zeros_like(xs)]), "girder")
        girder_nodes.append(ids)
        girder_elems.append(np.column_stack([ids[:-1], ids[1:]]))
    gel = np.concatenate(girder_elems)
    n_g = len(gel)
    mJ_g = g.polar_inertia_kg_m2_per_m
    beams.append(BeamGroup("girder", "bridge", gel, *(np.full(n_g, v) for v in (
        Egir, Ggir, g.area_m2, g.I_vertical_m4, g.I_lateral_m4, g.torsion_J_m4,
        g.mass_per_m_kg_per_m, mJ_g)), np.tile([0.0, 1.0, 0.0], (n_g, 1))))

    # ---- piers or rigid supports ---------------------------------------------------------------------------
    hb = g.centroid_to_bearing_m
    eb = g.bearing_half_spacing_m
    support_nodes = []
    pier_nodes = []
    top_nodes = []
    pier = bridge.pier
    H = bridge.pier_height_m
    for j in range(n_span + 1):
        x = j * Lspan
        if bridge.rigid_piers:
            top = add_nodes([[x, 0.0, -hb]], "ground")
            support_nodes.extend(top)
            top_nodes.append(top[0])
            pier_nodes.append(np.array([], dtype=int))
            continue
        npe = int(pier.n_elements)
        zs = -hb - H + np.linspace(0.0, H, npe + 1)
        ids = add_nodes(np.column_stack([np.full_like(zs, x), np.zeros_like(zs), zs]), "pier")
        support_nodes.append(ids[0])
        pier_nodes.append(ids)
        top_nodes.append(ids[-1])
        pe = np.column_stack([ids[:-1], ids[1:]])
        Ep = pier.E_Pa
        Gp = Ep / (2.0 * (1.0 + pier.poisson_ratio))
        mJp = pier.mass_per_m_kg_per_m * (pier.I_transverse_m4 + pier.I_longitudinal_m4) / pier.area_m2
        # local x = +z, local y = global y: local I_z resists lateral bending, local I_y longitudinal bending
        beams.append(BeamGroup(f"pier{j}", "bridge", pe, *(np.full(npe, v) for v in (
            Ep, Gp, pier.area_m2, pier.I_longitudinal_m4, pier.I_transverse_m4, pier.torsion_J_m4,
            pier.mass_per_m_kg_per_m, mJp)), np.tile([0.0, 1.0, 0.0], (npe, 1))))

    # ---- bearings ------------------------------------------------------------------------------------------
    bear = bridge.bearing
    # a "rigid" library entry (bridge.toml [rigid]): penalty supports at the girder axis (textbook beam)
    rigid_entry = bear.rigid
    hb_bear = 0.0 if bear.at_girder_axis else hb    # support point below the girder axis
    if rigid_bearings or rigid_entry:
        factor = bear.relative_stiffness if rigid_entry else _RIGID_FACTOR
        kz = ky = kx_fix = factor * 48.0 * Egir * g.I_vertical_m4 / Lspan ** 3
        kx_mov = bear.k_longitudinal_movable_N_per_m if rigid_entry else 0.0
    else:
        kz, ky = bear.k_vertical_N_per_m, bear.k_lateral_N_per_m
        kx_fix, kx_mov = bear.k_longitudinal_fixed_N_per_m, bear.k_longitudinal_movable_N_per_m
    ga, gb, ka = [], [], []
    ra, rb = [], []
    for j in range(n_span):
        for _end, gnode, top, kx in ((0, girder_nodes[j][0], top_nodes[j], kx_fix),
                                    (1, girder_nodes[j][-1], top_nodes[j + 1], kx_mov)):
            for side in (1.0, -1.0):
                ga.append(gnode)
                gb.append(top)
                # the same point seen from the girder node (on the axis) and from the support/pier top (hb below)
                ra.append([0.0, side * eb, -hb_bear])
                rb.append([0.0, side * eb, hb - hb_bear])
                ka.append([kx, ky, kz, 0.0, 0.0, 0.0])
    ga, gb = np.array(ga), np.array(gb)
    dofs_a = 6 * ga[:, None] + np.arange(6)
    dofs_b = 6 * gb[:, None] + np.arange(6)
    ka = np.array(ka)
    links.append(LinkGroup("bearings", "bridge", dofs_a, el.offset_matrix(np.array(ra)), dofs_b,
                           el.offset_matrix(np.array(rb)), ka, np.zeros_like(ka)))

    # ---- deck line (girder elements of all spans) -------------------------------------------------------------
    gxyz = np.array(xyz)
    g_x0 = gxyz[gel[:, 0], 0]
    g_len = gxyz[gel[:, 1], 0] - g_x0
    g_dofs = np.concatenate([6 * gel[:, :1] + np.arange(6), 6 * gel[:, 1:] + np.arange(6)], axis=1)
    z_deck = g.centroid_to_deck_m
    deck = Line("deck", g_x0, g_len, g_dofs, np.array([gauge / 2, -gauge / 2]), np.array([z_deck, z_deck]))
    mid = []
    for j in range(n_span):
        xm = (j + 0.5) * Lspan
        e = j * ne + min(ne - 1, int(np.floor((xm - j * Lspan) / (Lspan / ne) + 1e-9)))
        mid.append([e, (xm - g_x0[e]) / g_len[e]])
    mid = np.array(mid)

    info = {"girder_elements_per_span": ne, "pier_height_m": None if bridge.rigid_piers else float(H),
            "gauge_m": gauge, "with_track": with_track, "rigid_bearings": rigid_bearings or rigid_entry,
            "bearing_below_axis_m": hb_bear}

    # ---- track ---------------------------------------------------------------------------------------------
    if with_track:
        rail = track.rail
        sp = track.fastener_spacing_m
        app = track.approach_length_m
        Lb = n_span * Lspan
        k0 = -math.ceil(app / sp - 1e-9)
        k1 = math.ceil((Lb + app) / sp - 1e-9)
        xs = np.arange(k0, k1 + 1) * sp
        n_t = len(xs)
        z_rail = z_deck + trk.track_height_m
        hf = trk.fastener_height_m
        ts = trk.slab_thickness_m
        ws = trk.slab_width_m
        z_slab = z_rail - hf - ts / 2
        zeros = np.zeros(n_t)
        rl = add_nodes(np.column_stack([xs, zeros + gauge / 2, zeros + z_rail]), "rail_left")
        rr = add_nodes(np.column_stack([xs, zeros - gauge / 2, zeros + z_rail]), "rail_right")
        sl = add_nodes(np.column_stack([xs, zeros, zeros + z_slab]), "slab")
        Er, Gr = rail.E_Pa, rail.G_Pa
        mJr = rail.mass_per_m_kg_per_m / rail.area_m2 * (rail.I_vertical_m4 + rail.I_lateral_m4)
        ref = np.tile([0.0, 1.0, 0.0], (n_t - 1, 1))
        for name, ids in (("rail_left", rl), ("rail_right", rr)):
            beams.append(BeamGroup(name, "track", np.column_stack([ids[:-1], ids[1:]]), *(np.full(n_t - 1, v) for v in (
                Er, Gr, rail.area_m2, rail.I_vertical_m4, rail.I_lateral_m4, rail.torsion_J_m4,
                rail.mass_per_m_kg_per_m, mJr)), ref))
        Es = trk.slab_E_Pa
        Gs = Es / (2.0 * (1.0 + trk.slab_poisson_ratio))
        Js = ws * ts ** 3 / 3.0 * (1.0 - 0.63 * ts / ws)
        ms = trk.slab_mass_per_m_kg_per_m
        beams.append(BeamGroup("slab", "track", np.column_stack([sl[:-1], sl[1:]]), *(np.full(n_t - 1, v) for v in (
            Es, Gs, ws * ts, trk.slab_I_vertical_m4, trk.slab_I_lateral_m4, Js, ms,
            ms * (ws ** 2 + ts ** 2) / 12.0)), ref))
        # fasteners: rail foot (0.08 m below the rail axis, the rest of hf is pad/plate) to slab top
        kf = np.array([trk.fastener_k_longitudinal_N_per_m, trk.fastener_k_lateral_N_per_m,
                       trk.fastener_k_vertical_N_per_m, trk.fastener_k_roll_N_m_per_rad, 0.0, 0.0])
        cf = np.array([0.0, trk.fastener_c_lateral_N_s_per_m, trk.fastener_c_vertical_N_s_per_m, 0, 0, 0])
        for name, ids, y in (("fasteners_left", rl, gauge / 2), ("fasteners_right", rr, -gauge / 2)):
            ra = np.tile([0.0, 0.0, -hf], (n_t, 1))
            rb = np.tile([0.0, y, ts / 2], (n_t, 1))
            links.append(LinkGroup(name, "track", 6 * ids[:, None] + np.arange(6), el.offset_matrix(ra),
                                   6 * sl[:, None] + np.arange(6), el.offset_matrix(rb),
                                   np.tile(kf, (n_t, 1)), np.tile(cf, (n_t, 1))))
        # CA mortar, lumped at the slab nodes over their tributary length
        trib = np.full(n_t, sp)
        trib[0] = trib[-1] = sp / 2
        km = np.array([0.0, trk.mortar_k_lateral_N_per_m2,
                       trk.mortar_k_vertical_N_per_m2, trk.mortar_k_vertical_N_per_m2 * ws ** 2 / 12.0,
                       0.0, 0.0])
        cm = np.array([0.0, trk.mortar_c_lateral_N_s_per_m2, trk.mortar_c_vertical_N_s_per_m2,
                       trk.mortar_c_vertical_N_s_per_m2 * ws ** 2 / 12.0, 0.0, 0.0])
        on_bridge = (xs >= -1e-9) & (xs <= Lb + 1e-9)
        ra_slab = np.tile([0.0, 0.0, -ts / 2], (n_t, 1))
        # on the bridge: slab bottom -> deck point of the girder at the same x
        ib = np.nonzero(on_bridge)[0]
        e = np.clip(np.searchsorted(g_x0, xs[ib], side="right") - 1, 0, n_g - 1)
        xi = np.clip((xs[ib] - g_x0[e]) / g_len[e], 0.0, 1.0)
        Pg = np.einsum("nij,njk->nik", el.offset_matrix(np.tile([0.0, 0.0, z_deck], (len(ib), 1))),
                       el.beam_point_matrix(xi, g_len[e]))
        # longitudinally the slab (base plate) slides on the girder: the weak sliding layer replaces the mortar
        km_bridge = km.copy()
        km_bridge[0] = trk.sliding_layer_k_longitudinal_N_per_m2
        links.append(LinkGroup("mortar_bridge", "track", 6 * sl[ib, None] + np.arange(6),
                               el.offset_matrix(ra_slab[ib]), g_dofs[e], Pg,
                               trib[ib, None] * km_bridge, trib[ib, None] * cm))
        # shear keys: at each girder's fixed-bearing end (its start), first slab node on that girder
        k_key = trk.shear_key_k_longitudinal_N_per_m
        if k_key > 0.0:
            ik = np.array([ib[np.argmax(xs[ib] >= j * Lspan - 1e-9)] for j in range(n_span)])
            ek = np.clip(np.searchsorted(g_x0, xs[ik], side="right") - 1, 0, n_g - 1)
            xik = np.clip((xs[ik] - g_x0[ek]) / g_len[ek], 0.0, 1.0)
            Pk = np.einsum("nij,njk->nik", el.offset_matrix(np.tile([0.0, 0.0, z_deck], (n_span, 1))),
                           el.beam_point_matrix(xik, g_len[ek]))
            kk = np.zeros((n_span, 6))
            kk[:, 0] = k_key
            links.append(LinkGroup("shear_keys", "track", 6 * sl[ik, None] + np.arange(6),
                                   el.offset_matrix(ra_slab[ik]), g_dofs[ek], Pk, kk, np.zeros_like(kk)))
        # on the approaches: slab bottom -> rigid ground point below it
        ia = np.nonzero(~on_bridge)[0]
        gnd = add_nodes(np.column_stack([xs[ia], zeros[ia], zeros[ia] + z_deck]), "ground")
        support_nodes.extend(gnd)
        # longitudinally the approaches stand for the adjoining viaduct spans (the slab slides, no anchor)
        km_app = km.copy()
        km_app[0] = trk.approach_k_longitudinal_N_per_m2
        links.append(LinkGroup("mortar_ground", "track", 6 * sl[ia, None] + np.arange(6),
                               el.offset_matrix(ra_slab[ia]), 6 * gnd[:, None] + np.arange(6),
                               np.broadcast_to(np.eye(6), (len(ia), 6, 6)).copy(),
                               trib[ia, None] * km_app, trib[ia, None] * cm))
        lines = []
        for name, ids in (("rail_left", rl), ("rail_right", rr)):
            pairs = np.column_stack([ids[:-1], ids[1:]])
            dofs = np.concatenate([6 * pairs[:, :1] + np.arange(6), 6 * pairs[:, 1:] + np.arange(6)], axis=1)
            lines.append(Line(name, xs[:-1].copy(), np.diff(xs), dofs, np.zeros(2), np.zeros(2)))
        lines = tuple(lines)
        info.update({"approach_length_m": app, "fastener_spacing_m": sp, "n_fasteners_per_rail": n_t,
                     "z_rail_m": z_rail, "z_slab_m": z_slab, "z_deck_m": z_deck,
                     "rail_head_above_axis_m": trk.rail_head_above_axis_m,
                     "track_x_range_m": (float(xs[0]), float(xs[-1])),
                     # what defines the track's local dynamics (the cache key of structure.local_track)
                     "track_key": repr((track.name, sp, trk, rail))})
    else:
        lines = (deck,)
        info.update({"z_deck_m": z_deck, "track_x_range_m": (0.0, n_span * Lspan)})

    return Mesh(np.array(xyz, dtype=float), np.array(part, dtype=np.int8), tuple(beams), tuple(links),
                np.array(sorted(support_nodes), dtype=int), lines, tuple(girder_nodes), tuple(girder_elems),
                mid, deck, tuple(pier_nodes), info)
