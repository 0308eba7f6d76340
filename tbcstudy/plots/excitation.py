"""Plots of the excitations (seed Figs. 7 and 10): ground-motion histories and Fourier spectra, irregularity
profiles and PSDs. Each function takes data (a Dataset from tbcstudy.data.excitation, or arrays) and an
optional ax, and returns the ax."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from tbcstudy.core.constants import G_M_PER_S2
from tbcstudy.data import schema


def _ax(ax, figsize=(7, 3)):
    if ax is None:
        _, ax = plt.subplots(figsize=figsize)
    return ax


def acceleration_history(ds, component: str, ax=None, *, in_g: bool = True, **line):
    """Ground acceleration of one component against time (``ds`` from ``ground_motion_dataset``)."""
    ax = _ax(ax)
    a = np.asarray(ds["acceleration"].sel(component=component).values, dtype=float)
    scale, unit = (1.0 / G_M_PER_S2, "g") if in_g else (1.0, schema.spec("acceleration").units)
    ax.plot(ds["time"].values, a * scale, lw=0.6, **line)
    ax.set_xlabel(schema.COORDS["time"][1] + " (s)")
    ax.set_ylabel(f"{component} acceleration ({unit})")
    peak = np.abs(a).max() * scale
    ax.set_title(f"{component}: peak {peak:.3g} {unit}", fontsize=9)
    ax.grid(True, lw=0.3)
    return ax


def fourier_spectrum(ds, component: str, ax=None, *, f_max_hz: float = 25.0, in_g: bool = True, **line):
    """Fourier amplitude |A(f)| = |sum a_j e^{-2 pi i f t_j}| dt of one component (g s or m/s)."""
    ax = _ax(ax)
    t = ds["time"].values
    dt = float(t[1] - t[0])
    a = np.asarray(ds["acceleration"].sel(component=component).values, dtype=float)
    scale, unit = (1.0 / G_M_PER_S2, "g s") if in_g else (1.0, "m s-1")
    amp = np.abs(np.fft.rfft(a)) * dt * scale
    f = np.fft.rfftfreq(a.size, dt)
    keep = f <= f_max_hz
    ax.plot(f[keep], amp[keep], lw=0.6, **line)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel(f"Fourier amplitude ({unit})")
    ax.set_xlim(0.0, f_max_hz)
    ax.grid(True, lw=0.3)
    return ax


def displacement_history(ds, component: str, ax=None, **line):
    """Baseline-corrected ground displacement of one component against time."""
    ax = _ax(ax)
    spec = schema.spec("displacement")
    d = ds["displacement"].sel(component=component).values
    ax.plot(ds["time"].values, d, lw=0.8, **line)
    ax.set_xlabel(schema.COORDS["time"][1] + " (s)")
    ax.set_ylabel(f"displacement ({spec.units})")
    ax.set_title(f"{component}, baseline-corrected: max |d| {np.abs(d).max():.3g} {spec.units}", fontsize=9)
    ax.grid(True, lw=0.3)
    return ax


def irregularity_rails(ds, which: str = "vertical", ax=None, *, scale: float = 1e3, unit: str = "mm"):
    """Left and right rail irregularity (``which`` = "vertical" or "lateral") along x."""
    ax = _ax(ax)
    for rail in ds["rail"].values:
        ax.plot(ds["x"].values, ds[which].sel(rail=rail).values * scale, lw=0.6, label=f"{rail} rail")
    ax.set_xlabel(f"{schema.COORDS['x'][1]} (m)")
    ax.set_ylabel(f"{schema.spec(which).long_name} ({unit})")
    ax.legend(fontsize=7)
    ax.grid(True, lw=0.3)
    return ax


def irregularity_psd(omega, estimate, target, ax=None, *, component: str = "vertical_profile",
                     label: str = "synthesized", target_label: str = "target", scale: float = 1e6,
                     unit: str = "mm2/(rad/m)", **line):
    """A synthesized irregularity PSD (e.g. a Welch estimate averaged over seeds) against its target, against
    wavelength 2 pi / Omega on log axes (seed Fig. 7). omega in rad/m; estimate, target one-sided per rad/m."""
    ax = _ax(ax, figsize=(4.5, 3.5))
    omega = np.asarray(omega, dtype=float)
    keep = omega > 0
    wl = 2.0 * np.pi / omega[keep]
    ax.loglog(wl, np.asarray(estimate)[keep] * scale, lw=0.8, label=label, **line)
    ax.loglog(wl, np.asarray(target)[keep] * scale, "k--", lw=1.0, label=target_label)
    ax.set_xlabel("wavelength (m)")
    name = schema.spec(component).long_name if component in schema.SPECS else component
    ax.set_ylabel(f"PSD ({unit})")
    ax.set_title(name, fontsize=9)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    return ax
