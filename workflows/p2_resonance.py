"""P2 resonance and wheel-load scatter: the time-domain solver against an independent frequency-domain model.

sec43 without earthquake (one ICE-3 motor car, 250 km/h, German low-interference irregularity 1-80 m, CRTS II
track on 5 spans): the wheel loads of a ``tbcstudy.simulate`` run (after the first 0.3 s) against the linear
frequency-domain model of ``tbcstudy.core.frequency_domain`` (the same car's vertical-plane suspension, Hertz
linearised at the static load, the full FE track-bridge receptance at the eight contact points with the car
at midspan of the middle span). Prints the wheel-load standard deviation and the frequency of the PSD peak (the
P2 resonance) of both, and the same time-domain figures without the local track dynamics (the wheel on the
modal, locally rigid track of version 0.2). Writes results/p2_resonance.png.

    python workflows/p2_resonance.py [--smoke] [--out results]
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

from tbcstudy.core.model.build import build_model

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.signal import welch  # noqa: E402

import tbcstudy  # noqa: E402
from tbcstudy.core.frequency_domain import wheel_load_psd  # noqa: E402
from tbcstudy.core.structure.assemble import build_structure  # noqa: E402
from tbcstudy.workflow import workflow_main  # noqa: E402

HERE = Path(__file__).resolve().parent
T_SKIP_S = 0.3           # the start-up on the approach is left out of the statistics
BAND_HZ = (15.0, 150.0)  # where the P2 peak is looked for


def time_domain(scenario):
    """(std per wheel N, Welch frequencies Hz, mean PSD N^2/Hz) of the wheel loads of one run."""
    ds = tbcstudy.simulate(scenario)
    t = ds["time"].values
    P = ds["wheel_vertical_force"].values
    sel = t > T_SKIP_S
    x = P[sel] - P[sel].mean(axis=0)
    f, S = welch(x, fs=1.0 / (t[1] - t[0]), nperseg=min(1024, x.shape[0]), axis=0)
    return x.std(axis=0), f, S.mean(axis=1)


def peak_hz(f, S):
    """The P2 resonance: the centroid of the wheel-load PSD's half-power region around its peak in BAND_HZ
    (a Welch estimate from one run is too ragged for the arg-max to resolve a few Hz)."""
    band = np.nonzero((f >= BAND_HZ[0]) & (f <= BAND_HZ[1]))[0]
    k = band[np.argmax(S[band])]
    lo, hi = k, k
    while lo > band[0] and S[lo - 1] >= 0.5 * S[k]:
        lo -= 1
    while hi < band[-1] and S[hi + 1] >= 0.5 * S[k]:
        hi += 1
    sl = slice(lo, hi + 1)
    return float(np.sum(f[sl] * S[sl]) / np.sum(S[sl]))


def run(smoke: bool, out: Path) -> dict[str, float]:
    out.mkdir(parents=True, exist_ok=True)
    over = {"earthquake.model": "none"}
    if smoke:
        over.update({"bridge.spans": 3})
    s = tbcstudy.load_scenario(HERE / "configs" / "sec43.toml", **over)
    std_td, f_td, S_td = time_domain(s)
    std_rigid, f_rg, S_rg = time_domain(s.replace(**{"track.local_dynamics": False}))
    st = build_structure(build_model(s).structure)
    f_fd = np.arange(1.0, 150.0, 2.0 if smoke else 0.5)
    x_first = (s.bridge.spans // 2 + 0.5) * s.bridge.span_length_m + 12.0     # car centred near midspan
    S_fd = wheel_load_psd(s, st, x_first, f_fd, head_offset_m=st.mesh.info["rail_head_above_axis_m"])
    std_fd = np.sqrt(np.trapezoid(S_fd, f_fd, axis=0))
    figures = {
        "wheel_load_std_time_domain_kN": float(np.mean(std_td)) / 1e3,
        "wheel_load_std_frequency_domain_kN": float(np.mean(std_fd)) / 1e3,
        "wheel_load_std_rigid_rail_time_domain_kN": float(np.mean(std_rigid)) / 1e3,
        "p2_time_domain_hz": peak_hz(f_td, S_td),
        "p2_frequency_domain_hz": peak_hz(f_fd, S_fd.mean(axis=1)),
        "p2_rigid_rail_time_domain_hz": peak_hz(f_rg, S_rg),
    }
    fig, ax = plt.subplots(figsize=(8, 4.8))
    ax.semilogy(f_td, S_td, "C1-",
                label=f"time domain, local track (std {figures['wheel_load_std_time_domain_kN']:.1f} kN)")
    ax.semilogy(f_fd, S_fd.mean(axis=1), "k--",
                label=f"frequency domain, full FE track (std {figures['wheel_load_std_frequency_domain_kN']:.1f} kN)")
    std_rg = figures["wheel_load_std_rigid_rail_time_domain_kN"]
    ax.semilogy(f_rg, S_rg, "C0:", label=f"time domain, modal track only (std {std_rg:.1f} kN)")
    ax.set_xlim(0.0, 150.0)
    ax.set_ylim(bottom=max(1e2, 1e-4 * float(np.max(S_td))))
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("wheel-load PSD, mean of 8 wheels (N$^2$/Hz)")
    ax.set_title("sec43 without earthquake, 250 km/h, German low irregularity 1-80 m", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / ("p2_resonance_smoke.png" if smoke else "p2_resonance.png"), dpi=130,
                metadata={"Software": None})
    plt.close(fig)
    return figures


if __name__ == "__main__":
    workflow_main(run, __doc__, HERE.parent / "results")
