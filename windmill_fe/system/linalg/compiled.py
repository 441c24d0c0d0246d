"""Compiled kernels (numba) of the linear analyses on banded matrices, where in Python the
bookkeeping (~12 NumPy calls on vectors of a few hundred entries a step) costs more than the
arithmetic: the Arnoldi expansion of the shift-invert operator of λ²M + λD + K on a band LU
(:func:`band_arnoldi_expander`, the inner loop of
:func:`~windmill_fe.system.linalg.krylov_schur` for Campbell diagrams of banded rotors) and the
inertia of a banded Hermitian matrix by LDLᴴ (:func:`band_negative_count`).

The operator (state z = [q; v/ω0], shift σ real, ω0 the state scaling; the same as
:meth:`windmill_fe.linear.EigenSolver._arnoldi` applies in Python):

    w_q = (K + σD + σ²M)⁻¹ ([D + σM, ω0 M] z),   S z = [−w_q; (q − σ w_q)/ω0],

with the band LU of LAPACK's ?gbtrf (:class:`~windmill_fe.system.linalg.BandLU`) and the n × 2n
CSR product; each new vector orthogonalised by classical Gram–Schmidt with one DGKS
re-orthogonalisation when cancellation occurred (the same rule as the Python loop). Compiled by
numba on first use (``cache=True``); without numba the caller keeps its Python loop.

When they are used (:data:`USE_COMPILED`): by default only in a process that has imported
numba already (the compiled time integrators, a peer code): importing numba and loading the
two cached kernels cost ~0.3 + 0.5 s (measured, loaded 2-core machine), more than they save
a one-off modal or Campbell of a small model (~1 ms a speed), so a fresh ``windmill modal`` /
``windmill campbell`` keeps its quick start. The results are the same either way (to
round-off: the same operations in the same order).
"""
from __future__ import annotations

import sys

import numpy as np

from windmill_fe.element.kernels import have_numba, jitted

USE_COMPILED = None  # None: when numba is already imported in the process; True: whenever
                     # numba is installed; False: never


def use_compiled() -> bool:
    """Whether the linear analyses use the compiled kernels now (see :data:`USE_COMPILED`)."""
    if USE_COMPILED is None:
        return "numba" in sys.modules and have_numba()
    return bool(USE_COMPILED) and have_numba()


@jitted.inline
def band_lu_solve(ab, ipiv, kl, ku, y):
    """y ← A⁻¹ y in place (real or complex) from the band LU of A in LAPACK's layout
    (?gbtrf: A[i, j] = ab[kl + ku + i − j, j] before factoring; ipiv 0-based as SciPy's
    wrapper returns it): ?gbtrs without transpose — L with the row interchanges, then the
    band U with kl + ku superdiagonals."""
    band_lu_solve_upper(ab, ipiv, kl, ku, kl + ku, y)


@jitted.inline
def band_lu_solve_upper(ab, ipiv, kl, ku, kuu, y):
    """:func:`band_lu_solve` when U is known to have only ``kuu`` ≤ kl + ku nonzero
    superdiagonals (fewer row interchanges than the worst case: the back-substitution skips
    the zeros, the same result — subtracting exact zeros changes nothing)."""
    n = ab.shape[1]
    kv = kl + ku
    for c in range(n - 1):
        lm = min(kl, n - c - 1)
        piv = ipiv[c]
        if piv != c:
            tmp = y[piv]
            y[piv] = y[c]
            y[c] = tmp
        yc = y[c]
        if yc != 0.0:
            for i in range(1, lm + 1):
                y[c + i] -= ab[kv + i, c] * yc
    for c in range(n - 1, -1, -1):
        if y[c] != 0.0:
            y[c] /= ab[kv, c]
            yc = y[c]
            for i in range(max(0, c - kuu), c):
                y[i] -= ab[kv + i - c, c] * yc


@jitted
def _band_arnoldi_expand(Vt, H, p, stop, ab, ipiv, kl, ku, md_data, md_indices, md_indptr,
                         sigma, w0):
    """Columns p … stop − 1 of the Arnoldi relation S V = V H (basis by rows in Vt, H upper
    Hessenberg), written in place. Returns −1, or the column j whose new vector vanished
    (an invariant subspace: H[:j+1, j] written, the caller supplies Vt[j+1])."""
    n = ab.shape[1]
    N = 2 * n
    y = np.empty(n)
    w = np.empty(N)
    for j in range(p, stop):
        z = Vt[j]
        # y = [D + σM, ω0 M] z (CSR, n × 2n)
        for r in range(n):
            acc = 0.0
            for t in range(md_indptr[r], md_indptr[r + 1]):
                acc += md_data[t] * z[md_indices[t]]
            y[r] = acc
        band_lu_solve(ab, ipiv, kl, ku, y)  # y ← (K + σD + σ²M)⁻¹ y
        inv_w0 = 1.0 / w0
        for i in range(n):
            w[i] = -y[i]
            w[n + i] = (z[i] - sigma * y[i]) * inv_w0
        B = Vt[:j + 1]
        n0 = np.sqrt(np.dot(w, w))
        h = np.dot(B, w)
        w -= np.dot(h, B)
        beta = np.sqrt(np.dot(w, w))
        if beta < 0.7071 * n0:  # DGKS: a second pass only when cancellation occurred
            h2 = np.dot(B, w)
            w -= np.dot(h2, B)
            h += h2
            beta = np.sqrt(np.dot(w, w))
        H[:j + 1, j] = h
        if beta <= 1e-13 * max(np.sqrt(np.dot(h, h)), 1e-300):
            H[j + 1, j] = 0.0
            return j
        H[j + 1, j] = beta
        Vt[j + 1] = w / beta
    return -1


def band_arnoldi_expander(lu, md, sigma: float, w0: float):
    """``expand(Vt, H, p, stop) → −1 or the breakdown column`` for
    :func:`~windmill_fe.system.linalg.krylov_schur` (real arithmetic), the operator given by the
    band factor ``lu`` (:class:`~windmill_fe.system.linalg.BandLU`, real) of K + σD + σ²M and
    the CSR matrix ``md`` = [D + σM, ω0 M]; None if the compiled path does not apply
    (:func:`use_compiled` false, a complex factor)."""
    if not use_compiled() or lu.is_complex:
        return None
    kernel = _band_arnoldi_expand.dispatcher
    ab, ipiv, kl, ku = lu.factors
    data = np.ascontiguousarray(md.data, dtype=float)
    indices = np.ascontiguousarray(md.indices, dtype=np.int64)
    indptr = np.ascontiguousarray(md.indptr, dtype=np.int64)
    ipiv = np.ascontiguousarray(ipiv, dtype=np.int64)
    ab = np.ascontiguousarray(ab)
    s, w = float(sigma), float(w0)

    def expand(Vt, H, p, stop):
        return int(kernel(Vt, H, int(p), int(stop), ab, ipiv, int(kl), int(ku), data, indices,
                          indptr, s, w))
    return expand


@jitted.inline
def _band_ldl_diagonal(L, b):
    """D of A = L D Lᴴ without pivoting for the Hermitian band matrix whose lower band is
    ``L`` (L[i − j, j] = A[i, j], 0 ≤ i − j ≤ b; overwritten by the factor L): returns D
    (real, n)."""
    n = L.shape[1]
    d = np.empty(n)
    for k in range(n):
        j0 = max(0, k - b)
        dk = L[0, k].real
        for j in range(j0, k):
            lkj = L[k - j, j]
            dk -= (lkj.real * lkj.real + lkj.imag * lkj.imag) * d[j]
        d[k] = dk
        if dk == 0.0 or not np.isfinite(dk):
            return d[:k + 1]
        for i in range(k + 1, min(n, k + b + 1)):
            acc = L[i - k, k]
            for j in range(max(0, i - b), k):
                acc -= L[i - j, j] * np.conj(L[k - j, j]) * d[j]
            L[i - k, k] = acc / dk
    return d


@jitted
def _band_shifted_negatives(ks, dm, ds, mu, low_idx, br, bc, b, n):
    """The number of negative pivots of L D Lᴴ (:func:`_band_ldl_diagonal`) of the Hermitian
    band matrix with lower-triangle entries ks − μ² dm + iμ ds at ``low_idx`` (band rows
    ``br`` = i − j, columns ``bc``), built here; −1 if undecided (a pivot |d| ≤ 1e-13 max|A_ii|
    or not finite, or the factorisation stopped)."""
    L = np.zeros((b + 1, n), np.complex128)
    mu2 = mu * mu
    for t in range(low_idx.size):
        k = low_idx[t]
        L[br[t], bc[t]] = complex(ks[k] - mu2 * dm[k], mu * ds[k])
    dmax = 0.0
    for j in range(n):
        dmax = max(dmax, abs(L[0, j].real))
    d = _band_ldl_diagonal(L, b)
    if d.size < n:
        return -1
    tiny = 1e-13 * max(dmax, 1e-300)
    count = 0
    for j in range(n):
        if not np.isfinite(d[j]) or abs(d[j]) <= tiny:
            return -1
        count += d[j] < 0
    return count


def band_negative_count(pat, data, shifted=None) -> int | None:
    """The number of negative eigenvalues of the Hermitian matrix with ``data`` on the banded
    pattern ``pat`` (:class:`~windmill_fe.system.linalg.Pattern`) by Sylvester's law of
    inertia on A = L D Lᴴ without pivoting (the diagonal pivots SuperLU takes in
    :func:`~windmill_fe.system.linalg.negative_count`, at ~1/10 of its cost on 204 DOFs).
    None if it does not apply (:func:`use_compiled` false) or is not decided (a pivot |d| ≤ 1e-13 max|A_ii|
    or not finite): the caller then uses :func:`~windmill_fe.system.linalg.negative_count`.
    ``shifted`` = (K_s, M, D_s data, μ): the matrix K_s − μ²M + iμD_s, built in the compiled
    kernel (the same entries and the same decision as ``data`` = that sum; no NumPy
    temporaries; ``data`` is then unused)."""
    if not use_compiled():
        return None
    n = pat.n
    low, br, bc, b = pat.lower_band
    if shifted is not None and not all(np.asarray(v).dtype == np.float64 for v in shifted[:3]):
        ks, dm, ds, mu = shifted  # complex parts: assembled here, the general kernel
        data, shifted = ks - (mu * mu) * dm + (1j * mu) * ds, None
    if shifted is not None:
        li, bri, bci = pat.lower_index
        ks, dm, ds, mu = shifted
        count = _band_shifted_negatives.dispatcher(ks, dm, ds, float(mu), li, bri, bci, b, n)
        return None if count < 0 else int(count)
    L = np.zeros((b + 1, n), complex)
    L[br, bc] = data[low]
    diag = np.abs(L[0].real)
    d = _band_ldl_diagonal.dispatcher(L, b)
    if len(d) < n or not np.all(np.isfinite(d)) or \
            np.abs(d).min() <= 1e-13 * max(diag.max(initial=0.0), 1e-300):
        return None
    return int(np.sum(d < 0))
