"""The coupled solver's acceptance figures (issue 6), one ``name: value`` per line.

- mean wheel load vs static share, no earthquake and no irregularity (one car crossing a closed-form span);
- sec43: the change of peak LWRRD, peak car-body accelerations and the minimum wheel load when dt is halved,
  Newmark against Zhai at dt = 1e-4 s, Newton counters;
- sec43 at 0.41 g and at 0.6 g: detachments, recontacts, Q/P NaN exactly where N = 0, offload factor 1 there.

    python workflows/solver_acceptance.py [--smoke]     # --smoke: the static-share check only
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tbcstudy.core import params
from tbcstudy.core.model.scenario import load_scenario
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


def run(smoke: bool, out: Path) -> dict[str, float]:
    res = _static_share()
    if smoke:
        return res
    from tbcstudy.core.model.build import read_car
    from tbcstudy.core.vehicle import static_wheel_load_N

    s = load_scenario(HERE / "configs" / "sec43.toml")
    modes = rail_modes(s)
    runs = {(sc, dt): simulate_core(s.replace(**{"solver.scheme": sc, "solver.dt_s": dt}), modes=modes)
            for sc in ("newmark", "zhai") for dt in (1e-4, 5e-5)}
    for sc in ("newmark", "zhai"):
        (la, aa, na), (lb, ab, nb) = _peaks(runs[(sc, 1e-4)]), _peaks(runs[(sc, 5e-5)])
        res[f"dt_halving_{sc}_lwrrd_rel_change"] = float(abs(la - lb) / lb)
        res[f"dt_halving_{sc}_carbody_acc_rel_change_max"] = float(np.max(np.abs(aa - ab) / ab))
        # relative to the static wheel load: with detachment both minima are 0
        res[f"dt_halving_{sc}_min_normal_force_rel_change"] = float(abs(na - nb) / static_wheel_load_N(
            read_car(s.train.vehicles[0])))
    (ln, an, _), (lz, az, _) = _peaks(runs[("newmark", 1e-4)]), _peaks(runs[("zhai", 1e-4)])
    res["newmark_vs_zhai_lwrrd_rel_diff"] = float(abs(ln - lz) / ln)
    res["newmark_vs_zhai_carbody_acc_rel_diff_max"] = float(np.max(np.abs(an - az) / an))
    c = runs[("newmark", 1e-4)].counters
    res["newmark_iterations_per_step"] = float(c["iterations_per_step"])
    res["newmark_not_converged_steps"] = float(c["not_converged_steps"])
    res["newmark_max_residual"] = float(c["max_residual"])
    res.update(_detachment(runs[("newmark", 1e-4)], "sec43_041g"))
    strong = s.replace(**{"earthquake.pga_g": {"longitudinal": 0.6, "lateral": 0.6, "vertical": 0.6}})
    res.update(_detachment(simulate_core(strong, modes=modes), "sec43_060g"))
    return res


if __name__ == "__main__":
    workflow_main(run, __doc__, HERE.parent / "results")
