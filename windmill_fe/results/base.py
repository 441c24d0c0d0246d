"""The result base class: exact save/load of every result type, and plotting by name.

Every result is a dataclass holding plain values (numpy arrays, floats, strings, lists). Units
are SI except where a name says otherwise (``frequency_hz``, ``speed_rpm``); speeds are in rad/s.

Files. ``result.save(path)`` writes one numpy ``.npz`` archive (no pickle): every array field
as its own entry (complex arrays included) and one ``__meta__`` entry, a UTF-8 JSON document
with the format name, the format version (:data:`FORMAT_VERSION`), the result type and the
non-array fields. ``Type.load(path)`` and :func:`load_result` read it back; the round trip is
exact (arrays bit for bit, floats through their shortest round-trip repr), and ``==`` between
two results compares every field exactly (NaN equal to NaN).

Plots. ``result.plot(ax=None, **kw)`` draws with matplotlib's object API on an Agg canvas (no
``pyplot``, no window, no global state) and returns the :class:`matplotlib.figure.Figure`;
pass ``ax`` to draw into an existing axes (then its figure is returned). matplotlib is imported
only inside ``plot``.

Conventions (ARCHITECTURE.md): x is the spin axis; a lateral displacement is r = uy + i uz.
Eigenvalues λ [rad/s] are those of λ²M + λ(C + ΩG) + K = 0; a mode is
q(t) = Re(φ e^{λt}). A harmonic amplitude X means x(t) = Re(X e^{iωt}).
"""
from __future__ import annotations

import json
import zipfile
import zlib
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from windmill_fe.errors import ResultFileError

FORMAT = "windmill_fe.result"
FORMAT_VERSION = 1

_TYPES: dict[str, type] = {}

WHIRL_COLORS = {"forward": "tab:blue", "backward": "tab:red", "none": "0.45"}


# ============================================================================ base

def _to_json(value):
    """Plain JSON value of a non-array field (tuples become lists; numpy scalars Python)."""
    if isinstance(value, dict):
        return {str(k): _to_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_to_json(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


def dofs_from_json(v):
    """(node, DOF name) labels from their JSON form (lists of [node, name])."""
    return [(int(n), str(d)) for n, d in v]




def _eq(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        if a.shape != b.shape or a.dtype.kind != b.dtype.kind:
            return False
        if a.dtype.kind in "fc":
            return bool(np.array_equal(a, b, equal_nan=True))
        return bool(np.array_equal(a, b))
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (np.isnan(a) and np.isnan(b))
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_eq(x, y) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_eq(a[k], b[k]) for k in a)
    return a == b


class Result:
    """Base of the result types: save/load, exact equality, figure helper."""

    #: fields stored as npz arrays (everything else goes into the JSON metadata)
    _arrays: ClassVar[tuple[str, ...]] = ()
    #: JSON -> value converters for fields that need one (e.g. lists of DOF tuples)
    _decode: ClassVar[dict[str, Any]] = {}

    def __init_subclass__(cls, **kw):
        super().__init_subclass__(**kw)
        _TYPES[cls.__name__] = cls

    # ------------------------------------------------------------------ save / load
    #: fields stored as text arrays (numpy unicode); every other array field must be numeric
    _text_arrays: ClassVar[tuple[str, ...]] = ()
    #: sha256 content hash of the model the result was computed on
    #: (:func:`windmill_fe.model.model_hash`), None if unknown; saved and loaded with the file
    model_hash: ClassVar[str | None] = None
    #: windmill_fe version that wrote a loaded result (None for a result not read from a file)
    package_version: ClassVar[str | None] = None

    def save(self, path, *, model=None) -> Path:
        """Write the result to ``path`` (an ``.npz`` archive, used exactly as given), atomically:
        the archive is written to a temporary file in the same folder and renamed onto
        ``path`` when complete (:func:`windmill_fe.io.atomic.atomic_path`), so ``path`` is
        never left truncated. With ``model``, the result first records
        ``model_hash(model)``. The metadata declare every array's dtype and shape (checked
        on load before any array is read) and record the model hash and package version."""
        from windmill_fe.io.atomic import atomic_open
        if model is not None:
            from windmill_fe.model import model_hash
            self.model_hash = model_hash(model)
        path = Path(path)
        arrays, meta = {}, {}
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in self._arrays:
                if v is None:
                    meta[f.name] = None
                else:
                    arrays["a_" + f.name] = np.asarray(v)
            else:
                meta[f.name] = _to_json(v)
        doc = {"format": FORMAT, "format_version": FORMAT_VERSION,
               "type": type(self).__name__, "package_version": _package_version(),
               "model_hash": self.model_hash,
               "arrays": {k: [a.dtype.str, list(a.shape)] for k, a in arrays.items()},
               "fields": meta}
        text = json.dumps(doc, allow_nan=True)
        arrays["__meta__"] = np.frombuffer(text.encode("utf-8"), dtype=np.uint8)
        with atomic_open(path, "wb") as fh:
            np.savez(fh, **arrays)
        return path

    @classmethod
    def load(cls, path):
        """Read a result written by :meth:`save`. ``Result.load`` (or :func:`load_result`)
        returns whatever type is stored; ``Modes.load`` insists on a Modes file. A file that
        is missing, truncated, corrupted, forged, too large (:data:`MAX_RESULT_BYTES`) or of
        another type raises :class:`~windmill_fe.errors.ResultFileError` (a ValueError)
        naming the file and what is wrong; nothing is allocated beyond what the archive's
        metadata declare."""
        doc, arrays = _read(path)
        name = doc["type"]
        if name not in _TYPES:
            _register_plugin_types(name)
        if name not in _TYPES:
            raise ResultFileError(path, f"unknown result type {name!r}; known: "
                                        f"{', '.join(_TYPES)}")
        kind = _TYPES[name]
        if cls is not Result and not issubclass(kind, cls):
            raise ResultFileError(path, f"holds a {name} result, not a {cls.__name__}")
        kw = {}
        meta = doc["fields"]
        for f in fields(kind):
            if f.name in kind._arrays:
                key = "a_" + f.name
                if key in arrays:
                    a = arrays[key]
                    text = f.name in kind._text_arrays
                    if a.size and not (a.dtype.kind == "U" if text else
                                       a.dtype.kind in "biufc"):
                        raise ResultFileError(path, f"field {f.name!r}: expected "
                                              f"{'text' if text else 'numbers'}, found an "
                                              f"array of dtype {a.dtype}")
                    kw[f.name] = a
                elif f.name in meta:  # an array field saved as None
                    kw[f.name] = meta[f.name]
            elif f.name in meta:
                v = meta[f.name]
                dec = kind._decode.get(f.name)
                try:
                    kw[f.name] = dec(v) if (dec is not None and v is not None) else v
                except (TypeError, ValueError, KeyError, AttributeError, IndexError) as exc:
                    raise ResultFileError(path, f"field {f.name!r} is malformed "
                                          f"({type(exc).__name__}: {exc})") from None
        missing = [f.name for f in fields(kind) if f.name not in kw
                   and f.default is MISSING and f.default_factory is MISSING]
        if missing:
            raise ResultFileError(path, f"the {name} result lacks the field"
                                  f"{'s' * (len(missing) > 1)} {', '.join(missing)}")
        try:
            out = kind(**kw)
        except (TypeError, ValueError, KeyError, AttributeError, IndexError) as exc:
            raise ResultFileError(path, f"malformed {name} result "
                                  f"({type(exc).__name__}: {exc})") from None
        h, v = doc.get("model_hash"), doc.get("package_version")
        out.model_hash = h if isinstance(h, str) else None
        out.package_version = v if isinstance(v, str) else None
        return out

    # ------------------------------------------------------------------ equality
    def __eq__(self, other):
        if type(other) is not type(self):
            return NotImplemented
        return all(_eq(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None


def _package_version() -> str:
    try:
        from windmill_fe.version import __version__
        return __version__
    except Exception:  # pragma: no cover - partial installs
        return "unknown"


#: largest total uncompressed size [bytes] of a result file's arrays that load reads; the
#: environment variable WINDMILL_MAX_RESULT_BYTES overrides it
MAX_RESULT_BYTES = 4 * 2**30
#: largest ``__meta__`` JSON document [bytes]
MAX_META_BYTES = 64 * 2**20
#: largest uncompressed / compressed size ratio of a deflated member (a zip bomb is ~1000)
MAX_COMPRESSION_RATIO = 100


def _max_result_bytes() -> int:
    from windmill_fe.io.sources import limit_from_environment
    return limit_from_environment("WINDMILL_MAX_RESULT_BYTES", MAX_RESULT_BYTES)


def _npy_header(fh):
    """(shape, fortran_order, dtype, header bytes) of an open .npy member, reading only its
    header (numpy's own parser, refusing object dtypes)."""
    fmt = np.lib.format
    version = fmt.read_magic(fh)
    if version == (1, 0):
        shape, fortran, dtype = fmt.read_array_header_1_0(fh, max_header_size=10000)
    elif version in ((2, 0), (3, 0)):
        shape, fortran, dtype = fmt.read_array_header_2_0(fh, max_header_size=10000)
    else:
        raise ValueError(f"unsupported .npy version {version}")
    return shape, fortran, dtype, fh.tell()


def _read(path):
    """(metadata document, {name: array}) of a result file, checked before any array is read:
    every member an .npy whose header (dtype × shape) accounts exactly for the member's size
    in the zip directory and matches the metadata's declaration, no object dtypes, the total
    below :data:`MAX_RESULT_BYTES`, no zip bomb. Every failure is a ResultFileError."""
    path = Path(path)
    try:
        zf = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise ResultFileError(path, "result file not found") from None
    except IsADirectoryError:
        raise ResultFileError(path, "is a directory, not a result file") from None
    except (zipfile.BadZipFile, EOFError, ValueError) as exc:
        raise ResultFileError(path, f"not a windmill_fe result file: not a valid .npz archive "
                                    f"({exc or type(exc).__name__}; truncated or "
                                    "corrupted?)") from None
    except OSError as exc:
        raise ResultFileError(path, f"cannot read the result file: "
                                    f"{exc.strerror or exc}") from None
    member = None
    try:
        with zf:
            infos = {}
            for info in zf.infolist():
                if not info.filename.endswith(".npy") or info.filename in infos:
                    raise ResultFileError(path, f"not a windmill_fe result file: unexpected "
                                                f"archive member {info.filename!r}")
                infos[info.filename] = info
            if "__meta__.npy" not in infos:
                raise ResultFileError(path, "not a windmill_fe result file (no __meta__ entry)")
            limit = _max_result_bytes()
            total = sum(i.file_size for i in infos.values())
            if total > limit:
                raise ResultFileError(path, f"the archive declares {total} bytes of arrays, more "
                                            f"than the limit of {limit} bytes "
                                            "(WINDMILL_MAX_RESULT_BYTES)")
            for info in infos.values():
                if (info.compress_type != zipfile.ZIP_STORED and info.file_size >
                        MAX_COMPRESSION_RATIO * max(info.compress_size, 1) + 2**20):
                    raise ResultFileError(path, f"member {info.filename!r} expands "
                                          f"{info.compress_size} to {info.file_size} bytes "
                                          "(a zip bomb?); refused")
            headers = {}
            for fn, info in infos.items():
                member = fn
                with zf.open(info) as fh:
                    shape, fortran, dtype, head = _npy_header(fh)
                if dtype.hasobject:
                    raise ResultFileError(path, f"member {fn!r} holds Python objects "
                                                "(pickles are not read)")
                nbytes = int(np.prod(shape, dtype=object)) * dtype.itemsize
                if nbytes != info.file_size - head:
                    raise ResultFileError(path, f"member {fn!r}: its header declares a "
                                          f"{dtype} array of shape {shape} ({nbytes} bytes) but "
                                          f"the archive holds {info.file_size - head} bytes "
                                          "(truncated or forged)")
                headers[fn[:-4]] = (dtype, shape)
            dtype, shape = headers["__meta__"]
            if dtype != np.uint8 or len(shape) != 1 or shape[0] > MAX_META_BYTES:
                raise ResultFileError(path, f"__meta__ must be UTF-8 bytes (at most "
                                            f"{MAX_META_BYTES}), found {dtype} {shape}")
            member = "__meta__.npy"
            with zf.open(infos[member]) as fh:
                raw = np.lib.format.read_array(fh, allow_pickle=False)
            doc = _meta_document(path, raw)
            declared = doc.get("arrays")
            if declared is not None:
                _check_declared(path, declared, headers)
            arrays = {}
            for fn, info in infos.items():
                if fn == "__meta__.npy":
                    continue
                member = fn
                with zf.open(info) as fh:
                    arrays[fn[:-4]] = np.lib.format.read_array(fh, allow_pickle=False)
    except ResultFileError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, TypeError, KeyError,
            zlib.error, NotImplementedError, RuntimeError, MemoryError) as exc:
        where = f" (member {member!r})" if member else ""
        raise ResultFileError(path, f"corrupted result file{where}: {type(exc).__name__}: "
                                    f"{exc}") from None
    return doc, arrays


def _meta_document(path, raw) -> dict:
    """The checked ``__meta__`` JSON document of a result file."""
    try:
        doc = json.loads(raw.tobytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError) as exc:
        raise ResultFileError(path, f"the __meta__ entry is not UTF-8 JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise ResultFileError(path, "not a windmill_fe result file (__meta__ is not a JSON "
                                    "object)")
    if doc.get("format") != FORMAT:
        raise ResultFileError(path, f"format {doc.get('format')!r} is not {FORMAT!r}")
    version = doc.get("format_version", 0)
    if isinstance(version, bool) or not isinstance(version, int):
        raise ResultFileError(path, f"format_version must be an integer, found {version!r}")
    if version > FORMAT_VERSION:
        raise ResultFileError(path, f"result format version {version} is newer than this "
                                    f"windmill_fe reads ({FORMAT_VERSION}); upgrade windmill_fe")
    if not isinstance(doc.get("type"), str):
        raise ResultFileError(path, "the metadata name no result type")
    if not isinstance(doc.get("fields"), dict):
        raise ResultFileError(path, "the metadata hold no fields mapping")
    return doc


def _check_declared(path, declared, headers) -> None:
    """The arrays the metadata declare (name -> [dtype, shape]) are the archive's."""
    if not isinstance(declared, dict):
        raise ResultFileError(path, "the metadata's arrays entry is not a mapping")
    have = {k for k in headers if k != "__meta__"}
    if set(declared) != have:
        diff = sorted(set(declared) ^ have)
        raise ResultFileError(path, f"the archive's arrays differ from those the metadata "
                                    f"declare ({', '.join(diff)})")
    for name, spec in declared.items():
        dtype, shape = headers[name]
        try:
            ok = np.dtype(spec[0]) == dtype and tuple(spec[1]) == tuple(shape)
        except (TypeError, ValueError, IndexError, KeyError):
            ok = False
        if not ok:
            raise ResultFileError(path, f"array {name!r}: the metadata declare {spec!r}, the "
                                        f"archive holds {dtype.str} {list(shape)}")


#: entry-point group naming result types defined outside this package (``TypeName =
#: "module:Class"``); the package's own updating results are registered this way too
RESULT_TYPES_GROUP = "windmill_fe.results"


def _register_plugin_types(name: str) -> None:
    """Import the class registered under ``name`` in :data:`RESULT_TYPES_GROUP` (it registers
    itself with :class:`Result` on import). Unknown names are left for the caller to report."""
    from importlib.metadata import entry_points
    for ep in entry_points(group=RESULT_TYPES_GROUP):
        if ep.name == name:
            ep.load()
            return


def load_result(path) -> Result:
    """Load any result file written by ``.save``; the type comes from the file."""
    return Result.load(path)


def new_figure(ax, nrows=1, sharex=True, figsize=(7.0, 4.5)):
    """(figure, list of axes): new Agg figure with ``nrows`` stacked axes, or ``ax``'s figure.
    ``ax`` may be one axes or a sequence of ``nrows`` axes."""
    if ax is not None:
        axes = list(ax) if isinstance(ax, (list, tuple, np.ndarray)) else [ax]
        return axes[0].figure, axes
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    axs = fig.subplots(nrows, 1, sharex=sharex, squeeze=False)[:, 0]
    return fig, list(axs)




#: the module holding the plotting functions ``Result.plot`` methods draw with
PLOTTING_MODULE = "windmill_fe.viz.plots"


def plotting(name: str):
    """The plotting function ``name`` of :data:`PLOTTING_MODULE`, resolved at call time.

    Results sit below the viz layer and never import it: a ``plot`` method looks its drawing
    function up by name when it is called (matplotlib and the viz layer load only then)."""
    import importlib
    return getattr(importlib.import_module(PLOTTING_MODULE), name)
