"""Atomic file writes: nothing half-written.

Every file windmill_fe writes (results, plots, renders, animations, exports, JSON, CSV,
summaries) goes through :func:`atomic_path`: the writer fills a temporary file in the target
folder (``.<name>.<random>.part<suffix>``, so format-by-extension writers such as matplotlib,
Pillow or ffmpeg see the right suffix), the file is flushed to disk and then renamed onto the
target with :func:`os.replace` — atomic on POSIX and Windows within one file system. A reader
therefore sees the old complete file or the new complete file, never a truncated one; a writer
that fails (or is interrupted) removes its temporary file and leaves the target untouched. A
process killed with SIGKILL may leave a hidden ``*.part*`` file behind (:func:`is_partial`,
:func:`remove_partials`), never a truncated target.
"""
from __future__ import annotations

import json
import os
import re
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator

_PARTIAL = re.compile(r"^\..+\.[A-Za-z0-9_]{6,}\.part(\.[^.]*)?$")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_MODE = 0o666 & ~_umask()  # the permissions open() would give a new file


def is_partial(path) -> bool:
    """True for a temporary file of :func:`atomic_path` (left behind only by a killed writer)."""
    return bool(_PARTIAL.match(Path(path).name))


def remove_partials(folder) -> list[Path]:
    """Delete the temporary files a killed writer left in ``folder``; returns them."""
    gone = []
    folder = Path(folder)
    if not folder.is_dir():
        return gone
    for p in folder.iterdir():
        if is_partial(p) and p.is_file():
            try:
                p.unlink()
                gone.append(p)
            except OSError:
                pass
    return gone


@contextmanager
def atomic_path(path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix) to write to; when the block ends
    without an exception, the file is fsync'ed and renamed onto ``path``; otherwise (any
    exception, KeyboardInterrupt included) it is removed and ``path`` is left as it was.

    >>> with atomic_path("out/plot.png") as tmp:   # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    path = Path(path)
    folder = path.parent
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=f".part{path.suffix}",
                               dir=folder if str(folder) else ".")
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        os.chmod(tmp, _MODE)
        with open(tmp, "rb+") as fh:  # the data are on disk before the name points at them
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            tmp.unlink()
        except OSError:
            pass
        raise


@contextmanager
def atomic_open(path, mode: str = "w", encoding: str | None = "utf-8", newline=None):
    """``open(path, mode)`` on a temporary file renamed onto ``path`` when the block ends
    cleanly (see :func:`atomic_path`). ``mode`` is "w" or "wb"."""
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open writes whole files: mode 'w' or 'wb', not {mode!r}")
    with atomic_path(path) as tmp:
        if mode == "wb":
            with open(tmp, "wb") as fh:
                yield fh
        else:
            with open(tmp, "w", encoding=encoding, newline=newline) as fh:
                yield fh


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically; returns the path."""
    with atomic_open(path, "w", encoding=encoding) as fh:
        fh.write(text)
    return Path(path)


def write_json(path, obj: Any, **kw) -> Path:
    """Write ``obj`` as JSON (``json.dumps(obj, **kw)``, indent 1 by default) atomically."""
    kw.setdefault("indent", 1)
    return write_text(path, json.dumps(obj, **kw) + "\n")


def save_figure(fig, path, **kw) -> Path:
    """``fig.savefig(path, **kw)`` atomically (the format follows the suffix of ``path``);
    returns the path."""
    path = Path(path)
    kw.setdefault("format", path.suffix[1:].lower() or None)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, **kw)
    return path


__all__ = ["atomic_path", "atomic_open", "write_bytes", "write_text", "write_json",
           "save_figure", "is_partial", "remove_partials"]
