"""Stability at scale: Floquet multipliers of a harmonic-balance solution from the monodromy
matrix of its linearization on a Craig–Bampton basis (seed 3.24–3.30 for the linearization;
the reduction of :func:`windmill_fe.system.reduction.craig_bampton_basis`).

Why. Hill's eigenproblem of a model with many contact DOFs is dense and large even on a
Craig–Bampton basis: the bladed disc in its casing (66 contact DOFs + 30 fixed-interface modes,
H = 3…6) gives real eigenproblems of 1 344…2 496 unknowns, 36 s per point. The monodromy matrix
of the same reduced linearization has only 2 (n_nl + m) rows and its cost is linear in the
number of time steps.

What. With T the Craig–Bampton basis (masters = the nonlinear DOFs, static constraint modes of
K(Ω) and the m lowest fixed-interface modes of (K_ss, M_ss)), M_r = Tᵀ M T, D_r, K_r alike, and
the element Jacobians J_q(t), J_v(t) acting on the master coordinates (the first n_nl reduced
coordinates are the physical nonlinear DOFs), the perturbation p = T η obeys

    M_r η'' + (D_r − J_v(t)) η' + (K_r − J_q(t)) η = 0,      x = [η; η'],  x' = A(t) x
    A(t) = [[0, I], [−M_r⁻¹ (K_r − J_q(t)), −M_r⁻¹ (D_r − J_v(t))]]

integrated over the period T_p = 2πν/Ω by 4th-order Magnus steps (the scheme of
:func:`~windmill_fe.solvers.stability.monodromy_stability`): Ω_i = h/6 (A_0 + 4 A_½ + A_1) +
h²/12 [A_1, A_0], Φ = Π exp(Ω_i), the exponentials batched, the product by pairwise reduction.
Steps on which every sampled Jacobian is zero (no contact) share one exponential exp(h A_0).
The contact steps' exponentials exp(Ω_i): scipy's expm (``propagator='expm'``, the
reference) or the scaled Padé (3,3) approximant (``'pade'``: fewer products, the critical
multipliers to ~1e-8; ``'auto'``, the default, takes it from PADE_MIN_STATES states on).
The Jacobians are sampled by the formulation's ``linearization`` on the 2·steps·ν angles
t_j = j h / 2 — a part of the period at a time when it takes ``samples=`` (at most
``STREAM_ENTRIES`` entries per part, consumed by that part's steps: :class:`_StreamedSteps`;
the whole period is never held), else in one call; ``lin=`` given: that whole-period
linearization (today's route, the reference of tests/test_stability_streamed.py). The parts
come in the element's compact form J = S + Q A + B Qᵀ where the formulation
(``linearization(…, compact=True)``) and the element (``evaluate_compact``) offer it
(``COMPACT_STREAM``): activity, the invariance decision, the Simpson integral of each step and
M_r⁻¹ J are then formed on the compact blocks, no dense (samples, n_nl, n_nl) array
(tests/test_stability_compact.py; else the dense samples, as before). Exponents
λ = log(μ)/T_p (principal branch: equal to Hill's modulo iω).

Mode count. Default: every fixed-interface mode whose frequency is below
``MODE_CUTOFF`` × the highest retained HBM frequency (at least ``MIN_MODES``): the modes above
it respond quasi-statically at the frequencies the orbit contains, and the static part is exact
in the constraint modes. ``check_modes=True`` repeats the computation with twice the modes and
raises the count until the critical multipliers (the largest |μ|) agree within
``convergence_tol`` — used by the benchmark and the tests to verify the default.
"""
from __future__ import annotations

import inspect
import warnings

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

from windmill_fe.element.compact import CompactJacobian
from windmill_fe.errors import ConvergenceError
from windmill_fe.solvers.exponents import (ADAPTIVE_H, DEFAULT_MIN_H, all_exponents_result,
                                           craig_bampton_of, is_time_invariant,
                                           time_invariant_result)
from windmill_fe.system.linalg import all_undamped_modes, single_blas

__all__ = ["reduced_monodromy_stability", "default_mode_count", "critical_multipliers",
           "REDUCED_MONODROMY_MIN_SIZE", "StepConvergenceWarning"]

#: hill_stability(method='auto') takes this route when the Craig–Bampton Hill eigenproblem of
#: the small adaptive basis (H = 3ν) would have more real unknowns than this (2 (2H+1) n_r)
REDUCED_MONODROMY_MIN_SIZE = 800
#: Magnus steps per revolution ...
STEPS = 256
#: a verdict is re-checked at doubled steps when |max Re λ − tol| · T is below this (the
#: critical multiplier within ~5 % of the stability boundary): on a kinked contact law the
#: 256-step monodromy's own error in |μ| is ~1e-3..2e-2 (docs/contact-scale.md)
STEP_CHECK_MARGIN = 0.05
#: ... doubling the steps at most this many times
STEP_CHECK_DOUBLINGS = 2
#: ... and Simpson panels per step for ∫A (the contact Jacobian jumps at every contact onset;
#: short contacts of near-grazing blades must be seen by the quadrature)
SUBSTEPS = 4
#: default modes: fixed-interface frequencies up to this multiple of the highest HBM frequency
MODE_CUTOFF = 20.0
#: ... but at least this many (when the structure has them)
MIN_MODES = 8
#: exponentials evaluated in batches of at most this many matrix entries (32 MB)
CHUNK_ENTRIES = 4_000_000
#: propagator='auto' takes the scaled Padé (3,3) step map from this many states 2 n_r on
PADE_MIN_STATES = 256
#: the scaled Padé (3,3) step propagator: scale Ω until its spectral radius is at most this
PADE_THETA = 4.0
#: ... the spectral radius estimated by this many power iterations
PADE_POWER_ITERATIONS = 32
#: the element Jacobians sampled in parts of at most this many entries each (128 MB)
STREAM_ENTRIES = 16_000_000
#: the streamed parts in the element's compact form (J = S + Q A + B Qᵀ, CompactJacobian)
#: where the formulation and the element offer it; False: the dense samples (the reference)
COMPACT_STREAM = True


def default_mode_count(M, K, nl_index, highest_frequency: float) -> int:
    """Fixed-interface modes with ω_i ≤ MODE_CUTOFF · ``highest_frequency`` [rad/s] (at least
    MIN_MODES, at most the number of linear DOFs)."""
    n = M.shape[0]
    s = np.setdiff1d(np.arange(n), np.asarray(nl_index))
    if s.size == 0:
        return 0
    K = sp.csr_matrix(K)
    M = sp.csr_matrix(M)
    # the fixed-interface ω² (massless DOFs condensed statically: they have no mode)
    w2 = all_undamped_modes(K[s][:, s], M[s][:, s], vectors=False)[0]
    k = int(np.count_nonzero(np.sqrt(np.maximum(w2, 0.0)) <= MODE_CUTOFF * highest_frequency))
    return int(min(max(k, MIN_MODES), s.size))


def critical_multipliers(result, count: int = 4) -> np.ndarray:
    """The ``count`` Floquet multipliers of largest modulus of a HillResult, in decreasing
    modulus (conjugate pairs adjacent, positive imaginary part first)."""
    mu = result.multipliers
    order = np.lexsort((-mu.imag, -np.round(np.abs(mu), 12)))
    return mu[order[:count]]


def _reduced_matrices(lin, n_modes):
    """Dense (M_r, D_r, K_r) on the Craig–Bampton basis (masters: the nonlinear DOFs)."""
    T = craig_bampton_of(lin, n_modes)
    return tuple(T.T @ (sp.csr_matrix(A) @ T) for A in (lin["M"], lin["D"], lin["K"]))


def _time_first(J):
    """(N, nl, nl) samples-first view of an element Jacobian (nl, nl, N) (a copy only when
    the samples are not contiguous blocks)."""
    Jt = np.moveaxis(J, -1, 0)
    return Jt if Jt.flags.c_contiguous else np.ascontiguousarray(Jt)


def _active_steps(Jts, steps_total, q):
    """Steps whose q + 1 samples (its ends included; sample N = sample 0) hold a nonzero
    Jacobian entry: the steps with contact. ``Jts``: samples-first Jacobians (N, nl, nl)."""
    ns = steps_total * q
    nz = np.zeros(ns, bool)
    for Jt in Jts:
        nz |= (Jt.reshape(ns, -1) != 0).any(axis=1)
    per = nz.reshape(steps_total, q)
    return per.any(axis=1) | np.roll(per[:, 0], -1)


def _apply_power(P, E0_powers, k):
    """E0^k P by the binary powers E0^(2^j) in ``E0_powers`` (extended on demand)."""
    j = 0
    while k:
        if j == len(E0_powers):
            E0_powers.append(E0_powers[-1] @ E0_powers[-1])
        if k & 1:
            P = E0_powers[j] @ P
        k >>= 1
        j += 1
    return P


def _first_order_system(lin, n_modes):
    """(A₀, M_r⁻¹, n_r, n_nl): the first-order matrix A₀ = [[0, I], [−M_r⁻¹ K_r, −M_r⁻¹ D_r]]
    of the reduced linear part (module doc)."""
    Mr, Dr, Kr = _reduced_matrices(lin, n_modes)
    r = Mr.shape[0]
    nl = len(lin["nl_index"])
    try:
        Mi = np.linalg.inv(Mr)
    except np.linalg.LinAlgError:
        raise ConvergenceError("the Craig–Bampton mass matrix is singular (massless DOFs): "
                               "use hill_stability(method='craig_bampton')",
                               "reduced monodromy") from None
    A0 = np.zeros((2 * r, 2 * r))
    A0[:r, r:] = np.eye(r)
    A0[r:, :r] = -Mi @ Kr
    A0[r:, r:] = -Mi @ Dr
    return A0, Mi, r, nl


def _commutator_of_first_order(Ab, Aa, r):
    """[A_b, A_a] = A_b A_a − A_a A_b of first-order matrices A = [[0, I], [X, Y]] (batched,
    (b, 2r, 2r)) by blocks — four r × r products instead of two 2r × 2r ones:
    [[X_a − X_b, Y_a − Y_b], [Y_b X_a − Y_a X_b, X_b − X_a + Y_b Y_a − Y_a Y_b]]; with equal
    Y blocks (∂f/∂v zero on both samples: frictionless contact) [[X_a − X_b, 0], [Y (X_a − X_b),
    X_b − X_a]]: one product."""
    Xa, Ya, Xb, Yb = Aa[:, r:, :r], Aa[:, r:, r:], Ab[:, r:, :r], Ab[:, r:, r:]
    C = np.empty_like(Aa)
    if np.array_equal(Ya, Yb):
        C[:, :r, :r] = Xa - Xb
        C[:, :r, r:] = 0.0
        np.matmul(Ya, C[:, :r, :r], out=C[:, r:, :r])
        np.negative(C[:, :r, :r], out=C[:, r:, r:])
        return C
    C[:, :r, :r] = Xa - Xb
    C[:, :r, r:] = Ya - Yb
    C[:, r:, :r] = Yb @ Xa - Ya @ Xb
    C[:, r:, r:] = Xb - Xa + Yb @ Ya - Ya @ Yb
    return C


def _simpson_weights(q):
    """Composite Simpson weights (units of the step h) on a step's q + 1 samples."""
    wS = np.ones(q + 1)
    wS[1:-1:2], wS[2:-1:2] = 4.0, 2.0
    return wS / (3.0 * q)


def _array_steps(lin, steps_total, q):
    """The contact steps of a linearization holding the whole period (nl, nl, N), as one
    (step indices in time order, their first samples, ∂f/∂q and ∂f/∂v samples-first (N, nl,
    nl)): read in place, sample N = sample 0."""
    Jut, Jvt = _time_first(lin["Ju"]), _time_first(lin["Jv"])   # (q steps, nl, nl)
    idx = np.nonzero(_active_steps((Jut, Jvt), steps_total, q))[0]
    yield idx, idx * q, Jut, Jvt


def _spectral_radius_estimate(Om, iterations=PADE_POWER_ITERATIONS):
    """max over the batch of ρ(Ω_j) estimated by power iteration, ‖Ω^k v‖^(1/k) (k =
    ``iterations``, one fixed start vector, normalized on the way): b k N² flops instead of
    an eigen-decomposition; within a few 10 % of ρ for k = 32 (a conjugate pair of the
    largest modulus makes the plain ratio oscillate, the k-th root does not)."""
    v = np.broadcast_to(np.random.default_rng(0).standard_normal(Om.shape[-1]),
                        Om.shape[:-1]).copy()
    log_growth = np.zeros(Om.shape[0])
    for _ in range(iterations):
        v = np.matmul(Om, v[:, :, None])[:, :, 0]           # batched GEMV (BLAS)
        n = np.linalg.norm(v, axis=1)
        n[n == 0] = 1.0
        log_growth += np.log(n)
        v /= n[:, None]
    return float(np.exp(log_growth / iterations).max())


def _pade33(Om):
    """exp(Ω) by the diagonal Padé (3,3) approximant with scaling and squaring, batched
    (b, N, N): X = Ω / 2^s, R(X) = Q(X)⁻¹ P(X), P(X) = I + X/2 + X²/10 + X³/120, Q(X) = P(−X),
    then s squarings; s the least with ρ(X) ≤ PADE_THETA (ρ estimated by power iteration).
    2 + s products and one LU solve, against ~12 products and one solve for scipy's expm
    (Padé 13; 85–116 ms against 60–80 ms at N = 544, s = 7). R is A-stable (|R(z)| ≤ 1 for
    Re z ≤ 0), error ≈ z⁷/100 800 per scaled step: the low modes that decide stability
    (ω h ≲ 2) exact to ~1e-10, the stiff constraint modes (ρ(Ω) up to ~240) only bounded
    (|R| = |exp| to ~1e-12, their phase off by up to ~7 %), which moves the critical μ by
    ~1e-8 (tests/test_stability_propagator.py, docs/contact-scale.md). Unscaled (s = 0, one
    LU) the critical |μ| moved by 5e-3 (the (2,2) approximant by 1.7e-2): as large as the
    scheme's own discretization error, hence the scaling."""
    rho = _spectral_radius_estimate(Om)
    if not np.isfinite(rho):
        raise ConvergenceError("a Magnus step matrix is not finite (the linearization "
                               "holds inf or NaN)", "reduced monodromy, Padé step")
    s = int(np.ceil(np.log2(rho / PADE_THETA))) if rho > PADE_THETA else 0
    X = Om * (0.5 ** s)
    X2 = X @ X
    even = X2 * 0.1
    even += np.eye(X.shape[-1])                           # I + X²/10
    odd = X @ (X2 * (1.0 / 120.0))
    odd += 0.5 * X                                        # X/2 + X³/120
    E = np.linalg.solve(even - odd, even + odd)
    for _ in range(s):
        E = E @ E
    return E


#: the step propagators of the contact steps (``propagator=``): scipy's exponential (the
#: reference) and the scaled diagonal Padé (3,3) approximant
PROPAGATORS = {"expm": sla.expm, "pade": _pade33}


def _monodromy(lin, n_modes, steps_total, substeps, contact_steps=None, propagator="expm"):
    """Φ (2 n_r, 2 n_r) of the reduced linearization over one period (module doc): the step
    exponentials of the steps with contact (batched), runs of steps without contact as binary
    powers of exp(h A_0), multiplied in time order. ``contact_steps``: an iterable of (steps,
    the index of their first samples, ∂f/∂q and ∂f/∂v samples-first) in time order, a step's
    q + 1 samples from its first on, modulo the samples held (:class:`_StreamedSteps`);
    default: ``lin``'s whole-period Jacobians in place (no copy of the (nl, nl, N) arrays).
    ``propagator``: a key of PROPAGATORS, the map Ω_i ↦ E_i of the contact steps (the
    contact-free steps always take the exact exp(h A₀))."""
    step_map = PROPAGATORS[propagator]
    A0, Mi, r, nl = _first_order_system(lin, n_modes)
    N = 2 * r
    h = 2 * np.pi / float(lin["omega"]) / steps_total
    q = 2 * int(substeps)                                    # samples per step
    wS = _simpson_weights(q)                                 # ∫ A over each step by Simpson
    Mnl = Mi[:, :nl]
    E0_powers = [sla.expm(h * A0)]
    chunk = max(1, CHUNK_ENTRIES // (4 * N * N))
    if contact_steps is None:
        contact_steps = _array_steps(lin, steps_total, q)

    def A_of(Pq, Pd):                                       # A0 + the contact part (b, N, N)
        A = np.broadcast_to(A0, (Pq.shape[0], N, N)).copy()   # from P = M_r⁻¹[:, :nl] J
        A[:, r:, :nl] += Pq
        A[:, r:, r:r + nl] += Pd
        return A
    Phi = np.eye(N)
    done = 0                                                # steps multiplied into Φ
    for steps, starts, Jut, Jvt in contact_steps:
        compact = isinstance(Jut, CompactJacobian)
        n_held = Jut.n_time if compact else Jut.shape[0]
        for first in range(0, steps.size, chunk):
            i = steps[first:first + chunk]
            samples = (starts[first:first + chunk, None] + np.arange(q + 1)) % n_held
            if compact:      # M_r⁻¹ J from the compact blocks; the end samples each once
                Aa, Ab, Om = _compact_step_matrices(A_of, Mnl, Jut, Jvt, samples, wS, h)
            else:
                Su, Sv = Jut[samples], Jvt[samples]         # (b, q + 1, nl, nl)
                Iu, Iv = np.einsum("k,bkij->bij", wS, Su), np.einsum("k,bkij->bij", wS, Sv)
                Aa = A_of(Mnl @ Su[:, 0], Mnl @ Sv[:, 0])
                Ab = A_of(Mnl @ Su[:, -1], Mnl @ Sv[:, -1])
                Om = h * A_of(Mnl @ Iu, Mnl @ Iv)
            Om += (h * h / 12) * _commutator_of_first_order(Ab, Aa, r)
            E = step_map(Om)
            for j, step in enumerate(i):
                Phi = _apply_power(Phi, E0_powers, int(step) - done)
                Phi = E[j] @ Phi
                done = int(step) + 1
    Phi = _apply_power(Phi, E0_powers, steps_total - done)
    return Phi, r - nl


def _compact_step_matrices(A_of, Mnl, Ju, Jv, samples, wS, h):
    """(A at the steps' first samples, A at their last, h A of the Simpson integral) of steps
    whose samples are ``samples`` (b, q + 1), from CompactJacobian samples Ju, Jv
    (:meth:`~windmill_fe.element.compact.CompactJacobian.left_product`: M_r⁻¹[:, :nl] J
    without the dense J; ∫J = the compact blocks weighted, :meth:`windowed_sum`); a step's
    last sample is the next one's first: each end sample's A formed once."""
    ends, inv = np.unique(samples[:, [0, -1]], return_inverse=True)
    inv = inv.reshape(-1, 2)
    Ae = A_of(Ju.take(ends).left_product(Mnl), Jv.take(ends).left_product(Mnl))
    Om = A_of(Ju.windowed_sum(samples, wS).left_product(Mnl),
              Jv.windowed_sum(samples, wS).left_product(Mnl))
    Om *= h
    return Ae[inv[:, 0]], Ae[inv[:, 1]], Om


class _StreamedSteps:
    """The contact steps of the orbit with the element Jacobians evaluated a part of the period
    at a time (``formulation.linearization(…, samples=…)``, at most ``STREAM_ENTRIES`` entries
    per Jacobian and part): iterating yields each part as :func:`_array_steps`. Why: at
    96 blades the two whole-period (N, 258, 258) arrays are 2.2 GB, and writing them into
    fresh pages cost more than evaluating them (5.0 s CPU against 2.6 s in parts).

    The time-invariance decision on the way, as is_time_invariant's full scan: once a sample
    with both Jacobians zero and one with max |J| above the round-off floor have been seen,
    the two-sample test says 'varying' (the spread of the period is at least that max |J|, and
    the floor 64 ε max(max |K|, max |J|) is below it as soon as the two-sample one is); until
    then the per-entry min, max and sum over the samples (each once) are kept for the scan
    of the whole period and its mean. ``compact``: the parts requested as CompactJacobians
    (yielded as such; max |J| by their upper bound ``sample_peaks``, a part made dense only
    for the min / max / sum while the orbit has not been seen to vary)."""

    def __init__(self, formulation, y, lam, n_time, steps_total, q, lin, compact=False):
        self.args = (formulation, y, lam, int(n_time))
        self.lin = lin                                       # its linear part (K: the floor)
        self.steps_total, self.q = int(steps_total), int(q)
        self.compact = bool(compact)                         # linearization(…, compact=True)
        nl = max(len(lin["nl_index"]), 1)
        self.per = max(1, STREAM_ENTRIES // (self.q * nl * nl))   # steps per part
        self.varying = False
        self.stats = None

    def _accumulate(self, Jts):
        new = [(J.min(axis=0), J.max(axis=0), J.sum(axis=0)) for J in Jts]
        if self.stats is None:
            self.stats = new
            return
        self.stats = [(np.minimum(a[0], b[0]), np.maximum(a[1], b[1]), a[2] + b[2])
                      for a, b in zip(self.stats, new)]

    def _decide(self, Jts, peaks, zero_seen):
        """Set ``varying`` by the two-sample test (class doc) on this part (compact samples:
        the sample of the largest peak bound, made dense)."""
        k = int(np.argmax(np.maximum(*peaks)))
        if zero_seen and max(p[k] for p in peaks) > 0:
            two = [np.stack([np.zeros_like(Jk), Jk], axis=-1)
                   for Jk in (_dense_sample(J, k) for J in Jts)]
            self.varying = not is_time_invariant(dict(self.lin, Ju=two[0], Jv=two[1]))
        if not self.varying and isinstance(Jts[0], CompactJacobian):
            # compact, no contact-free sample yet: the part's first sample against the one
            # of the largest variation bound, as a two-sample test (its spread is a lower
            # bound of the period's); spares densifying the part for the min / max / sum
            k = int(np.argmax(np.maximum(*[J.variation_peaks() for J in Jts])))
            if k:
                two = [np.moveaxis(J.take([0, k]).samples_first(), 0, -1) for J in Jts]
                self.varying = not is_time_invariant(dict(self.lin, Ju=two[0], Jv=two[1]))
        if self.varying:
            self.stats = None

    def _part(self, samples):
        """The Jacobians of these samples: samples-first dense arrays or CompactJacobians,
        with their max |J| (compact: an upper bound) and nonzero flag per sample."""
        formulation, y, lam, n_time = self.args
        kw = {"compact": True} if self.compact else {}
        part = formulation.linearization(y, lam, n_time=n_time, samples=samples, **kw)
        Ju, Jv = part["Ju"], part["Jv"]
        if isinstance(Ju, CompactJacobian) and isinstance(Jv, CompactJacobian):
            return (Ju, Jv), [J.sample_peaks() for J in (Ju, Jv)], \
                Ju.nonzero_samples() | Jv.nonzero_samples()
        Jts = (_time_first(np.asarray(Ju)), _time_first(np.asarray(Jv)))   # (n_s, nl, nl)
        flat = [J.reshape(len(samples), -1) for J in Jts]
        peaks = [np.maximum(F.max(axis=1), -F.min(axis=1)) if F.shape[1]   # max |J|
                 else np.zeros(len(samples)) for F in flat]
        return Jts, peaks, (peaks[0] > 0) | (peaks[1] > 0)

    def __iter__(self):
        n_time = self.args[3]
        q = self.q
        self.varying, self.stats = False, None
        zero_seen = False
        for s0 in range(0, self.steps_total, self.per):
            c = min(self.steps_total, s0 + self.per) - s0
            Jts, peaks, nz = self._part(np.arange(s0 * q, (s0 + c) * q + 1) % n_time)
            if not self.varying:
                zero_seen = zero_seen or not nz[:-1].all()
                self._decide(Jts, peaks, zero_seen)
            if not self.varying:      # the last sample is the next part's first: each once
                self._accumulate([_dense_samples(J)[:-1] for J in Jts])
            act = np.nonzero(nz[:-1].reshape(c, q).any(axis=1) | nz[q::q])[0]
            if act.size:
                yield s0 + act, act * q, Jts[0], Jts[1]

    def time_invariant(self) -> bool:
        """is_time_invariant of the whole period (after an iteration)."""
        if self.varying:
            return False
        (lo_u, hi_u, _), (lo_v, hi_v, _) = self.stats
        return is_time_invariant(dict(self.lin, Ju=np.stack([lo_u, hi_u], axis=-1),
                                      Jv=np.stack([lo_v, hi_v], axis=-1)))

    def mean_lin(self):
        """The linearization with the period-mean Jacobians as its one sample (invariant)."""
        n = self.args[3]
        return dict(self.lin, Ju=(self.stats[0][2] / n)[..., None],
                    Jv=(self.stats[1][2] / n)[..., None])


def _dense_sample(J, k):
    """Sample k (n, n) of samples-first Jacobians: a dense array or a CompactJacobian."""
    return J.take([k]).samples_first()[0] if isinstance(J, CompactJacobian) else J[k]


def _dense_samples(J):
    """The dense samples-first (N, n, n) of a dense array or a CompactJacobian."""
    return J.samples_first() if isinstance(J, CompactJacobian) else J


def _time_invariant(lin) -> bool:
    """:func:`~windmill_fe.solvers.exponents.is_time_invariant`, deciding first on two
    samples of ∂f/∂q (its zero-most and largest): their spread already exceeds the round-off
    floor for any orbit that leaves contact (the floor is the same: it takes the largest
    sample), so the full (nl, nl, N) scan runs only when they do not tell."""
    Ju = lin["Ju"]
    if Ju.size == 0:
        return True
    Jt = _time_first(Ju).reshape(Ju.shape[-1], -1)
    peak = np.maximum(Jt.max(axis=1), -Jt.min(axis=1))   # max |J| per sample, no |J| copy
    two = [int(np.argmin(peak)), int(np.argmax(peak))]
    if not is_time_invariant(dict(lin, Ju=Ju[..., two], Jv=lin["Jv"][..., two])):
        return False
    return is_time_invariant(lin)


@single_blas
def reduced_monodromy_stability(formulation, y, lam, *, n_modes: int | None = None,
                                steps: int = STEPS, substeps: int = SUBSTEPS,
                                tol: float | None = None,
                                check_modes: bool = False,
                                convergence_tol: float = 1e-6, lin: dict | None = None,
                                propagator: str = "auto", step_check: bool = True):
    """Floquet stability of the harmonic-balance solution y at λ from the monodromy matrix of
    its Craig–Bampton-reduced linearization (module doc). Returns a
    :class:`~windmill_fe.solvers.stability.HillResult` with ``method='reduced_monodromy'``,
    ``n_modes`` the fixed-interface modes kept, every exponent λ = log(μ)/T (H = 0); stable iff
    max Re λ < ``tol`` (default 1e-7 ω, as Hill). A time-invariant linearization (no contact
    over the orbit) is solved exactly as one QEP on the same basis. ``propagator``: the step
    map of the contact steps — 'expm' (scipy's exponential: the reference), 'pade' (the
    scaled Padé (3,3) approximant, :func:`_pade33`) or 'auto' (default: 'pade' from
    PADE_MIN_STATES states 2 n_r on, where it pays, else 'expm'). ``step_check``: a verdict
    near the boundary (|max Re λ − tol| T < STEP_CHECK_MARGIN) is recomputed at doubled steps
    until two successive step counts agree (at most STEP_CHECK_DOUBLINGS doublings; the finest
    result is returned, with a :class:`StepConvergenceWarning` when they still disagree)."""
    if propagator not in PROPAGATORS and propagator != "auto":
        raise ValueError(f"propagator must be 'auto' or one of {sorted(PROPAGATORS)}, "
                         f"not {propagator!r}")
    nu = max(int(getattr(formulation, "nu", 1) or 1), 1)
    steps_total = int(steps) * nu
    n_time = 2 * int(substeps) * steps_total
    stream = None
    lin_given = lin
    if lin is None and _samples_by_part(formulation):
        lin = formulation.linearization(y, lam, n_time=n_time, samples=[0])   # the linear part
        stream = _StreamedSteps(formulation, y, lam, n_time, steps_total, 2 * int(substeps), lin,
                                compact=COMPACT_STREAM and _takes(formulation, "compact"))
    elif lin is None:
        lin = formulation.linearization(y, lam, n_time=n_time)
    w = float(lin["omega"])
    if w <= 0:
        raise ValueError("the monodromy route needs a nonzero speed")
    nl = np.asarray(lin["nl_index"], np.int64)
    n = lin["M"].shape[0]
    if n_modes is None:
        kmax = float(np.max(getattr(formulation, "harmonics", [1])))
        n_modes = default_mode_count(lin["M"], lin["K"], nl, max(kmax, 1.0) * w)
    n_modes = int(min(n_modes, n - nl.size))

    def invariant(lin_mean):
        res = time_invariant_result(lin_mean, "craig_bampton", n_modes, w, tol)
        res.method = "reduced_monodromy"
        return res
    if stream is None and _time_invariant(lin):
        return invariant(lin)
    Tp = 2 * np.pi / w

    def result(m):
        step_map = propagator
        if step_map == "auto":
            step_map = "pade" if 2 * (nl.size + m) >= PADE_MIN_STATES else "expm"
        Phi, m = _monodromy(lin, m, steps_total, substeps, stream, step_map)
        mu = np.linalg.eigvals(Phi)
        with np.errstate(divide="ignore"):
            ex = np.log(mu.astype(complex)) / Tp
        return all_exponents_result(ex, w, tol, "reduced_monodromy", "none", n_modes=m)
    res = result(n_modes)
    # streamed: the period's min / max per entry decide as is_time_invariant's full scan
    if stream is not None and stream.time_invariant():
        return invariant(stream.mean_lin())
    if check_modes:
        res = _modes_converged(res, result, n - nl.size, convergence_tol)
    if step_check and lin_given is None:
        res = _steps_converged(res, Tp, lambda k: reduced_monodromy_stability(
            formulation, y, lam, n_modes=res.n_modes, steps=k * int(steps), substeps=substeps,
            tol=tol, propagator=propagator, step_check=False))
    return res


class StepConvergenceWarning(UserWarning):
    """The monodromy's stability verdict changed between the finest two step counts tried."""


def _steps_converged(res, Tp, at_steps):
    """``res`` or, near the stability boundary, the first of the results at 2, 4, … times the
    steps whose verdict equals the previous one's (module constants STEP_CHECK_*)."""
    k = 1
    while abs(res.max_real - res.tol) * Tp < STEP_CHECK_MARGIN and k < 2 ** STEP_CHECK_DOUBLINGS:
        k *= 2
        finer = at_steps(k)
        if finer.stable == res.stable:
            return finer
        res = finer
    else:
        if k > 1:
            warnings.warn(f"reduced monodromy: the stability verdict changed between {k // 2}x "
                          f"and {k}x the default steps (max Re λ {res.max_real:.3e} 1/s, "
                          f"tol {res.tol:.1e}); the finest is returned", StepConvergenceWarning,
                          stacklevel=3)
    return res


def _modes_converged(res, result, n_max, convergence_tol):
    """Double the fixed-interface modes until the critical multipliers change by at most
    ``convergence_tol`` (relative)."""
    while True:
        more = min(2 * max(res.n_modes, 1), n_max)
        if more <= res.n_modes:
            return res
        big = result(more)
        a, b = critical_multipliers(res), critical_multipliers(big)
        if a.size == b.size and np.max(np.abs(a - b)) <= convergence_tol * max(
                1.0, float(np.abs(b).max())):
            return big
        res = big


def _samples_by_part(formulation) -> bool:
    """Does ``formulation.linearization`` sample a part of the period (``samples=``)?"""
    return _takes(formulation, "samples")


def _takes(formulation, keyword) -> bool:
    """Does ``formulation.linearization`` take ``keyword``?"""
    try:
        return keyword in inspect.signature(formulation.linearization).parameters
    except (TypeError, ValueError):
        return False


def reduced_monodromy_pays(formulation, lam, max_size: int = 800) -> bool:
    """hill_stability(method='auto')'s switch: the Hill route would be Craig–Bampton (more
    than ``max_size`` unknowns in the full basis) and its small adaptive basis (H = 3ν, 30
    modes) would still have more than REDUCED_MONODROMY_MIN_SIZE real unknowns, at a nonzero
    speed (the period must be finite)."""
    nl = np.asarray(getattr(formulation, "nl_index", []))
    system = getattr(formulation, "system", None)
    if nl.size == 0 or system is None or not hasattr(formulation, "linearization"):
        return False
    nu = max(int(getattr(formulation, "nu", 1) or 1), 1)
    n = int(system.n)
    H = max(int(np.max(getattr(formulation, "harmonics", [1]))), DEFAULT_MIN_H * nu)
    if (2 * H + 1) * n <= max_size:
        return False
    try:
        speed = float(formulation.speed_of(lam))
    except (AttributeError, TypeError):
        return False
    nr = nl.size + min(30, n - nl.size)
    return speed > 0 and 2 * (2 * ADAPTIVE_H[0] * nu + 1) * nr > REDUCED_MONODROMY_MIN_SIZE
