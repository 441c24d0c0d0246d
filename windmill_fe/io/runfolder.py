"""The output folder of ``windmill run`` and its ``manifest.json``.

A run folder is complete only if its ``manifest.json`` says ``"status": "complete"``; the
manifest is written LAST, atomically, and lists every file of the run (name, bytes, sha256),
the model (name, source, :func:`~windmill_fe.model.model_hash`), the package version and the
settings. On start, :class:`RunFolder` first removes the old manifest (so an old folder is never
mistaken for a complete run of the new model) and the old ``summary.txt``, writes a
``"running"`` manifest naming the new model, then removes the files the old manifest listed,
the fixed output names of a run and the temporary files of killed writers. A run that is interrupted (KeyboardInterrupt:
Ctrl-C, SIGTERM) or fails ends with the manifest ``"interrupted"`` / ``"failed"`` listing the
files written so far; a run killed outright (SIGKILL) leaves ``"running"``. Every file itself is
written atomically (:mod:`.atomic`), so each one present is complete.
"""
from __future__ import annotations

import hashlib
import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from windmill_fe.io.atomic import is_partial, remove_partials, write_json

MANIFEST = "manifest.json"
MANIFEST_FORMAT = "windmill_fe.run"
#: the files ``windmill run`` may write (besides the manifest); glob patterns
RUN_OUTPUTS = ("summary.txt", "modes_0.npz", "campbell.npz", "campbell.png", "unbalance.npz",
               "unbalance.png", "mode_*.png", "contact_time.npz", "contact.gif",
               # the windmilling job (windmill_fe/jobs/report.py)
               "index.html", "branch.csv", "critical_speeds.csv", "branch.png", "contact.png",
               "orbit_*.png", "spectrum_*.png", "results/*.npz")
STATUSES = ("running", "complete", "interrupted", "failed")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _inside(name: str) -> bool:
    """A manifest file name that stays inside the run folder (a name or sub/name)."""
    parts = Path(name).parts
    return bool(parts) and not Path(name).is_absolute() and ".." not in parts and \
        len(parts) <= 2


def read_manifest(folder) -> dict | None:
    """The manifest of a run folder as a dict, or None if there is none (or it is not a
    readable run manifest). ``manifest["status"] == "complete"`` means every listed file is
    the complete output of ``manifest["model"]``."""
    p = Path(folder) / MANIFEST
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("format") != MANIFEST_FORMAT:
        return None
    return doc


class RunFolder:
    """Bookkeeping of one ``windmill run`` into ``folder``; use as a context manager around the
    computation: the manifest ends "complete" if the block ends normally, "interrupted" on a
    KeyboardInterrupt, "failed" on any other exception (which propagates)."""

    def __init__(self, folder, model, settings: dict[str, Any] | None = None):
        from windmill_fe.version import __version__
        from windmill_fe.model import model_hash
        self.folder = Path(folder)
        self.model = {"name": model.name, "source": model.source, "hash": model_hash(model)}
        self.settings = dict(settings or {})
        self.version = __version__
        self.started = _now()
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            old = read_manifest(self.folder)
            # first the old manifest (the folder no longer claims to be complete), then the
            # old report, then a "running" manifest naming the new model, then the old outputs
            (self.folder / MANIFEST).unlink(missing_ok=True)
            (self.folder / "summary.txt").unlink(missing_ok=True)
            self.write("running", "the run has started; files are incomplete until status "
                                  "is complete")
            self._remove_old_outputs(old)
        except OSError as exc:  # before any computation: bad output location = bad input
            from windmill_fe.errors import ModelError, Problem
            raise ModelError([Problem(f"cannot write the output folder: "
                                      f"{exc.strerror or exc}", file=str(self.folder))]) from None

    def _remove_old_outputs(self, old: dict | None) -> None:
        names = set()
        if old is not None:
            for entry in old.get("files", []) or []:
                name = entry.get("name") if isinstance(entry, dict) else None
                if isinstance(name, str) and _inside(name) and name != MANIFEST:
                    names.add(name)
        for pattern in RUN_OUTPUTS:
            names.update(p.relative_to(self.folder).as_posix()
                         for p in self.folder.glob(pattern))
        for name in sorted(names):
            p = self.folder / name
            if p.is_file() or p.is_symlink():
                p.unlink(missing_ok=True)
        remove_partials(self.folder)

    def files(self) -> list[dict]:
        """The files written by this run so far (the :data:`RUN_OUTPUTS` present: the old ones
        were removed on start): name, bytes, sha256."""
        found = {p for pattern in RUN_OUTPUTS for p in self.folder.glob(pattern)}
        return [{"name": p.relative_to(self.folder).as_posix(), "bytes": p.stat().st_size,
                 "sha256": _sha256(p)}
                for p in sorted(found) if p.is_file() and not is_partial(p)]

    def write(self, status: str, message: str = "") -> Path:
        """(Re)write the manifest with ``status`` (one of :data:`STATUSES`)."""
        if status not in STATUSES:
            raise ValueError(f"unknown run status {status!r} (expected {', '.join(STATUSES)})")
        doc = {"format": MANIFEST_FORMAT, "format_version": 1, "status": status,
               "message": message, "model": self.model, "package_version": self.version,
               "settings": self.settings, "started": self.started,
               "finished": None if status == "running" else _now(),
               "files": [] if status == "running" else self.files()}
        return write_json(self.folder / MANIFEST, doc)

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        if kind is None:
            self.write("complete", f"run of model {self.model['name']} complete")
        elif issubclass(kind, KeyboardInterrupt):
            self.write("interrupted", "interrupted (Ctrl-C or SIGTERM); the listed files are "
                                      "complete, the others were not written")
        else:
            self.write("failed", f"{kind.__name__}: {exc}")
        return False


__all__ = ["RunFolder", "read_manifest", "MANIFEST", "RUN_OUTPUTS"]
