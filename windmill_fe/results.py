"""Result types of the linear analyses, with exact save/load and plotting.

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
import os
import zipfile
import zlib
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any, ClassVar, Sequence

import numpy as np

from .errors import ResultFileError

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


def _dofs_from_json(v):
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
        from .io.atomic import atomic_open
        if model is not None:
            from .model import model_hash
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
        if name not in _TYPES:  # result types defined by the solver modules register on import
            import importlib
            for mod in ("windmill_fe.solvers.base", "windmill_fe.solvers.time",
                        "windmill_fe.solvers.continuation", "windmill_fe.solvers.search",
                        "windmill_fe.updating.measured", "windmill_fe.updating.extraction",
                        "windmill_fe.updating.update"):
                try:
                    importlib.import_module(mod)
                except ImportError:
                    pass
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
        from . import __version__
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
    text = os.environ.get("WINDMILL_MAX_RESULT_BYTES")
    try:
        return int(float(text)) if text else MAX_RESULT_BYTES
    except ValueError:
        return MAX_RESULT_BYTES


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


def load_result(path) -> Result:
    """Load any result file written by ``.save``; the type comes from the file."""
    return Result.load(path)


def _figure(ax, nrows=1, sharex=True, figsize=(7.0, 4.5)):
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


# ============================================================================ modal quantities

def frequency_hz(lam) -> np.ndarray:
    """Damped natural frequency Im λ / 2π [Hz]."""
    return np.asarray(lam).imag / (2 * np.pi)


def natural_frequency_hz(lam) -> np.ndarray:
    """Undamped natural frequency |λ| / 2π [Hz]."""
    return np.abs(np.asarray(lam)) / (2 * np.pi)


def damping_ratio(lam) -> np.ndarray:
    """ζ = −Re λ / |λ| (NaN for λ = 0)."""
    lam = np.asarray(lam)
    a = np.abs(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(a > 0, -lam.real / np.where(a > 0, a, 1.0), np.nan)


def log_dec(lam) -> np.ndarray:
    """Logarithmic decrement δ = 2πζ / sqrt(1 − ζ²) = −2π Re λ / Im λ (inf for |ζ| ≥ 1)."""
    z = damping_ratio(lam)
    with np.errstate(invalid="ignore", divide="ignore"):
        s = np.sqrt(np.clip(1 - z * z, 0.0, None))
        return np.where(s > 0, 2 * np.pi * z / np.where(s > 0, s, 1.0), np.copysign(np.inf, z))


# ============================================================================ Modes

class EigenvalueMixin:
    """Modal quantities of a result holding complex ``eigenvalues`` λ_k [rad/s] (Im λ > 0)."""

    eigenvalues: np.ndarray

    @property
    def n_modes(self) -> int:
        return len(self.eigenvalues)

    def __len__(self) -> int:
        return self.n_modes

    @property
    def frequency_hz(self) -> np.ndarray:
        """Damped natural frequencies Im λ / 2π [Hz]."""
        return frequency_hz(self.eigenvalues)

    @property
    def natural_frequency_hz(self) -> np.ndarray:
        """Undamped natural frequencies |λ| / 2π [Hz]."""
        return natural_frequency_hz(self.eigenvalues)

    @property
    def damping_ratio(self) -> np.ndarray:
        """ζ = −Re λ / |λ|."""
        return damping_ratio(self.eigenvalues)

    @property
    def log_dec(self) -> np.ndarray:
        """Logarithmic decrement 2π ζ / sqrt(1 − ζ²)."""
        return log_dec(self.eigenvalues)


@dataclass(eq=False)
class Modes(EigenvalueMixin, Result):
    """Damped modes at one speed.

    ``eigenvalues`` λ_k [rad/s] (Im λ > 0 first, sorted by Im λ; overdamped real ones after,
    only when asked for); ``shapes`` (n_dof, n_modes) complex displacement parts φ_k,
    normalised so that the largest translational component is 1 (real); ``dofs`` the (node,
    DOF) of each row; ``whirl`` "forward" | "backward" | "none" per mode and ``whirl_index``
    (S_f − S_b)/(S_f + S_b) ∈ [−1, 1] with S_f = Σ|φ_uy + iφ_uz|², S_b = Σ|φ_uy − iφ_uz|²
    over the nodes (NaN if no lateral pair moves); ``n_rigid`` rigid-body modes dropped;
    ``node_x`` the axial coordinate [m] of each row's node (for plots; node ids if unknown).
    """

    speed: float
    eigenvalues: np.ndarray
    shapes: np.ndarray
    dofs: list
    whirl: list
    whirl_index: np.ndarray
    n_rigid: int = 0
    node_x: np.ndarray | None = None
    method: str = "dense"

    _arrays: ClassVar = ("eigenvalues", "shapes", "whirl_index", "node_x")
    _decode: ClassVar = {"dofs": _dofs_from_json}


    def to_dict(self) -> dict:
        """``{"frequency_hz": [...], "damping_ratio": [...], "log_dec": [...], "whirl": [...]}``,
        one entry per mode (plain Python values, JSON-ready)."""
        return {"frequency_hz": [float(v) for v in self.frequency_hz],
                "damping_ratio": [float(v) for v in self.damping_ratio],
                "log_dec": [float(v) for v in self.log_dec],
                "whirl": [str(w) for w in self.whirl]}

    def shape(self, k: int, dof: str) -> tuple[np.ndarray, np.ndarray]:
        """(node_x, φ) of mode ``k`` on one DOF name, sorted by x (then node id)."""
        rows = np.array([i for i, (_, d) in enumerate(self.dofs) if d == dof], dtype=int)
        x = (np.asarray(self.node_x, float)[rows] if self.node_x is not None
             else np.array([self.dofs[i][0] for i in rows], float))
        o = np.argsort(x, kind="stable")  # rows are in node order: ties keep node order
        return x[o], self.shapes[rows[o], k]

    def plot(self, ax=None, modes: Sequence[int] | None = None, part: str = "real", **kw):
        """Mode shapes: uy (solid) and uz (dashed) along x for ``modes`` (default: the first
        six). ``part``: "real", "imag" or "abs" of the normalised complex shape
        (:func:`windmill_fe.viz.plots.mode_shapes`)."""
        from .viz.plots import mode_shapes
        return mode_shapes(self, ax=ax, which=modes, part=part, **kw)


# ============================================================================ Campbell

@dataclass(eq=False)
class Campbell(Result):
    """Campbell diagram: modes tracked over speed by MAC.

    ``eigenvalues`` (n_speeds, n_modes): column k follows one mode (tracked, not sorted);
    ``whirl`` (n_speeds, n_modes) strings; ``mac`` (n_speeds, n_modes) the MAC of each tracked
    shape with the previous speed's (1 at the first speed); ``critical_speeds`` a list of dicts
    ``{mode, engine_order, speed_rad_s, speed_rpm, frequency_hz, whirl}`` where the damped
    frequency of tracked mode ``mode`` (0-based column) meets the engine-order line
    f = e Ω / 2π.
    """

    speeds: np.ndarray
    eigenvalues: np.ndarray
    whirl: np.ndarray
    mac: np.ndarray
    engine_orders: list = field(default_factory=lambda: [1.0])
    critical_speeds: list = field(default_factory=list)

    _arrays: ClassVar = ("speeds", "eigenvalues", "whirl", "mac")
    _text_arrays: ClassVar = ("whirl",)

    @property
    def n_modes(self) -> int:
        return self.eigenvalues.shape[1]

    @property
    def frequencies(self) -> np.ndarray:
        """Damped natural frequencies [Hz], (n_speeds, n_modes)."""
        return frequency_hz(self.eigenvalues)

    frequency_hz = frequencies

    @property
    def natural_frequencies(self) -> np.ndarray:
        return natural_frequency_hz(self.eigenvalues)

    @property
    def damping_ratios(self) -> np.ndarray:
        return damping_ratio(self.eigenvalues)

    @property
    def log_decs(self) -> np.ndarray:
        return log_dec(self.eigenvalues)

    @property
    def speeds_rpm(self) -> np.ndarray:
        return np.asarray(self.speeds) * 30 / np.pi

    def plot(self, ax=None, engine_orders=None, critical=True, **kw):
        """Frequency [Hz] against speed [rpm], each tracked mode coloured by its whirl (forward
        blue, backward red, none grey); engine-order lines dashed; critical speeds as black
        circles (:func:`windmill_fe.viz.plots.campbell`)."""
        from .viz.plots import campbell
        return campbell(self, ax=ax, engine_orders=engine_orders, critical=critical, **kw)


# ============================================================================ unbalance

def _dof_groups_from_json(v):
    return [[(int(n), str(d)) for n, d in g] for g in v]


@dataclass(eq=False)
class UnbalanceResponse(Result):
    """Steady unbalance response over speed.

    ``Y``, ``Z`` (n_speeds, n_outputs) complex amplitudes [m] of uy and uz of each output:
    uy(t) = Re(Y e^{iωt}), ω = ``ratio`` · Ω the excitation frequency. For a single-DOF output
    ``Y`` holds that DOF and ``Z`` is NaN. ``output_names`` labels the columns and
    ``output_dofs`` lists each output's (node, DOF) pairs.

    Orbit (for lateral pairs): r = uy + i uz = r₊ e^{iωt} + r₋ e^{−iωt} with
    r₊ = (Y + iZ)/2 (forward circle), r₋ = conj((Y − iZ)/2) (backward circle); semi-major axis
    |r₊| + |r₋|, semi-minor ||r₊| − |r₋||, inclination of the major axis from +y
    (arg r₊ + arg r₋)/2 (mod π), whirl forward if |r₊| > |r₋|.
    """

    speeds: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    output_names: list
    output_dofs: list
    ratio: float = 1.0
    spool: str | None = None

    _arrays: ClassVar = ("speeds", "Y", "Z")
    _decode: ClassVar = {"output_dofs": _dof_groups_from_json}

    def _col(self, name) -> int:
        if isinstance(name, (int, np.integer)):
            return int(name)
        try:
            return self.output_names.index(name)
        except ValueError:
            raise ValueError(f"unknown output {name!r}; this response has "
                             f"{', '.join(map(str, self.output_names))}") from None

    def is_pair(self, name) -> bool:
        return len(self.output_dofs[self._col(name)]) == 2

    @property
    def excitation_frequency(self) -> np.ndarray:
        """ω = ratio · Ω [rad/s] per speed."""
        return self.ratio * np.asarray(self.speeds)

    @property
    def forward(self) -> np.ndarray:
        """r₊ = (Y + iZ)/2, (n_speeds, n_outputs)."""
        return (self.Y + 1j * self.Z) / 2

    @property
    def backward(self) -> np.ndarray:
        """r₋ = conj((Y − iZ)/2), (n_speeds, n_outputs)."""
        return np.conj((self.Y - 1j * self.Z) / 2)

    @property
    def semi_major(self) -> np.ndarray:
        return np.abs(self.forward) + np.abs(self.backward)

    @property
    def semi_minor(self) -> np.ndarray:
        return np.abs(np.abs(self.forward) - np.abs(self.backward))

    @property
    def inclination(self) -> np.ndarray:
        """Angle of the major axis from +y towards +z [rad], in [0, π)."""
        return np.mod((np.angle(self.forward) + np.angle(self.backward)) / 2, np.pi)

    @property
    def whirl(self) -> np.ndarray:
        """"forward" / "backward" / "none" per speed and output."""
        fw, bw = np.abs(self.forward), np.abs(self.backward)
        out = np.where(fw > bw, "forward", np.where(bw > fw, "backward", "none"))
        return np.where(np.isnan(fw + bw), "none", out)

    def complex_amplitude(self, name) -> np.ndarray:
        """Complex amplitudes of one output, shape (n_dofs_of_output, n_speeds): [Y; Z] for a
        lateral pair, [X] for a single DOF."""
        k = self._col(name)
        if self.is_pair(k):
            return np.vstack([self.Y[:, k], self.Z[:, k]])
        return self.Y[:, k][None, :]

    complex = complex_amplitude

    def amplitude(self, name, which: str = "major") -> np.ndarray:
        """Amplitude [m] per speed: for a lateral pair the orbit's semi-major axis ("major",
        the largest radial excursion), "minor", "y" (|Y|) or "z" (|Z|); for a single DOF |X|."""
        k = self._col(name)
        if not self.is_pair(k):
            return np.abs(self.Y[:, k])
        return {"major": self.semi_major[:, k], "minor": self.semi_minor[:, k],
                "y": np.abs(self.Y[:, k]), "z": np.abs(self.Z[:, k])}[which]

    def phase(self, name, which: str = "y") -> np.ndarray:
        """Phase [rad] per speed: arg Y ("y") or arg Z ("z"); for a single DOF arg X."""
        k = self._col(name)
        if not self.is_pair(k) or which == "y":
            return np.angle(self.Y[:, k])
        return np.angle(self.Z[:, k])

    def orbit(self, name, n: int = 73) -> tuple[np.ndarray, np.ndarray]:
        """(uy, uz) [m] of one period of the orbit at every speed, shape (n_speeds, n)."""
        k = self._col(name)
        t = np.linspace(0, 2 * np.pi, n)
        e = np.exp(1j * t)
        return ((self.Y[:, k][:, None] * e).real, (self.Z[:, k][:, None] * e).real)

    def plot(self, ax=None, outputs=None, **kw):
        """Amplitude (log scale; orbit semi-major axis for lateral pairs) and phase of uy
        [deg] against speed [rpm]. ``ax``: two axes (amplitude, phase) or None
        (:func:`windmill_fe.viz.plots.unbalance_response`)."""
        from .viz.plots import unbalance_response
        return unbalance_response(self, ax=ax, outputs=outputs, **kw)


# ============================================================================ FRF

_KIND_POWER = {"receptance": 0, "mobility": 1, "accelerance": 2}


@dataclass(eq=False)
class FRF(Result):
    """Frequency response functions H[f, out, in] (complex) at ``frequencies`` [Hz].

    ``kind``: "receptance" (displacement/force), "mobility" (velocity/force = iω H) or
    "accelerance" (acceleration/force = −ω² H); :meth:`to` converts. ``inputs`` / ``outputs``
    label the columns / rows by (node, DOF); ``method`` is "direct" or "modal"; ``speed`` the
    rotor speed [rad/s] at which the FRF holds.
    """

    frequencies: np.ndarray
    H: np.ndarray
    kind: str
    inputs: list
    outputs: list
    method: str = "direct"
    speed: float = 0.0

    _arrays: ClassVar = ("frequencies", "H")
    _decode: ClassVar = {"inputs": _dofs_from_json, "outputs": _dofs_from_json}

    @property
    def omega(self) -> np.ndarray:
        return 2 * np.pi * np.asarray(self.frequencies, float)

    def to(self, kind: str) -> "FRF":
        """The same FRF as another kind (iω per step receptance → mobility → accelerance). At
        0 Hz, converting down (e.g. mobility → receptance) gives inf/NaN."""
        if kind not in _KIND_POWER:
            raise ValueError(f"unknown FRF kind {kind!r}; expected one of "
                             f"{', '.join(_KIND_POWER)}")
        p = _KIND_POWER[kind] - _KIND_POWER[self.kind]
        with np.errstate(divide="ignore", invalid="ignore"):
            factor = (1j * self.omega) ** p
        H = self.H * factor[:, None, None]
        return FRF(self.frequencies.copy(), H, kind, list(self.inputs), list(self.outputs),
                   self.method, self.speed)

    def receptance(self) -> "FRF":
        return self.to("receptance")

    def mobility(self) -> "FRF":
        return self.to("mobility")

    def accelerance(self) -> "FRF":
        return self.to("accelerance")

    def __call__(self, output, input) -> np.ndarray:
        """H over frequency for one (output, input) pair, given as (node, DOF) or index."""
        def idx(lab, labels, what):
            if isinstance(lab, (int, np.integer)):
                return int(lab)
            lab = (int(lab[0]), str(lab[1]))
            if lab not in labels:
                raise ValueError(f"{what} {lab} not in this FRF ({labels})")
            return labels.index(lab)
        return self.H[:, idx(output, self.outputs, "output"), idx(input, self.inputs, "input")]

    def plot(self, ax=None, db: bool = False, pairs=None, **kw):
        """Magnitude (log scale, or dB re 1 with ``db``) and phase [deg] against frequency
        [Hz] for every (output, input) pair (or ``pairs`` of indices)
        (:func:`windmill_fe.viz.plots.frf`)."""
        from .viz.plots import frf
        return frf(self, ax=ax, db=db, pairs=pairs, **kw)


__all__ = ["Result", "Modes", "Campbell", "UnbalanceResponse", "FRF", "load_result",
           "FORMAT_VERSION", "frequency_hz", "natural_frequency_hz", "damping_ratio", "log_dec"]
