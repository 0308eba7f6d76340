"""The rail-head point receptance a wheel sees: the coupled solver's track model against the full FE model.

Three models of the same CRTS II track on the sec43 bridge (5 spans, one motor car's approaches):

* full FE: the uncondensed track-bridge FE model (rails on discrete fasteners, slab, CA mortar, girders, piers;
  ``tbcstudy.core.structure``), harmonic response at the rail head (sparse LU per frequency);
* coupled model: what ``tbcstudy.simulate`` uses: the girder/pier modes below 80 Hz with the track condensed on
  them, plus the local track model under the wheel (``tbcstudy.core.structure.local_track``);
* modal only: the same without the local track model (``track.local_dynamics = false``; version 0.2's model,
  in which the wheel runs on an effectively rigid rail).

At a fastener (xi = 0) and mid-bay (xi = 0.5) at midspan of the middle span, lateral and vertical, 0-500 Hz.
Prints the largest relative magnitude error of the coupled model on 0-200 Hz and 200-500 Hz and writes
results/track_receptance.png.

    python workflows/track_receptance.py [--smoke] [--out results]
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

from tbcstudy.core.model.build import build_model, read_track

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import tbcstudy  # noqa: E402
from tbcstudy.core.structure.assemble import build_structure  # noqa: E402
from tbcstudy.core.structure.local_track import (  # noqa: E402
    _reference_x,
    coupled_receptance,
    fixed_interface_receptance,
    local_track_model,
)
from tbcstudy.core.structure.modal import modal_model  # noqa: E402
from tbcstudy.workflow import workflow_main  # noqa: E402

HERE = Path(__file__).resolve().parent
POSITIONS = ((0.0, "over a fastener"), (0.5, "mid-bay"))
DIRECTIONS = ("lateral", "vertical")


def receptances(scenario, freqs_hz):
    """(x_ref, full, coupled, modal-only) receptances (n_f, 2 positions, 2 directions) at the rail head."""
    st = build_structure(build_model(scenario).structure)
    modal = modal_model(st)
    trk = read_track(scenario.track.model)
    local = local_track_model(st, poles=trk.local_poles, half_window_m=trk.local_half_window_m)
    x = _reference_x(st)
    xi = [p for p, _ in POSITIONS]
    h = st.mesh.info["rail_head_above_axis_m"]
    full = fixed_interface_receptance(st, x, xi, freqs_hz, head_offset_m=h, clamp_girder=False)
    return x, full, coupled_receptance(st, modal, local, x, xi, freqs_hz), coupled_receptance(st, modal, None, x,
                                                                                              xi, freqs_hz)


def band_error(H, ref, freqs_hz, lo, hi):
    sel = (freqs_hz > lo) & (freqs_hz <= hi) if lo > 0 else freqs_hz <= hi
    return float(np.max(np.abs(np.abs(H[sel]) / np.abs(ref[sel]) - 1.0)))


def run(smoke: bool, out: Path) -> dict[str, float]:
    out.mkdir(parents=True, exist_ok=True)
    over = {"bridge.spans": 2, "track.approach_length_m": 30.0} if smoke else {}
    s = tbcstudy.load_scenario(HERE / "configs" / "sec43.toml", **over)
    f = np.arange(0.0, 501.0, 10.0 if smoke else 2.5)
    x, full, coupled, modal_only = receptances(s, f)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    figures = {}
    for j, (xi, where) in enumerate(POSITIONS):
        for d, name in enumerate(DIRECTIONS):
            ax = axes[d, j]
            ax.semilogy(f, np.abs(full[:, j, d]), "k-", lw=2.0, label="full FE track-bridge model")
            ax.semilogy(f, np.abs(coupled[:, j, d]), "C1--", lw=1.5, label="coupled solver: modes + local track")
            ax.semilogy(f, np.abs(modal_only[:, j, d]), "C0:", lw=1.5, label="modes only (0.2: rigid rail)")
            e1 = band_error(coupled[:, j, d], full[:, j, d], f, 0.0, 200.0)
            e2 = band_error(coupled[:, j, d], full[:, j, d], f, 200.0, 500.0)
            figures[f"{name}_{'fastener' if xi == 0 else 'midbay'}_error_0_200_hz"] = e1
            figures[f"{name}_{'fastener' if xi == 0 else 'midbay'}_error_200_500_hz"] = e2
            ax.set_title(f"{name}, {where} (x = {x + xi * s.track.fastener_spacing_m:.2f} m): "
                         f"error {100 * e1:.1f} % to 200 Hz, {100 * e2:.1f} % to 500 Hz", fontsize=8)
            ax.set_ylabel("|receptance| at the rail head (m/N)")
            ax.grid(True, which="both", alpha=0.3)
            if d == 1:
                ax.set_xlabel("frequency (Hz)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Rail-head point receptance, CRTS II slab track on the 32 m box girders (sec43)")
    fig.tight_layout()
    fig.savefig(out / ("track_receptance_smoke.png" if smoke else "track_receptance.png"), dpi=130,
                metadata={"Software": None})
    plt.close(fig)
    figures["static_vertical_flexibility_full_m_per_N"] = float(full[0, 0, 1].real)
    figures["static_vertical_flexibility_modal_only_m_per_N"] = float(modal_only[0, 0, 1].real)
    return figures


if __name__ == "__main__":
    workflow_main(run, __doc__, HERE.parent / "results")
