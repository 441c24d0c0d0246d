"""Exact per-harmonic condensation of a linear structure onto a few master DOFs (seed
3.14–3.17): the one implementation behind the HBM's condensed form
(:class:`~windmill_fe.solvers.hbm.HarmonicBalance`, ``condensed=True``) and the public
:class:`~windmill_fe.system.reduction.HarmonicCondensation`.

For every harmonic ω_k the dynamic stiffness Z(ω_k) = K − ω_k² M + iω_k D of the linear part is
partitioned into master (nonlinear) DOFs m and slave (linear) DOFs s, and the slaves are
eliminated exactly: Ẑ = Z_mm − Z_ms Z_ss⁻¹ Z_sm, F̂ = F_m − Z_ms Z_ss⁻¹ F_s. Exact whenever
the linear part is linear and time-invariant at the given speed. :func:`partition_all` splits
M, C, K, G once, :func:`condensation_blocks` forms D = C + ΩG for one speed;
:class:`SlaveOperator` keeps the slave matrices in banded (reverse Cuthill–McKee,
:func:`band_order`) form and factorizes each Z_ss; :class:`Condensation` holds one speed's
factorizations, reused across Newton iterations, with plain and transposed solves.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from windmill_fe.errors import ConvergenceError

__all__ = ["Condensation", "SlaveOperator", "partition", "partition_all", "condensation_blocks",
           "band_order", "DENSE_SLAVES", "SMALL_SLAVES"]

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


def partition_all(mats, m, s, dense: bool) -> dict:
    """{'M', 'C', 'K', 'G': :func:`partition`} of ``mats`` = (M, C, K, G)."""
    return {name: partition(A, m, s, dense) for name, A in zip("MCKG", mats)}


def condensation_blocks(parts: dict, speed: float, dense: bool) -> dict:
    """The {'M', 'D', 'K'} blocks :class:`Condensation` takes, D = C + ΩG at ``speed``, from
    :func:`partition_all`'s ``parts``; FE-sized (not ``dense``) also the 'slave_operator',
    built on the first call and kept in ``parts`` (so constant matrices factorize from the
    same band storage at every speed)."""
    if dense:
        D = tuple(c + speed * g for c, g in zip(parts["C"], parts["G"]))
        return {"M": parts["M"], "D": D, "K": parts["K"]}
    D = tuple(c + speed * g for c, g in zip(parts["C"][:3], parts["G"][:3])) + (None,)
    if "slave_operator" not in parts:
        parts["slave_operator"] = SlaveOperator(parts["M"][3], parts["C"][3], parts["G"][3],
                                                parts["K"][3])
    return {"M": parts["M"], "D": D, "K": parts["K"], "slave_operator": parts["slave_operator"]}


def band_order(mats, slave) -> np.ndarray:
    """``slave`` in the reverse Cuthill–McKee order of the union pattern of ``mats`` on those
    DOFs: a beam/FE mesh's Z_ss is then narrowly banded and every slave array (rows of Z_sm,
    F_s, X_s) is in band order, with no permutation per solve."""
    from scipy.sparse.csgraph import reverse_cuthill_mckee
    slave = np.asarray(slave)
    S = sum(abs(sp.csr_matrix(A))[slave][:, slave] for A in mats)
    S = (S + S.T).tocsr()
    return slave[reverse_cuthill_mckee(S, symmetric_mode=True)]


class SlaveOperator:
    """Z_ss(ω) = K_ss − ω² M_ss + iω (C_ss + Ω G_ss) of the linear (slave) DOFs of an FE model,
    for fast repeated factorization. The slave DOFs are in a reverse Cuthill–McKee order
    (:func:`band_order`); a beam/FE mesh is then narrowly banded (kl = ku = 7 on the rig
    meshes) and M, C, G, K are stored once in LAPACK band layout, so that Z_ss(ω_k) is
    assembled in band storage by in-place vector operations and factorized by LAPACK's band
    LU (zgbtrf; dgbtrf for the static harmonic, once for all speeds) — on the 1602-slave rig
    mesh ~0.2 ms instead of SuperLU's ~3 ms per complex factorization. A wider band (kl + ku > ``linalg.BAND_MAX``) falls back to SuperLU on
    the aligned union sparsity pattern."""

    def __init__(self, Mss, Css, Gss, Kss):
        """The slave matrices in the band-friendly order they come in (:func:`band_order`)."""
        from windmill_fe.system.linalg import BAND_MAX, Pattern
        n = Kss.shape[0]
        mats = {"M": Mss, "C": Css, "G": Gss, "K": Kss}
        self.pattern = Pattern(mats, n)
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
            from windmill_fe.system.linalg import factor
            d = self.pattern.data
            Dd = d["C"] + speed * d["G"]
            for i, wk in enumerate(np.asarray(ws, float)):
                data = d["K"] if wk == 0 else d["K"] - wk * wk * d["M"] + 1j * wk * Dd
                try:
                    lus.append(factor(self.pattern, data, f"{where} at {wk:.6g} rad/s"))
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

    def _solve_one(self, lu, B, trans: bool = False):
        """One factorization applied to B (n_s, c) complex: Z_ss⁻¹ B, or Z_ss⁻ᵀ B (the plain
        transpose) with ``trans``."""
        if not isinstance(lu, tuple):       # SuperLU
            t = "T" if trans else "N"
            if lu.L.dtype.kind == "f":
                return lu.solve(np.ascontiguousarray(B.real), trans=t) + 1j * lu.solve(
                    np.ascontiguousarray(B.imag), trans=t)
            return lu.solve(np.ascontiguousarray(B), trans=t)
        from scipy.linalg import lapack
        f, piv, real = lu
        if real:   # the static harmonic: a real factorization, Re and Im solved together
            c = B.shape[1]
            x, _ = lapack.dgbtrs(f, self.kl, self.ku, np.concatenate([B.real, B.imag], 1), piv,
                                 trans=int(trans))
            return x[:, :c] + 1j * x[:, c:]
        return lapack.zgbtrs(f, self.kl, self.ku, B, piv, trans=int(trans))[0]

    def solve(self, lus, B, trans: bool = False):
        """Z_ss(ω_k)⁻¹ B_k (or Z_ss(ω_k)⁻ᵀ B_k with ``trans``) for every harmonic, B
        (n_h, n_s, c) complex."""
        X = np.empty(B.shape, complex)
        for i, lu in enumerate(lus):
            if lu is self._static and self._static is not None and not trans:
                hit = self._static_solve   # a constant static right-hand side (K_sm, f0_s)
                if hit is not None and hit[0].shape == B[i].shape and \
                        np.array_equal(hit[0], B[i]):
                    X[i] = hit[1]
                    continue
                X[i] = self._solve_one(lu, B[i])
                self._static_solve = (B[i].copy(), X[i].copy())
                continue
            X[i] = self._solve_one(lu, B[i], trans)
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
    overhead), computed once per speed and reused (force, recover, condense_rows, and the
    transposed solves of :meth:`solve_t` that derivatives of Ẑ need).
    Arrays are harmonic-first: (n_h, n) complex amplitudes, x(t) = Re(X e^{iωt}).
    """

    def __init__(self, blocks, master, slave, freqs, speed, F=None,
                 remedy: str = "use condensed=False"):
        """``blocks`` from :func:`condensation_blocks`; ``slave`` in the order the blocks were
        partitioned in; ``F`` (n_h, n) the speed's external force, whose slave part is solved
        along (Z_ss⁻¹ F_s, kept: :meth:`force` and :meth:`recover` of that F need no further
        solve); ``remedy`` ends the message of a singular Z_ss."""
        self.m, self.s = master, slave
        self.remedy = remedy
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
            self._Xsm = X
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
            self._Xsm = X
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

    def _singular_msg(self, w, exc):
        return (f"the slave-DOF dynamic stiffness Z_ss is singular at a frequency among "
                f"{np.round(np.asarray(w), 6).tolist()} rad/s ({exc}): the exact condensation "
                f"needs no undamped resonance of the structure with the master DOFs held "
                f"fixed (and, at k = 0, a static stiffness without rigid-body modes); "
                f"{self.remedy}")

    def _solve_all(self, B, trans: bool = False):
        """Z_ss(ω_k)⁻¹ B_k (Z_ss(ω_k)⁻ᵀ B_k with ``trans``) for every harmonic, B (n_h, n_s, c)."""
        B = np.asarray(B, complex)
        if self.small:   # explicit inverse + one step of iterative refinement
            inv = self.inv.transpose(0, 2, 1) if trans else self.inv
            Z = self.Zss_all.transpose(0, 2, 1) if trans else self.Zss_all
            x = inv @ B
            return x + inv @ (B - Z @ x)
        if self.dense:
            return np.stack([sla.lu_solve(lu, B[i], trans=int(trans), check_finite=False)
                             for i, lu in enumerate(self.lu)])
        return self._op.solve(self.lu, B, trans)

    def solve_t(self, B):
        """Z_ss(ω_k)⁻ᵀ B_k for every harmonic (the plain transpose), B (n_h, n_s, c)."""
        return self._solve_all(B, trans=True)

    @property
    def slave_solution(self):
        """Z_ss(ω_k)⁻¹ Z_sm(ω_k), (n_h, n_s, n_m)."""
        return self._Xsm

    def Zms(self):
        """Z_ms(ω_k), (n_h, n_m, n_s) dense."""
        if self.dense:
            return self.Zms_all
        out = np.zeros((self._Zms_c.shape[0], self.m.size, self.s.size), complex)
        out[:, :, self._cs] = self._Zms_c
        return out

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

    def recover(self, Xm, F=None):
        """Full amplitudes (n_h, n): masters Xm (n_h, n_m), X_s = Z_ss⁻¹ (F_s − Z_sm X_m)
        (= Z_ss⁻¹ F_s − (Z_ss⁻¹ Z_sm) X_m from the set-up's solves when F is the set-up's;
        no force: F = None)."""
        nh = Xm.shape[0]
        X = np.zeros((nh, self.m.size + self.s.size), complex)
        X[:, self.m] = Xm
        if self.s.size:
            if F is None:
                X[:, self.s] = -np.einsum("ksm,km->ks", self._Xsm, Xm)
            elif F is self._F and self._yF is not None:
                X[:, self.s] = self._yF - np.einsum("ksm,km->ks", self._Xsm, Xm)
            else:
                rhs = F[:, self.s] - np.einsum("ksm,km->ks", self.Zsm_all, Xm)
                X[:, self.s] = self._solve_all(rhs[:, :, None])[..., 0]
        return X
