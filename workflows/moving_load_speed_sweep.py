"""Moving-load speed sweep: HSLM-A trains (EN 1991-2) over the sec44 bridge (3 x 32 m girders on piers).

For each train and speed: peak midspan vertical deflection and peak deck (midspan) vertical acceleration over
all spans. Resonance speeds v_i = f1 D / i (f1 = first vertical girder mode, D = coach length) are marked and
the EN 1990 A2 deck-acceleration limit for ballastless track (5 m/s2) is drawn. Deck accelerations keep the
modes up to 30 Hz (EN 1990 A2: max(30 Hz, 1.5 f0, f3)). Damping: bridge.damping_ratio (Rayleigh, eq. 7).

Writes results/moving_load_speed_sweep.png and .csv.

    python workflows/moving_load_speed_sweep.py [--smoke] [--track none|crts2_slab] [--trains A1,A4]
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

from tbcstudy.core.model.build import build_model, read_load_model

ROOT = Path(__file__).resolve().parents[1]


def sweep(trains, speeds_kmh, *, track="none", dt=1e-3, damping=None):
    import tbcstudy.core.structure as S
    from tbcstudy.core.model.scenario import load_scenario

    base = {"earthquake": {"model": "none"}, "track": {"model": track}, "solver": {"dt_s": dt},
            "train": {"model": "moving_loads", "hslm": trains[0]}}
    if damping is not None:
        base["bridge"] = {"damping_ratio": damping}
    s0 = load_scenario(base)
    f, desc = S.bridge_modes(build_model(s0).structure, n=30)
    f1 = float(f[desc.index("girder vertical bending 1")])
    out = {"f1_hz": f1, "deflection": {}, "acceleration": {}, "resonance_kmh": {}}
    for name in trains:
        defl, acc = [], []
        for v in speeds_kmh:
            s = s0.replace(**{"train.hslm": name, "train.speed_kmh": float(v)})
            r = S.simulate_moving_loads(s, cutoff_hz=40.0, acceleration_cutoff_hz=30.0)
            defl.append(np.max(np.abs(r["bridge_displacement"][:, :, 1])))
            acc.append(np.max(np.abs(r["bridge_acceleration"][:, :, 1])))
        D = S.hslm_layout(read_load_model(name))[0]
        D = float(np.median(np.diff(0.5 * (D[6:-6:2] + D[7:-6:2]))))
        out["deflection"][name] = np.array(defl)
        out["acceleration"][name] = np.array(acc)
        out["resonance_kmh"][name] = list(S.resonance_speeds_m_per_s(f1, D, orders=(1, 2)) * 3.6)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true", help="two trains, a coarse speed grid")
    ap.add_argument("--track", default="none", choices=("none", "crts2_slab"))
    ap.add_argument("--trains", default=None, help="comma-separated, e.g. A1,A4 (default A1..A10)")
    ap.add_argument("--out", default=str(ROOT / "results"))
    args = ap.parse_args(argv)
    if args.smoke:
        trains = (args.trains or "A1,A4").split(",")
        speeds = np.arange(200.0, 421.0, 20.0)
    else:
        trains = (args.trains or ",".join(f"A{i}" for i in range(1, 11))).split(",")
        speeds = np.arange(150.0, 421.0, 5.0)
    t0 = time.perf_counter()
    res = sweep(trains, speeds, track=args.track)
    wall = time.perf_counter() - t0

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tbcstudy.plots.structure import plot_speed_sweep

    outdir = Path(args.out)
    outdir.mkdir(parents=True, exist_ok=True)
    fig, axes = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    res_marks = {k: v for k, v in res["resonance_kmh"].items() if k in trains[:3]}
    plot_speed_sweep(speeds, res["deflection"], quantity="deflection", resonance_kmh=res_marks, ax=axes[0])
    plot_speed_sweep(speeds, res["acceleration"], quantity="acceleration", resonance_kmh=res_marks, limit=5.0,
                     ax=axes[1])
    axes[0].set_title(f"HSLM-A over 3 x 32 m girders (track {args.track}), f1 = {res['f1_hz']:.2f} Hz")
    fig.tight_layout()
    png = outdir / "moving_load_speed_sweep.png"
    fig.savefig(png, dpi=120)
    with open(outdir / "moving_load_speed_sweep.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["train", "speed_kmh", "peak_deflection_m", "peak_acceleration_m_per_s2"])
        for name in trains:
            for v, d, a in zip(speeds, res["deflection"][name], res["acceleration"][name], strict=True):
                w.writerow([name, f"{v:.1f}", f"{d:.6e}", f"{a:.4f}"])
    env_acc = np.max(np.vstack(list(res["acceleration"].values())), axis=0)
    k = int(np.argmax(env_acc))
    print(f"f1_vertical: {res['f1_hz']:.3f} Hz")
    print(f"peak_acceleration: {env_acc[k]:.3f} m/s2")
    print(f"peak_acceleration_speed: {speeds[k]:.0f} km/h")
    print(f"peak_deflection: {max(np.max(v) for v in res['deflection'].values()) * 1e3:.3f} mm")
    print(f"runs: {len(trains) * len(speeds)} 1")
    print(f"wall_time: {wall:.1f} s")
    print(f"figure: {png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
