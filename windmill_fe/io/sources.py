"""Where a YAML model comes from: a file, a shipped model name or text, read as UTF-8 within the
stated size limit; every failure a :class:`~windmill_fe.errors.ModelError` naming the file."""
from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from windmill_fe.errors import ModelError, Problem
from windmill_fe.io.wording import did_you_mean
from windmill_fe.io.yamlnodes import LocatedProblem


def shipped_models() -> list[str]:
    """Names of the models shipped in ``windmill_fe.models`` (load them by bare name)."""
    return sorted(_shipped_files())


#: sub-folders of ``windmill_fe.models`` whose models are shipped by bare name too
SHIPPED_SUBFOLDERS = ("engine",)


def _shipped_files() -> dict:
    """{name: resource} of the shipped models (models/*.yaml and models/engine/*.yaml)."""
    try:
        root = resources.files("windmill_fe.models")
        found = {}
        for folder in (root, *(root / sub for sub in SHIPPED_SUBFOLDERS)):
            if folder.is_dir():
                found.update({p.name[:-5]: p for p in folder.iterdir()
                              if p.name.endswith(".yaml") and p.name[:-5] not in found})
        return found
    except (ModuleNotFoundError, FileNotFoundError, NotADirectoryError):
        return {}


def shipped_model_path(name: str) -> Path | None:
    """Path of the shipped model ``name`` (with or without ``.yaml``), or None."""
    if not name or "/" in name or "\\" in name:
        return None
    stem = name[:-5] if name.endswith(".yaml") else name
    found = _shipped_files().get(stem)
    return None if found is None else Path(str(found))


def read_source(path_or_text, text) -> tuple[str, str, Path, str | None, str]:
    """(YAML text, file label, base directory for relative paths, source, default name)."""
    if text is None and isinstance(path_or_text, str) and "\n" in path_or_text:
        text, path_or_text = path_or_text, None
    if text is not None:
        if not isinstance(text, str):
            raise ModelError(Problem(f"text= must be a string, found {type(text).__name__}"))
        if len(text) > max_model_bytes():
            raise ModelError(Problem(f"the model text has {len(text)} characters, more than the "
                                     f"limit of {max_model_bytes()} (WINDMILL_MAX_MODEL_BYTES); "
                                     "put large meshes in a mesh file",
                                     file=str(path_or_text) if path_or_text else None))
        if path_or_text is None:
            return text, "<string>", Path.cwd(), None, "model"
        p = Path(path_or_text)
        return text, str(p), p.parent, str(p), p.stem
    if path_or_text is None:
        raise ModelError(Problem("load_model needs a file path, a shipped model name or text="))
    p = Path(path_or_text)
    if not p.is_file():
        shipped = shipped_model_path(str(path_or_text))
        if shipped is None:
            names = shipped_models()
            why = "is a directory" if p.is_dir() else "no such file"
            hint = did_you_mean(p.stem, names) if p.parent == Path(".") else ""
            raise ModelError(LocatedProblem(
                f"cannot read the model: {why}{hint}; shipped models: "
                f"{', '.join(names) or 'none'}", file=str(p)))
        p = shipped
    return read_text_file(p, "the model"), str(p), p.parent, str(p), p.stem


#: largest YAML input file [bytes] (environment variable WINDMILL_MAX_MODEL_BYTES overrides):
#: ~270 000 explicit elements, ~3 GB while loading; mesh files are not limited by it
MAX_MODEL_BYTES = 32 * 2**20


def limit_from_environment(variable: str, default: int) -> int:
    """A size limit: the number in the environment ``variable`` (``"1e6"`` accepted), else
    ``default`` (also when the variable is not a number)."""
    text = os.environ.get(variable)
    try:
        return int(float(text)) if text else default
    except ValueError:
        return default


def max_model_bytes() -> int:
    """The stated YAML size limit: :data:`MAX_MODEL_BYTES` or WINDMILL_MAX_MODEL_BYTES."""
    return limit_from_environment("WINDMILL_MAX_MODEL_BYTES", MAX_MODEL_BYTES)


def read_text_file(path, what: str = "the file") -> str:
    """The UTF-8 text of ``path`` (a BOM is dropped); a ModelError naming the file (and the line
    of the first byte that is not UTF-8) if it cannot be read or decoded. For every YAML input
    file (models, updating parameter files)."""
    p = Path(path)
    limit = max_model_bytes()
    try:
        size = p.stat().st_size
        if size > limit:
            raise ModelError(LocatedProblem(
                f"{what} is {size} bytes, more than the limit of {limit} bytes "
                f"(WINDMILL_MAX_MODEL_BYTES); a YAML value costs ~1 kB of memory when loading: "
                "put large meshes in a mesh file (nodes: - mesh: {file: ...}, elements: - "
                "cells: {...})", file=str(p)))
        data = p.read_bytes()
    except OSError as exc:
        raise ModelError(LocatedProblem(f"cannot read {what}: {exc.strerror or exc}",
                                        file=str(p))) from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[:exc.start].count(b"\n") + 1
        column = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ModelError(Problem(f"the file is not UTF-8 text ({exc.reason} at byte "
                                 f"{exc.start}); save it as UTF-8", file=str(p), line=line,
                                 column=column)) from None
