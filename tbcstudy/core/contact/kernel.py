"""The compiled all-wheels contact evaluation the coupled solver calls every Newton iteration.

The detailed contact model of the plug-in interface (``tbcstudy.core.contact.interface``; ``contact.model =
"detailed"``). Call ``evaluate_contact`` (numba, ``nopython``) with the inputs (``WheelKinematics``), preallocated
outputs (``allocate_outputs``) and the parameter vector of ``pack_parameters(profile, lwrrd_threshold_m=...)``::

    evaluate_contact(WheelKinematics(q, qd, rail_disp, rail_vel, irr, irr_rate), speed, prm,
                     ContactOutputs(wheel_out, wheel_gen, ws_force, rail_force, state, jac_wheel, jac_ws))

Array layouts (all float64 C-contiguous unless noted; n_ws wheelsets, n_w = 2 n_ws wheels; wheel 2k is the
LEFT wheel (y = +b0) and wheel 2k+1 the RIGHT wheel (y = -b0) of wheelset k):

inputs
    q, qd        (n_ws, 4) or (n_ws, 5)  wheelset (y, z, phi, psi[, x]) in m, m, rad, rad[, m] and their rates
                            (m/s, rad/s); x forward, y left, z up, phi about +x (lifts the left wheel), psi about
                            +z; the optional fifth column is the longitudinal DOF (relative to the ground), whose
                            rate enters the longitudinal creepage (eq. 17); 0 when absent.
    rail_disp    (n_w, 2)   rail (lateral, vertical) displacement under the wheel, m
    rail_vel     (n_w, 2)   rail rates under the wheel, m/s: lateral, the velocity of the rail's material;
                            vertical, the rate of the rail top along the wheel's path (see "Rail rates")
    irr          (n_w, 2)   irregularity (lateral, vertical) under the wheel, m (adds to the rail position)
    irr_rate     (n_w, 2)   its rate along the wheel's path V dr/dx, m/s; only the vertical one enters here
    speed        float      forward speed V, m/s
    prm          (N_PRM,)   from pack_parameters
outputs (overwritten)
    wheel_out    (n_w, N_WHEEL_COLS)  per-wheel scalars, columns W_* below
    wheel_gen    (n_w, 5)   force on the WHEELSET from this wheel: (Fx, Fy, Fz) global in N, roll and yaw
                            moments about the wheelset centre in N m (generalised forces of y, z, phi, psi)
    ws_force     (n_ws, 5)  sum of wheel_gen over the wheelset's two wheels
    rail_force   (n_w, 3)   force on the RAIL (x, y, z) at the wheel, N = -wheel_gen[:, :3] (equal and
                            opposite; the solver scatters it onto the rail/track elements)
    state        (n_w,) int8  contact state (states.py: 0 tread, 1 flange, 2 detached, 3 climbing, 4 derailed)
    jac_wheel    (n_w, 5, 10) d wheel_gen[:, r] / d (y, z, phi, psi, y', z', phi', psi', x, x') of the wheelset,
                            rows r as wheel_gen's columns (Fx, Fy, Fz, M_roll, M_yaw). The wheelset's x does not
                            enter the contact (column 8 is 0: the rolling speed is the train's V); its rate x' does,
                            through the longitudinal creepage (column 9).
    jac_ws       (n_ws, 5, 10) the same for ws_force (sum of the two wheels)

Per-wheel columns of wheel_out: W_N normal force N (N, along the profile normal), W_FX, W_FY creep forces
(N) and W_MZ spin moment (N m) on the wheel in the contact frame after Shen-Hedrick-Elkins saturation,
W_Q lateral force on the rail, positive pushing it outwards (away from the track centre), W_P vertical force
on the rail, positive downwards (so Q/P is the seed's eq. 42), W_DZ compression (m, positive = compression),
W_DRW the LWRRD before clipping, W_LWRRD (eq. 45-47, >= 0), W_ANGLE contact angle delta (rad, >= 0 on both
wheels), W_PV the normal force's component along the wheel-vertical axis N cos(delta) (N), W_DN the normal
approach dn = dZ cos(delta) (m; Hertz acts on it).

Rail derivatives: every wheel quantity depends on the rail only through dy = s b0 + y_rail - y and
dz = z_rail - r0 - z (and the rail rates through y' - y_rail', z' - z_rail'), so d wheel_gen / d y_rail =
-jac_wheel[:, :, 0], d / d z_rail = -jac_wheel[:, :, 1], d / d y_rail' = -jac_wheel[:, :, 4],
d / d z_rail' = -jac_wheel[:, :, 5]; the rail force's derivatives are minus those of wheel_gen[:, :3].

Rail rates: the creepages are sliding velocities of material points (creep.py). Laterally the rail's material
moves only with the structure, so a wheelset that rolls along a yawed rail (an alignment irregularity or a bowed
girder), yawed with it, has no lateral creep: the rail's slope enters through the wheelset's own yaw, and
neither the lateral V dr/dx nor the structure's lateral slope term belongs in the creepage. Vertically the
knife-edge contact point stays under the axle, while on a pitched rail the true point lies ahead of it by the
pitch angle, where the rolling wheel's material moves vertically at -V times that angle; using the rate of the
rail top along the path (V dr/dx plus the structure's material velocity and V times its slope) for the rail's
vertical velocity stands in for that shift, so a wheel that follows a vertical profile does not slide on it.

Normal force (tests/contact/reference_normal.py for the law and its derivation). With the vertical overlap
dZ(q), the rail's offset u(q) on the profile, c(u) = cos(delta(u)) and the zone-blended Hertz factor
k(u) = G(u)^(-3/2), the normal force N = k (dZ c)^(3/2) acts along the profile normal; since c grad(dZ) is the
unit normal in the wheel's cross-section
(grad over the rail point: (-s tan(delta), 1) cos(delta)), its generalised force is -N c grad(dZ). This is the
gradient of the elastic energy V = (2/5) k dn^(5/2) of the exact normal distance dn (whose gradient is the unit
normal) with dn approximated by dZ cos(delta) (relative error (dn / R) tan^2(delta) on an arc of radius R, exact
on the straight tread and flank): exactly conservative on the tread and flank outside the +- 0.5 mm blend bands (so
detachment/recontact on the tread gains no energy, and the stiffness is symmetric there), and to that order on
the arcs. (The exact gradient of V(dZ c(u)) would add a tangential term N dZ c'(u) grad u, an artefact of the
approximation worth 16 % of N at 70 deg on the tip arc that switches on where the arc meets the flank.) Beyond
the flange crest there is no contact (the wheel has left the rail head). The creep part is mapped by the
virtual power of the sliding velocities of the contact point, so it never generates power; its Kalker
coefficients are the zone's (blended like k).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from tbcstudy.core.contact.creep import ellipse_factors, kalker_coefficients
from tbcstudy.core.contact.geometry import HERTZ_ZONES, ContactProfile
from tbcstudy.core.contact.interface import (
    N_JAC_COLS,
    ContactOutputs,
    ModelContext,
    WheelKinematics,
    allocate_outputs,
    full_jacobian,
    implements,
    wheelset_active,
)
from tbcstudy.core.contact.states import state_code

# parameter vector layout (entries 0-19 as in 0.2.0; the flange geometry and the per-zone blocks are appended)
(P_R0, P_B0, P_CWR, P_LAM, P_R1, P_R2, P_SD0, P_CD0, P_STH, P_CTH, P_L1, P_L2, P_G, P_MU, P_A11, P_A22,
 P_A23, P_A33, P_VMIN, P_THR, P_LF, P_BLEND, P_CREST, P_LCLIMB, P_ZONE) = range(25)
# per Hertz zone z (tread, root arc, flank, tip arc): prm[P_ZONE + N_ZONE_PRM z + j], j = Z_K .. Z_K13
# (Z_K13 = Z_K^(1/3): inside a zone N^(1/3) = k^(1/3) dn^(1/2), so the creep coefficients need no cube root)
Z_K, Z_A11, Z_A22, Z_A23, Z_A33, Z_K13 = range(6)
N_ZONE_PRM = 6
N_PRM = P_ZONE + N_ZONE_PRM * len(HERTZ_ZONES)

# wheel_out columns
W_N, W_FX, W_FY, W_MZ, W_Q, W_P, W_DZ, W_DRW, W_LWRRD, W_ANGLE, W_PV, W_DN = range(12)
# Jacobian columns: d/d(y, z, phi, psi, y', z', phi', psi', x, x')
J_XD = 9
# Below this normal load (N) creep is left out: creep forces scale as N^(2/3), so the jump is below 1e-8 N, while
# 1/N of a subnormal load overflows and would turn the creep gradients into NaN.
CREEP_MIN_LOAD_N = 1.0e-9
# profile zones of the kernel (geometry.ZONE_*)
_TREAD, _ARC1, _ARC2, _TOP, _FLANK = 0, 1, 2, 3, 4


def pack_parameters(profile: ContactProfile, *, lwrrd_threshold_m: float = 0.020) -> np.ndarray:
    """The kernel's parameter vector for ``profile``.

    The contact ellipse's shape depends only on the (constant) radii of each Hertz zone, so a/b, Kalker's C_ij
    and the factor of ab = k N^(2/3) are evaluated here once per zone: f11 = A11 N^(2/3), f22 = A22 N^(2/3),
    f23 = A23 N, f33 = A33 N^(4/3) (eq. 18-21), with the zone's transverse radii (tread: wheel and rail crown;
    flange: the flange arc, or none on the flank, against the rail's gauge corner). P_A11 .. P_A33 and P_G are
    the tread's (the tight model and the static start use them).
    """
    p = profile
    g_shear = 0.5 * p.E_Pa / (1.0 + p.nu)
    d0, th = p.tread_angle_rad, p.flange_angle_rad
    prm = np.zeros(N_PRM)
    prm[P_R0] = p.wheel_radius_m
    prm[P_B0] = p.half_contact_distance_b0_m
    prm[P_CWR] = p.flange_clearance_m
    prm[P_LAM] = p.tread_slope
    prm[P_R1] = p.flange_radius_R1_m
    prm[P_R2] = p.flange_radius_R2_m
    prm[P_SD0], prm[P_CD0] = math.sin(d0), math.cos(d0)
    prm[P_STH], prm[P_CTH] = math.sin(th), math.cos(th)
    prm[P_L1], prm[P_L2] = p.flange_root_extent_m, p.flange_tip_extent_m
    prm[P_G] = p.hertz_G_m_per_N2_3
    prm[P_MU] = p.friction
    prm[P_VMIN] = p.min_creep_speed_m_per_s
    prm[P_THR] = lwrrd_threshold_m
    prm[P_LF] = p.flange_flank_extent_m
    prm[P_BLEND] = p.hertz_blend_half_width_m
    prm[P_CREST] = p.crest_lwrrd_m
    prm[P_LCLIMB] = p.max_angle_end_lwrrd_m
    for z, ((rw, rr), g) in enumerate(zip(p.zone_transverse_radii(), p.zone_hertz_constants(), strict=True)):
        ae, be = ellipse_factors(p.wheel_radius_m, rw, rr)
        c11, c22, c23, c33 = kalker_coefficients(float(ae / be))
        k_ab = float(ae * be) * p.wheel_radius_m ** (2.0 / 3.0)
        base = P_ZONE + N_ZONE_PRM * z
        prm[base + Z_K] = g ** -1.5
        prm[base + Z_K13] = g ** -0.5
        prm[base + Z_A11] = g_shear * k_ab * float(c11)
        prm[base + Z_A22] = g_shear * k_ab * float(c22)
        prm[base + Z_A23] = g_shear * k_ab ** 1.5 * float(c23)
        prm[base + Z_A33] = g_shear * k_ab ** 2 * float(c33)
    for dst, j in ((P_A11, Z_A11), (P_A22, Z_A22), (P_A23, Z_A23), (P_A33, Z_A33)):
        prm[dst] = prm[P_ZONE + j]
    return prm


class Params(NamedTuple):
    """The detailed model's parameters: ``pack_parameters``' vector (P_* entries, then the Hertz zones), and the
    evaluation's scratch rows (``N_WORK_ROWS``, N_JAC_COLS), overwritten by every call like the outputs."""

    prm: np.ndarray
    work: np.ndarray


CAN_DERAIL = True


def parameters(profile: ContactProfile, context: ModelContext) -> Params:
    """The plug-in's parameter object (interface docstring)."""
    return Params(pack_parameters(profile, lwrrd_threshold_m=context.lwrrd_threshold_m),
                  np.zeros((N_WORK_ROWS, N_JAC_COLS)))


@nb.njit(cache=True, inline="always")
def _profile(u, cwr, lam, r1, r2, sd0, cd0, sth, cth, l1, lf, l2):
    """(h, h', h'', c, c', c'', zone) of the profile (geometry.profile_height, scalar), c = cos(delta)."""
    d = u - cwr
    if d <= 0.0:
        return lam * u, lam, 0.0, cd0, 0.0, 0.0, _TREAD
    h_end1 = lam * cwr + r1 * (cd0 - cth)
    if d <= l1:
        sa = sd0 + d / r1
        ca = math.sqrt(max(1.0 - sa * sa, 1e-300))
        k = 1.0 / r1
        c3 = ca * ca * ca
        return lam * cwr + r1 * (cd0 - ca), sa / ca, k / c3, ca, -k * sa / ca, -k * k / c3, _ARC1
    tth = sth / cth
    if d <= l1 + lf:
        return h_end1 + tth * (d - l1), tth, 0.0, cth, 0.0, 0.0, _FLANK
    h_endf = h_end1 + tth * lf
    if d <= l1 + lf + l2:
        sa = max(sth - (d - l1 - lf) / r2, 0.0)
        ca = math.sqrt(max(1.0 - sa * sa, 1e-300))
        k = -1.0 / r2
        c3 = ca * ca * ca
        return h_endf + r2 * (ca - cth), sa / ca, k / c3, ca, -k * sa / ca, -k * k / c3, _ARC2
    return h_endf + r2 * (1.0 - cth), 0.0, 0.0, 1.0, 0.0, 0.0, _TOP


@nb.njit(cache=True, inline="always")
def _blend(d, l1, lf, w):
    """(left, right, t, dt/dD_rw) of the Hertz-zone blend (geometry.zone_blend, scalar)."""
    if d <= 0.0:
        own = 0
    elif d <= l1:
        own = 1
    elif d <= l1 + lf:
        own = 2
    else:
        own = 3
    if w > 0.0:
        if abs(d) < w:
            return 0, 1, (d + w) / (2.0 * w), 1.0 / (2.0 * w)
        if abs(d - l1) < w:
            return 1, (2 if lf > 0.0 else 3), (d - l1 + w) / (2.0 * w), 1.0 / (2.0 * w)
        if lf > 0.0 and abs(d - l1 - lf) < w:
            return 2, 3, (d - l1 - lf + w) / (2.0 * w), 1.0 / (2.0 * w)
    return own, own, 0.0, 0.0


@nb.njit(cache=True, inline="always")
def _zone_value(prm, j, zl, zr, t, dt):
    """(value, d value / d D_rw) of zone parameter j blended between zones zl and zr."""
    vl = prm[P_ZONE + N_ZONE_PRM * zl + j]
    vr = prm[P_ZONE + N_ZONE_PRM * zr + j]
    return (1.0 - t) * vl + t * vr, (vr - vl) * dt


# rows of the per-call gradient work array (each row: d/d(y, z, phi, psi, y', z', phi', psi', x, x'))
(_GDL, _GN, _GB, _GSX, _GSY, _GSZ, _GFX, _GFY, _GMZ, _GF, _GUQ, _GZQ, _GH, _GHU) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9,
                                                                                   10, 11, 12, 16)
N_WORK_ROWS = 20


@nb.njit(cache=True)
def evaluate_contact(kin, speed, prm, out):
    """Contact forces, states and Jacobians of every wheel (layouts in the module docstring)."""
    evaluate_contact_into(kin, speed, prm, out, np.zeros((N_WORK_ROWS, N_JAC_COLS)))


@nb.njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "reassoc", "nsz"}, _nrt=False)
def evaluate_contact_into(kin, speed, prm, out, g):
    """``evaluate_contact`` with its work rows ``g`` (N_WORK_ROWS, N_JAC_COLS) supplied: it allocates nothing, so
    the solver calls it without numba's reference counting (interface, ``implements``). Where the caller reads
    only the rows (Fy, Fz) of the wheel Jacobian (``WheelKinematics.jacobian``), the other rows and jac_ws are
    left as they were."""
    q, qd, rail_disp, rail_vel, irr, irr_rate = kin.q, kin.qd, kin.rail_disp, kin.rail_vel, kin.irr, kin.irr_rate
    active = kin.active
    full = full_jacobian(kin.jacobian)
    wheel_out, wheel_gen, ws_force, rail_force, state, jac_wheel, jac_ws = out
    n_ws = q.shape[0]
    has_x = qd.shape[1] > 4
    r0 = prm[P_R0]
    b0 = prm[P_B0]
    cwr = prm[P_CWR]
    lam = prm[P_LAM]
    r1 = prm[P_R1]
    r2 = prm[P_R2]
    sd0 = prm[P_SD0]
    cd0 = prm[P_CD0]
    sth = prm[P_STH]
    cth = prm[P_CTH]
    l1 = prm[P_L1]
    l2 = prm[P_L2]
    lf = prm[P_LF]
    wbl = prm[P_BLEND]
    mu = prm[P_MU]
    thr = prm[P_THR]
    crest = prm[P_CREST]
    lclimb = prm[P_LCLIMB]
    v = speed
    veff = max(abs(v), prm[P_VMIN])
    # the work rows: 0-9 gradients, 10 grad u, 11 grad dZ, 12-15 the Hessian of dZ without its h'' term, 16-19
    # the Hessian of u (columns 0-3 only in rows 10-19). Every wheel writes the same entries, so the structural
    # zeros are set once per call, here.
    for r in range(g.shape[0]):
        for c in range(g.shape[1]):
            g[r, c] = 0.0
    for k in range(n_ws):
        if not wheelset_active(active, k):
            continue
        for c in range(5):
            ws_force[k, c] = 0.0
        if full:
            for r in range(5):
                for c in range(N_JAC_COLS):
                    jac_ws[k, r, c] = 0.0

    for k in range(n_ws):
        if not wheelset_active(active, k):
            continue
        y = q[k, 0]
        z = q[k, 1]
        ph = q[k, 2]
        ps = q[k, 3]
        yd = qd[k, 0]
        zd = qd[k, 1]
        phd = qd[k, 2]
        psd = qd[k, 3]
        xd = qd[k, 4] if has_x else 0.0
        c = math.cos(ph)
        sn = math.sin(ph)
        cp = math.cos(ps)
        sp = math.sin(ps)
        for side in range(2):
            i = 2 * k + side
            s = 1.0 - 2.0 * side
            dy = s * b0 + rail_disp[i, 0] + irr[i, 0] - y
            dz = rail_disp[i, 1] + irr[i, 1] - r0 - z
            ydr = rail_vel[i, 0]                  # material velocity (module docstring)
            zdr = rail_vel[i, 1] + irr_rate[i, 1]
            eta = c * cp * dy + sn * dz
            zeta = -sn * dy + c * dz
            u = b0 - s * eta
            h, h1, h2, cz, cz1, cz2, zone = _profile(u, cwr, lam, r1, r2, sd0, cd0, sth, cth, l1, lf, l2)
            dZ = zeta + r0 + h
            d_rw = u - cwr
            dn = dZ * cz

            # gradients of u and dZ, and the Hessians of u and of dZ without its h'' term, w.r.t. (y, z, phi, psi)
            g[_GUQ, 0] = s * c * cp
            g[_GUQ, 1] = s * sn
            g[_GUQ, 2] = -s * (-sn * cp * dy + c * dz)
            g[_GUQ, 3] = s * c * sp * dy
            g[_GZQ, 0] = sn + h1 * g[_GUQ, 0]
            g[_GZQ, 1] = -c + h1 * g[_GUQ, 1]
            g[_GZQ, 2] = -c * dy - sn * dz + h1 * g[_GUQ, 2]
            g[_GZQ, 3] = h1 * g[_GUQ, 3]
            # hess(u) = -s hess(eta)
            g[_GHU, 2] = -s * sn * cp
            g[_GHU, 3] = -s * c * sp
            g[_GHU + 1, 2] = s * c
            g[_GHU + 2, 0] = g[_GHU, 2]
            g[_GHU + 2, 1] = g[_GHU + 1, 2]
            g[_GHU + 2, 2] = s * (c * cp * dy + sn * dz)
            g[_GHU + 2, 3] = -s * sn * sp * dy
            g[_GHU + 3, 0] = g[_GHU, 3]
            g[_GHU + 3, 2] = g[_GHU + 2, 3]
            g[_GHU + 3, 3] = s * c * cp * dy
            # hess(zeta) + h' hess(u)
            g[_GH, 2] = c + h1 * g[_GHU, 2]
            g[_GH, 3] = h1 * g[_GHU, 3]
            g[_GH + 1, 2] = sn + h1 * g[_GHU + 1, 2]
            g[_GH + 2, 0] = g[_GH, 2]
            g[_GH + 2, 1] = g[_GH + 1, 2]
            g[_GH + 2, 2] = sn * dy - c * dz + h1 * g[_GHU + 2, 2]
            g[_GH + 2, 3] = h1 * g[_GHU + 2, 3]
            g[_GH + 3, 0] = g[_GH, 3]
            g[_GH + 3, 2] = g[_GH + 2, 3]
            g[_GH + 3, 3] = h1 * g[_GHU + 3, 3]
            uq = g[_GUQ]
            dzq = g[_GZQ]

            # Hertz on the normal approach and the normal generalised force -grad V (module docstring)
            zl, zr, tb, dtb = _blend(d_rw, l1, lf, wbl)
            if zone != _TOP and dn > 0.0:
                kh, khp = _zone_value(prm, Z_K, zl, zr, tb, dtb)
                sq = math.sqrt(dn)
                nn = kh * dn * sq
                vz = nn * cz
                gnu = khp * dn * sq + 1.5 * kh * sq * dZ * cz1
                gnz = 1.5 * kh * sq * cz
            else:
                sq = 0.0
                nn = 0.0
                vz = gnu = gnz = 0.0
            sind = h1 * cz
            cosd = cz
            delta = math.atan(h1)
            ddu = h2 / (1.0 + h1 * h1)
            for a in range(4):
                g[_GDL, a] = ddu * uq[a]
                g[_GN, a] = gnu * uq[a] + gnz * dzq[a]
            cb = c * cosd - s * sn * sind          # beta = phi + s delta
            sb = sn * cosd + s * c * sind
            for a in range(4):
                g[_GB, a] = s * g[_GDL, a]
            g[_GB, 2] += 1.0

            # N along the profile normal: c grad(dZ) is the generalised unit normal
            qn0 = -vz * dzq[0]
            qn1 = -vz * dzq[1]
            qn2 = -vz * dzq[2]
            qn3 = -vz * dzq[3]
            # rows (Fy, Fz), and with the full Jacobian (Fx, M_roll, M_yaw) too
            a_end = 4 if full else 2
            if full:
                for b in range(N_JAC_COLS):
                    jac_wheel[i, 0, b] = 0.0              # the knife-edge normal force has no x component
            for a in range(a_end):
                for b in range(4):
                    jac_wheel[i, a + 1, b] = -(cz * dzq[a] * (gnu * uq[b] + gnz * dzq[b])
                                               + nn * cz1 * dzq[a] * uq[b]
                                               + vz * (g[_GH + a, b] + h2 * uq[a] * uq[b]))
                for b in range(4, N_JAC_COLS):
                    jac_wheel[i, a + 1, b] = 0.0

            cx = 0.0
            cy = 0.0
            cz_ = 0.0
            fxp = 0.0
            fyp = 0.0
            mzp = 0.0
            qc2 = 0.0
            qc3 = 0.0
            if nn > CREEP_MIN_LOAD_N:
                # sliding velocities of the contact point (eq. 17 numerators); the wheel's material point moves
                # longitudinally with the wheelset's x' plus the rolling deficit of the radius r0 + h
                sx = xd - v * h / r0 - psd * dy
                sy = yd - phd * dz - v * ps - ydr
                sz = zd + phd * dy - zdr
                for a in range(4):
                    g[_GSX, a] = -v * h1 / r0 * uq[a]
                g[_GSX, 0] += psd
                g[_GSX, 7] = -dy
                g[_GSX, J_XD] = 1.0
                g[_GSY, 1] = phd
                g[_GSY, 3] = -v
                g[_GSY, 4] = 1.0
                g[_GSY, 6] = -dz
                g[_GSZ, 0] = -phd
                g[_GSZ, 5] = 1.0
                g[_GSZ, 6] = dy
                iv = 1.0 / veff
                xix = sx * iv
                xiy = (cb * sy + sb * sz) * iv
                xis = (psd * cb - s * v / r0 * sind) * iv
                # Kalker linear coefficients (eq. 18-21) of the zone, f ~ N^(2/3), N, N^(4/3)
                a11, a11p = _zone_value(prm, Z_A11, zl, zr, tb, dtb)
                a22, a22p = _zone_value(prm, Z_A22, zl, zr, tb, dtb)
                a23, a23p = _zone_value(prm, Z_A23, zl, zr, tb, dtb)
                a33, a33p = _zone_value(prm, Z_A33, zl, zr, tb, dtb)
                l11 = a11p / a11
                l22 = a22p / a22
                l23 = a23p / a23
                l33 = a33p / a33
                # N^(1/3): inside a zone k^(1/3) dn^(1/2) (Hertz, N = k dn^(3/2)); in a blend band k is blended
                n13 = prm[P_ZONE + N_ZONE_PRM * zl + Z_K13] * sq if zl == zr else np.cbrt(nn)
                n23 = n13 * n13
                f11 = a11 * n23
                f22 = a22 * n23
                f23 = a23 * nn
                f33 = a33 * n23 * n23
                fx = -f11 * xix
                fy = -f22 * xiy - f23 * xis
                mz = f23 * xiy - f33 * xis
                ff = math.sqrt(fx * fx + fy * fy)
                inn = 1.0 / nn
                iff = 1.0 / ff if ff > 0.0 else 0.0
                wxy = (-sb * sy + cb * sz) * iv
                wxs = -psd * sb * iv
                wxd = -s * v / r0 * cosd * iv
                # pass 1: gradients of the creepages (eq. 17), of the linear forces (eq. 16) and of F
                for a in range(N_JAC_COLS):
                    gxx = g[_GSX, a] * iv
                    gxy = (cb * g[_GSY, a] + sb * g[_GSZ, a]) * iv + wxy * g[_GB, a]
                    gxs = wxs * g[_GB, a] + wxd * g[_GDL, a]
                    if a == 7:
                        gxs += cb * iv
                    gn = g[_GN, a] * inn
                    gu = uq[a] if a < 4 else 0.0
                    gfx = -f11 * ((2.0 / 3.0 * gn + l11 * gu) * xix + gxx)
                    gfy = (-f22 * ((2.0 / 3.0 * gn + l22 * gu) * xiy + gxy)
                           - f23 * ((gn + l23 * gu) * xis + gxs))
                    g[_GFX, a] = gfx
                    g[_GFY, a] = gfy
                    if full:
                        g[_GMZ, a] = (f23 * ((gn + l23 * gu) * xiy + gxy)
                                      - f33 * ((4.0 / 3.0 * gn + l33 * gu) * xis + gxs))
                    g[_GF, a] = (fx * gfx + fy * gfy) * iff
                # Shen-Hedrick-Elkins (eq. 22-25): eps(x), x = F / (mu N); d eps = ce_f dF + ce_n dN
                mun = mu * nn
                if ff < 3.0 * mun:
                    x = ff / mun
                    eps = 1.0 - x / 3.0 + x * x / 27.0
                    deps = -1.0 / 3.0 + 2.0 * x / 27.0
                    ce_f = deps / mun
                    ce_n = -deps * x * inn
                else:
                    # eps = mu N / F, written so that a vanishing load cannot overflow
                    eps = mun * iff
                    ce_f = -eps * iff
                    ce_n = eps * inn
                fxp = eps * fx
                fyp = eps * fy
                mzp = eps * mz
                # global creep force on the wheel and its generalised forces
                cx = fxp
                cy = fyp * cb
                cz_ = fyp * sb
                qc2 = -dz * cy + dy * cz_
                qc3 = -dy * cx + mzp * cb
                # pass 2: saturated forces, their global components and generalised forces
                for a in range(N_JAC_COLS):
                    ge = ce_f * g[_GF, a] + ce_n * g[_GN, a]
                    gfy = eps * g[_GFY, a] + fy * ge
                    gcy = gfy * cb - fyp * sb * g[_GB, a]
                    gcz = gfy * sb + fyp * cb * g[_GB, a]
                    jac_wheel[i, 1, a] += gcy
                    jac_wheel[i, 2, a] += gcz
                    if full:
                        gfx = eps * g[_GFX, a] + fx * ge
                        gmz = eps * g[_GMZ, a] + mz * ge
                        gmp = gmz * cb - mzp * sb * g[_GB, a]
                        jac_wheel[i, 0, a] += gfx
                        jac_wheel[i, 3, a] += -dz * gcy + dy * gcz
                        jac_wheel[i, 4, a] += -dy * gfx + gmp
                if full:
                    # the lever arms dy, dz depend on y, z
                    jac_wheel[i, 3, 1] += cy
                    jac_wheel[i, 3, 0] -= cz_
                    jac_wheel[i, 4, 0] += cx

            fy_tot = qn0 + cy
            fz_tot = qn1 + cz_
            wheel_gen[i, 0] = cx
            wheel_gen[i, 1] = fy_tot
            wheel_gen[i, 2] = fz_tot
            wheel_gen[i, 3] = qn2 + qc2
            wheel_gen[i, 4] = qn3 + qc3
            rail_force[i, 0] = -cx
            rail_force[i, 1] = -fy_tot
            rail_force[i, 2] = -fz_tot
            for c5 in range(5):
                ws_force[k, c5] += wheel_gen[i, c5]
            if full:
                for a in range(5):
                    for b in range(N_JAC_COLS):
                        jac_ws[k, a, b] += jac_wheel[i, a, b]

            lw = d_rw if d_rw > 0.0 else 0.0
            wheel_out[i, W_N] = nn
            wheel_out[i, W_FX] = fxp
            wheel_out[i, W_FY] = fyp
            wheel_out[i, W_MZ] = mzp
            wheel_out[i, W_Q] = -s * fy_tot
            wheel_out[i, W_P] = fz_tot
            wheel_out[i, W_DZ] = dZ
            wheel_out[i, W_DRW] = d_rw
            wheel_out[i, W_LWRRD] = lw
            wheel_out[i, W_ANGLE] = delta
            wheel_out[i, W_PV] = nn * cz
            wheel_out[i, W_DN] = dn
            state[i] = state_code(lw, d_rw, lclimb, thr, nn > 0.0, crest)


def contact_forces(q, qd, rail_disp, rail_vel, irr, irr_rate, speed, profile_or_prm, *,
                   lwrrd_threshold_m: float = 0.020) -> ContactOutputs:
    """Convenience wrapper: allocate, evaluate and return the outputs (not for the hot loop).

    q, qd : (n_ws, 4) or (n_ws, 5) (module docstring)."""
    prm = (pack_parameters(profile_or_prm, lwrrd_threshold_m=lwrrd_threshold_m)
           if isinstance(profile_or_prm, ContactProfile) else np.asarray(profile_or_prm, float))
    q = np.atleast_2d(np.ascontiguousarray(q, dtype=float))
    qd = np.atleast_2d(np.ascontiguousarray(qd, dtype=float))
    out = allocate_outputs(q.shape[0])
    f = lambda a: np.ascontiguousarray(a, dtype=float).reshape(-1, 2)  # noqa: E731
    evaluate_contact(WheelKinematics(q, qd, f(rail_disp), f(rail_vel), f(irr), f(irr_rate)), float(speed), prm, out)
    return out


@implements(Params, runtime=False)
@nb.njit(cache=True, _nrt=False)
def evaluate(params, kin, speed, out):
    """The plug-in entry (interface docstring)."""
    evaluate_contact_into(kin, speed, params.prm, out, params.work)


def scenario_contact_parameters(scenario) -> tuple[ContactProfile, np.ndarray]:
    """The contact profile and kernel parameter vector of a scenario (``contact.*``, ``indices.*``, its cars).

    The kernel takes one parameter vector for all wheels, so every car of the train must share the wheel
    radius and the half contact distance (true of the ICE-3 library cars); otherwise this raises ValueError.
    """
    from tbcstudy.core import params

    cars = [params.get(name, kind="vehicle") for name in (getattr(scenario.train, "vehicles", None) or ())]
    geom = {(e["wheel_radius_m"], e["half_contact_distance_b0_m"]) for e in cars}
    if len(geom) > 1:
        raise ValueError(f"train.vehicles = {list(scenario.train.vehicles)}: the contact kernel needs one wheel "
                         f"radius and half contact distance for the whole train, got {sorted(geom)}")
    radius, b0 = geom.pop() if geom else (0.46, 0.7465)
    profile = ContactProfile.from_library(scenario.contact.wheel_profile, wheel_radius_m=radius,
                                          half_contact_distance_b0_m=b0, friction=scenario.contact.friction)
    return profile, pack_parameters(profile, lwrrd_threshold_m=scenario.indices.lwrrd_threshold_m)
