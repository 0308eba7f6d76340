"""The output schema: one place that declares every output variable's dims, units and long name.

Conversion (``tbcstudy.data.convert``) writes these as CF attributes; plots read axis labels from here.
Add a variable here before any module produces it.
"""

from __future__ import annotations

from dataclasses import dataclass

from tbcstudy.core.response import STORE_CODES, RunStatus
from tbcstudy.core.response import is_finished as _is_finished


@dataclass(frozen=True)
class VariableSpec:
    name: str
    dims: tuple[str, ...]
    units: str
    long_name: str
    dtype: str = "float64"
    comment: str = ""

    def attrs(self) -> dict[str, str]:
        out = {"units": self.units, "long_name": self.long_name}
        if self.comment:
            out["comment"] = self.comment
        return out

    def label(self) -> str:
        """Axis label for plots, e.g. 'lateral wheel-rail relative displacement (m)'."""
        return f"{self.long_name} ({self.units})"


CONTACT_STATES = {0: "tread", 1: "flange", 2: "detached", 3: "climbing", 4: "derailed"}
# a study store's int8 run status (flag_values -> flag_meanings), from the one status vocabulary of the core
RUN_STATUS = {code: str(status) for status, code in STORE_CODES.items()}
# run status strings of a finished run: a derailment is a result (the run ended at the event), not a failure
FINISHED_STATUSES = tuple(str(s) for s in RunStatus if s.finished)
LWRRD_CENSORING = ("censored after a derailment: from the event on the derailed wheel's value is the derailment "
                   "threshold (indices.lwrrd_threshold_m; the true value is at least that), values the run did not "
                   "compute after the event are NaN; P(derailment) comes from the event (variable derailed, "
                   "summary_derailed), not from these values")

_SPECS = [
    # one deterministic run (INTERFACE.md "One run")
    # LWRRD counts only the travel beyond the flange clearance C_wr (seed eq. 45-47): 0 means "flange not reached"
    VariableSpec("lwrrd", ("time", "wheel"), "m",
                 "lateral wheel-rail relative displacement beyond the flange clearance (0 until flange contact)",
                 comment=LWRRD_CENSORING),
    VariableSpec("derailment_factor", ("time", "wheel"), "1",
                 "derailment factor Q/P (lateral over vertical wheel force; NaN while detached)"),
    VariableSpec("offload_factor", ("time", "wheel"), "1",
                 "offload factor (Pbar - P)/Pbar (> 0 unloaded, 1 detached, < 0 loaded above the axle mean)"),
    VariableSpec("wheel_normal_force", ("time", "wheel"), "N", "wheel-rail normal force"),
    VariableSpec("wheel_lateral_force", ("time", "wheel"), "N", "wheel-rail lateral force Q"),
    VariableSpec("wheel_vertical_force", ("time", "wheel"), "N", "wheel-rail vertical force P"),
    VariableSpec("contact_state", ("time", "wheel"), "1", "wheel-rail contact state (see flag_meanings)", "int8"),
    VariableSpec("carbody_acceleration", ("time", "vehicle", "direction"), "m s-2", "car-body acceleration"),
    VariableSpec("carbody_displacement", ("time", "vehicle", "direction"), "m", "car-body displacement"),
    VariableSpec("wheelset_lateral_displacement", ("time", "wheel"), "m", "wheelset lateral displacement"),
    VariableSpec("bridge_displacement", ("time", "span", "direction"), "m", "bridge midspan displacement"),
    VariableSpec("bridge_acceleration", ("time", "span", "direction"), "m s-2", "bridge midspan acceleration"),
    VariableSpec("ground_acceleration", ("time", "component"), "m s-2", "applied ground acceleration"),
    VariableSpec("secondary_lateral_displacement", ("time", "vehicle", "bogie"), "m",
                 "car-body lateral displacement relative to the bogie at the secondary bump stop"),
    VariableSpec("derailed", ("time",), "1", "train derailed (1 from the derailment event on, else 0)",
                 comment="the run ends at the event (summary_derailment_* attributes: wheel, time, mechanism); "
                         "its mean over runs is P(derailed by t)"),
    # inputs for inspection (INTERFACE.md "Inputs and modes")
    VariableSpec("acceleration", ("time", "component"), "m s-2", "ground acceleration"),
    VariableSpec("velocity", ("time", "component"), "m s-1", "ground velocity"),
    VariableSpec("displacement", ("time", "component"), "m", "ground displacement"),
    VariableSpec("vertical", ("x", "rail"), "m", "vertical rail irregularity"),
    VariableSpec("lateral", ("x", "rail"), "m", "lateral rail irregularity"),
    VariableSpec("vertical_profile", ("x",), "m", "vertical profile irregularity"),
    VariableSpec("alignment", ("x",), "m", "alignment irregularity"),
    VariableSpec("cross_level", ("x",), "rad", "cross-level irregularity"),
    VariableSpec("gauge", ("x",), "m", "gauge irregularity"),
    VariableSpec("frequency", ("mode",), "Hz", "natural frequency"),
    # per-wheel summary of one run (written by data.convert from the core's index summary)
    VariableSpec("lwrrd_first_crossing_s", ("wheel",), "s",
                 "first time LWRRD reaches the derailment threshold (NaN: never)"),
    VariableSpec("lwrrd_reduced_first_crossing_s", ("wheel",), "s",
                 "first time LWRRD reaches the reduced threshold (NaN: never)"),
    VariableSpec("lwrrd_peak_m", ("wheel",), "m", "peak LWRRD (beyond the flange clearance)",
                 comment=LWRRD_CENSORING),
    VariableSpec("qp_exceedance_count", ("wheel",), "1", "number of exceedances of the standard's Q/P limit"),
    VariableSpec("qp_exceedance_s", ("wheel",), "s", "time with |Q/P| above the standard's limit"),
    VariableSpec("qp_first_exceedance_s", ("wheel",), "s", "first time |Q/P| exceeds the standard's limit"),
    VariableSpec("qp_peak", ("wheel",), "1", "peak |Q/P| while in contact"),
    VariableSpec("qp_undefined_s", ("wheel",), "s", "time with Q/P undefined (wheel detached)"),
    VariableSpec("offload_exceedance_count", ("wheel",), "1", "number of exceedances of the offload limit"),
    VariableSpec("offload_exceedance_s", ("wheel",), "s", "time with the offload factor above the standard's limit"),
    VariableSpec("offload_first_exceedance_s", ("wheel",), "s", "first time the offload factor exceeds the limit"),
    VariableSpec("offload_peak", ("wheel",), "1", "peak offload factor"),
    VariableSpec("detached_s", ("wheel",), "s", "time with the wheel detached (N = 0)"),
    VariableSpec("contact_losses", ("wheel",), "1", "number of contact losses"),
    # per-run intensity measures of the applied ground motion (core.simulate.intensity_measures)
    VariableSpec("pga_in_window_g", ("component",), "g",
                 "peak ground acceleration while the train is on the bridge"),
    VariableSpec("pga_record_g", ("component",), "g", "peak ground acceleration of the whole record"),
]

SPECS: dict[str, VariableSpec] = {s.name: s for s in _SPECS}

COORDS = {
    "time": ("s", "time"),
    "rail": ("1", "rail (left, right)"),
    "component": ("1", "ground motion component"),
    "x": ("m", "distance along the line"),
    "mode": ("1", "mode number"),
    # appended: the other coordinates of a run and of a study store, so that every variable has units and a name
    "wheel": ("1", "wheel index (2 * wheelset + side)"),
    "wheel_vehicle": ("1", "car of the wheel (0 = leading)"),
    "wheelset": ("1", "wheelset within its car"),
    "side": ("1", "side of the wheel (left, right)"),
    "vehicle": ("1", "car index (0 = leading)"),
    "vehicle_type": ("1", "library name of the car"),
    "direction": ("1", "direction (lateral, vertical)"),
    "span": ("1", "span number"),
    "run": ("1", "run index"),
    "design": ("1", "design the runs come from (pem: point estimates, mc: Monte Carlo)"),
    "point": ("1", "where the density is taken: at a time (t=...s) or of the whole-run peak"),
    "intensity": ("g", "lateral peak ground acceleration"),
}

# per-run bookkeeping of a study store (tbcstudy.study.store), and the keys of a scenario
RUN_SPECS = {
    "seed": ("1", "per-run seed (SeedSequence of the study seed)"),
    "run_key": ("1", "content hash of (scenario after overrides, version, seed, simulator)"),
    "weight": ("1", "design weight of the run (PEM weight; 1/n for Monte Carlo)"),
    "status": ("1", "run status (see flag_meanings)"),
    "reason": ("1", "why the run failed (empty if it did not)"),
    "run_seconds": ("s", "simulator wall time"),
    "attempts": ("1", "attempts made"),
    "runs_ok": ("1", "runs that finished ok"),
    "magnitude": ("1", "earthquake magnitude"),
}

# units read from the end of a scenario key's name (DESIGN.md: the unit is in the field name)
UNIT_SUFFIXES = {
    "_kmh": "km h-1", "_m_per_s": "m s-1", "_g": "g", "_m": "m", "_mm": "mm", "_s": "s", "_hz": "Hz",
    "_kn": "kN", "_n": "N", "_kg": "kg", "_km": "km", "_rad": "rad", "_deg": "degree",
}


def units_from_key(key: str) -> str | None:
    """Units of a dotted scenario key from its name ("train.speed_kmh" -> "km h-1",
    "earthquake.pga_g.lateral" -> "g"); None when the name does not say."""
    parts = key.lower().split(".")
    for part in reversed(parts):
        for suffix, units in UNIT_SUFFIXES.items():
            if part.endswith(suffix):
                return units
        if part in ("seed", "irregularity_seed", "spans", "friction", "damping_ratio", "points", "samples"):
            return "1"
    return None


def complete_attrs(ds, *, default_units: str | None = None):
    """Fill in missing ``units`` and ``long_name`` of every variable and coordinate of ``ds`` (in place; returns
    ``ds``) from the declarations above; attributes already present are kept. ``default_units`` is given to
    what is still unknown (e.g. "1" for a study's bookkeeping); None leaves it without."""
    for name, var in ds.variables.items():
        key = str(name)
        base = key.split("__")[0]
        units = long_name = None
        if base in SPECS:
            units, long_name = SPECS[base].units, SPECS[base].long_name
        elif base in COORDS:
            units, long_name = COORDS[base]
        elif base in RUN_SPECS:
            units, long_name = RUN_SPECS[base]
        elif "." in base:
            units, long_name = units_from_key(base), f"scenario key {base} of the run"
        else:  # e.g. a run coordinate named after its key (speed_kmh, pga_lateral_g): the name gives the unit
            units = units_from_key(base)
        if var.dtype.kind in "OUSTb" and units is None:
            units = "1"  # text and flags are dimensionless
        if "units" not in var.attrs and (units or default_units):
            var.attrs["units"] = units or default_units
        if "long_name" not in var.attrs and long_name:
            var.attrs["long_name"] = long_name
        elif "long_name" not in var.attrs:
            var.attrs["long_name"] = key.replace("_", " ")
    return ds


def spec(name: str) -> VariableSpec:
    try:
        return SPECS[name]
    except KeyError:
        raise KeyError(f"output variable {name!r} is not declared in tbcstudy.data.schema") from None


def inverse_units(units: str) -> str:
    """The unit of a density of a variable in ``units``: "m" -> "m-1", "m s-2" -> "m-1 s2", "1" -> "1"."""
    if units in ("", "1"):
        return "1"
    out = []
    for part in units.split():
        base = part.rstrip("-0123456789")
        exp = part[len(base):] or "1"
        inv = -int(exp)
        out.append(base if inv == 1 else f"{base}{inv}")
    return " ".join(out)


def is_finished(status: str) -> bool:
    """True for the status of a run that finished (ok, or derailed: a result), False for a failure."""
    return _is_finished(status)
