"""Checks and interpolation of sampled records shared by the signal modules of
:mod:`windmill_fe.post.signals`: finite 1-D arrays, positive numbers, strictly increasing times, a
strictly monotonic spool angle, uniform sampling, and cubic-spline resampling (O(h⁴)).

Every check raises a ValueError naming the argument and what was found. Units: t [s], φ [rad].
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

TWO_PI = 2.0 * np.pi


def finite_vector(x, name: str, *, complex_ok: bool = True, min_len: int = 1) -> np.ndarray:
    """1-D finite array ``x`` or a ValueError naming ``name`` and what was found."""
    a = np.asarray(x)
    if a.dtype.kind not in ("f", "i", "u", "c", "b"):
        raise ValueError(f"{name}: expected a numeric array, found dtype {a.dtype}")
    if a.dtype.kind == "c" and not complex_ok:
        raise ValueError(f"{name}: expected real values, found a complex array")
    if a.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, found shape {a.shape}")
    if a.size < min_len:
        raise ValueError(f"{name}: expected at least {min_len} samples, found {a.size}")
    if not np.all(np.isfinite(a)):
        bad = int(np.flatnonzero(~np.isfinite(a))[0])
        raise ValueError(f"{name}: non-finite value {a[bad]} at index {bad}")
    return a.astype(complex if a.dtype.kind == "c" else float, copy=False)


def positive_number(x, name: str) -> float:
    """``float(x)`` if it is positive and finite, else a ValueError naming ``name``."""
    v = float(x)
    if not (np.isfinite(v) and v > 0):
        raise ValueError(f"{name}: expected a positive finite number, found {x!r}")
    return v


def same_length_vectors(ref: np.ndarray, ref_name: str, arrays: Sequence, names: Sequence[str]):
    """Each of ``arrays`` as a :func:`finite_vector` of ``ref``'s length, else a ValueError."""
    out = []
    for a, nm in zip(arrays, names):
        v = finite_vector(a, nm)
        if v.size != ref.size:
            raise ValueError(f"{nm}: expected {ref.size} samples (as {ref_name}), found {v.size}")
        out.append(v)
    return out


def check_increasing(x: np.ndarray, name: str) -> None:
    """A ValueError naming the first pair of ``x`` that does not strictly increase."""
    d = np.diff(x)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        raise ValueError(f"{name}: expected strictly increasing values, found {name}[{i}] = "
                         f"{x[i]!r} followed by {name}[{i + 1}] = {x[i + 1]!r}")


def monotonic_angle(phi: np.ndarray) -> tuple[float, np.ndarray]:
    """(sign s, s·(φ − φ0)) of a strictly monotonic spool angle, else a ValueError."""
    if phi.size < 2:
        raise ValueError(f"phi: expected at least 2 samples, found {phi.size}")
    s = 1.0 if phi[-1] >= phi[0] else -1.0
    u = s * (phi - phi[0])
    d = np.diff(u)
    if np.any(d <= 0):
        i = int(np.flatnonzero(d <= 0)[0])
        raise ValueError(f"phi: the spool angle must be strictly monotonic; phi[{i}] = {phi[i]!r},"
                         f" phi[{i + 1}] = {phi[i + 1]!r} (a stopped or reversing spool?)")
    return s, u


def is_uniform(x: np.ndarray, rtol: float = 1e-9) -> bool:
    """True if the steps of ``x`` equal their mean to ``rtol``."""
    d = np.diff(x)
    return bool(d.size and np.all(np.abs(d - d.mean()) <= rtol * abs(d.mean())))


def cubic_spline(x, y):
    """SciPy's not-a-knot cubic spline through (x, y) along y's last axis."""
    from scipy.interpolate import CubicSpline
    return CubicSpline(x, y, axis=-1)


def resample(x_old: np.ndarray, x_new: np.ndarray, signals: list) -> list:
    """Cubic-spline values of every signal at x_new (O(h⁴) for smooth signals)."""
    if not signals:
        return []
    stack = np.vstack(signals)
    return list(cubic_spline(x_old, stack)(x_new))


def real_like(values: list, like: list) -> list:
    """``values`` with the imaginary part dropped where the matching ``like`` signal is real."""
    return [v if np.iscomplexobj(o) else np.real(v) for v, o in zip(values, like)]
