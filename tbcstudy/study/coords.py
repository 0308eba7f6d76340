"""The names of a store's per-run coordinates: rules on dotted scenario keys only (a leaf of the study layer).

In a store every value a run was given is a coordinate on ``run`` with a Python-identifier name and its
``units`` (:func:`coordinate_name`: ``train.speed_kmh`` -> ``speed_kmh``, ``earthquake.pga_g.lateral`` ->
``pga_lateral_g``, ``earthquake.seed`` -> ``earthquake_seed``), so that ``ds.sel``/``where``/``groupby`` work on
them. The study file's checks (:func:`tbcstudy.study.spec.check_coordinate_names`) and the store's coordinates
(:func:`tbcstudy.study.store.run_coordinates`) both follow these rules.
"""

from __future__ import annotations

import keyword

#: names of per-run variables of every method group, which a coordinate may not take
RESERVED = ("run", "time", "status", "reason", "run_key", "weight", "run_seconds", "attempts", "seed", "sample",
            "sweep_point")
#: single-part keys whose last part alone says too little (``earthquake.seed`` -> ``earthquake_seed``)
GENERIC_LEAVES = ("seed", "model", "start", "scheme", "standard", "tolerance", "overrides", "friction")
#: unit suffixes of scenario key names (DESIGN.md: the unit is in the name) -> CF units
UNIT_SUFFIXES = {"_m_per_s": "m s-1", "_kmh": "km h-1", "_kN": "kN", "_hz": "Hz", "_km": "km", "_kg": "kg",
                 "_Pa": "Pa", "_g": "g", "_m": "m", "_s": "s"}


def coordinate_name(dotted: str) -> str:
    """The Python-identifier name of a scenario key's coordinate: the key without its section, the unit suffix
    last (``earthquake.pga_g.lateral`` -> ``pga_lateral_g``, ``train.speed_kmh`` -> ``speed_kmh``), the section
    kept where the last part alone is generic (``earthquake.seed`` -> ``earthquake_seed``)."""
    section, *rest = dotted.split(".")
    if not rest:
        name = section
    elif len(rest) == 1:
        name = f"{section}_{rest[0]}" if rest[0] in GENERIC_LEAVES else rest[0]
    else:
        head, tail = rest[0], rest[1:]
        suffix = next((s for s in UNIT_SUFFIXES if head.endswith(s) and len(head) > len(s)), "")
        name = "_".join([head[: len(head) - len(suffix)], *tail]) + suffix if suffix else "_".join(rest)
    name = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return f"_{name}" if name[:1].isdigit() or keyword.iskeyword(name) else name


def coordinate_names(keys) -> dict[str, str]:
    """dotted key -> coordinate name for a set of keys; two keys that would share a name keep their sections
    (``earthquake.duration_s`` and ``solver.duration_s`` -> ``earthquake_duration_s``, ``solver_duration_s``)."""
    keys = list(dict.fromkeys(keys))
    names = {k: coordinate_name(k) for k in keys}
    counts: dict[str, int] = {}
    for n in names.values():
        counts[n] = counts.get(n, 0) + 1
    return {k: (coordinate_name(k.replace(".", "_", 1)) if counts[n] > 1 else n) for k, n in names.items()}


def units_of(name: str) -> str:
    """CF units of a coordinate from its name's unit suffix; "1" for a number without one (seeds, ratios)."""
    for suffix, units in UNIT_SUFFIXES.items():
        if name.endswith(suffix) and len(name) > len(suffix):
            return units
    return "1"
