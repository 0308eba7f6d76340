"""Ground motion: Clough-Penzien earthquakes (seed Sec. 2.7, eq. 30-33), recorded motions, a shaking-rig sine.

Clough-Penzien (``earthquake.model = "clough_penzien"``)
-------------------------------------------------------
1. Spectrum, one-sided in omega (rad/s) -- the same convention as the track (:mod:`.spectral`)::

       S(w) = S0 (wg^4 + 4 zg^2 wg^2 w^2) / ((wg^2 - w^2)^2 + 4 zg^2 wg^2 w^2)
                 * w^4 / ((wf^2 - w^2)^2 + 4 zf^2 wf^2 w^2)

   with the site's (wg, zg) from the library (``site_I`` .. ``site_IV``), ``zf = zg`` and
   ``wf = earthquake.omega_f_ratio * wg`` (seed: 0.1-0.2). S vanishes like w^4 at w -> 0. The horizontal
   components use ``S0y``, the vertical one ``S0z = 0.218 S0y``; S0y = 1 m^2/s^3 before scaling (the level is
   set by the PGA scaling in step 4, which is why the effective S0 of each component is reported).
2. A stationary sample per component by the spectral representation method, lines up to
   ``cutoff_frequency_hz`` (library, 30 Hz), with independent phases per component: the phase streams are
   spawned from ``SeedSequence(earthquake.seed, spawn_key=(DOMAIN,))`` in the order of ``COMPONENTS``.
3. Times the envelope ``D(tau)`` (eq. 33), ``tau`` measured from the earthquake start, normalised **exactly**:
   ``D = (e^{-0.4 tau} - e^{-0.5 tau}) / (e^{-0.4 tau*} - e^{-0.5 tau*})``, ``tau* = ln(1.25)/0.1``, so the
   peak is 1.0 exactly (the seed's 12.21 is this normaliser, 12.20703125, rounded; it would peak at 1.0002).
4. Order of the corrections (it matters): a) baseline correction of the enveloped acceleration, b) scaling.
   a) ``a_c = a - sum_k c_k D(tau) (tau/T)^k`` (k = 0..3): the c_k minimise the integral of the displacement
   squared subject to zero velocity and zero displacement at the record's end ``T = earthquake.duration_s``;
   the correction terms vanish at tau = 0 (D(0) = 0), so the motion still starts from rest, and the record
   ends at rest where it began, with no drift. b) Each component is then multiplied by
   ``pga / max|a_c|`` so its peak |a| is the target ``pga_g * 9.80665`` to rounding: scaling is linear, so it
   keeps a) intact. Velocity and displacement are the trapezoidal integrals of the final acceleration.
5. The record (on its own axis, tau = 0 .. T) is then laid onto the run's time axis: zero before
   ``earthquake.start`` and after ``start + T`` (where the motion is back at rest). The record grid is aligned
   with the run's samples, so no interpolation is involved and the run sees the record's exact values; the
   PGA is that of the whole record (a run shorter than the strong motion may not contain the peak).

Records (``"record"``): a PEER .AT2 or a two-column CSV per component (:mod:`.records`), resampled linearly
to the run's dt, baseline-corrected the same way (polynomial terms (tau/T)^(k+1), which vanish at tau = 0),
then scaled to the requested PGA (a component with pga 0 or without file is zero).

Sine (``"sine"``, a shaking rig): ``d = A sin(w tau)``, ``v = A w cos(w tau)``, ``a = -w^2 A sin(w tau)`` in
``sine_direction`` from the start on, no envelope; zero before the start.

Components are ordered ``COMPONENTS = ("longitudinal", "lateral", "vertical")`` along x (forward), y (left)
and z (up).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy import integrate

from tbcstudy.core.constants import COMPONENTS, DIRECTIONS, G_M_PER_S2
from tbcstudy.core.excitation import records as _records
from tbcstudy.core.excitation import spectral

DOMAIN = 0xEA7  # seed-sequence tag of the earthquake (the irregularity uses another)


@dataclass(frozen=True)
class Site:
    """A site class's Clough-Penzien ground filter (library entries ``site_I`` .. ``site_IV``)."""

    site_class: str
    omega_g_rad_per_s: float
    zeta_g: float

    def __post_init__(self):
        for f in ("omega_g_rad_per_s", "zeta_g"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"Site.{f} = {v!r}: allowed > 0")


@dataclass(frozen=True)
class CloughPenzienEnvelope:
    """The envelope and synthesis constants of the Clough-Penzien model (library ``clough_penzien_envelope``).

    decay_a_1_per_s, decay_b_1_per_s : eq. 33's exponents; S0z_over_S0y : vertical to horizontal intensity;
    cutoff_frequency_hz : the highest line; baseline_basis_functions : terms of the baseline correction;
    omega_f_ratio_min/max : the seed's range of omega_f / omega_g.
    """

    decay_a_1_per_s: float
    decay_b_1_per_s: float
    S0z_over_S0y: float
    cutoff_frequency_hz: float
    baseline_basis_functions: int
    omega_f_ratio_min: float
    omega_f_ratio_max: float

    def __post_init__(self):
        if not (0.0 < self.decay_a_1_per_s < self.decay_b_1_per_s):
            raise ValueError(f"CloughPenzienEnvelope.decay_a_1_per_s = {self.decay_a_1_per_s!r}, decay_b_1_per_s = "
                             f"{self.decay_b_1_per_s!r}: allowed 0 < a < b")
        for f in ("S0z_over_S0y", "cutoff_frequency_hz", "omega_f_ratio_min", "omega_f_ratio_max"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"CloughPenzienEnvelope.{f} = {v!r}: allowed > 0")
        if int(self.baseline_basis_functions) < 1:
            raise ValueError(f"CloughPenzienEnvelope.baseline_basis_functions = {self.baseline_basis_functions!r}: "
                             "allowed >= 1")


# --------------------------------------------------------------------------------------------------------------
# Envelope and spectrum


def envelope_peak_time(a: float = 0.4, b: float = 0.5) -> float:
    """Time of the maximum of e^{-a t} - e^{-b t} (s): ln(b/a)/(b-a); 2.2314 s for the seed's 0.4, 0.5.

    b - a is rounded to 15 significant digits first, so the seed's 0.5 - 0.4 is exactly 0.1 and the peak time
    is bit-identical to ln(1.25)/0.1.
    """
    return math.log(b / a) / float(f"{b - a:.15g}")


def envelope(tau, a: float = 0.4, b: float = 0.5, coefficient: float | None = None) -> np.ndarray:
    """D(tau) = c (e^{-a tau} - e^{-b tau}) for tau >= 0, 0 before; tau in s from the earthquake start.

    coefficient None (default) uses the exact normaliser c = 1/(e^{-a t*} - e^{-b t*}) written as a division,
    so D(t*) is exactly 1.0; pass 12.21 for the seed's rounded form.
    """
    tau = np.asarray(tau, dtype=float)
    raw = np.exp(-a * tau) - np.exp(-b * tau)
    if coefficient is None:
        tp = envelope_peak_time(a, b)
        d = raw / (math.exp(-a * tp) - math.exp(-b * tp))
    else:
        d = coefficient * raw
    return np.where(tau >= 0.0, d, 0.0)


def clough_penzien_psd(omega, *, S0: float, omega_g: float, zeta_g: float, omega_f: float,
                       zeta_f: float) -> np.ndarray:
    """Seed eq. 30-31, one-sided in omega (rad/s): S(omega) in m^2/s^3 for S0 in m^2/s^3."""
    w2 = np.asarray(omega, dtype=float) ** 2
    kt = (omega_g ** 4 + 4.0 * zeta_g ** 2 * omega_g ** 2 * w2) / ((omega_g ** 2 - w2) ** 2
                                                                   + 4.0 * zeta_g ** 2 * omega_g ** 2 * w2)
    hp = w2 ** 2 / ((w2 - omega_f ** 2) ** 2 + 4.0 * zeta_f ** 2 * omega_f ** 2 * w2)
    return S0 * kt * hp


@dataclass(frozen=True)
class CloughPenzien:
    """One component's Clough-Penzien spectrum (seed eq. 30-31)."""

    omega_g_rad_per_s: float
    zeta_g: float
    omega_f_rad_per_s: float
    zeta_f: float
    S0_m2_per_s3: float = 1.0

    def __post_init__(self):
        for f in ("omega_g_rad_per_s", "zeta_g", "omega_f_rad_per_s", "zeta_f"):
            v = getattr(self, f)
            if not (np.isfinite(v) and v > 0.0):
                raise ValueError(f"CloughPenzien.{f} = {v!r}: allowed > 0")
        if not (np.isfinite(self.S0_m2_per_s3) and self.S0_m2_per_s3 >= 0.0):
            raise ValueError(f"CloughPenzien.S0_m2_per_s3 = {self.S0_m2_per_s3!r}: allowed >= 0")

    @classmethod
    def for_site(cls, site: Site, omega_f_ratio: float = 0.1, S0_m2_per_s3: float = 1.0) -> CloughPenzien:
        """The spectrum of ``site``; omega_f = ratio * omega_g, zeta_f = zeta_g (seed Sec. 2.7)."""
        wg, zg = site.omega_g_rad_per_s, site.zeta_g
        return cls(wg, zg, omega_f_ratio * wg, zg, S0_m2_per_s3)

    def psd(self, omega) -> np.ndarray:
        return clough_penzien_psd(omega, S0=self.S0_m2_per_s3, omega_g=self.omega_g_rad_per_s,
                                  zeta_g=self.zeta_g, omega_f=self.omega_f_rad_per_s, zeta_f=self.zeta_f)

    def band_variance(self, band_rad_per_s: tuple[float, float]) -> float:
        val, _ = integrate.quad(self.psd, *band_rad_per_s, limit=400, epsabs=0.0, epsrel=1e-10)
        return float(val)


def stationary_samples(model: CloughPenzien, n: int, dt_s: float, rng: np.random.Generator, *,
                       cutoff_rad_per_s: float, offset_s: float = 0.0, n_samples: int | None = None,
                       n_period: int | None = None) -> np.ndarray:
    """Zero-mean stationary samples of ``model`` at ``offset_s + j dt_s``, j < n: shape (n,) or (n_samples, n).

    Lines ``k dw`` on the FFT grid of ``n_period`` samples (default: the smallest fast length >= n) up to
    ``cutoff_rad_per_s`` (at most the Nyquist frequency), each with the exact power of S over its bin. The
    realisation is a function of (rng, dt_s, n_period); ``offset_s`` reads the same one at shifted times.
    """
    n_period = spectral.n_period_for(n, dt_s) if n_period is None else int(n_period)
    d_omega = 2.0 * np.pi / (n_period * dt_s)
    top = min(cutoff_rad_per_s, (n_period // 2 - 0.5) * d_omega)
    powers = spectral.line_powers(model.psd, (0.0, top), d_omega, n_period // 2)
    phases = spectral.random_phases(rng, n_period // 2, n_samples)
    return spectral.synthesize(powers, phases, n_period, n, dt_s, offset=offset_s)


# --------------------------------------------------------------------------------------------------------------
# Integration, baseline correction, scaling


def integrate_motion(a: np.ndarray, dt_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Velocity and displacement from acceleration (axis 0 is time) by the trapezoidal rule, at rest at t[0]."""
    v = integrate.cumulative_trapezoid(a, dx=dt_s, axis=0, initial=0.0)
    d = integrate.cumulative_trapezoid(v, dx=dt_s, axis=0, initial=0.0)
    return v, d


def baseline_correct(a: np.ndarray, dt_s: float, *, weight: np.ndarray | None = None, n_basis: int = 4,
                     first_power: int = 0) -> np.ndarray:
    """Remove drift: ``a - sum_k c_k w(tau) (tau/T)^(k + first_power)``, k < n_basis.

    The c_k minimise the sum of squared displacement over the record subject to zero velocity and zero
    displacement at its end (a KKT system, n_basis + 2 unknowns). a : shape (n,) or (n, m), m/s^2; weight :
    shape (n,) (e.g. the envelope, which makes the correction vanish where the motion is quiet). The basis and
    its KKT matrix are the same for every column and are made once.
    """
    a = np.asarray(a, dtype=float)
    columns = a[:, None] if a.ndim == 1 else a
    n = columns.shape[0]
    out = columns.copy()
    if n < n_basis + 2:
        return out[:, 0] if a.ndim == 1 else out
    s = np.arange(n) / (n - 1)
    basis = s[:, None] ** (np.arange(n_basis) + first_power)
    if weight is not None:
        basis = basis * np.asarray(weight, dtype=float)[:, None]
    vb, db = integrate_motion(basis, dt_s)
    scale = np.linalg.norm(db, axis=0)
    scale[scale == 0.0] = 1.0
    basis, vb, db = basis / scale, vb / scale, db / scale
    cons = np.stack([vb[-1], db[-1]])
    cons_scale = np.linalg.norm(cons, axis=1, keepdims=True)
    cons_scale[cons_scale == 0.0] = 1.0
    k = n_basis
    m = np.zeros((k + 2, k + 2))
    m[:k, :k] = db.T @ db
    m[:k, k:] = (cons / cons_scale).T
    m[k:, :k] = cons / cons_scale
    for j in range(columns.shape[1]):
        aj = columns[:, j]
        if not np.any(aj):
            continue
        v, d = integrate_motion(aj, dt_s)
        rhs = np.concatenate([db.T @ d, np.array([v[-1], d[-1]]) / cons_scale[:, 0]])
        coef = np.linalg.lstsq(m, rhs, rcond=None)[0][:k]
        out[:, j] = aj - basis @ coef
    return out[:, 0] if a.ndim == 1 else out


def scale_to_peak(a: np.ndarray, peak: float) -> tuple[np.ndarray, float]:
    """``a * peak / max|a|`` and the factor; a zero record (or peak 0) gives zeros and factor 0."""
    m = float(np.max(np.abs(a))) if a.size else 0.0
    if peak == 0.0 or m == 0.0:
        return np.zeros_like(a), 0.0
    f = peak / m
    return a * f, f


# --------------------------------------------------------------------------------------------------------------
# Motions


@dataclass(frozen=True)
class GroundMotion:
    """Ground motion on a time axis: arrays of shape (n_t, 3), components in the order of COMPONENTS.

    t_s : (n_t,) s; acceleration m/s^2, velocity m/s, displacement m; start_s : earthquake start on this axis;
    pga_m_per_s2 : (3,) target peak |a| of the whole record; scale : (3,) factor applied in the PGA scaling;
    spectral_intensity_m2_per_s3 : (3,) effective S0 of each component after scaling (Clough-Penzien only).
    """

    t_s: np.ndarray
    acceleration: np.ndarray
    velocity: np.ndarray
    displacement: np.ndarray
    model: str = "none"
    start_s: float = 0.0
    pga_m_per_s2: np.ndarray | None = None
    scale: np.ndarray | None = None
    spectral_intensity_m2_per_s3: np.ndarray | None = None
    record_duration_s: float = 0.0

    def __post_init__(self):
        n = self.t_s.shape[0]
        for f in ("acceleration", "velocity", "displacement"):
            if getattr(self, f).shape != (n, 3):
                raise ValueError(f"GroundMotion.{f} must have shape ({n}, 3), got {getattr(self, f).shape}")

    def component(self, name: str) -> int:
        return COMPONENTS.index(name)


def _record_grid(t: np.ndarray, start_s: float) -> tuple[float, float, int]:
    """(dt, tau0, k): record sample j sits at run sample i = j - k, tau_j = tau0 + j dt, 0 <= tau0 < dt."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError("the time axis must be 1-D with at least 2 samples")
    dt = float(t[1] - t[0])
    if not dt > 0.0 or not np.allclose(np.diff(t), dt, rtol=1e-9, atol=1e-12):
        raise ValueError("the time axis must be uniform and increasing (t = t0 + i dt)")
    lag = (float(t[0]) - start_s) / dt
    k = math.floor(lag + 1e-9)
    tau0 = max(0.0, (float(t[0]) - start_s) - k * dt)
    if tau0 < 1e-9 * dt:
        tau0 = 0.0
    return dt, tau0, k


def _place(record: GroundMotion, t: np.ndarray, k: int, start_s: float) -> GroundMotion:
    """Lay a record (record sample j -> run sample j - k) onto the run axis t; zero outside the record."""
    n_t = t.shape[0]
    out = [np.zeros((n_t, 3)) for _ in range(3)]
    lo, hi = max(0, -k), min(n_t, record.t_s.shape[0] - k)
    if hi > lo:
        for o, src in zip(out, (record.acceleration, record.velocity, record.displacement), strict=True):
            o[lo:hi] = src[lo + k:hi + k]
    return GroundMotion(np.asarray(t, dtype=float), out[0], out[1], out[2], record.model, float(start_s),
                        record.pga_m_per_s2, record.scale, record.spectral_intensity_m2_per_s3,
                        record.record_duration_s)


def no_motion(t) -> GroundMotion:
    t = np.asarray(t, dtype=float)
    z = np.zeros((t.shape[0], 3))
    return GroundMotion(t, z, z.copy(), z.copy(), "none", 0.0, np.zeros(3), np.zeros(3))


def clough_penzien_record(*, omega_g: float, zeta_g: float, omega_f_ratio: float, pga_m_per_s2, dt_s: float,
                          duration_s: float, seed: int | np.random.SeedSequence, constants: CloughPenzienEnvelope,
                          tau0_s: float = 0.0, cutoff_hz: float | None = None, baseline: bool = True,
                          envelope_a: float | None = None, envelope_b: float | None = None) -> GroundMotion:
    """A Clough-Penzien record on its own axis ``tau_j = tau0_s + j dt_s <= duration_s`` (steps 1-4 above).

    pga_m_per_s2 : (3,) target peaks (longitudinal, lateral, vertical); constants : the model's envelope
    (``cutoff_hz``, ``envelope_a``, ``envelope_b`` override its cut-off and decays). Returns a GroundMotion with
    ``t_s = tau`` and ``start_s = 0``.
    """
    a_env = constants.decay_a_1_per_s if envelope_a is None else envelope_a
    b_env = constants.decay_b_1_per_s if envelope_b is None else envelope_b
    cutoff = 2.0 * np.pi * (constants.cutoff_frequency_hz if cutoff_hz is None else cutoff_hz)
    pga = np.asarray(pga_m_per_s2, dtype=float).reshape(3)
    if np.any(pga < 0.0) or not np.all(np.isfinite(pga)):
        raise ValueError(f"pga_m_per_s2 = {pga.tolist()}: allowed finite values >= 0")
    if not (dt_s > 0.0 and duration_s > tau0_s):
        raise ValueError(f"dt_s = {dt_s!r}, duration_s = {duration_s!r}: need dt_s > 0 and duration_s > tau0_s")
    n = int(math.floor((duration_s - tau0_s) / dt_s + 1e-9)) + 1
    # the FFT period depends on the record length and dt only, not on tau0: a start between two samples
    # reads the same realisation at shifted times
    n_period = spectral.n_period_for(int(math.floor(duration_s / dt_s + 1e-9)) + 1, dt_s)
    tau = tau0_s + dt_s * np.arange(n)
    horizontal = CloughPenzien(omega_g, zeta_g, omega_f_ratio * omega_g, zeta_g, 1.0)
    vertical = CloughPenzien(omega_g, zeta_g, omega_f_ratio * omega_g, zeta_g, constants.S0z_over_S0y)
    env = envelope(tau, a_env, b_env)
    children = spectral.seed_sequence(seed, DOMAIN).spawn(3)
    acc = np.empty((n, 3))
    for j, (model, child) in enumerate(zip((horizontal, horizontal, vertical), children, strict=True)):
        x = stationary_samples(model, n, dt_s, np.random.default_rng(child), cutoff_rad_per_s=cutoff,
                               offset_s=tau0_s, n_period=n_period)
        acc[:, j] = env * x
    if baseline:
        acc = baseline_correct(acc, dt_s, weight=env, n_basis=int(constants.baseline_basis_functions))
    factors = np.empty(3)
    for j in range(3):
        acc[:, j], factors[j] = scale_to_peak(acc[:, j], pga[j])
    vel, disp = integrate_motion(acc, dt_s)
    s0 = factors ** 2 * np.array([1.0, 1.0, constants.S0z_over_S0y])
    return GroundMotion(tau, acc, vel, disp, "clough_penzien", 0.0, pga, factors, s0, float(duration_s))


def clough_penzien_motion(t, *, omega_g: float, zeta_g: float, omega_f_ratio: float, pga_g, start_s: float,
                          seed: int | np.random.SeedSequence, constants: CloughPenzienEnvelope,
                          duration_s: float = 20.0, cutoff_hz: float | None = None,
                          baseline: bool = True) -> GroundMotion:
    """Clough-Penzien ground motion on the run's uniform time axis t (s); zero before ``start_s``.

    pga_g : (3,) target peaks in g (longitudinal, lateral, vertical); duration_s : record length (envelope time).
    """
    dt, tau0, k = _record_grid(t, start_s)
    rec = clough_penzien_record(omega_g=omega_g, zeta_g=zeta_g, omega_f_ratio=omega_f_ratio,
                                pga_m_per_s2=np.asarray(pga_g, dtype=float) * G_M_PER_S2, dt_s=dt,
                                duration_s=duration_s, seed=seed, constants=constants, tau0_s=tau0,
                                cutoff_hz=cutoff_hz, baseline=baseline)
    return _place(rec, np.asarray(t, dtype=float), k, start_s)


def record_motion(t, records: Mapping[str, _records.Record], *, pga_g, start_s: float,
                  baseline: bool = True, n_basis: int = 4) -> GroundMotion:
    """Recorded components (component name -> Record) on the run's axis t, each scaled to its pga_g (g).

    Missing components and components with pga 0 are zero. Resampled linearly to the run's dt on a grid aligned
    with the run's samples, baseline-corrected with terms (tau/T)^(k+1), then scaled (so the PGA holds exactly).
    """
    for name in records:
        if name not in COMPONENTS:
            raise ValueError(f"record component {name!r}: allowed {', '.join(COMPONENTS)}")
    pga = np.asarray(pga_g, dtype=float).reshape(3) * G_M_PER_S2
    dt, tau0, k = _record_grid(t, start_s)
    duration = max((r.duration_s for r in records.values()), default=0.0)
    if duration <= tau0:
        return _place(no_motion(np.array([0.0, dt])), np.asarray(t, dtype=float), k, start_s)
    n = int(math.floor((duration - tau0) / dt + 1e-9)) + 1
    tau = tau0 + dt * np.arange(n)
    acc = np.zeros((n, 3))
    for j, name in enumerate(COMPONENTS):
        if name in records and pga[j] > 0.0:
            acc[:, j] = _records.resample(records[name], tau)
    if baseline:
        acc = baseline_correct(acc, dt, n_basis=n_basis, first_power=1)
    factors = np.zeros(3)
    for j in range(3):
        acc[:, j], factors[j] = scale_to_peak(acc[:, j], pga[j])
    vel, disp = integrate_motion(acc, dt)
    rec = GroundMotion(tau, acc, vel, disp, "record", 0.0, pga, factors, None, float(duration))
    return _place(rec, np.asarray(t, dtype=float), k, start_s)


def sine_motion(t, *, frequency_hz: float, amplitude_m: float, direction: str, start_s: float) -> GroundMotion:
    """A shaking-rig sine from start_s on: d = A sin(w tau), v = A w cos(w tau), a = -w^2 A sin(w tau)."""
    if direction not in COMPONENTS:
        raise ValueError(f"sine direction {direction!r}: allowed lateral, vertical (or longitudinal)")
    if not (frequency_hz > 0.0 and amplitude_m >= 0.0):
        raise ValueError(f"frequency_hz = {frequency_hz!r} must be > 0 and amplitude_m = {amplitude_m!r} >= 0")
    t = np.asarray(t, dtype=float)
    tau = t - start_s
    on = tau >= 0.0
    w = 2.0 * np.pi * frequency_hz
    j = COMPONENTS.index(direction)
    acc, vel, disp = (np.zeros((t.shape[0], 3)) for _ in range(3))
    disp[on, j] = amplitude_m * np.sin(w * tau[on])
    vel[on, j] = amplitude_m * w * np.cos(w * tau[on])
    acc[on, j] = -(w ** 2) * amplitude_m * np.sin(w * tau[on])
    pga = np.zeros(3)
    pga[j] = w ** 2 * amplitude_m
    return GroundMotion(t, acc, vel, disp, "sine", float(start_s), pga, np.ones(3))


# --------------------------------------------------------------------------------------------------------------
# The excitation family: one frozen object per model, validated at construction, each giving its ground motion
# on a run's time axis (``motion(t)``). ``EXCITATIONS`` is the one list of the model names.


def _pga3(pga_g) -> tuple[float, float, float]:
    out = tuple(float(v) for v in pga_g)
    if len(out) != 3 or not all(math.isfinite(v) and v >= 0.0 for v in out):
        raise ValueError(f"pga_g = {pga_g!r}: allowed three finite peaks >= 0 (g), {', '.join(COMPONENTS)}")
    return out


@dataclass(frozen=True)
class NoExcitation:
    """No ground motion (``earthquake.model = "none"``)."""

    name: ClassVar[str] = "none"

    def motion(self, t) -> GroundMotion:
        return no_motion(t)


@dataclass(frozen=True)
class SineExcitation:
    """A shaking rig (``"sine"``): d = A sin(2 pi f tau) in ``direction`` from ``start_s`` on."""

    frequency_hz: float
    amplitude_m: float
    direction: str
    start_s: float = 0.0

    name: ClassVar[str] = "sine"

    def __post_init__(self):
        if not (math.isfinite(self.frequency_hz) and self.frequency_hz > 0.0):
            raise ValueError(f"SineExcitation.frequency_hz = {self.frequency_hz!r}: allowed > 0")
        if not (math.isfinite(self.amplitude_m) and self.amplitude_m >= 0.0):
            raise ValueError(f"SineExcitation.amplitude_m = {self.amplitude_m!r}: allowed >= 0")
        if self.direction not in DIRECTIONS:
            raise ValueError(f"SineExcitation.direction = {self.direction!r}: allowed: {', '.join(DIRECTIONS)}")

    def motion(self, t) -> GroundMotion:
        return sine_motion(t, frequency_hz=self.frequency_hz, amplitude_m=self.amplitude_m,
                           direction=self.direction, start_s=self.start_s)


@dataclass(frozen=True)
class RecordExcitation:
    """Recorded components (``"record"``, component name -> :class:`~.records.Record` in m/s^2, read when the
    model is built), each scaled to its ``pga_g`` and laid onto the run's axis from ``start_s`` on."""

    records: Mapping[str, _records.Record]
    pga_g: tuple[float, float, float]
    start_s: float = 0.0
    n_basis: int = 4

    name: ClassVar[str] = "record"

    def __post_init__(self):
        object.__setattr__(self, "pga_g", _pga3(self.pga_g))
        if not self.records:
            raise ValueError("RecordExcitation.records = {}: allowed: at least one component")
        for comp in self.records:
            if comp not in COMPONENTS:
                raise ValueError(f"RecordExcitation.records: component {comp!r}: allowed {', '.join(COMPONENTS)}")

    def motion(self, t) -> GroundMotion:
        return record_motion(t, self.records, pga_g=self.pga_g, start_s=self.start_s, n_basis=self.n_basis)


@dataclass(frozen=True)
class CloughPenzienExcitation:
    """A synthetic Clough-Penzien earthquake (``"clough_penzien"``, steps 1-5 of the module docstring)."""

    site: Site
    envelope: CloughPenzienEnvelope
    pga_g: tuple[float, float, float]
    seed: int
    omega_f_ratio: float = 0.1
    duration_s: float = 20.0
    start_s: float = 0.0

    name: ClassVar[str] = "clough_penzien"

    def __post_init__(self):
        object.__setattr__(self, "pga_g", _pga3(self.pga_g))
        e = self.envelope
        if not (e.omega_f_ratio_min <= self.omega_f_ratio <= e.omega_f_ratio_max):
            raise ValueError(f"CloughPenzienExcitation.omega_f_ratio = {self.omega_f_ratio!r}: allowed "
                             f"{e.omega_f_ratio_min} to {e.omega_f_ratio_max} (seed Sec. 2.7)")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0.0):
            raise ValueError(f"CloughPenzienExcitation.duration_s = {self.duration_s!r}: allowed > 0")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise ValueError(f"CloughPenzienExcitation.seed = {self.seed!r}: allowed an integer >= 0")

    def motion(self, t) -> GroundMotion:
        return clough_penzien_motion(t, omega_g=self.site.omega_g_rad_per_s, zeta_g=self.site.zeta_g,
                                     omega_f_ratio=self.omega_f_ratio, pga_g=self.pga_g, start_s=self.start_s,
                                     seed=self.seed, constants=self.envelope, duration_s=float(self.duration_s))


EXCITATIONS = {cls.name: cls for cls in (CloughPenzienExcitation, NoExcitation, RecordExcitation, SineExcitation)}
EXCITATION_MODELS = tuple(EXCITATIONS)       # the one list of ``earthquake.model`` names
Excitation = CloughPenzienExcitation | NoExcitation | RecordExcitation | SineExcitation


def read_records(files: Mapping[str, str], unit: str) -> dict[str, _records.Record]:
    """Record files (component -> path) read and converted to m/s^2 (``RecordError`` names the file)."""
    return {comp: _records.read_record(path, unit) for comp, path in files.items()}


def ground_motion_for(excitation: Excitation, t) -> GroundMotion:
    """The ground motion of ``excitation`` (one of ``EXCITATIONS``) on the run's time axis ``t`` (s)."""
    return excitation.motion(np.asarray(t, dtype=float))
