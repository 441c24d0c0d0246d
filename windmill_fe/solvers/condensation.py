"""Exact per-harmonic condensation of the HBM's linear DOFs onto the nonlinear ones (seed
3.14–3.17), used by :class:`~windmill_fe.solvers.hbm.HarmonicBalance` (``condensed=True``).

For every harmonic ω_k the dynamic stiffness Z(ω_k) = K − ω_k² M + iω_k D of the linear part is
partitioned into master (nonlinear) DOFs m and slave (linear) DOFs s, and the slaves are
eliminated exactly: Ẑ = Z_mm − Z_ms Z_ss⁻¹ Z_sm, F̂ = F_m − Z_ms Z_ss⁻¹ F_s. Exact whenever
the linear part is linear and time-invariant at the given speed. :class:`SlaveOperator` keeps
M, C, G, K on the slave DOFs in banded (reverse Cuthill–McKee) form and factorizes each Z_ss;
:class:`Condensation` holds one speed's factorizations, reused across Newton iterations.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from ..errors import ConvergenceError

__all__ = ["Condensation", "SlaveOperator", "partition", "DENSE_SLAVES", "SMALL_SLAVES"]

DENSE_SLAVES = 48          # condensation with dense LU up to this many linear DOFs (FE
                            # structures are banded: sparse LU wins beyond)
SMALL_SLAVES = 24          # ... and with batched inverses (no loop over harmonics) up to this


def partition(A, m, s, dense: bool):
    """(A_mm, A_ms, A_sm, A_ss) of a sparse matrix: A_mm, A_sm dense; A_ms, A_ss dense if
    ``dense`` else sparse (CSR, CSC)."""
    if dense:
        Ad = A.toarray() if sp.issparse(A) else np.asarray(A)
        return (Ad[np.ix_(m, m)], Ad[np.ix_(m, s)], Ad[np.ix_(s, m)], Ad[np.ix_(s, s)])
    A = sp.csr_matrix(A)
    Am, As = A[m], A[s]
    return (Am[:, m].toarray(), Am[:, s].tocsr(), As[:, m].toarray(), As[:, s].tocsc())


class SlaveOperator:
    """Z_ss(ω) = K_ss − ω² M_ss + iω (C_ss + Ω G_ss) of the linear (slave) DOFs of an FE model,
    for fast repeated factorization. The slave DOFs are in a reverse Cuthill–McKee order (put
    so by HarmonicBalance, or here with ``reorder=True``); a beam/FE mesh is then narrowly
    banded (kl = ku = 7 on the rig meshes) and M, C, G, K are stored once in LAPACK band
    layout, so that Z_ss(ω_k) is assembled in band storage by in-place vector operations and
    factorized by LAPACK's band LU (zgbtrf; dgbtrf for the static harmonic, once for all
    speeds) — on the 1602-slave rig mesh ~0.2 ms instead of SuperLU's ~3 ms per complex
    factorization. A wider band (kl + ku > ``eigensolvers.BAND_MAX``) falls back to SuperLU on
    the aligned union sparsity pattern."""

    def __init__(self, Mss, Css, Gss, Kss, reorder: bool = True):
        """``reorder=False``: the matrices are already in a band-friendly order (kept)."""
        from scipy.sparse.csgraph import reverse_cuthill_mckee
        from ..eigensolvers import BAND_MAX, _Pattern
        n = Kss.shape[0]
        if reorder:
            S = abs(sp.csr_matrix(Mss)) + abs(sp.csr_matrix(Css)) + abs(sp.csr_matrix(Gss)) \
                + abs(sp.csr_matrix(Kss))
            S = (S + S.T).tocsr()
            self.perm = np.asarray(reverse_cuthill_mckee(S, symmetric_mode=True), np.int64)
            p = self.perm
            mats = {name: sp.csr_matrix(A)[p][:, p] for name, A in
                    (("M", Mss), ("C", Css), ("G", Gss), ("K", Kss))}
        else:
            self.perm = None
            mats = {"M": Mss, "C": Css, "G": Gss, "K": Kss}
        self.pattern = _Pattern(mats, n)
        self.n = n
        kl, ku, brow, bcol = self.pattern.band
        self.kl, self.ku = kl, ku
        self.banded = kl + ku <= BAND_MAX and 4 * (2 * kl + ku + 1) <= n
        self.band = {}
        self._static = None       # band LU of K_ss (the static harmonic), kept across speeds
        self._static_solve = None  # (B, K_ss⁻¹ B) of its last right-hand side
        if self.banded:   # rows 0..kl-1 stay zero: the LU's fill-in
            for name in ("M", "C", "G", "K"):
                ab = np.zeros((2 * kl + ku + 1, n))
                ab[brow, bcol] = self.pattern.data[name]
                self.band[name] = ab
                self.band[name + "t"] = np.ascontiguousarray(ab.T)    # (n, ldab)
            self._work = np.empty_like(self.band["Kt"])
            self._work_d = np.empty_like(self.band["Kt"])

    def factor_all(self, ws, speed, where):
        """Factorizations of Z_ss(ω) in the RCM order for every frequency in ``ws`` at
        reference speed ``speed`` (a real one for ω = 0): band LU triples (lu, ipiv, real) or
        SuperLU objects. A singular one raises :class:`SingularAt` with its index."""
        from scipy.linalg import lapack
        lus = []
        if not self.banded:
            from ..eigensolvers import _factor
            d = self.pattern.data
            Dd = d["C"] + speed * d["G"]
            for i, wk in enumerate(np.asarray(ws, float)):
                data = d["K"] if wk == 0 else d["K"] - wk * wk * d["M"] + 1j * wk * Dd
                try:
                    lus.append(_factor(self.pattern, data, f"{where} at {wk:.6g} rad/s"))
                except RuntimeError as exc:
                    raise SingularAt(i, exc) from exc
            return lus
        b, kl, ku = self.band, self.kl, self.ku
        w = np.asarray(ws, float)
        # band storage of Z_ss(ω_k) as an (n, ldab) C-order block whose transpose is the
        # Fortran-ordered (ldab, n) array LAPACK factorizes in place; built with in-place
        # operations on a kept work array (fresh temporaries of this size cost more than the
        # factorization: page faults)
        tmp = self._work
        Dt = np.multiply(b["Gt"], speed, out=self._work_d)
        np.add(Dt, b["Ct"], out=Dt)
        for i, wk in enumerate(w):
            if wk == 0 and self._static is not None:   # K_ss: the same at every speed
                lus.append(self._static)
                continue
            if wk == 0:
                lu, piv, info = lapack.dgbtrf(np.array(b["K"], order="F"), kl, ku,
                                              overwrite_ab=1)
            else:
                ab = np.empty(b["Kt"].shape, complex)
                np.multiply(b["Mt"], -wk * wk, out=tmp)
                np.add(tmp, b["Kt"], out=tmp)
                ab.real = tmp
                np.multiply(Dt, wk, out=ab.imag)
                lu, piv, info = lapack.zgbtrf(ab.T, kl, ku, overwrite_ab=1)
            if info != 0 or not np.all(np.isfinite(lu[kl + ku])):
                raise SingularAt(i, RuntimeError(
                    f"{where} at {wk:.6g} rad/s: singular matrix (band LU, info {info})"))
            lus.append((lu, piv, wk == 0))
            if wk == 0:
                self._static = lus[-1]
        return lus

    def _solve_one(self, lu, B):
        """One factorization applied to B (n_s, c) complex (RCM order)."""
        if not isinstance(lu, tuple):       # SuperLU
            if lu.L.dtype.kind == "f":
                return lu.solve(np.ascontiguousarray(B.real)) + 1j * lu.solve(
                    np.ascontiguousarray(B.imag))
            return lu.solve(B)
        from scipy.linalg import lapack
        f, piv, real = lu
        if real:   # the static harmonic: a real factorization, Re and Im solved together
            c = B.shape[1]
            x, _ = lapack.dgbtrs(f, self.kl, self.ku, np.concatenate([B.real, B.imag], 1), piv)
            return x[:, :c] + 1j * x[:, c:]
        return lapack.zgbtrs(f, self.kl, self.ku, B, piv)[0]

    def solve(self, lus, B):
        """Z_ss(ω_k)⁻¹ B_k for every harmonic, B (n_h, n_s, c) complex in the original slave
        order (permuted once for all harmonics)."""
        p = self.perm
        Bp = B if p is None else B[:, p]
        Xp = np.empty(Bp.shape, complex)
        for i, lu in enumerate(lus):
            if lu is self._static and self._static is not None:
                hit = self._static_solve   # a constant static right-hand side (K_sm, f0_s)
                if hit is not None and hit[0].shape == Bp[i].shape and \
                        np.array_equal(hit[0], Bp[i]):
                    Xp[i] = hit[1]
                    continue
                Xp[i] = self._solve_one(lu, Bp[i])
                self._static_solve = (Bp[i].copy(), Xp[i].copy())
                continue
            Xp[i] = self._solve_one(lu, Bp[i])
        if p is None:
            return Xp
        X = np.empty_like(Xp)
        X[:, p] = Xp
        return X


class SingularAt(RuntimeError):
    """A singular Z_ss at harmonic ``index`` (from :meth:`SlaveOperator.factor_all`)."""

    def __init__(self, index, exc):
        super().__init__(str(exc))
        self.index = index


class Condensation:
    """Exact per-harmonic condensation onto the master DOFs m at one speed (3.14–3.17).

    ``Z[k]`` = Ẑ(ω_k) = Z_mm − Z_ms Z_ss⁻¹ Z_sm (n_h, n_m, n_m), Z(ω) = K − ω²M + iωD; one sparse
    LU of Z_ss(ω_k) per harmonic (dense LU up to DENSE_SLAVES linear DOFs; up to SMALL_SLAVES,
    batched inverses with one step of iterative refinement, free of per-harmonic Python
    overhead), computed once per speed and reused (force, recover, condense_rows).
    Arrays are harmonic-first: (n_h, n) complex amplitudes, x(t) = Re(X e^{iωt}).
    """

    def __init__(self, blocks, master, slave, freqs, speed, F=None):
        """``blocks`` {'M', 'D', 'K': (A_mm, A_ms, A_sm, A_ss)} from :func:`partition`;
        ``F`` (n_h, n) the speed's external force, whose slave part is solved along
        (Z_ss⁻¹ F_s, kept: :meth:`force` and :meth:`recover` of that F need no further solve)."""
        self.m, self.s = master, slave
        self._F, self._yF, self._Xsm = F, None, None
        m, s = self.m, self.s
        nh, nm = len(freqs), len(m)
        self.dense = s.size <= DENSE_SLAVES
        self.small = s.size <= SMALL_SLAVES
        w = np.asarray(freqs, float)
        (Mmm, Mms, Msm, Mss), (Dmm, Dms, Dsm, Dss), (Kmm, Kms, Ksm, Kss) = \
            blocks["M"], blocks["D"], blocks["K"]
        Zmm = Kmm[None] - (w ** 2)[:, None, None] * Mmm[None] + 1j * w[:, None, None] * Dmm[None]
        self.Z = Zmm
        self.lu = [None] * nh
        if not s.size:
            return
        Zsm = Ksm[None] - (w ** 2)[:, None, None] * Msm[None] + 1j * w[:, None, None] * Dsm[None]
        self.Zsm_all = Zsm
        if self.dense:
            W2, W1 = (w ** 2)[:, None, None], 1j * w[:, None, None]
            Zss = Kss[None] - W2 * Mss[None] + W1 * Dss[None]
            Zms = Kms[None] - W2 * Mms[None] + W1 * Dms[None]
            self.Zss_all, self.Zms_all = Zss, Zms
        if self.dense and not self.small:
            # one dense LU per harmonic (set-up, once per speed)
            X = np.empty_like(Zsm)
            for i in range(nh):
                lu = sla.lu_factor(Zss[i], check_finite=False)
                if not np.all(np.isfinite(lu[0])) or np.min(np.abs(np.diag(lu[0]))) == 0:
                    raise ConvergenceError(self._singular_msg(w[i:i + 1], "zero pivot"),
                                           f"speed {speed:.6g} rad/s")
                self.lu[i] = lu
                X[i] = sla.lu_solve(lu, Zsm[i], check_finite=False)
            self.Z = Zmm - Zms @ X
            return
        if self.small:
            # every harmonic at once (batched LAPACK, no Python loop over harmonics)
            try:
                X = np.linalg.solve(Zss, Zsm)
                inv = np.linalg.inv(Zss)
            except np.linalg.LinAlgError as exc:
                raise ConvergenceError(self._singular_msg(w, exc), f"speed {speed:.6g} rad/s") \
                    from exc
            if not (np.all(np.isfinite(X)) and np.all(np.isfinite(inv))):
                raise ConvergenceError(self._singular_msg(w, "non-finite solve"),
                                       f"speed {speed:.6g} rad/s")
            self.inv = inv
            self.Z = Zmm - Zms @ X
            return
        # FE-sized: one (band or sparse) LU of Z_ss(ω_k) per harmonic from the slave operator
        # (aligned sparse data, RCM order), Z_ms dense (n_m × n_s: a few rows)
        op = blocks["slave_operator"]
        Dms_ = Dms.toarray() if sp.issparse(Dms) else Dms
        Mms_ = Mms.toarray() if sp.issparse(Mms) else Mms
        Kms_ = Kms.toarray() if sp.issparse(Kms) else Kms
        # only the linear DOFs coupled to the masters (a few) carry Z_ms: kept as columns cs
        cs = np.flatnonzero(np.any(Kms_ != 0, 0) | np.any(Mms_ != 0, 0) | np.any(Dms_ != 0, 0))
        W2, W1 = (w ** 2)[:, None, None], 1j * w[:, None, None]
        self._cs = cs
        self._Zms_c = Kms_[None, :, cs] - W2 * Mms_[None, :, cs] + W1 * Dms_[None, :, cs]
        # right-hand sides [Z_sm | F_s] of every harmonic, solved together
        # (F_s = 0, e.g. the unbalance on nonlinear DOFs only: Z_ss⁻¹ F_s = 0, not solved)
        with_F = F is not None and np.any(F[:, s])
        B = np.concatenate([Zsm, F[:, s, None]], axis=2) if with_F else Zsm
        try:
            self.lu = op.factor_all(w, speed, "Z_ss")
        except SingularAt as exc:
            raise ConvergenceError(self._singular_msg(w[exc.index:exc.index + 1], exc),
                                   f"speed {speed:.6g} rad/s") from exc
        self._op = op
        XB = op.solve(self.lu, B)
        if not np.all(np.isfinite(XB)):
            raise ConvergenceError(self._singular_msg(w, "non-finite solve"),
                                   f"speed {speed:.6g} rad/s")
        X = XB[:, :, :nm]
        self._Xsm = X                                                  # Z_ss⁻¹ Z_sm
        if F is not None:                                              # Z_ss⁻¹ F_s
            self._yF = XB[:, :, nm] if with_F else np.zeros((nh, s.size), complex)
        self.Z = Zmm - self._Zms_c @ X[:, cs]

    @staticmethod
    def _singular_msg(w, exc):
        return (f"the linear-DOF dynamic stiffness Z_ss is singular at a frequency among "
                f"{np.round(np.asarray(w), 6).tolist()} rad/s ({exc}): the exact condensation "
                f"needs no undamped resonance of the structure with the nonlinear DOFs held "
                f"fixed (and, at k = 0, a static stiffness without rigid-body modes); use "
                f"condensed=False")

    def _solve_all(self, B):
        """Z_ss(ω_k)⁻¹ B_k for every harmonic, B (n_h, n_s, c)."""
        B = np.asarray(B, complex)
        if self.small:   # explicit inverse + one step of iterative refinement
            x = self.inv @ B
            return x + self.inv @ (B - self.Zss_all @ x)
        if self.dense:
            return np.stack([sla.lu_solve(lu, B[i], check_finite=False)
                             for i, lu in enumerate(self.lu)])
        return self._op.solve(self.lu, B)

    def condense_rows(self, r):
        """r_m − Z_ms Z_ss⁻¹ r_s for full complex rows r (n_h, n) → (n_h, n_m) (e.g. F̂, 3.16)."""
        out = np.array(r[:, self.m], complex)
        if self.s.size:
            y = self._solve_all(r[:, self.s, None])[..., 0]                # (n_h, n_s)
            if self.dense:
                out -= np.einsum("kms,ks->km", self.Zms_all, y)
            else:
                out -= np.einsum("kms,ks->km", self._Zms_c, y[:, self._cs])
        return out

    def force(self, F):
        """F̂ = F_m − Z_ms Z_ss⁻¹ F_s (3.16), (n_h, n_m)."""
        if F is self._F and self._yF is not None:
            return F[:, self.m] - np.einsum("kms,ks->km", self._Zms_c,
                                            self._yF[:, self._cs])
        return self.condense_rows(F)

    def recover(self, Xm, F):
        """Full amplitudes (n_h, n): masters Xm (n_h, n_m), X_s = Z_ss⁻¹ (F_s − Z_sm X_m)
        (= Z_ss⁻¹ F_s − (Z_ss⁻¹ Z_sm) X_m from the set-up's solves when F is the set-up's)."""
        nh = Xm.shape[0]
        X = np.zeros((nh, self.m.size + self.s.size), complex)
        X[:, self.m] = Xm
        if self.s.size:
            if F is self._F and self._yF is not None:
                X[:, self.s] = self._yF - np.einsum("ksm,km->ks", self._Xsm, Xm)
            else:
                rhs = F[:, self.s] - np.einsum("ksm,km->ks", self.Zsm_all, Xm)
                X[:, self.s] = self._solve_all(rhs[:, :, None])[..., 0]
        return X
