"""Compiled time-marching kernels: the step loops of Newmark / generalized-α and of the explicit
fixed-step 'rk4', and the first-order right-hand side (and Jacobian) of the adaptive SciPy
methods, compiled by numba, with the contact forces and Jacobians from the elements' compiled
per-sample kernels (:mod:`windmill_fe.element.kernels`). Their drivers (chunks of steps, output
sampling, progress, the fall-back to Python) are in :mod:`windmill_fe.solvers.fixed_step` and
:mod:`windmill_fe.solvers.ivp`.

The algorithm is that of the Python path (:func:`windmill_fe.solvers.fixed_step.run_fixed`; seed
3.1–3.2, Chung & Hulbert), step for step: the same predictor, Newton iteration with the
rank-n_nl Woodbury update of the factorised linear iteration matrix S = c_m M + c_d (C + ΩG) +
c_k K, the same convergence test, the same refresh rules of S along a speed law (stale by more
than 1e-3 relative, slow convergence, a failed iteration retried once with a fresh S), the same
r_{n+1} from the balance — so it gives today's answers to round-off. Only the arithmetic moved:
per step a few small dense matrix-vector products and one call of each element kernel per
Newton iteration, instead of ~40 NumPy calls on arrays of a few elements.

What stays in Python: the speed law and the unbalance forcing f_u(t) + f_0 (evaluated vectorized
for a chunk of steps before the compiled loop runs over it), output interpolation (vectorized per
chunk), and the rare step whose Newton iteration fails — handed back to the Python step, which
cuts it. The compiled path applies when numba is installed, the coordinates are dense (reduced
models, physical models up to ``reduction.DENSE_MAX`` DOFs), the matrices do not depend on speed
and every nonlinear element offers a kernel; otherwise the vectorized path runs, with the same
results.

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

__all__ = ["CHUNK", "REQUIREMENTS", "compiled_kernels", "dense_linear", "call_compiled",
           "newmark_march", "compiled_rhs", "rk4_setup"]

CHUNK = 2048   # steps per call of the compiled loop (outputs, forcing and progress per chunk)
#: when the compiled path applies (the message of ``compiled=True`` where it does not)
REQUIREMENTS = ("needs numba, a kernel for every nonlinear element, dense speed-independent "
                "matrices")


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


def dense_linear(form):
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


#: compiled entry points by (dispatcher, kernels' container and count, argument kinds): the
#: numba signature of a call (typeof of ~25 arguments) costs more than a chunk of 4-DOF steps
_ENTRIES: dict = {}


def _argument_kind(a):
    """What numba's typeof of ``a`` depends on, cheaply (arrays: dtype, ndim, layout, flags)."""
    if isinstance(a, np.ndarray):
        f = a.flags
        return (a.dtype.str, a.ndim, f.c_contiguous, f.f_contiguous, f.writeable, f.aligned)
    return type(a)


def call_compiled(dispatcher, functions, *args):
    key = (id(dispatcher), type(functions), len(functions),
           tuple(_argument_kind(a) for a in args))
    entry = _ENTRIES.get(key)
    if entry is None:
        entry = _ENTRIES[key] = _entry(dispatcher, functions, args)
    return entry(functions, *args)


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
def newmark_march(kernels, fp, foff, ip, ioff, pos, poff, M, C, K, G, B, ends, t_start, speeds,
                  phis, F, params, state, S_lu, S_piv, W, BW, S_info, Qout, Vout, counts):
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
                    np.dot(J, BW, A)   # BLAS (dgemm): 34x the triple loop at n_nl = 256
                    for i in range(nn):
                        for j in range(nn):
                            A[i, j] = (1.0 if i == j else 0.0) - A[i, j]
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
    lin = dense_linear(form) if kern is not None else None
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


def rk4_setup(form):
    """(entry point, kernels, static arguments) of the compiled RK4 loop, or None."""
    setup = _first_order_setup(form)
    if setup is None:
        return None
    kern, static = setup
    n = form.n
    args = static + (0.0, np.zeros(1), np.zeros(2 * n), np.zeros((2 * n, 1)), np.zeros((1, 1)))
    return _entry(_rk4_march.dispatcher, kern.functions, args), kern.functions, static
