"""Checks of ``windmill`` command-line arguments, done before any computation (issue 15).

- argparse types (:func:`int_in`, :func:`float_in`, :func:`speed_arg`, :func:`speeds_arg`):
  a value that is not finite, out of range or malformed is refused by argparse (exit 2, the
  argument named in the message);
- :func:`check_output_file` / :func:`check_output_dir`: an output location that cannot be written
  (folder missing, not a folder, not writable, the target is a folder, an image format matplotlib
  does not write) is refused before the model is even loaded, so no computation is lost;
- :func:`check_hbm_size` / :func:`check_shooting_size`: a stated bound on the memory a
  harmonic-balance or shooting run asks for (harmonics × sub-harmonic × DOFs), refused before
  anything is allocated;
- what every sub-command shares: :func:`parse_speed` / :func:`parse_speeds` (speeds with units),
  :func:`emit` (the one output path, ``--json`` or text), :func:`load_system` (model + system of
  ``MODEL --set ...``), :func:`model_command` (a sub-command reading a model).

Every refusal is a :class:`UsageError` (a ModelError: exit code 2) or an
``argparse.ArgumentTypeError``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from windmill_fe.errors import ModelError

__all__ = ["UsageError", "parse_speed", "parse_speeds", "arg_speeds", "emit", "strict_json",
           "load_system", "model_command", "int_in", "float_in", "speed_arg", "speeds_arg", "check_output_file",
           "check_output_dir", "check_hbm_size", "check_shooting_size", "read_result",
           "save_result", "inconsistent_result", "check_same_model", "model_hash_of", "MAX_SPEED",
           "MAX_SPEEDS", "MEMORY_LIMIT_BYTES", "IMAGE_SUFFIXES"]

#: largest |speed| accepted on the command line [rad/s] (≈ 9.5 million rpm): larger values are
#: typing errors (1e300 overflowed the continuation's step arithmetic)
MAX_SPEED = 1.0e6
#: largest number of speeds of a sweep (--speeds start:stop:n and lists)
MAX_SPEEDS = 100_000
#: shooting: most Radau IIA steps per period (ν × --steps)
MAX_STEPS_PER_PERIOD = 65_536
#: memory bound of one nonlinear run [bytes] (default 4 GiB; WINDMILL_MEMORY_LIMIT_GB overrides)
MEMORY_LIMIT_BYTES = int(float(os.environ.get("WINDMILL_MEMORY_LIMIT_GB", "4")) * 2 ** 30)


class UsageError(ModelError):
    """A command-line request that cannot be honoured (exit code 2 like a bad model); the message
    names the argument, without the "invalid model" heading."""

    def __init__(self, message: str):
        self.problems = []
        ValueError.__init__(self, message)


# ----------------------------------------------------------------------------- speeds

#: rad/s per unit of a speed given on the command line
SPEED_UNITS = {"rad/s": 1.0, "rpm": 2 * math.pi / 60, "hz": 2 * math.pi}


def parse_speed(text: str) -> float:
    """A speed from the command line: '120', '120 rad/s', '3000rpm', '50 Hz' -> rad/s."""
    s = str(text).strip().lower().replace(" ", "")
    for unit, factor in sorted(SPEED_UNITS.items(), key=lambda kv: -len(kv[0])):
        if s.endswith(unit):
            value = float(s[: -len(unit)]) * factor
            break
    else:
        value = float(s)
    if not math.isfinite(value):
        raise ValueError(f"speed {text!r} is not finite")
    return value


def parse_speeds(items: list[str] | None) -> list[float] | None:
    """Speeds: a list of values, or 'start:stop:n' (n >= 2 evenly spaced, units allowed on
    both); a malformed item is a ValueError (not a silent fallback)."""
    if not items:
        return None
    out: list[float] = []
    for it in items:
        if ":" in it:
            a, b, n = it.split(":")
            if int(n) < 2:
                raise ValueError(f"{it!r}: start:stop:n needs n >= 2 (got {n})")
            out.extend(np.linspace(parse_speed(a), parse_speed(b), int(n)).tolist())
        else:
            out.append(parse_speed(it))
    if len(out) > MAX_SPEEDS:
        raise ValueError(f"{len(out)} speeds: more than {MAX_SPEEDS}")
    return out


def arg_speeds(items, option):
    """parse_speeds of a command's speed options (each item already checked by argparse; the
    total count is checked here) — a UsageError naming the option."""
    try:
        return parse_speeds(items)
    except ValueError as exc:
        raise UsageError(f"{option}: {exc}") from None


# ----------------------------------------------------------------------------- output

def strict_json(value):
    """``value`` with every non-finite float (a Campbell mode absent at a speed, an undefined
    ratio) as None, so that ``--json`` output is strict JSON (null, never NaN / Infinity)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [strict_json(v) for v in value]
    return value


def emit(args, payload, text_lines):
    """The one output path of every sub-command: ``payload`` as strict JSON on stdout with
    ``--json``, else the text lines."""
    if args.json:
        json.dump(strict_json(payload), sys.stdout, indent=1, allow_nan=False)
        sys.stdout.write("\n")
    else:
        print("\n".join(text_lines))


# ----------------------------------------------------------------------------- models

def load_system(name, overrides=None):
    """(model, assembled system) of a model file or shipped model name with ``--set``
    overrides (a ModelError on bad input: exit 2)."""
    from windmill_fe import io
    from windmill_fe.system.assembly import assemble
    model = io.load_model(name, overrides=overrides or None)
    return model, assemble(model)


def model_command(subparsers, name, help_, default=None):
    """Add a sub-command taking a model (positional; optional with a ``default``) and
    ``--set PATH=VALUE`` overrides; returns its parser."""
    sp = subparsers.add_parser(name, help=help_)
    if default is None:
        sp.add_argument("model", help="YAML model file, or the name of a shipped model")
    else:
        sp.add_argument("model", nargs="?", default=default,
                        help=f"YAML model file or shipped model name (default: {default})")
    sp.add_argument("--set", action="append", metavar="PATH=VALUE",
                    help="override a YAML value by its path, e.g. elements[2].k=1e7")
    return sp


# ----------------------------------------------------------------------------- argparse types

def int_in(lo: int | None = None, hi: int | None = None, what: str = "an integer"):
    """argparse type: an integer in [lo, hi]."""
    def parse(text):
        try:
            v = int(str(text).strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
        if lo is not None and v < lo:
            raise argparse.ArgumentTypeError(f"must be >= {lo} (got {v})")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi} (got {v})")
        return v
    parse.__name__ = what
    return parse


def harmonics_arg(text):
    """argparse type of ``--harmonics``: H (an integer in [0, 100000]) or adaptive H, 'auto'
    or 'auto:HMIN:HMAX[:TOL]' -> {"h_min", "h_max", "tol"} (None: the defaults of
    windmill_fe.solvers.adaptive_harmonics); HMIN <= HMAX, 0 < TOL < 1."""
    t = str(text).strip().lower()
    if not t.startswith("auto"):
        return int_in(0, 100_000)(t)
    parts = t.split(":")
    if parts[0] != "auto" or len(parts) not in (1, 3, 4):
        raise argparse.ArgumentTypeError(f"not a harmonic spec: {text!r} (H, 'auto' or "
                                         "'auto:HMIN:HMAX[:TOL]', e.g. auto:3:41:1e-3)")
    out = {"h_min": None, "h_max": None, "tol": None}
    if len(parts) >= 3:
        out["h_min"] = int_in(1, 100_000)(parts[1])
        out["h_max"] = int_in(1, 100_000)(parts[2])
        if out["h_min"] > out["h_max"]:
            raise argparse.ArgumentTypeError(f"{text!r}: HMIN = {out['h_min']} > HMAX = "
                                             f"{out['h_max']}")
    if len(parts) == 4:
        out["tol"] = float_in(0.0, 1.0, lo_open=True)(parts[3])
        if out["tol"] >= 1.0:
            raise argparse.ArgumentTypeError(f"{text!r}: TOL must be below 1")
    return out


def subharmonic_arg(text):
    """argparse type of ``--subharmonic``: ν (an integer in [1, 1000]) or 'auto' (start at
    ν = 1 and follow the period doublings and sub-harmonic resonances)."""
    t = str(text).strip().lower()
    return "auto" if t == "auto" else int_in(1, 1000)(t)


def float_in(lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
             what: str = "a number"):
    """argparse type: a finite number in [lo, hi] (or (lo, hi] with ``lo_open``)."""
    def parse(text):
        try:
            v = float(str(text).strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"must be a finite number (got {text!r})")
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise argparse.ArgumentTypeError(f"must be {'>' if lo_open else '>='} {lo:g} "
                                             f"(got {v:g})")
        if hi is not None and v > hi:
            raise argparse.ArgumentTypeError(f"must be <= {hi:g} (got {v:g})")
        return v
    parse.__name__ = what
    return parse


def _checked_speed(text) -> float:
    try:
        v = parse_speed(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(
            f"not a speed: {text!r} ({exc}; expected e.g. 120, '3000 rpm' or '50 Hz')") from None
    if abs(v) > MAX_SPEED:
        raise argparse.ArgumentTypeError(f"speed {text!r} = {v:.3g} rad/s is beyond "
                                         f"{MAX_SPEED:g} rad/s")
    return v


def speed_arg(text):
    """argparse type: one finite speed within ±MAX_SPEED (the text is kept: units are parsed
    where it is used)."""
    _checked_speed(text)
    return text


def speeds_arg(text):
    """argparse type: a speed or 'start:stop:n' (2 <= n <= MAX_SPEEDS, start != stop)."""
    if ":" not in str(text):
        return speed_arg(text)
    parts = str(text).split(":")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"not a speed range: {text!r} (expected start:stop:n, "
                                         "e.g. 0:3000rpm:31)")
    a, b = _checked_speed(parts[0]), _checked_speed(parts[1])
    try:
        n = int(parts[2])
    except ValueError:
        raise argparse.ArgumentTypeError(f"speed range {text!r}: the count n must be an "
                                         f"integer (got {parts[2]!r})") from None
    if not 2 <= n <= MAX_SPEEDS:
        raise argparse.ArgumentTypeError(f"speed range {text!r}: the count n must lie in "
                                         f"[2, {MAX_SPEEDS}] (got {n})")
    if a == b:
        raise argparse.ArgumentTypeError(f"speed range {text!r}: start and stop are equal")
    return text


# ----------------------------------------------------------------------------- output locations

def _probe_folder(folder: Path, option: str, target: Path) -> None:
    """The folder exists, is a folder and a file can be created in it."""
    if not folder.exists():
        raise UsageError(f"{option} {target}: the folder {folder} does not exist")
    if not folder.is_dir():
        raise UsageError(f"{option} {target}: {folder} is not a folder")
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".windmill-probe-"):
            pass
    except OSError as exc:
        raise UsageError(f"{option} {target}: the folder {folder} is not writable "
                         f"({exc.strerror or exc})") from None


def _image_suffixes() -> tuple[str, ...]:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    return tuple("." + k for k in FigureCanvasAgg(Figure()).get_supported_filetypes())


IMAGE_SUFFIXES = None  # filled on first use (matplotlib is imported lazily)


def check_output_file(path, option: str, suffixes=None, image: bool = False) -> Path:
    """Refuse an output file that cannot be written, before any computation: its folder
    missing / not a folder / not writable, the path itself a folder or a read-only file, a
    suffix outside ``suffixes`` (``image``: the formats matplotlib writes; no suffix: PNG)."""
    global IMAGE_SUFFIXES
    if path is None:
        return None
    text = str(path)
    if not text.strip():
        raise UsageError(f"{option}: empty file name")
    p = Path(text)
    if image:
        if IMAGE_SUFFIXES is None:
            IMAGE_SUFFIXES = _image_suffixes()
        suffixes = IMAGE_SUFFIXES
    if suffixes is not None and p.suffix and p.suffix.lower() not in suffixes:
        raise UsageError(f"{option} {p}: unsupported file type {p.suffix!r} (supported: "
                         f"{', '.join(sorted(suffixes))})")
    if p.is_dir():
        raise UsageError(f"{option} {p}: is a folder, not a file")
    _probe_folder(p.parent if str(p.parent) else Path("."), option, p)
    if p.exists() and not os.access(p, os.W_OK):
        raise UsageError(f"{option} {p}: the file exists and is read-only")
    return p


def check_output_dir(path, option: str) -> Path:
    """Refuse an output folder that cannot be created or written: an existing non-folder, or
    a nearest existing ancestor that is not a writable folder."""
    text = str(path)
    if not text.strip():
        raise UsageError(f"{option}: empty folder name")
    p = Path(text)
    if p.exists():
        if not p.is_dir():
            raise UsageError(f"{option} {p}: exists and is not a folder")
        _probe_folder(p, option, p)
        return p
    anc = p.parent
    while not anc.exists() and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise UsageError(f"{option} {p}: {anc} is a file, not a folder")
    _probe_folder(anc, option, p)
    return p


# ----------------------------------------------------------------------------- memory bounds

def _gib(b: float) -> str:
    return f"{b / 2 ** 30:.3g} GiB"


def check_hbm_size(n_dof: int, n_nl: int, harmonics: int, nu: int, stability: bool) -> None:
    """Refuse a harmonic-balance run whose estimated memory exceeds MEMORY_LIMIT_BYTES.

    Estimate [bytes] with n_b = 2H + 1 real coefficient blocks, n_u = n_nl · n_b unknowns (the
    condensed HBM) and N = 4 n_b AFT samples: the dense Jacobian 8 n_u², the Hill matrix of the
    stability analysis 16 (2 n_u)² (complex, if computed), the condensation 16 (H + 1) n_dof n_nl
    (Z_ss⁻¹ Z_sm per harmonic) and the sampled element Jacobians 16 N n_nl²."""
    H = int(harmonics)
    n_b = 2 * H + 1
    n_u = max(int(n_nl), 1) * n_b
    need = (8.0 * n_u ** 2 + (64.0 * n_u ** 2 if stability else 0.0)
            + 16.0 * (H + 1) * n_dof * max(n_nl, 1) + 16.0 * 4 * n_b * max(n_nl, 1) ** 2)
    if need > MEMORY_LIMIT_BYTES:
        raise UsageError(
            f"--harmonics {H} --subharmonic {nu}: harmonic balance on {n_nl} contact DOFs "
            f"({n_dof} DOFs) would need about {_gib(need)} ({n_u} unknowns{', with Hill stability' if stability else ''}), "
            f"beyond the limit of {_gib(MEMORY_LIMIT_BYTES)} (WINDMILL_MEMORY_LIMIT_GB): use "
            "fewer harmonics" + ("" if not stability else " or --no-stability"))


def check_shooting_size(n_state: int, segments: int, steps: int, nu: int) -> None:
    """Refuse a shooting run whose estimated memory exceeds MEMORY_LIMIT_BYTES: per Radau IIA
    step the stage matrices of every arc, 8 · 9 n_s² · segments, the sensitivities
    8 · n_s² · segments (n_s = 2 × DOFs of the integrated problem), and the stored states of the
    ν · steps samples per period, 8 n_s ν · steps; and at most MAX_STEPS_PER_PERIOD steps per
    period (a bound on the time of one trajectory)."""
    n_s = int(n_state)
    if nu * steps > MAX_STEPS_PER_PERIOD:
        raise UsageError(
            f"--steps {steps} --subharmonic {nu}: {nu * steps} Radau IIA steps per period (ν × "
            f"steps) is beyond {MAX_STEPS_PER_PERIOD}: every Newton iteration of every point "
            "would integrate that many implicit steps (use fewer --steps, or --method hbm)")
    need = 8.0 * 10 * n_s ** 2 * segments + 8.0 * n_s * nu * steps * 2
    if need > MEMORY_LIMIT_BYTES:
        raise UsageError(
            f"--segments {segments} --steps {steps} --subharmonic {nu}: shooting on {n_s} states "
            f"would need about {_gib(need)}, beyond the limit of {_gib(MEMORY_LIMIT_BYTES)} "
            "(WINDMILL_MEMORY_LIMIT_GB): reduce --modes, --segments or --steps")


# ----------------------------------------------------------------------------- result files

def read_result(path, option: str = "result file"):
    """Load a result file for plot / animate / export; anything that keeps it from loading
    (missing, not a result, truncated, corrupted or forged archive, oversized arrays) is a
    UsageError naming the file — never a traceback."""
    import zipfile

    from windmill_fe.results import load_result
    p = Path(str(path))
    if not p.exists():
        raise UsageError(f"{p}: no such result file")
    if not p.is_file():
        raise UsageError(f"{p}: not a file")
    try:
        return load_result(p)
    except (ValueError, KeyError, TypeError, AttributeError, IndexError, EOFError, OSError,
            zipfile.BadZipFile, UnicodeError, MemoryError, OverflowError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise UsageError(f"{p}: cannot read this {option} ({type(exc).__name__}: "
                         f"{msg or 'malformed'})") from None


def save_result(result, path, model):
    """``result.save(path)`` recording the model's hash and the package version (animate /
    export / plot --model check the hash)."""
    return result.save(path, model=model)


def inconsistent_result(path, exc) -> str:
    """The message for a result file that loaded but whose arrays do not fit its type (a
    TypeError / IndexError while using it: forged or corrupted contents)."""
    return (f"{path}: the result's contents do not fit its type (a corrupted or forged file?): "
            f"{type(exc).__name__}: {exc}")


def model_hash_of(model) -> str:
    """The model's content hash (windmill_fe.model.model_hash, the one results record)."""
    from windmill_fe.model import model_hash
    return str(model_hash(model))


def check_same_model(result, model, path, force: bool = False) -> None:
    """Refuse a result computed on another model than ``model`` (the result records the
    model's hash; results without one, and ``--force``, pass)."""
    recorded = getattr(result, "model_hash", None)
    if recorded is None or force:
        return
    recorded = str(recorded.item() if hasattr(recorded, "item") else recorded)
    if not recorded or recorded == "None":
        return
    actual = model_hash_of(model)
    if recorded != actual:
        raise UsageError(f"{path}: the result was computed on another model (model hash "
                         f"{recorded[:12]}…) than --model {getattr(model, 'name', '?')} "
                         f"({actual[:12]}…, with its --set overrides): give the model it was "
                         "computed on, or --force to use it anyway")
