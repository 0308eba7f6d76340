"""Recorded ground motions: PEER NGA ``.AT2`` files and two-column CSV files.

``.AT2`` (PEER NGA flat file, one component per file)::

    PEER NGA STRONG MOTION DATABASE RECORD                      <- header line 1 (free text)
    IMPERIAL VALLEY 10/15/79 2316, EL CENTRO ARRAY #6, 230      <- header line 2 (event, station, component)
    ACCELERATION TIME HISTORY IN UNITS OF G                     <- header line 3 (unit)
    NPTS=  3930, DT=   .0100 SEC                                <- header line 4 (NGA-West2 style)
      .1234E-02  .2345E-02 ...                                  <- NPTS values, any number per line

The older NGA style writes line 4 as ``3930   0.0100   NPTS, DT``; both are read. Values are in g unless the
unit line names cm/s/s (gal) or m/s/s.

CSV: two columns, time (s) and acceleration in the unit the scenario states (``earthquake.record_unit``:
"g", "m/s2" or "cm/s2"); lines starting with ``#`` and a non-numeric header line are skipped; the time step may
vary (the record is resampled anyway).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tbcstudy.core.constants import G_M_PER_S2

UNIT_TO_M_PER_S2 = {"g": G_M_PER_S2, "m/s2": 1.0, "cm/s2": 0.01}

_NGA2 = re.compile(r"NPTS\s*=\s*(\d+)\s*,?\s*DT\s*=\s*([0-9.eE+-]+)", re.IGNORECASE)
_NGA1 = re.compile(r"^\s*(\d+)\s+([0-9.eE+-]+)\s+NPTS\s*,\s*DT", re.IGNORECASE)


class RecordError(ValueError):
    """A record file cannot be read; the message names the file and what is wrong."""


@dataclass(frozen=True)
class Record:
    """One recorded component: acceleration (m/s^2) at times (s), t[0] = 0."""

    t_s: np.ndarray
    acceleration_m_per_s2: np.ndarray
    source: str = ""
    header: tuple[str, ...] = ()

    @property
    def dt_s(self) -> float:
        return float(np.median(np.diff(self.t_s))) if self.t_s.size > 1 else 0.0

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])


def _at2_unit(line: str) -> float:
    u = line.upper().replace(" ", "")
    if "CM/S/S" in u or "CM/S2" in u or "CM/SEC/SEC" in u or "GAL" in u:
        return 0.01
    if "M/S/S" in u or "M/S2" in u or "M/SEC/SEC" in u:
        return 1.0
    return G_M_PER_S2


def read_at2(path: str | Path) -> Record:
    """Read a PEER NGA .AT2 file -> :class:`Record` in m/s^2."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise RecordError(f"{path}: cannot be read ({exc.strerror})") from None
    if len(lines) < 5:
        raise RecordError(f"{path}: too short for a PEER .AT2 file (4 header lines, then values)")
    npts = dt = None
    for i in range(min(len(lines), 6)):
        m = _NGA2.search(lines[i]) or _NGA1.search(lines[i])
        if m:
            npts, dt, data_start = int(m.group(1)), float(m.group(2)), i + 1
            unit_line = " ".join(lines[:i])
            break
    if npts is None:
        raise RecordError(f"{path}: no 'NPTS=..., DT=...' line among the first header lines")
    if not dt > 0.0:
        raise RecordError(f"{path}: DT = {dt} must be > 0")
    try:
        values = np.array(" ".join(lines[data_start:]).split(), dtype=float)
    except ValueError as exc:
        raise RecordError(f"{path}: non-numeric value in the data block ({exc})") from None
    if values.size < npts:
        raise RecordError(f"{path}: NPTS = {npts} but only {values.size} values")
    acc = values[:npts] * _at2_unit(unit_line)
    return Record(np.arange(npts) * dt, acc, str(path), tuple(lines[:data_start]))


def write_at2(path: str | Path, acceleration_g, dt_s: float, *, title: str = "tbcstudy record",
              per_line: int = 5, digits: int = 7) -> Path:
    """Write acceleration (in g) as a PEER NGA-West2 style .AT2 file, values as ``%.{digits}E``."""
    path = Path(path)
    a = np.asarray(acceleration_g, dtype=float).ravel()
    rows = ["PEER NGA STRONG MOTION DATABASE RECORD", title, "ACCELERATION TIME HISTORY IN UNITS OF G",
            f"NPTS={a.size:8d}, DT={dt_s:14.10g} SEC"]
    for i in range(0, a.size, per_line):
        rows.append("".join(f"{v:{digits + 8}.{digits}E}" for v in a[i:i + per_line]))
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def read_csv(path: str | Path, unit: str) -> Record:
    """Read a two-column CSV (time s, acceleration in ``unit``) -> :class:`Record` in m/s^2."""
    path = Path(path)
    if unit not in UNIT_TO_M_PER_S2:
        raise RecordError(f"{path}: unit {unit!r}; allowed: {', '.join(UNIT_TO_M_PER_S2)}")
    try:
        text = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise RecordError(f"{path}: cannot be read ({exc.strerror})") from None
    rows = []
    for n, line in enumerate(text, 1):
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        parts = [p for p in re.split(r"[,;\s]+", s) if p]
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            if rows:
                raise RecordError(f"{path}:{n}: non-numeric row {line!r}") from None
            continue  # a header line before the data
        if len(vals) < 2:
            raise RecordError(f"{path}:{n}: expected two columns (time s, acceleration), got {line!r}")
        rows.append(vals[:2])
    if len(rows) < 2:
        raise RecordError(f"{path}: fewer than two data rows")
    data = np.array(rows)
    t, a = data[:, 0], data[:, 1]
    if np.any(np.diff(t) <= 0.0):
        raise RecordError(f"{path}: the time column must increase strictly")
    return Record(t - t[0], a * UNIT_TO_M_PER_S2[unit], str(path), ())


def read_record(path: str | Path, unit: str = "g") -> Record:
    """A .AT2 file (by extension, any case) or a two-column CSV in ``unit``."""
    path = Path(path)
    if path.suffix.upper() == ".AT2":
        return read_at2(path)
    return read_csv(path, unit)


def resample(record: Record, tau: np.ndarray) -> np.ndarray:
    """Acceleration at record times ``tau`` (s, from the record's start) by linear interpolation; 0 outside."""
    return np.interp(tau, record.t_s, record.acceleration_m_per_s2, left=0.0, right=0.0)
