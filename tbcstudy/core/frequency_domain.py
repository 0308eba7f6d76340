"""Wheel loads under random rail irregularity in the frequency domain: an independent check of the solver.

A linear, stationary model of one car on the track: the car's vertical-plane DOFs (car body and bogies bounce,
roll and pitch; wheelsets bounce and roll) with the suspension matrices of :mod:`tbcstudy.core.vehicle`, a
Hertz spring linearised at the static load at each wheel, and the track as the receptance matrix of the full,
uncondensed FE track-bridge model at the eight rail-head contact points (``tbcstudy.core.structure``; cross
terms between wheels and rails included). With the wheels' vertical receptance ``G_v = B D^-1 B^T``
(``D = K - omega^2 M + i omega C``, ``B`` the wheel-point map) and the track's ``G_t``, the contact forces are

    N(omega) = (I / k_H + G_t + G_v)^-1 r(omega),

with r the rail irregularity under each wheel: the vertical profile r_v and the cross level r_c of the German
PSD (``tbcstudy.core.excitation.irregularity``; z_L,R = r_v +/- b r_c, seed eq. 29), each axle delayed by its
distance behind the first, ``exp(-i omega a_k / V)``. The one-sided PSD of a wheel load is
``|T_v|^2 S_v(omega / V) / V + |T_c|^2 S_c(omega / V) / V`` and its variance the integral over the
irregularity's wavelength band. Nothing here is shared with the time-domain solver except the vehicle's
matrices and the FE track model: no contact kernel, no local track fit, no time integration.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla

from tbcstudy.core import vehicle as veh
from tbcstudy.core.excitation.irregularity import wavenumber_band
from tbcstudy.core.model.build import build_model
from tbcstudy.core.structure.coupling import fe_point_matrix

__all__ = ["fe_receptance_matrix", "wheel_load_psd"]

# vertical-plane DOFs of a car: body and bogies (z, roll, pitch), wheelsets (z, roll)
_BODY_VERTICAL = (2, 3, 4)
_WHEELSET_VERTICAL = (2, 3)


def fe_receptance_matrix(structure, x_m, rail, freqs_hz, *, head_offset_m: float) -> np.ndarray:
    """Vertical rail-head receptance matrix (n_f, n, n) m/N of the full FE model between points (x_m, rail)."""
    P = fe_point_matrix(structure, x_m, rail, z_offset=head_offset_m)[1::3][:, structure.free]
    K = structure.sub(structure.K).tocsc()
    M = structure.sub(structure.M).tocsc()
    C = structure.sub(structure.C).tocsc()
    PT = np.asarray(P.T.todense(), dtype=complex)
    Pd = P.toarray()
    out = np.zeros((len(freqs_hz), P.shape[0], P.shape[0]), dtype=complex)
    for i, f in enumerate(freqs_hz):
        w = 2.0 * np.pi * f
        out[i] = Pd @ spla.splu((K - (w * w) * M + (1j * w) * C).tocsc()).solve(PT)
    return out


def _vertical_dofs() -> np.ndarray:
    dofs = [start + d for start in (veh.CARBODY, veh.BOGIE1, veh.BOGIE2) for d in _BODY_VERTICAL]
    dofs += [start + d for start in veh.WHEELSET_START for d in _WHEELSET_VERTICAL]
    return np.asarray(dofs)


def wheel_load_psd(scenario, structure, x_first_axle_m: float, freqs_hz, *, head_offset_m: float) -> np.ndarray:
    """One-sided PSD (n_f, 8) N^2/Hz of the eight wheel loads (wheel = 2 wheelset + side, left first) of the
    scenario's first car at its speed, with its first axle at ``x_first_axle_m`` on ``structure``'s track, under
    the scenario's irregularity (module docstring)."""
    model = build_model(scenario)
    e = model.train.cars[0]
    speed_m_per_s = model.train.speed_m_per_s
    M, C, K = veh.car_matrices(e)
    dofs = _vertical_dofs()
    M, C, K = M[np.ix_(dofs, dofs)], C[np.ix_(dofs, dofs)], K[np.ix_(dofs, dofs)]
    b0 = e.half_contact_distance_b0_m
    n0 = veh.static_wheel_load_N(e)
    # the profile's Hertz constant depends on the wheel radius only (the model's profile is the first car's)
    k_h = 1.5 * n0 ** (1.0 / 3.0) / model.contact.profile.hertz_G_m_per_N2_3
    # wheel points: wheelset z +/- b0 roll (left at +b0); column of each wheelset's (z, roll) in ``dofs``
    B = np.zeros((8, dofs.size))
    for w in range(4):
        cz = 9 + 2 * w
        for side, s in ((0, 1.0), (1, -1.0)):
            B[2 * w + side, cz] = 1.0
            B[2 * w + side, cz + 1] = s * b0
    axles = -veh.car_geometry(e).wheelset_x[0] + np.asarray(veh.car_geometry(e).wheelset_x)
    a = -axles                                              # distance of each axle behind the first (>= 0)
    x = np.repeat(x_first_axle_m - a, 2)
    rail = np.tile([0, 1], 4)
    Gt = fe_receptance_matrix(structure, x, rail, freqs_hz, head_offset_m=head_offset_m)
    irr = model.irregularity
    if irr.psd is None:
        raise ValueError("wheel_load_psd: track.irregularity = 'none' has no spectrum")
    psd = irr.psd
    om_lo, om_hi = wavenumber_band(irr.wavelength_m)
    out = np.zeros((len(freqs_hz), 8))
    bs = psd.b_m
    for i, f in enumerate(freqs_hz):
        w = 2.0 * np.pi * f
        D = K - w * w * M + 1j * w * C
        Gv = B @ np.linalg.solve(D, B.T)
        A = np.eye(8) / k_h + Gt[i] + Gv
        delay = np.repeat(np.exp(-1j * w * a / speed_m_per_s), 2)
        big_omega = w / speed_m_per_s
        if not (om_lo <= big_omega <= om_hi):
            continue
        tv = np.linalg.solve(A, delay)
        tc = np.linalg.solve(A, delay * np.tile([bs, -bs], 4))
        # S(Omega) per (rad/m) -> per (rad/s) -> per Hz: 2 pi / V
        sv = psd.vertical_profile(big_omega) * 2.0 * np.pi / speed_m_per_s
        sc = psd.cross_level(big_omega) * 2.0 * np.pi / speed_m_per_s
        out[i] = np.abs(tv) ** 2 * sv + np.abs(tc) ** 2 * sc
    return out

