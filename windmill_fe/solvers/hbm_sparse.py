"""Sparse harmonic Jacobian for many contact DOFs (issue 18, item 2).

The condensed HBM Jacobian J_c = Ẑ − E (:class:`~windmill_fe.solvers.hbm.HarmonicBalance`,
unknowns on the n_nl contact DOFs × n_b real harmonic blocks) is dense: the exact condensation
Ẑ_k = Z_mm − Z_ms Z_ss⁻¹ Z_sm couples every contact DOF through the linear DOFs, and an element
whose force depends on a *shared coordinate* of many DOFs (blade_casing_contact: the casing's
mean translation U_c = Σ_k C_k u_k, ``shared_directions``) adds a rank-r coupling of all of them
per sample. Its dense LU costs (n_nl n_b)³/3.

Here the Newton step J_c x = b is solved through the UNcondensed form, whose Schur complement on
the contact DOFs is J_c exactly (seed 3.14–3.17):

    [Z_mm − E   Z_ms] [x_m]   [b]
    [Z_sm       Z_ss] [x_s] = [0],       Z = blockdiag_k [[K − (kω)²M, kω D], [−kω D, K − (kω)²M]]

— the linear part block-diagonal in the harmonics with the sparse FE matrices, E sparse in
space: a (n_b × n_b) block per DOF pair (i, j) that some sample couples. The shared coordinates
are made unknowns by the congruence T (x = T x'; x'_p = q·x at one pivot DOF p per shared
direction q, every other entry unchanged): Tᵀ J T keeps the element's spatial sparsity plus r
pivot rows / columns, where J itself has the dense q aᵀ + b qᵀ terms. The transformed sample
Jacobians are exact but for round-off; entries below ``DROP_RELATIVE`` of the largest are
structural zeros (cancelled q-terms) and dropped. SuperLU (:func:`scipy.sparse.linalg.splu`,
COLAMD) factorizes; the factorization is computed once per Jacobian, on the first solve (a
Jacobian of a rejected line-search trial is never factorized).

:func:`sparse_pays` is the measured switch-over (benchmarks/contact_scale.py).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import connected_components, reverse_cuthill_mckee

from windmill_fe.system.assembly import dof_keys

__all__ = ["SparseHarmonicJacobian", "SparseHarmonicPlan", "sparse_pays", "full_real_operator",
           "contact_structure", "plan_of", "SPARSE_MIN_NL", "SPARSE_MIN_UNKNOWNS", "SPLIT_TOL"]

#: the sparse Newton step from this many condensed unknowns n_nl n_b on (and at least
#: SPARSE_MIN_NL contact DOFs): below, the dense LU of the condensed Jacobian is faster.
#: Measured on the bladed family (H = 5, one BLAS thread, CPU): one point 0.65 s dense /
#: 0.89 s sparse at 726 unknowns (24 blades), 2.9 s / 2.2 s at 1 430 (48 blades)
SPARSE_MIN_UNKNOWNS = 1000
SPARSE_MIN_NL = 48
#: the split J = S + Q A + B Qᵀ is accepted when S off the pattern is below this fraction of
#: max |J| (round-off: ~1e-15 on the bladed family); else the dense step
SPLIT_TOL = 1e-11
#: SuperLU's threshold partial pivoting (1 = classical partial pivoting): 0.01 keeps the
#: bandwidth of the RCM order (2× faster on the bladed family, the same step to 1e-12); a
#: solve whose backward error exceeds RESIDUAL_CHECK is refactorized with 1.0
PIVOT_THRESHOLD = 0.01
RESIDUAL_CHECK = 1e-12


def full_real_operator(harmonics, ws, kn, M, D, K, G, dmat):
    """(L, dL/dΩ): the real HBM operator of the full (uncondensed) DOFs as CSR, block-diagonal
    in the harmonics, [[P, Q], [−Q, P]] with P = K − (kω)²M, Q = kω D on (a_k, b_k) (k = 0: P),
    and its speed derivative (``kn`` = k/ν, ``dmat`` the speed derivatives of M, C, K or None)."""
    blocks, dblocks = [], []
    for k, w, dw in zip(harmonics, ws, kn):
        P = (K - w * w * M).tocsr()
        dP = -2 * w * dw * M
        dQ = dw * D + w * G
        if dmat is not None:
            dP = dP + dmat[2] - w * w * dmat[0]
            dQ = dQ + w * dmat[1]
        if k == 0:
            blocks.append(P)
            dblocks.append(sp.csr_matrix(dP) if dmat is not None else sp.csr_matrix(P.shape))
        else:
            Q = w * D
            blocks.append(sp.bmat([[P, Q], [-Q, P]]))
            dblocks.append(sp.bmat([[dP, dQ], [-dQ, dP]]))
    return sp.block_diag(blocks, format="csr"), sp.block_diag(dblocks, format="csr")


def contact_structure(problem):
    """(Q, pattern): the shared directions Q (n_nl, r) of the problem's elements (their optional
    ``shared_directions()``, local DOFs × r) and the pairs their Jacobians couple besides the
    shared terms (optional ``local_pattern()``; all pairs of an element's DOFs without it),
    both scattered onto the nonlinear DOFs."""
    nl = np.asarray(problem.nl_index)
    system = getattr(problem, "system", None)
    pattern = np.zeros((len(nl), len(nl)), bool)
    cols = []
    for el in getattr(problem, "elements", None) or ():
        g = system.dof_map.lookup(dof_keys(list(el.dofs())))
        ok = g >= 0
        pos = np.searchsorted(nl, g[ok])
        lp = getattr(el, "local_pattern", None)
        local = np.ones((ok.size, ok.size), bool) if lp is None else np.asarray(lp(), bool)
        pattern[np.ix_(pos, pos)] |= local[np.ix_(ok, ok)]
        sd = getattr(el, "shared_directions", None)
        Ql = np.zeros((ok.size, 0)) if sd is None else np.asarray(sd(), float)
        if Ql.shape[1]:
            Q = np.zeros((len(nl), Ql.shape[1]))
            Q[pos] = Ql[ok]
            cols.append(Q)
    Q = np.hstack(cols) if cols else np.zeros((len(nl), 0))
    return Q, pattern


def sparse_pays(hb) -> bool:
    """True where the sparse Newton step is taken: the condensed form with at least
    SPARSE_MIN_NL contact DOFs and SPARSE_MIN_UNKNOWNS unknowns, sparse FE matrices and a
    problem with elements."""
    return bool(hb.condensed and hb.n_nl >= SPARSE_MIN_NL and sp.issparse(hb.system.K)
                and hb.n_unknowns >= SPARSE_MIN_UNKNOWNS
                and getattr(hb.problem, "elements", None) is not None
                and hasattr(hb.system, "dof_map"))


def plan_of(hb) -> "SparseHarmonicPlan":
    """The formulation's SparseHarmonicPlan (``hb.sparse_plan``), built on first use."""
    if hb.sparse_plan is None:
        hb.sparse_plan = SparseHarmonicPlan(hb)
    return hb.sparse_plan


class SparseHarmonicPlan:
    """Per-formulation data of the sparse step: the shared directions (disjoint supports),
    the local pattern, the least-squares operators that split the sample Jacobians, and per
    speed the full real operator Z (``operator``)."""

    def __init__(self, hb):
        self.hb = hb
        Q, pattern = contact_structure(hb.problem)
        sup = np.abs(Q) > 0
        if Q.shape[1] and (sup.sum(axis=1) > 1).any():   # overlapping supports: no split
            Q = Q[:, :0]
        self.Q, self.pattern = Q, pattern
        self.support = [np.nonzero(np.abs(q) > 0)[0] for q in Q.T]
        self.pairs = np.nonzero(pattern)
        self._probe = np.random.default_rng(18).standard_normal((len(pattern), 2))
        self.fits = {}
        for a, Ia in enumerate(self.support):
            for b, Ib in enumerate(self.support):
                far = ~pattern[np.ix_(Ia, Ib)]
                # normal equations of min Σ_far (α_j + β_i − G_ij)², gauge by the pseudo-inverse
                Nm = np.block([[np.diag(far.sum(axis=0)).astype(float), far.T.astype(float)],
                               [far.astype(float), np.diag(far.sum(axis=1)).astype(float)]])
                self.fits[a, b] = (far, np.linalg.pinv(Nm, rcond=1e-12))
        self._ops = {}
        self._perm = {}
        self._signs = {}
        self._slot = None

    def ordering(self, d, size):
        """Permutation of the bordered matrix (cached): the DOFs in reverse Cuthill–McKee order
        of the FE + contact graph (a ring stays banded), each DOF's n_b harmonic blocks
        together, then the border — the contact DOFs coupled to most others (a disc centre)
        and the U, V rows. SuperLU then factorizes in this order (permc NATURAL): measured
        2.4× less time than COLAMD on the 48-blade model, 7× less than dense LU on 96 blades."""
        if size in self._perm:
            return self._perm[size]
        hb = self.hb
        n, nb, g = hb.n, hb.n_blocks, hb.nl_index
        graph = (abs(d["K"]) + abs(d["M"]) + abs(d["D"])).tocoo()
        pi, pj = np.nonzero(self.pattern)
        graph = sp.coo_matrix((np.ones(graph.nnz + pi.size), (np.concatenate(
            [graph.row, g[pi]]), np.concatenate([graph.col, g[pj]]))), shape=(n, n)).tocsr()
        dense_rows = g[self.pattern.sum(axis=1) > max(16, self.pattern.shape[0] // 4)]
        keep = np.setdiff1d(np.arange(n), dense_rows)
        sub = graph[keep][:, keep]
        order = keep[reverse_cuthill_mckee((sub + sub.T).tocsr(), symmetric_mode=True)]
        blk = np.arange(nb)
        self._perm[size] = np.concatenate([(order[:, None] + blk[None, :] * n).ravel(),
                                           (dense_rows[:, None] + blk[None, :] * n).ravel(),
                                           np.arange(nb * n, size)])
        return self._perm[size]

    def linear_response(self, d, speed, F):
        """Z⁻¹ F on the contact DOFs, (n_b, n_nl), for the real force blocks F (n_b, n) — the
        condensed linear response Ẑ⁻¹ F̂ by the sparse LU of the full operator."""
        hb = self.hb
        Z = self.operator(d, speed)
        p = self.ordering(d, Z.shape[0])
        Zp = Z.tocsr()[p][:, p].tocsc()
        b = np.asarray(F, float).ravel()[p]
        lu = splu_checked(Zp, PIVOT_THRESHOLD)
        xp = lu.solve(b)
        if not residual_small(Zp, xp, b):
            xp = splu_checked(Zp, 1.0).solve(b)
        x = np.empty_like(xp)
        x[p] = xp
        return x.reshape(hb.n_blocks, hb.n)[:, hb.nl_index]

    def static_slave_sign(self, d) -> float:
        """sign det K_ss: the static (k = 0) block of the linear DOFs' operator (1 without a
        k = 0 harmonic or linear DOFs; cached per linear data ``d``)."""
        hb = self.hb
        if not np.any(np.asarray(hb.harmonics) == 0):
            return 1.0
        hit = self._signs.get(id(d))
        if hit is not None and hit[0] is d:
            return hit[1]
        slaves = np.setdiff1d(np.arange(hb.n), hb.nl_index)
        sign = 1.0
        if slaves.size:
            lu = spla.splu(sp.csc_matrix(d["K"])[slaves][:, slaves].tocsc(),
                           diag_pivot_thresh=1.0)
            diag = lu.U.diagonal()
            sign = 0.0 if not np.all(diag != 0) else (
                (-1.0 if np.count_nonzero(diag < 0) % 2 else 1.0)
                * permutation_sign(lu.perm_r) * permutation_sign(lu.perm_c))
        if len(self._signs) >= 4:
            self._signs.clear()
        self._signs[id(d)] = (d, sign)
        return sign

    def operator(self, d, speed):
        """Z (CSR, full DOFs, real blocks) for the linear data ``d`` at ``speed`` (cached)."""
        hit = self._ops.get(id(d))
        if hit is not None and hit[0] is d:
            return hit[1]
        hb = self.hb
        L, _ = full_real_operator(hb.harmonics, hb.frequencies(speed), hb.harmonics / hb.nu,
                                  d["M"], d["D"], d["K"], d["G"], d["dmat"])
        if len(self._ops) >= 4:
            self._ops.clear()
        self._ops[id(d)] = (d, L)
        return L

    def split(self, J):
        """(S, A, B) with J(t) = S(t) + Q A(t) + B(t) Qᵀ and S zero off the pattern, for sample
        Jacobians J (n_nl, n_nl, N): S (N, n_pairs) on the pattern pairs (``pairs``), A (N, r,
        n_nl), B (N, n_nl, r), fitted on the pairs off the pattern — per direction pair (a, b)
        the two-way additive fit J_ij/(q_i q_j) = α_j + β_i by least squares (exact for an
        element of this structure; the full sums by one batched GEMV each, less the few
        pattern entries). None when the fit leaves more than SPLIT_TOL max |J| off the pattern
        (then the dense step). An element's compact Jacobian
        (:class:`~windmill_fe.element.compact.CompactJacobian`, the same Q and pattern) is
        taken as it is (:meth:`from_compact`), no dense array formed."""
        if hasattr(J, "samples_first"):
            parts = self.from_compact(J)
            if parts is not None:
                return parts
            J = np.asarray(J)
        Q = self.Q
        Jt = np.moveaxis(J, -1, 0)            # (N, n, n): the elements' native sample layout
        N, n = Jt.shape[0], Jt.shape[1]
        r = Q.shape[1]
        A = np.zeros((N, r, n))
        B = np.zeros((N, n, r))
        pi, pj = self.pairs
        S = Jt[:, pi, pj]                                         # (N, n_pairs)
        W = np.zeros((n, r))                                      # 1/q on each support
        for a, Ia in enumerate(self.support):
            W[Ia, a] = 1.0 / Q[Ia, a]
        z = self._probe
        CS = np.matmul(W.T, Jt) if r else None                    # Σ_i J_ij / q_i, (N, r, n)
        # Σ_j J_ij / q_j (N, n, r) and the probes J z (below) in one pass over J
        RSz = np.matmul(Jt, np.concatenate([W, z], axis=1))
        RS, Jz = RSz[:, :, :r], RSz[:, :, r:]
        for (a, b), (far, Pinv) in self.fits.items():
            Ia, Ib = self.support[a], self.support[b]
            wa, wb = W[:, a], W[:, b]
            cs = CS[:, a] * wb                                    # Σ_i G_ij
            rs = RS[:, :, b] * wa                                 # Σ_j G_ij
            near = np.nonzero(wa[pi] * wb[pj])[0]
            g = S[:, near] * (wa[pi[near]] * wb[pj[near]])
            cs -= (_incidence(pj[near], n) @ g.T).T               # less the pattern pairs
            rs -= (_incidence(pi[near], n) @ g.T).T
            sol = np.concatenate([cs[:, Ib], rs[:, Ia]], axis=1) @ Pinv.T   # (α, β) per sample
            A[:, a, Ib] = sol[:, :len(Ib)] * Q[Ib, b]
            B[:, Ia, b] = sol[:, len(Ib):] * Q[Ia, a]
        # S = J − Q A − B Qᵀ on the pattern; the fit is checked off it by two random probes:
        # J z = S z + Q (A z) + B (Qᵀ z) for every sample (one batched GEMM over J)
        for a, Ia in enumerate(self.support):
            S -= Q[pi, a] * A[:, a, pj] + B[:, pi, a] * Q[pj, a]
        Sz = np.zeros((N, n, z.shape[1]))
        np.add.at(Sz, (slice(None), pi), S[:, :, None] * z[pj][None])
        Sz += Q @ (A @ z) + B @ (Q.T @ z)
        top = float(np.abs(S).max(initial=0.0))
        top = max(top, float(np.abs(RS).max(initial=0.0) * np.abs(Q).max(initial=0.0)))
        scale = max(top, 1e-300) * float(np.abs(z).sum(axis=0).max())
        if float(np.abs(Jz - Sz).max()) > SPLIT_TOL * scale:
            return None
        return S, A, B


    def from_compact(self, J):
        """(S, A, B) of a CompactJacobian J on the nonlinear DOFs (a problem of one element):
        its S scattered onto this plan's pattern pairs; None when its shared directions are
        not this plan's or a pair is off the pattern (then the dense split)."""
        Q = self.Q
        if J.Q.shape != Q.shape or not np.array_equal(J.Q, Q):
            return None
        if self._slot is None or self._slot[0] is not self.pairs:   # (cached per pairs)
            slot = np.full(self.pattern.shape, -1, np.int64)
            slot[self.pairs] = np.arange(self.pairs[0].size)
            self._slot = (self.pairs, slot)
        idx = self._slot[1][J.rows, J.cols]
        if idx.size and idx.min() < 0:
            return None
        if idx.size == self.pairs[0].size and np.array_equal(idx, np.arange(idx.size)):
            S = J.S                                  # the same pairs in the same order
        else:
            S = np.zeros((J.n_time, self.pairs[0].size))
            np.add.at(S, (slice(None), idx), J.S)
        return S, J.A, J.B


def _incidence(index, n):
    """(n, m) sparse 0/1 matrix summing m rows into the ``index`` rows of n."""
    return sp.csr_matrix((np.ones(index.size), (index, np.arange(index.size))),
                         shape=(n, index.size))


class SparseHarmonicJacobian:
    """The condensed Jacobian c (Ẑ − s E) of one evaluation (c = length/force scale, s the
    contact weight of the homotopy, 1 for Newton), solved through the bordered uncondensed
    sparse form (module doc). ``solve(b)`` returns x with J x = b; ``toarray()`` the dense
    matrix; ``contact_weighted(s)`` the homotopy's (1 − s) c Ẑ + s J."""

    def __init__(self, plan, speed, d, Ju, Jv, w, scale, dense, weight=1.0):
        self.plan, self.speed, self.d = plan, float(speed), d
        self.Ju, self.Jv, self.w = Ju, Jv, float(w)
        self.scale, self.weight = float(scale), float(weight)
        self._dense = dense          # () -> dense c (Ẑ − E)
        self._lu = None
        self.shape = (plan.hb.n_unknowns, plan.hb.n_unknowns)
        self.nnz = None              # of the bordered sparse matrix, once factorized

    def contact_weighted(self, s):
        return SparseHarmonicJacobian(self.plan, self.speed, self.d, self.Ju, self.Jv, self.w,
                                      self.scale, self._dense, self.weight * float(s))

    def toarray(self):
        J = self._dense()
        if self.weight != 1.0:   # c (Ẑ − s E) = s J + (1 − s) c Ẑ
            J = self.weight * J + (1.0 - self.weight) * self.scale * self.d["L"]
        return J

    def matrix(self, perm=None):
        """The bordered sparse matrix (CSC, unscaled) on (x (n_b, n), U (n_b, r), V (n_b, r)):

            [Z − s Ê_S   −s B̂   −Q̂] [x]   [b]
            [Q̂ᵀ          −I      0 ] [U] = [0]      (U = Q̂ᵀ x, V = s Â x)
            [s Â          0     −I ] [V]   [0]

        with Ê_S, Â, B̂ the AFT of the split S, A, B (:meth:`SparseHarmonicPlan.split`) and
        Q̂ = I_b ⊗ Q; its Schur complement on x is Z − s E, on the contact DOFs Ẑ − s E.
        None when the split fails (then the dense matrix is solved). ``perm``: the matrix
        A[perm][:, perm], assembled in that order directly (no permutation of the matrix)."""
        plan, hb = self.plan, self.plan.hb
        nb, n, g = hb.n_blocks, hb.n, hb.nl_index
        r = plan.Q.shape[1]
        has_v = self.Jv is not None and bool(np.any(self.Jv))
        su = plan.split(self.Ju)
        sv = plan.split(self.Jv) if has_v else None
        if su is None or (has_v and sv is None):
            return None
        Wq, Wv = hb.aft_weights()

        def aft(pu, pv):   # (n_b, n_b, m) harmonic blocks of sample columns pu, pv (N, m)
            E = Wq @ pu
            if pv is not None:
                E += self.w * (Wv @ pv)
            return E.reshape(nb, nb, -1)

        Su, Au, Bu = su
        Sv, Av, Bv = sv if has_v else (None,) * 3
        mag = np.abs(Su).max(axis=0) + (np.abs(Sv).max(axis=0) if has_v else 0.0)
        keep = np.nonzero(mag > 0)[0]                   # pattern pairs coupled at some sample
        I, J = plan.pairs[0][keep], plan.pairs[1][keep]
        Su = Su[:, keep]
        Sv = Sv[:, keep] if has_v else None
        s = self.weight
        blk = np.arange(nb)
        nx = nb * n
        rows, cols, vals = [], [], []

        def put(R, C, V):
            R, C, V = np.broadcast_arrays(R, C, V)
            rows.append(R.ravel()); cols.append(C.ravel()); vals.append(V.ravel())

        E = aft(Su, Sv)                                                      # (a, b, pair)
        put(blk[:, None, None] * n + g[I], blk[None, :, None] * n + g[J], -s * E)
        if r:
            u0, v0 = nx, nx + nb * r
            N = Bu.shape[0]
            iB = np.nonzero(np.abs(Bu).max(axis=(0, 2)) + (np.abs(Bv).max(axis=(0, 2))
                                                             if has_v else 0.0) > 0)[0]
            Bh = aft(Bu[:, iB].reshape(N, -1), Bv[:, iB].reshape(N, -1) if has_v else None
                     ).reshape(nb, nb, iB.size, r)                            # (a, b, i, r)
            put(blk[:, None, None, None] * n + g[iB][None, None, :, None],
                u0 + blk[None, :, None, None] * r + np.arange(r), -s * Bh)
            iq, rq = np.nonzero(plan.Q)
            put(blk[:, None] * n + g[iq], v0 + blk[:, None] * r + rq, -plan.Q[iq, rq])
            put(u0 + blk[:, None] * r + rq, blk[:, None] * n + g[iq], plan.Q[iq, rq])
            diag = np.arange(nx, nx + 2 * nb * r)
            put(diag, diag, -1.0)
            jA = np.nonzero(np.abs(Au).max(axis=(0, 1)) + (np.abs(Av).max(axis=(0, 1))
                                                            if has_v else 0.0) > 0)[0]
            Ah = aft(Au[:, :, jA].transpose(0, 2, 1).reshape(N, -1),
                     Av[:, :, jA].transpose(0, 2, 1).reshape(N, -1) if has_v else None
                     ).reshape(nb, nb, jA.size, r)                            # (a, b, j, r)
            put(v0 + blk[:, None, None, None] * r + np.arange(r),
                blk[None, :, None, None] * n + g[jA][None, None, :, None], s * Ah)
        size = nx + 2 * nb * r
        Lt = plan.operator(self.d, self.speed).tocoo()
        rows, cols = np.concatenate(rows + [Lt.row]), np.concatenate(cols + [Lt.col])
        vals = np.concatenate(vals + [Lt.data])
        if perm is not None:      # entry (i, j) of A is entry (pinv_i, pinv_j) of A[p][:, p]
            pinv = np.empty(size, np.int64)
            pinv[perm] = np.arange(size)
            rows, cols = pinv[rows], pinv[cols]
        A = sp.csc_matrix((vals, (rows, cols)), shape=(size, size))
        A.eliminate_zeros()      # as the sum of sparse matrices did (s = 0: no E pattern)
        return A

    def solve(self, b):
        """x with J x = b (b of n_unknowns, or (n_unknowns, k) for k right-hand sides with
        one factorization; scaled units)."""
        hb = self.plan.hb
        nb, n, nl = hb.n_blocks, hb.n, hb.n_nl
        self._factorize()
        b = np.asarray(b, float)
        if self._lu is False:
            return np.linalg.solve(self.toarray(), b)
        k = b.shape[1:]
        rhs = np.zeros((self._lu.shape[0],) + k)
        rhs[:nb * n].reshape((nb, n) + k)[:, hb.nl_index] = b.reshape((nb, nl) + k)
        rp = rhs[self._p]
        xp = self._lu.solve(rp)
        if not residual_small(self._A, xp, rp):   # threshold pivoting too weak: full pivoting
            self._lu = splu_checked(self._A, 1.0)
            xp = self._lu.solve(rp)
        x = np.empty_like(xp)
        x[self._p] = xp
        x = x[:nb * n].reshape((nb, n) + k)
        return x[:, hb.nl_index].reshape(b.shape) / self.scale

    def _factorize(self):
        """The SuperLU of the bordered matrix (once; False when the split fails)."""
        if self._lu is None:
            r = self.plan.Q.shape[1]
            hb = self.plan.hb
            p = self.plan.ordering(self.d, hb.n_blocks * hb.n + 2 * hb.n_blocks * r)
            A = self.matrix(perm=p)
            if A is None:
                self._lu = False
            else:
                self._A, self._p, self.nnz = A, p, A.nnz
                self._lu = splu_checked(self._A, PIVOT_THRESHOLD)

    def det_sign(self) -> float:
        """sign det J (0 if singular) from the factorization of the bordered matrix M: by the
        Schur complement det M = det M₂₂ det(Ẑ − s E), M₂₂ = blockdiag(Z_ss, −I, −I) (the
        linear DOFs and the 2 n_b r border unknowns); det Z_ss = det K_ss (the k = 0 block)
        Π_k |det(P_k + i Q_k)|², so sign det J = sign det M · sign det K_ss (c > 0)."""
        self._factorize()
        if self._lu is False:
            sign, _ = np.linalg.slogdet(self.toarray())
            return float(sign)
        diag = self._lu.U.diagonal()
        if not np.all(diag != 0):
            return 0.0
        sign = (-1.0 if np.count_nonzero(diag < 0) % 2 else 1.0) * permutation_sign(
            self._lu.perm_r) * permutation_sign(self._lu.perm_c)
        return sign * self.plan.static_slave_sign(self.d)

def permutation_sign(p) -> float:
    """The parity (±1) of the permutation p: (−1)^(n − number of cycles)."""
    p = np.asarray(p)
    n = p.size
    graph = sp.csr_matrix((np.ones(n), (np.arange(n), p)), shape=(n, n))
    cycles = connected_components(graph, directed=True, connection="weak")[0]
    return -1.0 if (n - cycles) % 2 else 1.0


def splu_checked(A, thresh):
    """SuperLU of A (CSC, already ordered: permc NATURAL) with threshold partial pivoting."""
    return spla.splu(A, permc_spec="NATURAL", diag_pivot_thresh=thresh)


def residual_small(A, x, b) -> bool:
    """‖A x − b‖∞ ≤ RESIDUAL_CHECK (‖A‖∞ ‖x‖∞ + ‖b‖∞): the sparse solve is backward stable."""
    r = float(np.abs(A @ x - b).max())
    scale = float(abs(A).sum(axis=1).max()) * float(np.abs(x).max()) + float(np.abs(b).max())
    return bool(np.isfinite(r) and r <= RESIDUAL_CHECK * scale)
