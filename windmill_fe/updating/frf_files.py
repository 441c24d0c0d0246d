"""Measured-FRF files: :func:`read_frf` (by suffix) and the readers / writers of UFF/UNV
dataset 58 (:func:`read_uff`, :func:`write_uff`), CSV (:func:`read_csv`, :func:`write_csv`) and
numpy files (:func:`read_npz`, :func:`read_npy`), each giving a
:class:`~windmill_fe.updating.measured_frf.MeasuredFRF`. A file's direction sign (UFF ``-3`` =
−Z) is folded into H on reading; every fault raises a
:class:`~windmill_fe.updating.measured_frf.MeasurementError` naming the file and the fault.
"""
from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from windmill_fe.results import FRF
from windmill_fe.updating.measured_frf import MeasuredFRF, MeasurementError, check_finite

#: UFF direction code (abs) → DOF name
_UFF_DOF = {1: "ux", 2: "uy", 3: "uz", 4: "rx", 5: "ry", 6: "rz"}
_DOF_UFF = {v: k for k, v in _UFF_DOF.items()}
#: UFF "specific data type" of the ordinate (response) → FRF kind, and back
_UFF_KIND = {8: "receptance", 11: "mobility", 12: "accelerance"}
_KIND_UFF = {v: k for k, v in _UFF_KIND.items()}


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
    check_finite(freq, H, path)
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
    check_finite(f, H, path)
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


__all__ = ["read_frf", "read_uff", "write_uff", "read_csv", "write_csv", "read_npz", "read_npy"]
