"""What the two stability routes share: Hill's method (:mod:`windmill_fe.solvers.stability`) and
the monodromy matrix of a Craig–Bampton-reduced linearization
(:mod:`windmill_fe.solvers.stability_reduced`) — the one-block matrices (all DOFs or the
Craig–Bampton basis of :func:`windmill_fe.system.reduction.craig_bampton_basis`), the dense
quadratic eigen-solution, the time-invariant shortcut, the stability tolerance and the result of
a set of exponents that needs no selection. The module docs of those two files describe the
methods (seed 3.24–3.30).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from windmill_fe.results.periodic import HillResult
from windmill_fe.system.reduction import craig_bampton_basis

__all__ = ["DEFAULT_MIN_H", "ADAPTIVE_H", "craig_bampton_of", "block_matrices", "solve_qep",
           "finite_mask", "stability_tol", "all_exponents_result", "is_time_invariant",
           "time_invariant_result", "coupling_step", "mass_inverse"]

#: smallest Hill truncation used by default (see the module doc of solvers/stability.py: H = 1
#: is too small even for the exact single-harmonic rub orbit, whose linearization couples n
#: with n ± 2)
DEFAULT_MIN_H = 6
#: the small Hill basis tried first by default and the one whose spectrum checks it
ADAPTIVE_H = (3, 5)


def craig_bampton_of(lin: dict, n_modes: int) -> np.ndarray:
    """T (n, n_nl + n_modes) dense: the Craig–Bampton basis of a linearization ``lin`` (the
    dict of ``formulation.linearization``) with the nonlinear DOFs as masters — static
    constraint modes of K(Ω) and the lowest fixed-interface modes of (K_ss, M_ss), at most as
    many as the interior has DOFs with mass (:func:`~windmill_fe.system.reduction.
    craig_bampton_basis`), stiffness-normalised (φᵀ K_ss φ = 1, i.e. the mass-normalised modes
    divided by ω): Hill's copy selection ranks eigenvectors by the norms of their harmonic
    blocks, which depend on the scaling of the coordinates, and this is the scaling its rule
    was verified with (tests/test_hill.py, tests/test_contact_scale.py)."""
    nl = np.asarray(lin["nl_index"], np.int64)
    T, w = craig_bampton_basis(lin["K"], lin["M"], nl, n_modes, clip=True)
    T[:, nl.size:] /= w[None, :]
    return T


def finite_mask(alpha, beta, scale):
    return np.isfinite(alpha) & (np.abs(alpha) <= 1e8 * scale * np.abs(beta))


def mass_inverse(Md):
    """Md⁻¹ of one block's mass matrix when it is well conditioned (cond < 1e12: the companion
    form of :func:`solve_qep`), else None (a singular M, e.g. a massless stator: the
    generalized form)."""
    try:
        cM = np.linalg.cond(Md)
    except np.linalg.LinAlgError:
        cM = np.inf
    return np.linalg.inv(Md) if cM < 1e12 else None


def solve_qep(Mt, Ct, Et, scale, Md, vectors: bool = True, Mi="auto"):
    """Eigenvalues and the S-part of the eigenvectors of λ²M + λC + E (finite ones only);
    M̃ = I ⊗ Md (``Mt`` may be None: formed from Md when needed). ``vectors=False``: the
    eigenvalues only (None for the vectors; ~40 % cheaper). ``Mi``: :func:`mass_inverse` of
    Md if already known (the same Md for every chain and basis of one orbit)."""
    sz = Et.shape[0]
    nd = Md.shape[0]
    if isinstance(Mi, str):
        Mi = mass_inverse(Md)
    if Mi is not None:
        nb = sz // nd

        def apply(X):   # (I ⊗ Md⁻¹) X
            return np.matmul(Mi, X.reshape(nb, nd, sz)).reshape(sz, sz)
        A = np.zeros((2 * sz, 2 * sz))                 # [[0, I], [−M̃⁻¹Ẽ, −M̃⁻¹C̃]]
        A[np.arange(sz), sz + np.arange(sz)] = 1.0
        A[sz:, :sz] = -apply(Et)
        A[sz:, sz:] = -apply(Ct)
        if not vectors:
            lam = sla.eigvals(A, check_finite=False, overwrite_a=True)
            return lam[np.isfinite(lam)], None, None
        lam, V = sla.eig(A, check_finite=False)
        keep = np.isfinite(lam)
    else:
        I, Z = np.eye(sz), np.zeros((sz, sz))
        if Mt is None:
            Mt = np.kron(np.eye(sz // nd), Md)
        A = np.block([[Z, I], [-Et, -Ct]])
        B = np.block([[I, Z], [Z, Mt]])
        if not vectors:
            alpha, beta = sla.eigvals(A, B, homogeneous_eigvals=True, check_finite=False)
            keep = finite_mask(alpha, beta, scale)
            return alpha[keep] / beta[keep], None, None
        ab, V = sla.eig(A, B, homogeneous_eigvals=True, check_finite=False)
        alpha, beta = ab
        keep = finite_mask(alpha, beta, scale)
        lam = np.where(keep, alpha / np.where(keep, beta, 1.0), np.inf)
    return lam[keep], V[:sz, keep], V[sz:, keep]


def stability_tol(tol, w) -> float:
    """``tol``, or the default 1e-7 ω (module doc)."""
    return float(tol) if tol is not None else 1e-7 * (w if w > 0 else 1.0)


def all_exponents_result(ex, w, tol, method, selection, n_modes=0) -> HillResult:
    """A HillResult whose every exponent is physical (no copies to select: one block, or
    logarithms of Floquet multipliers), sorted by decreasing real part."""
    ex = ex[np.argsort(-ex.real, kind="stable")]
    tol = stability_tol(tol, w)
    mr = float(ex.real.max()) if ex.size else -np.inf
    return HillResult(exponents=ex, stable=bool(mr < tol), max_real=mr, tol=tol,
                      eigenvalues=ex.copy(), centroid=np.zeros(ex.size),
                      weight0=np.ones(ex.size), selected=np.arange(ex.size), omega=w, H=0,
                      method=method, selection=selection, n_modes=n_modes)


def is_time_invariant(lin) -> bool:
    """Is the linearization along the orbit time-invariant — the element Jacobians constant
    over the period to round-off (out of contact: zero), so that Hill's matrix is block
    diagonal?"""
    Ju, Jv = lin["Ju"], lin["Jv"]
    if Ju.size == 0:
        return True
    floor = _round_off_floor(lin, Ju)
    return all(float(np.ptp(J, axis=-1).max()) <= floor for J in (Ju, Jv) if J.size)


def _round_off_floor(lin, J) -> float:
    """64 ε max(max |K|, max |J|): the level below which a variation of an element Jacobian
    along the orbit is round-off (:func:`is_time_invariant`, :func:`coupling_step`)."""
    K = lin["K"]
    if sp.issparse(K):   # max |K| over the stored entries (0 for none)
        Kv = K.data if K.format in ("csr", "csc", "coo", "bsr") else K.tocsr().data
    else:
        Kv = np.asarray(K)
    kmax = float(np.abs(Kv).max()) if Kv.size else 0.0
    return 64 * np.finfo(float).eps * max(kmax, float(np.abs(J).max()), 1e-300)


def coupling_step(lin) -> int:
    """The step d of the harmonics that the element Jacobians along the orbit couple: their
    Fourier coefficients Ĵ_l (N-point DFT, 0 < l ≤ N/2, ∂f/∂q and ∂f/∂v) vanish to the
    round-off floor of :func:`is_time_invariant` unless d divides l. Hill's matrix then couples
    harmonic n only with n ± d, n ± 2d, … and is, up to that round-off, the direct sum of the
    chains n ≡ r (mod d) — d = 2 for a circular rub orbit of an isotropic rotor (J has the
    harmonics 0 and ±2 only), ν for a ν-sub-harmonic formulation of a T-periodic orbit.
    1: no such structure; 0: every Ĵ_l with l ≠ 0 vanishes (a time-invariant linearization)."""
    Ju, Jv = lin["Ju"], lin["Jv"]
    if Ju.size == 0:
        return 0
    floor = _round_off_floor(lin, Ju)
    N = Ju.shape[-1]
    mag = np.zeros(N // 2)
    for J in (Ju, Jv):
        if J.size and np.any(J):
            c = np.abs(np.fft.rfft(J.reshape(-1, N), axis=-1) / N)[:, 1:N // 2 + 1]
            mag = np.maximum(mag, c.max(axis=0)[:N // 2])
    nz = np.flatnonzero(mag > floor) + 1
    return int(np.gcd.reduce(nz)) if nz.size else 0


def time_invariant_result(lin, method, n_modes, w, tol) -> HillResult:
    """Exponents of a time-invariant linearization (:func:`is_time_invariant`): Hill's matrix is
    block diagonal, every block the QEP λ²M + λ(D − J̄_v) + (K − J̄_q) shifted by inω, so the
    exponents are the finite eigenvalues of that one n-DOF QEP (the copy n = 0 — what the
    centre rule selects) — exact, at the cost of one block. Same DOFs (all, or the
    Craig–Bampton basis) as the Hill solve it replaces; H = 0 in the result."""
    Md, Dd, Kd, pos = block_matrices(lin, method, n_modes)
    Dd, Kd = np.array(Dd, float), np.array(Kd, float)
    if len(pos):
        Kd[np.ix_(pos, pos)] -= lin["Ju"].mean(axis=-1)
        Dd[np.ix_(pos, pos)] -= lin["Jv"].mean(axis=-1)
    dMd = np.abs(np.diag(Md))
    mref = dMd[dMd > 0].min() if np.any(dMd > 0) else 1.0
    scale = np.sqrt(np.abs(np.diag(Kd)).max() / mref) + np.abs(np.diag(Dd)).max() / mref + 1.0
    ex, _, _ = solve_qep(None, Dd, Kd, scale, np.asarray(Md), vectors=False)
    return all_exponents_result(ex, w, tol, method, "time-invariant",
                                 n_modes if method == "craig_bampton" else 0)


def block_matrices(lin, method, n_modes, basis=None):
    """Dense (M, D, K) of one harmonic block — all DOFs, or Craig–Bampton reduced — and the
    positions of the nonlinear DOFs in it."""
    M, D, K = lin["M"], lin["D"], lin["K"]
    nl = np.asarray(lin["nl_index"], np.int64)
    if method == "craig_bampton" and nl.size:
        T = craig_bampton_of(lin, n_modes) if basis is None else basis
        return tuple(T.T @ (sp.csr_matrix(A) @ T) for A in (M, D, K)) + (np.arange(nl.size),)
    return tuple(np.asarray(A.toarray() if sp.issparse(A) else A, float)
                 for A in (M, D, K)) + (nl,)
