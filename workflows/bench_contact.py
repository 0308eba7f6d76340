"""Benchmark of the compiled all-wheels contact kernel (issue 4).

Prints ``contact_eval_32_wheels_us: X us``: the median wall time of one ``evaluate_contact`` call for a
4-car train (16 wheelsets, 32 wheels) including all forces, states and Jacobians, called from Python with
preallocated outputs (target <= 10 us), the kernel's compile time (a fresh compile, bypassing numba's cache)
and the first-call time with the on-disk cache, each on its own line.

    python workflows/bench_contact.py [--smoke] [--calls N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="fewer calls")
    ap.add_argument("--calls", type=int, default=20000)
    args = ap.parse_args(argv)
    calls = 2000 if args.smoke else args.calls

    t0 = time.perf_counter()
    from tbcstudy.core.contact.geometry import ContactProfile, profile_height
    from tbcstudy.core.contact.interface import ContactOutputs, WheelKinematics
    from tbcstudy.core.contact.kernel import allocate_outputs, evaluate_contact, pack_parameters
    t_import = time.perf_counter() - t0

    profile = ContactProfile.from_library("lma")
    prm = pack_parameters(profile)
    n_ws = 16
    rng = np.random.default_rng(1)
    g = profile.hertz_G_m_per_N2_3
    q = np.zeros((n_ws, 4))
    # every wheel in contact (the expensive path: creep with saturation), a few on the flange
    q[:, 0] = rng.uniform(-0.0115, 0.0115, n_ws)
    # lift and roll the wheelset so that both wheels carry ~70 kN at their profile height
    h_left, *_ = profile_height(q[:, 0], profile)
    h_right, *_ = profile_height(-q[:, 0], profile)
    q[:, 1] = 0.5 * (h_left + h_right) - g * 7.0e4 ** (2.0 / 3.0)
    q[:, 2] = (h_left - h_right) / (2.0 * profile.half_contact_distance_b0_m)
    q[:, 3] = rng.normal(0.0, 1e-3, n_ws)
    qd = rng.normal(0.0, 1e-2, (n_ws, 4))
    rail_disp = rng.normal(0.0, 1e-6, (2 * n_ws, 2))
    rail_vel = rng.normal(0.0, 1e-3, (2 * n_ws, 2))
    irr = rng.normal(0.0, 1e-5, (2 * n_ws, 2))
    irr_rate = rng.normal(0.0, 1e-2, (2 * n_ws, 2))
    out = allocate_outputs(n_ws)
    speed = 250.0 / 3.6

    t0 = time.perf_counter()
    evaluate_contact(WheelKinematics(q, qd, rail_disp, rail_vel, irr, irr_rate), speed, prm, out)
    t_first = time.perf_counter() - t0 + t_import          # import + first call (numba's on-disk cache, if warm)

    # a true compile, bypassing the cache: re-jit the same Python function with the kernel's options
    import numba as nb
    options = {k: v for k, v in evaluate_contact.targetoptions.items() if k != "nopython"}
    fresh = nb.njit(cache=False, **options)(evaluate_contact.py_func)
    t0 = time.perf_counter()
    fresh(WheelKinematics(q, qd, rail_disp, rail_vel, irr, irr_rate), speed, prm, allocate_outputs(n_ws))
    t_compile = time.perf_counter() - t0

    times = np.empty(calls)
    wo, wg, wf, rf, st, jw, js = out
    for i in range(calls):
        t0 = time.perf_counter()
        evaluate_contact(WheelKinematics(q, qd, rail_disp, rail_vel, irr, irr_rate), speed, prm,
                         ContactOutputs(wo, wg, wf, rf, st, jw, js))
        times[i] = time.perf_counter() - t0
    states = np.bincount(out.state, minlength=5)
    print(f"contact_eval_32_wheels_us: {np.median(times) * 1e6:.2f} us")
    print(f"contact_kernel_compile_s: {t_compile:.2f} s")
    print(f"contact_kernel_first_call_with_cache_s: {t_first:.2f} s")
    print(f"contact_eval_32_wheels_p90_us: {np.percentile(times, 90) * 1e6:.2f} us")
    print(f"contact_states_in_benchmark: {' '.join(str(int(c)) for c in states)} (tread flange detached climbing "
          "derailed)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
