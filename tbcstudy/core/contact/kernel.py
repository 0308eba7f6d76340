"""The compiled all-wheels contact evaluation the coupled solver calls every Newton iteration.

Call ``evaluate_contact`` (numba, ``nopython``) with preallocated outputs (``allocate_outputs``) and the
parameter vector of ``pack_parameters(profile, lwrrd_threshold_m=...)``::

    evaluate_contact(q, qd, rail_disp, rail_vel, irr, irr_rate, speed, prm,
                     wheel_out, wheel_gen, ws_force, rail_force, state, jac_wheel, jac_ws)

Array layouts (all float64 C-contiguous unless noted; n_ws wheelsets, n_w = 2 n_ws wheels; wheel 2k is the
LEFT wheel (y = +b0) and wheel 2k+1 the RIGHT wheel (y = -b0) of wheelset k):

inputs
    q, qd        (n_ws, 4)  wheelset (y, z, phi, psi) in m, m, rad, rad and their rates (m/s, rad/s);
                            x forward, y left, z up, phi about +x (lifts the left wheel), psi about +z.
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
    jac_wheel    (n_w, 5, 8)  d wheel_gen[:, r] / d (y, z, phi, psi, y', z', phi', psi') of the wheelset, rows r
                            as wheel_gen's columns (Fx, Fy, Fz, M_roll, M_yaw). The wheelset's x DOF does not
                            enter the contact (the rolling speed is the train's V), so it has no column.
    jac_ws       (n_ws, 5, 8) the same for ws_force (sum of the two wheels)

Per-wheel columns of wheel_out: W_N normal force N (N, along the profile normal), W_FX, W_FY creep forces
(N) and W_MZ spin moment (N m) on the wheel in the contact frame after Shen-Hedrick-Elkins saturation,
W_Q lateral force on the rail, positive pushing it outwards (away from the track centre), W_P vertical force
on the rail, positive downwards (so Q/P is the seed's eq. 42), W_DZ compression (m, positive = compression),
W_DRW the LWRRD before clipping, W_LWRRD (eq. 45-47, >= 0), W_ANGLE contact angle delta (rad, >= 0 on both
wheels), W_PV the Hertz force (dZ/G)^(3/2) (N, the component along the wheel-vertical axis).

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

The normal part of the generalised force is -P grad(dZ) (P the Hertz force): exactly the gradient of the
Hertz potential, so its stiffness block is symmetric and detachment/recontact conserves energy. The creep part
is mapped by the virtual power of the sliding velocities of the contact point, so it never generates power.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from tbcstudy.core.contact.creep import ellipse_factors, kalker_coefficients
from tbcstudy.core.contact.geometry import ContactProfile
from tbcstudy.core.contact.states import state_code

# parameter vector layout
(P_R0, P_B0, P_CWR, P_LAM, P_R1, P_R2, P_SD0, P_CD0, P_STH, P_CTH, P_L1, P_L2, P_G, P_MU, P_A11, P_A22,
 P_A23, P_A33, P_VMIN, P_THR) = range(20)
N_PRM = 20

# wheel_out columns
W_N, W_FX, W_FY, W_MZ, W_Q, W_P, W_DZ, W_DRW, W_LWRRD, W_ANGLE, W_PV = range(11)
N_WHEEL_COLS = 11
# Below this normal load (N) creep is left out: creep forces scale as N^(2/3), so the jump is below 1e-8 N, while
# 1/N of a subnormal load overflows and would turn the creep gradients into NaN.
CREEP_MIN_LOAD_N = 1.0e-9


def pack_parameters(profile: ContactProfile, *, lwrrd_threshold_m: float = 0.020) -> np.ndarray:
    """The kernel's parameter vector for ``profile``.

    The contact ellipse's shape depends only on the (constant) profile radii, so a/b, Kalker's C_ij and the
    factor of ab = k N^(2/3) are evaluated here once: f11 = A11 N^(2/3), f22 = A22 N^(2/3), f23 = A23 N,
    f33 = A33 N^(4/3) (eq. 18-21).
    """
    p = profile
    ae, be = ellipse_factors(p.wheel_radius_m, p.wheel_transverse_radius_m, p.rail_transverse_radius_m)
    c11, c22, c23, c33 = kalker_coefficients(float(ae / be))
    k_ab = float(ae * be) * p.wheel_radius_m ** (2.0 / 3.0)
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
    prm[P_A11] = g_shear * k_ab * float(c11)
    prm[P_A22] = g_shear * k_ab * float(c22)
    prm[P_A23] = g_shear * k_ab ** 1.5 * float(c23)
    prm[P_A33] = g_shear * k_ab ** 2 * float(c33)
    prm[P_VMIN] = p.min_creep_speed_m_per_s
    prm[P_THR] = lwrrd_threshold_m
    return prm


class ContactOutputs(NamedTuple):
    wheel_out: np.ndarray
    wheel_gen: np.ndarray
    ws_force: np.ndarray
    rail_force: np.ndarray
    state: np.ndarray
    jac_wheel: np.ndarray
    jac_ws: np.ndarray


def allocate_outputs(n_wheelsets: int) -> ContactOutputs:
    """Preallocated output arrays for ``n_wheelsets`` wheelsets (reuse them every call)."""
    nw = 2 * n_wheelsets
    return ContactOutputs(np.zeros((nw, N_WHEEL_COLS)), np.zeros((nw, 5)), np.zeros((n_wheelsets, 5)),
                          np.zeros((nw, 3)), np.zeros(nw, dtype=np.int8), np.zeros((nw, 5, 8)),
                          np.zeros((n_wheelsets, 5, 8)))


@nb.njit(cache=True, inline="always")
def _profile(u, cwr, lam, r1, r2, sd0, cd0, sth, cth, l1, l2):
    """h, h', h'' of the two-arc profile (geometry.profile_height, scalar)."""
    d = u - cwr
    if d <= 0.0:
        return lam * u, lam, 0.0
    h_end1 = lam * cwr + r1 * (cd0 - cth)
    if d <= l1:
        sa = sd0 + d / r1
        ca = math.sqrt(max(1.0 - sa * sa, 1e-300))
        return lam * cwr + r1 * (cd0 - ca), sa / ca, 1.0 / (r1 * ca * ca * ca)
    if d <= l1 + l2:
        sa = max(sth - (d - l1) / r2, 0.0)
        ca = math.sqrt(max(1.0 - sa * sa, 1e-300))
        return h_end1 + r2 * (ca - cth), sa / ca, -1.0 / (r2 * ca * ca * ca)
    return h_end1 + r2 * (1.0 - cth), 0.0, 0.0


# rows of the per-call gradient work array (each row: d/d(y, z, phi, psi, y', z', phi', psi'))
(_GDL, _GN, _GB, _GSX, _GSY, _GSZ, _GFX, _GFY, _GMZ, _GF, _GUQ, _GZQ, _GH) = range(13)


@nb.njit(cache=True, error_model="numpy", fastmath={"contract", "arcp", "reassoc", "nsz"})
def evaluate_contact(q, qd, rail_disp, rail_vel, irr, irr_rate, speed, prm,
                     wheel_out, wheel_gen, ws_force, rail_force, state, jac_wheel, jac_ws):
    """Contact forces, states and Jacobians of every wheel (layouts in the module docstring)."""
    n_ws = q.shape[0]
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
    gh = prm[P_G]
    mu = prm[P_MU]
    a11 = prm[P_A11]
    a22 = prm[P_A22]
    a23 = prm[P_A23]
    a33 = prm[P_A33]
    thr = prm[P_THR]
    v = speed
    veff = max(abs(v), prm[P_VMIN])
    # one work allocation per call: rows 0-9 gradients, 10 grad u, 11 grad dZ, 12-15 the Hessian of dZ
    # without its h'' term (columns 0-3 only in rows 10-15). Every wheel writes the same entries, so the
    # structural zeros are set once here.
    g = np.zeros((16, 8))
    for k in range(n_ws):
        for c in range(5):
            ws_force[k, c] = 0.0
        for r in range(5):
            for c in range(8):
                jac_ws[k, r, c] = 0.0

    for k in range(n_ws):
        y = q[k, 0]
        z = q[k, 1]
        ph = q[k, 2]
        ps = q[k, 3]
        yd = qd[k, 0]
        zd = qd[k, 1]
        phd = qd[k, 2]
        psd = qd[k, 3]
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
            h, h1, h2 = _profile(u, cwr, lam, r1, r2, sd0, cd0, sth, cth, l1, l2)
            dZ = zeta + r0 + h
            d_rw = u - cwr

            # gradients of eta, zeta, u, dZ with respect to q = (y, z, phi, psi)
            g[_GUQ, 0] = s * c * cp
            g[_GUQ, 1] = s * sn
            g[_GUQ, 2] = -s * (-sn * cp * dy + c * dz)
            g[_GUQ, 3] = s * c * sp * dy
            g[_GZQ, 0] = sn + h1 * g[_GUQ, 0]
            g[_GZQ, 1] = -c + h1 * g[_GUQ, 1]
            g[_GZQ, 2] = -c * dy - sn * dz + h1 * g[_GUQ, 2]
            g[_GZQ, 3] = h1 * g[_GUQ, 3]
            # Hessian of dZ = zeta + r0 + h(u) minus its h'' grad(u) grad(u)^T part: hess(zeta) - s h' hess(eta)
            sh = s * h1
            g[_GH, 2] = c - sh * sn * cp
            g[_GH, 3] = -sh * c * sp
            g[_GH + 1, 2] = sn + sh * c
            g[_GH + 2, 0] = g[_GH, 2]
            g[_GH + 2, 1] = g[_GH + 1, 2]
            g[_GH + 2, 2] = sn * dy - c * dz + sh * (c * cp * dy + sn * dz)
            g[_GH + 2, 3] = -sh * sn * sp * dy
            g[_GH + 3, 0] = g[_GH, 3]
            g[_GH + 3, 2] = g[_GH + 2, 3]
            g[_GH + 3, 3] = sh * c * cp * dy
            uq = g[_GUQ]
            dzq = g[_GZQ]

            # Hertz (eq. 12) and the normal generalised force -P grad(dZ)
            if dZ > 0.0:
                ratio = dZ / gh
                sq = math.sqrt(ratio)
                pv = ratio * sq
                pvp = 1.5 / gh * sq
            else:
                pv = 0.0
                pvp = 0.0
            sec = math.sqrt(1.0 + h1 * h1)
            cosd = 1.0 / sec
            sind = h1 * cosd
            delta = math.atan(h1)
            ddu = h2 / (1.0 + h1 * h1)
            nn = pv * sec
            for a in range(4):
                g[_GDL, a] = ddu * uq[a]
                g[_GN, a] = pvp * sec * dzq[a] + pv * h1 * h2 / sec * uq[a]
            cb = c * cosd - s * sn * sind          # beta = phi + s delta
            sb = sn * cosd + s * c * sind
            for a in range(4):
                g[_GB, a] = s * g[_GDL, a]
            g[_GB, 2] += 1.0

            qn0 = -pv * dzq[0]
            qn1 = -pv * dzq[1]
            qn2 = -pv * dzq[2]
            qn3 = -pv * dzq[3]
            for b in range(8):
                jac_wheel[i, 0, b] = 0.0                  # the knife-edge normal force has no x component
            for a in range(4):
                for b in range(4):
                    jac_wheel[i, a + 1, b] = -pvp * dzq[a] * dzq[b] - pv * (g[_GH + a, b] + h2 * uq[a] * uq[b])
                for b in range(4, 8):
                    jac_wheel[i, a + 1, b] = 0.0

            cx = 0.0
            cy = 0.0
            cz = 0.0
            fxp = 0.0
            fyp = 0.0
            mzp = 0.0
            qc2 = 0.0
            qc3 = 0.0
            if pv > CREEP_MIN_LOAD_N:
                # sliding velocities of the contact point (eq. 17 numerators)
                sx = -v * h / r0 - psd * dy
                sy = yd - phd * dz - v * ps - ydr
                sz = zd + phd * dy - zdr
                for a in range(4):
                    g[_GSX, a] = -v * h1 / r0 * uq[a]
                g[_GSX, 0] += psd
                g[_GSX, 7] = -dy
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
                # Kalker linear coefficients (eq. 18-21), f ~ N^(2/3), N, N^(4/3)
                n13 = np.cbrt(nn)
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
                for a in range(8):
                    gxx = g[_GSX, a] * iv
                    gxy = (cb * g[_GSY, a] + sb * g[_GSZ, a]) * iv + wxy * g[_GB, a]
                    gxs = wxs * g[_GB, a] + wxd * g[_GDL, a]
                    if a == 7:
                        gxs += cb * iv
                    gn = g[_GN, a] * inn
                    gfx = -f11 * (2.0 / 3.0 * gn * xix + gxx)
                    gfy = -f22 * (2.0 / 3.0 * gn * xiy + gxy) - f23 * (gn * xis + gxs)
                    g[_GFX, a] = gfx
                    g[_GFY, a] = gfy
                    g[_GMZ, a] = f23 * (gn * xiy + gxy) - f33 * (4.0 / 3.0 * gn * xis + gxs)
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
                cz = fyp * sb
                qc2 = -dz * cy + dy * cz
                qc3 = -dy * cx + mzp * cb
                # pass 2: saturated forces, their global components and generalised forces
                for a in range(8):
                    ge = ce_f * g[_GF, a] + ce_n * g[_GN, a]
                    gfx = eps * g[_GFX, a] + fx * ge
                    gfy = eps * g[_GFY, a] + fy * ge
                    gmz = eps * g[_GMZ, a] + mz * ge
                    gcy = gfy * cb - fyp * sb * g[_GB, a]
                    gcz = gfy * sb + fyp * cb * g[_GB, a]
                    gmp = gmz * cb - mzp * sb * g[_GB, a]
                    jac_wheel[i, 0, a] += gfx
                    jac_wheel[i, 1, a] += gcy
                    jac_wheel[i, 2, a] += gcz
                    jac_wheel[i, 3, a] += -dz * gcy + dy * gcz
                    jac_wheel[i, 4, a] += -dy * gfx + gmp
                # the lever arms dy, dz depend on y, z
                jac_wheel[i, 3, 1] += cy
                jac_wheel[i, 3, 0] -= cz
                jac_wheel[i, 4, 0] += cx

            fy_tot = qn0 + cy
            fz_tot = qn1 + cz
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
            for a in range(5):
                for b in range(8):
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
            wheel_out[i, W_PV] = pv
            state[i] = state_code(lw, d_rw, l1, thr, pv > 0.0)


def contact_forces(q, qd, rail_disp, rail_vel, irr, irr_rate, speed, profile_or_prm, *,
                   lwrrd_threshold_m: float = 0.020) -> ContactOutputs:
    """Convenience wrapper: allocate, evaluate and return the outputs (not for the hot loop)."""
    prm = (pack_parameters(profile_or_prm, lwrrd_threshold_m=lwrrd_threshold_m)
           if isinstance(profile_or_prm, ContactProfile) else np.asarray(profile_or_prm, float))
    q = np.ascontiguousarray(q, dtype=float).reshape(-1, 4)
    out = allocate_outputs(q.shape[0])
    f = lambda a: np.ascontiguousarray(a, dtype=float).reshape(-1, 2)  # noqa: E731
    evaluate_contact(q, np.ascontiguousarray(qd, dtype=float).reshape(-1, 4), f(rail_disp), f(rail_vel), f(irr),
                     f(irr_rate), float(speed), prm, *out)
    return out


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
