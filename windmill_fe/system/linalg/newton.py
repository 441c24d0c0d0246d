"""Refinement of predicted eigenpairs of the quadratic eigenproblem
P(λ) x = (λ²M + λD + K) x = 0 on a banded pattern (:func:`qep_refine`): the warm path of the
Campbell diagram, where the previous speeds predict every wanted pair to a few digits.

Residual inverse iteration (Neumaier 1985) with the one-sided Rayleigh functional, per pair j,
σ_j its prediction (ONE complex band LU of P(σ_j), partial pivoting as LAPACK ?gbtf2):

    λ ← the root nearest λ of xᴴ P(λ) x = 0,   x ← x − P(σ_j)⁻¹ P(λ) x,   x ← x/‖x‖,

linearly convergent at a rate ~ |λ_j − σ_j| / (distance of σ_j to the other eigenvalues),
i.e. a few steps from a good prediction. It stops when λ changes by ≤ ``tol`` relative from
one step to the next, 10× less than the step before (measured on the 204-DOF rotor from linearly extrapolated predictions,
5 rad/s steps: 2e-5 → 7e-8 → 1e-11 → 1e-12, then round-off ~1e-12; the correction
‖P(σ)⁻¹P(λ)x‖ is no measure there: its round-off grows like 1/|λ − σ| as the prediction
improves). A numba kernel (:func:`~windmill_fe.system.linalg.use_compiled`),
one call for all pairs: in Python the ~10 LAPACK/NumPy calls per pair and step cost more than
the Krylov–Schur solve they would replace (measured on the 204-DOF rotor: 2.1 ms a speed
against 1.6 ms). The caller checks what comes out (residuals, distinct eigenvalues, the
inertia count of the window) and falls back otherwise.
"""
from __future__ import annotations

import numpy as np

from windmill_fe.element.kernels import jitted
from windmill_fe.system.linalg.compiled import band_lu_solve_upper, use_compiled

REFINE_TOL = 1e-10  # stop when λ changes by at most this, relative, in a step that
                    # contracted ≥ 10× (see _band_rii): λ is then within ~1e-11 of its limit
                    # (round-off ~1e-12), far below the 1e-9 the Campbell is judged by
REFINE_MAXIT = 12  # steps per pair at most; a prediction needing more is outside its basin


@jitted.inline
def _normalise(x):
    """x ← x/‖x‖₂ in place (complex), the sum in index order (as np.sum in numba) without
    the temporary arrays of x.real ** 2 + x.imag ** 2."""
    acc = 0.0
    for i in range(x.size):
        acc += x[i].real ** 2 + x[i].imag ** 2
    x /= np.sqrt(acc)


@jitted
def _band_rii(ab_rows, ab_cols, dm, dd, dk, kl, ku, mcgk_data, mcgk_ind, mcgk_ptr, speed,
              lam, X, tol, maxit, corr, steps, res1, x1):
    """Residual inverse iteration of every pair (module doc), in place on ``lam`` (m,) and
    the rows of ``X`` (m, n), pair p to the tolerance ``tol[p]``; ``corr`` / ``steps``: the
    last relative change of λ (inf: singular factor) and steps of each pair; ``res1`` /
    ``x1``: ‖P(λ)x‖₁ and ‖x‖₁ of the returned pair (the numerator and vector norm of its
    backward error, from the products its last step computed anyway). [M; C; G; K] stacked
    CSR (4n × n), D = C + ΩG."""
    m, n = X.shape
    kv = kl + ku
    ldab = 2 * kl + ku + 1
    ab = np.empty((ldab, n), np.complex128)
    ipiv = np.empty(n, np.int64)
    lcol = np.empty(kl + 1, np.complex128)
    y = np.empty((4, n), np.complex128)
    r = np.empty(n, np.complex128)
    xr = np.empty(n)
    xi = np.empty(n)
    for p in range(m):
        s = lam[p]
        # P(σ) on the band, factorised in place (?gbtf2, 0-based: A[i, j] = ab[kv + i - j, j])
        ab[:, :] = 0.0
        for t in range(ab_rows.size):
            ab[ab_rows[t], ab_cols[t]] = dk[t] + s * dd[t] + s * s * dm[t]
        ju = 0
        kuu = ku  # the superdiagonals of U: ku, more where row interchanges filled in
        singular = False
        for j in range(n):
            km = min(kl, n - 1 - j)
            jp, big = 0, -1.0
            for i in range(km + 1):
                v = ab[kv + i, j]
                a = abs(v.real) + abs(v.imag)  # LAPACK's izamax measure (no hypot)
                if a > big:
                    jp, big = i, a
            ipiv[j] = j + jp
            if big == 0.0:
                singular = True
                break
            ju = max(ju, min(j + ku + jp, n - 1))
            kuu = max(kuu, ju - j)
            if jp != 0:
                for c in range(j, ju + 1):
                    tmp = ab[kv + jp + j - c, c]
                    ab[kv + jp + j - c, c] = ab[kv + j - c, c]
                    ab[kv + j - c, c] = tmp
            inv = 1.0 / ab[kv, j]
            for i in range(1, km + 1):
                ab[kv + i, j] *= inv
                lcol[i] = ab[kv + i, j]  # the multipliers, contiguous for the update
            for c in range(j + 1, ju + 1):
                t_ = ab[kv + j - c, c]
                if t_ != 0.0:
                    for i in range(1, km + 1):
                        ab[kv + j + i - c, c] -= lcol[i] * t_
        if singular:
            corr[p] = np.inf
            steps[p] = 0
            res1[p] = np.inf
            x1[p] = 0.0
            continue
        x = X[p]
        _normalise(x)
        for it in range(maxit + 1):
            # M x, C x, G x, K x (real matrices: real and imaginary parts apart)
            for i in range(n):
                xr[i] = x[i].real
                xi[i] = x[i].imag
            for b in range(4):
                for i in range(n):
                    ar, ai = 0.0, 0.0
                    row = b * n + i
                    for t in range(mcgk_ptr[row], mcgk_ptr[row + 1]):
                        v = mcgk_data[t]
                        k = mcgk_ind[t]
                        ar += v * xr[k]
                        ai += v * xi[k]
                    y[b, i] = complex(ar, ai)
            qa, qb, qc = 0.0 + 0.0j, 0.0 + 0.0j, 0.0 + 0.0j
            for i in range(n):
                xc = np.conj(x[i])
                qa += xc * y[0, i]
                qb += xc * (y[1, i] + speed * y[2, i])
                qc += xc * y[3, i]
            disc = np.sqrt(qb * qb - 4.0 * qa * qc)
            r1 = (-qb + disc) / (2.0 * qa)
            r2 = (-qb - disc) / (2.0 * qa)
            lp = lam[p]
            lp = r1 if abs(r1 - lp) <= abs(r2 - lp) else r2
            if it > 0:
                last = corr[p]
                corr[p] = abs(lp - lam[p]) / abs(lp)
            lam[p] = lp
            steps[p] = it
            # converged: a change ≤ tol that contracted ≥ 10× on the step before (linear
            # convergence: what is left is ≤ change · ρ/(1 − ρ) ≤ tol/9)
            if it == maxit or (it > 1 and corr[p] <= tol[p]
                               and corr[p] <= 0.1 * last):
                # ‖P(λ)x‖₁, ‖x‖₁ of the returned pair (|z| as sqrt(re² + im²): no hypot)
                sr, sx = 0.0, 0.0
                for i in range(n):
                    ri = lp * lp * y[0, i] + lp * (y[1, i] + speed * y[2, i]) + y[3, i]
                    sr += np.sqrt(ri.real * ri.real + ri.imag * ri.imag)
                    sx += np.sqrt(x[i].real * x[i].real + x[i].imag * x[i].imag)
                res1[p], x1[p] = sr, sx
                break
            for i in range(n):
                r[i] = lp * lp * y[0, i] + lp * (y[1, i] + speed * y[2, i]) + y[3, i]
            band_lu_solve_upper(ab, ipiv, kl, ku, kuu, r)  # r ← P(σ)⁻¹ r
            for i in range(n):
                x[i] -= r[i]
            _normalise(x)


def qep_refine(pat, data, mcgk, speed, lam, X, tol=REFINE_TOL,
               maxit: int = REFINE_MAXIT, residuals: bool = False):
    """(λ, X, relative corrections, steps) of the pairs refined from the predictions
    (``lam`` (m,), ``X`` (n, m)) by residual inverse iteration (module doc); None when the
    compiled kernel is not available (:func:`use_compiled` false: the caller keeps its
    Krylov–Schur path). ``tol``: the stopping tolerance (see :data:`REFINE_TOL`), one for all
    pairs or one per pair (m,). ``pat``: the banded union pattern, ``data`` = (M, D, K data on
    it) at ``speed``, ``mcgk``: [M; C; G; K] stacked (4n × n CSR, speed-independent).
    ``residuals``: also (‖P(λ_j)x_j‖₁, ‖x_j‖₁) of each returned pair from the kernel's last
    step (the numerator and vector norm of :func:`~windmill_fe.system.linalg.backward_errors`)."""
    if not use_compiled():
        return None
    dm, dd, dk = data
    kl, ku, brow, bcol = pat.band
    lam = np.array(lam, dtype=np.complex128)
    Xt = np.array(np.asarray(X).T, dtype=np.complex128, order="C")
    tols = np.broadcast_to(np.asarray(tol, float), lam.shape).copy()
    corr = np.full(lam.size, np.inf)
    steps = np.zeros(lam.size, np.int64)
    res1, x1 = np.empty(lam.size), np.empty(lam.size)
    _band_rii.dispatcher(np.asarray(brow, np.int64), np.asarray(bcol, np.int64),
                         np.asarray(dm, float), np.asarray(dd, float), np.asarray(dk, float),
                         int(kl), int(ku), np.asarray(mcgk.data, float),
                         np.asarray(mcgk.indices, np.int64), np.asarray(mcgk.indptr, np.int64),
                         float(speed), lam, Xt, tols, int(maxit), corr, steps, res1, x1)
    if residuals:
        return lam, Xt.T, corr, steps, res1, x1
    return lam, Xt.T, corr, steps
