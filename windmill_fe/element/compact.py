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

    # --- the few samples and products a sampled-Jacobian consumer needs (issue 18: the
    # --- reduced monodromy's streamed step matrices), no dense (N, n_loc, n_loc) array formed
    def take(self, idx) -> "CompactJacobian":
        """The samples ``idx`` (an integer array; its flat order) as a CompactJacobian."""
        idx = np.asarray(idx, np.int64).ravel()
        return CompactJacobian(self.rows, self.cols, self.S[idx], self.Q, self.A[idx],
                               self.B[idx])

    def windowed_sum(self, windows, weights) -> "CompactJacobian":
        """Σ_k w_k J(t_windows[b, k]) for each row b of ``windows`` (b, k) sample indices and
        ``weights`` (k,) (e.g. Simpson's rule over a step): b samples. Linear in S, A, B: the
        compact blocks weighted and summed."""
        w = np.asarray(weights, float)
        idx = np.asarray(windows, np.int64)
        return CompactJacobian(self.rows, self.cols, np.einsum("k,bkp->bp", w, self.S[idx]),
                               self.Q, np.einsum("k,bkij->bij", w, self.A[idx]),
                               np.einsum("k,bkij->bij", w, self.B[idx]))

    def sample_peaks(self) -> np.ndarray:
        """(N,) an upper bound of max_ij |J_ij(t)| per sample (zero exactly where S, A and B
        are): max |S| + max_i Σ_r |Q_ir| max_j |A_rj| + max_j Σ_r |Q_jr| max_i |B_ir|."""
        N = self.n_time
        q = np.abs(self.Q).sum(axis=1).max(initial=0.0)
        peak = np.abs(self.S).reshape(N, -1).max(axis=1, initial=0.0)
        peak += q * np.abs(self.A).reshape(N, -1).max(axis=1, initial=0.0)
        peak += q * np.abs(self.B).reshape(N, -1).max(axis=1, initial=0.0)
        return peak

    def nonzero_samples(self) -> np.ndarray:
        """(N,) bool: the samples with a nonzero compact block (a nonzero Jacobian)."""
        N = self.n_time
        return (self.S.reshape(N, -1).any(axis=1) | self.A.reshape(N, -1).any(axis=1)
                | self.B.reshape(N, -1).any(axis=1))

    def left_product(self, M) -> np.ndarray:
        """M J(t) for every sample, (N, m, n_loc), for a dense M (m, n_loc): (M Q) A + (M B) Qᵀ
        + M S with S as one sparse (N n_loc, n_loc) block column (m · n_pairs flops per sample
        for S instead of m n_loc² for the dense product)."""
        M = np.asarray(M, float)
        N, n = self.n_time, self.n
        out = np.matmul(M @ self.Q, self.A)                   # (N, m, n)
        out += np.matmul(np.matmul(M, self.B), self.Q.T)
        if self.rows.size:
            St = sp.csr_matrix((self.S.ravel(), (
                (np.arange(N)[:, None] * n + self.cols).ravel(), np.tile(self.rows, N))),
                shape=(N * n, n))                             # row t n + j: S(t)ᵀ row j
            out += np.swapaxes((St @ M.T).reshape(N, n, -1), 1, 2)
        return out

    def variation_peaks(self) -> np.ndarray:
        """(N,) an upper bound of max_ij |J_ij(t) − J_ij(t_0)| per sample (:meth:`sample_peaks`
        of the blocks less their first sample)."""
        return CompactJacobian(self.rows, self.cols, self.S - self.S[:1], self.Q,
                               self.A - self.A[:1], self.B - self.B[:1]).sample_peaks()
