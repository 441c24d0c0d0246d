"""Measured time records: :class:`TimeRecord` (sampled channels with units, SI conversion)
and the LabVIEW ``.lvm`` reader :func:`read_lvm` (the input of
:func:`~windmill_fe.updating.estimation.estimate_frf`). Faults raise
:class:`~windmill_fe.updating.measured_frf.MeasurementError` naming the file and the fault.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from windmill_fe.updating.measured_frf import MeasurementError

#: SI factor of time-record units (lower-case, as LabVIEW writes them)
_UNIT_SI = {"g": 9.80665, "m/s^2": 1.0, "m/s2": 1.0, "m/s²": 1.0, "mm/s^2": 1e-3,
            "n": 1.0, "newtons": 1.0, "newton": 1.0, "kn": 1e3, "m": 1.0, "mm": 1e-3,
            "um": 1e-6, "µm": 1e-6, "m/s": 1.0, "mm/s": 1e-3, "v": 1.0, "volts": 1.0}


@dataclass(eq=False)
class TimeRecord:
    """Sampled channels of one recording: ``dt`` [s]; ``channels`` name → samples (n,) in the
    file's units; ``units`` name → unit label ("g", "Newtons" …); ``t0`` [s]; ``source``."""

    dt: float
    channels: dict
    units: dict = field(default_factory=dict)
    t0: float = 0.0
    source: str = ""

    @property
    def n_samples(self) -> int:
        return len(next(iter(self.channels.values()))) if self.channels else 0

    @property
    def t(self) -> np.ndarray:
        """Sample times t0 + k dt [s]."""
        return self.t0 + self.dt * np.arange(self.n_samples)

    def channel_name(self, name: str) -> str:
        """The channel called ``name``: exact, else the one whose name starts with (or
        contains) it, case-insensitively; missing or ambiguous → MeasurementError."""
        if name in self.channels:
            return name
        low = name.lower()
        for test in (lambda c: c.lower() == low, lambda c: c.lower().startswith(low),
                     lambda c: low in c.lower()):
            hits = [c for c in self.channels if test(c)]
            if len(hits) == 1:
                return hits[0]
            if len(hits) > 1:
                raise MeasurementError(self.source, f"channel {name!r} is ambiguous: "
                                       f"{', '.join(map(repr, hits))}")
        raise MeasurementError(self.source, f"channel {name!r} missing; the record has "
                               f"{', '.join(map(repr, self.channels)) or 'no channels'}")

    def response_kind(self, name: str) -> str:
        """The FRF kind a response channel gives by its unit: acceleration → "accelerance",
        velocity → "mobility", displacement → "receptance"; other units → MeasurementError."""
        key = self.channel_name(name)
        unit = str(self.units.get(key, "")).strip().lower()
        kind = {"g": "accelerance", "m/s^2": "accelerance", "m/s2": "accelerance",
                "m/s²": "accelerance", "mm/s^2": "accelerance", "m/s": "mobility",
                "mm/s": "mobility", "m": "receptance", "mm": "receptance",
                "um": "receptance", "µm": "receptance"}.get(unit)
        if kind is None:
            raise MeasurementError(self.source, f"channel {key!r}: unit "
                                   f"{self.units.get(key)!r} is not an acceleration, velocity "
                                   "or displacement unit")
        return kind

    def si(self, name: str) -> np.ndarray:
        """Channel ``name`` converted to SI (g → m/s², kN → N, mm → m …)."""
        key = self.channel_name(name)
        unit = str(self.units.get(key, "")).strip()
        factor = _UNIT_SI.get(unit.lower())
        if factor is None:
            raise MeasurementError(self.source, f"channel {key!r}: unit {unit!r} unknown; "
                                   f"known: {', '.join(sorted(_UNIT_SI))}")
        return np.asarray(self.channels[key], float) * factor


#: separator names of the LabVIEW header ("Separator" line) → the character
_LVM_SEPARATORS = {"tab": "\t", "comma": ",", "semicolon": ";", "space": " "}
_LVM_END = "***End_of_Header***"


def _lvm_text(path) -> str:
    """The file's text: UTF-8 (with or without BOM), else Windows-1252 (LabVIEW's code page
    on Windows, e.g. a unit "µm"), which decodes any byte sequence."""
    raw = Path(path).read_bytes()
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        return raw.decode("cp1252", errors="replace")


def _lvm_numbers(path, block, sep, dec, cols, first_line):
    """Columns ``cols`` of the data rows ``block`` (list of str) as a float array (n_rows,
    len(cols)); an empty or non-numeric field becomes NaN. Fast path: ``numpy.loadtxt`` on the
    whole block; a block it refuses is parsed field by field (to locate the bad values)."""
    import io as _io
    text = "\n".join(block)
    if dec != ".":
        text = text.replace(dec, ".")
    try:
        a = np.loadtxt(_io.StringIO(text), delimiter=sep, usecols=cols, ndmin=2, dtype=float,
                       comments=None)
        if a.shape == (len(block), len(cols)):
            return a
    except ValueError:
        pass
    out = np.full((len(block), len(cols)), np.nan)
    for r, line in enumerate(block):  # fallback only, to put NaN where a field is bad
        fields = (line.replace(dec, ".") if dec != "." else line).split(sep)
        for j, c in enumerate(cols):
            if c < len(fields):
                try:
                    out[r, j] = float(fields[c])
                except ValueError:
                    pass
    return out


def _lvm_segments(path, lines):
    """Parse the text of an .lvm file (LabVIEW Measurement, text format, see
    https://www.ni.com/tutorial/4139/en/): the file header and each segment's header, channel
    names and data rows. Returns (file header dict, separator, decimal separator, segments);
    each segment a dict of its header fields (lists of strings per channel), ``names`` and
    ``rows`` (the data lines, unparsed) with ``first_line`` (1-based line number)."""
    if not lines or not lines[0].startswith("LabVIEW Measurement"):
        first = lines[0][:40] if lines else ""
        raise MeasurementError(path, f"line 1: not a LabVIEW measurement file (expected "
                               f"'LabVIEW Measurement', found {first!r})")
    sep = "\t"
    for line in lines[1:40]:
        if line.startswith("Separator") and len(line) > 9:
            sep = line[9]
            break
    header, k = {}, 1
    while k < len(lines) and not lines[k].startswith(_LVM_END):
        parts = lines[k].split(sep)
        if len(parts) >= 2 and parts[0]:
            header[parts[0]] = parts[1]
        k += 1
    if k == len(lines):
        raise MeasurementError(path, f"no '{_LVM_END}' line after the file header")
    named = _LVM_SEPARATORS.get(header.get("Separator", "").strip().lower())
    if named is not None and named != sep:
        raise MeasurementError(path, f"the header's Separator {header['Separator']!r} is not "
                               f"the character after 'Separator' ({sep!r})")
    dec = header.get("Decimal_Separator", ".").strip() or "."
    if dec == sep:
        raise MeasurementError(path, f"decimal separator {dec!r} equals the column separator")
    k += 1
    segments = []
    n = len(lines)

    def blank(line):
        return not line.strip(sep + " \r\n")

    while k < n:
        while k < n and blank(lines[k]):
            k += 1
        if k >= n:
            break
        seg, start = {}, k
        while k < n and not lines[k].startswith(_LVM_END):
            parts = lines[k].split(sep)
            if parts[0]:
                seg[parts[0]] = parts[1:]
            k += 1
        if k >= n:
            raise MeasurementError(path, f"line {start + 1}: segment {len(segments)} header has "
                                   f"no '{_LVM_END}' line")
        k += 1
        if "Channels" not in seg:
            raise MeasurementError(path, f"line {start + 1}: segment {len(segments)} header has "
                                   "no 'Channels' line")
        seg["names"] = None
        if k < n and lines[k].split(sep)[0] == "X_Value":
            seg["names"] = lines[k].split(sep)
            k += 1
        first = k
        while k < n and not blank(lines[k]):
            k += 1
        seg["rows"], seg["first_line"] = lines[first:k], first + 1
        segments.append(seg)
    return header, sep, dec, segments


def _lvm_values(path, seg, key, n_ch, dec, where):
    """The per-channel numbers of segment header line ``key`` (Delta_X, X0, Samples) as
    floats (n_ch,); an absent or empty field is NaN."""
    vals = [v.strip() for v in list(seg.get(key, []))[:n_ch]]
    out = np.full(n_ch, np.nan)
    for j, v in enumerate(vals):  # one value per channel
        if v:
            try:
                out[j] = float(v.replace(dec, ".") if dec != "." else v)
            except ValueError:
                raise MeasurementError(path, f"{where}: {key} value {v!r} is not a "
                                       "number") from None
    return out


def read_lvm(path, *, segment: int = 0) -> TimeRecord:
    """A LabVIEW measurement file (``.lvm``, text; any separator and decimal comma or point,
    as the header says): segment ``segment`` as a :class:`TimeRecord`.

    Parsed here with numpy (:func:`numpy.loadtxt` on the data rows): the file's text is the
    only thing read — never a cache beside it (``lvm_read.read`` unpickles any ``<file>.pkl``
    it finds, even with ``read_from_pickle=False``: code execution from a data file, issue 15).
    X columns (``X_Columns`` One or Multi) are dropped; a trailing ``Comment`` column is
    ignored. Every channel must share one Δt; NaNs, empty records or mismatched lengths
    raise :class:`MeasurementError` naming the file (and the line or channel)."""
    path = Path(path)
    if not path.is_file():
        raise MeasurementError(path, "file not found")
    try:
        text = _lvm_text(path)
    except OSError as exc:
        raise MeasurementError(path, f"cannot read the file ({exc.strerror or exc})") from None
    header, sep, dec, segments = _lvm_segments(path, text.splitlines())
    if not 0 <= segment < len(segments):
        raise MeasurementError(path, f"segment {segment} missing; the file has "
                               f"{len(segments)} segment(s)")
    s = segments[segment]
    where = f"segment {segment}"
    try:
        n_ch = int(str(s["Channels"][0]).strip())
    except (IndexError, ValueError):
        raise MeasurementError(path, f"{where}: 'Channels' is not a count "
                               f"({s['Channels'][:1]})") from None
    if n_ch < 1 or not s["rows"]:
        raise MeasurementError(path, f"{where}: no sampled data ({n_ch} channels, "
                               f"{len(s['rows'])} rows)")
    x_columns = str(header.get("X_Columns", "No")).strip().lower()
    cols = ([2 * c + 1 for c in range(n_ch)] if x_columns == "multi"
            else [1 + c for c in range(n_ch)])  # "No" still writes an empty first column
    width = len(s["rows"][0].split(sep))
    if width <= cols[-1]:
        raise MeasurementError(path, f"line {s['first_line']}: header announces {n_ch} "
                               f"channels, the data row has {max(width - 1, 0)} value column(s)")
    names = s["names"]
    names = ([names[c].strip() for c in cols] if names is not None and len(names) > cols[-1]
             else [f"channel {c + 1}" for c in range(n_ch)])
    if len(set(names)) != len(names):
        dup = next(a for a in names if names.count(a) > 1)
        raise MeasurementError(path, f"{where}: channel name {dup!r} appears twice")
    data = _lvm_numbers(path, s["rows"], sep, dec, cols, s["first_line"])
    dts = _lvm_values(path, s, "Delta_X", n_ch, dec, where)
    if not np.all(np.isfinite(dts)) or np.any(dts <= 0) or np.ptp(dts) > 1e-12 * dts.max():
        raise MeasurementError(path, f"channels need one positive Delta_X; found {dts.tolist()}")
    samples = _lvm_values(path, s, "Samples", n_ch, dec, where)
    samples = np.where(np.isfinite(samples), samples, data.shape[0])
    if np.any(samples != data.shape[0]):
        raise MeasurementError(path, f"header announces {samples.astype(int).tolist()} samples "
                               f"per channel; {data.shape[0]} rows were read (line "
                               f"{s['first_line']} on)")
    bad = ~np.isfinite(data)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise MeasurementError(path, f"channel {names[c]!r}: {int(bad[:, c].sum())} missing or "
                               f"non-numeric samples; first at sample {int(r)} (line "
                               f"{s['first_line'] + int(r)})")
    units = [str(u).strip() for u in list(s.get("Y_Unit_Label", []))[:n_ch]]
    units += [""] * (n_ch - len(units))
    x0 = _lvm_values(path, s, "X0", n_ch, dec, where)
    return TimeRecord(dt=float(dts[0]),
                      channels={n: data[:, k].copy() for k, n in enumerate(names)},
                      units=dict(zip(names, units)),
                      t0=float(x0[0]) if x0.size and np.isfinite(x0[0]) else 0.0,
                      source=str(path))


__all__ = ["TimeRecord", "read_lvm"]
