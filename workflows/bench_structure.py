"""Benchmark of the track-bridge subsystem on the sec44 bridge with CRTS II track (3 spans of 32 m).

Prints one line per quantity, ``name: value unit``:
dof_count, assembly_time (mesh + sparse assembly), modal_reduction_time, n_modes (below the cut-off),
structural_step_us (amortised cost of one structural step as the coupled solver uses it: 32 running points
on the rails (4 cars x 4 axles x 2 rails), interpolation of rail displacement and velocity, scatter of the
point forces, modal Newmark update; numba loop), and the parts of it; moving_load_step_us (one step of the
moving-load analysis, ``train.model = "moving_loads"``: HSLM-A1 at 300 km/h over the same bridge, the whole run
after a first one that compiles, divided by its steps). ``--residual`` also builds the
residual-flexibility (static correction) tables and times their per-step lookup for the 16 wheelsets.

    python workflows/bench_structure.py [--smoke] [--residual]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from tbcstudy.core.model.build import build_model

ROOT = Path(__file__).resolve().parents[1]


def _scenario():
    from tbcstudy.core.model.scenario import load_scenario

    cfg = ROOT / "workflows" / "configs" / "sec44.toml"
    if cfg.exists():
        return load_scenario(cfg, **{"earthquake.model": "none"})
    return load_scenario({"earthquake": {"model": "none"}})


def _moving_load_step(s, *, smoke: bool) -> None:
    import tbcstudy.core.structure as S

    ml = s.replace(**{"train.model": "moving_loads", "train.hslm": "A1", "train.speed_kmh": 300.0,
                      **({"solver.dt_s": 1e-3} if smoke else {})})
    S.simulate_moving_loads(ml)                                  # compiles; the structure and modes are cached
    t0 = time.perf_counter()
    r = S.simulate_moving_loads(ml)
    wall = time.perf_counter() - t0
    steps = r["bridge_displacement"].shape[0] - 1
    print(f"moving_load_steps: {steps} 1")
    print(f"moving_load_step_us: {wall / steps * 1e6:.2f} us")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--smoke", action="store_true", help="fewer timed steps")
    ap.add_argument("--residual", action="store_true", help="also time the residual-flexibility tables")
    args = ap.parse_args(argv)

    import tbcstudy.core.structure as S
    from tbcstudy.core.structure import modal as md
    from tbcstudy.core.structure.assemble import _build

    s = _scenario()
    t0 = time.perf_counter()
    st = _build(build_model(s).structure, False)                # uncached build
    t_build = time.perf_counter() - t0
    t0 = time.perf_counter()
    m = S.modal_model(st)
    t_modal = time.perf_counter() - t0
    print(f"dof_count: {st.info['n_dof']} 1")
    print(f"assembly_time: {st.info['assembly_time_s']:.3f} s")
    print(f"build_time_with_first_frequency: {t_build:.3f} s")
    print(f"modal_reduction_time: {t_modal:.3f} s")
    print(f"n_modes: {m.n_modes} 1")
    print(f"modal_cutoff: {m.cutoff_hz:.1f} Hz")

    offsets, _ = S.train_layout(build_model(s).train)
    x0 = -np.repeat(offsets, 2) + 0.0
    rail = np.tile([0, 1], len(offsets)).astype(np.int64)
    zoff = np.full(len(x0), st.info.get("rail_head_above_axis_m", 0.0))
    v = s.train.speed_m_per_s
    dt = s.solver.dt_s
    coef = md.newmark_coefficients(m.omega, m.zeta, dt)
    args_k = md.kernel_args(m)
    n_steps = 2000 if args.smoke else 20000
    md.step_loop(args_k, coef, x0, rail, zoff, v, dt, 10, 1e8)           # compile
    # start with the train on the bridge so every point has mode shapes to evaluate
    x_on = x0 + 40.0 + offsets[-1]
    t0 = time.perf_counter()
    md.step_loop(args_k, coef, x_on, rail, zoff, v, dt, n_steps, 1e8)
    t_step = (time.perf_counter() - t0) / n_steps
    print(f"structural_step_us: {t_step * 1e6:.2f} us")
    print(f"contact_points: {len(x0)} 1")

    # the parts, called from Python (includes call overhead)
    q = np.random.default_rng(0).standard_normal(m.n_modes)
    F = np.ones((len(x0), 3))
    f = np.zeros(m.n_modes)
    u = np.zeros((len(x0), 3))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    reps = 200 if args.smoke else 2000
    for name, fn in (("interpolate_call_us", lambda: md.interpolate_kernel(*args_k, x_on, rail, zoff, q, u)),
                     ("scatter_call_us", lambda: md.scatter_kernel(*args_k, x_on, rail, zoff, F, f)),
                     ("newmark_call_us", lambda: md.newmark_step(coef, f, q, qd, qdd))):
        fn()
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        print(f"{name}: {(time.perf_counter() - t0) / reps * 1e6:.2f} us")
    _moving_load_step(s, smoke=args.smoke)
    if args.residual:
        t0 = time.perf_counter()
        G = S.residual_flexibility(st, m)
        tab = S.residual_wheelset_table(m, G, z_offset=float(zoff[0]))
        print(f"residual_table_time: {time.perf_counter() - t0:.1f} s")
        xw = x_on[::2].copy()
        out = np.zeros((len(xw), 6, 6))
        S.residual_wheelset_kernel(m.line_x0[0], m.line_len[0], tab, xw, out)
        t0 = time.perf_counter()
        for _ in range(reps):
            S.residual_wheelset_kernel(m.line_x0[0], m.line_len[0], tab, xw, out)
        print(f"residual_wheelset_call_us: {(time.perf_counter() - t0) / reps * 1e6:.2f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
