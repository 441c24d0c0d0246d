"""Measured FRFs and time records: the :class:`MeasuredFRF` result, readers and writers.

Data flow: a test file (UFF/UNV dataset 58, CSV, npz/npy, or a LabVIEW ``.lvm`` time record)
→ :class:`MeasuredFRF` (H[f, out, in], as :class:`windmill_fe.results.FRF`) → modal
extraction (:mod:`.extraction`) and correlation/updating.

Conventions. ``outputs`` / ``inputs`` are (node, DOF) labels exactly like an FE
:class:`~windmill_fe.results.FRF` (DOF ``"ux" … "rz"`` in the global axes), so a measured and
a computed FRF can be compared entry by entry. A file's direction sign (UFF ``-3`` = −Z) is
folded into H on reading, so H is always per positive DOF; ``directions`` keeps what the file
said for each output (``"+uz"``, ``"-uz"`` …) and :func:`write_uff` writes it back.

Every fault in a file raises :class:`MeasurementError` (a ValueError) naming the file and the
fault: what was expected and what was found.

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
