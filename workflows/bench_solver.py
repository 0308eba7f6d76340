"""Benchmark of the coupled solver on the paper's Sec. 4.4 scenario (issue 6).

sec44: 4 ICE-3 cars (152 DOFs) on 3 spans of the 32 m box girder with the CRTS II track (FE model reduced to
its modes below 80 Hz), German low-interference irregularity, Clough-Penzien earthquake 0.41/0.41/0.17 g,
250 km/h, the default step and scheme (2.5e-4 s, Zhai, since 0.4.2; 0.4.1 and earlier: 1e-4 s, Newmark), until
the last axle leaves the bridge. Prints one line each ``name: value unit``:

    n_dof, n_vehicle_dof, n_modes, steps, iterations_per_step, setup_s (structure + modes + excitations),
    compile_s (numba, first call in this process: ~0 with a warm disk cache), wall_time_s (the time loop, best
    of 3 runs: this VM's timings scatter by 15 %),
    realtime_factor (simulated seconds per wall second of the time loop), peak_memory_MiB, the cost per step
    split into structure, vehicle, contact, local track, solve and the rest (``cost_*_us_per_step``), and the
    cost of the track's local dynamics under the wheels (``tbcstudy.core.structure.local_track``): contact
    evaluations per force evaluation, the same run's loop without it and ``track_part_us_per_step``

for each scheme (Newmark with Newton iteration, Zhai explicit), after ``compile_s_cold`` and ``compile_s_warm``
(a lone ``tbcstudy simulate`` of sec44 in a fresh process, empty and warm disk cache). ``--smoke``: 0.3 s of
the same run.

    python workflows/bench_solver.py [--smoke] [--scheme newmark|zhai|both] [--no-startup]
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))           # workflows/_solver_parts.py


def startup_compile_s() -> dict[str, float]:
    """A lone ``tbcstudy simulate`` of sec44 (100 steps) in a fresh process, against an empty numba/model cache
    directory (compile_s_cold: compile + FE model + run) and again (compile_s_warm: both from the disk cache);
    workflows/bench_startup.py has the dask worker's figures too."""
    import os
    import tempfile

    from bench_startup import _cli_run

    with tempfile.TemporaryDirectory(prefix="tbcstudy-bench-cache-") as cache_dir:
        env = dict(os.environ, TBCSTUDY_JIT_CACHE_DIR=cache_dir)
        env.pop("NUMBA_CACHE_DIR", None)
        env["PYTHONPATH"] = os.pathsep.join(p for p in (str(HERE.parent), env.get("PYTHONPATH", "")) if p)
        return {"compile_s_cold": _cli_run(env), "compile_s_warm": _cli_run(env)}


def cost_split(system, c: dict) -> dict[str, float]:
    """The loop's cost per step split into structure (modal rail motion under the wheels, mode-shape rows, the
    rail forces on the modes), vehicle (loads, wheelset kinematics, bump stops), contact (the contact model's
    evaluations), local track (its condensation around them), solve (Newton's linear algebra) and the rest
    (the step's bookkeeping, the record), from compiled timers of each part (workflows/_solver_parts.py)
    weighted by the run's counters."""
    from _solver_parts import part_costs_us

    from tbcstudy.core.integrate.coupled import LC_MODE, LC_PREDICT, LOCAL_DYNAMIC, LOCAL_STATIC
    from tbcstudy.core.simulate import initial_velocity, static_state

    ctl = system.fargs.local_work.ctl
    ctl[LC_MODE], ctl[LC_PREDICT] = LOCAL_STATIC, 0         # as simulate_core starts a run
    u0, _ = static_state(system)
    v0 = initial_velocity(system, u0)
    ctl[LC_MODE], ctl[LC_PREDICT] = LOCAL_DYNAMIC, 0
    t_mid = 0.5 * float(system.time_s[-1])                  # the train on the bridge
    parts = part_costs_us(system, u0, v0, t_mid)
    steps = max(c["steps"], 1.0)
    fe = c["force_evaluations"] / steps
    # the inner iteration re-evaluates only the wheelsets not yet converged: count whole evaluations' worth
    ce = (c["local_track_wheelset_evaluations"] / system.n_ws / steps if c["n_local_track_modes_per_wheel"]
          else fe)
    # the force evaluations that want a Jacobian (each is followed by a factorisation) make the whole contact
    # Jacobian; the others only its force rows (Zhai's: all of them)
    whole = min(c["jacobian_factorisations"] / max(c["force_evaluations"], 1.0), 1.0)

    def mix(name):
        return whole * parts[name] + (1.0 - whole) * parts[name + "_force_rows"]

    split = {
        "cost_structure_us_per_step": parts["structure_new_rows"] + (fe - 1.0) * parts["structure_same_rows"],
        "cost_vehicle_us_per_step": fe * parts["vehicle"],
        "cost_contact_us_per_step": ce * mix("contact_evaluation"),
        "cost_local_track_us_per_step": fe * mix("local_track_overhead") if c["n_local_track_modes_per_wheel"]
        else 0.0,
        "cost_solve_us_per_step": c["iterations_per_step"] * parts["solve_iteration"],
    }
    total = 1e6 * c["integration_wall_time_s"] / steps
    split["cost_other_us_per_step"] = max(total - sum(split.values()), 0.0)
    split["cost_total_us_per_step"] = total
    return split


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="0.3 s of simulated time instead of the whole crossing")
    ap.add_argument("--scheme", default="both", choices=("newmark", "zhai", "both"))
    ap.add_argument("--no-startup", action="store_true",
                    help="skip compile_s_cold / compile_s_warm (two fresh `tbcstudy simulate` processes)")
    args = ap.parse_args(argv)
    if not args.no_startup:
        for name, value in startup_compile_s().items():
            print(f"{name}: {value:.2f} s")

    from tbcstudy.core.model.scenario import DEFAULT_SCHEME, load_scenario
    from tbcstudy.core.simulate import build_system, rail_modes, simulate_core

    base = load_scenario(HERE / "configs" / "sec44.toml")
    if args.smoke:
        base = base.replace(**{"solver.duration_s": 0.3})
    t0 = time.perf_counter()
    modes = rail_modes(base)
    modes_rigid = rail_modes(base, local=False)        # the same modes without the local track: its cost
    schemes = ("zhai", "newmark") if args.scheme == "both" else (args.scheme,)
    for scheme in schemes:
        s = base.replace(**{"solver.scheme": scheme})
        t1 = time.perf_counter()
        system = build_system(s, modes=modes)
        setup = (t1 - t0) + (time.perf_counter() - t1)
        # a few steps first, so that numba's compile time is not counted in the time loop
        t2 = time.perf_counter()
        simulate_core(s.replace(**{"solver.duration_s": 10 * s.solver.dt_s}), system=system)
        compile_s = time.perf_counter() - t2
        r = min((simulate_core(s, system=system) for _ in range(3)),
                key=lambda run: run.counters["integration_wall_time_s"])
        c = r.counters
        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        print(f"scheme: {scheme}{' (default)' if scheme == DEFAULT_SCHEME else ''}")
        print(f"dt_s: {s.solver.dt_s:g} s")
        print(f"status: {r.status}")
        print(f"n_dof: {c['n_dof']} 1")
        print(f"n_vehicle_dof: {c['n_vehicle_dof']} 1")
        print(f"n_modes: {c['n_modes']} 1")
        print(f"steps: {int(c['steps'])} 1")
        print(f"iterations_per_step: {c['iterations_per_step']:.3f} 1")
        print(f"max_iterations_step: {int(c['max_iterations_step'])} 1")
        print(f"not_converged_steps: {int(c['not_converged_steps'])} 1")
        print(f"setup_s: {setup:.2f} s")
        print(f"compile_s: {compile_s:.2f} s")
        print(f"wall_time_s: {c['integration_wall_time_s']:.3f} s")
        print(f"realtime_factor: {c['realtime_factor']:.2f} 1")
        print(f"peak_memory_MiB: {peak:.0f} MiB")
        r0 = simulate_core(s, system=build_system(s, modes=modes_rigid))
        steps = max(c["steps"], 1.0)
        print(f"local_track_modes_per_wheel: {c['n_local_track_modes_per_wheel']} 1")
        print(f"contact_evaluations_per_force_evaluation: "
              f"{c['local_track_contact_evaluations'] / max(c['force_evaluations'], 1.0):.3f} 1")
        print(f"wheelsets_evaluated_per_force_evaluation: "
              f"{c['local_track_wheelset_evaluations'] / max(c['force_evaluations'], 1.0):.2f} 1")
        print(f"wall_time_without_local_track_s: {r0.counters['integration_wall_time_s']:.3f} s")
        print(f"track_part_us_per_step: "
              f"{1e6 * (c['integration_wall_time_s'] - r0.counters['integration_wall_time_s']) / steps:.2f} us")
        for name, value in cost_split(system, c).items():
            print(f"{name}: {value:.2f} us")
        t0 = time.perf_counter()
    return 0


if __name__ == "__main__":
    sys.exit(main())
