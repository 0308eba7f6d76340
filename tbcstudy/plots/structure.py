"""Plots of the track-bridge subsystem (matplotlib only; each function takes data and an optional ax)."""

from __future__ import annotations

import numpy as np


def plot_speed_sweep(speeds_kmh, peaks, *, quantity="acceleration", resonance_kmh=None, limit=None, ax=None,
                     envelope=True):
    """Peak midspan response against speed.

    speeds_kmh : (n,) ; peaks : mapping label -> (n,) peak values (m or m/s2) ;
    resonance_kmh : mapping label -> list of resonance speeds to mark (v = f1 d / i) ;
    limit : a horizontal limit line (e.g. 5 m/s2, EN 1990 A2 ballastless deck acceleration).
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    speeds = np.asarray(speeds_kmh)
    scale, unit = (1e3, "mm") if quantity == "deflection" else (1.0, "m/s$^2$")
    for label, y in peaks.items():
        ax.plot(speeds, np.asarray(y) * scale, lw=0.9, label=label)
    if envelope and len(peaks) > 1:
        env = np.max(np.vstack([np.asarray(y) for y in peaks.values()]), axis=0)
        ax.plot(speeds, env * scale, "k-", lw=2.0, label="envelope")
    if resonance_kmh:
        ymax = ax.get_ylim()[1]
        for label, vs in resonance_kmh.items():
            for i, v in enumerate(vs):
                if speeds.min() <= v <= speeds.max():
                    ax.axvline(v, color="0.5", ls=":", lw=0.8)
                    ax.text(v, ymax * 0.97, f"{label} i={i + 1}", rotation=90, va="top", ha="right", fontsize=6,
                            color="0.4")
    if limit is not None:
        ax.axhline(limit * scale, color="r", ls="--", lw=1.2, label=f"limit {limit:g} {unit}")
    what = "peak midspan deflection" if quantity == "deflection" else "peak deck acceleration"
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel(f"{what} ({unit})")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    return ax
