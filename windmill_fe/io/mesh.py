"""Mesh import through meshio: points become nodes, cells become elements.

meshio prints to the terminal and may call ``sys.exit`` on an unreadable file; :func:`read_mesh`
silences it and turns every failure into a :class:`MeshError` with a plain message.
"""
from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np


class MeshError(ValueError):
    """A mesh file that is missing or cannot be read."""


@dataclass
class MeshData:
    """Points (n, 3) [m] and cells by meshio cell type (each an (m, k) int array)."""

    path: Path
    points: np.ndarray
    cells: dict[str, np.ndarray] = field(default_factory=dict)


def read_mesh(path: str | Path) -> MeshData:
    """Read a meshio-readable file; 2D points get z = 0. Raises :class:`MeshError`."""
    path = Path(path)
    if not path.is_file():
        raise MeshError(f"mesh file not found: {str(path)!r}")
    try:
        import meshio
    except ImportError as exc:  # pragma: no cover - meshio is a dependency
        raise MeshError(f"reading meshes needs meshio ({exc})") from None
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            mesh = meshio.read(str(path))
    except (Exception, SystemExit) as exc:
        said = " ".join(out.getvalue().split())
        why = said or f"{type(exc).__name__}: {exc}"
        raise MeshError(f"cannot read mesh file {str(path)!r}: {why}") from None
    pts = np.asarray(mesh.points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (1, 2, 3):
        raise MeshError(f"mesh file {str(path)!r}: points of shape {pts.shape} (expected "
                        "(n, 1..3))")
    pts = np.hstack([pts, np.zeros((len(pts), 3 - pts.shape[1]))])
    if not np.isfinite(pts).all():
        row = int(np.argwhere(~np.isfinite(pts))[0][0])
        raise MeshError(f"mesh file {str(path)!r}: point {row} has a non-finite coordinate "
                        f"{pts[row].tolist()}")
    cells: dict[str, list[np.ndarray]] = {}
    for block in mesh.cells:
        cells.setdefault(block.type, []).append(np.asarray(block.data, dtype=np.int64))
    return MeshData(path, pts, {k: np.concatenate(v) for k, v in cells.items()})


__all__ = ["MeshData", "MeshError", "read_mesh"]
