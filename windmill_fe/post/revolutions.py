"""Records cut and sampled by shaft revolution (seed 5.4, 6.3.3): integer-revolution trimming
from the spool angle or a 1/rev pulse (leakage-free spectra), the 1/rev strobe with its cluster
count, and per-revolution envelopes. Units: t [s], φ [rad], speeds [rad/s].
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from windmill_fe.post.sampled import (TWO_PI, check_increasing, cubic_spline, finite_vector,
                                      is_uniform, monotonic_angle, positive_number, real_like,
                                      resample, same_length_vectors)


def trim_to_revolutions(t, phi, *signals, n_rev: int | None = None, uniform: str = "auto"):
    """Cut a record to an integer number k of shaft revolutions of the spool angle φ.

    Returns ``(t, *signals)`` covering φ ∈ [φ0, φ0 + 2πk) with the end sample excluded (so the
    record is one period of every component at p/q EO with q | k: those fall exactly on DFT
    lines). k = ``n_rev`` or the largest that fits. Pass φ among ``signals`` to get it trimmed.

    When a sample falls on φ0 + 2πk (to 1e-8 of a step; e.g. ``integrate`` output, uniform in
    φ) the record is sliced, bit for bit. Otherwise the end point is interpolated and the span
    is resampled by cubic splines (O(h⁴)) onto as many points as it held, uniform in time
    (``uniform='time'``) or in angle (``'angle'``, an order-tracking resample for varying speed);
    ``'auto'`` keeps the input's kind (uniform in φ and not in t → 'angle', else 'time').

    Errors: mismatched lengths, non-increasing t, non-monotonic φ, a record shorter than one
    revolution, or n_rev larger than the record.
    """
    tt = finite_vector(t, "t", complex_ok=False, min_len=2)
    ph = same_length_vectors(tt, "t", [phi], ["phi"])[0].real
    sig = same_length_vectors(tt, "t", signals, [f"signals[{i}]" for i in range(len(signals))])
    check_increasing(tt, "t")
    _, u = monotonic_angle(ph)
    if uniform not in ("auto", "time", "angle"):
        raise ValueError(f"uniform: expected 'auto', 'time' or 'angle', found {uniform!r}")
    step = float(np.median(np.diff(u)))
    k_max = int(math.floor((u[-1] + 1e-8 * step) / TWO_PI))
    if k_max < 1:
        raise ValueError(f"phi: the record spans {u[-1] / TWO_PI:.6g} revolutions, shorter than "
                         f"one revolution; nothing to trim to")
    if n_rev is None:
        k = k_max
    else:
        if int(n_rev) != n_rev or n_rev < 1:
            raise ValueError(f"n_rev: expected a positive integer, found {n_rev!r}")
        k = int(n_rev)
        if k > k_max:
            raise ValueError(f"n_rev: the record spans only {u[-1] / TWO_PI:.6g} revolutions, "
                             f"{k} were asked for")
    u_end = TWO_PI * k
    i_end = int(np.searchsorted(u, u_end - 1e-8 * step))
    if i_end < u.size and abs(u[i_end] - u_end) <= 1e-8 * step:
        return (tt[:i_end], *[x[:i_end] for x in sig])
    n = int(np.searchsorted(u, u_end))  # samples with u < u_end
    if uniform == "auto":
        uniform = "angle" if (is_uniform(u, 1e-8) and not is_uniform(tt, 1e-8)) else "time"
    t_of_u = cubic_spline(u, tt)
    if uniform == "time":
        t_end = float(t_of_u(u_end))
        t_new = tt[0] + (t_end - tt[0]) * np.arange(n) / n
        vals = resample(tt, t_new, sig)
    else:
        u_new = u_end * np.arange(n) / n
        t_new = t_of_u(u_new)
        vals = resample(u, u_new, sig)
    return (t_new, *real_like(vals, sig))


def trim_by_once_per_rev(t, pulse, *signals, threshold: float | None = None,
                         n_rev: int | None = None, interpolate: bool | None = None):
    """Cut a record to an integer number of revolutions marked by a 1/rev (tacho) pulse.

    A revolution starts at each rising crossing of ``threshold`` (default: mid-range of the
    pulse). ``interpolate``: place the crossing between samples by linear interpolation
    (default: yes unless the pulse has only two levels, a digital tacho, whose edge is its first
    high sample). The record runs from the first edge to the edge k = ``n_rev`` (default: the
    last) later, end excluded; it is sliced when both edges are samples, else resampled
    uniformly in time by cubic splines over [first edge, k-th edge). Returns ``(t, *signals)``.
    """
    tt = finite_vector(t, "t", complex_ok=False, min_len=2)
    p = same_length_vectors(tt, "t", [pulse], ["pulse"])[0]
    if np.iscomplexobj(p):
        raise ValueError("pulse: expected a real tacho signal, found complex values")
    sig = same_length_vectors(tt, "t", signals, [f"signals[{i}]" for i in range(len(signals))])
    check_increasing(tt, "t")
    lo, hi = float(p.min()), float(p.max())
    if hi == lo:
        raise ValueError("pulse: the tacho signal is constant; no 1/rev edges found")
    thr = 0.5 * (lo + hi) if threshold is None else float(threshold)
    if interpolate is None:
        interpolate = np.unique(p).size > 2
    below = p < thr
    edge = np.flatnonzero(below[:-1] & ~below[1:]) + 1  # first sample at/above threshold
    if edge.size < 2:
        raise ValueError(f"pulse: found {edge.size} rising edge(s) through {thr:g}; at least 2 "
                         f"(one full revolution) are needed")
    if interpolate:
        a, b = p[edge - 1], p[edge]
        t_edge = tt[edge - 1] + (thr - a) / (b - a) * (tt[edge] - tt[edge - 1])
    else:
        t_edge = tt[edge]
    k_max = edge.size - 1
    k = k_max if n_rev is None else int(n_rev)
    if n_rev is not None and (int(n_rev) != n_rev or not 1 <= k <= k_max):
        raise ValueError(f"n_rev: expected an integer in 1..{k_max} (revolutions between "
                         f"edges), found {n_rev!r}")
    t_a, t_b = float(t_edge[0]), float(t_edge[k])
    i0 = int(np.searchsorted(tt, t_a))
    i1 = int(np.searchsorted(tt, t_b))
    on = (not interpolate) or (tt[min(i0, tt.size - 1)] == t_a and tt[min(i1, tt.size - 1)] == t_b)
    if on:
        return (tt[i0:i1], *[x[i0:i1] for x in sig])
    n = i1 - i0
    t_new = t_a + (t_b - t_a) * np.arange(n) / n
    return (t_new, *real_like(resample(tt, t_new, sig), sig))


# ============================================================================ strobe

def strobe(t, phi, r, *, phase0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """1/rev strobe (seed 6.3.3): (times [s], r) where φ ≡ ``phase0`` (mod 2π) [rad].

    Crossings are located and r evaluated there by cubic splines in φ (exact at samples that
    lie on a crossing, O(h⁴) between), all crossings at once. A ν-periodic orbit (components at
    multiples of Ω/ν) shows ν distinct points (:func:`count_clusters`).
    """
    tt = finite_vector(t, "t", complex_ok=False, min_len=2)
    ph, x = same_length_vectors(tt, "t", [phi, r], ["phi", "r"])
    ph = ph.real
    check_increasing(tt, "t")
    s, u = monotonic_angle(ph)
    a = s * (ph[0] - float(phase0))  # u of the crossings: 2πm − a, m integer
    m = np.arange(math.ceil(a / TWO_PI - 1e-12), math.floor((u[-1] + a) / TWO_PI + 1e-12) + 1)
    uc = TWO_PI * m - a
    uc = uc[(uc >= -1e-12 * TWO_PI) & (uc <= u[-1] * (1 + 1e-14))]
    uc = np.clip(uc, 0.0, u[-1])
    if uc.size == 0:
        return np.zeros(0), np.zeros(0, dtype=x.dtype)
    vals = cubic_spline(u, np.vstack([tt.astype(x.dtype), x]))(uc)
    return vals[0].real, (vals[1] if np.iscomplexobj(x) else vals[1].real)


def count_clusters(points, tol: float | None = None) -> int:
    """Number of distinct clusters in a set of points (complex, or (n, 2) real).

    Two points belong to one cluster when a chain of points closer than ``tol`` joins them
    (single linkage; a k-d tree, no n² loop). Default ``tol``: 1e-3 × the largest |point|
    (the orbit's size about the origin, i.e. the bearing centre).
    """
    p = np.asarray(points)
    if p.ndim == 1:
        p = finite_vector(p, "points", min_len=0)
        xy = np.column_stack([p.real, p.imag]) if np.iscomplexobj(p) else p[:, None]
    elif p.ndim == 2:
        xy = np.asarray(p, dtype=float)
    else:
        raise ValueError(f"points: expected complex (n,) or real (n, d), found shape {p.shape}")
    if xy.shape[0] == 0:
        return 0
    if tol is None:
        scale = float(np.max(np.linalg.norm(xy, axis=1)))
        tol = 1e-3 * scale if scale > 0 else 1e-300
    tol = positive_number(tol, "tol")
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree
    pairs = cKDTree(xy).query_pairs(tol, output_type="ndarray")
    n = xy.shape[0]
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return int(connected_components(g, directed=False)[0])


# ============================================================================ envelope

@dataclass(eq=False)
class RevolutionEnvelope:
    """Per complete revolution j: ``t_start`` [s] (φ = φ0 + 2πj), ``t_end`` [s], mean
    ``speed`` 2π/(t_end − t_start) [rad/s], ``r_max`` / ``r_min`` the largest / smallest |r|
    of the samples in [t_start, t_end)."""

    t_start: np.ndarray
    t_end: np.ndarray
    speed: np.ndarray
    r_max: np.ndarray
    r_min: np.ndarray

    @property
    def speed_hz(self) -> np.ndarray:
        return self.speed / TWO_PI


def revolution_envelope(t, phi, r) -> RevolutionEnvelope:
    """Max |r|, min |r| and mean speed of each complete revolution of φ (vectorized with
    ``reduceat``; the same revolutions as ``TimeHistory.envelope``)."""
    tt = finite_vector(t, "t", complex_ok=False, min_len=2)
    ph, x = same_length_vectors(tt, "t", [phi, r], ["phi", "r"])
    check_increasing(tt, "t")
    s, u = monotonic_angle(ph.real)
    rev = np.floor(u / TWO_PI + 1e-9).astype(np.int64)
    n_full = int(rev[-1])
    if n_full < 1:
        raise ValueError(f"phi: the record spans {u[-1] / TWO_PI:.6g} revolutions, shorter than "
                         f"one revolution")
    keep = rev < n_full
    counts = np.bincount(rev[keep], minlength=n_full)
    if np.any(counts == 0):
        j = int(np.flatnonzero(counts == 0)[0])
        raise ValueError(f"phi: revolution {j} holds no sample (sampling coarser than once per "
                         f"revolution)")
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    a = np.abs(x[keep])
    tb = np.interp(TWO_PI * np.arange(n_full + 1), u, tt)
    return RevolutionEnvelope(tb[:-1], tb[1:], s * TWO_PI / np.diff(tb),
                              np.maximum.reduceat(a, starts), np.minimum.reduceat(a, starts))
