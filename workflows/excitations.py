"""Seed Figs. 7 and 10: the excitations on their own.

* ``excitations_ground_motion.png`` -- the three Clough-Penzien components of the Sec. 4.4 scenario (site II,
  PGA 0.41 / 0.41 / 0.17 g, seed 1) over the whole 20 s record, with their Fourier amplitude spectra (Fig. 10)
  and the baseline-corrected displacements.
* ``excitations_irregularity_psd.png`` -- Welch PSDs of synthesized irregularity samples (averaged over seeds)
  against the German low- and high-interference target spectra (Fig. 7), for the four components.

    python workflows/excitations.py [--smoke] [--out results]
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

from tbcstudy.core.model.build import read_irregularity_psd

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import signal  # noqa: E402

import tbcstudy  # noqa: E402
from tbcstudy.core.excitation import irregularity as irr  # noqa: E402
from tbcstudy.plots import excitation as plot  # noqa: E402
from tbcstudy.workflow import workflow_main  # noqa: E402

HERE = Path(__file__).resolve().parent
G = 9.80665


def ground_motion_figure(out: Path, smoke: bool) -> dict[str, float]:
    s = tbcstudy.load_scenario(HERE / "configs" / "sec44.toml",
                               **{"solver.duration_s": 20.0, "solver.dt_s": 1e-4})
    ds = tbcstudy.ground_motion(s)
    if smoke:
        ds = ds.isel(time=slice(None, None, 10))  # plotting only: 1 ms is plenty for the figure
    fig, axes = plt.subplots(3, 3, figsize=(13, 7.5), gridspec_kw={"width_ratios": [2.2, 1.4, 1.6]})
    summary = {}
    for row, comp in zip(axes, ds["component"].values, strict=True):
        plot.acceleration_history(ds, comp, ax=row[0])
        plot.fourier_spectrum(ds, comp, ax=row[1])
        plot.displacement_history(ds, comp, ax=row[2])
        a = ds["acceleration"].sel(component=comp).values
        summary[f"pga_g_{comp}"] = float(np.abs(a).max() / G)
        summary[f"max_displacement_m_{comp}"] = float(np.abs(ds["displacement"].sel(component=comp)).max())
        summary[f"final_displacement_m_{comp}"] = float(ds["displacement"].sel(component=comp)[-1])
    fig.suptitle("Clough-Penzien ground motion, site II, seed 1 (seed Fig. 10)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out / ("excitations_ground_motion_smoke.png" if smoke else "excitations_ground_motion.png"),
                dpi=120)
    plt.close(fig)
    return summary


def irregularity_figure(out: Path, smoke: bool) -> dict[str, float]:
    n_seeds = 3 if smoke else 100
    dx, length = 0.1, 1600.0
    band = irr.wavenumber_band((1.0, 80.0))
    fig, axes = plt.subplots(2, 4, figsize=(15, 7))
    summary = {}
    for row, name in zip(axes, ("german_low", "german_high"), strict=True):
        psd = read_irregularity_psd(name)
        est = 0.0
        var = 0.0
        for seed in range(n_seeds):
            r = irr.synthesize_components(psd, band, length, dx, seed)
            f, p = signal.welch(r, fs=1.0 / dx, nperseg=2048, axis=-1)
            est = est + p / (2.0 * np.pi) / n_seeds  # per cycle/m -> per rad/m
            var = var + r.var(axis=-1) / n_seeds
        omega = 2.0 * np.pi * f
        sel = (omega >= band[0]) & (omega <= band[1])
        for j, (ax, comp) in enumerate(zip(row, irr.COMPONENTS, strict=True)):
            target = psd.density(comp)(omega[sel])
            unit = "mrad2/(rad/m)" if comp == "cross_level" else "mm2/(rad/m)"
            plot.irregularity_psd(omega[sel], est[j, sel], target, ax=ax, component=comp, unit=unit,
                                  label=f"synthesized, {n_seeds} seeds", target_label=f"{name} target")
            summary[f"variance_ratio_{name}_{comp}"] = float(var[j] / psd.band_variance(comp, band))
            mid = (omega[sel] > 2 * np.pi / 60.0) & (omega[sel] < 2 * np.pi / 2.0)
            summary[f"welch_max_rel_dev_{name}_{comp}"] = float(np.abs(est[j, sel][mid] / target[mid] - 1).max())
    fig.suptitle("German track spectra: synthesized samples (Welch) against targets, 1-80 m (seed Fig. 7)",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(out / ("excitations_irregularity_psd_smoke.png" if smoke else "excitations_irregularity_psd.png"),
                dpi=120)
    plt.close(fig)
    return summary


def run(smoke: bool, out: Path) -> dict[str, float]:
    out.mkdir(parents=True, exist_ok=True)
    return {**ground_motion_figure(out, smoke), **irregularity_figure(out, smoke)}


def main() -> None:
    workflow_main(run, __doc__, HERE.parent / "results", smoke_help="fewer seeds, for tests")


if __name__ == "__main__":
    main()
