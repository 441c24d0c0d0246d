"""The per-speed linear data of a small condensed harmonic balance, dense and polynomial in Ω
(issue 17 item 3): the fast path of :meth:`windmill_fe.solvers.hbm.HarmonicBalance._linear` for
models with few DOFs (≤ SMALL_DENSE_MAX_DOFS, ≤ ``SMALL_SLAVES`` linear DOFs, constant matrices).

With D = C + ΩG and ω_k = (k/ν) Ω the dynamic stiffness of every retained harmonic is a
quadratic polynomial in the speed (seed 3.10–3.11)::

    Z_k(Ω) = K − ω_k² M + iω_k D = Z0_k + Ω Z1_k + Ω² Z2_k,
    Z0 = K,  Z1 = i (k/ν) C,  Z2 = −(k/ν)² M + i (k/ν) G          dZ/dΩ = Z1 + 2Ω Z2

(all harmonics and DOFs as one complex (n_h, n, n) array, rows and columns in [nonlinear,
linear] order), and the external force F_k(Ω) = F0_k + Ω² F2_k (unbalance ∝ Ω², f0 and the
fixed harmonic forces constant). Per speed the exact condensation (3.14–3.17) is then one
batched dense solve over all harmonics, Z_ss⁻¹ [Z_sm | F_s | I] (Z_ms Z_ss⁻¹ from its last
block), with no sparse matrix, partition or factorization object per speed; the real operator
of Ẑ is one signed gather located at set-up. The speed derivative of
the condensed residual, r'_m − Z_ms Z_ss⁻¹ r'_s with r' = (dZ/dΩ) X − dF/dΩ on the expanded
solution (the general path's formula), is two batched products. The same numbers as the
general path (:class:`~windmill_fe.system.condensation.Condensation`) to round-off
(tests/test_hbm_small.py: 1e-12 relative; the peer branches equal point for point to 1e-10,
measured 1e-14).
"""
from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp

from windmill_fe.errors import ConvergenceError
from windmill_fe.solvers.hbm_small_compiled import dR_dspeed as dR_dspeed_compiled
from windmill_fe.solvers.hbm_small_compiled import layout, speed_data
from windmill_fe.system.condensation import SMALL_SLAVES
from windmill_fe.system.linalg.compiled import use_compiled

__all__ = ["SMALL_DENSE_MAX_DOFS", "SmallDenseLinear", "small_dense_linear",
           "real_block_operator"]

#: the dense polynomial path is taken up to this many DOFs (Z of all harmonics held dense:
#: n_h n² complex values; FE models keep the banded condensation)
SMALL_DENSE_MAX_DOFS = 64


def real_block_operator(Zc, hi, bsin) -> np.ndarray:
    """Dense real block operator (n_b m, n_b m) from complex per-harmonic Ẑ (n_h, m, m):
    [[P, Q], [−Q, P]] on (a_k, b_k) with P = Re Ẑ_k, Q = Im Ẑ_k (k = 0: P); ``hi`` the
    harmonic of each real block, ``bsin`` whether it is a sine block (HarmonicBalance order:
    a cosine block k > 0 is followed by its sine block)."""
    m, nb = Zc.shape[1], hi.size
    Zb = Zc[hi]
    L = np.zeros((nb, m, nb, m))
    b = np.arange(nb)
    L[b, :, b, :] = Zb.real                                     # P on the diagonal
    c = np.flatnonzero(~bsin[:-1] & bsin[1:])                   # cos blocks followed by sin
    Q = Zb[c].imag
    L[c, :, c + 1, :] = Q
    L[c + 1, :, c, :] = -Q
    return L.reshape(nb * m, nb * m)


def _singular(hb, speed, exc) -> ConvergenceError:
    """The error of a singular Z_ss (``exc``: the solver's, None for a non-finite solve)."""
    if exc is None:
        return ConvergenceError("the slave-DOF dynamic stiffness Z_ss is singular (a "
                                "non-finite solve); use condensed=False",
                                f"speed {speed:.6g} rad/s")
    return ConvergenceError(
        f"the slave-DOF dynamic stiffness Z_ss is singular at a frequency among "
        f"{np.round(hb.frequencies(speed), 6).tolist()} rad/s ({exc}): the exact "
        f"condensation needs no undamped resonance of the structure with the master "
        f"DOFs held fixed; use condensed=False", f"speed {speed:.6g} rad/s")


def small_dense_linear(hb) -> "SmallDenseLinear | None":
    """The fast path for HarmonicBalance ``hb`` when it applies (condensed, constant matrices,
    at most SMALL_DENSE_MAX_DOFS DOFs and SMALL_SLAVES linear DOFs), else None."""
    if not hb.condensed or hb.n > SMALL_DENSE_MAX_DOFS or hb._slave.size > SMALL_SLAVES \
            or hb.system.speed_dependent:
        return None
    return SmallDenseLinear(hb)


class _SpeedData(dict):
    """One speed's linear data (the keys of the general path); the sparse M, D = C + ΩG, K, G
    only when asked for (Hill's linearization, the full-DOF consumers), and the condensation
    ``hc`` and ``dFc`` = dF/dΩ built on first access (``lazy``: their builders; a residual and
    Jacobian read neither)."""

    def __init__(self, hb, speed, lazy=None, **kw):
        super().__init__(**kw)
        self._hb, self._speed, self._lazy = hb, speed, lazy or {}

    def __missing__(self, key):
        if key in self._lazy:
            self[key] = value = self._lazy.pop(key)()
            return value
        if key not in ("M", "D", "K", "G"):
            raise KeyError(key)
        self.update(zip("MDKG", self._hb._matrices(self._speed)))
        return self[key]

    def __contains__(self, key):
        return dict.__contains__(self, key) or key in self._lazy


class SmallCondensation:
    """The one-speed condensation of :class:`SmallDenseLinear` with the interface of
    :class:`~windmill_fe.system.condensation.Condensation` that the HBM uses (``Z``,
    :meth:`recover`, :meth:`condense_rows`, :meth:`force`, ``slave_solution``, :meth:`Zms`)."""

    def __init__(self, m, s, Zhat, Xsm, yF, P, Zms, Zss, F):
        self.m, self.s, self.Z = m, s, Zhat
        self._Xsm, self._yF, self._P, self._Zms, self._Zss, self._F = Xsm, yF, P, Zms, Zss, F
        self.dense = self.small = True

    @property
    def slave_solution(self):
        """Z_ss⁻¹ Z_sm, (n_h, n_s, n_m)."""
        return self._Xsm

    def Zms(self):
        return self._Zms

    def condense_rows(self, r):
        """r_m − Z_ms Z_ss⁻¹ r_s for full complex rows r (n_h, n) → (n_h, n_m)."""
        out = np.array(r[:, self.m], complex)
        if self.s.size:
            out -= np.einsum("kms,ks->km", self._P, r[:, self.s])
        return out

    def force(self, F):
        """F̂ = F_m − Z_ms Z_ss⁻¹ F_s (3.16)."""
        return self.condense_rows(F)

    def recover(self, Xm, F=None):
        """All DOFs' amplitudes (n_h, n) from the masters', X_s = Z_ss⁻¹ (F_s − Z_sm X_m)."""
        X = np.zeros((Xm.shape[0], self.m.size + self.s.size), complex)
        X[:, self.m] = Xm
        if self.s.size:
            Xs = -(self._Xsm @ Xm[:, :, None])[:, :, 0]
            if F is self._F:
                Xs += self._yF
            elif F is not None:
                Xs += np.linalg.solve(self._Zss, F[:, self.s, None])[..., 0]
            X[:, self.s] = Xs
        return X


class SmallDenseLinear:
    """Z0, Z1, Z2 and F0, F2 of a small condensed HBM (module doc), built once from the
    formulation ``hb`` (only arrays are kept: copies and pickles of the formulation share or
    carry them); :meth:`data` gives one speed's linear data, :meth:`dR_dspeed` the linear part
    of the condensed residual's speed derivative."""

    def __init__(self, hb):
        M, C, K, G = (np.asarray(A.toarray() if sp.issparse(A) else A, float)
                      for A in hb.system.matrices_at(hb.speed))
        m, s = hb.nl_index, hb._slave
        self.m, self.s, self.nm = m, s, m.size
        p = np.concatenate([m, s])
        M, C, K, G = (A[np.ix_(p, p)] for A in (M, C, K, G))
        kn = (hb.harmonics / hb.nu)[:, None, None]
        self.Z0 = np.broadcast_to(K.astype(complex), (kn.shape[0],) + K.shape).copy()
        self.Z1 = 1j * kn * C[None]
        self.Z2 = -(kn ** 2) * M[None] + 1j * kn * G[None]
        self.perm = p
        F0, F2 = hb._external_parts()
        self.F0, self.F2 = (np.ascontiguousarray(F, complex) for F in (F0, F2))
        self.F2p = np.ascontiguousarray(F2[:, p], complex)
        self.eye_s = np.broadcast_to(np.eye(s.size, dtype=complex), (kn.shape[0], s.size, s.size))
        # the real operator of Ẑ (HarmonicBalance._real_operator) as one signed gather from
        # [Re Ẑ, Im Ẑ]: its entries located once by a probe whose entries are their own indices
        nh, nm = kn.shape[0], m.size
        code = np.arange(1.0, 2 * nh * nm * nm + 1).reshape(2, nh, nm, nm)
        probe = hb._real_operator(code[0] + 1j * code[1]).ravel()
        self.L_at = np.flatnonzero(probe)
        self.L_from = np.abs(probe[self.L_at]).astype(np.int64) - 1
        self.L_sign = np.sign(probe[self.L_at])
        self.L_size = probe.size
        # the same gather from the interleaved (re, im) float view of Ẑ (no concatenation):
        # entry j of [Re Ẑ.ravel(), Im Ẑ.ravel()] is entry 2j (re) or 2(j − n) + 1 (im) there
        n_re = nh * nm * nm
        self.L_from_view = np.where(self.L_from < n_re, 2 * self.L_from,
                                    2 * (self.L_from - n_re) + 1)
        self.L_n = int(round(np.sqrt(self.L_size)))
        # HarmonicBalance._to_real of the master-DOF force (n_h, nm): block b takes Re (cosine
        # block, + sign) or −Im (sine block) of harmonic hi[b], as a signed gather from the view
        hi, bsin = hb._block_harmonic, hb._bsin
        col = np.arange(nm)
        self.F_from = (2 * (hi[:, None] * nm + col[None, :]) + bsin[:, None]).ravel()
        self.F_sign = np.where(bsin, -1.0, 1.0).repeat(nm)
        # the same gather of L as one take from [view of Ẑ, 0] (zero entries take the 0)
        take = np.full(self.L_size, 2 * n_re)
        take[self.L_at] = self.L_from_view
        sign = np.zeros(self.L_size)
        sign[self.L_at] = self.L_sign
        self.L_take, self.L_take_sign = take, sign
        # Z, F (permuted) and F (model order) of one speed as one product [1, Ω, Ω²] · C, and
        # their Ω-derivatives as [0, 1, 2Ω] · C (coefficient rows Z0 | F0, Z1 | 0, Z2 | F2)
        n, F0p = p.size, F0[:, p]
        self.F0p = np.ascontiguousarray(F0p, complex)
        zero = np.zeros_like(F0)
        self.C = np.stack([np.concatenate([Z.reshape(nh, n * n), Fp, Fc], axis=1) for Z, Fp, Fc
                           in ((self.Z0, F0p, F0), (self.Z1, zero, zero),
                               (self.Z2, self.F2p, F2))]).reshape(3, -1)
        self.n_perm = n

    def data(self, hb, speed: float) -> dict:
        """The per-speed linear data of the general path (L, F, Fc, dFc, hc, Zhat, Fhat, dmat
        and, on demand, the sparse M, D, K, G) of formulation ``hb``, built densely."""
        nm, s = self.nm, self.s
        if use_compiled():
            return self._data_compiled(hb, float(speed))
        Z, Fp, Fc = self.polynomial(np.array([1.0, speed, speed * speed]))
        Zmm = Z[:, :nm, :nm]
        if s.size:
            Zms, Zsm, Zss = Z[:, :nm, nm:], Z[:, nm:, :nm], Z[:, nm:, nm:]
            try:   # Z_ss⁻¹ [Z_sm | F_s | I]: one batched solve over the harmonics
                rhs = np.concatenate([Zsm, Fp[:, nm:, None], self.eye_s], axis=2)
                if s.size == 1:   # one slave DOF: the 1 × 1 solves are divisions
                    if not Zss.all():
                        raise np.linalg.LinAlgError("Singular matrix")
                    X = rhs / Zss
                else:
                    X = np.linalg.solve(Zss, rhs)
            except np.linalg.LinAlgError as exc:
                raise _singular(hb, speed, exc) from exc
            if not np.isfinite(X).all():
                raise _singular(hb, speed, None)
            Xsm, yF = X[:, :, :nm], X[:, :, nm]
            W = Zms @ X                      # [Z_ms Z_ss⁻¹ Z_sm | Z_ms Z_ss⁻¹ F_s | Z_ms Z_ss⁻¹]
            P = W[:, :, nm + 1:]                                       # Z_ms Z_ss⁻¹
            Zhat = Zmm - W[:, :, :nm]
            Fhat = Fp[:, :nm] - W[:, :, nm]
        else:
            nh = Z.shape[0]
            Zms = P = np.zeros((nh, nm, 0), complex)
            Xsm, Zss, yF = np.zeros((nh, 0, nm), complex), None, np.zeros((nh, 0), complex)
            Zhat, Fhat = np.array(Zmm), np.array(Fp[:, :nm])
        return self._speed_data(hb, speed, Z, Fc, Zhat, Fhat, Xsm, yF, P, Zms, Zss,
                                self.real_operator(Zhat), self.real_force(Fhat))

    def _speed_data(self, hb, speed, Z, Fc, Zhat, Fhat, Xsm, yF, P, Zms, Zss, L, F):
        lazy = {"hc": lambda: SmallCondensation(self.m, self.s, Zhat, Xsm, yF, P, Zms, Zss, Fc),
                "dFc": lambda: (2.0 * speed) * self.F2}
        return _SpeedData(hb, speed, lazy, dmat=None, Fc=Fc, Zhat=Zhat, Fhat=Fhat, L=L, F=F,
                          small=(Z, Xsm, yF, P))

    def _data_compiled(self, hb, speed: float) -> dict:
        """:meth:`data` by the compiled kernel (:func:`.hbm_small_compiled.speed_data`)."""
        nm, k = self.nm, self._kernel
        cbuf, rbuf = np.empty(k["n_complex"], complex), np.empty(k["index"].size)
        status = speed_data.dispatcher(k["kc"], k["kf"], speed, nm, k["index"], k["sign"],
                                       self.L_size, cbuf, rbuf)
        if status:
            raise _singular(hb, speed, np.linalg.LinAlgError("Singular matrix") if status == 1
                            else None)
        Z, Fc, X, Zhat, Fhat, P = (cbuf[a:b].reshape(shape) for a, b, shape in k["views"])
        Zss = Z[:, nm:, nm:] if self.s.size else None
        return self._speed_data(hb, speed, Z, Fc, Zhat, Fhat, X[:, :, :nm], X[:, :, nm], P,
                                Z[:, :nm, nm:], Zss, rbuf[:self.L_size].reshape(
                                    self.L_n, self.L_n), rbuf[self.L_size:])

    @functools.cached_property
    def _kernel(self) -> dict:
        """The compiled kernel's packed coefficients, gathers and output layout."""
        nh, n = self.Z0.shape[0], self.n_perm
        views, o = [], 0
        for _, shape in layout(nh, n, self.nm):
            size = int(np.prod(shape))
            views.append((o, o + size, shape))
            o += size
        return dict(kc=np.ascontiguousarray(np.stack([self.Z0, self.Z1, self.Z2]), complex),
                    kf=np.ascontiguousarray(np.stack([self.F0p, self.F2p, self.F0, self.F2]),
                                            complex),
                    index=np.concatenate([self.L_take, self.F_from]).astype(np.int64),
                    sign=np.concatenate([self.L_take_sign, self.F_sign]).astype(float),
                    views=views, n_complex=o)

    def real_operator(self, Zhat) -> np.ndarray:
        """HarmonicBalance._real_operator(Ẑ) (the same entries) by the gather located at set-up."""
        src = np.empty(2 * Zhat.size + 1)
        src[:-1] = np.ascontiguousarray(Zhat).view(float).ravel()
        src[-1] = 0.0
        L = src.take(self.L_take)
        L *= self.L_take_sign
        return L.reshape(self.L_n, self.L_n)

    def polynomial(self, powers):
        """(Z (n_h, n, n) and F (n_h, n) in [master, slave] order, F (n_h, n) in model order)
        of Σ_j powers_j (Z_j, F_j): [1, Ω, Ω²] the values at Ω, [0, 1, 2Ω] the Ω-derivatives."""
        nh, n = self.Z0.shape[0], self.n_perm
        V = (powers.astype(complex) @ self.C).reshape(nh, n * n + 2 * n)
        return V[:, :n * n].reshape(nh, n, n), V[:, n * n:n * n + n], V[:, n * n + n:]

    def real_force(self, Fhat) -> np.ndarray:
        """HarmonicBalance._to_real(F̂).ravel() (the same entries) by a signed gather."""
        return np.ascontiguousarray(Fhat).view(float).ravel()[self.F_from] * self.F_sign

    def real_amplitudes(self, Y) -> np.ndarray:
        """HarmonicBalance._to_complex(Y) of real master blocks Y (n_b, n_m): the inverse
        signed gather of :meth:`real_force` (X_k = a_k − i b_k)."""
        X = np.zeros((self.Z0.shape[0], self.nm), complex)
        X.view(float).reshape(-1)[self.F_from] = np.ravel(Y) * self.F_sign
        return X

    def dR_dspeed_real(self, d, Y, speed: float) -> np.ndarray:
        """:meth:`dR_dspeed` in real blocks (n_b, n_m) from real master blocks Y (n_b, n_m)."""
        if use_compiled():
            _, Xsm, yF, P = d["small"]
            return dR_dspeed_compiled.dispatcher(
                np.ascontiguousarray(Y, float).ravel(), Xsm, yF, P, self.Z1, self.Z2,
                self.F2p, float(speed), self.F_from, self.F_sign).reshape(-1, self.nm)
        r = self.dR_dspeed(d, self.real_amplitudes(Y), speed)
        return self.real_force(r).reshape(-1, self.nm)

    def dR_dspeed(self, d, Xm, speed: float) -> np.ndarray:
        """∂_Ω of the condensed linear residual, complex (n_h, n_m): r'_m − Z_ms Z_ss⁻¹ r'_s
        with r' = (Z1 + 2Ω Z2) X − dF/dΩ on the expanded solution X (master amplitudes Xm)."""
        _, Xsm, yF, P = d["small"]
        X = np.concatenate([Xm, yF - (Xsm @ Xm[:, :, None])[:, :, 0]], axis=1)
        dZ, dF, _ = self.polynomial(np.array([0.0, 1.0, 2.0 * speed]))  # (dF/dΩ = 2Ω F2)
        r = (dZ @ X[:, :, None])[:, :, 0] - dF
        return r[:, :self.nm] - (P @ r[:, self.nm:, None])[:, :, 0]
