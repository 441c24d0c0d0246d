"""Helpers of the eigen-solutions' shapes and eigenvalues: the modal assurance criterion
(:func:`mac`), the normalisation of mode shapes (:func:`normalise_shapes`) and the groups of
equal eigenvalues (:func:`eigenvalue_clusters`)."""
from __future__ import annotations

import numpy as np

CLUSTER_RTOL = 1e-8  # eigenvalues equal within this · |λ|: one degenerate cluster


def eigenvalue_clusters(lam, rtol=CLUSTER_RTOL, multiple_only=False):
    """Groups (index arrays) of eigenvalues equal within rtol·|λ| (chained); ``multiple_only``:
    only those of two or more."""
    lam = np.asarray(lam)
    if lam.size == 0:
        return []
    o = np.lexsort((lam.real, lam.imag))
    ls, a = lam[o], np.abs(lam[o])  # neighbours closer than rtol·max(|λ_i|, |λ_j|) chain
    close = np.abs(ls[1:] - ls[:-1]) <= rtol * np.maximum(np.maximum(a[:-1], a[1:]), 1e-300)
    if not close.any():
        return [] if multiple_only else [o[i:i + 1] for i in range(len(o))]
    groups = [np.sort(g) for g in np.split(o, np.flatnonzero(~close) + 1)]
    return [g for g in groups if len(g) > 1] if multiple_only else groups


def normalise_shapes(Q, trans):
    """Scale each column: largest translational |component| = 1 and real positive (rotations
    if the mode has no translation). Returns (Q, rotation-only mask)."""
    m = Q.shape[1]
    if m == 0:
        return Q, np.zeros(0, bool)
    A = np.abs(Q)
    ti = np.flatnonzero(trans)  # the translations' rows
    At = A[ti]
    at = At.max(0) if ti.size else np.zeros(m)
    rot_only = ~(at > 1e-6 * A.max(0))
    mx = np.where(at > 0, at, 1.0)
    # the first row reaching (1 − 1e-6) of the largest |component| (over the translations)
    p = ti[np.argmax(At >= (1 - 1e-6) * mx, axis=0)] if ti.size else np.zeros(m, np.intp)
    if rot_only.any():  # those columns by all their components
        r = np.flatnonzero(rot_only)
        Ar = A[:, r]
        mr = Ar.max(0)
        mx[r] = np.where(mr > 0, mr, 1.0)
        p[r] = np.argmax(Ar >= (1 - 1e-6) * mx[r], axis=0)
    cols = np.arange(m)
    qp, aq = Q[p, cols], A[p, cols]
    ph = np.where(aq > 0, np.conj(qp) / np.where(aq > 0, aq, 1), 1)
    return Q * (ph / mx), rot_only


def mac(A, B) -> np.ndarray:
    """Modal assurance criterion |a^H b|² / (|a|² |b|²) between the columns of A and B."""
    A = np.asarray(A)
    B = np.asarray(B)
    num = np.abs(A.conj().T @ B) ** 2
    den = (np.abs(A) ** 2).sum(0)[:, None] * (np.abs(B) ** 2).sum(0)[None, :]
    pos = den > 0  # (no 0/0 nor x/0 below: no floating-point warnings to silence)
    return np.where(pos, num / np.where(pos, den, 1.0), 0.0)
