"""Closed-form checks of the track-bridge model (shared/reference/verification.md V1, V2, V11)."""

import sys
from pathlib import Path

import numpy as np
import scipy.sparse.linalg as spla

import tbcstudy.core.structure as S
from tbcstudy.core.model.build import build_model

sys.path.insert(0, str(Path(__file__).parent))  # --import-mode=importlib: make the shared cases importable
from structure_cases import MU, E, I, L, beam_scenario, f1_closed_form  # noqa: E402


def fryba_midspan(alpha, tau, E_mod, P=1.0, n_modes=200):
    """Frýba's series (V1): undamped midspan deflection under a force P at speed c, 0 <= tau = ct/L <= 1."""
    w1 = (np.pi / L) ** 2 * np.sqrt(E_mod * I / MU)
    c = alpha * 2 * (w1 / (2 * np.pi)) * L
    om = np.pi * c / L
    t = np.asarray(tau) * L / c
    v0 = 2 * P * L ** 3 / (np.pi ** 4 * E_mod * I)
    j = np.arange(1, n_modes + 1)[:, None]
    wj = j ** 2 * w1
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = (np.sin(j * np.pi / 2) * (np.sin(j * om * t) - alpha / j * np.sin(wj * t))
                 / (j ** 2 * (j ** 2 - alpha ** 2)))
    resonant = np.sin(j * np.pi / 2) * (np.sin(j * om * t) - j * om * t * np.cos(j * om * t)) / (2 * j ** 4)
    res = np.where(np.isclose(j, alpha), resonant, terms)
    return v0 * res.sum(axis=0)


def test_first_vertical_frequency_matches_closed_form_within_1_percent():
    # tolerance from the issue: 1 %; cubic Hermite elements of 3.2 m converge far below that
    s = beam_scenario()
    f, desc = S.structure_modes(S.build_structure(build_model(s).structure, rigid_bearings=True), n=8)
    fv = f[desc.index("girder vertical bending 1")]
    f_ref = f1_closed_form()
    assert abs(fv / f_ref - 1) < 0.01, (fv, f_ref)


def test_static_midspan_deflection_matches_PL3_over_48EI_within_half_percent():
    s = beam_scenario()
    st = S.build_structure(build_model(s).structure, rigid_bearings=True)
    P = 1.0e5
    # half the force on each deck point, the two points at y = +/- gauge/2 give no net torsion
    N = S.fe_point_matrix(st, [L / 2, L / 2], [0, 1])
    F = np.array([0.0, -P / 2, 0.0, 0.0, -P / 2, 0.0])
    f = (N.T @ F)[st.free]
    u = np.zeros(st.n_dof)
    u[st.free] = spla.spsolve(st.sub(st.K).tocsc(), f)
    w = (N @ u)[1]
    ref = -P * L ** 3 / (48 * E * I)
    assert abs(w / ref - 1) < 0.005, (w, ref)


def test_midspan_deflection_matches_fryba_series_within_2_percent_of_static():
    # V1: speed parameters 0.1, 0.5, 1.0; E scaled by 0.05 so that alpha = 1 is a valid speed (< 600 km/h)
    scale = 0.05
    E_mod = E * scale
    P = 1.0e5
    static = P * L ** 3 / (48 * E_mod * I)
    f1 = f1_closed_form(scale)
    for alpha in (0.1, 0.5, 1.0):
        v = alpha * 2 * f1 * L
        s = beam_scenario(E_scale=scale, speed_kmh=v * 3.6, loads_kN=(P / 1e3,), dt=1e-3)
        out = S.simulate_moving_loads(s, rigid_bearings=True)
        t = out.time
        d = out["bridge_displacement"][:, 0, 1]
        ref = -fryba_midspan(alpha, t * v / L, E_mod, P)
        err = np.max(np.abs(d - ref)) / static
        assert err < 0.02, (alpha, err)


def test_fryba_series_reproduces_alpha_half_closed_form():
    # V1 analytic check: mode 1 alone at alpha = 0.5 peaks at sqrt(3) v0
    tau = np.linspace(0, 1, 20001)
    v0 = 2 * L ** 3 / (np.pi ** 4 * E * I)
    assert abs(fryba_midspan(0.5, tau, E, n_modes=1).max() / v0 - np.sqrt(3)) < 1e-6


def _free_amplitude(out, t_leave):
    t = out.time
    d = out["bridge_displacement"][:, 0, 1]
    return np.max(np.abs(d[t > t_leave]))


def test_resonance_builds_up_linearly_and_cancels_at_predicted_speed():
    # V2: loads at spacing d crossing at v = f1 d (i = 1) add their free vibrations in phase, so the
    # amplitude after N loads is N times that of one load (undamped). Cancellation (V1): at alpha = 1/3 a
    # single force leaves no free vibration of mode 1.
    scale = 0.05
    f1 = f1_closed_form(scale)
    d = 20.0
    v_res = S.resonance_speeds_m_per_s(f1, d)[0]
    n = 5
    pos = tuple(d * np.arange(n))
    T1 = 1 / f1
    amp = {}
    for k, p in ((1, (0.0,)), (n, pos)):
        dur = (L + p[-1]) / v_res + 4 * T1
        s = beam_scenario(E_scale=scale, speed_kmh=v_res * 3.6, loads_kN=(100.0,) * k, positions=p, duration=dur)
        amp[k] = _free_amplitude(S.simulate_moving_loads(s, rigid_bearings=True), (L + p[-1]) / v_res)
    assert abs(amp[n] / amp[1] / n - 1) < 0.05, amp
    v_can = S.cancellation_speeds_m_per_s(f1, L)[0]          # alpha = 1/3
    res = {}
    for name, v in (("cancel", v_can), ("other", 0.25 * 2 * f1 * L)):
        dur = L / v + 4 * T1
        s = beam_scenario(E_scale=scale, speed_kmh=v * 3.6, duration=dur)
        res[name] = _free_amplitude(S.simulate_moving_loads(s, rigid_bearings=True), L / v)
    v0 = 2 * 1e5 * L ** 3 / (np.pi ** 4 * E * scale * I)
    assert abs(res["other"] / v0 - 0.533) < 0.03      # V1: A/v0 = 0.533 at alpha = 0.25
    assert res["cancel"] < 0.05 * res["other"], res


def test_pier_under_harmonic_base_motion_matches_sdof_steady_state():
    # V11: full FE (Newmark on all free DOFs, Rayleigh damping) under a_g = A sin(W t) at the first lateral
    # pier mode; the steady-state pier-top amplitude equals the SDOF amplitude of that mode,
    # Gamma phi A / (w^2 sqrt((1 - b^2)^2 + (2 zeta b)^2)) (other modes contribute < 1 %).
    from tbcstudy.core.model.scenario import load_scenario
    from tbcstudy.core.structure.modal import _full, eigen

    s = load_scenario({"track": {"model": "none"}, "earthquake": {"model": "none"},
                       "train": {"model": "moving_loads", "hslm": "A1"}})
    st = S.build_structure(build_model(s).structure)
    om, phf = eigen(st, 12)
    phi = _full(st, phf)
    R = S.influence_matrix(st)
    Mf, Kf, Cf = st.sub(st.M), st.sub(st.K), st.sub(st.C)
    gamma = phf.T @ (Mf @ R)
    desc = [S.describe_mode(st, phi[:, k]) for k in range(len(om))]
    k = next(i for i, dsc in enumerate(desc) if dsc == "pier lateral")
    top = 6 * st.mesh.pier_nodes[1][-1] + 1
    itop = np.searchsorted(st.free, top)
    zeta = (phf[:, k] @ (Cf @ phf[:, k])) / (2 * om[k])
    A, W = 1.0, om[k]
    sdof = abs(gamma[k, 1] * phf[itop, k]) * A / (om[k] ** 2 * np.sqrt((1 - 1) ** 2 + (2 * zeta) ** 2))
    dt = 2 * np.pi / W / 100
    nt = int(12.0 / (zeta * om[k]) / dt)
    a0, a1 = 4 / dt ** 2, 2 / dt
    lu = spla.splu((Kf + a1 * Cf + a0 * Mf).tocsc())
    MR = Mf @ R[:, 1]
    u = np.zeros(Kf.shape[0])
    v = np.zeros_like(u)
    a = np.zeros_like(u)
    hist = np.zeros(nt)
    for n in range(1, nt):
        f = -MR * A * np.sin(W * n * dt)
        rhs = f + Mf @ (a0 * u + 4 / dt * v + a) + Cf @ (a1 * u + v)
        un = lu.solve(rhs)
        an = a0 * (un - u) - 4 / dt * v - a
        v = v + dt / 2 * (a + an)
        u, a = un, an
        hist[n] = u[itop]
    steady = np.max(np.abs(hist[-int(3 * 2 * np.pi / W / dt):]))
    assert abs(steady / sdof - 1) < 0.03, (steady, sdof)


def test_relative_and_absolute_support_motion_formulations_agree():
    # V11: undamped bridge, lateral + vertical ground displacement pulse. Absolute: prescribed support motion,
    # M_ff u'' + K_ff u = -K_fs u_s - M_fs u_s''. Relative: u = R x_g + u_r, M u_r'' + K u_r = -(M R + M_fs T) a_g.
    from tbcstudy.core.model.scenario import load_scenario
    from tbcstudy.core.structure.support import inertia_influence, support_translation

    s = load_scenario({"track": {"model": "none"}, "earthquake": {"model": "none"}, "bridge": {"damping_ratio": 0.0},
                       "train": {"model": "moving_loads", "hslm": "A1"}})
    st = S.build_structure(build_model(s).structure)
    Mf, Kf = st.sub(st.M).tocsc(), st.sub(st.K).tocsc()
    Ms, Ks = st.sub(st.M, "f", "s"), st.sub(st.K, "f", "s")
    T = support_translation(st)
    R = S.influence_matrix(st)
    MRg = inertia_influence(st, R)
    dt, nt = 2e-3, 1500
    t = np.arange(nt) * dt
    Tr = 2.0

    def pulse(amp, w):
        # amp e(t) sin(w t) with e = sin^2(pi t / 2 Tr) ramp, and its exact second derivative
        inside = t < Tr
        e = np.where(inside, np.sin(np.pi * t / (2 * Tr)) ** 2, 1.0)
        e1 = np.where(inside, np.pi / (2 * Tr) * np.sin(np.pi * t / Tr), 0.0)
        e2 = np.where(inside, np.pi ** 2 / (2 * Tr ** 2) * np.cos(np.pi * t / Tr), 0.0)
        x = amp * e * np.sin(w * t)
        a = amp * (e2 * np.sin(w * t) + 2 * e1 * w * np.cos(w * t) - e * w ** 2 * np.sin(w * t))
        return x, a

    xg = np.zeros((nt, 3))
    ag = np.zeros((nt, 3))
    xg[:, 1], ag[:, 1] = pulse(0.05, 2 * np.pi * 1.5)
    xg[:, 2], ag[:, 2] = pulse(0.02, 2 * np.pi * 1.95)
    a0 = 4 / dt ** 2
    lu = spla.splu((Kf + a0 * Mf).tocsc())

    def integrate(force):
        u = np.zeros(Kf.shape[0])
        v = np.zeros_like(u)
        a = np.zeros_like(u)
        out = np.zeros((nt, Kf.shape[0]))
        for n in range(1, nt):
            un = lu.solve(force(n) + Mf @ (a0 * u + 4 / dt * v + a))
            an = a0 * (un - u) - 4 / dt * v - a
            v = v + dt / 2 * (a + an)
            u, a = un, an
            out[n] = u
        return out

    absolute = integrate(lambda n: -(Ks @ (T @ xg[n])) - Ms @ (T @ ag[n]))
    relative = integrate(lambda n: -(MRg @ ag[n]))
    recovered = S.absolute_motion(relative, xg, R)
    # both are second-order discretisations of the same ODE; they differ by O((w dt)^2) ~ 1e-4 of the response
    assert np.max(np.abs(recovered - absolute)) < 1e-3 * np.max(np.abs(absolute))
