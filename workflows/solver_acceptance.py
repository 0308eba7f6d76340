"""The coupled solver's acceptance figures (issues 6 and 15), one ``name: value`` per line.

- mean wheel load vs static share, no earthquake and no irregularity (one car crossing a closed-form span);
- sec43 at the default step and scheme (``tbcstudy.core.model.scenario.DEFAULT_DT_S``, ``DEFAULT_SCHEME``): the
  change of peak LWRRD, peak car-body accelerations and the minimum wheel load when dt is halved, for both
  schemes, and Newmark against Zhai at the default step; the same at 1e-4 s; Newton counters;
- sec43 at 0.41 g and at 0.6 g: detachments, recontacts, Q/P NaN exactly where N = 0, offload factor 1 there;
- the step-size study behind the default: sec43 at 0.41 and 0.6 g, sec44 at 0.41 and 0.8 g (it derails), both
  schemes at 5e-5, 1e-4, 1.25e-4 and 2.5e-4 s, every peak against implicit Newmark at 5e-5 s
  (``results/step_size.md``).

    python workflows/solver_acceptance.py [--smoke]     # --smoke: the static-share check only
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tbcstudy.core import params
from tbcstudy.core.model.scenario import DEFAULT_DT_S, DEFAULT_SCHEME, load_scenario
from tbcstudy.core.simulate import RailModes, build_system, rail_modes, simply_supported_rail_modes, simulate_core
from tbcstudy.workflow import workflow_main

HERE = Path(__file__).resolve().parent


def _static_share() -> dict[str, float]:
    g = params.get("box_girder_32m", kind="bridge")
    modes = simply_supported_rail_modes(1, 32.0, g["E_Pa"] * g["I_vertical_m4"], g["mass_per_m_kg_per_m"],
                                        EI_lateral_N_m2=g["E_Pa"] * g["I_lateral_m4"], n_modes_per_span=8)
    out = {}
    for scheme in ("newmark", "zhai"):
        s = load_scenario({"train": {"vehicles": ["ice3_motor"]}, "bridge": {"spans": 1},
                           "track": {"irregularity": "none"}, "earthquake": {"model": "none"},
                           "solver": {"duration_s": 0.8, "scheme": scheme}})
        r = simulate_core(s, modes=modes)
        p0 = build_system(s, modes=RailModes.rigid(1)).static_wheel_load_N
        out[f"static_share_max_rel_deviation_{scheme}"] = float(np.max(np.abs(
            r["wheel_vertical_force"].mean(axis=0) / p0 - 1.0)))
        out[f"static_share_lwrrd_max_m_{scheme}"] = float(r["lwrrd"].max())
    return out


def _peaks(r):
    return (r["lwrrd"].max(), np.abs(r["carbody_acceleration"][:, 0, :]).max(axis=0),
            r["wheel_normal_force"].min())


def _detachment(r, tag: str) -> dict[str, float]:
    n = r["wheel_normal_force"]
    off = n <= 0.0
    d = np.diff(off.astype(int), axis=0)
    return {f"{tag}_min_normal_force_kN": float(n.min()) / 1e3, f"{tag}_contact_losses": float((d == 1).sum()),
            f"{tag}_recontacts": float((d == -1).sum()),
            f"{tag}_qp_nan_exactly_where_detached": float(np.array_equal(np.isnan(r["derailment_factor"]), off)),
            f"{tag}_offload_is_1_while_detached": float(np.all(r["offload_factor"][off] == 1.0))}


STUDY_DTS = (5e-5, 1e-4, 1.25e-4, 2.5e-4)


def _study_cases():
    sec43, sec44 = load_scenario(HERE / "configs" / "sec43.toml"), load_scenario(HERE / "configs" / "sec44.toml")
    strong = {"earthquake.pga_g": {"longitudinal": 0.6, "lateral": 0.6, "vertical": 0.6}}
    derailing = {"earthquake.pga_g": {"longitudinal": 0.8, "lateral": 0.8, "vertical": 0.33}}
    return {"sec43 0.41 g": sec43, "sec43 0.60 g": sec43.replace(**strong), "sec44 0.41 g": sec44,
            "sec44 0.80 g": sec44.replace(**derailing)}


def _study_peaks(r) -> dict[str, float]:
    n = r["wheel_normal_force"]
    qp = r["derailment_factor"]
    return {"lwrrd_mm": 1e3 * float(np.nanmax(r["lwrrd"])),
            "carbody_acc": float(np.nanmax(np.abs(r["carbody_acceleration"]))),
            "max_N_kN": 1e-3 * float(np.nanmax(n)), "max_QP": float(np.nanmax(qp)) if np.isfinite(qp).any() else 0.0,
            "detached_share": float(np.nanmean(n <= 0.0)),
            "derailed_s": float(r.summary.get("derailment_time_s") or np.nan), "wall_s": float(r.wall_time_s)}


def _step_size_study(out: Path) -> dict[str, float]:
    """Peaks of four scenarios at four steps and both schemes against Newmark at 5e-5 s; results/step_size.md."""
    rows, res = [], {}
    worst = {"lwrrd_mm": 0.0, "carbody_acc": 0.0, "max_N_kN": 0.0, "max_QP": 0.0}
    for name, s in _study_cases().items():
        modes = rail_modes(s)
        peaks = {(sc, dt): _study_peaks(simulate_core(s.replace(**{"solver.scheme": sc, "solver.dt_s": dt}),
                                                      modes=modes))
                 for sc in ("newmark", "zhai") for dt in STUDY_DTS}
        ref = peaks[("newmark", STUDY_DTS[0])]
        for (sc, dt), p in peaks.items():
            rel = {k: (p[k] - ref[k]) / ref[k] if ref[k] else 0.0 for k in worst}
            rows.append((name, sc, dt, p, rel))
            if (sc, dt) == (DEFAULT_SCHEME, DEFAULT_DT_S):
                for k in worst:
                    worst[k] = max(worst[k], abs(rel[k]))
    for k, v in worst.items():
        res[f"step_study_default_vs_reference_max_rel_{k}"] = v
    _write_step_table(rows, out / "step_size.md")
    return res


def _write_step_table(rows, path: Path) -> None:
    head = ("| scenario | scheme | dt (s) | peak LWRRD (mm) | peak car-body acc. (m/s2) | peak N (kN) | peak Q/P | "
            "detached share | derailed at (s) | wall (s) |\n|---|---|---|---|---|---|---|---|---|---|\n")
    body = "".join(
        f"| {n} | {sc} | {dt:g} | {p['lwrrd_mm']:.4f} ({100 * r['lwrrd_mm']:+.3f} %) | "
        f"{p['carbody_acc']:.4f} ({100 * r['carbody_acc']:+.3f} %) | "
        f"{p['max_N_kN']:.1f} ({100 * r['max_N_kN']:+.1f} %) | "
        f"{p['max_QP']:.3f} ({100 * r['max_QP']:+.1f} %) | {p['detached_share']:.4f} | "
        f"{'-' if np.isnan(p['derailed_s']) else format(p['derailed_s'], '.4f')} | {p['wall_s']:.2f} |\n"
        for n, sc, dt, p, r in rows)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(
        "# Step-size study (workflows/solver_acceptance.py)\n\n"
        f"Each peak, and in brackets its deviation from implicit Newmark at {STUDY_DTS[0]:g} s. The default is "
        f"{DEFAULT_SCHEME} at {DEFAULT_DT_S:g} s. Outputs are stored every 5e-4 s, so a peak is the largest stored "
        "sample. Peak N and Q/P come from wheel impacts after a detachment, and they converge more slowly than "
        "LWRRD and the car-body acceleration. Use dt = 1e-4 s for those.\n\n" + head + body)


def run(smoke: bool, out: Path) -> dict[str, float]:
    res = _static_share()
    if smoke:
        return res
    from tbcstudy.core.model.build import read_car
    from tbcstudy.core.vehicle import static_wheel_load_N

    s = load_scenario(HERE / "configs" / "sec43.toml")
    modes = rail_modes(s)
    p0 = static_wheel_load_N(read_car(s.train.vehicles[0]))
    dts = (DEFAULT_DT_S, DEFAULT_DT_S / 2, 1e-4, 5e-5)
    runs = {(sc, dt): simulate_core(s.replace(**{"solver.scheme": sc, "solver.dt_s": dt}), modes=modes)
            for sc in ("newmark", "zhai") for dt in dts}
    for tag, (dt_a, dt_b) in (("", dts[:2]), ("_at_1e-4", dts[2:])):
        for sc in ("newmark", "zhai"):
            (la, aa, na), (lb, ab, nb) = _peaks(runs[(sc, dt_a)]), _peaks(runs[(sc, dt_b)])
            res[f"dt_halving_{sc}_lwrrd_rel_change{tag}"] = float(abs(la - lb) / lb)
            res[f"dt_halving_{sc}_carbody_acc_rel_change_max{tag}"] = float(np.max(np.abs(aa - ab) / ab))
            # relative to the static wheel load: with detachment both minima are 0
            res[f"dt_halving_{sc}_min_normal_force_rel_change{tag}"] = float(abs(na - nb) / p0)
        (ln, an, _), (lz, az, _) = _peaks(runs[("newmark", dt_a)]), _peaks(runs[("zhai", dt_a)])
        res[f"newmark_vs_zhai_lwrrd_rel_diff{tag}"] = float(abs(ln - lz) / ln)
        res[f"newmark_vs_zhai_carbody_acc_rel_diff_max{tag}"] = float(np.max(np.abs(an - az) / an))
    c = runs[("newmark", DEFAULT_DT_S)].counters
    res["newmark_iterations_per_step"] = float(c["iterations_per_step"])
    res["newmark_not_converged_steps"] = float(c["not_converged_steps"])
    res["newmark_max_residual"] = float(c["max_residual"])
    res["default_dt_s"] = DEFAULT_DT_S
    res.update(_detachment(runs[(DEFAULT_SCHEME, DEFAULT_DT_S)], "sec43_041g"))
    strong = s.replace(**{"earthquake.pga_g": {"longitudinal": 0.6, "lateral": 0.6, "vertical": 0.6}})
    res.update(_detachment(simulate_core(strong, modes=modes), "sec43_060g"))
    res.update(_step_size_study(out))
    return res


if __name__ == "__main__":
    workflow_main(run, __doc__, HERE.parent / "results")
