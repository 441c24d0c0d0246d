"""The eigen-solver of the linear analyses (:class:`EigenSolver`): damped modes of one system at
many speeds — dense or shift-invert Krylov–Schur, verified (residuals, Sylvester-inertia
completeness), uncoupled components apart, modes selected, circularised, normalised and
classified by whirl. The methods are described in :mod:`windmill_fe.linear`.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from windmill_fe.errors import ConvergenceError
from windmill_fe.linear.processing import REAL_RTOL as _REAL_RTOL, ModeProcessing
from windmill_fe.linear.warm import NewtonWarmStart
from windmill_fe.linear.shapes import eigenvalue_clusters, mac, normalise_shapes  # noqa: F401
from windmill_fe.results import Modes
from windmill_fe.system.linalg import (BAND_MAX, BandLU, EigenPairs, SingularMatrixError,
                                       SpeedMatrices, arpack_eigs, backward_errors,
                                       band_arnoldi_expander, band_negative_count, dense_qep,
                                       factor_general, krylov_schur, negative_count,
                                       one_blas_thread,
                                       rayleigh_polish_of, real_times_complex)


DENSE_MAX_DOFS = 600  # FRF by modal superposition (all modes): dense up to this many DOFs
# The dense/sparse switch of modal and campbell, from the crossover MEASURED on rotors of
# 16 … 204 DOFs (benchmarks/linear.py, part 5 "crossover"; one BLAS thread, CPU time): the
# dense solve grows like n^2.5 whatever the number of modes m, the sparse one like m (its
# subspace) and hardly with n, so that they cross at n* ≈ 25 √m DOFs (measured: m = 6 → ~50,
# 10 → ~75, 20 → ~105, 40 → ~160); a Campbell diagram (warm-started sparse solves, ~3 ms a
# speed at any of these sizes with the compiled Arnoldi expansion; load ~11) crosses at ~40 DOFs
# (measured: 36 DOFs dense 61 ms, sparse 80 ms; 44 DOFs 122 ms and 88 ms; 6 modes).
MODAL_DENSE_DOFS_PER_SQRT_MODE = 25.0  # modal: dense QZ up to 25 √n_modes DOFs, sparse above
CAMPBELL_DENSE_MAX_DOFS = 40  # Campbell: dense up to this many DOFs, sparse above
MODAL_BAND_MAX_DOFS = 2000  # modal: band LU (+ the compiled Arnoldi expansion, when used:
                            # linalg.compiled.USE_COMPILED) up to here;
                            # measured on the 204-DOF rotor 6.4 ms against 8.7 ms with SuperLU
                            # (CPU, 6 modes); above, SuperLU (see BandLU's note on the 10k-DOF
                            # line shaft)
CAMPBELL_PART_DENSE_MAX_DOFS = 150  # Campbell: an uncoupled component dense up to here (as
                                    # before; see EigenSolver's part_dense_max)


def modal_dense_max(n_modes: int) -> int:
    """The number of DOFs up to which :func:`~windmill_fe.linear.modal` solves ``n_modes``
    modes dense by default (the measured crossover, :data:`MODAL_DENSE_DOFS_PER_SQRT_MODE`)."""
    return int(MODAL_DENSE_DOFS_PER_SQRT_MODE * np.sqrt(max(int(n_modes), 1)))


BACKWARD_ERROR_TOL = 1e-8  # largest accepted relative residual of a returned eigenpair: a
                           # converged pair has ~1e-15 – 1e-12 (measured on the shipped
                           # models), an unconverged or spurious one 1e-6 and more
SPARSE_FALLBACK_DENSE_MAX_DOFS = 2000  # an unverifiable sparse solution is redone dense up to
                                       # here (2000 DOFs: a 4000 × 4000 eig, ~10 s), else an error


@dataclass
class DofGeometry:
    """Where the lateral DOF pairs are, which DOFs translate, axial position of each DOF."""

    iy: np.ndarray
    iz: np.ndarray
    iry: np.ndarray
    irz: np.ndarray
    trans: np.ndarray  # bool per DOF
    node_x: np.ndarray | None

    @classmethod
    def of(cls, system):
        dofs = system.dofs
        pos = {d: i for i, d in enumerate(dofs)}
        nodes = sorted({n for n, _ in dofs})

        def pairs(a, b):
            both = [n for n in nodes if (n, a) in pos and (n, b) in pos]
            return (np.array([pos[(n, a)] for n in both], dtype=int),
                    np.array([pos[(n, b)] for n in both], dtype=int))

        iy, iz = pairs("uy", "uz")
        iry, irz = pairs("ry", "rz")
        trans = np.array([d in ("ux", "uy", "uz") for _, d in dofs], dtype=bool)
        node_x = None
        model = getattr(system, "model", None)
        if model is not None and getattr(model, "nodes", None):
            try:
                node_x = np.array([model.nodes[n].xyz[0] for n, _ in dofs], dtype=float)
            except (KeyError, AttributeError, IndexError):
                node_x = None
        return cls(iy, iz, iry, irz, trans, node_x)


class SubSystem:
    """The rows/columns ``idx`` of a system, with the interface :class:`SpeedMatrices` and
    :class:`DofGeometry` use (an uncoupled component)."""

    def __init__(self, system, idx):
        self.parent, self.idx = system, np.asarray(idx)
        self.n = len(idx)
        dofs = system.dofs  # a property that builds the whole list: fetch it once
        self.dofs = [dofs[i] for i in self.idx]
        self.speed_dependent = system.speed_dependent
        self.model = None

    def matrices_at(self, speed):
        ix = self.idx
        return tuple(sp.csr_matrix(A)[ix][:, ix] for A in self.parent.matrices_at(speed))


class EigenSolver(ModeProcessing):
    """Eigen-solutions of one system at many speeds (keeps the pattern and the shift)."""

    def __init__(self, system, *, sparse=None, rigid_tol=1e-6, sigma=None, tol=0.0,
                 whirl_tol=1e-3, dense_max=DENSE_MAX_DOFS, band=False, part_dense_max=None):
        n = system.n
        if n == 0:
            raise ValueError("the system has no DOFs")
        self.system = system
        self.n = n
        self.sparse = (n > dense_max) if sparse is None else bool(sparse)
        if rigid_tol < 0:
            raise ValueError(f"rigid_tol must be ≥ 0, got {rigid_tol}")
        if sigma is not None:
            sigma = float(np.real(sigma)) if np.isreal(sigma) else complex(sigma)
        self.rigid_tol = float(rigid_tol)
        self.user_sigma = sigma
        self.sigma = sigma if sigma is not None else -1.0
        self.tol = float(tol)
        self.whirl_tol = float(whirl_tol)
        self.ops = SpeedMatrices(system)
        self.geom = DofGeometry.of(system)
        self._rng = np.random.default_rng(12345)
        self.omega0 = None  # state scaling of the sparse solver (set on first use)
        # uncoupled components (see eig) choose their solver by their own size against
        # ``part_dense_max`` (default ``dense_max``): the modal and Campbell defaults keep the
        # limits of before the measured crossovers there (600, 150 DOFs), because the
        # rigid-body threshold of the whole is relative to the largest ω_ref of its parts
        # (a dense part's is the top of its spectrum, a sparse part's ~ω_s): a smaller part
        # turning sparse would change which borderline modes count as rigid (the 0.25 Hz
        # nutation of rig_shaft_collets_reference at 3000 rad/s)
        pdm = dense_max if part_dense_max is None else part_dense_max
        self._kw = dict(sparse=sparse, rigid_tol=rigid_tol, sigma=sigma, tol=tol,
                        whirl_tol=whirl_tol, dense_max=pdm, band=band)
        self.band = bool(band)  # band LU (linalg.factor) for the shift-invert factors
        self._parts = None  # sub-solvers of uncoupled components (see eig)
        self._comps = None
        self._scale = None  # spectral_scale of a speed-independent system
        self._mk = None  # M, C, G, K (CSR) for the residual checks (speed-independent)
        self._k_negatives = None  # (inertia count of K_s,) of a speed-independent system
        self._km_symmetric = None  # (K_s data, K and M symmetric) of a speed-independent system
        self._md_structure = None  # CSR structure of [D + σM, ω0 M] (see _state_product)
        self.newton = NewtonWarmStart()  # the warm path of warm-started band solves

    def components(self, speed: float = 0.0):
        """Index arrays of the uncoupled parts of the system (connected components of the
        graph of |M| + |C| + |G| + |K|), e.g. a rotor and a stator without contact. For a
        speed-dependent system the graph is that of the matrices at ``speed``."""
        if self._comps is None or self.system.speed_dependent:
            from scipy.sparse.csgraph import connected_components
            fixed = self.ops._fixed
            if fixed is not None:  # the same graph from the merged pattern (no assembly)
                d = fixed.data
                on = (d["M"] != 0) | (d["C"] != 0) | (d["G"] != 0) | (d["K"] != 0)
                A = fixed.csc(on.astype(float))
            else:
                M, C, K, G = self.system.matrices_at(speed)
                A = sp.csr_matrix(abs(sp.csr_matrix(M)) + abs(sp.csr_matrix(C))
                                  + abs(sp.csr_matrix(K)) + abs(sp.csr_matrix(G)))
            A.eliminate_zeros()
            nc, lab = connected_components(A, directed=False)
            comps = [np.flatnonzero(lab == c) for c in range(nc)]
            if self._comps is not None and (len(comps) != len(self._comps) or any(
                    not np.array_equal(a, b) for a, b in zip(comps, self._comps))):
                self._parts = None  # the partition changed with speed: new sub-solvers
            self._comps = comps
        return self._comps

    def _factor(self, pat, data, where):
        return factor_general(pat, data, where, self.band)

    def threads(self):
        """BLAS thread limit for the solvers (see :func:`linalg.one_blas_thread`)."""
        return one_blas_thread()

    # ---------------------------------------------------------------- raw eigenpairs
    def eig(self, speed: float, n_want: int, want_left: bool = False, v0=None,
            n_accurate: int | None = None) -> EigenPairs:
        """Finite eigenpairs at ``speed``: all (dense) or at least the ``n_want`` lowest
        oscillating ones (sparse). Uncoupled components are solved separately, so that their
        shapes are exactly zero on each other (and dense solves are smaller). ``v0``: the
        Krylov start, or a function giving it (called only if a Krylov solve needs it).
        ``n_accurate`` (a Campbell): the Newton warm path refines the ``n_want`` candidates
        only (no guard pairs), that many lowest to full accuracy and the rest (read only by
        the tracking) to ~1e-9 (warm.py), and counts the window up to the widest gap above
        the ``n_accurate`` lowest."""
        comps = self.components(speed)
        if len(comps) > 1:
            return self._eig_parts(speed, n_want, want_left, v0() if callable(v0) else v0, comps)
        if not self.sparse:
            return self._eig_dense(speed, n_want, want_left)
        e = None
        if v0 is not None and self.band:
            # checked there and by _verify, else Krylov; with n_accurate (a Campbell) only the
            # n_want candidates are refined and the window counted up to the shown ones'
            e = self.newton.solve(self, speed, n_accurate, n_want if n_accurate else None)
            if e is not None and self._verify(speed, e, n_accurate or n_want)[0] is not None:
                e = self.newton.refuse("the verification (residuals, window) failed")
            self.newton.taken += e is not None
        by_newton = e is not None
        e = e if by_newton else self._eig_sparse(speed, n_want, v0() if callable(v0) else v0)
        if self.band:
            self.newton.record(speed, e, by_newton, self.rigid_tol * e.omega_ref)
        if want_left:
            e.U = self.left_vectors(speed, e.lam)
        return e

    def _eig_parts(self, speed, n_want, want_left, v0, comps):
        if self._parts is None:
            self._parts = [EigenSolver(SubSystem(self.system, idx), **self._kw) for idx in comps]
        lams, Qs, Us, wref, methods = [], [], [], 0.0, set()
        n = self.n
        for idx, sub in zip(comps, self._parts):
            sv0 = None if v0 is None else np.concatenate([v0[idx], v0[n + idx]])
            e = sub.eig(speed, n_want, want_left, sv0)
            Q = np.zeros((n, len(e.lam)), complex)
            Q[idx] = e.Q
            lams.append(e.lam)
            Qs.append(Q)
            if want_left:
                U = np.zeros((n, len(e.lam)), complex)
                U[idx] = e.U
                Us.append(U)
            wref = max(wref, e.omega_ref)
            methods.add(e.method)
        return EigenPairs(np.concatenate(lams), np.hstack(Qs), np.hstack(Us) if want_left else None,
                    wref, "sparse" if "sparse" in methods else "dense")

    def _eig_dense(self, speed, n_want, want_left=False) -> EigenPairs:
        """All finite eigenpairs by the dense solver; the lowest 2·n_want + 4 (all if
        n_want = 0) checked by their backward errors (:meth:`_check_residuals`)."""
        pat, dm, dd, dk = self.ops.parts(speed)
        mats = (pat.dense(dm), pat.dense(dd), pat.dense(dk))
        lam, Q, U, wref, _ = dense_qep(*mats, want_left)
        low = np.argsort(np.abs(lam), kind="stable")
        if n_want:
            low = low[:2 * n_want + 4]
        be = backward_errors(*mats, lam[low], Q[:, low])
        self._check_residuals(speed, lam[low], be, "dense")
        return EigenPairs(lam, Q, U, wref, "dense")

    def _polish(self, speed, lam, Q, conservative):
        """(λ polished by the quadratic Rayleigh functional if ``conservative``, backward
        errors): linalg.rayleigh_polish_of with the products of :meth:`qep_products`."""
        pat, dm, dd, dk = self.ops.parts(speed)
        norms = (pat.norm1(dm), pat.norm1(dd), pat.norm1(dk))
        return rayleigh_polish_of(*self.qep_products(speed)(Q), lam, Q, norms, conservative)

    def qep_products(self, speed):
        """f(Q) = (MQ, DQ, KQ) at ``speed`` for a complex block Q: CSR products (the fast
        product with a block of vectors); M, C, G, K of a speed-independent system stacked
        once and applied as ONE real product, D = C + ΩG applied as C and G apart."""
        if self.ops._fixed is None:
            pat, dm, dd, dk = self.ops.parts(speed)
            Mm, Dm, Km = (pat.csc(d).tocsr() for d in (dm, dd, dk))
            return lambda Q: (Mm @ Q, Dm @ Q, Km @ Q)
        MCGK, n = self.stacked_mcgk()[0], self.n

        def products(Q):
            Y = real_times_complex(MCGK, Q)  # one product for the four matrices
            DQ = Y[n:2 * n] + speed * Y[2 * n:3 * n] if speed else Y[n:2 * n]
            return Y[:n], DQ, Y[3 * n:]
        return products

    def stacked_mcgk(self):
        """([M; C; G; K] (4n × n CSR, without the union pattern's explicit zeros), ‖M‖₁, ‖K‖₁)
        of a speed-independent system, built once."""
        if self._mk is None:
            fixed = self.ops._fixed
            self._mk = (fixed.csr_stack([fixed.data[x] for x in "MCGK"]),
                        fixed.norm1(fixed.data["M"]), fixed.norm1(fixed.data["K"]))
        return self._mk

    def _mass_damping_product(self, speed):
        """f(A, B) = M A + D B at ``speed`` for complex blocks A, B (n × k): one real product
        with the stacked [M; C; G; K] of a speed-independent system (no complex copies of
        the matrices), else CSR products."""
        pat, dm, dd, _ = self.ops.parts(speed)
        if self.ops._fixed is None:
            Mm, Dm = pat.csc(dm).tocsr(), pat.csc(dd).tocsr()
            return lambda A, B: Mm @ A + Dm @ B
        MCGK, n = self.stacked_mcgk()[0], self.n

        def product(A, B):
            k = A.shape[1]
            Y = real_times_complex(MCGK, np.hstack([A, B]))
            return Y[:n, :k] + Y[n:2 * n, k:] + speed * Y[2 * n:3 * n, k:]
        return product

    def _check_residuals(self, speed, lam, be, method):
        """ConvergenceError if an eigenpair's relative residual ``be`` (normwise backward
        error, linalg.backward_errors) exceeds :data:`BACKWARD_ERROR_TOL`."""
        bad = ~(be <= BACKWARD_ERROR_TOL)
        if bad.any():
            j = int(np.argmax(np.where(np.isfinite(be), be, np.inf)))
            raise ConvergenceError(
                f"{method} eigen-solution failed its residual check: {int(bad.sum())} of "
                f"{len(be)} eigenpairs have relative residuals above {BACKWARD_ERROR_TOL:g} "
                f"(worst {be[j]:.2e} at {abs(lam[j].imag) / (2 * np.pi):.6g} Hz)",
                where=f"modal at speed {speed:g} rad/s")
        return be

    def spectral_scale(self, speed: float) -> float:
        """ω_s = sqrt(max K_ii / M_ii) [rad/s] over the DOFs with mass: the order of the top
        of the FE spectrum, the scale of the dense solver's rigid-body test (rigid-body
        eigenvalues come out at ~sqrt(ε) ω_s whatever the solver)."""
        if self._scale is not None and not self.system.speed_dependent:
            return self._scale
        pat, dm, _, dk = self.ops.parts(speed)
        m = pat.diagonal(dm).real
        k = np.abs(pat.diagonal(dk))
        w2 = k[m > 0] / m[m > 0]
        self._scale = float(np.sqrt(w2.max())) if w2.size and w2.max() > 0 else 0.0
        return self._scale

    def _eig_sparse(self, speed, n_want, v0=None) -> EigenPairs:
        """Shift-invert Krylov–Schur solve, then verified (:meth:`_verify`): relative
        residuals and completeness of the window. A failed check is retried once (twice the
        subspace, a fresh start, the shift re-chosen); where the completeness check is not
        exact (damping, circulatory stiffness) two solves that agree on the window pass.
        Otherwise: solved dense with a warning (up to :data:`SPARSE_FALLBACK_DENSE_MAX_DOFS`),
        else ConvergenceError."""
        N = 2 * self.n
        k = min(2 * n_want + 4, N)
        if 2 * k >= N:
            # more than half of the spectrum wanted: the dense solver is cheaper and robust
            return self._eig_dense(speed, n_want)
        e = self._eig_krylov(speed, n_want, k, v0)
        why, exact = self._verify(speed, e, n_want)
        if why is None:
            return e
        if self.user_sigma is None:
            self.sigma, self.omega0 = -1.0, None
        e2 = self._eig_krylov(speed, n_want, min(2 * k, N), None)
        why2, exact2 = self._verify(speed, e2, n_want)
        if why2 is None or (not exact2 and why2.startswith("window")
                            and _same_window(e, e2, n_want, self.rigid_tol)):
            return e2
        where = f"modal at speed {speed:g} rad/s"
        if self.n <= SPARSE_FALLBACK_DENSE_MAX_DOFS:
            warnings.warn(f"{where}: the sparse eigen-solution failed its check ({why2}); "
                          "solved with the dense solver instead", RuntimeWarning, stacklevel=4)
            return self._eig_dense(speed, n_want)
        raise ConvergenceError(f"the sparse eigen-solution failed its check ({why2}); "
                               f"{self.n} DOFs is too many for the dense solver; try another "
                               "shift (sigma=) or fewer modes", where=where)

    def _verify(self, speed, e: EigenPairs, n_want) -> tuple[str | None, bool]:
        """(None if the sparse solution ``e`` passes, else why not; whether the completeness
        count is exact).

        * residuals: every eigenpair's relative residual ≤ :data:`BACKWARD_ERROR_TOL`;
        * completeness ("window"): the number of eigenvalues iω with μ_lo < ω < μ_hi of the
          conservative part (M, K_s = (K + Kᵀ)/2, D_s = (D − Dᵀ)/2) is the number of negative
          eigenvalues of the Hermitian Q(μ) = K_s + iμ D_s − μ² M at μ_hi minus that at μ_lo
          (Sylvester's law of inertia, linalg.negative_count; every crossing of a
          conservative gyroscopic system with K_s ⪰ 0 is downward:
          x^H Q'(ω) x = −(ω² x^H M x + x^H K_s x)/ω < 0), compared with the found oscillating
          eigenvalues with μ_lo < |λ| < μ_hi. μ_hi lies in the widest gap between the top of
          the wanted window and the last eigenvalue found, μ_lo between the rigid-body
          threshold and the lowest flexible eigenvalue (0 without rigid-body modes). Exact
          for an undamped system (D skew, K symmetric); with damping or circulatory
          stiffness it checks the nearby conservative problem (hence the second solve of
          :meth:`_eig_sparse` before a mismatch counts)."""
        negatives, exact = self._conservative_count(speed)
        lam, be = (e.lam, e.backward) if e.backward is not None else \
            self._polish(speed, e.lam, e.Q, exact)  # the Newton path's own (λ: its RQ root)
        e.lam = lam
        if not (be <= BACKWARD_ERROR_TOL).all():
            fin = be[np.isfinite(be)]
            return (f"relative residuals up to {fin.max():.1e}" if fin.size
                    else "non-finite eigenpairs"), True
        if not n_want or isinstance(self.sigma, complex):
            return None, exact
        a = np.abs(lam)
        thr = self.rigid_tol * e.omega_ref
        osc = (a >= thr) & (lam.imag > _REAL_RTOL * a)
        fa = np.sort(a[osc])
        if fa.size == 0:
            return None, exact
        top = fa[min(n_want, fa.size) - 1]
        above = fa[fa >= top]
        mu_hi, top_cut = top * (1 + 1e-6), top
        if above.size >= 2:
            # the widest relative gap from the top of the window to the last found value
            g = int(np.argmax(above[1:] / above[:-1]))
            if above[g + 1] > above[g] * (1 + 1e-6):
                mu_hi, top_cut = float(np.sqrt(above[g] * above[g + 1])), above[g]
        mu_lo = float(np.sqrt(thr * fa[0])) if (a < thr).any() else 0.0

        n_lo, n_hi = negatives(mu_lo), negatives(mu_hi)
        if n_lo is None or n_hi is None:
            return None, exact  # undetermined (singular shifted matrix): residuals only
        found = int(np.count_nonzero(osc & (a > mu_lo) & (a <= top_cut)))
        if n_hi - n_lo != found:
            return (f"window: {found} eigenvalues found between {mu_lo / (2 * np.pi):.4g} and "
                    f"{mu_hi / (2 * np.pi):.4g} Hz, where the inertia count of the "
                    f"{'' if exact else 'nearby '}conservative problem gives {n_hi - n_lo}"), exact
        return None, exact

    def _conservative_count(self, speed):
        """(negatives, exact): negatives(μ) = the number of negative eigenvalues of the
        Hermitian Q(μ) = K_s + iμ D_s − μ² M (K_s = (K + Kᵀ)/2, D_s = (D − Dᵀ)/2; None if
        undetermined), and whether Q(μ) is the whole problem (K, M symmetric, D skew to 1e-12),
        built on the union pattern (its transpose permutation: vector operations only)."""
        pat, dm, dd, dk = self.ops.parts(speed)
        p = pat.transpose_perm
        if p is None:
            # a structurally unsymmetric pattern: the same with sparse transposes
            Tm, Td, Tk = (pat.csc(d).T.tocsc() for d in (dm, dd, dk))
            Ms, Ds, Ks = pat.csc(dm), pat.csc(dd), pat.csc(dk)
            Ksym, Dskew = (Ks + Tk) * 0.5, (Ds - Td) * 0.5
            exact = (abs(Ks - Tk).sum(0).max() <= 2e-12 * pat.norm1(dk)
                     and abs(Ds + Td).sum(0).max() <= 2e-12 * max(pat.norm1(dd), 1e-300)
                     and abs(Ms - Tm).sum(0).max() <= 2e-12 * pat.norm1(dm))
            skew = Dskew.nnz > 0 and abs(Dskew).max() > 0

            def negatives(mu):
                if mu == 0.0:
                    return negative_count(Ksym)
                if skew:
                    return negative_count(Ksym.astype(complex) + (1j * mu) * Dskew
                                           - (mu * mu) * Ms)
                return negative_count(Ksym - (mu * mu) * Ms)
            return negatives, bool(exact)
        fixed = self.ops._fixed is not None
        if fixed and self._km_symmetric is not None:
            ks, km_exact = self._km_symmetric  # K_s and the K, M symmetry: speed-independent
        else:
            ks = 0.5 * (dk + dk[p])
            km_exact = (pat.norm1(dk - ks) <= 1e-12 * pat.norm1(dk)
                        and pat.norm1(dm - dm[p]) <= 2e-12 * pat.norm1(dm))
            if fixed:
                self._km_symmetric = (ks, km_exact)
        ds = 0.5 * (dd - dd[p])
        exact = km_exact and pat.norm1(dd - ds) <= 1e-12 * max(pat.norm1(dd), 1e-300)
        skew = bool((ds != 0).any())
        kl, ku = pat.band[:2]
        banded = kl + ku <= BAND_MAX and 4 * (2 * kl + ku + 1) <= pat.n

        def negatives(mu):
            if mu == 0.0 and not self.system.speed_dependent:
                # the inertia of K_s alone: once for a speed-independent system
                if self._k_negatives is None:
                    count = band_negative_count(pat, ks) if banded else None
                    if count is None:
                        count = negative_count(pat.csc(ks), banded=banded)
                    self._k_negatives = (count,)
                return self._k_negatives[0]
            if banded:  # compiled LDLᴴ of K_s − μ²M + iμD_s (None: undecided, SuperLU decides)
                count = band_negative_count(pat, None, (ks, dm, ds, mu))
                if count is not None:
                    return count
            data = ks - (mu * mu) * dm if mu else ks
            if skew and mu:
                data = data + (1j * mu) * ds
            return negative_count(pat.csc(data), banded=banded)
        return negatives, bool(exact)

    def _eig_krylov(self, speed, n_want, k, v0=None) -> EigenPairs:
        """Eigenpairs nearest the shift, the subspace grown until at least ``n_want``
        flexible oscillating ones are among them; σ adapted once (see module doc)."""
        N = 2 * self.n
        kmax = N
        adapted = False
        while True:
            lam, Q = self._arnoldi(speed, self.sigma, k, v0)
            wref = max(float(np.abs(lam).max()) if lam.size else 0.0, abs(self.sigma),
                       self.spectral_scale(speed))
            rigid = np.abs(lam) < self.rigid_tol * wref
            flex = lam[~rigid]
            if self.user_sigma is None and flex.size and not adapted:
                # re-shift once if σ is far too small for a free-free system (rigid-body
                # modes dominate the factor) or too large for the lowest modes to come first.
                # With rigid-body modes σ = −0.3 |λ₁|: K + σ²M is singular at σ = 0, its
                # condition ~ (ω_s/σ)² limits the accuracy (measured on the free-free
                # rig_shaft_collets_reference: 3e-8 relative at −0.05 |λ₁|, 2e-9 at −0.3 |λ₁|),
                # and σ² ≪ |λ₁|² still orders the modes by |λ| (|λ − σ|² = |λ|² + σ² − 2σRe λ)
                # A floor 1e-4 ω_s (ω_s: spectral_scale) keeps that condition ≤ ~1e8 when a
                # mode comes near 0 (the nutation of a free rotor at speed: 0.3 Hz in a
                # free-free shaft at 500 rad/s, found anyway since it is nearest σ).
                l1 = float(np.abs(flex).min())
                s = abs(self.sigma)
                if l1 > 0 and ((rigid.any() and s < 0.1 * l1) or s > 0.5 * l1):
                    if rigid.any():
                        self.sigma = -max(0.3 * l1, 1e-4 * self.spectral_scale(speed))
                    else:
                        self.sigma = -0.05 * l1
                    adapted = True
                    continue
            n_cplx = int(np.sum(flex.imag > _REAL_RTOL * np.abs(flex)))
            if n_cplx >= n_want or k >= kmax:
                return EigenPairs(lam, Q, None, wref, "sparse", self.sigma)
            k = min(2 * k, kmax)

    def _arnoldi(self, speed, sigma, k, v0=None, which="LM"):
        """k eigenpairs nearest ``sigma`` (shift-invert); (λ, displacement vectors)."""
        n = self.n
        pat, dm, dd, dk = self.ops.parts(speed)
        cplx = isinstance(sigma, complex) or np.iscomplexobj(sigma)
        for attempt in range(4):
            try:
                lu = self._factor(pat, dk + sigma * dd + sigma * sigma * dm,
                                  f"speed {speed:g} rad/s")
                break
            except SingularMatrixError:
                sigma = sigma * 1.0173 + (1e-3 if sigma == 0 else 0)
        else:
            raise ConvergenceError("K + σD + σ²M is singular for every shift tried",
                                   where=f"modal at speed {speed:g} rad/s")
        full = pat.mostly_full  # a dense modal damping matrix: dense products, no CSC copies
        if self.omega0 is None:
            if full:
                rows, cols = pat.rows_cols
                on_m = dm != 0
                Mm = sp.csr_matrix((dm[on_m], (rows[on_m], cols[on_m])), shape=(n, n))
            else:
                Mm = pat.csr_stack([dm])
            # state scaling z = [q; v/ω0] with ω0 ~ the wanted |λ|, from the Rayleigh
            # quotient of two inverse iterates (it keeps the operator far less non-normal
            # than [q; v] with v ~ λq)
            x = self._rng.standard_normal(n)
            for _ in range(2):
                x = np.real(lu.solve(np.asarray(Mm @ x)))
                x /= max(np.linalg.norm(x), 1e-300)
            if full:
                rows, cols = pat.rows_cols
                xKx = np.sum(dk * x[rows] * x[cols])  # xᵀ K x on the pattern, no CSC copy
            else:
                xKx = x @ (pat.csc(dk) @ x)
            rq = abs(xKx) / max(abs(x @ (Mm @ x)), 1e-300)
            self.omega0 = max(np.sqrt(rq), abs(sigma), 1e-12) if np.isfinite(rq) else 1.0
        w0 = float(self.omega0)

        # M(v + σq) + Dq = [D + σM, ω0 M] z for z = [q; v/ω0]: one sparse product per step
        if full:
            rows, cols = pat.rows_cols
            on_m = dm != 0
            DsM = pat.dense(dd + sigma * dm)
            Mw0 = sp.csr_matrix((w0 * dm[on_m], (rows[on_m], cols[on_m])), shape=(n, n))
            MDz = lambda z: DsM @ z[:n] + Mw0 @ z[n:]
        else:
            MD = self._state_product(pat, dd + sigma * dm, w0 * dm)
            MDz = lambda z: MD @ z
        out = np.empty(2 * n, dtype=complex if cplx else float)

        def mv(z):
            wq = lu.solve(MDz(z))  # = −(displacement part)
            out[:n] = -wq
            out[n:] = (z[:n] - sigma * wq) * (1.0 / w0)
            return out

        dtype = complex if cplx else float
        warm = v0 is not None
        if v0 is None:
            v0 = self._rng.standard_normal(2 * n)
        else:
            v0 = np.concatenate([v0[:n], v0[n:] / w0])
        where = f"modal at speed {speed:g} rad/s"
        nu = None
        warm = warm and np.any(v0 != 0)
        # a band LU (Campbell): the compiled Arnoldi expansion (numba), else the Python loop
        expand = (band_arnoldi_expander(lu, MD, sigma, w0)
                  if isinstance(lu, BandLU) and not full and not cplx else None)
        if warm and not cplx and expand is None:
            # a warm start (the previous speed's vectors) without the compiled expansion:
            # ARPACK, checked by _verify, whose failure is retried cold (see _eig_sparse)
            try:
                nu, Z = arpack_eigs(mv, 2 * n, k, v0, max(self.tol, 1e-13), where=where)
            except ConvergenceError:
                v0, warm = self._rng.standard_normal(2 * n), False  # Krylov–Schur, fresh start
        if nu is None:
            # warm starts skip Krylov–Schur's verification pass: _verify's inertia count
            # checks the window, and a failure is retried cold, verified (see _eig_sparse);
            # from every pair of the previous speed they converge in one pass of 2k − 2 steps
            # when the 4 guard values (k = 2 n_want + 4) need only 1e-10 (they serve the
            # window's gap and the next start; every pair still passes _verify's 1e-8) —
            # measured on the 204-DOF rotor of benchmarks/linear.py, k = 24: 46 applications
            # a speed; all k to 1e-12 take 2k = 48 (0.1 ms more), 2k − 4 restarts
            nu, Z = krylov_schur(mv, 2 * n, k, dtype, np.asarray(v0), max(self.tol, 1e-13),
                                 where=where, rng=self._rng, expand=expand, verify=not warm,
                                 m=2 * k - 2 if warm else None,
                                 n_tight=k - 4 if warm else None)
        ok = np.abs(nu) > 1e-12 * np.abs(nu).max()  # ν ≈ 0: infinite eigenvalues
        nu, Z = nu[ok], Z[:, ok]
        lam = sigma + 1.0 / nu
        # displacement part: from v/λ where |λ| > ω0 (there the v part is the larger one)
        big = np.abs(lam) > w0
        Q = np.where(big[None, :], w0 * Z[n:] / np.where(big, lam, 1.0)[None, :], Z[:n])
        flex = np.abs(lam)[np.abs(lam) > self.rigid_tol * max(np.abs(lam).max(), abs(sigma))]
        if flex.size:
            self.omega0 = float(np.sqrt(flex.min() * flex.max()))
        return lam, Q

    def _state_product(self, pat, a, b):
        """The n × 2n CSR matrix [A, B] (``a``, ``b``: data on the pattern ``pat``), its
        structure computed once per pattern; the SAME object is refilled in place by the next
        call (no SciPy constructor checks per speed): valid until then, as _arnoldi needs."""
        n = pat.n
        if self._md_structure is None or self._md_structure[0] is not pat:
            rows, cols = pat.rows_cols
            r2, c2 = np.concatenate([rows, rows]), np.concatenate([cols, cols + n])
            order = np.lexsort((c2, r2))  # CSR order: by row, then by column
            indptr = np.zeros(n + 1, np.int64)  # int64: what the compiled expansion takes
            indptr[1:] = np.cumsum(np.bincount(r2, minlength=n))
            self._md_structure = [pat, order, c2[order].astype(np.int64), indptr, None]
        _, order, indices, indptr, A = self._md_structure
        ab = np.concatenate([a, b])
        if A is not None and A.dtype == ab.dtype:
            np.take(ab, order, out=A.data)
            return A
        A = sp.csr_matrix((ab[order], indices, indptr), shape=(n, 2 * n))
        A.has_sorted_indices = True
        self._md_structure[4] = A
        return A

    def near(self, speed: float, target: complex, starts=()) -> EigenPairs:
        """Eigenpairs nearest the complex ``target`` at ``speed``, for critical-speed
        refinement: block inverse iteration on (A − σB)⁻¹B with σ = target (one complex LU),
        started from the pencil vectors [φ; λφ] of ``starts`` = [(φ, λ), …] plus two random
        vectors, Rayleigh–Ritz every step, until the Ritz pairs nearest σ have relative
        residuals ≤ 1e-11 (at most 12 steps); pairs failing the residual check of
        :meth:`_verify` are dropped. Dense systems: a full dense solve."""
        if not self.sparse:
            return self.eig(speed, 0)
        n = self.n
        sigma = complex(target)
        pat, dm, dd, dk = self.ops.parts(speed)
        for attempt in range(4):
            try:
                lu = self._factor(pat, dk + sigma * dd + sigma * sigma * dm, f"speed {speed:g}")
                break
            except SingularMatrixError:
                sigma = sigma * (1 + 1e-7 * (attempt + 1))
        else:
            raise ConvergenceError("K + σD + σ²M is singular near the target eigenvalue",
                                   where=f"critical-speed refinement at {speed:g} rad/s")
        md = self._mass_damping_product(speed)
        w0 = max(abs(sigma), 1e-12)  # state scaling [q; v/ω0] (see _arnoldi)

        def S(Z):
            q, v = Z[:n], w0 * Z[n:]
            wq = -lu.solve(np.asarray(md(v + sigma * q, q)))
            return np.vstack([wq, (q + sigma * wq) / w0])

        cols = [np.concatenate([phi, lam * phi / w0]) for phi, lam in starts]
        cols += [self._rng.standard_normal(2 * n) + 1j * self._rng.standard_normal(2 * n)
                 for _ in range(2)]
        X, _ = np.linalg.qr(np.column_stack(cols))
        for it in range(12):
            Y = S(X)
            theta, W = np.linalg.eig(X.conj().T @ Y)
            W = W / np.linalg.norm(W, axis=0)
            R = np.linalg.norm(Y @ W - (X @ W) * theta[None, :], axis=0)
            top = np.abs(theta) >= 0.5 * np.abs(theta).max()
            if np.all(R[top] <= 1e-11 * np.abs(theta[top])):
                break
            X, _ = np.linalg.qr(Y)
        Z = X @ W
        lam = sigma + 1.0 / theta
        big = np.abs(lam) > w0
        Q = np.where(big[None, :], w0 * Z[n:] / np.where(big, lam, 1.0)[None, :], Z[:n])
        # checked like every sparse result: pairs failing the residual test are dropped (the
        # critical-speed refinement then does not find its mode and says so by falling back)
        lam, be = self._polish(speed, lam, Q, self._conservative_count(speed)[1])
        ok = be <= BACKWARD_ERROR_TOL
        lam, Q = lam[ok], Q[:, ok]
        wref = max(float(np.abs(lam).max(initial=0.0)), abs(self.sigma),
                   self.spectral_scale(speed))
        return EigenPairs(lam, Q, None, wref, "sparse")

    def left_vectors(self, speed: float, lam: np.ndarray) -> np.ndarray:
        """Left eigenvectors u (u^H(λ²M + λD + K) = 0) for given λ by inverse iteration on
        (λ²M + λD + K)^T, one LU per cluster of equal λ (a cluster gets a basis)."""
        pat, dm, dd, dk = self.ops.parts(speed)
        U = np.zeros((self.n, len(lam)), complex)
        for c in eigenvalue_clusters(lam):
            lc = lam[c].mean()
            shift = lc + 1e-9 * abs(lc) * (1 + 1j) + (1e-12 if lc == 0 else 0)
            lu = factor_general(pat, dk + shift * dd + shift * shift * dm, f"speed {speed:g}")
            W = self._rng.standard_normal((self.n, len(c))) + 0j
            for _ in range(3):
                W = lu.solve(W, trans="T")
                W, _ = np.linalg.qr(W)
            U[:, c] = np.conj(W)
        return U

    # ---------------------------------------------------------------- processed modes
    def modes(self, speed, n_modes, include_overdamped=False, e: EigenPairs | None = None) -> Modes:
        if e is None:
            e = self.eig(speed, n_modes)
        lam, Q, n_rigid, is_real, _ = self.select(e, n_modes, include_overdamped)
        lam, Q, whirl, windex = self.finish(lam, Q, is_real)
        return Modes(speed=float(speed), eigenvalues=lam, shapes=Q,
                     dofs=[(int(a), str(b)) for a, b in self.system.dofs], whirl=whirl,
                     whirl_index=windex, n_rigid=n_rigid, node_x=self.geom.node_x,
                     method=e.method)


def _same_window(e1: EigenPairs, e2: EigenPairs, n_want: int, rigid_tol: float) -> bool:
    """True if two eigen-solutions hold the same ``n_want`` lowest oscillating eigenvalues
    (relative 1e-8: far above the solver's accuracy, far below any physical distinction)."""
    def window(e):
        a = np.abs(e.lam)
        osc = (a >= rigid_tol * e.omega_ref) & (e.lam.imag > _REAL_RTOL * a)
        lam = e.lam[osc]
        return lam[np.argsort(np.abs(lam), kind="stable")][:n_want]
    w1, w2 = window(e1), window(e2)
    if len(w1) != len(w2):
        return False
    w1, w2 = np.sort_complex(w1), np.sort_complex(w2)
    return bool(np.all(np.abs(w1 - w2) <= 1e-8 * np.abs(w2)))
