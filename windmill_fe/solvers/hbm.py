"""Harmonic balance with alternating frequency/time evaluation (seed 3.9–3.17).

Unknowns. A periodic response of period T = 2πν/Ω (sub-harmonic index ν, seed 3.9) is written in
the fundamental angle θ = ωt, ω = Ω/ν, over a selectable set of harmonics k (frequencies kω =
kΩ/ν; the set may skip orders, e.g. k ∈ {1, 3, 5} or, with ν = 2, every ½ EO)::

    q(t) = a_0 + Σ_{k>0} a_k cos kθ + b_k sin kθ        (complex form X_k = a_k − i b_k,
                                                          q = Re Σ X_k e^{ikθ})

The real coefficient vector is ordered harmonic-major: y = [a_0, a_{k1}, b_{k1}, a_{k2}, b_{k2}, …]
with each block the n_u values of the unknown DOFs — all DOFs (``condensed=False``) or only the
nonlinear DOFs ``problem.nl_index`` (``condensed=True``, the default). Unknowns and residual are
scaled (see *Scaling*).

Residual (3.10–3.12). Per harmonic the linear part is the dynamic stiffness
Z_k = K(Ω) − (kω)² M + ikω (C(Ω) + Ω G), in real form [[P, Q], [−Q, P]] on (a_k, b_k) with
P = Re Z_k, Q = Im Z_k::

    R(y, λ) = Λ(Ω) Y − F_ext(Ω) − F_nl(Y, Ω)                          (3.11)

F_ext: the unbalance of each spool s at harmonic k = ν |ratio_s| (``system.unbalance_amplitude``;
that k must be in the set) and the constant forces f_0 at k = 0.

Exact condensation (3.14–3.17). The linear DOFs carry no nonlinear force, so per harmonic
Ẑ_k = Z_mm − Z_ms Z_ss⁻¹ Z_sm and F̂_k = F_m − Z_ms Z_ss⁻¹ F_s reduce the balance *exactly* to the
nonlinear (master) DOFs: the condensed and the full HBM have the same solutions for any
truncation, provided every Z_ss is nonsingular (no undamped resonance of the structure with the
nonlinear DOFs held fixed at a retained frequency kω — near one the condensation is
ill-conditioned, as is the full problem if that mode is undamped there too). Each Z_ss is
factorized once per speed (FE-sized: LAPACK band LU in a reverse Cuthill–McKee order of the
linear DOFs, SuperLU if the band is wide; dense or batched for a few linear DOFs; cached for the
last few speeds; the static harmonic's K_ss once for all speeds) and reused by every residual,
Jacobian and Newton iteration at that speed; Z_ss⁻¹ [Z_sm | F_s] is solved once per speed, so
F̂ and X_s = Z_ss⁻¹ F_s − (Z_ss⁻¹ Z_sm) X_m need no further solve (in a pseudo-arclength corrector
the speed changes every iteration, and so does the factorization): :class:`windmill_fe.system.
condensation.Condensation` (also behind ``HarmonicCondensation``); small models (constant
matrices, ≤ 64 DOFs) take the dense Ω-polynomial path of :mod:`windmill_fe.solvers.hbm_small`.

AFT. q_nl(θ_j), v_nl(θ_j) = ω dq/dθ on N equally spaced angles (inverse real DFT as a matrix
product Γ⁻¹ Y), the element forces and Jacobians on the whole batch in one call of
``problem.evaluate_nl`` (reference angle φ = νθ, speed Ω), and back by the forward real DFT
(projection Γ, exact for trigonometric polynomials of degree < N/2). The Jacobian of the
nonlinear force is analytic through the AFT:

    ∂F_a/∂Y_b = Σ_j Γ_aj [∂f/∂q(θ_j) Γ⁻¹_jb + ω ∂f/∂v(θ_j) Γ'⁻¹_jb]

(Γ'⁻¹ the θ-derivative of the synthesis), assembled as one GEMM per Jacobian: the weights
W[(a, b), j] = Γ_aj Γ⁻¹_jb (n_b², N), formed once, times the samples (N, n_nl²) — no Python
loop over harmonics, samples or contact points; on 66 contact DOFs (bladed_disc_casing, H = 5)
7× faster than the FFT + Toeplitz/Hankel gather it replaced (Re/Im of Ĵ_{k−j} ± Ĵ_{k+j},
kept as :meth:`HarmonicBalance._harmonic_operator`; the gather's strided indexing is
memory-bound), equal to it to round-off (tests/test_hbm.py, tests/test_contact_scale.py).
N ≥ 2 k_max + 1 is required; the
default is the smallest power of 2 ≥ ``oversample`` · (2 k_max + 1) (``oversample`` = 4). A
non-smooth contact law (kinks at grazing) needs heavy oversampling — NLvib uses N = 1024 for
H = 21 — and the regularized ``smooth_linear`` law for Newton to converge at grazing.

∂R/∂λ. For λ = speed it is analytic in the linear part (d/dΩ of ω_k = kΩ/ν, of Ω G and of the
Ω² unbalance; a speed-dependent K(Ω), C(Ω) by a central difference of ``matrices_at``), analytic
in the velocity dependence of the nonlinear forces (v = ω dq/dθ) and by a central finite
difference (step 1e-6 max(1, |Ω|)) of the element forces in their *explicit* speed argument
(rotating offsets, friction direction) at frozen q, v, φ. For the condensed form it is the
derivative of the condensed residual, dR_m = r'_m − Z_ms Z_ss⁻¹ r'_s with r' = ∂_Ω(Z X − F)
on the expanded solution (one more solve with the cached factorization). For any other
parameter (``Parameter.element``) it is a central finite difference of the residual with step
1e-6 max(1, |λ|) (the parameter is restored afterwards).

Scaling. ``y = Y / L`` and ``R = R_phys / (L k_ref)`` with a length L and a stiffness k_ref, so
that unknowns and residual are O(1) and tolerances are relative: ``scaling='auto'`` takes L =
the smallest clearance the nonlinear elements declare (their ``clearance()`` hook,
:func:`windmill_fe.element.problem_clearance`), else the largest linear response on the nonlinear
DOFs at the reference speed, else 1; ``scaling='response'`` takes that response amplitude even
where clearances are declared (a rub far deeper than its gap, as at a fan case, is better
scaled by the response: the arclength then weighs amplitude and speed alike); k_ref = the largest diagonal entry of the static stiffness condensed onto the
nonlinear DOFs (K on them if that fails). ``scaling=None``
works in physical units (L = k_ref = 1); a float sets L; a pair sets (L, k_ref).

Newton. :meth:`HarmonicBalance.solve` runs Newton with a backtracking (Armijo) line search on
‖R‖₂ and accepts a point only when ‖R‖∞ ≤ ``tol`` (scaled units) — or, within 100 × tol, when
‖R‖∞ is at the rounding-error level of its own evaluation (:meth:`roundoff_floor`, reached on
fine FE meshes whose stiffness entries dwarf the contact's); otherwise it raises
:class:`windmill_fe.ConvergenceError` with where and why. Initial guess: the linear response
(the nonlinear forces left out). Deep in a contact range that guess can sit in the basin of a
local minimum of ‖R‖ near grazing, where Newton (and trust-region least squares alike, as
tried) stalls: start from a neighbouring solution (continuation) instead.

Excitation beyond the model's unbalance and f0: ``harmonic_forces={k: F}`` adds fixed-amplitude
harmonic forces Re(F e^{ikθ}) (a shaker, the peer benchmark's cosine force).
"""
from __future__ import annotations

import functools
import math
import threading
from collections import OrderedDict
from fractions import Fraction
from typing import Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from windmill_fe.system.condensation import (DENSE_SLAVES, Condensation, band_order, condensation_blocks,
                            partition_all)
from windmill_fe.element import problem_clearance
from windmill_fe.solvers.hbm_sparse import (SparseHarmonicJacobian, full_real_operator,
                                            plan_of, sparse_pays)
from windmill_fe.solvers.base import (OnePassFormulation, Parameter, PeriodicSolution,
                                      per_thread_attribute)
from windmill_fe.solvers.hbm_aft import AftEvaluation, RfftGather, RfftSynthesis
from windmill_fe.solvers.hbm_homotopy import NewtonStarts
from windmill_fe.solvers.hbm_sparse_branch import SparseBorderedOperator
from windmill_fe.solvers.hbm_small import real_block_operator, small_dense_linear
from windmill_fe.solvers.newton import linear_algebra_stage

__all__ = ["HarmonicBalance"]

_CACHE_SPEEDS = 4           # linear operators / factorizations kept for this many speeds
#: held while the linear DOFs are put in band order (once per formulation, whichever thread
#: comes first): the order must not change under another thread's partition
_ORDERING = threading.Lock()


class HarmonicBalance(AftEvaluation, NewtonStarts, OnePassFormulation):
    """HBM–AFT formulation of a :class:`~windmill_fe.problem.nonlinear.NonlinearProblem` (a
    :class:`~windmill_fe.solvers.base.PeriodicFormulation`).

    Threads: the per-speed linear data (factorizations), the partitions of the matrices (with
    the band operator of the linear DOFs and its work arrays), the last residual and the last
    AFT Jacobians are per thread (:meth:`thread_state`); what is built once and then only read
    (the band order of the linear DOFs, the constant matrices, the AFT weights) is shared.

    Parameters
    ----------
    problem : NonlinearProblem
    harmonics : int or sequence of int
        H (harmonics k = 0..H) or an explicit set of k ≥ 0; frequencies are kΩ/ν.
    nu : int
        Sub-harmonic index ν: period T = 2πν/Ω.
    engine_orders : sequence of float, optional
        Alternative to ``harmonics``/``nu``: the engine orders to keep (e.g. [0, 0.5, 1, 1.5]);
        ν becomes the least common denominator.
    n_time : int, optional
        AFT samples N per period (≥ 2 k_max + 1). Default: smallest power of 2 ≥
        ``oversample`` · (2 k_max + 1).
    condensed : bool
        Unknowns on the nonlinear DOFs only (exact condensation) or on all DOFs.
    parameter : Parameter
        The continuation parameter λ (default: the reference speed).
    speed : float, optional
        The speed [rad/s] for a non-speed parameter (default: the problem's speed law at t = 0).
    scaling : 'auto', 'response', None, float or (float, float)
        See the module doc.
    tol, max_iter :
        Newton tolerance on ‖R‖∞ (scaled) and iteration limit of :meth:`solve`.
    harmonic_forces : dict, optional
        Extra fixed-amplitude excitation {k: F (n,) complex}: f(t) = Re(F e^{ikΩt/ν}) on all DOFs
        (a harmonic shaker force, independent of the speed), besides the unbalance and f0.
    hill : dict, optional
        Default options of :func:`~windmill_fe.solvers.stability.hill_stability` used by
        :meth:`solution` (e.g. ``{"harmonics": 6}`` for a cheaper Hill basis than the default
        max(k_max, 6), ``{"method": "craig_bampton", "n_modes": 40}``).
    """

    method = "hbm"
    method_name = "hbm"

    def __init__(self, problem, harmonics: int | Sequence[int] = 5, nu: int = 1, *,
                 engine_orders: Sequence[float] | None = None, n_time: int | None = None,
                 oversample: float = 4.0, condensed: bool = True,
                 parameter: Parameter | None = None, speed: float | None = None,
                 scaling="auto", tol: float = 1e-10, max_iter: int = 50,
                 harmonic_forces: dict | None = None, hill: dict | None = None):
        self.problem = problem
        self.system = problem.system
        if engine_orders is not None:
            fr = [Fraction(o).limit_denominator(1000) for o in engine_orders]
            nu = math.lcm(*[f.denominator for f in fr]) if fr else 1
            harmonics = sorted({int(f * nu) for f in fr})
        if int(nu) != nu or nu < 1:
            raise ValueError(f"nu must be a positive integer, got {nu!r}")
        self.nu = int(nu)
        if np.isscalar(harmonics):
            H = int(harmonics)
            if H < 0:
                raise ValueError(f"harmonics must be >= 0, got {harmonics!r}")
            ks = np.arange(H + 1)
        else:
            ks = np.asarray(sorted(set(int(k) for k in harmonics)), dtype=np.int64)
            if ks.size == 0 or ks[0] < 0 or not np.all(np.asarray(harmonics) == np.round(
                    np.asarray(harmonics, float))):
                raise ValueError(f"harmonics must be non-negative integers, got {harmonics!r}")
        self.harmonics = ks
        kmax = int(ks.max())
        # real blocks: k = 0 -> one (constant) block; k > 0 -> cos and sin blocks
        bk, bs = [], []
        for k in ks:
            if k == 0:
                bk.append(0); bs.append(False)
            else:
                bk += [k, k]; bs += [False, True]
        self._bk = np.asarray(bk, np.int64)
        self._bsin = np.asarray(bs, bool)
        self.n_blocks = len(bk)
        # AFT grid
        nmin = 2 * kmax + 1
        if n_time is None:
            n_time = 1 << max(2, math.ceil(math.log2(max(oversample, 1.0) * nmin)))
        if n_time < nmin:
            raise ValueError(f"n_time = {n_time} < 2 k_max + 1 = {nmin}: the AFT would alias")
        self.n_time = int(n_time)
        th = 2 * np.pi * np.arange(self.n_time) / self.n_time
        self.theta = th
        self._phi = self.nu * th    # the reference angles of the AFT samples (the elements')
        kt = self._bk[None, :] * th[:, None]
        ckt, skt = np.cos(kt), np.sin(kt)   # (each once: the AFT set-up's trigonometry)
        self._Gi, self._Gd = np.where(self._bsin, skt, ckt), np.where(     # (N, n_b) each
            self._bsin, self._bk * ckt, -self._bk * skt)
        w = np.where(self._bk == 0, 1.0, 2.0) / self.n_time
        self._Gf = np.ascontiguousarray((self._Gi * w).T)                     # (n_b, N)
        self._rfft_synthesis = RfftSynthesis(self._bk, self._bsin, self.n_time)  # (the same)
        # the harmonic (Toeplitz + Hankel) operator's signed gathers from the rfft (see
        # _harmonic_operator); and the derivative map d/dθ on the input coefficients
        ka = self._bk
        self._rfft_gather = RfftGather(ka, self._bsin, self.n_time)
        partner = np.arange(self.n_blocks)
        partner[~self._bsin & (ka > 0)] += 1    # cos_k -> sin_k
        partner[self._bsin] -= 1                # sin_k -> cos_k
        self._dpartner = partner
        # d/dθ: cos kθ -> −k sin kθ, sin kθ -> k cos kθ
        self._dfactor = np.where(self._bsin, ka, -ka).astype(float)
        self._W_q = self._W_v = None    # AFT Jacobian projection weights (_aft_jacobian)
        self.sparse_plan = None         # the sparse Newton step's data (hbm_sparse.plan_of)
        # DOFs
        self.n = self.system.n
        self.nl_index = np.asarray(problem.nl_index, np.int64)
        self.n_nl = len(self.nl_index)
        self.condensed = bool(condensed) and self.n_nl > 0
        self.n_u = self.n_nl if self.condensed else self.n
        self.n_unknowns = self.n_blocks * self.n_u
        mask = np.ones(self.n, bool)
        mask[self.nl_index] = False
        self._slave = np.nonzero(mask)[0]
        self._nl_u = np.arange(self.n_nl) if self.condensed else self.nl_index
        self.parameter = parameter if parameter is not None else Parameter.speed()
        if speed is None:
            speed = float(problem.speed_law.omega(np.array([0.0]))[0])
        self.speed = float(speed)
        self.tol = float(tol)
        self.max_iter = int(max_iter)
        self._slave_ordered = False   # linear DOFs put in band (RCM) order on first use
        self._mats = None
        self._spools = self._unbalance_spools()
        self.hill_options = dict(hill or {})
        self._hforces = {}
        for k, F in (harmonic_forces or {}).items():
            F = np.asarray(F, complex).ravel()
            if int(k) not in set(self.harmonics.tolist()):
                raise ValueError(f"harmonic_forces: k = {k} is not a retained harmonic "
                                 f"{self.harmonics.tolist()}")
            if F.shape != (self.n,):
                raise ValueError(f"harmonic_forces[{k}] must have {self.n} entries, got "
                                 f"{F.shape}")
            self._hforces[int(k)] = F
        self._small = small_dense_linear(self)   # the dense path of small models, or None
        self.length_scale, self.stiffness_scale = self._scales(scaling)
        self.force_scale = self.length_scale * self.stiffness_scale

    # ------------------------------------------------------------------ per-thread state
    def new_thread_state(self):
        """The base state plus ``linear`` (per-speed linear data, the last _CACHE_SPEEDS
        speeds), ``parts`` (the constant partitions of the matrices, with the linear DOFs'
        operator and its work arrays), ``last_jac`` ((λ, Ω, Y_nl, ∂f/∂q, ∂f/∂v) of the last
        AFT Jacobian, reused by :meth:`linearization`), ``last_residual`` ((λ, y, R), reused
        by :meth:`residual_norm`) and ``homotopy_steps`` (of the last
        :meth:`contact_homotopy`)."""
        ns = super().new_thread_state()
        ns.linear = OrderedDict()
        ns.parts = None
        ns.last_jac = ns.last_residual = None
        ns.homotopy_steps = ns.homotopy_factorizations = 0
        return ns

    _cache = per_thread_attribute("linear")
    _last_jac = per_thread_attribute("last_jac")
    _last_residual = per_thread_attribute("last_residual")
    homotopy_steps = per_thread_attribute(
        "homotopy_steps", "Steps taken by the last :meth:`contact_homotopy` in this thread.")
    homotopy_factorizations = per_thread_attribute(
        "homotopy_factorizations", "Factorizations of the last :meth:`contact_homotopy`.")

    # ------------------------------------------------------------------ descriptors
    @property
    def engine_orders(self) -> np.ndarray:
        """The retained frequencies in engine orders, k/ν."""
        return self.harmonics / self.nu

    @property
    def unbalance_harmonics(self) -> list[int]:
        """The harmonics k = ν |ratio| the unbalanced spools excite (sorted; [] without
        unbalance)."""
        return sorted({k for _, k, _ in self._spools})

    def frequencies(self, speed: float) -> np.ndarray:
        """Retained frequencies kΩ/ν [rad/s]."""
        return self.harmonics * (speed / self.nu)

    def __repr__(self) -> str:
        return (f"<HarmonicBalance k={self.harmonics.tolist()} nu={self.nu} N={self.n_time} "
                f"{'condensed' if self.condensed else 'full'} n_unknowns={self.n_unknowns}>")

    def _speed_of(self, lam: float) -> float:
        return float(lam) if self.parameter.kind == "speed" else self.speed

    def speed_of(self, lam: float) -> float:
        """The reference speed Ω [rad/s] at parameter value λ (λ itself for speed
        continuation, else the fixed speed) — as :meth:`Shooting.speed_of`."""
        return self._speed_of(lam)

    def _apply(self, lam: float) -> None:
        if self.parameter.kind != "speed":
            self.parameter.apply(self.problem, float(lam))

    # ------------------------------------------------------------------ set-up helpers
    def _unbalance_spools(self):
        """[(spool, k, conj)] for the unbalanced spools: harmonic k = ν |ratio|."""
        out = []
        ratios = {}
        for u in self.system.unbalances:
            ratios[u.spool] = u.ratio
        for spool, r in ratios.items():
            kf = self.nu * abs(r)
            k = int(round(kf))
            if abs(kf - k) > 1e-9 or k not in set(self.harmonics.tolist()):
                raise ValueError(f"the unbalance of spool {spool!r} (ratio {r}) excites "
                                 f"harmonic k = nu |ratio| = {kf:g}, which is not in the "
                                 f"retained set {self.harmonics.tolist()} (nu = {self.nu})")
            out.append((spool, k, r < 0))
        f0 = self.system.f0
        if f0 is not None and np.any(f0 != 0) and 0 not in set(self.harmonics.tolist()):
            raise ValueError("the model has constant forces (f0) but harmonic k = 0 is not in "
                             "the retained set")
        return out

    def _stiffness_scale(self) -> float:
        """k_ref: the largest diagonal entry of the static stiffness condensed onto the
        nonlinear DOFs, K̂ = K_mm − K_ms K_ss⁻¹ K_sm (the stiffness the contact sees — the same
        for the full and the condensed form; a fine FE mesh has local diagonal entries orders
        above it), else of K on the nonlinear DOFs, else of K."""
        K = sp.csr_matrix(self.system.matrices_at(self.speed)[2])
        d = np.abs(K.diagonal())
        m, s = self.nl_index, self._slave
        if self.n_nl:
            try:
                Kmm = K[m][:, m].toarray()
                if s.size:
                    lu = spla.splu(sp.csc_matrix(K[s][:, s]))
                    Kmm = Kmm - K[m][:, s] @ lu.solve(K[s][:, m].toarray())
                k = float(np.abs(np.diag(Kmm)).max())
                if np.isfinite(k) and k > 0:
                    return k
            except (RuntimeError, ValueError):   # K_ss singular (free slaves)
                pass
            if d[m].max() > 0:
                return float(d[m].max())
        return float(d.max()) if d.max() > 0 else 1.0

    def _scales(self, scaling):
        if scaling is None:
            return 1.0, 1.0
        if isinstance(scaling, (tuple, list)):
            return float(scaling[0]), float(scaling[1])
        kref = self._stiffness_scale()
        if isinstance(scaling, (int, float)) and not isinstance(scaling, bool):
            return float(scaling), kref
        if scaling not in ("auto", "response"):
            raise ValueError(f"scaling must be 'auto', 'response', None, a length or (length, "
                             f"stiffness), got {scaling!r}")
        gap = problem_clearance(self.problem.elements) if scaling == "auto" else None
        if gap is not None:
            return gap, kref
        self.length_scale, self.stiffness_scale = 1.0, kref
        self.force_scale = kref
        try:
            Y = self._linear_response(self.speed)
            amp = np.abs(Y[:, self._nl_u]).max() if self.n_nl else np.abs(Y).max()
        except (np.linalg.LinAlgError, RuntimeError):  # singular static stiffness: 1
            amp = 0.0
        return (float(amp) if amp > 0 else 1.0), kref

    # ------------------------------------------------------------------ linear part
    def _blocks(self, speed, speedy):
        """Partitions (m/s) of M, D = C + ΩG, K at ``speed``; the constant ones partitioned once
        per thread (they carry the band storage and work arrays of the linear DOFs' operator,
        written in place at every factorization)."""
        dense = self._slave.size <= DENSE_SLAVES
        state = self.thread_state()
        if speedy or state.parts is None:
            mats = self.system.matrices_at(speed)
            if not dense and not self._slave_ordered:
                with _ORDERING:
                    if not self._slave_ordered:
                        # the linear DOFs in band order, once (condensation.band_order)
                        self._slave = band_order(mats, self._slave)
                        self._slave_ordered = True
            parts = partition_all(mats, self.nl_index, self._slave, dense)
            if not speedy:
                state.parts = parts
        else:
            parts = state.parts
        return condensation_blocks(parts, speed, dense)

    def _matrices(self, speed):
        """(M, D = C + ΩG, K, G) at ``speed`` as CSR (the constant parts converted once)."""
        if self.system.speed_dependent or self._mats is None:
            M, C, K, G = (A.tocsr() for A in self.system.matrices_at(speed))
            if not self.system.speed_dependent:
                self._mats = (M, C, K, G)
        else:
            M, C, K, G = self._mats
        return M, (C + speed * G).tocsr() if G.nnz else C, K, G

    def _matrix_speed_derivative(self, speed):
        """(dM, dC, dK)/dΩ of the speed-dependent parts (central difference), or None."""
        if not self.system.speed_dependent:
            return None
        h = 1e-6 * max(1.0, abs(speed))
        Mp, Cp, Kp, _ = self.system.matrices_at(speed + h)
        Mm, Cm, Km, _ = self.system.matrices_at(speed - h)
        return ((Mp - Mm) / (2 * h)).tocsr(), ((Cp - Cm) / (2 * h)).tocsr(), \
            ((Kp - Km) / (2 * h)).tocsr()

    def _external_parts(self):
        """(F0, F2) complex (n_h, n): F_k(Ω) = F0_k + Ω² F2_k at the retained harmonics (the
        unbalance ∝ Ω²; f0 and the fixed harmonic forces constant)."""
        F0, F2 = np.zeros((2, len(self.harmonics), self.n), complex)
        kpos = {int(k): i for i, k in enumerate(self.harmonics)}
        for spool, k, conj in self._spools:
            a1 = self.system.unbalance_amplitude(1.0, spool=spool)  # F(Ω) = Ω² F(1)
            F2[kpos[k]] += a1.conj() if conj else a1
        if self.system.f0 is not None and 0 in kpos:
            F0[kpos[0]] += self.system.f0
        for k, Fk in self._hforces.items():
            F0[kpos[k]] += Fk
        return F0, F2

    def _external(self, speed):
        """Complex F_k (n_h, n) and dF_k/dΩ at the retained harmonics."""
        F0, F2 = self._external_parts()
        return F0 + speed ** 2 * F2, 2 * speed * F2

    @functools.cached_property
    def _block_harmonic(self) -> np.ndarray:   # the index in ``harmonics`` of each real block
        return np.searchsorted(self.harmonics, self._bk)

    def _to_real(self, Fc):
        """Complex per-harmonic (n_h, m) -> real blocks (n_b, m): cos = Re, sin = −Im."""
        idx = self._block_harmonic
        return np.where(self._bsin[:, None], -Fc[idx].imag, Fc[idx].real)

    def _to_complex(self, Yr):
        """Real blocks (n_b, m) -> complex X_k = a_k − i b_k, (n_h, m)."""
        X = np.zeros((len(self.harmonics), Yr.shape[1]), complex)
        X.real[self._block_harmonic[~self._bsin]] = Yr[~self._bsin]
        X.imag[self._block_harmonic[self._bsin]] = -Yr[self._bsin]
        return X

    def _linear(self, speed):
        """Per-speed linear data (cached): the real operator, F_ext, and for the condensed
        form the factorized Z_ss of every harmonic."""
        key = float(speed)
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        self._cache[key] = data = (self._small.data(self, key) if self._small is not None
                                   else self._linear_data(speed))
        while len(self._cache) > _CACHE_SPEEDS:
            self._cache.popitem(last=False)
        return data

    def _linear_data(self, speed):
        """:meth:`_linear`'s data at one speed, the general (sparse / FE) path."""
        M, D, K, G = self._matrices(speed)
        dmat = self._matrix_speed_derivative(speed)
        Fc, dFc = self._external(speed)
        ws = self.frequencies(speed)
        kn = self.harmonics / self.nu
        data = dict(M=M, D=D, K=K, G=G, dmat=dmat, Fc=Fc, dFc=dFc)
        if not self.condensed:
            data["L"], data["dL"] = full_real_operator(self.harmonics, ws, kn, M, D, K, G, dmat)
            data["F"] = self._to_real(Fc).ravel()
            data["dF"] = self._to_real(dFc).ravel()
        else:
            # exact condensation per harmonic: the sparse LU of every Z_ss(kω) is computed
            # once here (per speed) and reused by every residual, Jacobian, Newton iteration,
            # expansion and speed derivative at this speed
            hc = Condensation(self._blocks(speed, dmat is not None), self.nl_index,
                               self._slave, ws, speed, F=Fc)
            Fhat = hc.force(Fc)                                   # (n_h, n_nl)
            data.update(hc=hc, Zhat=hc.Z, Fhat=Fhat)
            data["L"] = self._real_operator(hc.Z)
            data["F"] = self._to_real(Fhat).ravel()
        return data

    def _real_operator(self, Zc):
        """Dense real block operator (n_b m, n_b m) of complex per-harmonic Ẑ (n_h, m, m)
        (:func:`~windmill_fe.solvers.hbm_small.real_block_operator`)."""
        return real_block_operator(Zc, self._block_harmonic, self._bsin)

    def _linear_response(self, speed):
        """Physical coefficient blocks (n_b, n_u) of the response without nonlinear forces."""
        d = self._linear(speed)
        with linear_algebra_stage("the linear response (nonlinear forces left out, the start "
                                  "of Newton)", f"speed {speed:.6g} rad/s"):
            if self.condensed and sparse_pays(self):    # the sparse LU of the full operator
                Y = plan_of(self).linear_response(d, speed, self._to_real(d["Fc"]))
            elif self.condensed:
                Y = np.linalg.solve(d["L"], d["F"])
            else:
                Y = spla.splu(d["L"].tocsc()).solve(d["F"])
        return Y.reshape(self.n_blocks, self.n_u)

    # ------------------------------------------------------------------ protocol
    def _phys(self, y):
        y = np.asarray(y, float)
        if y.shape != (self.n_unknowns,):
            raise ValueError(f"y must have shape ({self.n_unknowns},), got {y.shape}")
        return (y * self.length_scale).reshape(self.n_blocks, self.n_u)

    def _evaluate(self, y, lam, jacobian: bool, dlam: bool, sparse: bool = False):
        """Scaled residual and, if asked, dR/dy (``sparse``: a SparseHarmonicJacobian) and
        dR/dλ."""
        self._apply(lam)
        speed = self._speed_of(lam)
        Y = self._phys(y)
        d = self._linear(speed)
        Ynl = Y if self.condensed else Y[:, self._nl_u]   # (condensed: the unknowns ARE those)
        want_ds = dlam and self.parameter.kind == "speed"
        ts = self.thread_state()   # (the per-thread attributes read once)
        if self.n_nl:
            ts.last_jac = None
            Fnl, E, dFnl = self._aft(Ynl, speed, jacobian, want_ds, sparse)
            if ts.last_jac is not None:   # keyed by λ too (a non-speed parameter)
                ts.last_jac = (float(lam),) + ts.last_jac[1:]
        else:
            Fnl, E, dFnl = np.zeros((self.n_blocks, 0)), None, None
        yv = Y.ravel()
        Rb = (d["L"] @ yv - d["F"]).reshape(self.n_blocks, self.n_u)
        Rb[:, slice(None) if self.condensed else self._nl_u] -= Fnl   # (no fancy index)
        R = Rb.ravel() / self.force_scale
        ts.last_residual = (float(lam), np.array(y, float), R)
        J = dR = None
        if jacobian and sparse and self.n_nl:
            Ju, Jv, w, c = *ts.last_jac[3:5], speed / self.nu, self.length_scale / \
                self.force_scale
            J = SparseHarmonicJacobian(plan_of(self), speed, d, Ju, Jv, w, c, lambda: (
                self._jacobian_matrix(d, self._aft_jacobian(np.asarray(Ju), np.asarray(Jv),
                                                            w)) * c))
        elif jacobian:
            J = self._jacobian_matrix(d, E) * (self.length_scale / self.force_scale)
        if dlam:
            if self.parameter.kind == "speed":
                dR = self._dR_dspeed(d, Y, dFnl, speed) / self.force_scale
            else:
                dR = self._central_dlam(y, lam)
        return R, J, dR

    def newton_evaluate(self, y, lam):
        """(R, ∂R/∂y) of a Newton step at fixed λ; ∂R/∂y a SparseHarmonicJacobian where
        :func:`~windmill_fe.solvers.hbm_sparse.sparse_pays`."""
        return self._evaluate(y, lam, True, False, sparse=sparse_pays(self))[:2]

    def arclength_operator(self, y, lam, ys, ls):
        """(R, A) for the pseudo-arclength corrector where the sparse step pays
        (:func:`~windmill_fe.solvers.hbm_sparse.sparse_pays`): A = [∂R/∂y ys, ∂R/∂λ ls] as a
        :class:`~windmill_fe.solvers.hbm_sparse_branch.SparseBorderedOperator` (the bordered
        systems by the sparse LU); None elsewhere (the Tracer's dense path)."""
        if not sparse_pays(self):
            return None
        R, J, dR = self._evaluate(y, lam, True, True, sparse=True)
        return R, SparseBorderedOperator(J, dR, ys, ls)

    def _jacobian_matrix(self, d, E):
        if self.condensed:
            return d["L"] - (E if E is not None else 0.0)
        if E is None:
            return d["L"]
        nb, n = self.n_blocks, self.n
        g = (np.arange(nb)[:, None] * n + self.nl_index[None, :]).ravel()
        r = np.repeat(g, g.size)
        c = np.tile(g, g.size)
        return (d["L"] - sp.csr_matrix((E.ravel(), (r, c)), shape=d["L"].shape)).tocsr()

    def _dR_dspeed(self, d, Y, dFnl, speed):
        nb = self.n_blocks
        if not self.condensed:
            out = (d["dL"] @ Y.ravel() - d["dF"]).reshape(nb, self.n)
        elif "small" in d:   # the dense polynomial path (solvers/hbm_small.py)
            out = self._small.dR_dspeed_real(d, Y, speed)
        else:
            # r' = ∂_Ω(Z X − F) on the expanded solution, condensed: r'_m − Z_ms Z_ss⁻¹ r'_s
            hc = d["hc"]
            X = hc.recover(self._to_complex(Y), d["Fc"])          # (n_h, n)
            M, D, G, dmat = d["M"], d["D"], d["G"], d["dmat"]
            kn = self.harmonics / self.nu
            ws = self.frequencies(speed)
            MX, DX, GX = ((A @ X.T).T for A in (M, D, G))         # rows: A x_k
            r = (-2 * (ws * kn))[:, None] * MX + 1j * (kn[:, None] * DX + ws[:, None] * GX)
            if dmat is not None:
                r = r + (dmat[2] @ X.T).T - (ws ** 2)[:, None] * (dmat[0] @ X.T).T + \
                    1j * ws[:, None] * (dmat[1] @ X.T).T
            out = self._to_real(hc.condense_rows(r - d["dFc"]))
        if dFnl is not None:
            out[:, slice(None) if self.condensed else self._nl_u] -= dFnl
        return out.ravel()

    @property
    def default_tol(self) -> float:
        """Acceptance threshold on ‖R‖₂ for drivers that use the 2-norm (continuation):
        ``tol`` · √n_unknowns, the 2-norm of a residual at ``tol`` in every entry."""
        return self.tol * math.sqrt(max(self.n_unknowns, 1))

    def initial_guess(self, lam) -> np.ndarray:
        """The linear response (nonlinear forces left out), scaled."""
        self._apply(lam)
        return self._linear_response(self._speed_of(lam)).ravel() / self.length_scale

    def roundoff_floor(self, y, lam) -> float:
        """The rounding-error level of the scaled residual at y: 2 ε max_i (|Λ| |Y| + |F|)_i
        / (L k_ref). Newton accepts a point whose ‖R‖∞ is at this floor when it is within
        100 × tol (a fine FE mesh has stiffness entries far above k_ref: its residual cannot be
        evaluated more accurately than this)."""
        self._apply(lam)
        d = self._linear(self._speed_of(lam))
        if "absL" not in d:
            d["absL"] = abs(d["L"])
        Y = np.abs(self._phys(y).ravel())
        return float(2 * np.finfo(float).eps * np.max(d["absL"] @ Y + np.abs(d["F"])) /
                     self.force_scale)

    def residual_norm(self, y, lam) -> float:
        """‖R(y, λ)‖∞ (reusing the last evaluation when it was at this very (y, λ): the
        corrector's final point, recorded by the continuation)."""
        last = self._last_residual
        if (last is not None and last[0] == float(lam) and last[1].shape == np.shape(y)
                and np.array_equal(last[1], y)):
            R = last[2]
        else:
            R = self.residual(y, lam)
        return float(np.abs(R).max())

    # ------------------------------------------------------------------ coordinates
    def _expand_complex(self, d, Y):
        """Complex harmonics X_k (n_h, n) on all DOFs from physical blocks (n_b, n_u)."""
        Xu = self._small.real_amplitudes(Y) if "small" in d else self._to_complex(Y)
        if not self.condensed:
            return Xu
        return d["hc"].recover(Xu, d["Fc"])

    def harmonics_of(self, y, lam) -> np.ndarray:
        """Complex coefficients X_k (n, n_h) on all DOFs, q(t) = Re Σ X_k e^{ikωt}."""
        self._apply(lam)
        d = self._linear(self._speed_of(lam))
        return self._expand_complex(d, self._phys(y)).T

    def pack(self, X: np.ndarray) -> np.ndarray:
        """Scaled unknowns y from complex coefficients X (n, n_h) on all DOFs (or n_u)."""
        X = np.asarray(X, complex)
        if X.shape[0] == self.n and self.condensed:
            X = X[self.nl_index]
        if X.shape != (self.n_u, len(self.harmonics)):
            raise ValueError(f"X must have shape ({self.n_u} or {self.n}, "
                             f"{len(self.harmonics)}), got {X.shape}")
        Yr = self._to_real(X.T)
        return Yr.ravel() / self.length_scale

    def time_response(self, y, lam, n_t: int | None = None):
        """(t (n_t,), q (n, n_t)) over one period on all DOFs."""
        speed = self._speed_of(lam)
        X = self.harmonics_of(y, lam)
        n_t = self.n_time if n_t is None else int(n_t)
        th = 2 * np.pi * np.arange(n_t) / n_t
        q = (X @ np.exp(1j * np.outer(self.harmonics, th))).real
        w = speed / self.nu
        t = th / w if w else th * np.nan
        return t, q

    def linearization(self, y, lam, n_time: int | None = None, samples=None,
                      compact: bool = False) -> dict:
        """What Hill's method needs at a solution: speed, base frequency ω = Ω/ν, the angles θ,
        the element Jacobians ∂f/∂q, ∂f/∂v on the nonlinear DOFs (n_nl, n_nl, N), ``nl_index``,
        M, D = C + ΩG, K (sparse). ``n_time``: N angles (default: the AFT grid); ``samples``:
        only these; ``compact`` (with ``samples``): CompactJacobians where the element has them."""
        self._apply(lam)
        speed, Y = self._speed_of(lam), self._phys(y)
        d = self._linear(speed)
        N = self.n_time if n_time is None else int(n_time)
        th = 2 * np.pi * (np.arange(N) if samples is None else np.asarray(samples)) / N
        if self.n_nl:
            last = self._last_jac
            if N == self.n_time and samples is None and last is not None and last[0] == float(lam) \
                    and last[1] == speed and np.array_equal(last[2], Y[:, self._nl_u]):
                # the Jacobians of the last AFT evaluation here (continuation's accepted iterate)
                Ju, Jv = np.asarray(last[3]), np.asarray(last[4])   # (compact: expanded)
                return dict(speed=speed, omega=speed / self.nu, theta=th, Ju=Ju, Jv=Jv,
                            nl_index=self.nl_index, M=d["M"], D=d["D"], K=d["K"], nu=self.nu)
            if N == self.n_time and samples is None:
                q, v, phi = self._nl_time(Y[:, self._nl_u], speed)
            else:
                X = self._to_complex(Y[:, self._nl_u])            # (n_h, n_nl)
                E = np.exp(1j * np.outer(self.harmonics, th))     # (n_h, N)
                q = (X.T @ E).real
                v = (X.T @ (1j * (speed / self.nu) * self.harmonics[:, None] * E)).real
                phi = self.nu * th
            _, Ju, Jv = self.problem.evaluate_nl(q, v, phi, jacobian=True, speed=speed,
                                                 compact=compact)
        else:
            Ju = Jv = np.zeros((0, 0, th.size))
        return dict(speed=speed, omega=speed / self.nu, theta=th, Ju=Ju, Jv=Jv,
                    nl_index=self.nl_index, M=d["M"], D=d["D"], K=d["K"], nu=self.nu)

    # ------------------------------------------------------------------ solutions
    def solution(self, y, lam, stability: bool = True, iterations: int = 0,
                 _residual_norm: float | None = None, **hill_options) -> PeriodicSolution:
        """The :class:`PeriodicSolution` of unknowns y at λ (q on all DOFs over one period on
        the AFT grid; harmonics X_k; Hill exponents and ``stable`` if ``stability``)."""
        lam = float(lam)
        speed = self._speed_of(lam)
        X = self.harmonics_of(y, lam)
        th, N = self.theta, self.n_time
        c = np.zeros((X.shape[0], N // 2 + 1), complex)   # Re Σ X_k e^{ikθ_j}, θ_j = 2πj/N,
        c[:, self.harmonics] = X * (0.5 * N)                # as one inverse real FFT (k < N/2;
        c[:, 0] *= 2.0                                      # irfft drops Im of the k = 0 term)
        q = np.fft.irfft(c, N, axis=1)
        w = speed / self.nu
        t = th / w if w else th * np.nan
        stable = exps = None
        if stability:
            from windmill_fe.solvers.stability import hill_stability
            hr = hill_stability(self, y, lam, **{**self.hill_options, **hill_options})
            stable, exps = hr.stable, hr.exponents
        outputs = {k: list(v) for k, v in self.system.outputs.items()}
        return PeriodicSolution(parameter=lam, speed=speed, nu=self.nu, method="hbm", t=t, q=q,
                                harmonics=X, frequencies=self.frequencies(speed), stable=stable,
                                exponents=exps, residual_norm=(self.residual_norm(y, lam)
                                                          if _residual_norm is None
                                                          else float(_residual_norm)),
                                iterations=int(iterations), outputs=outputs,
                                parameter_name=self.parameter.name)

    def solve(self, lam, y0=None, *, stability: bool = True, tol: float | None = None,
              max_iter: int | None = None, **hill_options) -> PeriodicSolution:
        """Newton solve at λ from ``y0`` (default: the linear response, then the Newton
        homotopy from it, :meth:`newton`) → PeriodicSolution.
        Raises :class:`windmill_fe.ConvergenceError` if ‖R‖∞ does not reach ``tol``.
        ``pack(solution.harmonics)`` gives the unknowns y back (e.g. to restart)."""
        y, it, ninf = self.newton(lam, y0, tol, max_iter)
        return self.solution(y, lam, stability=stability, iterations=it,
                             _residual_norm=ninf, **hill_options)
