"""Eigen-solvers of the damped quadratic problem λ²M + λD + K: the dense equilibrated solver
(massless DOFs condensed), Krylov–Schur shift-invert, and the checks of a result (normwise
backward errors, Rayleigh polish, Sylvester-inertia counts)."""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from windmill_fe.errors import ConvergenceError


_INF_CUT = 1e8  # |λ / ω_s| above this is an infinite eigenvalue of the equilibrated pencil


@dataclass
class EigenPairs:
    """Raw finite eigenpairs: λ (m,), right displacement vectors Q (n, m), left vectors U of
    the quadratic problem (u^H (λ²M + λD + K) = 0) or None; ω_ref for the rigid-body test;
    ``backward``: the pairs' backward errors (:func:`backward_errors`) when the solver that
    made them computed them already (the Newton warm path), else None."""

    lam: np.ndarray
    Q: np.ndarray
    U: np.ndarray | None
    omega_ref: float
    method: str
    sigma: float | complex | None = None
    backward: np.ndarray | None = None


def massless_static(M, D):
    """Boolean mask of DOFs whose rows and columns of M and D are all zero."""
    nz = lambda A: (np.abs(A) > 0)
    return ~(nz(M).any(0) | nz(M).any(1) | nz(D).any(0) | nz(D).any(1))


def massless_static_sparse(M, D):
    """:func:`massless_static` for sparse matrices (explicit zeros do not count)."""
    tot = np.zeros(M.shape[0])
    for A in (M, D):
        a = abs(sp.csr_matrix(A))
        tot += np.asarray(a.sum(axis=0)).ravel() + np.asarray(a.sum(axis=1)).ravel()
    return tot == 0


def dense_qep(M, D, K, want_left: bool) -> tuple:
    """All finite eigenpairs of λ²M + λD + K (dense arrays). Returns (λ, Q, U or None, ω_ref,
    static) where ``static`` = (mask, K_bb LU) of the statically condensed massless DOFs."""
    n = M.shape[0]
    b0 = massless_static(M, D)
    r = ~b0
    lu_bb = None
    if b0.any():
        Kbb = K[np.ix_(b0, b0)]
        try:
            lu_bb = sla.lu_factor(Kbb, check_finite=False)
        except (sla.LinAlgError, ValueError):
            lu_bb = None
        if lu_bb is None or np.linalg.cond(Kbb) > 1e14:
            idx = np.flatnonzero(b0)
            raise ValueError(f"DOFs {idx[:10].tolist()}{' …' if len(idx) > 10 else ''} have "
                             "no mass, no damping and a singular stiffness: the model is "
                             "indeterminate there")
        Kc = K[np.ix_(r, r)] - K[np.ix_(r, b0)] @ sla.lu_solve(lu_bb, K[np.ix_(b0, r)])
        Mr, Dr = M[np.ix_(r, r)], D[np.ix_(r, r)]
    else:
        Kc, Mr, Dr = K, M, D
    nr = Mr.shape[0]
    if nr == 0:
        return np.zeros(0, complex), np.zeros((n, 0), complex), None, 1.0, (b0, lu_bb)

    # diagonal equilibration and spectral scaling
    m = np.diag(Mr).real.copy()
    k = np.abs(np.diag(Kc))
    c = np.abs(np.diag(Dr))
    massive = m > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        w2 = np.where(massive, k / np.where(massive, m, 1.0), 0.0)
    ws = np.sqrt(w2.max()) if w2.size and w2.max() > 0 else 0.0
    if ws == 0.0:
        cm = np.where(massive, c / np.where(massive, m, 1.0), 0.0)
        ws = cm.max() if cm.size and cm.max() > 0 else 1.0
    d = np.ones(nr)
    d[massive] = 1.0 / np.sqrt(m[massive])
    other = ~massive
    kk = other & (k > 0)
    d[kk] = ws / np.sqrt(k[kk])
    cc = other & ~kk & (c > 0)
    d[cc] = 1.0 / np.sqrt(c[cc] * ws)
    Mh = d[:, None] * Mr * d[None, :]
    Dh = d[:, None] * Dr * d[None, :] / ws
    Kh = d[:, None] * Kc * d[None, :] / ws ** 2
    I = np.eye(nr)
    Z = np.zeros((nr, nr))
    lu_m = None
    if massive.all():
        # M regular: standard eigenproblem of B⁻¹A (several times faster than QZ)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sla.LinAlgWarning)
            lu_m = sla.lu_factor(Mh, check_finite=False)
        if not np.all(np.isfinite(lu_m[0])) or \
                np.abs(np.diag(lu_m[0])).min() <= 1e-10 * np.abs(np.diag(lu_m[0])).max():
            lu_m = None
    if lu_m is not None:
        A = np.block([[Z, I], [-sla.lu_solve(lu_m, Kh), -sla.lu_solve(lu_m, Dh)]])
        lt, vr = np.linalg.eig(A)
        finite = np.ones(len(lt), bool)
        vl = None
        if want_left:
            # rows of X⁻¹ are the left eigenvectors of B⁻¹A; y = B^{-H} ỹ for the pencil
            Yt = np.linalg.inv(vr).conj().T
            vl = np.vstack([Yt[:nr], sla.lu_solve(lu_m, Yt[nr:], trans=2)])
    else:
        A = np.block([[Z, I], [-Kh, -Dh]])
        B = np.block([[I, Z], [Z, Mh]])
        out = sla.eig(A, B, left=want_left, right=True, homogeneous_eigvals=True,
                      check_finite=False, overwrite_a=True, overwrite_b=True)
        if want_left:
            w, vl, vr = out
        else:
            (w, vr), vl = out, None
        alpha, beta = w
        finite = np.abs(beta) * _INF_CUT > np.abs(alpha)
        lt = alpha[finite] / beta[finite]
    lam = ws * lt
    zr = vr[:, finite]
    q = np.where(np.abs(lt)[None, :] > 1.0, zr[nr:] / np.where(lt == 0, 1, lt)[None, :], zr[:nr])
    Qr = d[:, None] * q
    Q = np.zeros((n, Qr.shape[1]), complex)
    Q[r] = Qr
    U = None
    if want_left:
        Ur = d[:, None] * vl[nr:, finite]
        U = np.zeros((n, Ur.shape[1]), complex)
        U[r] = Ur
    if b0.any():
        Q[b0] = -sla.lu_solve(lu_bb, K[np.ix_(b0, r)] @ Qr)
        if want_left:
            U[b0] = -sla.lu_solve(lu_bb, K[np.ix_(r, b0)].T @ U[r], trans=1)
    omega_ref = float(np.abs(lam).max()) if lam.size else 1.0
    return lam, Q, U, omega_ref, (b0, lu_bb)


def krylov_schur(apply, N, k, dtype, v0, tol, where="", rng=None, maxit=300, m=None,
                 expand=None, verify=True, n_tight=None):
    """The ``k`` eigenpairs of largest modulus of the linear map ``apply`` (N-vectors), by
    Krylov–Schur restarted Arnoldi (Stewart 2002), classical Gram–Schmidt with DGKS
    re-orthogonalisation.

    Convergence: ‖A x − θ x‖ ≤ tol·|θ| + 64 ε max|θ| for each of the k wanted Ritz pairs
    (‖x‖ = 1). A single-vector Krylov space holds only one copy of an exactly repeated
    eigenvalue (isotropic rotors: y/z pairs), so a converged set is verified once: the wanted
    Schur vectors are locked and the iteration continues from a random vector orthogonal to
    them; new members of the wanted set (missed copies) restart the cycle. The subspace size
    (default 2k + 10) grows when the residuals stagnate (clustered spectra); at most 300k + 1000
    applications of the map, then ConvergenceError. Real maps run in
    real arithmetic with the real Schur form (conjugate pairs stay together). Returns
    (θ (k,), X (N, k)) complex.

    ``expand(Vt, H, p, stop)``: a compiled Arnoldi expansion of the same map (columns p … stop
    − 1 of the relation written in place, returns −1 or the column of a breakdown; e.g.
    :func:`~windmill_fe.system.linalg.compiled.band_arnoldi_expander`) instead of the Python
    loop; real maps only. ``verify=False`` skips the verification pass (for warm starts whose
    result the caller checks for completeness, as the linear analyses do by inertia counts).
    ``n_tight``: only the ``n_tight`` largest of the k wanted must meet ``tol``, the others
    max(tol, 1e-10) (guard values whose accuracy the caller does not need).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    n_tight = k if n_tight is None else int(n_tight)
    loose = tol if n_tight >= k else max(tol, 1e-10)
    real = np.dtype(dtype).kind == "f"
    if not real:
        expand = None
    k = int(min(k, N))
    m = int(min(N, max(2 * k + 10, 24) if m is None else max(m, k + 2)))
    m_cap = int(min(N, max(4 * k + 40, 2 * m)))
    if real:
        proj = lambda B, w: B @ w
        nrm = lambda x: np.sqrt(x @ x)  # a dot product: far less call overhead than norm()
    else:
        proj = lambda B, w: np.conj(B @ np.conj(w))  # V^H w without copying V
        nrm = lambda x: np.sqrt(np.vdot(x, x).real)
    # basis stored by rows (Vt[j] = v_j): contiguous BLAS products in the Gram–Schmidt steps
    Vt = np.zeros((m + 1, N), dtype)
    H = np.zeros((m + 1, m), dtype)

    def random_orthogonal(B):
        if len(B) >= N:
            return np.zeros(N, dtype)  # the basis spans the whole space
        for _ in range(5):
            w = rng.standard_normal(N).astype(dtype)
            if len(B):
                w = w - proj(B, w) @ B
                w = w - proj(B, w) @ B
            nw = np.linalg.norm(w)
            if nw > 1e-8:
                return w / nw
        raise ConvergenceError("cannot extend the Krylov basis", where=where)

    def reorder(Hm, thr):
        """Schur form of Hm with the Ritz values |θ| ≥ thr first; (T, Z, count) or None."""
        try:
            if real:
                T, Zs, sdim = sla.schur(Hm, output="real", sort=lambda x, y: np.hypot(x, y) >= thr)
            else:
                T, Zs, sdim = sla.schur(Hm, output="complex", sort=lambda x: abs(x) >= thr)
        except (sla.LinAlgError, ValueError):
            return None
        return (T, Zs, int(sdim)) if 0 < sdim < Hm.shape[0] else None

    v = np.asarray(v0, dtype).ravel() if v0 is not None else np.zeros(N, dtype)
    nv = np.linalg.norm(v)
    Vt[0] = v / nv if np.isfinite(nv) and nv > 0 else random_orthogonal(Vt[:0])
    p = 0
    stop = m  # the expansion runs to column ``stop`` (< m in a verification pass)
    verified_with = None  # wanted Ritz values locked at the last verification
    verifying = False
    n_verify = 0
    best, stall = np.inf, 0
    applied, max_applied = 0, 300 * k + 1000
    for it in range(maxit):
        if applied > max_applied:
            break
        j = p
        while expand is not None and j < stop:
            jb = expand(Vt, H, j, stop)
            applied += (stop if jb < 0 else jb + 1) - j
            if jb < 0:
                break
            Vt[jb + 1] = random_orthogonal(Vt[:jb + 1])  # invariant subspace: a new direction
            j = jb + 1
        for j in range(p, stop if expand is None else p):
            applied += 1
            w = np.asarray(apply(Vt[j]), dtype)
            B = Vt[:j + 1]
            n0 = nrm(w)
            h = proj(B, w)
            w -= h @ B
            beta = nrm(w)
            if beta < 0.7071 * n0:  # DGKS: a second pass only when cancellation occurred
                h2 = proj(B, w)
                w -= h2 @ B
                h += h2
                beta = nrm(w)
            H[:j + 1, j] = h
            if beta <= 1e-13 * max(nrm(h), 1e-300):
                H[j + 1, j] = 0.0  # invariant subspace: go on in a new direction
                Vt[j + 1] = random_orthogonal(B)
            else:
                H[j + 1, j] = beta
                Vt[j + 1] = w / beta
        mm = stop
        Hm = H[:mm, :mm]
        theta, Y = np.linalg.eig(Hm)
        Y = Y / np.linalg.norm(Y, axis=0)
        order = np.argsort(-np.abs(theta), kind="stable")
        res = np.abs(H[mm, :mm] @ Y)
        want = order[:k]
        tw = theta[want]
        floor = 64 * np.finfo(float).eps * np.abs(theta[order[0]])
        tight = want[:n_tight]
        converged = (not np.any(res[tight] > tol * np.abs(theta[tight]) + floor)
                     and not np.any(res[want] > loose * np.abs(tw) + floor)) or mm >= N
        if verifying:
            verifying = False
            # new: not a locked value, and clearly inside the wanted set (not the edge of it,
            # where unconverged Ritz values of the fresh direction come and go)
            edge = np.abs(verified_with).min() * (1 + 1e-3)
            new = any(np.min(np.abs(verified_with - t)) > 1e-8 * abs(t) and abs(t) > edge
                      for t in tw)
            if not new:
                return saved
            if mm < m:  # a missed copy showed up: go on expanding, no restart
                p, stop = mm, m
                continue
        if converged:
            if mm >= N or n_verify >= 4 or not verify:
                return tw, ritz_vectors(Vt[:mm], Y[:, want])
            # verify: lock the wanted Schur vectors, then a short run from a random vector
            # orthogonal to them; a missed copy of a wanted eigenvalue dominates there
            r = reorder(Hm, np.abs(tw).min() * (1 - 1e-10))
            if r is None or r[2] >= m - 2:
                return tw, ritz_vectors(Vt[:mm], Y[:, want])
            saved = (tw, ritz_vectors(Vt[:mm], Y[:, want]))
            T, Zs, p = r
            Vt[:p] = Zs[:, :p].T @ Vt[:mm]
            H[:] = 0
            H[:p, :p] = T[:p, :p]
            Vt[p] = random_orthogonal(Vt[:p])
            Vt[p + 1:] = 0
            verified_with, verifying = tw, True
            n_verify += 1
            stop = min(m, p + max(8, k // 3))
            continue
        # stagnation: grow the subspace (clustered eigenvalues)
        worst = float(np.max(res[want] / np.abs(theta[want])))
        if worst < 0.5 * best:
            best, stall = worst, 0
        else:
            stall += 1
        if stall >= 3 and m < m_cap:
            m_new = min(m_cap, 2 * m)
            Vt = np.vstack([Vt, np.zeros((m_new - m, N), dtype)])
            H2 = np.zeros((m_new + 1, m_new), dtype)
            H2[:m + 1, :m] = H
            H = H2
            p, m = m, m_new  # continue the Arnoldi relation from column m
            stop = m
            stall = 0
            continue
        keep = k + (m - k) // 2
        r = reorder(Hm, np.abs(theta[order[keep - 1]]) * (1 - 1e-10))
        if r is None:
            # reordering failed: explicit restart from the wanted Ritz vectors
            x = Vt[:m].T @ Y[:, want].sum(1)
            x = (x.real + x.imag) if real else x
            Vt[:] = 0
            H[:] = 0
            Vt[0] = x / np.linalg.norm(x)
            p, stop = 0, m
            continue
        T, Zs, p = r
        stop = m
        b = H[m, :m] @ Zs[:, :p]
        Vt[:p] = Zs[:, :p].T @ Vt[:m]
        Vt[p] = Vt[m]
        Vt[p + 1:] = 0
        H[:] = 0
        H[:p, :p] = T[:p, :p]
        H[p, :p] = b
    raise ConvergenceError(f"Krylov–Schur shift-invert did not converge {k} eigenpairs in "
                           f"{it + 1} restarts, {applied} operator applications (subspace {m}); "
                           "the wanted eigenvalues are probably tightly clustered",
                           where=where)


def ritz_vectors(Vt, Y) -> np.ndarray:
    """Vtᵀ Y: the Ritz vectors of the basis ``Vt`` (by rows) and the coordinates ``Y``; a real
    basis times complex coordinates as one real product with Y's interleaved (real,
    imaginary) view (no complex copy of the basis)."""
    if np.iscomplexobj(Vt) or not np.iscomplexobj(Y):
        return Vt.T @ Y
    Y = np.ascontiguousarray(Y)
    X = Vt.T @ Y.view(float).reshape(Y.shape[0], 2 * Y.shape[1])
    return np.ascontiguousarray(X).view(complex)


def arpack_eigs(apply, N, k, v0, tol, where=""):
    """The ``k`` eigenpairs of largest modulus of the real linear map ``apply`` (N-vectors) by
    ARPACK's implicitly restarted Arnoldi (``scipy.sparse.linalg.eigs``, ncv = 2k + 1), started
    from ``v0``: (θ (k,), X (N, k)) complex, as :func:`krylov_schur`. Its bookkeeping is
    compiled, so on a few hundred DOFs it takes about half the time of :func:`krylov_schur`
    (measured on the 204-DOF rotor of benchmarks/linear.py, 24 pairs to 1e-12: 1.9 ms against
    3.7 ms CPU), but a single-vector Krylov method may return one copy only of a repeated
    eigenvalue and it has no verification pass: it is meant for WARM starts (v0 in the span
    of the wanted vectors, e.g. the previous speed's of a Campbell diagram) whose result is
    checked by the caller (residuals, inertia count), with :func:`krylov_schur` as the retry.
    ConvergenceError if ARPACK does not converge or fails (e.g. ``v0`` = 0)."""
    op = spla.LinearOperator((N, N), matvec=lambda z: np.array(apply(z), copy=True),
                             dtype=float)
    try:
        theta, X = spla.eigs(op, k=int(k), ncv=int(min(N, 2 * k + 1)), tol=float(tol),
                             v0=np.asarray(v0, float), which="LM", maxiter=50 * N)
    except (spla.ArpackNoConvergence, spla.ArpackError) as exc:
        raise ConvergenceError(f"ARPACK did not converge {k} eigenpairs ({exc})",
                               where=where) from None
    X = X / np.linalg.norm(X, axis=0)
    return theta, X


def norm1(A) -> float:
    """‖A‖₁ (largest absolute column sum) of a sparse or dense matrix."""
    if sp.issparse(A):
        return float(abs(A).sum(axis=0).max()) if A.nnz else 0.0
    return float(np.abs(A).sum(axis=0).max()) if A.size else 0.0


def backward_errors(M, D, K, lam, Q, norms=None) -> np.ndarray:
    """Relative residuals (normwise backward errors, Tisseur 2000) of eigenpairs (λ_j, φ_j) of
    λ²M + λD + K: ‖(λ²M + λD + K)φ‖₁ / ((|λ|²‖M‖₁ + |λ|‖D‖₁ + ‖K‖₁)‖φ‖₁). Round-off level
    (~1e-15 n) for an exact pair, whatever the conditioning of λ; sparse or dense M, D, K
    (D may be any operator with ``@``); ``norms`` (‖M‖₁, ‖D‖₁, ‖K‖₁) if known."""
    lam = np.asarray(lam)
    if lam.size == 0:
        return np.zeros(0)
    if norms is None:
        norms = (norm1(M), norm1(D), norm1(K))
    return backward_errors_of(M @ Q, D @ Q, K @ Q, lam, np.abs(Q).sum(0), norms)


def real_times_complex(A, Q) -> np.ndarray:
    """A @ Q for a real sparse (CSR) or dense A and a complex Q, as ONE real product with the
    interleaved (real, imaginary) view of Q: no complex copy of A (SciPy upcasts a real sparse
    matrix to complex for a complex operand; measured on 204 DOFs × 24 vectors, 52 µs for
    M @ Q alone against 68 µs for [M; C; G; K] @ Q stacked this way)."""
    Q = np.ascontiguousarray(Q, dtype=complex)
    m = Q.shape[1]
    Y = A @ Q.view(float).reshape(Q.shape[0], 2 * m)
    return np.ascontiguousarray(Y).view(complex).reshape(Y.shape[0], m)


def backward_errors_of(MQ, DQ, KQ, lam, q1, norms) -> np.ndarray:
    """:func:`backward_errors` from the products MQ, DQ, KQ and the ‖φ_j‖₁ ``q1``."""
    R = MQ * (lam * lam)[None, :] + DQ * lam[None, :] + KQ
    a = np.abs(lam)
    nM, nD, nK = norms
    den = (a * a * nM + a * nD + nK) * q1
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, np.abs(R).sum(0) / np.where(den > 0, den, 1.0), np.inf)


def rayleigh_polish(M, D, K, lam, Q, norms, conservative: bool):
    """(λ, backward errors (:func:`backward_errors`)) of the pairs (λ_j, φ_j), each λ_j of a
    ``conservative`` problem (M, K symmetric, D skew) replaced by the root nearest it of the
    quadratic Rayleigh functional φ_j^H (λ²M + λD + K) φ_j = 0. There the functional is
    stationary at an eigenvector (Q(ω) = K + iωD − ω²M is Hermitian), so the eigenvalue error
    becomes quadratic in the vector error: Krylov–Schur eigenvalues of a shift-inverted
    operator dominated by rigid-body modes came out at ~1e-8 relative (an undamped mode with
    Re λ = −3e-5; measured on rig_shaft_collets_reference at 300 rad/s) with vectors good for
    1e-10 and better. Otherwise (damping, circulatory terms: a one-sided functional is only
    first-order accurate) λ is kept."""
    lam = np.asarray(lam)
    if lam.size == 0:
        return lam, np.zeros(0)
    return rayleigh_polish_of(M @ Q, D @ Q, K @ Q, lam, Q, norms, conservative)


def rayleigh_polish_of(MQ, DQ, KQ, lam, Q, norms, conservative: bool):
    """:func:`rayleigh_polish` from the products MQ, DQ, KQ."""
    lam = np.asarray(lam)
    if conservative:
        Qc = np.conj(Q)
        a, b, c = ((Qc * X).sum(0) for X in (MQ, DQ, KQ))
        with np.errstate(invalid="ignore", divide="ignore"):
            disc = np.sqrt(b * b - 4 * a * c + 0j)
            r1, r2 = (-b + disc) / (2 * a), (-b - disc) / (2 * a)
        lr = np.where(np.abs(r1 - lam) <= np.abs(r2 - lam), r1, r2)
        lam = np.where(np.isfinite(lr), lr, lam)
    return lam, backward_errors_of(MQ, DQ, KQ, lam, np.abs(Q).sum(0), norms)


def negative_count(A, dense_max: int = 1500, banded: bool = False) -> int | None:
    """Number of negative eigenvalues of the Hermitian (real symmetric or complex Hermitian)
    sparse matrix A by Sylvester's law of inertia: A = P L U Pᵀ factorised with symmetric
    pivoting only (SuperLU, diagonal pivots, fill-reducing ordering of A + Aᵀ), so that
    U = Δ Lᴴ and the inertia of A is that of diag(U). If SuperLU had to pivot off the diagonal
    or met a zero pivot: dense Bunch–Kaufman LDLᴴ (scipy.linalg.ldl, eigenvalues of its 1 × 1 /
    2 × 2 blocks) up to ``dense_max`` rows; else None (undetermined). ``banded``: A is
    narrowly banded, keep its order (the fill stays in the band; half the time of MMD)."""
    A = sp.csc_matrix(A)
    n = A.shape[0]
    try:
        lu = spla.splu(A, permc_spec="NATURAL" if banded else "MMD_AT_PLUS_A",
                       diag_pivot_thresh=0.0, options={"SymmetricMode": True})
        u = lu.U.diagonal()
        if np.array_equal(lu.perm_r, lu.perm_c) and np.all(np.isfinite(u)) and np.all(u != 0):
            return int(np.sum(u.real < 0))
    except RuntimeError:  # exactly singular: let the dense factorisation decide
        pass
    if n > dense_max:
        return None
    a = A.toarray()
    herm = np.iscomplexobj(a)
    _, d, _ = sla.ldl(a, hermitian=herm, check_finite=False)
    ev = np.linalg.eigvalsh(d) if n else np.zeros(0)  # d block diagonal (1 × 1 and 2 × 2)
    if np.any(np.abs(ev) <= 1e-14 * max(np.abs(ev).max(initial=0.0), 1e-300)):
        return None  # singular to working precision: the count is not defined
    return int(np.sum(ev < 0))
