"""Casing shape functions of the blade-tip / casing contact (:mod:`.blade_casing`): the
interpolation weights N_j(θ), N_j'(θ), N_j''(θ) of the casing nodes at the blades' contact
angles θ, dense (Fourier interpolation) or two nodes per blade (linear shape functions), with
the products the element's force and Jacobian need (Σ_j N_j w_j, projections on the node
directions, scatter back to the nodes). Arrays: T samples, B blades, n_c casing nodes.
"""
from __future__ import annotations

import numpy as np


class DenseShape:
    """Casing shape functions N, N', N'' at the contact angles as dense (T, B, n_c) arrays
    (Fourier interpolation)."""

    def __init__(self, N, Np, Npp, ca, sa):
        self.M = (N, Np, Npp)
        self.ca, self.sa = ca, sa

    def dot(self, k, field):
        """Σ_j N⁽ᵏ⁾_j field_j: field (T, n_c) -> (T, B)."""
        return np.einsum("tbc,tc->tb", self.M[k], field)

    def proj(self, k):
        """(Σ_j N⁽ᵏ⁾_j cos α_j, Σ_j N⁽ᵏ⁾_j sin α_j), each (T, B)."""
        return self.M[k] @ self.ca, self.M[k] @ self.sa

    def scatter(self, k, w):
        """Σ_b w_b N⁽ᵏ⁾_b: w (T, B) -> (T, n_c)."""
        return np.einsum("tb,tbc->tc", w, self.M[k])

    def fields(self):
        """The four casing field vectors E_rᵀN, E_rᵀN', E_tᵀN, E_tᵀN' per blade, dense
        (T, B, 4, 2 n_c)."""
        N, Np = self.M[0], self.M[1]
        T, B, nc = N.shape
        P = np.empty((T, B, 4, 2 * nc))
        for k, (M_, radial) in enumerate(((N, True), (Np, True), (N, False), (Np, False))):
            if radial:
                P[:, :, k, 0::2], P[:, :, k, 1::2] = M_ * self.ca, M_ * self.sa
            else:
                P[:, :, k, 0::2], P[:, :, k, 1::2] = -M_ * self.sa, M_ * self.ca
        return P


class LazyProducts:
    """``[S_k @ A]`` indexed by k, each product formed when first asked for."""

    def __init__(self, S, A):
        self.S, self.A, self._done = S, A, {}

    def __getitem__(self, k):
        if k not in self._done:
            self._done[k] = self.S[k] @ self.A
        return self._done[k]


class FourierShape(DenseShape):
    """Fourier interpolation evaluated in coefficient space: N⁽ᵏ⁾(θ) = S⁽ᵏ⁾(θ) A, so sums
    against nodal fields go through their n_q coefficients and the dense (T, B, n_c) shape
    arrays are only built for the Jacobian's field vectors."""

    def __init__(self, S, A, ca, sa):
        self.S, self.A = S, A                         # S: (S, S', S'') each (T, B, n_q)
        self.ca, self.sa = ca, sa
        self.Aca, self.Asa = A @ ca, A @ sa
        self._M = None

    @property
    def M(self):
        """(N, N', N'') as dense (T, B, n_c) arrays, each formed on first use."""
        if self._M is None:
            self._M = LazyProducts(self.S, self.A)
        return self._M

    def dot(self, k, field):
        return np.einsum("tbq,tq->tb", self.S[k], field @ self.A.T)

    def proj(self, k):
        return self.S[k] @ self.Aca, self.S[k] @ self.Asa

    def scatter(self, k, w):
        return np.einsum("tb,tbq->tq", w, self.S[k]) @ self.A


class LinearShape:
    """Linear shape functions in angle: per blade two casing nodes j0, j1 with N = (1 − ξ, ξ),
    N' = (−1, 1)/Δα, N'' = 0 — stored sparse (no (T, B, n_c) arrays)."""

    def __init__(self, j0, j1, xi, width, nc, ca, sa):
        self.j = (j0, j1)
        self.w = ((1.0 - xi, xi), (-1.0 / width, 1.0 / width))
        self.nc, self.ca, self.sa = nc, ca, sa
        base = np.arange(j0.shape[0])[:, None] * nc
        self._flat = (base + j0, base + j1)       # indices into a (T, n_c) field, flattened
        self._gathered = {}

    def _gather(self, field):
        """(field at j0, field at j1), each (T, B); cached per field (a field is asked for with
        N and N')."""
        key = id(field)
        hit = self._gathered.get(key)
        if hit is None or hit[0] is not field:
            flat = np.ascontiguousarray(field).reshape(-1)
            hit = (field, flat[self._flat[0]], flat[self._flat[1]])
            self._gathered[key] = hit
        return hit[1], hit[2]

    def dot(self, k, field):
        if k == 2:
            return np.zeros(self.j[0].shape)
        (w0, w1) = self.w[k]
        g0, g1 = self._gather(field)
        return w0 * g0 + w1 * g1

    def proj(self, k):
        (w0, w1), (j0, j1) = self.w[k], self.j
        return (w0 * self.ca[j0] + w1 * self.ca[j1], w0 * self.sa[j0] + w1 * self.sa[j1])

    def scatter(self, k, w):
        (w0, w1), (j0, j1) = self.w[k], self.j
        T = w.shape[0]
        base = np.arange(T)[:, None] * self.nc
        idx = np.concatenate([(base + j0).ravel(), (base + j1).ravel()])
        return np.bincount(idx, np.concatenate([(w * w0).ravel(), (w * w1).ravel()]),
                           T * self.nc).reshape(T, self.nc)

    def fields(self):
        """(values (T, B, 4 fields, 4 entries), local casing indices (T, B, 4)) of the four
        field vectors on the entries (j0 y, j0 z, j1 y, j1 z)."""
        j0, j1 = self.j
        c0, s0, c1, s1 = self.ca[j0], self.sa[j0], self.ca[j1], self.sa[j1]
        vals = np.empty(j0.shape + (4, 4))
        for k, (v0, v1) in enumerate(self.w):
            vals[:, :, k] = np.stack([v0 * c0, v0 * s0, v1 * c1, v1 * s1], -1)
            vals[:, :, k + 2] = np.stack([-v0 * s0, v0 * c0, -v1 * s1, v1 * c1], -1)
        idx = np.stack([2 * j0, 2 * j0 + 1, 2 * j1, 2 * j1 + 1], -1)
        return vals, idx
