"""Compact per-sample Jacobians of a contact element (optional protocol, issue 18).

An element whose force depends on a few *shared coordinates* q·u of many DOFs (the casing's
rigid translation of ``blade_casing_contact``) besides local couplings can return its sample
Jacobians as

    J(t) = S(t) + Q A(t) + B(t) Qᵀ,

S(t) on a fixed list of DOF pairs (its ``local_pattern``), Q (n_loc, r) the shared directions,
A (N, r, n_loc), B (N, n_loc, r) — O(n) numbers per sample instead of the dense n_loc² (66² on
bladed_disc_casing, 258² at 96 blades), samples first (the element's native layout). The hook
is ``NonlinearElement.evaluate_compact(u, v, phase) -> (f, CompactJacobian ∂f/∂u,
CompactJacobian ∂f/∂v) | None`` (None: this configuration has no compact form; every solver
then uses :meth:`~windmill_fe.element.NonlinearElement.evaluate`). ``np.asarray(J)`` gives the
dense (n_loc, n_loc, N) array of ``evaluate`` (time last, a view of a samples-first array).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

__all__ = ["CompactJacobian"]


@dataclass
class CompactJacobian:
    """J(t) = S(t) + Q A(t) + B(t) Qᵀ on n_loc DOFs (module doc): ``rows``, ``cols``
    (n_pairs,) the DOF pair of each column of S (N, n_pairs); Q (n_loc, r); A (N, r, n_loc);
    B (N, n_loc, r). Units those of the dense Jacobian (N/m for ∂f/∂u, N s/m for ∂f/∂v)."""

    rows: np.ndarray
    cols: np.ndarray
    S: np.ndarray
    Q: np.ndarray
    A: np.ndarray
    B: np.ndarray

    @property
    def n(self) -> int:
        return self.Q.shape[0]

    @property
    def n_time(self) -> int:
        return self.S.shape[0]

    @property
    def shape(self) -> tuple[int, int, int]:
        """The dense array's shape (n_loc, n_loc, N)."""
        return (self.n, self.n, self.n_time)

    def any(self, *args, **kwargs) -> bool:   # (np.any(J) calls it with axis=None, …)
        return bool(np.any(self.S) or np.any(self.A) or np.any(self.B))

    def __getitem__(self, key):
        """``J[..., sl]``: the samples ``sl`` (a slice) — what a dense (n, n, N) array gives."""
        if not (isinstance(key, tuple) and len(key) == 2 and key[0] is Ellipsis
                and isinstance(key[1], slice)):
            raise TypeError("CompactJacobian supports J[..., slice] only (np.asarray(J) for "
                            "the dense array)")
        sl = key[1]
        return CompactJacobian(self.rows, self.cols, self.S[sl], self.Q, self.A[sl],
                               self.B[sl])

    def samples_first(self) -> np.ndarray:
        """The dense (N, n_loc, n_loc) array."""
        J = np.matmul(self.Q, self.A)                         # (N, n, n)
        J += np.matmul(self.B, self.Q.T)
        J[:, self.rows, self.cols] += self.S
        return J

    def __array__(self, dtype=None, copy=None):
        J = np.moveaxis(self.samples_first(), 0, -1)          # (n, n, N), a view
        return J if dtype is None else J.astype(dtype)

    def matvec(self, x) -> np.ndarray:
        """Σ_j J_ij(t) x_j(t) for x (n_loc, N): (n_loc, N) (the einsum "ijt,jt->it")."""
        xt = np.asarray(x, float).T                           # (N, n)
        out = np.einsum("tri,ti->tr", self.A, xt) @ self.Q.T
        out += np.einsum("tir,tr->ti", self.B, xt @ self.Q)
        inc = sp.csr_matrix((np.ones(self.rows.size), (self.rows, np.arange(self.rows.size))),
                            shape=(self.n, self.rows.size))
        out += (inc @ (self.S * xt[:, self.cols]).T).T
        return out.T
