"""``bridge.bearing = "rigid"`` + ``rigid_piers`` + ``track.model = "none"`` is the textbook beam, from a file.

Closed forms and tolerance: shared/reference/verification.md, case V1 "Moving constant force on a simply
supported Euler-Bernoulli beam (Fryba)": omega_1 = (pi/L)^2 sqrt(EI/mu), static midspan deflection P L^3 / 48 EI;
"FE with >= 20 elements per span ... should match to < 1 %".
"""

import math
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

import tbcstudy
from tbcstudy.core import params
from tbcstudy.core.model.build import build_model
from tbcstudy.core.structure import build_structure, fe_point_matrix
from tbcstudy.core.structure.mesh import build_mesh

SCENARIO = Path(__file__).with_name("textbook_beam.toml")
TOLERANCE = 0.01  # verification.md V1


def _girder():
    g = params.get("box_girder_32m", kind="bridge")
    return g["E_Pa"], g["I_vertical_m4"], g["mass_per_m_kg_per_m"]


def test_rigid_bearing_supports_act_at_the_girder_axis():
    s = tbcstudy.load_scenario(SCENARIO)
    mesh = build_mesh(build_model(s).structure)
    assert mesh.info["rigid_bearings"] and mesh.info["bearing_below_axis_m"] == 0.0
    # the default bearings stay centroid_to_bearing_m below the axis
    default = build_mesh(build_model(s.replace(**{"bridge.bearing": "bearing_32m_hsr"})).structure)
    assert default.info["bearing_below_axis_m"] > 1.0


def test_first_vertical_frequency_of_the_textbook_beam_scenario_matches_the_closed_form():
    s = tbcstudy.load_scenario(SCENARIO)
    E, I, mu = _girder()
    L = s.bridge.span_length_m
    f_ref = (math.pi / L) ** 2 * math.sqrt(E * I / mu) / (2.0 * math.pi)
    modes = tbcstudy.modes(s, part="bridge", n=8)
    desc = list(modes["description"].values)
    f = float(modes["frequency"].values[desc.index("girder vertical bending 1")])
    assert abs(f / f_ref - 1.0) < TOLERANCE, (f, f_ref)


def test_midspan_static_deflection_of_the_textbook_beam_scenario_matches_PL3_over_48EI():
    s = tbcstudy.load_scenario(SCENARIO)
    E, I, _ = _girder()
    L = s.bridge.span_length_m
    st = build_structure(build_model(s).structure)
    P = 1.0e5
    # half the force on each running point (y = +/- gauge/2 on the deck): no net torsion
    N = fe_point_matrix(st, [L / 2, L / 2], [0, 1])
    F = np.array([0.0, -P / 2, 0.0, 0.0, -P / 2, 0.0])
    u = np.zeros(st.n_dof)
    u[st.free] = spla.spsolve(st.sub(st.K).tocsc(), (N.T @ F)[st.free])
    w = (N @ u)[1]
    ref = -P * L ** 3 / (48.0 * E * I)
    assert abs(w / ref - 1.0) < TOLERANCE, (w, ref)
    # the library bearings (springs under the webs, below the axis) are measurably softer than the textbook case
    soft = build_structure(build_model(s.replace(**{"bridge.bearing": "bearing_32m_hsr"})).structure)
    u2 = np.zeros(soft.n_dof)
    N2 = fe_point_matrix(soft, [L / 2, L / 2], [0, 1])
    u2[soft.free] = spla.spsolve(soft.sub(soft.K).tocsc(), (N2.T @ F)[soft.free])
    assert (N2 @ u2)[1] / ref - 1.0 > 2 * TOLERANCE
