"""Compiled kernels (numba) of the small condensed harmonic balance's per-speed linear data
(:class:`~windmill_fe.solvers.hbm_small.SmallDenseLinear`, issue 17 item 3): where NumPy's
batched products on (n_h, 1…24, 1…24) blocks cost ~1 µs a call for a few dozen flops, the two
kernels below do the same arithmetic in one call each.

* :func:`speed_data`: Z = Z0 + ΩZ1 + Ω²Z2 and F = F0 + Ω²F2 of every harmonic ([master, slave]
  order, and F in model order), the exact condensation (seed 3.14–3.17)
  X = Z_ss⁻¹ [Z_sm | F_s | I] by Gaussian elimination with partial pivoting (what LAPACK's
  getrf/getrs do on these sizes), Ẑ = Z_mm − Z_ms X_sm, F̂ = F_m − Z_ms y_F, P = Z_ms Z_ss⁻¹,
  and the real operator L of Ẑ and the real force of F̂ by the signed gathers located at
  set-up (``L_take``/``L_take_sign``, ``F_from``/``F_sign``).
* :func:`dR_dspeed`: ∂_Ω of the condensed linear residual in real blocks, r'_m − P r'_s with
  r' = (Z1 + 2ΩZ2) X − 2ΩF2 on the expanded solution X = [X_m; y_F − X_sm X_m].

The same numbers as the NumPy path to round-off (tests/test_hbm_small.py). Used when
:func:`windmill_fe.system.linalg.compiled.use_compiled` says so (by default: in a process that
has imported numba already, whose start-up the kernels' cache load would otherwise add to).
"""
from __future__ import annotations

import numpy as np

from windmill_fe.element.kernels import jitted

__all__ = ["speed_data", "dR_dspeed", "layout"]


def layout(nh: int, n: int, nm: int) -> list:
    """[(name, shape)] of :func:`speed_data`'s complex output buffer, in order."""
    ns = n - nm
    return [("Z", (nh, n, n)), ("Fc", (nh, n)), ("X", (nh, ns, nm + 1 + ns)),
            ("Zhat", (nh, nm, nm)), ("Fhat", (nh, nm)), ("P", (nh, nm, ns))]


@jitted
def speed_data(kc, kf, speed, nm, index, sign, n_L, cbuf, rbuf):
    """One speed's data written into ``cbuf`` (complex, :func:`layout`: Z, Fc, X, Ẑ, F̂, P) and
    ``rbuf`` (real: L (n_L,) then the real F̂) from the coefficients kc = [Z0, Z1, Z2]
    (3, n_h, n, n) and kf = [F0, F2 in [master, slave] order, F0, F2 in model order]
    (4, n_h, n), the gathers ``index``/``sign`` (L's then F's). Returns 0, or 1 for an exactly
    singular Z_ss, 2 for a non-finite solve (the caller raises). (Outputs in the caller's
    buffers: numba boxes each returned array at ~1 µs.)"""
    nh, n = kc.shape[1], kc.shape[2]
    ns = n - nm
    nc = nm + 1 + ns
    s2 = speed * speed
    o = 0
    Z = cbuf[o:o + nh * n * n].reshape((nh, n, n))
    o += nh * n * n
    Fc = cbuf[o:o + nh * n].reshape((nh, n))
    o += nh * n
    X = cbuf[o:o + nh * ns * nc].reshape((nh, ns, nc))
    o += nh * ns * nc
    Zhat = cbuf[o:o + nh * nm * nm].reshape((nh, nm, nm))
    o += nh * nm * nm
    Fhat = cbuf[o:o + nh * nm].reshape((nh, nm))
    o += nh * nm
    P = cbuf[o:o + nh * nm * ns].reshape((nh, nm, ns))
    Fp = np.empty((nh, n), np.complex128)
    for k in range(nh):
        for i in range(n):
            for j in range(n):
                Z[k, i, j] = kc[0, k, i, j] + speed * kc[1, k, i, j] + s2 * kc[2, k, i, j]
            Fp[k, i] = kf[0, k, i] + s2 * kf[1, k, i]
            Fc[k, i] = kf[2, k, i] + s2 * kf[3, k, i]
    X[...] = 0.0
    A = np.empty((ns, ns), np.complex128)
    for k in range(nh):
        for a in range(ns):
            for b in range(ns):
                A[a, b] = Z[k, nm + a, nm + b]
            for j in range(nm):
                X[k, a, j] = Z[k, nm + a, j]
            X[k, a, nm] = Fp[k, nm + a]
            X[k, a, nm + 1 + a] = 1.0
        # LU with partial pivoting, applied to the right-hand sides as it goes
        for c in range(ns):
            piv, big = c, abs(A[c, c])
            for r in range(c + 1, ns):
                if abs(A[r, c]) > big:
                    piv, big = r, abs(A[r, c])
            if big == 0.0:
                return 1
            if piv != c:
                for b in range(ns):
                    A[c, b], A[piv, b] = A[piv, b], A[c, b]
                for b in range(nc):
                    X[k, c, b], X[k, piv, b] = X[k, piv, b], X[k, c, b]
            for r in range(c + 1, ns):
                f = A[r, c] / A[c, c]
                if f != 0:
                    for b in range(c + 1, ns):
                        A[r, b] -= f * A[c, b]
                    for b in range(nc):
                        X[k, r, b] -= f * X[k, c, b]
        for c in range(ns - 1, -1, -1):
            for b in range(nc):
                acc = X[k, c, b]
                for r in range(c + 1, ns):
                    acc -= A[c, r] * X[k, r, b]
                X[k, c, b] = acc / A[c, c]
        for i in range(nm):
            for j in range(nc):
                acc = 0j
                for a in range(ns):
                    acc += Z[k, i, nm + a] * X[k, a, j]
                if j < nm:
                    Zhat[k, i, j] = Z[k, i, j] - acc
                elif j == nm:
                    Fhat[k, i] = Fp[k, i] - acc
                else:
                    P[k, i, j - nm - 1] = acc
    for v in X.ravel():
        if not (np.isfinite(v.real) and np.isfinite(v.imag)):
            return 2
    zf = Zhat.ravel()
    n_re = 2 * zf.size
    for i in range(n_L):              # L: the signed gather from [Re/Im view of Ẑ, 0]
        j = index[i]
        if j < n_re:
            rbuf[i] = (zf[j // 2].real if j % 2 == 0 else zf[j // 2].imag) * sign[i]
        else:
            rbuf[i] = 0.0
    ff = Fhat.ravel()
    for i in range(n_L, index.size):  # the real force: the signed gather from F̂'s view
        j = index[i]
        rbuf[i] = (ff[j // 2].real if j % 2 == 0 else ff[j // 2].imag) * sign[i]
    return 0


@jitted
def dR_dspeed(Y, Xsm, yF, P, Z1, Z2, F2p, speed, F_from, F_sign):
    """∂_Ω of the condensed linear residual, real blocks flattened (n_b n_m,), from the real
    master blocks Y (n_b n_m,) (see the module doc)."""
    nh, n = Z1.shape[0], Z1.shape[1]
    nm = P.shape[1]
    ns = n - nm
    Xf = np.zeros(2 * nh * nm)
    for i in range(F_from.size):
        Xf[F_from[i]] = Y[i] * F_sign[i]
    X = np.empty(n, np.complex128)
    r = np.empty(n, np.complex128)
    out = np.empty(2 * nh * nm)
    s2 = 2.0 * speed
    for k in range(nh):
        for j in range(nm):
            X[j] = Xf[2 * (k * nm + j)] + 1j * Xf[2 * (k * nm + j) + 1]
        for a in range(ns):
            acc = yF[k, a]
            for j in range(nm):
                acc -= Xsm[k, a, j] * X[j]
            X[nm + a] = acc
        for i in range(n):
            acc = -s2 * F2p[k, i]
            for j in range(n):
                acc += (Z1[k, i, j] + s2 * Z2[k, i, j]) * X[j]
            r[i] = acc
        for i in range(nm):
            acc = r[i]
            for a in range(ns):
                acc -= P[k, i, a] * r[nm + a]
            out[2 * (k * nm + i)] = acc.real
            out[2 * (k * nm + i) + 1] = acc.imag
    res = np.empty(F_from.size)
    for i in range(F_from.size):
        res[i] = out[F_from[i]] * F_sign[i]
    return res
