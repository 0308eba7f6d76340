"""Structural properties of the track-bridge model: symmetry, transposition, rigid-body motion, calibration."""

import numpy as np
import pytest

import tbcstudy.core.structure as S
from tbcstudy.core.model.build import build_model, read_load_model
from tbcstudy.core.model.scenario import load_scenario
from tbcstudy.core.structure import elements as el


def _rel_asym(A):
    return abs(A - A.T).max() / abs(A).max()


def test_beam_element_matrices_are_symmetric_with_six_rigid_body_modes():
    L = np.array([3.2, 0.65])
    k = el.beam_stiffness_local(L, [3e10, 2e11], [1.2e10, 8e10], [8.9, 7.7e-3], [12.7, 3.2e-5], [96.0, 5.2e-6],
                                [22.0, 2e-6])
    m = el.beam_mass_local(L, [2.97e4, 60.6], [3.6e5, 0.3])
    lam = el.rotation(np.array([[0.0, 0.0, 1.0], [1.0, 1.0, 0.0]]), np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))
    for kk, mm in zip(el.to_global(k, lam), el.to_global(m, lam), strict=True):
        assert np.allclose(kk, kk.T, rtol=0, atol=1e-12 * abs(kk).max())
        assert np.allclose(mm, mm.T, rtol=0, atol=1e-12 * abs(mm).max())
        ev = np.linalg.eigvalsh(kk)
        assert np.sum(np.abs(ev) < 1e-9 * ev.max()) == 6
        assert np.all(np.linalg.eigvalsh(mm) > 0)


def test_global_stiffness_and_mass_are_symmetric(sec44):
    st = S.build_structure(build_model(sec44).structure)
    assert _rel_asym(st.K) < 1e-14
    assert _rel_asym(st.M) < 1e-14
    assert _rel_asym(st.C) < 1e-14
    assert st.info["n_dof"] > 10000


def test_modal_interpolation_and_scatter_are_exact_transposes(small_track):
    # <interpolate(q), F> == <q, scatter(F)> to round-off, for random positions on both rails (incl. off-line)
    st = S.build_structure(build_model(small_track).structure)
    m = S.modal_model(st)
    rng = np.random.default_rng(1)
    x = rng.uniform(-30.0, 70.0, 64)
    rail = rng.integers(0, 2, 64)
    q = rng.standard_normal(m.n_modes)
    F = rng.standard_normal((64, 3))
    lhs = np.sum(S.interpolate(m, x, rail, q, z_offset=0.096) * F)
    rhs = q @ S.scatter(m, x, rail, F, z_offset=0.096)
    assert abs(lhs - rhs) <= 1e-12 * (abs(lhs) + abs(rhs))
    rows = S.point_rows(m, x[:5], rail[:5])
    assert np.allclose(rows @ q, S.interpolate(m, x[:5], rail[:5], q), rtol=1e-12, atol=1e-15)


def test_fe_interpolation_is_the_transpose_of_the_fe_load_vector(small_track):
    st = S.build_structure(build_model(small_track).structure)
    rng = np.random.default_rng(2)
    x = rng.uniform(-20.0, 50.0, 16)
    N = S.fe_point_matrix(st, x, rng.integers(0, 2, 16))
    u = rng.standard_normal(st.n_dof)
    F = rng.standard_normal(N.shape[0])
    assert abs((N @ u) @ F - u @ (N.T @ F)) < 1e-12 * np.abs(F).sum() * np.abs(u).max() * 10


def test_modal_interpolation_matches_fe_interpolation_of_the_mode_shapes(small_track):
    from tbcstudy.core.structure.modal import _full, eigen

    st = S.build_structure(build_model(small_track).structure)
    m = S.modal_model(st)
    om, phf = eigen(st, None, cutoff_hz=m.cutoff_hz)
    phi = _full(st, phf)
    x = np.array([5.3, 16.0, 20.1, 31.9])
    rail = np.array([0, 1, 0, 1])
    q = np.random.default_rng(3).standard_normal(m.n_modes)
    fe = (S.fe_point_matrix(st, x, rail) @ (phi @ q)).reshape(-1, 3)
    assert np.allclose(S.interpolate(m, x, rail, q), fe, rtol=1e-9, atol=1e-14)


@pytest.mark.parametrize("track", ["crts2_slab", "none"])
def test_rigid_body_ground_motion_gives_zero_relative_deformation(track):
    # uniform support translation: R is the rigid-body translation and K [R; T] x_g = 0
    s = load_scenario({"track": {"model": track}, "earthquake": {"model": "none"}})
    st = S.build_structure(build_model(s).structure)
    assert S.rigid_body_error(st) < 1e-9
    R = S.influence_matrix(st)
    u = np.zeros((st.n_dof, 3))
    u[st.free] = R
    u[st.support] = S.support.support_translation(st)
    forces = st.K @ u
    assert np.abs(forces[st.free]).max() < 1e-6 * abs(st.K).max()


def test_first_bridge_mode_with_calibrated_piers_is_within_5_percent_of_2p05_hz(sec44):
    f, desc = S.bridge_modes(build_model(sec44).structure, n=4)
    assert abs(f[0] / 2.05 - 1) < 0.05, (f, desc)
    assert desc[0].startswith("pier")


def test_rayleigh_damping_gives_the_ratio_at_both_frequencies():
    a0, a1 = S.rayleigh_coefficients(0.05, 2.05, 30.0)
    for f in (2.05, 30.0):
        assert abs(S.rayleigh_ratio(2 * np.pi * f, a0, a1) - 0.05) < 1e-12


def test_modal_damping_equals_rayleigh_at_first_mode_without_track():
    s = load_scenario({"track": {"model": "none"}, "earthquake": {"model": "none"}})
    st = S.build_structure(build_model(s).structure)
    m = S.modal_model(st)
    a0, a1, fi, fj = st.rayleigh
    assert abs(m.frequencies_hz[0] - fi) < 1e-9 * fi
    assert np.allclose(m.zeta, S.rayleigh_ratio(m.omega, a0, a1), rtol=1e-8)


def test_hslm_layout_has_2n_plus_14_axles_and_regular_coach_spacing():
    from tbcstudy.core import params

    for name in ("A1", "A4", "A10"):
        e = params.get(f"hslm_{name.lower()}", kind="load_model")
        x, P = S.hslm_layout(read_load_model(name))
        assert len(x) == 2 * e["n_coaches"] + 14
        assert x[0] == 0 and np.all(np.diff(x) > 0)
        assert np.allclose(x[-1] - x[::-1], x)                  # mirror-symmetric train
        centres = 0.5 * (x[6:-6:2] + x[7:-6:2])                   # articulated bogie centres
        assert np.allclose(np.diff(centres), e["coach_length_m"])
        assert np.all(P == e["axle_load_kN"] * 1e3)


def test_library_train_static_axle_loads():
    s = load_scenario({"earthquake": {"model": "none"}, "train": {"vehicles": ["ice3_motor"]}})
    x, P = S.train_layout(build_model(s).train)
    assert np.allclose(x, [0, 2.5, 17.375, 19.875])
    assert np.allclose(P, ((48000 + 2 * 3200) / 4 + 2400) * 9.80665)


def test_modal_newmark_step_matches_undamped_sdof_free_vibration():
    w = np.array([2 * np.pi * 2.0])
    coef = S.newmark_coefficients(w, np.zeros(1), 1e-3)
    q, qd, qdd = np.array([1.0]), np.zeros(1), -w ** 2 * np.array([1.0])
    f = np.zeros(1)
    for _ in range(500):                                   # one period
        S.newmark_step(coef, f, q, qd, qdd)
    # average acceleration: no amplitude decay, period error (w dt)^2 / 12
    assert abs(q[0] - np.cos(2 * np.pi * (1 - (w[0] * 1e-3) ** 2 / 12))) < 1e-6


def test_modal_plus_residual_flexibility_equals_the_fe_static_flexibility(small_track):
    # static correction: N K^-1 N^T = N Phi Omega^-2 Phi^T N^T + G_res at points in one fastener bay
    import scipy.sparse.linalg as spla

    from tbcstudy.core.structure.modal import eigen

    st = S.build_structure(build_model(small_track).structure)
    m = S.modal_model(st)
    G = S.residual_flexibility(st, m)
    x = np.array([10.0, 10.0, 10.3])            # one fastener bay (9.75 to 10.40 m)
    rail = np.array([0, 1, 0])
    N = S.fe_point_matrix(st, x, rail, z_offset=0.096)
    Nf = N[:, st.free].toarray()
    fe = Nf @ spla.splu(st.sub(st.K).tocsc()).solve(np.ascontiguousarray(Nf.T))
    om, phf = eigen(st, None, cutoff_hz=m.cutoff_hz)
    modal = (Nf @ phf / om ** 2) @ (Nf @ phf).T
    res = S.residual_at_points(m, G, x, rail, z_offset=0.096).reshape(9, 9)
    assert np.allclose(modal + res, fe, rtol=1e-8, atol=1e-12 * np.abs(fe).max())
    # the rail's local (residual) vertical flexibility is most of its static deflection under a wheel
    assert res[1, 1] > 0.5 * fe[1, 1]
    tab = S.residual_wheelset_table(m, G, z_offset=0.096)
    out = np.zeros((1, 6, 6))
    S.residual_wheelset_kernel(m.line_x0[0], m.line_len[0], tab, x[:1], out)
    exact = res[:6, :6]
    assert np.max(np.abs(out[0] - exact)) < 0.01 * np.max(np.abs(exact))
    assert np.allclose(out[0], out[0].T, atol=1e-12 * np.abs(exact).max())
