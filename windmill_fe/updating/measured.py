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
"""
from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import ClassVar

import numpy as np

from windmill_fe.results import FRF, _KIND_POWER

#: UFF direction code (abs) → DOF name
_UFF_DOF = {1: "ux", 2: "uy", 3: "uz", 4: "rx", 5: "ry", 6: "rz"}
_DOF_UFF = {v: k for k, v in _UFF_DOF.items()}
#: UFF "specific data type" of the ordinate (response) → FRF kind, and back
_UFF_KIND = {8: "receptance", 11: "mobility", 12: "accelerance"}
_KIND_UFF = {v: k for k, v in _UFF_KIND.items()}
#: SI factor of time-record units (lower-case, as LabVIEW writes them)
_UNIT_SI = {"g": 9.80665, "m/s^2": 1.0, "m/s2": 1.0, "m/s²": 1.0, "mm/s^2": 1e-3,
            "n": 1.0, "newtons": 1.0, "newton": 1.0, "kn": 1e3, "m": 1.0, "mm": 1e-3,
            "um": 1e-6, "µm": 1e-6, "m/s": 1.0, "mm/s": 1e-3, "v": 1.0, "volts": 1.0}


class MeasurementError(ValueError):
    """A measured-data file or signal is faulty: ``file`` (may be "") and ``fault``."""

    def __init__(self, file, fault: str):
        self.file, self.fault = str(file) if file else "", fault
        super().__init__(f"{self.file}: {fault}" if self.file else fault)


# ============================================================================ MeasuredFRF

def _dofs(v):
    return [(int(n), str(d)) for n, d in v]


@dataclass(eq=False)
class MeasuredFRF(FRF):
    """Measured FRFs H[f, out, in] at ``frequencies`` [Hz] (see :class:`FRF`), plus

    ``coherence`` (same shape as H, real in [0, 1], or None); ``coordinates`` (n_out, 3) [m]
    of the response points or None; ``directions`` the file's signed direction of each output
    (``"+uz"`` …, or None: all positive); ``source`` the file it came from; ``estimator``
    ("H1", "H2", "" if unknown); ``n_averages`` the number of averaged records; and
    ``window_tau`` [s] the time constant of an exponential window w(t) = exp(−(t − t0)/τ) applied
    to force and response (0: none). That window moves every pole by exactly −1/τ along the
    real axis, H_w(ω) = H(ω − i/τ), so :func:`~windmill_fe.updating.extraction.extract_modes`
    adds 1/τ back to Re λ.
    """

    coherence: np.ndarray | None = None
    coordinates: np.ndarray | None = None
    directions: list | None = None
    source: str = ""
    estimator: str = ""
    n_averages: int = 1
    window_tau: float = 0.0

    _arrays: ClassVar = ("frequencies", "H", "coherence", "coordinates")
    _decode: ClassVar = {"inputs": _dofs, "outputs": _dofs}

    def __post_init__(self):
        self.frequencies = np.asarray(self.frequencies, dtype=float)
        self.H = np.asarray(self.H)
        if self.H.ndim != 3 or self.H.shape[0] != self.frequencies.shape[0]:
            raise MeasurementError(self.source, f"H must have shape (n_freq, n_out, n_in) with "
                                   f"n_freq = {self.frequencies.shape[0]}; found {self.H.shape}")
        self.inputs, self.outputs = _dofs(self.inputs), _dofs(self.outputs)
        if self.H.shape[1:] != (len(self.outputs), len(self.inputs)):
            raise MeasurementError(self.source, f"H has {self.H.shape[1]} outputs × "
                                   f"{self.H.shape[2]} inputs but {len(self.outputs)} output "
                                   f"and {len(self.inputs)} input labels were given")
        if self.kind not in _KIND_POWER:
            raise MeasurementError(self.source, f"unknown FRF kind {self.kind!r}; expected one "
                                   f"of {', '.join(_KIND_POWER)}")
        if self.coherence is not None:
            self.coherence = np.asarray(self.coherence, dtype=float)
            if self.coherence.shape != self.H.shape:
                raise MeasurementError(self.source, f"coherence shape {self.coherence.shape} "
                                       f"differs from H shape {self.H.shape}")
        if self.coordinates is not None:
            self.coordinates = np.asarray(self.coordinates, dtype=float)
            if self.coordinates.shape != (len(self.outputs), 3):
                raise MeasurementError(self.source, f"coordinates must be (n_out, 3) = "
                                       f"({len(self.outputs)}, 3); found "
                                       f"{self.coordinates.shape}")
        if self.directions is not None:
            self.directions = [str(d) for d in self.directions]
            if len(self.directions) != len(self.outputs):
                raise MeasurementError(self.source, f"{len(self.directions)} directions for "
                                       f"{len(self.outputs)} outputs")
        _check_finite(self.frequencies, self.H, self.source)

    @classmethod
    def from_frf(cls, frf: FRF, **kw) -> "MeasuredFRF":
        """A MeasuredFRF holding the values of any :class:`FRF` (e.g. ``linear.frf``)."""
        base = dict(frequencies=np.array(frf.frequencies, float), H=np.array(frf.H),
                    kind=frf.kind, inputs=list(frf.inputs), outputs=list(frf.outputs),
                    method=kw.pop("method", getattr(frf, "method", "measured")),
                    speed=float(getattr(frf, "speed", 0.0)))
        for name in ("coherence", "coordinates", "directions", "source", "estimator",
                     "n_averages", "window_tau"):
            if hasattr(frf, name):
                base[name] = getattr(frf, name)
        base.update(kw)
        return cls(**base)

    def _with(self, **kw) -> "MeasuredFRF":
        d = {f.name: getattr(self, f.name) for f in fields(self)}
        d.update(kw)
        return type(self)(**d)

    def to(self, kind: str) -> "MeasuredFRF":
        """The same measurement as another kind (factor (iω)^p per step, see :meth:`FRF.to`);
        coherence, coordinates and metadata are kept (coherence does not depend on kind)."""
        base = FRF.to(self, kind)
        return self._with(H=base.H, kind=kind, frequencies=self.frequencies.copy())

    def band(self, fmin: float | None = None, fmax: float | None = None) -> "MeasuredFRF":
        """The lines with fmin ≤ f ≤ fmax [Hz]."""
        f = self.frequencies
        keep = np.ones(f.shape, bool)
        if fmin is not None:
            keep &= f >= fmin
        if fmax is not None:
            keep &= f <= fmax
        if keep.sum() < 2:
            raise MeasurementError(self.source, f"band [{fmin}, {fmax}] Hz holds fewer than "
                                   f"2 of the lines ({f[0]:.6g} … {f[-1]:.6g} Hz)")
        coh = None if self.coherence is None else self.coherence[keep]
        return self._with(frequencies=f[keep], H=self.H[keep], coherence=coh)


def relabel(frf: FRF, outputs, inputs) -> "MeasuredFRF":
    """``frf`` with its k-th output (input) placed on the model DOF of ``outputs[k]``
    (``inputs[k]``): objects with ``node``, ``dof``, ``sign`` (a
    :class:`~windmill_fe.updating.parameters.MeasuredChannel`), the signs folded into H
    (H_model = s_out s_in H_file), ``directions`` the positive model DOFs. The counts must
    match the file's (MeasurementError naming both)."""
    m = frf if isinstance(frf, MeasuredFRF) else MeasuredFRF.from_frf(frf)
    outputs, inputs = list(outputs), list(inputs)
    if len(outputs) != len(m.outputs) or len(inputs) != len(m.inputs):
        raise MeasurementError(m.source, f"the measurement map gives {len(outputs)} output(s) "
                               f"and {len(inputs)} input(s); the file has {len(m.outputs)} "
                               f"output(s) ({_names(m.outputs)}) and {len(m.inputs)} input(s) "
                               f"({_names(m.inputs)})")
    so = np.array([float(c.sign) for c in outputs])
    si = np.array([float(c.sign) for c in inputs])
    H = np.asarray(m.H) * so[None, :, None] * si[None, None, :]
    return m._with(H=H, outputs=[(int(c.node), str(c.dof)) for c in outputs],
                   inputs=[(int(c.node), str(c.dof)) for c in inputs],
                   directions=[f"+{c.dof}" for c in outputs])


def _names(labels):
    return ", ".join(f"{n}:{d}" for n, d in labels)


def _check_finite(freq, H, source, what=""):
    """NaN/inf in the frequency axis or H → MeasurementError naming the first bad entry."""
    if not np.all(np.isfinite(freq)):
        k = int(np.flatnonzero(~np.isfinite(freq))[0])
        raise MeasurementError(source, f"{what}frequency axis has a non-finite value at line "
                               f"{k} ({freq[k]})")
    bad = ~np.isfinite(H)
    if bad.any():
        k, o, i = (int(v) for v in np.argwhere(bad)[0])
        raise MeasurementError(source, f"{what}H has {int(bad.sum())} NaN/inf values; first "
                               f"at {freq[k]:.6g} Hz (line {k}), output {o}, input {i}")
    if freq.size > 1 and not np.all(np.diff(freq) > 0):
        k = int(np.flatnonzero(np.diff(freq) <= 0)[0])
        raise MeasurementError(source, f"{what}frequency axis is not strictly increasing at "
                               f"line {k + 1} ({freq[k]:.6g} → {freq[k + 1]:.6g} Hz)")


# ============================================================================ dispatch

def read_frf(path, **kw) -> MeasuredFRF:
    """Read measured FRFs from ``path`` by suffix: ``.uff``/``.unv`` (:func:`read_uff`),
    ``.csv`` (:func:`read_csv`), ``.npz`` (:func:`read_npz`), ``.npy`` (:func:`read_npy`).
    Keyword arguments go to that reader."""
    path = Path(path)
    readers = {".uff": read_uff, ".unv": read_uff, ".csv": read_csv, ".npz": read_npz,
               ".npy": read_npy}
    suffix = path.suffix.lower()
    if suffix == ".lvm":
        raise MeasurementError(path, "a LabVIEW .lvm file holds time records, not FRFs: "
                               "estimate them with updating.extraction.frf_from_lvm (force "
                               "and response channels on model DOFs) or frf_from_impact_lvm")
    if suffix not in readers:
        raise MeasurementError(path, f"unknown FRF file type {path.suffix!r}; expected one of "
                               f"{', '.join(readers)}")
    if not path.is_file():
        raise MeasurementError(path, "file not found")
    return readers[suffix](path, **kw)


def _grid(path, entries, what="FRF"):
    """Arrange per-pair records into H[f, out, in]. ``entries``: list of dicts with
    out, in (labels), x (frequency axis), data (complex), where (description for messages).
    Every (out, in) combination must be present exactly once, on one frequency axis."""
    outs, ins = [], []
    for e in entries:
        if e["out"] not in outs:
            outs.append(e["out"])
        if e["in"] not in ins:
            ins.append(e["in"])
    x0 = entries[0]["x"]
    for e in entries[1:]:
        if e["x"].shape != x0.shape or not np.array_equal(e["x"], x0):
            n0, n1 = x0.size, e["x"].size
            detail = (f"{n1} lines {e['x'][0]:.6g}…{e['x'][-1]:.6g} Hz" if n1 else "no lines")
            raise MeasurementError(path, f"mismatched frequency axes: {e['where']} has "
                                   f"{detail}, {entries[0]['where']} has {n0} lines "
                                   f"{x0[0]:.6g}…{x0[-1]:.6g} Hz; all {what}s of one file "
                                   "must share one axis")
    H = np.full((x0.size, len(outs), len(ins)), np.nan + 0j)
    seen = np.zeros((len(outs), len(ins)), bool)
    for e in entries:
        o, i = outs.index(e["out"]), ins.index(e["in"])
        if seen[o, i]:
            raise MeasurementError(path, f"{what} output {e['out']} / input {e['in']} appears "
                                   f"twice (again in {e['where']})")
        seen[o, i] = True
        H[:, o, i] = e["data"]
    if not seen.all():
        o, i = np.argwhere(~seen)[0]
        raise MeasurementError(path, f"missing {what}: output {outs[o]} / input {ins[i]} "
                               f"(the file has {int(seen.sum())} of the {seen.size} "
                               "output × input pairs)")
    return x0, H, outs, ins


# ============================================================================ UFF 58

def _uff_dof(code, path, where):
    c = int(code)
    if abs(c) not in _UFF_DOF:
        raise MeasurementError(path, f"{where}: direction code {c} is not one of ±1…±6 "
                               "(X, Y, Z, RX, RY, RZ)")
    return _UFF_DOF[abs(c)], (1.0 if c > 0 else -1.0)


def _check_uff_complete(path):
    """A universal file is a sequence of datasets, each between two lines ``-1``: an odd
    number of delimiters or data after the last one is a truncated file (pyuff silently drops
    the incomplete last dataset, e.g. 2 of 5 channels from a half-written file, issue 15.4).
    MeasurementError naming the file, the incomplete dataset (its number, type and first
    line) and how many complete ones precede it."""
    try:
        lines = path.read_bytes().split(b"\n")
    except OSError as exc:
        raise MeasurementError(path, f"cannot read the file ({exc.strerror or exc})") from None
    delim = [k for k, ln in enumerate(lines) if ln.strip() == b"-1"]
    last = max((k for k, ln in enumerate(lines) if ln.strip()), default=-1)
    if len(delim) % 2 == 0 and (not delim or last == delim[-1]):
        return
    if len(delim) % 2 == 0:     # text after the last closing delimiter: a dataset without "-1"
        opening = delim[-1] + 1 if delim else 0
        while opening < len(lines) and not lines[opening].strip():
            opening += 1
        kind_line = lines[opening].strip() if opening < len(lines) else b""
    else:                       # an opening delimiter without its closing one
        opening = delim[-1]
        kind_line = lines[opening + 1].strip() if opening + 1 < len(lines) else b""
    n_complete = len(delim) // 2
    kind = kind_line.decode("latin-1")[:6] or "?"
    rec6 = lines[opening + 7].decode("latin-1") if opening + 7 < len(lines) else ""
    channel = ""
    if kind.startswith("58") and len(rec6) >= 55:   # record 6: response node (I10) and dir (I4)
        try:
            channel = f", response node {int(rec6[41:51])} direction {int(rec6[51:55])}"
        except ValueError:
            pass
    raise MeasurementError(path, f"truncated universal file: dataset #{n_complete + 1} (type "
                           f"{kind}{channel}, from line {opening + 1}) has no closing '-1' "
                           f"line; the file holds {n_complete} complete dataset(s) before "
                           "it — a partial file (interrupted copy or export?) is not used")


def read_uff(path, *, kind: str | None = None) -> MeasuredFRF:
    """FRFs from a universal file: every dataset 58 with function type 4 (FRF) becomes one
    (response node/direction, reference node/direction) entry of H; datasets 58 of type 6
    (coherence) fill ``coherence``; nodes of dataset 15 or 2411 give ``coordinates``.

    ``kind`` is taken from the ordinate's specific data type (8 displacement → receptance,
    11 velocity → mobility, 12 acceleration → accelerance); pass ``kind`` when the file
    leaves it unknown (0). Direction signs are folded into H (see the module notes).
    """
    import pyuff

    path = Path(path)
    _check_uff_complete(path)
    try:
        uff = pyuff.UFF(str(path))
        types = [int(t) for t in uff.get_set_types()]
    except Exception as exc:
        raise MeasurementError(path, f"not a readable universal file ({exc})") from None
    if 58 not in types:
        found = ", ".join(str(t) for t in sorted(set(types))) or "none"
        raise MeasurementError(path, f"no dataset 58 (function at nodal DOF) in this universal "
                               f"file; datasets found: {found}")
    try:
        sets = uff.read_sets()
    except Exception as exc:
        raise MeasurementError(path, f"universal file could not be parsed ({exc})") from None
    sets = [sets] if isinstance(sets, dict) else list(sets)
    frf_entries, coh_entries, coords, kinds = [], [], {}, set()
    for n, s in enumerate(sets):
        t = int(s.get("type", -1))
        if t == 15 or t == 2411:
            xyz = (np.column_stack([s["x"], s["y"], s["z"]]) if "x" in s
                   else np.asarray(s.get("coordinates")).reshape(-1, 3))
            coords.update({int(k): np.asarray(c, float)
                           for k, c in zip(s["node_nums"], xyz)})
            continue
        if t != 58:
            continue
        where = f"dataset 58 #{n + 1} (response node {s.get('rsp_node')})"
        n_pts, n_read = s.get("num_pts"), len(np.atleast_1d(s.get("data", [])))
        if n_pts is not None and int(n_pts) != n_read:
            raise MeasurementError(path, f"{where}: incomplete: its header announces "
                                   f"{int(n_pts)} values, {n_read} were read")
        ftype = int(s.get("func_type", -1))
        if ftype not in (4, 6):
            names = {0: "general", 1: "time response", 2: "auto spectrum", 3: "cross spectrum",
                     5: "transmissibility", 7: "auto correlation", 8: "cross correlation",
                     9: "power spectral density"}
            raise MeasurementError(path, f"{where}: function type {ftype} "
                                   f"({names.get(ftype, 'unknown')}) is not an FRF (4) or a "
                                   "coherence (6)")
        out_dof, s_out = _uff_dof(s["rsp_dir"], path, where)
        in_dof, s_in = _uff_dof(s["ref_dir"], path, where)
        e = {"out": (int(s["rsp_node"]), out_dof), "in": (int(s["ref_node"]), in_dof),
             "x": np.asarray(s["x"], float), "where": where, "sign": f"{'+' if s_out > 0 else '-'}{out_dof}"}
        data = np.asarray(s["data"])
        if ftype == 4:
            e["data"] = data.astype(complex) * (s_out * s_in)
            kinds.add(_UFF_KIND.get(int(s.get("ordinate_spec_data_type", 0)), None))
            frf_entries.append(e)
        else:
            e["data"] = np.abs(data).astype(float)
            coh_entries.append(e)
    if not frf_entries:
        raise MeasurementError(path, "datasets 58 found, but none holds an FRF (function "
                               "type 4)")
    freq, H, outs, ins = _grid(path, frf_entries)
    _check_finite(freq, H, path)
    file_kinds = kinds - {None}
    if len(file_kinds) > 1:
        raise MeasurementError(path, f"FRFs of different kinds in one file: "
                               f"{', '.join(sorted(file_kinds))}")
    if kind is None:
        if None in kinds or not file_kinds:
            raise MeasurementError(path, "the ordinate's specific data type is unknown (not 8 "
                                   "displacement, 11 velocity or 12 acceleration); pass "
                                   "kind='receptance'|'mobility'|'accelerance'")
        kind = file_kinds.pop()
    coherence = None
    if coh_entries:
        cf, C, couts, cins = _grid(path, coh_entries, what="coherence")
        if not np.array_equal(cf, freq):
            raise MeasurementError(path, "mismatched frequency axes: the coherence datasets do "
                                   "not share the FRFs' frequency axis")
        coherence = np.zeros(H.shape)
        for a, o in enumerate(couts):
            for b, i in enumerate(cins):
                if o not in outs or i not in ins:
                    raise MeasurementError(path, f"coherence for output {o} / input {i} has "
                                           "no FRF")
                coherence[:, outs.index(o), ins.index(i)] = C[:, a, b].real
    directions = []
    for o in outs:
        directions.append(next(e["sign"] for e in frf_entries if e["out"] == o))
    coordinates = None
    if coords:
        missing = [o[0] for o in outs if o[0] not in coords]
        if not missing:
            coordinates = np.array([coords[o[0]] for o in outs])
    return MeasuredFRF(frequencies=freq, H=H, kind=kind, inputs=ins, outputs=outs,
                       method="measured", coherence=coherence, coordinates=coordinates,
                       directions=directions, source=str(path))


def write_uff(frf: FRF, path, *, overwrite: bool = True) -> Path:
    """Write ``frf`` as a universal file: one dataset 58 (function type 4, complex, double
    precision ASCII) per (output, input) pair, a dataset 58 of type 6 per pair for the
    coherence if there is one, and a dataset 15 with the output coordinates if known.

    File precision: ordinates as ``%20.11e`` (12 significant digits); the frequency axis as its
    first value and increment in ``%13.5e`` (6 digits) when evenly spaced (UFF's header
    fields), else per line in ``%13.5e``. Outputs are written in their ``directions`` (sign
    unfolded from H); inputs in the positive direction.
    """
    import pyuff

    path = Path(path)
    if path.exists():
        if not overwrite:
            raise MeasurementError(path, "file exists (pass overwrite=True)")
        path.unlink()
    if frf.kind not in _KIND_UFF:
        raise MeasurementError(path, f"unknown FRF kind {frf.kind!r}")
    f = np.asarray(frf.frequencies, float)
    df = np.diff(f)
    even = bool(f.size > 1 and np.allclose(df, df[0], rtol=1e-9, atol=0.0))
    dirs = getattr(frf, "directions", None) or [f"+{d}" for _, d in frf.outputs]
    coh = getattr(frf, "coherence", None)
    source = getattr(frf, "source", "") or "windmill_fe"
    sets = []
    coordinates = getattr(frf, "coordinates", None)
    if coordinates is not None:
        nodes = np.array([n for n, _ in frf.outputs])
        _, first = np.unique(nodes, return_index=True)
        first = np.sort(first)
        c = np.asarray(coordinates, float)[first]
        sets.append(pyuff.prepare_15(node_nums=nodes[first], def_cs=np.zeros(first.size, int),
                                     disp_cs=np.zeros(first.size, int),
                                     color=np.ones(first.size, int), x=c[:, 0], y=c[:, 1],
                                     z=c[:, 2]))
    for o, (on, od) in enumerate(frf.outputs):
        sign = -1.0 if str(dirs[o]).startswith("-") else 1.0
        rsp_dir = int(sign) * _DOF_UFF[od]
        for i, (inn, idof) in enumerate(frf.inputs):
            common = dict(rsp_node=int(on), rsp_dir=rsp_dir, ref_node=int(inn),
                          ref_dir=_DOF_UFF[idof], x=f, abscissa_spacing=int(even),
                          abscissa_spec_data_type=18, orddenom_spec_data_type=13,
                          id1=f"{frf.kind} {on}{dirs[o]}/{inn}+{idof}", id2=str(source)[:80])
            sets.append(pyuff.prepare_58(func_type=4, data=np.asarray(frf.H[:, o, i]) * sign,
                                         ordinate_spec_data_type=_KIND_UFF[frf.kind],
                                         **common))
            if coh is not None:
                sets.append(pyuff.prepare_58(func_type=6, data=np.asarray(coh[:, o, i], float),
                                             ordinate_spec_data_type=0, **common))
    pyuff.UFF(str(path)).write_sets(sets, mode="overwrite")
    return path


# ============================================================================ CSV

_CSV_COL = re.compile(r"^\s*(\d+)\s*:\s*(u[xyz]|r[xyz])\s*/\s*(\d+)\s*:\s*(u[xyz]|r[xyz])\s*:\s*"
                      r"(re|im|mag|phase_deg|phase_rad|coh)\s*$", re.IGNORECASE)


def read_csv(path, *, kind: str | None = None) -> MeasuredFRF:
    """FRFs from a CSV file with one header row and one row per frequency line.

    Layout: lines starting with ``#`` are comments; ``# kind: accelerance`` sets the kind
    (or pass ``kind``). Header: ``frequency_hz`` first, then per FRF pair two columns
    ``<out node>:<out dof>/<in node>:<in dof>:re`` and ``…:im``, or ``…:mag`` and
    ``…:phase_deg`` (or ``…:phase_rad``); an optional ``…:coh`` column gives the coherence.
    Example: ``frequency_hz,11:uy/1:uy:re,11:uy/1:uy:im``.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8-sig")
    lines = text.splitlines()
    comments = [ln for ln in lines if ln.lstrip().startswith("#")]
    for c in comments:
        m = re.match(r"#\s*kind\s*:\s*(\w+)", c.strip())
        if m and kind is None:
            kind = m.group(1).lower()
    body = [(n + 1, ln) for n, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")]
    if len(body) < 3:
        raise MeasurementError(path, "expected a header row and at least two data rows")
    hline, header = body[0][0], next(csv.reader([body[0][1]]))
    if header[0].strip().lower() not in ("frequency_hz", "frequency", "f_hz", "freq_hz"):
        raise MeasurementError(path, f"line {hline}: first column must be 'frequency_hz' [Hz]; "
                               f"found {header[0]!r}")
    if kind is None:
        raise MeasurementError(path, "FRF kind unknown: add a '# kind: receptance|mobility|"
                               "accelerance' line or pass kind=")
    cols = {}
    for j, name in enumerate(header[1:], start=1):
        m = _CSV_COL.match(name)
        if not m:
            raise MeasurementError(path, f"line {hline}, column {j + 1}: header {name!r} is not "
                                   "'<node>:<dof>/<node>:<dof>:re|im|mag|phase_deg|phase_rad|coh'")
        key = ((int(m.group(1)), m.group(2).lower()), (int(m.group(3)), m.group(4).lower()))
        part = m.group(5).lower()
        if part in cols.setdefault(key, {}):
            raise MeasurementError(path, f"line {hline}: column {name!r} appears twice")
        cols[key][part] = j
    rows = []
    for n, ln in body[1:]:
        vals = next(csv.reader([ln]))
        if len(vals) != len(header):
            raise MeasurementError(path, f"line {n}: {len(vals)} values, the header has "
                                   f"{len(header)} columns")
        try:
            rows.append([float(v) for v in vals])
        except ValueError:
            bad = next(v for v in vals if not _is_float(v))
            raise MeasurementError(path, f"line {n}: {bad!r} is not a number") from None
    data = np.array(rows)
    freq = data[:, 0]
    entries, coh_entries = [], []
    for (out, inp), parts in cols.items():
        where = f"columns of {out[0]}:{out[1]}/{inp[0]}:{inp[1]}"
        if {"re", "im"} <= parts.keys():
            h = data[:, parts["re"]] + 1j * data[:, parts["im"]]
        elif "mag" in parts and ("phase_deg" in parts or "phase_rad" in parts):
            ph = (np.radians(data[:, parts["phase_deg"]]) if "phase_deg" in parts
                  else data[:, parts["phase_rad"]])
            h = data[:, parts["mag"]] * np.exp(1j * ph)
        else:
            raise MeasurementError(path, f"{where}: need re and im, or mag and phase_deg/"
                                   f"phase_rad; found {', '.join(parts)}")
        entries.append({"out": out, "in": inp, "x": freq, "data": h, "where": where})
        if "coh" in parts:
            coh_entries.append({"out": out, "in": inp, "x": freq,
                                "data": data[:, parts["coh"]], "where": where})
    f, H, outs, ins = _grid(path, entries)
    _check_finite(f, H, path)
    coherence = None
    if coh_entries:
        if len(coh_entries) != len(entries):
            raise MeasurementError(path, "coherence given for some FRF pairs but not all")
        _, C, _, _ = _grid(path, coh_entries, what="coherence")
        coherence = C.real
    return MeasuredFRF(frequencies=f, H=H, kind=kind, inputs=ins, outputs=outs,
                       method="measured", coherence=coherence, source=str(path))


def _is_float(v):
    try:
        float(v)
        return True
    except ValueError:
        return False


def write_csv(frf: FRF, path, *, polar: bool = False) -> Path:
    """Write ``frf`` in the :func:`read_csv` layout (re/im, or mag/phase_deg with ``polar``),
    values as ``repr`` of the doubles (exact round trip)."""
    path = Path(path)
    f = np.asarray(frf.frequencies, float)
    header, cols = ["frequency_hz"], [f]
    coh = getattr(frf, "coherence", None)
    for o, (on, od) in enumerate(frf.outputs):
        for i, (inn, idof) in enumerate(frf.inputs):
            key = f"{on}:{od}/{inn}:{idof}"
            h = np.asarray(frf.H[:, o, i])
            if polar:
                header += [key + ":mag", key + ":phase_deg"]
                cols += [np.abs(h), np.degrees(np.angle(h))]
            else:
                header += [key + ":re", key + ":im"]
                cols += [h.real, h.imag]
            if coh is not None:
                header.append(key + ":coh")
                cols.append(np.asarray(coh[:, o, i], float))
    table = np.column_stack(cols)
    from windmill_fe.io.atomic import atomic_open
    with atomic_open(path, "w", encoding="utf-8", newline="") as fh:
        fh.write(f"# kind: {frf.kind}\n")
        fh.write(",".join(header) + "\n")
        for row in table:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    return path


# ============================================================================ npz / npy

def read_npz(path, *, kind: str | None = None, inputs=None, outputs=None) -> MeasuredFRF:
    """FRFs from an ``.npz``: either a windmill_fe result file (a saved MeasuredFRF or FRF),
    or a plain archive with ``frequencies`` (or ``freq``) [Hz], ``H`` (n_f,), (n_f, n_out) or
    (n_f, n_out, n_in) complex, optional ``coherence`` (same shape), ``kind`` (a string entry
    or the ``kind`` argument), ``outputs``/``inputs`` label arrays (n, 2) of node and DOF index
    (0…5 = ux…rz) or the arguments; default labels are (1, "uz"), (2, "uz") …"""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise MeasurementError(path, f"not a readable npz archive ({exc})") from None
    if "__meta__" in arrays:
        from windmill_fe.results import load_result
        res = load_result(path)
        if not isinstance(res, FRF):
            raise MeasurementError(path, f"holds a {type(res).__name__} result, not an FRF")
        if isinstance(res, MeasuredFRF):
            return res
        return MeasuredFRF.from_frf(res, source=str(path))
    fkey = next((k for k in ("frequencies", "frequency_hz", "freq") if k in arrays), None)
    if fkey is None or "H" not in arrays:
        raise MeasurementError(path, f"expected entries 'frequencies' and 'H'; found "
                               f"{', '.join(arrays) or 'none'}")
    if kind is None:
        if "kind" not in arrays:
            raise MeasurementError(path, "FRF kind unknown: store a 'kind' entry or pass kind=")
        kind = str(arrays["kind"])
    freq = np.asarray(arrays[fkey], float).ravel()
    H = _as3d(np.asarray(arrays["H"]), freq.size, path, "H")
    coh = arrays.get("coherence")
    coh = None if coh is None else _as3d(np.asarray(coh, float), freq.size, path, "coherence")
    outputs = _labels(arrays.get("outputs") if outputs is None else outputs, H.shape[1], path,
                      "outputs")
    inputs = _labels(arrays.get("inputs") if inputs is None else inputs, H.shape[2], path,
                     "inputs")
    return MeasuredFRF(frequencies=freq, H=H, kind=kind, inputs=inputs, outputs=outputs,
                       method="measured", coherence=coh, source=str(path))


def read_npy(path, *, kind: str | None = None, inputs=None, outputs=None) -> MeasuredFRF:
    """FRFs from an ``.npy`` array (n_f, 1 + n_out): column 0 the frequencies [Hz] (real part
    used), then one complex column per output for a single input. ``kind`` is required."""
    path = Path(path)
    try:
        a = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise MeasurementError(path, f"not a readable npy array ({exc})") from None
    if a.ndim != 2 or a.shape[1] < 2:
        raise MeasurementError(path, f"expected a 2-D array (n_freq, 1 + n_out) with the "
                               f"frequencies in column 0; found shape {a.shape}")
    if kind is None:
        raise MeasurementError(path, "an .npy file carries no FRF kind: pass kind=")
    freq = np.real(a[:, 0]).astype(float)
    H = np.asarray(a[:, 1:], complex)[:, :, None]
    return MeasuredFRF(frequencies=freq, H=H, kind=kind,
                       inputs=_labels(inputs, 1, path, "inputs"),
                       outputs=_labels(outputs, H.shape[1], path, "outputs"),
                       method="measured", source=str(path))


def _as3d(a, n_f, path, what):
    if a.shape[:1] != (n_f,):
        raise MeasurementError(path, f"mismatched frequency axes: {what} has {a.shape[0] if a.ndim else 0} "
                               f"lines, the frequency axis {n_f}")
    if a.ndim == 1:
        return a[:, None, None]
    if a.ndim == 2:
        return a[:, :, None]
    if a.ndim == 3:
        return a
    raise MeasurementError(path, f"{what} must be (n_f,), (n_f, n_out) or (n_f, n_out, n_in); "
                           f"found shape {a.shape}")


def _labels(v, n, path, what):
    dofs = list(_UFF_DOF.values())
    if v is None:
        return [(k + 1, "uz") for k in range(n)]
    out = []
    for lab in list(v):
        node, dof = lab
        if isinstance(dof, (int, np.integer)):
            dof = dofs[int(dof)]
        out.append((int(node), str(dof)))
    if len(out) != n:
        raise MeasurementError(path, f"{len(out)} {what} labels for {n} {what}")
    return out


# ============================================================================ time records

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


__all__ = ["MeasuredFRF", "MeasurementError", "TimeRecord", "read_frf", "read_uff", "write_uff",
           "relabel",
           "read_csv", "write_csv", "read_npz", "read_npy", "read_lvm"]
