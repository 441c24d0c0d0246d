"""LU factorisations: the union sparsity pattern of M, C, G, K with aligned values
(:class:`Pattern`, :class:`SpeedMatrices`), SuperLU, LAPACK band and dense LU with located
failures (:func:`factor`, :func:`factor_general`), and the plain sparse-or-dense :class:`LU` of
the reductions and time integrators."""
from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla


PATTERN_KEYS_MAX_NNZ = 20000  # Pattern: the union by sorted NumPy keys up to this many entries in
                             # all (measured: 0.18 ms against 0.38 ms by sparse sums at 8.8 k
                             # entries, 0.87 ms against 0.54 ms at 45 k; 204-DOF rotor
                             # 0.12 ms against 0.54 ms), by SciPy sparse sums above (linear)


class Pattern:
    """Union sparsity pattern (CSC) of several n × n matrices with their values aligned to it,
    so that any linear combination is one vector operation plus a CSC constructor.

    The union holds every stored entry (explicit zeros included) and the diagonal (always
    kept, for shifts and regularisation). Small patterns (≤ :data:`PATTERN_KEYS_MAX_NNZ`
    entries in all; the per-call cost of SciPy's constructors dominates there) are merged by
    NumPy on the column-major keys j·n + i (CSR or CSC input read as it is): the union is
    the sorted keys without repeats, each entry's position a binary search. Larger ones with
    SciPy's sparse kernels, linear in the number of stored entries: the union is the
    structure of Σ_i S_i + I (S_i = A_i's structure with ones), and A_i's entries are placed
    by the elementwise product of S_i with the union numbered 1…nnz, which lists the union
    position of every entry of A_i in A_i's canonical order. (Measured: at 2 404 DOFs with a
    dense modal damping matrix, 2.9 M entries, np.unique on coordinate keys took 6.5 s.)"""

    def __init__(self, mats: dict, n: int):
        self.n = n
        canon = {}
        for name, A in mats.items():
            if not (sp.issparse(A) and A.format in ("csr", "csc") and A.has_canonical_format):
                A = sp.csc_matrix(A)
                if not A.has_canonical_format:
                    A = A.copy()  # sum_duplicates works in place: not on the caller's arrays
                    A.sum_duplicates()
            canon[name] = A
        if sum(A.nnz for A in canon.values()) <= PATTERN_KEYS_MAX_NNZ:
            self._merge_keys(canon, n)
        else:
            self._merge_sparse({k: sp.csc_matrix(A) for k, A in canon.items()}, n)

    def _merge_keys(self, canon, n):
        runs = [np.arange(n, dtype=np.int64) * (n + 1)]  # the diagonal
        for A in canon.values():
            major = np.repeat(np.arange(n, dtype=np.int64), np.diff(A.indptr))
            minor = A.indices.astype(np.int64)
            runs.append(major * n + minor if A.format == "csc" else minor * n + major)
        keys = np.sort(np.concatenate(runs))
        keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])]
        cols = keys // n
        self.indices = (keys - cols * n).astype(np.int32)
        self.indptr = np.searchsorted(cols, np.arange(n + 1)).astype(np.int32)
        self.data = {}
        for (name, A), run in zip(canon.items(), runs[1:]):
            d = np.zeros(keys.size, dtype=A.dtype if A.nnz else float)
            if A.nnz:
                pos = np.searchsorted(keys, run)
                if not np.array_equal(keys[pos], run):  # cannot happen: A ⊆ union
                    raise AssertionError("sparsity pattern merge lost entries")
                d[pos] = A.data
            self.data[name] = d

    def _merge_sparse(self, canon, n):
        ones = [sp.csc_matrix((np.ones(A.nnz), A.indices, A.indptr), shape=(n, n))
                for A in canon.values()]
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
    def lower_band(self):
        """(mask of the stored entries with row ≥ column, their i − j, their column, the
        lower bandwidth): where the lower triangle goes in a band array L[i − j, j]."""
        if not hasattr(self, "_lower_band"):
            rows, cols = self.rows_cols
            low = rows >= cols
            self._lower_band = (low, rows[low] - cols[low], cols[low],
                                int((rows - cols).max(initial=0)))
        return self._lower_band

    @property
    def lower_index(self):
        """:attr:`lower_band` as int64 arrays for compiled kernels: (indices of the stored
        entries with row ≥ column, their i − j, their column)."""
        if not hasattr(self, "_lower_index"):
            low, br, bc, _ = self.lower_band
            self._lower_index = (np.flatnonzero(low).astype(np.int64), br.astype(np.int64),
                                 bc.astype(np.int64))
        return self._lower_index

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

    def diagonal(self, data) -> np.ndarray:
        """The diagonal of the matrix with ``data`` (every column stores its diagonal entry)."""
        if not hasattr(self, "_diag_pos"):
            rows, cols = self.rows_cols
            self._diag_pos = np.flatnonzero(rows == cols)  # one per column, in column order
        return data[self._diag_pos]

    def csr_stack(self, datas) -> sp.csr_matrix:
        """[A_1; A_2; …] (len(datas)·n × n CSR, canonical, int32 indices, without explicit
        zeros: what ``sp.vstack`` of the CSR forms then ``eliminate_zeros`` give) of the
        matrices with ``datas`` on the pattern: one SciPy constructor."""
        n = self.n
        if not hasattr(self, "_csr_order"):
            rows, cols = self.rows_cols
            o = np.argsort(rows, kind="stable")  # storage order is by column: by row, column
            self._csr_order = (o, rows[o], cols[o].astype(np.int32))
        o, r_o, c_o = self._csr_order
        vals, ind, counts = [], [], []
        for d in datas:
            do = d[o]
            nz = do != 0
            vals.append(do[nz])
            ind.append(c_o[nz])
            counts.append(np.bincount(r_o[nz], minlength=n))
        indptr = np.zeros(len(datas) * n + 1, np.int32)
        np.cumsum(np.concatenate(counts), out=indptr[1:])
        A = sp.csr_matrix((np.concatenate(vals), np.concatenate(ind), indptr),
                          shape=(len(datas) * n, n))
        A.has_sorted_indices = True
        A.has_canonical_format = True
        return A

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
        self._last = None  # (speed, parts) of the last speed (speed-independent systems)
        if not system.speed_dependent:
            M, C, K, G = system.matrices_at(0.0)
            self._fixed = Pattern({"M": M, "C": C, "K": K, "G": G}, self.n)

    def parts(self, speed: float):
        """(pattern, M data, D data, K data) at reference speed ``speed`` (shared arrays: not
        to be written to; a speed-independent system's of the last speed asked are kept)."""
        if self._fixed is not None:
            last = self._last
            if last is not None and last[0] == speed:
                return last[1]
            p = self._fixed
            out = (p, p.data["M"], p.data["C"] + speed * p.data["G"], p.data["K"])
            self._last = (speed, out)
            return out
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
    ~0.9 ms instead of SuperLU's ~2.2 ms and a solve ~0.15 ms instead of ~0.22 ms. Used by
    :func:`modal` only up to 2 000 DOFs (linear.eigensolver.MODAL_BAND_MAX_DOFS, where its
    compiled Arnoldi expansion wins): the clustered 10k-DOF line shaft (~1 000 solves per call)
    measured 6.4 s with it against 4.1 s with SuperLU (one run, loaded machine, before the
    compiled expansion), so larger modal solves keep SuperLU."""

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

    @property
    def is_complex(self) -> bool:
        return self._cplx

    @property
    def factors(self):
        """(LAPACK band LU array, 0-based pivots, kl, ku): what ?gbtrs takes."""
        return self._lu, self._ipiv, self._kl, self._ku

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
