"""Undamped modes K φ = ω² M φ: the lowest ones with massless DOFs condensed statically
(:func:`lowest_modes`: modal truncation, every Craig–Bampton basis), and the dense / block
subspace solvers of the modal damping (:func:`all_undamped_modes`,
:func:`lowest_undamped_modes`, which find every copy of a repeated frequency)."""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from windmill_fe.errors import ConvergenceError, ModelError, Problem
from windmill_fe.system.linalg.lu import LU, symmetric_part


DENSE_EIG_MAX = 400  # lowest_modes: dense eigh below this many (condensed) DOFs


def massless_dofs(M) -> np.ndarray:
    """Indices of the DOFs whose row of M is identically zero."""
    M = sp.csr_matrix(M)
    rowsum = np.asarray(abs(M).sum(axis=1)).ravel()
    return np.flatnonzero(rowsum == 0)


def static_condensation(K, M, cond: np.ndarray):
    """Guyan transformation eliminating the DOFs ``cond`` statically: q = T q_r with
    q_cond = −K_cc⁻¹ K_cr q_r. Returns (T (n × n_r) sparse CSR, kept indices)."""
    n = K.shape[0]
    keep = np.setdiff1d(np.arange(n), cond)
    if cond.size == 0:
        return sp.identity(n, format="csr"), keep
    K = sp.csr_matrix(K)
    Kcc = K[cond][:, cond]
    Kcr = K[cond][:, keep]
    try:
        if cond.size <= 200:
            X = -np.linalg.solve(Kcc.toarray(), Kcr.toarray())
        else:
            X = -LU(Kcc, "static condensation").solve(Kcr.toarray())
    except np.linalg.LinAlgError:
        raise ModelError([Problem("massless DOFs without stiffness to hold them: the static "
                                  "(Guyan) condensation of the massless DOFs needs K_ss "
                                  "nonsingular", path="elements")]) from None
    X[np.abs(X) < 1e-15 * max(np.abs(X).max(initial=0.0), 1e-300)] = 0.0
    rows = np.concatenate([keep, cond])
    top = sp.identity(len(keep), format="csr")
    T = sp.vstack([top, sp.csr_matrix(X)]).tocsr()
    P = sp.csr_matrix((np.ones(n), (rows, np.arange(n))), shape=(n, n))
    return (P @ T).tocsr(), keep


def lowest_modes(K, M, n_modes: int, shift: float | None = None):
    """Lowest ``n_modes`` eigenpairs of K φ = ω² M φ (K, M symmetric, M ⪰ 0 with possibly
    massless DOFs, which are condensed statically first — exact for this undamped problem).

    Returns (ω² (k,), Φ (n, k)) with Φᵀ M Φ = I (mass-normalised). Sparse shift-invert Lanczos
    (``eigsh`` with a negative shift σ: K − σM is positive definite even for free-free systems,
    and the modes nearest σ are the lowest); dense ``eigh`` for small systems. The default σ
    is −1e-6 · tr(K)/tr(M), far below the lowest flexible eigenvalue of any realistic model
    and still a well-conditioned factorisation (κ ≲ 1e6 · λ_max / λ_typ).
    """
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    ml = massless_dofs(M)
    T, keep = static_condensation(K, M, ml)
    Kr = symmetric_part((T.T @ K @ T).tocsr())
    Mr = symmetric_part(M[keep][:, keep].tocsr())
    nr = Kr.shape[0]
    k = int(n_modes)
    if k < 1:
        raise ValueError(f"n_modes must be ≥ 1 (got {n_modes})")
    if k > nr:
        raise ValueError(f"n_modes = {k} exceeds the {nr} DOFs with mass")
    if nr <= DENSE_EIG_MAX or k >= nr - 1:
        w2, V = sla.eigh(Kr.toarray(), Mr.toarray(), subset_by_index=[0, k - 1])
    else:
        if shift is None:
            tm = Mr.diagonal().sum()
            shift = -1e-6 * Kr.diagonal().sum() / tm if tm > 0 else -1.0
        v0 = np.random.default_rng(12345).standard_normal(nr)
        try:
            w2, V = spla.eigsh(Kr.tocsc(), k=k, M=Mr.tocsc(), sigma=float(shift), which="LM",
                               v0=v0, tol=1e-12)
        except spla.ArpackNoConvergence as exc:
            raise ConvergenceError(f"eigsh did not converge ({exc})", "modal truncation") from None
        o = np.argsort(w2)
        w2, V = w2[o], V[:, o]
    # mass-normalise (eigh/eigsh already do it; renormalise against round-off)
    mn = np.sqrt(np.einsum("ij,ij->j", V, Mr @ V))
    V = V / mn
    return np.maximum(w2, 0.0), np.asarray(T @ V)


class UndampedModesError(ValueError):
    """An undamped eigen-solution failed (indefinite matrices, singular shift, no convergence);
    the message says why (the caller adds where)."""


def all_undamped_modes(Kc, Mc, mass=None, vectors: bool = True):
    """All undamped modes of (K, M) (sparse, symmetric), dense: (λ = ω², M φ on the DOFs with
    mass ``mass``), φ mass-normalised; the DOFs without mass condensed statically (exact: their
    rows of M are zero and so is M φ there); ``mass`` (bool per DOF) defaults to the DOFs whose
    row of M is not zero; ``vectors=False``: (λ, None). UndampedModesError if K_ss or M is not
    definite."""
    Kc, Mc = sp.csr_matrix(Kc), sp.csr_matrix(Mc)
    if mass is None:
        mass = np.ones(Mc.shape[0], bool)
        mass[massless_dofs(Mc)] = False
    m, s = np.flatnonzero(mass), np.flatnonzero(~mass)
    Kmm = Kc[m][:, m].toarray()
    if s.size:  # static condensation of the DOFs without mass
        Ksm = Kc[s][:, m].toarray()
        try:
            Kss = sla.cho_factor(Kc[s][:, s].toarray())
        except np.linalg.LinAlgError:
            raise UndampedModesError("some DOFs without mass have no stiffness either (the "
                                     "static condensation K_ss is singular); constrain "
                                     "them") from None
        Kmm = Kmm - Ksm.T @ sla.cho_solve(Kss, Ksm)
    Mmm = Mc[m][:, m].toarray()
    try:
        if not vectors:
            return sla.eigh(0.5 * (Kmm + Kmm.T), 0.5 * (Mmm + Mmm.T), eigvals_only=True), None
        lam, Phi = sla.eigh(0.5 * (Kmm + Kmm.T), 0.5 * (Mmm + Mmm.T))
    except np.linalg.LinAlgError:
        raise UndampedModesError("the mass matrix of the DOFs with mass is not positive "
                                 "definite (eigh failed)") from None
    return lam, Mmm @ Phi


def lowest_undamped_modes(Kc, Mc, mass, k, shift, tol=1e-14, max_iter=500):
    """The ``k`` lowest modes of one component by block subspace iteration with the shifted
    inverse (K + s M)⁻¹ M (sparse LU; DOFs without mass are condensed implicitly) and
    Rayleigh–Ritz on a block of q = max(2k, k + 8) vectors (Bathe). A block method, unlike a
    single-vector Krylov method, finds every copy of a repeated frequency. Converged: backward
    error ‖Kφ − λMφ‖ / ((‖K‖₁ + λ‖M‖₁) ‖φ‖) < ``tol`` (what the dense solver attains; the
    C_modal couplings between modes are first order in the vectors' error). Returns (λ (k,),
    M φ on ``mass``). UndampedModesError if it fails (singular shift, no convergence)."""
    n = Kc.shape[0]
    q = min(max(2 * k, k + 8), int(mass.sum()))
    try:
        lu = spla.splu(sp.csc_matrix(Kc + shift * Mc))
    except RuntimeError:
        raise UndampedModesError("K + s M is singular (DOFs with neither mass nor "
                                 "stiffness); constrain them") from None
    nK, nM = spla.norm(Kc, 1), spla.norm(Mc, 1)
    rng = np.random.default_rng(20260)
    Y = Mc @ rng.standard_normal((n, q))
    best, since, res = np.inf, 0, np.ones(q)
    for _ in range(max_iter):
        # orthonormal basis first: the rigid-body directions (amplified by 1/s) would make
        # the projected mass matrix numerically singular
        X = np.linalg.qr(lu.solve(Y))[0]
        KX, MX = Kc @ X, Mc @ X
        Kr, Mr = X.T @ KX, X.T @ MX
        lam, Q = sla.eigh(0.5 * (Kr + Kr.T), 0.5 * (Mr + Mr.T))
        X, KX, MX = X @ Q, KX @ Q, MX @ Q
        res = np.linalg.norm(KX - MX * lam, axis=0) / (
            (nK + np.abs(lam) * nM) * np.linalg.norm(X, axis=0))
        worst = float(res[:k].max())
        if worst < best / 2:
            best, since = worst, 0
        since += 1
        # converged, or stagnating at a backward error still far below what matters
        if worst < tol or (since > 20 and worst < 1e-11):
            return lam[:k], MX[mass][:, :k]
        Y = MX
    raise UndampedModesError(f"the subspace iteration for the {k} lowest modes did not "
                             f"converge in {max_iter} iterations (largest residual "
                             f"{res[:k].max():.2g})")
