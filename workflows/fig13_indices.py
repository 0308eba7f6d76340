"""Seed Fig. 13 (Sec. 4.3): car-body accelerations and the three derailment indices -- Q/P, offload factor and
LWRRD -- of one ICE-3 motor car crossing 5 spans at 250 km/h under a 0.41 g (all three components)
Clough-Penzien earthquake that starts when the train enters the bridge. Scenario: workflows/configs/sec43.toml.

The panels show the wheelset whose wheels unload most (lowest normal force over the run). Detachment intervals
(normal force 0) of each wheel are shaded: Q/P is undefined there (NaN, gaps in its curve), the offload factor
sits at 1, LWRRD stays continuous. ``--pga G`` scales the three components to G (g) keeping their ratios: our
model keeps every wheel on the rails at the seed's 0.41 g for this wave sample (detachment becomes likely near
0.6 g, see workflows/studies/sec43_detachment_mc.toml), so ``--pga 0.6`` shows the seed's comparison of the three
indices during detachment. Prints the summary numbers, one ``name: value`` per line.

    python workflows/fig13_indices.py [--smoke] [--out results] [--scheme newmark|zhai] [--pga G]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tbcstudy  # noqa: E402
from tbcstudy.plots.run import shade_states, time_series  # noqa: E402
from tbcstudy.study.design import pga_overrides  # noqa: E402

HERE = Path(__file__).resolve().parent


def _critical_wheelset(ds) -> int:
    """Index (0-based, over the train) of the wheelset whose wheels reach the lowest normal force."""
    return int(np.argmin(ds["wheel_normal_force"].values.min(axis=0))) // 2


def run(smoke: bool, out: Path, scheme: str = "newmark", pga_g: float | None = None) -> dict[str, float]:
    out.mkdir(parents=True, exist_ok=True)
    over = {"solver.scheme": scheme}
    if smoke:
        over["solver.dt_s"] = 2e-4
    s = tbcstudy.load_scenario(HERE / "configs" / "sec43.toml", **over)
    if pga_g is not None:
        s = s.replace(**pga_overrides(s, pga_g))
    ds = tbcstudy.simulate(s)
    pga = s.earthquake.pga_g.lateral
    k = _critical_wheelset(ds)
    fig, axes = plt.subplots(5, 1, figsize=(8, 12), sharex=True)
    time_series(ds, "carbody_acceleration", ax=axes[0], vehicle=0, direction="lateral", label="lateral")
    time_series(ds, "carbody_acceleration", ax=axes[1], vehicle=0, direction="vertical", label="vertical")
    axes[0].set_ylabel("car-body lateral\nacceleration (m s-2)")
    axes[1].set_ylabel("car-body vertical\nacceleration (m s-2)")
    axes[0].set_title(f"Seed Fig. 13, sec43: 1 motor car, 5 spans, {pga:.2f} g ({ds.attrs['status']}, {scheme})")
    axes[2].set_title(f"wheelset {k + 1} (the one that unloads most)", fontsize=9)
    for wheel, side in ((2 * k, "left wheel"), (2 * k + 1, "right wheel")):
        time_series(ds, "derailment_factor", ax=axes[2], wheel=wheel, label=side)
        time_series(ds, "offload_factor", ax=axes[3], wheel=wheel, label=side)
        time_series(ds, "lwrrd", ax=axes[4], wheel=wheel, scale=1e3, unit="mm", label=side)
    axes[4].set_ylabel("LWRRD (mm)")
    qp_lim = float(ds.attrs.get("summary_qp_limit", 0.8))
    off_lim = float(ds.attrs.get("summary_offload_limit", 0.6))
    axes[2].axhline(qp_lim, color="k", lw=0.6, ls="--", label=f"limit {qp_lim}")
    axes[3].axhline(off_lim, color="k", lw=0.6, ls="--", label=f"limit {off_lim}")
    axes[3].set_ylim(-0.2, 1.1)
    for thr, ls in ((10.0, ":"), (20.0, "--")):
        axes[4].axhline(thr, color="k", lw=0.6, ls=ls, label=f"{thr:.0f} mm")
    for ax in axes[2:]:
        shade_states(ds, 2 * k, ax, label="left wheel detached")
        shade_states(ds, 2 * k + 1, ax, color="tab:purple", label="right wheel detached")
        ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    stem = "fig13_indices" + ("" if pga_g is None else f"_pga{pga:.2f}") + ("_smoke" if smoke else "")
    fig.savefig(out / f"{stem}.png", dpi=130)
    n = ds["wheel_normal_force"].values
    t = ds["time"].values
    lw = ds["lwrrd"].values
    first10 = ds["lwrrd_reduced_first_crossing_s"].values
    return {
        "status_ok": float(ds.attrs["status"] == "ok"),
        "pga_lateral_g": float(pga),
        "min_normal_force_kN": float(n.min()) / 1e3,
        "plotted_wheelset": float(k + 1),
        "peak_lwrrd_mm": float(lw.max()) * 1e3,
        "peak_lwrrd_wheel": float(np.argmax(lw.max(axis=0))),
        "first_lwrrd_10mm_s": float(np.nanmin(first10)) if np.isfinite(first10).any() else float("nan"),
        "peak_carbody_lateral_acc_m_s2": float(np.abs(ds["carbody_acceleration"].values[:, 0, 0]).max()),
        "peak_carbody_vertical_acc_m_s2": float(np.abs(ds["carbody_acceleration"].values[:, 0, 1]).max()),
        "detached_fraction": float((n <= 0.0).mean()),
        "contact_losses": float(ds["contact_losses"].values.sum()),
        "qp_exceedance_s_max": float(ds["qp_exceedance_s"].values.max()),
        "offload_exceedance_s_max": float(ds["offload_exceedance_s"].values.max()),
        "first_detachment_s": float(t[np.argmax((n <= 0).any(axis=1))]) if (n <= 0).any() else float("nan"),
        "wall_time_s": float(ds.attrs["wall_time_s"]),
        "realtime_factor": float(ds.attrs["solver_realtime_factor"]),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--smoke", action="store_true", help="dt = 2e-4 s instead of 1e-4 s")
    p.add_argument("--out", type=Path, default=HERE.parent / "results")
    p.add_argument("--scheme", default="newmark", choices=("newmark", "zhai"))
    p.add_argument("--pga", type=float, default=None, metavar="G",
                   help="lateral PGA in g (all three components scaled, ratios kept); default: the scenario's")
    args = p.parse_args()
    if args.pga is not None and not 0.0 < args.pga <= 3.0:
        p.error(f"--pga {args.pga}: allowed 0 < G <= 3 (g)")
    for k, v in run(args.smoke, args.out, args.scheme, args.pga).items():
        print(f"{k}: {v:.6g}")


if __name__ == "__main__":
    main()
