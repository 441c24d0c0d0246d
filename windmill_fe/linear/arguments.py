"""Argument checks shared by the linear analyses (speeds, counts, DOF lists)."""
from __future__ import annotations

import numpy as np


def check_speeds(speeds, what="speeds") -> np.ndarray:
    s = np.atleast_1d(np.asarray(speeds, dtype=float))
    if s.ndim != 1 or s.size == 0:
        raise ValueError(f"{what} must be a non-empty 1-D sequence of speeds [rad/s]")
    if not np.all(np.isfinite(s)):
        raise ValueError(f"{what} must be finite, got {s}")
    return s


def check_positive_int(v, what):
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise ValueError(f"{what} must be a positive integer, got {v!r}")
    return int(v)


def check_dofs(system, items, what) -> tuple[np.ndarray, list]:
    """Indices and (node, DOF) labels of ``items``: (node, dof) pairs, global indices, or names
    of ``system.outputs`` (expanded to their DOFs)."""
    if isinstance(items, (str, int, np.integer)) or (
            isinstance(items, tuple) and len(items) == 2 and isinstance(items[1], str)):
        items = [items]
    idx = []
    dofs = system.dofs
    for it in items:
        if isinstance(it, str):
            if it not in system.outputs:
                raise ValueError(f"unknown {what} {it!r}; named outputs: "
                                 f"{', '.join(system.outputs) or 'none'}")
            idx.extend(system.outputs[it])
        elif isinstance(it, (int, np.integer)) and not isinstance(it, bool):
            if not 0 <= int(it) < system.n:
                raise ValueError(f"{what} index {it} out of range 0..{system.n - 1}")
            idx.append(int(it))
        elif isinstance(it, (tuple, list)) and len(it) == 2:
            try:
                idx.append(system.dof_map.index(int(it[0]), str(it[1])))
            except KeyError as exc:
                raise ValueError(f"{what} {tuple(it)}: {exc.args[0]}") from None
        else:
            raise ValueError(f"{what} {it!r}: expected a (node, dof) pair, a DOF index or an "
                             "output name")
    if not idx:
        raise ValueError(f"no {what} given")
    idx = np.array(idx, dtype=int)
    return idx, [(int(dofs[i][0]), str(dofs[i][1])) for i in idx]
