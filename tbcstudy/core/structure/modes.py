"""Natural frequencies and short descriptions of the track-bridge modes (``tbcstudy modes --part bridge``)."""

from __future__ import annotations

import numpy as np

from tbcstudy.core.model.parts import TrackBridge
from tbcstudy.core.structure.assemble import build_structure
from tbcstudy.core.structure.mesh import PART_CODE
from tbcstudy.core.structure.modal import _full, eigen

_DIR = {0: "longitudinal", 1: "lateral", 2: "vertical", 3: "torsion", 4: "rotation", 5: "rotation"}


def describe_mode(structure, phi_full: np.ndarray) -> str:
    """A short description from the kinetic-energy distribution of a mass-normalised mode shape (n_dof,)."""
    e = phi_full * (structure.M @ phi_full)
    total = e.sum()
    if total <= 0:
        return "mode"
    e = e / total
    part = np.repeat(structure.mesh.node_part, 6)
    kind = np.tile(np.arange(6), len(structure.mesh.node_part))
    girder = part == PART_CODE["girder"]
    pier = part == PART_CODE["pier"]
    track = (part == PART_CODE["rail_left"]) | (part == PART_CODE["rail_right"]) | (part == PART_CODE["slab"])
    share = {"girder": e[girder].sum(), "pier": e[pier].sum(), "track": e[track].sum()}

    def dominant(mask, kinds=(0, 1, 2, 3)):
        s = [e[mask & (kind == k)].sum() for k in kinds]
        return kinds[int(np.argmax(s))]

    if share["track"] > 0.5:
        rails = (part == PART_CODE["rail_left"]) | (part == PART_CODE["rail_right"])
        who = "rail" if e[rails].sum() > e[part == PART_CODE["slab"]].sum() else "slab"
        d = dominant(track)
        return f"track {who} {'roll' if d == 3 else _DIR[d]}"
    if share["pier"] > 0.35:
        d = dominant(pier, (0, 1, 2))
        return f"pier {_DIR[d]}"
    d = dominant(girder)
    if d == 3:
        return "girder torsion"
    # bending order: sign changes of the nodal displacement along the span carrying the most energy;
    # a girder translating almost rigidly on its supports is a pier (or bearing) mode
    best, order, rigid = -1.0, 1, False
    for nodes in structure.mesh.girder_nodes:
        dofs = 6 * nodes + (1 if d == 0 else d)
        en = e[6 * nodes + d].sum()
        if en > best:
            u = phi_full[6 * nodes + d]
            big = np.abs(u) > 0.05 * np.max(np.abs(u)) if np.any(u) else np.zeros_like(u, bool)
            order = int(np.count_nonzero(np.diff(np.sign(u[big])))) + 1
            rigid = bool(np.all(big)) and order == 1 and np.min(np.abs(u)) > 0.5 * np.max(np.abs(u))
            best = en
    del dofs
    if d in (0, 1) and (rigid or d == 0):
        return f"{'pier' if share['pier'] > 0.02 else 'bearing'} {_DIR[d]}"
    return f"girder {_DIR[d]} bending {order}"


def structure_modes(structure, n: int = 10):
    """(frequencies_hz (n,), descriptions list[str]) of the n lowest modes of a built structure."""
    om, phf = eigen(structure, n)
    phi = _full(structure, phf)
    return om / (2 * np.pi), [describe_mode(structure, phi[:, k]) for k in range(phi.shape[1])]


def bridge_modes(tb: TrackBridge, n: int = 10):
    """(frequencies_hz ndarray (n,), descriptions list[str]) of the track-bridge system ``tb``
    (``build_model(scenario).structure``)."""
    return structure_modes(build_structure(tb), n)
