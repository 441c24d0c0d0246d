"""Compiled time marching: the step loops of Newmark / generalized-α and of the explicit
fixed-step 'rk4', and the first-order right-hand side (and Jacobian) of the adaptive SciPy
methods, compiled by numba, with the contact forces and Jacobians from the elements' compiled
per-sample kernels (:mod:`windmill_fe.element.kernels`).

The algorithm is that of :mod:`windmill_fe.solvers.time` (seed 3.1–3.2, Chung & Hulbert), step
for step: the same predictor, Newton iteration with the rank-n_nl Woodbury update of the
factorised linear iteration matrix S = c_m M + c_d (C + ΩG) + c_k K, the same convergence test,
the same refresh rules of S along a speed law (stale by more than 1e-3 relative, slow
convergence, a failed iteration retried once with a fresh S), the same r_{n+1} from the balance
and the same cubic Hermite output sampling — so it gives today's answers to round-off. Only the
arithmetic moved: per step a few small dense matrix-vector products and one call of each
element kernel per Newton iteration, instead of ~40 NumPy calls on arrays of a few elements.

What stays in Python: the speed law and the unbalance forcing f_u(t) + f_0 (evaluated vectorized
for a chunk of steps before the compiled loop runs over it), output interpolation (vectorized per
chunk), and the rare step whose Newton iteration fails — handed back to the Python step of
``time._run_fixed``, which cuts it. The compiled path applies when numba is installed, the
coordinates are dense (reduced models, physical models up to ``reduction.DENSE_MAX`` DOFs), the
matrices do not depend on speed and every nonlinear element offers a kernel; otherwise the
vectorized path runs, with the same results.

Compile time: the loops and kernels are cached on disk (``cache=True``, next to the sources);
the first call in a fresh environment compiles them once (measured 22 s for generalized-α and
16 s more for rk4 on a 2-core machine at load 13; ``benchmarks/time_marching.py --cold``), later
processes load them (0.3–2 s with the numba import).
"""
from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.sparse as sp

from windmill_fe.element.kernels import compile_kernel, have_numba, jitted

__all__ = ["compiled_kernels", "fixed_step_compiled", "compiled_rhs", "run_rk4"]

CHUNK = 2048   # steps per call of the compiled loop (outputs, forcing and progress per chunk)


# ============================================================================ set-up

class _Kernels:
    """The nonlinear elements of a form as compiled kernels with packed parameters."""

    def __init__(self, form, kernels):
        prob = form.problem
        self.functions = tuple(compile_kernel(k.function) for k in kernels)
        self.fp = np.concatenate([k.fp for k in kernels] + [np.zeros(1)])
        self.ip = np.concatenate([k.ip for k in kernels] + [np.zeros(1, np.int64)])
        self.foff = np.cumsum([0] + [k.fp.size for k in kernels]).astype(np.int64)
        self.ioff = np.cumsum([0] + [k.ip.size for k in kernels]).astype(np.int64)
        pos = [np.asarray(p, np.int64) for p in prob._pos]
        self.pos = np.concatenate(pos + [np.zeros(0, np.int64)])
        self.poff = np.cumsum([0] + [p.size for p in pos]).astype(np.int64)
        self.n_loc_max = max([p.size for p in pos] + [1])


def compiled_kernels(form):
    """:class:`_Kernels` of the form's nonlinear elements, or None when the compiled path does
    not apply (no numba, an element without a kernel)."""
    if not have_numba():
        return None
    prob = form.problem
    ratio = prob.system.spool_ratio
    kernels = []
    for el in prob.elements:
        make = getattr(el, "compiled_kernel", None)
        kern = make(lambda s: ratio[s]) if callable(make) else None
        if kern is None:
            return None
        kernels.append(kern)
    if not kernels:
        return None
    return _Kernels(form, kernels)


def _law_parameters(law):
    """[kind, Ω0, Ω̇, φ0] of a :meth:`SpeedLaw.constant` (kind 0) or :meth:`SpeedLaw.ramp`
    (kind 1) — recognised as the ramp functions those build, their values read from them — or
    None (any other law: the compiled right-hand side does not apply)."""
    from windmill_fe.problem.nonlinear import Ramp

    parts = [getattr(law, k, None) for k in ("omega", "phi", "omega_dot")]
    if not all(isinstance(f, Ramp) for f in parts):
        return None
    ref = parts[0]
    if any((f.w0, f.a, f.phi0) != (ref.w0, ref.a, ref.phi0) for f in parts):
        return None
    kind = 0.0 if ref.a == 0.0 else 1.0
    return np.array([kind, ref.w0, ref.a, ref.phi0])


def _dense_linear(form):
    """(M, C, K, G, B) dense float arrays, or None for sparse or speed-dependent matrices."""
    red = form.reduced
    if red.sparse or red.speed_dependent:
        return None
    M, C, K, G = red.matrices_at(0.0)
    B = form.nl_basis
    B = B.toarray() if sp.issparse(B) else np.asarray(B, float)
    arr = lambda A: np.ascontiguousarray(A.toarray() if sp.issparse(A) else A,  # noqa: E731
                                         dtype=np.float64)
    return arr(M), arr(C), arr(K), arr(G), np.ascontiguousarray(B, dtype=np.float64)


def _signature(functions, args):
    """Explicit numba signature with the kernels as first-class functions (cacheable): a
    tuple of kernel dispatchers (converted when the loop is entered: ~70 µs, once per chunk of
    steps) or a typed List of them (:func:`_kernel_list`: ~3 µs, for per-evaluation calls)."""
    import numba
    from windmill_fe.element.kernels import kernel_signature
    if isinstance(functions, tuple):
        ktype = numba.types.UniTuple(numba.types.FunctionType(kernel_signature()),
                                     len(functions))
    else:
        ktype = numba.typeof(functions)
    return numba.types.int64(ktype, *[numba.typeof(a) for a in args])


def _kernel_list(functions):
    """The kernels as a numba typed List of first-class functions (cheap to pass per call)."""
    import numba
    from numba.typed import List
    from windmill_fe.element.kernels import kernel_signature
    out = List.empty_list(numba.types.FunctionType(kernel_signature()))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", numba.core.errors.NumbaExperimentalFeatureWarning)
        for f in functions:
            out.append(f)
    return out


def _entry(dispatcher, functions, args):
    """The compiled overload of ``dispatcher`` for the kernels and these arguments' types."""
    import numba
    sig = _signature(functions, args)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", numba.core.errors.NumbaExperimentalFeatureWarning)
        if sig.args not in dispatcher.overloads:
            dispatcher.compile(sig)
    # the overload itself: calling the dispatcher would compile another specialization for
    # the kernels' dispatcher types instead of converting them to function types
    return dispatcher.overloads[sig.args].entry_point


def _call(dispatcher, functions, *args):
    return _entry(dispatcher, functions, args)(functions, *args)


# ============================================================================ compiled pieces

@jitted
def _lu_factor(A, piv):
    """In-place LU with partial pivoting (LAPACK getf2 order); False if |u_jj| ≤ 1e-14 max."""
    n = A.shape[0]
    for j in range(n):
        p = j
        m = abs(A[j, j])
        for i in range(j + 1, n):
            if abs(A[i, j]) > m:
                m = abs(A[i, j])
                p = i
        piv[j] = p
        if p != j:
            for c in range(n):
                tmp = A[j, c]
                A[j, c] = A[p, c]
                A[p, c] = tmp
        if A[j, j] != 0.0:
            inv = 1.0 / A[j, j]
            for i in range(j + 1, n):
                A[i, j] *= inv
        for i in range(j + 1, n):
            lij = A[i, j]
            if lij != 0.0:
                for c in range(j + 1, n):
                    A[i, c] -= lij * A[j, c]
    dmin, dmax = np.inf, 0.0
    for j in range(n):
        d = abs(A[j, j])
        dmin = min(dmin, d)
        dmax = max(dmax, d)
    return n == 0 or (math.isfinite(dmax) and dmin > 1e-14 * dmax)


@jitted
def _lu_solve(LU, piv, x):
    """x ← A⁻¹ x from :func:`_lu_factor`."""
    n = LU.shape[0]
    for j in range(n):
        p = piv[j]
        if p != j:
            tmp = x[j]
            x[j] = x[p]
            x[p] = tmp
    for i in range(n):
        s = x[i]
        for c in range(i):
            s -= LU[i, c] * x[c]
        x[i] = s
    for i in range(n - 1, -1, -1):
        s = x[i]
        for c in range(i + 1, n):
            s -= LU[i, c] * x[c]
        x[i] = s / LU[i, i]


@jitted
def _matvec(A, x, out):
    n, m = A.shape
    for i in range(n):
        s = 0.0
        for j in range(m):
            s += A[i, j] * x[j]
        out[i] = s


@jitted
def _matvec_t(A, x, out):
    """out = Aᵀ x."""
    n, m = A.shape
    for j in range(m):
        out[j] = 0.0
    for i in range(n):
        xi = x[i]
        if xi != 0.0:
            for j in range(m):
                out[j] += A[i, j] * xi


@jitted
def _nl_forces(kernels, fp, foff, ip, ioff, pos, poff, qn, vn, phi, omega, jac, f, Ju, Jv,
               ul, vl, fl, Jul, Jvl):
    """Sum of every element's kernel on the nonlinear DOFs (constrained local DOFs held at 0).
    One element on exactly the nonlinear DOFs in order (the common case) writes the outputs
    directly (no slices: their reference counting costs more than a small kernel)."""
    nn = qn.size
    if len(kernels) == 1 and poff[1] == nn:
        direct = True
        for i in range(nn):
            if pos[i] != i:
                direct = False
        if direct:
            kernels[0](qn, vn, phi, omega, fp, ip, f, Ju, Jv, jac)
            return
    f[:nn] = 0.0
    if jac:
        Ju[:nn, :nn] = 0.0
        Jv[:nn, :nn] = 0.0
    for e in range(len(kernels)):
        p0, p1 = poff[e], poff[e + 1]
        nl = p1 - p0
        u_ = ul[:nl]
        v_ = vl[:nl]
        for i in range(nl):
            pi = pos[p0 + i]
            u_[i] = qn[pi] if pi >= 0 else 0.0
            v_[i] = vn[pi] if pi >= 0 else 0.0
        f_ = fl[:nl]
        Ju_ = Jul[:nl, :nl]
        Jv_ = Jvl[:nl, :nl]
        kernels[e](u_, v_, phi, omega, fp[foff[e]:foff[e + 1]], ip[ioff[e]:ioff[e + 1]], f_,
                   Ju_, Jv_, jac)
        for i in range(nl):
            pi = pos[p0 + i]
            if pi < 0:
                continue
            f[pi] += f_[i]
            if jac:
                for j in range(nl):
                    pj = pos[p0 + j]
                    if pj >= 0:
                        Ju[pi, pj] += Ju_[i, j]
                        Jv[pi, pj] += Jv_[i, j]


@jitted
def _build_iteration_matrix(M, C, K, G, B, speed, hh, am, af, g, b, LU, piv, W, BW, tmp):
    """S = c_m M + c_d (C + ΩG) + c_k K factorised into LU, W = S⁻¹ Bᵀ, BW = B W."""
    n = M.shape[0]
    cm, cd, ck = (1 - am) / (b * hh * hh), (1 - af) * g / (b * hh), (1 - af)
    for i in range(n):
        for j in range(n):
            LU[i, j] = cm * M[i, j] + cd * (C[i, j] + speed * G[i, j]) + ck * K[i, j]
    if not _lu_factor(LU, piv):
        return False
    nn = B.shape[0]
    for k in range(nn):
        for i in range(n):
            tmp[i] = B[k, i]
        _lu_solve(LU, piv, tmp)
        for i in range(n):
            W[i, k] = tmp[i]
    for i in range(nn):
        for k in range(nn):
            s = 0.0
            for j in range(n):
                s += B[i, j] * W[j, k]
            BW[i, k] = s
    return True


@jitted
def _march(kernels, fp, foff, ip, ioff, pos, poff, M, C, K, G, B, ends, t_start, speeds, phis,
           F, params, state, S_lu, S_piv, W, BW, S_info, Qout, Vout, counts):
    """Newmark / generalized-α over the steps ends[0..] from t_start (state rows q, v, a, r
    updated in place); step-end states into Qout, Vout. Returns the number of steps done (a
    smaller number than len(ends): the next step's Newton iteration failed, or S was
    singular (counts[3] = 1))."""
    n = M.shape[0]
    nn = B.shape[0]
    am, af, g, b = params[0], params[1], params[2], params[3]
    rtol, atol, newton_tol = params[4], params[5], params[6]
    max_newton = int(params[7])
    q, v, a, r = state[0], state[1], state[2], state[3]
    D = np.empty((n, n))
    q1 = np.empty(n); v1 = np.empty(n); a1 = np.empty(n); base_a = np.empty(n)
    rn = np.empty(n); R = np.empty(n); y = np.empty(n); tmp = np.empty(n); tmp2 = np.empty(n)
    qn = np.empty(nn); vn = np.empty(nn); fn = np.empty(nn); By = np.empty(nn)
    JBy = np.empty(nn); z = np.empty(nn); fnl = np.empty(n)
    Ju = np.empty((nn, nn)); Jv = np.empty((nn, nn)); J = np.empty((nn, nn))
    A = np.empty((nn, nn)); Apiv = np.empty(nn, np.int64)
    nlmax = 1
    for e in range(len(kernels)):
        nlmax = max(nlmax, poff[e + 1] - poff[e])
    ul = np.empty(nlmax); vl = np.empty(nlmax); fl = np.empty(nlmax)
    Jul = np.empty((nlmax, nlmax)); Jvl = np.empty((nlmax, nlmax))
    cur_speed = np.nan
    t = t_start
    for k in range(ends.size):
        t1 = ends[k]
        hh = t1 - t
        speed1, phi1 = speeds[k], phis[k]
        if speed1 != cur_speed:
            for i in range(n):
                for j in range(n):
                    D[i, j] = C[i, j] + speed1 * G[i, j]
            cur_speed = speed1
        S_speed = S_info[1]
        if S_info[0] == 0.0 or abs(S_speed - speed1) > 1e-3 * max(abs(speed1), 1e-300):
            if not _build_iteration_matrix(M, C, K, G, B, speed1, hh, am, af, g, b, S_lu, S_piv,
                                           W, BW, tmp):
                counts[3] = 1
                return k
            S_info[0], S_info[1], S_info[2] = 1.0, speed1, hh
            counts[2] += 1
        converged = False
        hard_fail = False
        nf0, nj0 = counts[0], counts[1]   # a failed step is redone (and counted) in Python
        for attempt in range(2):
            cu, cv = (1 - af), (1 - af) * g / (b * S_info[2])   # c_k, c_d of S's step
            c1 = 1.0 / (b * hh * hh)
            for i in range(n):
                q1[i] = q[i] + hh * v[i] + 0.5 * hh * hh * a[i]
                base_a[i] = -(q[i] + hh * v[i]) * c1 - (0.5 / b - 1.0) * a[i]
            last = np.inf
            it_done = -1
            for it in range(max_newton):
                for i in range(n):
                    a1[i] = q1[i] * c1 + base_a[i]
                    v1[i] = v[i] + hh * ((1 - g) * a[i] + g * a1[i])
                # residual r = D v + K q − f_ext − Bᵀ f_nl
                _matvec(D, v1, rn)
                _matvec(K, q1, tmp)
                for i in range(n):
                    rn[i] = rn[i] + tmp[i] - F[i, k]
                _matvec(B, q1, qn)
                _matvec(B, v1, vn)
                _nl_forces(kernels, fp, foff, ip, ioff, pos, poff, qn, vn, phi1, speed1, True,
                           fn, Ju, Jv, ul, vl, fl, Jul, Jvl)
                counts[0] += 1
                _matvec_t(B, fn, fnl)
                for i in range(n):
                    rn[i] = rn[i] - fnl[i]
                for i in range(n):
                    tmp2[i] = (1 - am) * a1[i] + am * a[i]
                _matvec(M, tmp2, R)
                finite = True
                for i in range(n):
                    R[i] = R[i] + (1 - af) * rn[i] + af * r[i]
                    if not math.isfinite(R[i]):
                        finite = False
                if not finite:
                    hard_fail = True
                    break
                # dq = S⁻¹(−R) with the Woodbury update of rank n_nl
                for i in range(n):
                    y[i] = -R[i]
                _lu_solve(S_lu, S_piv, y)
                anyJ = False
                for i in range(nn):
                    for j in range(nn):
                        J[i, j] = cu * Ju[i, j] + cv * Jv[i, j]
                        if J[i, j] != 0.0:
                            anyJ = True
                if nn and anyJ:
                    _matvec(B, y, By)
                    _matvec(J, By, JBy)
                    for i in range(nn):
                        for j in range(nn):
                            s = 0.0
                            for m in range(nn):
                                s += J[i, m] * BW[m, j]
                            A[i, j] = (1.0 if i == j else 0.0) - s
                    _lu_factor(A, Apiv)
                    for i in range(nn):
                        z[i] = JBy[i]
                    _lu_solve(A, Apiv, z)
                    _matvec(W, z, tmp)
                    for i in range(n):
                        y[i] = y[i] + tmp[i]
                counts[1] += 1
                s2 = 0.0
                for i in range(n):
                    q1[i] = q1[i] + y[i]
                    e = y[i] / (atol + rtol * abs(q1[i]))
                    s2 += e * e
                err = math.sqrt(s2 / n)
                rate = err / last if it else 1.0
                if err <= newton_tol or nn == 0 or (
                        it and rate < 0.5 and rate / (1 - rate) * err <= newton_tol):
                    it_done = it
                    break
                if not math.isfinite(err) or (it > 3 and err > 1e3 * last):
                    break
                last = err
            if it_done >= 0:
                for i in range(n):
                    a1[i] = q1[i] * c1 + base_a[i]
                    v1[i] = v[i] + hh * ((1 - g) * a[i] + g * a1[i])
                    tmp2[i] = (1 - am) * a1[i] + am * a[i]
                _matvec(M, tmp2, R)
                for i in range(n):
                    r[i] = -(R[i] + af * r[i]) / (1 - af)
                if it_done >= 4 and S_info[1] != speed1:
                    S_info[0] = 0.0
                converged = True
                break
            if not hard_fail and S_info[1] != speed1 and attempt == 0:  # stale S: refresh, retry once
                if not _build_iteration_matrix(M, C, K, G, B, speed1, hh, am, af, g, b, S_lu,
                                               S_piv, W, BW, tmp):
                    counts[3] = 1
                    return k
                S_info[0], S_info[1], S_info[2] = 1.0, speed1, hh
                counts[2] += 1
                continue
            break
        if not converged:
            counts[0], counts[1] = nf0, nj0
            return k
        for i in range(n):
            q[i] = q1[i]
            v[i] = v1[i]
            a[i] = a1[i]
            Qout[i, k] = q1[i]
            Vout[i, k] = v1[i]
        t = t1
    return ends.size


# ============================================================================ drivers

def _hermite(Q, V, te, j, t_start, ends, q_start, v_start, Qs, Vs):
    """Cubic Hermite samples te[j:] that fall in the steps (t_start, ends[0]], (ends[0],
    ends[1]], … (the rule of ``time._run_fixed``: a sample belongs to the first step whose end
    it does not pass by more than 1e-12 relative); returns the next sample index."""
    tol = 1e-12 * np.maximum(np.abs(ends), 1.0)
    jj = j + int(np.searchsorted(te[j:], ends[-1] + tol[-1], side="right"))
    if jj == j:
        return j
    ts = te[j:jj]
    k = np.searchsorted(ends + tol, ts, side="left")
    starts = np.concatenate([[t_start], ends[:-1]])
    q0 = np.concatenate([q_start[:, None], Qs[:, :-1]], axis=1)[:, k]
    v0 = np.concatenate([v_start[:, None], Vs[:, :-1]], axis=1)[:, k]
    q1, v1 = Qs[:, k], Vs[:, k]
    hh = ends[k] - starts[k]
    s = (ts - starts[k]) / hh
    h00 = 2 * s ** 3 - 3 * s ** 2 + 1; h10 = s ** 3 - 2 * s ** 2 + s
    h01 = -2 * s ** 3 + 3 * s ** 2; h11 = s ** 3 - s ** 2
    Q[:, j:jj] = q0 * h00 + v0 * (hh * h10) + q1 * h01 + v1 * (hh * h11)
    d00 = (6 * s ** 2 - 6 * s) / hh; d10 = 3 * s ** 2 - 4 * s + 1
    d01 = (-6 * s ** 2 + 6 * s) / hh; d11 = 3 * s ** 2 - 2 * s
    V[:, j:jj] = q0 * d00 + v0 * d10 + q1 * d01 + v1 * d11
    return jj


def fixed_step_compiled(form, t0, t1, q0, v0, t_eval, h, method, rho_inf, rtol, atol,
                        newton_tol, max_newton, max_cuts, bar, python_step):
    """``time._run_fixed`` by the compiled step loop: (Q, V, stats), or None when the compiled
    path does not apply (then the caller runs the vectorized path). ``python_step(t_a, t_b,
    q, v, a, r) -> (q, v, a, r, njev)`` takes over a step whose Newton iteration failed (it
    cuts the step, or raises ConvergenceError as the vectorized path does)."""
    kern = compiled_kernels(form)
    lin = _dense_linear(form) if kern is not None else None
    if lin is None:
        return None
    from windmill_fe.solvers.time import _initial_acceleration, generalized_alpha_parameters
    M, C, K, G, B = lin
    am, af, g, b = (0.0, 0.0, 0.5, 0.25) if method == "newmark" else \
        generalized_alpha_parameters(rho_inf)
    law = form.speed_law
    n = form.n
    a0, r0 = _initial_acceleration(form, t0, q0, v0)
    params = np.array([am, af, g, b, rtol, atol, newton_tol, max_newton], float)
    state = np.ascontiguousarray(np.stack([q0, v0, a0, r0]).astype(float))
    nn = B.shape[0]
    S_lu, S_piv = np.empty((n, n)), np.empty(n, np.int64)
    W, BW, S_info = np.empty((n, nn)), np.empty((nn, nn)), np.zeros(3)
    counts = np.zeros(4, np.int64)
    march = _march.dispatcher
    n_steps = int(round((t1 - t0) / h))
    te = np.asarray(t_eval, float)
    Q = np.empty((n, te.size))
    V = np.empty((n, te.size))
    j = int(np.searchsorted(te, t0 + 1e-12 * max(abs(t0), 1.0), side="right"))
    Q[:, :j] = q0[:, None]
    V[:, :j] = v0[:, None]
    njev_py = 0
    k, t_prev = 0, t0
    try:
        while k < n_steps:
            ends = t0 + (np.arange(k, min(k + CHUNK, n_steps)) + 1) * h
            m = ends.size
            speeds = np.ascontiguousarray(law.omega(ends), dtype=float)
            phis = np.ascontiguousarray(law.phi(ends), dtype=float)
            F = np.ascontiguousarray(form.external_force(ends), dtype=float)
            Qs, Vs = np.empty((n, m)), np.empty((n, m))
            q_start, v_start = state[0].copy(), state[1].copy()
            done = _call(march, kern.functions, kern.fp, kern.foff, kern.ip, kern.ioff, kern.pos,
                         kern.poff, M, C, K, G, B, ends, float(t_prev), speeds, phis, F, params,
                         state, S_lu, S_piv, W, BW, S_info, Qs, Vs, counts)
            if done < m:
                if counts[3]:
                    raise np.linalg.LinAlgError(f"Newmark iteration matrix (h = {h:.3g}): "
                                                "singular matrix")
                t_a = float(ends[done - 1]) if done else float(t_prev)
                q, v, a, r, nj = python_step(t_a, float(ends[done]), *(state[i].copy()
                                                                        for i in range(4)))
                njev_py += nj
                state[:] = np.stack([q, v, a, r])
                Qs[:, done], Vs[:, done] = q, v
                S_info[0] = 0.0          # the loop refreshes S at the next step
                m = done + 1
                ends = ends[:m]
            j = _hermite(Q, V, te, j, t_prev, ends, q_start, v_start, Qs[:, :m], Vs[:, :m])
            k += m
            t_prev = float(ends[-1])
            bar.update(t_prev)
    except KeyboardInterrupt:  # keep the samples so far, as the Python loop does
        form.nfev += int(counts[0])
        form.nlu += int(counts[2])
        return Q[:, :j], V[:, :j], _interrupted(form, t_prev, k, h, int(counts[1]) + njev_py)
    form.nfev += int(counts[0])
    form.nlu += int(counts[2])
    stats = dict(nfev=form.nfev, njev=int(counts[1]) + njev_py, nlu=form.nlu, n_steps=n_steps,
                 success=True, message=f"{n_steps} steps of {h:.4g} s")
    return Q[:, :j], V[:, :j], stats


# ============================================================================ first-order form

@jitted
def _law_at(law, t):
    """(φ, Ω, Ω̇) of a constant or ramp speed law (see :func:`_law_parameters`)."""
    if law[0] == 0.0:
        return law[3] + law[1] * t, law[1], 0.0
    return law[3] + law[1] * t + 0.5 * law[2] * t ** 2, law[1] + law[2] * t, law[2]


@jitted
def _external_force(law, t, unb, Py, Pz, f0, f):
    """f = Φᵀ(f_u(t) + f_0) as ReducedProblem.external_force; returns (φ, Ω)."""
    phi, om, od = _law_at(law, t)
    for i in range(f.size):
        f[i] = f0[i]
    for u in range(unb.shape[0]):
        ratio, phase, me = unb[u, 0], unb[u, 1], unb[u, 2]
        th = ratio * phi + phase
        w2, wd = (ratio * om) ** 2, ratio * od
        c, s = math.cos(th), math.sin(th)
        fy, fz = me * (w2 * c + wd * s), me * (w2 * s - wd * c)
        for i in range(f.size):
            f[i] += Py[u, i] * fy + Pz[u, i] * fz
    return phi, om


@jitted
def _rhs(kernels, fp, foff, ip, ioff, pos, poff, C, G, K, B, M_lu, M_piv, law, unb, Py, Pz,
         f0, D, D_speed, w1, w2, t, y, jac, out, Jout):
    """x' = [v; M⁻¹(f − D v − K q + Bᵀ f_nl)] for x = [q; v] (``out``, 2n) and, when ``jac``,
    ∂x'/∂x (``Jout``, 2n × 2n). ``D`` = C + ΩG at the speed ``D_speed`` [Ω, valid] (cached);
    ``w1``, ``w2`` work space (:func:`_rhs_work`)."""
    n = C.shape[0]
    nn = B.shape[0]
    nlmax = 1
    for e in range(len(kernels)):
        nlmax = max(nlmax, poff[e + 1] - poff[e])
    mx = max(nn, nlmax)
    f, fnl, Dv, Kq = w1[:n], w1[n:2 * n], w1[2 * n:3 * n], w1[3 * n:4 * n]
    o = 4 * n
    qn, vn, fn = w1[o:o + nn], w1[o + nn:o + 2 * nn], w1[o + 2 * nn:o + 3 * nn]
    o += 3 * nn
    ul, vl, fl = w1[o:o + nlmax], w1[o + nlmax:o + 2 * nlmax], w1[o + 2 * nlmax:o + 3 * nlmax]
    Ju, Jv = w2[:nn, :nn], w2[mx:mx + nn, :nn]
    Jul, Jvl = w2[2 * mx:2 * mx + nlmax, :nlmax], w2[3 * mx:3 * mx + nlmax, :nlmax]
    return _rhs_core(kernels, (fp, foff, ip, ioff, pos, poff), (C, G, K, B, M_lu, M_piv),
                     (law, unb, Py, Pz, f0), D, D_speed,
                     (f, fnl, Dv, Kq, qn, vn, fn, ul, vl, fl, Ju, Jv, Jul, Jvl), t, y, jac, out,
                     Jout)


@jitted.inline
def _rhs_core(kernels, packed, lin, forcing, D, D_speed, work, t, y, jac, out, Jout):
    """:func:`_rhs` on separate work arrays, the arguments grouped in tuples (inlined into the
    step loops; fewer than 30 arguments, else CPython passes them as *args, which numba's
    inliner refuses)."""
    fp, foff, ip, ioff, pos, poff = packed
    C, G, K, B, M_lu, M_piv = lin
    law, unb, Py, Pz, f0 = forcing
    f, fnl, Dv, Kq, qn, vn, fn, ul, vl, fl, Ju, Jv, Jul, Jvl = work
    n = C.shape[0]
    nn = B.shape[0]
    q, v = y[:n], y[n:]
    phi, om = _external_force(law, t, unb, Py, Pz, f0, f)
    if D_speed[0] != om or D_speed[1] == 0.0:
        for i in range(n):
            for j in range(n):
                D[i, j] = C[i, j] + om * G[i, j]
        D_speed[0], D_speed[1] = om, 1.0
    _matvec(B, q, qn)
    _matvec(B, v, vn)
    _nl_forces(kernels, fp, foff, ip, ioff, pos, poff, qn, vn, phi, om, jac, fn, Ju, Jv,
               ul, vl, fl, Jul, Jvl)
    _matvec_t(B, fn, fnl)
    _matvec(D, v, Dv)
    _matvec(K, q, Kq)
    acc = out[n:]
    for i in range(n):
        out[i] = v[i]
        acc[i] = f[i] - Dv[i] - Kq[i] + fnl[i]
    _lu_solve(M_lu, M_piv, acc)
    if not jac:
        return 0
    # ∂x'/∂x = [[0, I], M⁻¹[−K + Bᵀ Ju B, −D + Bᵀ Jv B]]
    BJu = np.zeros((nn, n)); BJv = np.zeros((nn, n))
    for i in range(nn):
        for m in range(nn):
            ju, jv = Ju[i, m], Jv[i, m]
            for j in range(n):
                BJu[i, j] += ju * B[m, j]
                BJv[i, j] += jv * B[m, j]
    col = np.empty(n)
    for j in range(2 * n):
        for i in range(n):
            Jout[i, j] = 1.0 if j == n + i else 0.0
        for i in range(n):
            if j < n:
                s = -K[i, j]
                for m in range(nn):
                    s += B[m, i] * BJu[m, j]
            else:
                s = -D[i, j - n]
                for m in range(nn):
                    s += B[m, i] * BJv[m, j - n]
            col[i] = s
        _lu_solve(M_lu, M_piv, col)
        for i in range(n):
            Jout[n + i, j] = col[i]
    return 0


def _rhs_work(n, nn, nlmax):
    """Work arrays (w1, w2) of :func:`_rhs`."""
    mx = max(nn, nlmax)
    return np.zeros(4 * n + 3 * nn + 3 * nlmax), np.zeros((4 * mx, mx))


def _first_order_setup(form):
    """(kernels, static arguments of :func:`_rhs`) or None where the compiled first-order form
    does not apply."""
    if form.massless_idx.size:
        return None
    law = _law_parameters(form.speed_law)
    kern = compiled_kernels(form) if law is not None else None
    lin = _dense_linear(form) if kern is not None else None
    if lin is None:
        return None
    M, C, K, G, B = lin
    n = form.n
    M_lu, M_piv = M.copy(), np.empty(n, np.int64)
    if not _lu_factor.dispatcher(M_lu, M_piv):
        return None
    if form._unb is None:
        form._setup_unbalance()
    (unb, Py, Pz) = form._unb
    unb = np.array(unb, float).reshape(-1, 3)
    Py = np.array(Py, float).reshape(unb.shape[0], n)
    Pz = np.array(Pz, float).reshape(unb.shape[0], n)
    f0 = np.ascontiguousarray(form._f0, dtype=float)
    static = (kern.fp, kern.foff, kern.ip, kern.ioff, kern.pos, kern.poff, C, G, K, B, M_lu,
              M_piv, law, unb, Py, Pz, f0, np.zeros((n, n)), np.zeros(2),
              *_rhs_work(n, B.shape[0], kern.n_loc_max))
    return kern, static


def compiled_rhs(form):
    """(fun(t, y), jac(t, y)) of the first-order form x = [q; v] by the compiled kernels — the
    numbers of ``form.rhs`` / ``form.rhs_jacobian`` to round-off — or None when they do not
    apply (no numba or kernels, sparse or speed-dependent matrices, massless coordinates, a
    speed law other than constant or ramp)."""
    setup = _first_order_setup(form)
    if setup is None:
        return None
    kern, static = setup
    n = form.n
    y0, out0, J0 = np.zeros(2 * n), np.zeros(2 * n), np.zeros((2 * n, 2 * n))
    fns = _kernel_list(kern.functions)
    entry = _entry(_rhs.dispatcher, fns, static + (0.0, y0, True, out0, J0))

    def fun(t, y):
        out = np.empty(2 * n)
        form.nfev += 1
        entry(fns, *static, float(t), np.ascontiguousarray(y, dtype=float), False, out, J0)
        return out

    def jac(t, y):
        out = np.empty(2 * n)
        J = np.empty((2 * n, 2 * n))
        form.nfev += 1
        form.njev += 1
        entry(fns, *static, float(t), np.ascontiguousarray(y, dtype=float), True, out, J)
        return J

    return fun, jac


# ============================================================================ explicit RK4

@jitted
def _rk4_march(kernels, fp, foff, ip, ioff, pos, poff, C, G, K, B, M_lu, M_piv, law, unb, Py,
               Pz, f0, D, D_speed, w1, w2, t_start, ends, y, Yout, J0):
    """Classical Runge–Kutta (order 4) on x' = rhs(t, x) over the steps ends[0..] from
    t_start; ``y`` (2n,) updated in place, step-end states into Yout (2n, m)."""
    m2 = y.size
    k1 = np.empty(m2); k2 = np.empty(m2); k3 = np.empty(m2); k4 = np.empty(m2)
    yt = np.empty(m2)
    n = C.shape[0]
    nn = B.shape[0]
    nlmax = 1
    for e in range(len(kernels)):
        nlmax = max(nlmax, poff[e + 1] - poff[e])
    f, fnl, Dv, Kq = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    qn, vn, fn = np.empty(nn), np.empty(nn), np.empty(nn)
    ul, vl, fl = np.empty(nlmax), np.empty(nlmax), np.empty(nlmax)
    Ju, Jv = np.empty((nn, nn)), np.empty((nn, nn))
    Jul, Jvl = np.empty((nlmax, nlmax)), np.empty((nlmax, nlmax))
    packed = (fp, foff, ip, ioff, pos, poff)
    lin = (C, G, K, B, M_lu, M_piv)
    forcing = (law, unb, Py, Pz, f0)
    work = (f, fnl, Dv, Kq, qn, vn, fn, ul, vl, fl, Ju, Jv, Jul, Jvl)
    t = t_start
    for k in range(ends.size):
        t1 = ends[k]
        h = t1 - t
        _rhs_core(kernels, packed, lin, forcing, D, D_speed, work, t, y, False, k1, J0)
        for i in range(m2):
            yt[i] = y[i] + 0.5 * h * k1[i]
        _rhs_core(kernels, packed, lin, forcing, D, D_speed, work, t + 0.5 * h, yt, False, k2, J0)
        for i in range(m2):
            yt[i] = y[i] + 0.5 * h * k2[i]
        _rhs_core(kernels, packed, lin, forcing, D, D_speed, work, t + 0.5 * h, yt, False, k3, J0)
        for i in range(m2):
            yt[i] = y[i] + h * k3[i]
        _rhs_core(kernels, packed, lin, forcing, D, D_speed, work, t1, yt, False, k4, J0)
        ok = True
        for i in range(m2):
            y[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            Yout[i, k] = y[i]
            if not math.isfinite(y[i]):
                ok = False
        if not ok:
            return k
        t = t1
    return ends.size


def _rk4_python_step(rhs, t, y, h):
    """One classical RK4 step with a Python right-hand side (the same arithmetic)."""
    k1 = rhs(t, y)
    k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = rhs(t + h, y + h * k3)
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def run_rk4(form, t0, t1, q0, v0, t_eval, h, bar, compiled=None):
    """The explicit fixed-step method 'rk4' (classical Runge–Kutta, order 4, on the first-order
    form; for non-stiff — usually reduced — problems, the counterpart of Exudyn's RK44): the
    compiled loop where it applies (see :func:`compiled_rhs`), else the same steps with
    ``form.rhs``. Outputs by cubic Hermite interpolation of (q, v) between steps, as for the
    implicit fixed-step methods. Returns (Q, V, stats); a non-finite state raises
    ConvergenceError (the step is too large for the contact stiffness)."""
    from windmill_fe.errors import ConvergenceError
    n = form.n
    na = form.mass_idx.size
    fast = None if compiled is False else _rk4_setup(form)
    if fast is None and compiled:
        raise ValueError("compiled=True: the compiled 'rk4' does not apply here (needs numba, a "
                         "kernel for every nonlinear element, dense speed-independent "
                         "matrices, no massless coordinates, a constant or ramp speed law)")
    n_steps = int(round((t1 - t0) / h))
    te = np.asarray(t_eval, float)
    Q, V = np.empty((n, te.size)), np.empty((n, te.size))
    j = int(np.searchsorted(te, t0 + 1e-12 * max(abs(t0), 1.0), side="right"))
    Q[:, :j], V[:, :j] = q0[:, None], v0[:, None]
    y = np.ascontiguousarray(form.state(q0, v0), dtype=float)
    vel = (lambda t, yy: yy[n:]) if not form.massless_idx.size else \
        (lambda t, yy: form.velocities(t, yy[:n], yy[n:]))
    k, t_prev = 0, t0
    q_prev, v_prev = q0.copy(), v0.copy()
    try:
        while k < n_steps:
            ends = t0 + (np.arange(k, min(k + CHUNK, n_steps)) + 1) * h
            m = ends.size
            Y = np.empty((n + na, m))
            if fast is not None:
                entry, fns, static = fast
                done = entry(fns, *static, float(t_prev), ends, y, Y, np.zeros((1, 1)))
                form.nfev += 4 * done
            else:
                done, tt = 0, t_prev
                for i in range(m):
                    y = _rk4_python_step(form.rhs, tt, y, float(ends[i]) - tt)
                    Y[:, i] = y
                    tt = float(ends[i])
                    done += 1
                    if not np.all(np.isfinite(y)):
                        break
            if done < m or not np.all(np.isfinite(Y[:, :m])):
                bad = float(ends[min(done, m - 1)])
                raise ConvergenceError(f"the explicit RK4 step {h:.3e} s is unstable here (the "
                                       "state became non-finite): use more steps_per_rev or an "
                                       "implicit method", f"rk4 at t = {bad:.9g} s")
            Qs = Y[:n]
            Vs = Y[n:] if not form.massless_idx.size else np.stack(
                [vel(float(ends[i]), Y[:, i]) for i in range(m)], axis=1)
            j = _hermite(Q, V, te, j, t_prev, ends, q_prev, v_prev, Qs, Vs)
            q_prev, v_prev = Qs[:, -1].copy(), Vs[:, -1].copy()
            k += m
            t_prev = float(ends[-1])
            bar.update(t_prev)
    except KeyboardInterrupt:  # keep the samples so far, as the Python loop does
        return Q[:, :j], V[:, :j], _interrupted(form, t_prev, k, h, 0)
    stats = dict(nfev=form.nfev, njev=0, nlu=0, n_steps=n_steps, success=True,
                 message=f"{n_steps} RK4 steps of {h:.4g} s")
    return Q[:, :j], V[:, :j], stats


def _interrupted(form, t, n_steps, h, njev):
    """Statistics of a march interrupted (KeyboardInterrupt: Ctrl-C, or SIGTERM under the
    ``windmill`` command) after ``n_steps`` steps of ``h`` [s], at t [s] — the samples so far
    are kept, flagged unsuccessful (the contract of ``time._run_fixed``)."""
    return dict(nfev=form.nfev, njev=njev, nlu=form.nlu, n_steps=n_steps, success=False,
                interrupted=True,
                message=f"interrupted at t = {t:.6g} s after {n_steps} steps of {h:.4g} s")


def _rk4_setup(form):
    """(entry point, kernels, static arguments) of the compiled RK4 loop, or None."""
    setup = _first_order_setup(form)
    if setup is None:
        return None
    kern, static = setup
    n = form.n
    args = static + (0.0, np.zeros(1), np.zeros(2 * n), np.zeros((2 * n, 1)), np.zeros((1, 1)))
    return _entry(_rk4_march.dispatcher, kern.functions, args), kern.functions, static
