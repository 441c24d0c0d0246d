"""Every LU and eigen kernel of the package: the union sparsity pattern of M, C, G, K and the
shifted operators, sparse, band and dense LU factorisations with located failures (and the
plain sparse-or-dense :class:`LU` of the reductions and time integrators), the dense quadratic
eigen-solver (equilibrated, massless DOFs condensed), the Krylov–Schur shift-invert
eigen-solver, residual checks and inertia counts, and the one undamped-eigen path
(:func:`lowest_modes`, K φ = ω² M φ with massless DOFs condensed statically) used by the modal
truncation and every Craig–Bampton basis. windmill_fe/linear/__init__.py's module docstring
describes the methods of the linear analyses.
"""
from __future__ import annotations

import contextlib
import functools
import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from windmill_fe.errors import ConvergenceError, ModelError, Problem

_BLAS_CONTROLLER: list = []   # one threadpoolctl controller per process (its library scan
                              # costs ~1 ms, too much for a per-call context)


def one_blas_thread():
    """Context limiting BLAS to one thread (threadpoolctl, if installed). Every solver of this
    package is single-threaded at heart (SuperLU, LAPACK band LU, many small dense
    factorizations and products), which a multi-threaded OpenBLAS only slows down on a busy
    machine: measured on the shared 2-core machine, a 332 × 332 complex LU took 200 ms with two
    threads and 6.5 ms with one, a 168 × 168 complex Hill eigen-solution 6 s vs 0.06 s."""
    if not _BLAS_CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:  # optional
            _BLAS_CONTROLLER.append(None)
        else:
            _BLAS_CONTROLLER.append(ThreadpoolController())
    ctl = _BLAS_CONTROLLER[0]
    if ctl is None:
        return contextlib.nullcontext()
    return ctl.limit(limits=1, user_api="blas")


def single_blas(fn):
    """Decorator: ``fn`` runs under :func:`one_blas_thread`."""
    @functools.wraps(fn)
    def wrapper(*a, **kw):
        with one_blas_thread():
            return fn(*a, **kw)
    return wrapper


DENSE_EIG_MAX = 400  # lowest_modes: dense eigh below this many (condensed) DOFs
_INF_CUT = 1e8  # |λ / ω_s| above this is an infinite eigenvalue of the equilibrated pencil


# ============================================================================ matrices

class Pattern:
    """Union sparsity pattern (CSC) of several n × n matrices with their values aligned to it,
    so that any linear combination is one vector operation plus a CSC constructor.

    Built with SciPy's sparse kernels, linear in the number of stored entries: the union is
    the structure of Σ_i S_i + I (S_i = A_i's structure with ones, explicit zeros included;
    the diagonal is always kept, for shifts and regularisation), and A_i's entries are placed
    by the elementwise product of S_i with the union numbered 1…nnz, which lists the union
    position of every entry of A_i in A_i's canonical order. (Measured: at 2 404 DOFs with a
    dense modal damping matrix, 2.9 M entries, np.unique on coordinate keys took 6.5 s.)"""

    def __init__(self, mats: dict, n: int):
        self.n = n
        canon, ones = {}, []
        for name, A in mats.items():
            A = sp.csc_matrix(A)
            if not A.has_canonical_format:
                A = A.copy()  # sum_duplicates works in place: not on the caller's arrays
                A.sum_duplicates()
            canon[name] = A
            ones.append(sp.csc_matrix((np.ones(A.nnz), A.indices, A.indptr), shape=(n, n)))
        union = sp.identity(n, format="csc")
        for S in ones:
            union = union + S  # all entries ≥ 1: no cancellation, the exact union
        union = sp.csc_matrix(union)
        union.sum_duplicates()
        nnz = union.nnz
        self.indices = union.indices.astype(np.int32)
        self.indptr = union.indptr.astype(np.int32)
        numbered = sp.csc_matrix((np.arange(1, nnz + 1, dtype=float), union.indices,
                                  union.indptr), shape=(n, n))
        self.data = {}
        for (name, A), S in zip(canon.items(), ones):
            d = np.zeros(nnz, dtype=A.dtype if A.nnz else float)
            if A.nnz == nnz and np.array_equal(A.indices, union.indices):
                d[:] = A.data  # A has the union's structure (a dense C_modal): same order
            elif A.nnz:
                pos = sp.csc_matrix(numbered.multiply(S))
                pos.sum_duplicates()
                if pos.nnz != A.nnz:  # cannot happen: S ⊆ union, numbers > 0
                    raise AssertionError("sparsity pattern merge lost entries")
                d[pos.data.astype(np.int64) - 1] = A.data
            self.data[name] = d

    @property
    def nnz(self) -> int:
        return len(self.indices)

    @property
    def rows_cols(self):
        """(row, column) int64 arrays of every stored entry, in storage order."""
        if not hasattr(self, "_rows_cols"):
            self._rows_cols = (self.indices.astype(np.int64),
                               np.repeat(np.arange(self.n), np.diff(self.indptr)))
        return self._rows_cols

    @property
    def mostly_full(self) -> bool:
        """True if dense LAPACK beats SuperLU on this pattern (see :class:`DenseLU`)."""
        n = self.n
        return DENSE_LU_MIN_DOFS <= n <= DENSE_LU_MAX_DOFS and self.nnz >= DENSE_LU_FILL * n * n

    def dense(self, data) -> np.ndarray:
        """The n × n array with ``data`` on the pattern, Fortran order (LAPACK's, no copy in
        the LU): written in storage order, i.e. sequentially (measured at 4 804 DOFs, 50 %
        full: 0.09 s, against 0.17-0.28 s for a[rows, cols] = data and 0.37 s for toarray)."""
        if not hasattr(self, "_flat"):
            rows, cols = self.rows_cols
            self._flat = cols * self.n + rows  # position in the column-major array, increasing
        at = np.zeros((self.n, self.n), dtype=data.dtype)
        at.reshape(-1)[self._flat] = data
        return at.T

    @property
    def band(self):
        """(kl, ku, row index in LAPACK band storage, column) of every stored entry."""
        if not hasattr(self, "_band"):
            rows, cols = self.rows_cols
            kl = int(max((rows - cols).max(initial=0), 0))
            ku = int(max((cols - rows).max(initial=0), 0))
            self._band = (kl, ku, kl + ku + rows - cols, cols)
        return self._band

    @property
    def transpose_perm(self):
        """Index array p with data[p] the data of Aᵀ on this pattern (A with ``data``), or
        None if the pattern is not structurally symmetric."""
        if not hasattr(self, "_tperm"):
            nnz = self.nnz
            numbered = sp.csc_matrix((np.arange(1, nnz + 1, dtype=float), self.indices,
                                      self.indptr), shape=(self.n, self.n))
            T = sp.csc_matrix(numbered.T)
            T.sort_indices()
            same = (T.nnz == nnz and np.array_equal(T.indices, self.indices)
                    and np.array_equal(T.indptr, self.indptr))
            self._tperm = T.data.astype(np.int64) - 1 if same else None
        return self._tperm

    def norm1(self, data) -> float:
        """‖A‖₁ (largest absolute column sum) of the matrix with ``data`` on the pattern
        (every column holds its diagonal entry, so no column is empty)."""
        if self.n == 0:
            return 0.0
        return float(np.add.reduceat(np.abs(data), self.indptr[:-1].astype(np.int64)).max())

    def csc(self, data) -> sp.csc_matrix:
        # own copies of the index arrays: consumers may compact a matrix in place
        A = sp.csc_matrix((data, self.indices.copy(), self.indptr.copy()),
                          shape=(self.n, self.n), copy=False)
        A.has_sorted_indices = True
        return A


class SpeedMatrices:
    """Matrices of a system at a speed: aligned data of M, D = C + ΩG, K on one pattern."""

    def __init__(self, system):
        self.system = system
        self.n = system.n
        self._fixed = None
        if not system.speed_dependent:
            M, C, K, G = system.matrices_at(0.0)
            self._fixed = Pattern({"M": M, "C": C, "K": K, "G": G}, self.n)

    def parts(self, speed: float):
        """(pattern, M data, D data, K data) at reference speed ``speed``."""
        if self._fixed is not None:
            p = self._fixed
            return p, p.data["M"], p.data["C"] + speed * p.data["G"], p.data["K"]
        M, C, K, G = self.system.matrices_at(speed)
        p = Pattern({"M": M, "D": C + speed * G, "K": K}, self.n)
        return p, p.data["M"], p.data["D"], p.data["K"]

    def matrices(self, speed: float):
        p, m, d, k = self.parts(speed)
        return p.csc(m), p.csc(d), p.csc(k)


DENSE_LU_MIN_DOFS = 500  # dense LAPACK LU instead of SuperLU from this many DOFs …
DENSE_LU_FILL = 0.1  # … when at least this fraction of the n² entries is stored …
DENSE_LU_MAX_DOFS = 8000  # … and the dense factor fits comfortably (≤ 1 GB complex)


class DenseLU:
    """LU with partial pivoting of a matrix that is stored sparse but mostly full (LAPACK
    ?getrf/?getrs), the interface of SuperLU's ``solve``. A modal damping matrix
    C_modal = Σ 2ζω (Mφ)(Mφ)ᵀ fills K + σD + σ²M over the DOFs with mass; there SuperLU is
    a slow dense solver: measured at 2 404 DOFs (2.9 M entries) 0.94 s to factor and 6.4 ms
    per solve, against 0.21 s and 2.0 ms here (one BLAS thread)."""

    def __init__(self, A, where):
        a = A.toarray() if sp.issparse(A) else A
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sla.LinAlgWarning)
            self._lu = sla.lu_factor(a, overwrite_a=True, check_finite=False)
        u = np.diagonal(self._lu[0])
        if not (np.all(np.isfinite(u)) and np.all(u != 0)):
            raise SingularMatrixError(f"{where}: singular matrix (dense LU: a zero pivot)")

    def solve(self, b, trans="N"):
        """A⁻¹ b (``trans`` "T": A⁻ᵀ b, "H": A⁻ᴴ b); b (n,) or (n, m)."""
        b = np.asarray(b)
        if np.iscomplexobj(b) and not np.iscomplexobj(self._lu[0]):
            # real factor: real and imaginary parts apart (no complex copy of the factor)
            return self.solve(b.real, trans) + 1j * self.solve(b.imag, trans)
        return sla.lu_solve(self._lu, b, trans={"N": 0, "T": 1, "H": 2}[trans],
                            check_finite=False)


def splu_factor(A, where: str):
    try:
        return spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.1,
                         options={"SymmetricMode": True})
    except RuntimeError as exc:
        raise SingularMatrixError(f"{where}: {exc}") from None


class SingularMatrixError(RuntimeError):
    pass


BAND_MAX = 64  # LAPACK band LU when kl + ku ≤ this (and the band is < 1/4 of the matrix)


class BandLU:
    """LU factorisation with partial pivoting of a banded matrix (LAPACK ?gbtrf/?gbtrs),
    the interface of SuperLU's ``solve`` (vector or matrix right-hand sides, ``trans``).
    Rotor models numbered node by node are banded (kl = ku = 7 for 4 DOFs per node). Used by
    the Campbell solver only (``EigenSolver(band=True)``): measured at 2 004 DOFs the factor is
    ~0.9 ms instead of SuperLU's ~2.2 ms and a solve ~0.15 ms instead of ~0.22 ms. Not used by
    :func:`modal`: the clustered 10k-DOF line shaft (~1 000 solves per call) measured 6.4 s
    with it against 4.1 s with SuperLU (one run, loaded machine), so modal keeps SuperLU."""

    def __init__(self, pat, data, where):
        from scipy.linalg import lapack
        kl, ku, brow, bcol = pat.band
        cplx = np.iscomplexobj(data)
        ab = np.zeros((2 * kl + ku + 1, pat.n), complex if cplx else float, order="F")
        ab[brow, bcol] = data
        trf = lapack.zgbtrf if cplx else lapack.dgbtrf
        self._trs = lapack.zgbtrs if cplx else lapack.dgbtrs
        lu, ipiv, info = trf(ab, kl, ku, overwrite_ab=1)
        if info != 0 or not np.all(np.isfinite(lu[kl + ku])):
            raise SingularMatrixError(f"{where}: singular matrix (band LU, info {info})")
        self._lu, self._ipiv, self._kl, self._ku, self._cplx = lu, ipiv, kl, ku, cplx

    def solve(self, b, trans="N"):
        b = np.asarray(b)
        if np.iscomplexobj(b) and not self._cplx:
            return self.solve(b.real, trans) + 1j * self.solve(b.imag, trans)
        t = {"N": 0, "T": 1, "H": 2}[trans]
        if not self._cplx and t == 2:
            t = 1
        x, info = self._trs(self._lu, self._kl, self._ku, b.reshape(len(b), -1), self._ipiv,
                            trans=t)
        return x.reshape(b.shape)


def factor(pat, data, where: str):
    """LU of the matrix with ``data`` on pattern ``pat``: band LU if the pattern is
    narrowly banded, else SuperLU (:func:`splu_factor`; solvers/hbm.py relies on the SuperLU
    object)."""
    kl, ku = pat.band[:2]
    if kl + ku <= BAND_MAX and 4 * (2 * kl + ku + 1) <= pat.n:
        return BandLU(pat, data, where)
    return splu_factor(pat.csc(data), where)


def factor_general(pat, data, where: str, band: bool = False):
    """LU of the matrix with ``data`` on pattern ``pat`` for the linear analyses: dense
    LAPACK (:class:`DenseLU`, built straight from the pattern) if the pattern is mostly
    full, else :func:`factor` (``band``) or SuperLU."""
    if pat.mostly_full:
        return DenseLU(pat.dense(data), where)
    return factor(pat, data, where) if band else splu_factor(pat.csc(data), where)


# ============================================================================ eigen-solvers

@dataclass
class EigenPairs:
    """Raw finite eigenpairs: λ (m,), right displacement vectors Q (n, m), left vectors U of
    the quadratic problem (u^H (λ²M + λD + K) = 0) or None; ω_ref for the rigid-body test."""

    lam: np.ndarray
    Q: np.ndarray
    U: np.ndarray | None
    omega_ref: float
    method: str
    sigma: float | complex | None = None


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


def krylov_schur(apply, N, k, dtype, v0, tol, where="", rng=None, maxit=300, m=None):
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
    """
    rng = np.random.default_rng(0) if rng is None else rng
    real = np.dtype(dtype).kind == "f"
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
        for j in range(p, stop):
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
        converged = not np.any(res[want] > tol * np.abs(tw) + floor) or mm >= N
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
            if mm >= N or n_verify >= 4:
                return tw, Vt[:mm].T @ Y[:, want]
            # verify: lock the wanted Schur vectors, then a short run from a random vector
            # orthogonal to them; a missed copy of a wanted eigenvalue dominates there
            r = reorder(Hm, np.abs(tw).min() * (1 - 1e-10))
            if r is None or r[2] >= m - 2:
                return tw, Vt[:mm].T @ Y[:, want]
            saved = (tw, Vt[:mm].T @ Y[:, want])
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


# ============================================================================ checks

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
    MQ, DQ, KQ = M @ Q, D @ Q, K @ Q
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


# ============================================================================ undamped modes

def massless_dofs(M) -> np.ndarray:
    """Indices of the DOFs whose row of M is identically zero."""
    M = sp.csr_matrix(M)
    rowsum = np.asarray(abs(M).sum(axis=1)).ravel()
    return np.flatnonzero(rowsum == 0)


def as_dense(A) -> np.ndarray:
    """A sparse or dense matrix as a dense ndarray (no copy if it is one)."""
    return A.toarray() if sp.issparse(A) else np.asarray(A)


def symmetric_part(A):
    """(A + Aᵀ)/2."""
    return 0.5 * (A + A.T)


class LU:
    """One interface over a sparse (SuperLU) or dense LU factorisation."""

    def __init__(self, A, where: str = ""):
        self.sparse = sp.issparse(A)
        try:
            if self.sparse:
                A = sp.csc_matrix(A)
                A = sp.csc_matrix((np.ascontiguousarray(A.data), A.indices.copy(),
                                   A.indptr.copy()), shape=A.shape)
                self._lu = spla.splu(A)
            else:
                A = np.asarray(A)
                self._lu = sla.lu_factor(A, check_finite=False)
                d = np.abs(np.diag(self._lu[0]))
                if d.size and (not np.all(np.isfinite(d)) or d.min() <= 1e-14 * d.max()):
                    raise RuntimeError("singular matrix")
        except RuntimeError as exc:
            raise np.linalg.LinAlgError(f"{where}: {exc}") from None

    def solve(self, b):
        if self.sparse:
            b = np.asarray(b)
            if b.dtype.kind == "c" and self._lu.U.dtype.kind != "c":
                return self._lu.solve(np.ascontiguousarray(b.real)) + \
                    1j * self._lu.solve(np.ascontiguousarray(b.imag))
            return self._lu.solve(b)
        return sla.lu_solve(self._lu, b, check_finite=False)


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
