"""Measured FRFs and time records: the :class:`MeasuredFRF` result, readers and writers.

Data flow: a test file (UFF/UNV dataset 58, CSV, npz/npy, or a LabVIEW ``.lvm`` time record)
→ :class:`MeasuredFRF` (H[f, out, in], as :class:`windmill_fe.results.FRF`) → modal
extraction (:mod:`.extraction`) and correlation/updating.

Conventions (labels, direction signs, errors): :mod:`.measured_frf`.

Modules: :mod:`.measured_frf` (the :class:`MeasuredFRF` type, :class:`MeasurementError`,
:func:`relabel`), :mod:`.frf_files` (FRF file readers and writers), :mod:`.time_records`
(:class:`TimeRecord`, the ``.lvm`` reader); every name is importable from here too.
"""
from windmill_fe.updating.frf_files import (read_csv, read_frf, read_npy, read_npz,  # noqa: F401
                                            read_uff, write_csv, write_uff)
from windmill_fe.updating.measured_frf import MeasuredFRF, MeasurementError, relabel  # noqa: F401
from windmill_fe.updating.time_records import TimeRecord, read_lvm  # noqa: F401

__all__ = ["MeasuredFRF", "MeasurementError", "TimeRecord", "read_frf", "read_uff", "write_uff",
           "relabel",
           "read_csv", "write_csv", "read_npz", "read_npy", "read_lvm"]
