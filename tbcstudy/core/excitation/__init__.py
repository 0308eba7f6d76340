"""Excitations of the train-track-bridge system: rail irregularity and ground motion (seed Sec. 2.6-2.7).

* :mod:`.irregularity` -- German track spectra, harmonic synthesis, :class:`IrregularityProfile` (the
  solver-facing grid table) and :class:`Irregularity` (a run's irregularity, ``.profile()``).
* :mod:`.ground_motion` -- Clough-Penzien spectra, envelope, PGA scaling, baseline correction, records and a
  shaking-rig sine; the excitation family (``EXCITATIONS``: Clough-Penzien, record, sine, none), each a frozen
  object validated at construction whose ``motion(t)`` is its ground motion on a time axis.
* :mod:`.records` -- PEER .AT2 and two-column CSV readers (and an .AT2 writer).
* :mod:`.spectral` -- the one PSD convention (one-sided in angular frequency) and the FFT-grid synthesis.
"""

from tbcstudy.core.excitation.ground_motion import (
    COMPONENTS,
    EXCITATION_MODELS,
    EXCITATIONS,
    CloughPenzien,
    CloughPenzienEnvelope,
    CloughPenzienExcitation,
    GroundMotion,
    NoExcitation,
    RecordExcitation,
    SineExcitation,
    Site,
    clough_penzien_motion,
    clough_penzien_psd,
    clough_penzien_record,
    envelope,
    ground_motion_for,
    record_motion,
    sine_motion,
)
from tbcstudy.core.excitation.irregularity import (
    GermanPSD,
    Irregularity,
    IrregularityProfile,
    interpolate_table,
    irregularity_profile,
    make_profile,
)
from tbcstudy.core.excitation.records import Record, read_at2, read_csv, read_record, write_at2

__all__ = [
    "COMPONENTS", "EXCITATIONS", "EXCITATION_MODELS", "CloughPenzien", "CloughPenzienEnvelope",
    "CloughPenzienExcitation", "GermanPSD", "GroundMotion", "Irregularity", "IrregularityProfile", "NoExcitation",
    "Record", "RecordExcitation", "SineExcitation", "Site", "clough_penzien_motion", "clough_penzien_psd",
    "clough_penzien_record", "envelope", "ground_motion_for", "interpolate_table", "irregularity_profile",
    "make_profile", "read_at2", "read_csv", "read_record", "record_motion", "sine_motion", "write_at2",
]
