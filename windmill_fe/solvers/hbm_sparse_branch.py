"""The sparse harmonic Jacobian in the branch corrector (issue 18): the bordered (n + 1) systems
of pseudo-arclength continuation (seed 3.18–3.23) by block elimination with the one SuperLU of
:class:`~windmill_fe.solvers.hbm_sparse.SparseHarmonicJacobian`.

A = [J_u  c] (scaled: J_u = ∂R/∂y · ys, c = ∂R/∂λ · ls) bordered by a row tᵀ = (t_uᵀ, t_λ):

    [J_u   c ] [δ_u]   [R]         a = J_u⁻¹ R,  b = J_u⁻¹ c   (two right-hand sides, one LU)
    [t_uᵀ  t_λ] [δ_λ] = [g]    →    δ_λ = (g − t_u·a) / (t_λ − t_u·b),  δ_u = a − b δ_λ

The tangent (null vector of A) is t ∝ (−b, 1), oriented along the previous one; with
t = σ (−b, 1)/‖(−b, 1)‖ the bordered determinant is det [[A], [tᵀ]] = det J_u (t_λ − t_u·b) =
det J_u · σ ‖(−b, 1)‖, so its sign is σ sign det J_u (:meth:`SparseHarmonicJacobian.det_sign`).
Block elimination needs J_u regular: at a fold in λ it is singular (t_λ = 0) and the
elimination loses accuracy — there (a non-finite or inaccurate result, checked on the bordered
row: |t_λ| of the null vector below FOLD_CHECK) the methods return None and the Tracer solves
the dense bordered matrix (``__array__``) by its own dense path.
"""
from __future__ import annotations

import numpy as np

__all__ = ["SparseBorderedOperator", "BORDER_CHECK", "FOLD_CHECK"]

#: the eliminated bordered solve is accepted when |t_λ − t_u·b| ≥ BORDER_CHECK ‖t‖ ‖(b, 1)‖
#: (J_u far enough from singular: below, the Schur scalar has lost its digits to cancellation)
BORDER_CHECK = 1e-8
#: ... and the null vector (−b, 1)/‖(−b, 1)‖ of A has |t_λ| ≥ FOLD_CHECK (J_u regular enough:
#: at a fold in λ t_λ → 0 and b = J_u⁻¹ c is dominated by J_u's round-off)
FOLD_CHECK = 1e-6


class SparseBorderedOperator:
    """A = [∂R/∂y · ys, ∂R/∂λ · ls] of one evaluation, with ∂R/∂y a SparseHarmonicJacobian:
    what :class:`~windmill_fe.solvers.arclength.Tracer` solves its bordered systems with
    (``bordered_solve``, ``tangent``); ``np.asarray`` gives the dense matrix (any other use)."""

    def __init__(self, J, dR, ys, ls):
        self.J = J
        n = J.shape[0]
        self.ys = np.broadcast_to(np.asarray(ys, float), (n,))
        self.c = np.asarray(dR, float) * float(ls)
        self.shape = (n, n + 1)

    def __array__(self, dtype=None, copy=None):
        A = np.empty(self.shape)
        A[:, :-1] = self.J.toarray() * self.ys
        A[:, -1] = self.c
        return A if dtype is None else A.astype(dtype)

    def _solve_u(self, B):
        """J_u⁻¹ B (B of n or (n, k)): the sparse solve, then y → u = y / ys."""
        X = self.J.solve(B)
        return X / (self.ys if X.ndim == 1 else self.ys[:, None])

    def bordered_solve(self, R, t, g):
        """δ with [[A], [tᵀ]] δ = [R; g] (module doc); None where the elimination is not
        accurate (the Tracer then solves the dense bordered matrix)."""
        X = self._solve_u(np.column_stack([np.asarray(R, float), self.c]))
        a, b = X[:, 0], X[:, 1]
        tu, tl = t[:-1], float(t[-1])
        den = tl - float(tu @ b)
        nb = float(np.sqrt(1.0 + b @ b))
        if not (np.all(np.isfinite(X)) and 1.0 / nb >= FOLD_CHECK
                and abs(den) >= BORDER_CHECK * float(np.linalg.norm(t)) * nb):
            return None
        dl = (g - float(tu @ a)) / den
        return np.append(a - b * dl, dl)

    def tangent(self, t_prev):
        """(t, sign det [[A], [tᵀ]]): the unit null vector of A along t_prev (module doc);
        None near a fold in λ (the Tracer then takes the dense bordered matrix)."""
        b = self._solve_u(self.c)
        nt = float(np.sqrt(1.0 + b @ b))
        t = np.append(-b, 1.0) / nt
        if not (np.all(np.isfinite(t)) and abs(t[-1]) >= FOLD_CHECK):
            return None
        sigma = 1.0
        if t @ t_prev < 0:
            t, sigma = -t, -1.0
        return t, sigma * self.J.det_sign() * float(np.prod(np.sign(self.ys)))
