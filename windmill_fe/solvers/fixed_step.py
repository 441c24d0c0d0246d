"""The fixed-step methods of :func:`windmill_fe.solvers.time.integrate`: implicit Newmark
(average acceleration) and generalized-α (Chung & Hulbert 1993) — the vectorized NumPy step loop
and the driver of the compiled one (:mod:`windmill_fe.solvers.marching`) — and the explicit
classical Runge–Kutta 'rk4'.

Newmark / generalized-α solve, per step, for q_{n+1} (seed 3.1–3.2):
    M[(1 − α_m) a_{n+1} + α_m a_n] + (1 − α_f) r(t_{n+1}, q_{n+1}, v_{n+1}) + α_f r_n = 0,
    r(t, q, v) = (C + ΩG) v + K q − f_u(t) − f_0 − f_nl(q, v, t)
by Newton with the elements' Jacobians: the linear part of the iteration matrix
S = c_m M + c_d (C + ΩG) + c_k K is factorised once (per step size and speed; refreshed when Ω
changes by more than 1e-3 relative during a ramp) and the nonlinear DOFs enter by a Woodbury
update of rank n_nl. Convergence: the RMS of Δq / (atol + rtol |q|) below ``newton_tol``. A
step whose Newton iteration fails is retried as two half steps, recursively up to ``max_cuts``
times; then :class:`~windmill_fe.ConvergenceError` (with the time and the residual).

Every driver returns (Q, V, stats): the samples at ``t_eval`` by cubic Hermite interpolation
between steps (:func:`~windmill_fe.solvers.integration_common.hermite_samples`) and the
statistics (nfev, njev, nlu, n_steps, success, message); an interrupt keeps the samples so far,
flagged unsuccessful.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from windmill_fe.errors import ConvergenceError
from windmill_fe.system.linalg import as_dense
from windmill_fe.progress import Progress
from windmill_fe.solvers import marching
from windmill_fe.solvers.integration_common import (balance_residual,
                                                    generalized_alpha_parameters,
                                                    hermite_samples, initial_acceleration,
                                                    interrupted_stats)
from windmill_fe.system.linalg import LU

__all__ = ["FIXED_STEP_METHODS", "run_newmark", "run_fixed", "run_fixed_compiled", "run_rk4",
           "output_buffers"]

FIXED_STEP_METHODS = ("newmark", "generalized_alpha", "rk4")

def output_buffers(t_eval, t0: float, q0, v0):
    """(t_eval array, Q, V, j): the sample arrays (n × n_samples) with the samples at t0
    (within 1e-12 relative) set to (q0, v0); j the first sample still to fill."""
    te = np.asarray(t_eval, float)
    Q = np.empty((q0.size, te.size))
    V = np.empty((q0.size, te.size))
    j = int(np.searchsorted(te, t0 + 1e-12 * max(abs(t0), 1.0), side="right"))
    Q[:, :j] = q0[:, None]
    V[:, :j] = v0[:, None]
    return te, Q, V, j


def run_newmark(form, t0, t1, q0, v0, t_eval, h, method, rho_inf, rtol, atol, newton_tol,
                max_newton, max_cuts, bar: Progress, compiled=None):
    """'newmark' | 'generalized_alpha' from t0 to t1 [s] in steps of h [s]: the compiled loop
    (``compiled`` None: where it applies; True: required, else ValueError) or the vectorized
    one (``compiled=False``); the same answers to round-off."""
    args = (form, t0, t1, q0, v0, t_eval, h, method, rho_inf, rtol, atol, newton_tol,
            max_newton, max_cuts, bar)
    if compiled is not False:
        quiet = Progress("step cut", enabled=False)

        def python_step(ta, tb, q, v, a, r):
            stats = run_fixed(form, ta, tb, q, v, np.zeros(0), tb - ta, *args[7:14], quiet,
                              start=(a, r))[2]
            if stats.get("interrupted"):  # keep the compiled loop's samples so far
                raise KeyboardInterrupt
            return stats["state"]

        out = run_fixed_compiled(*args, python_step=python_step)
        if out is not None:
            return out
        if compiled:
            raise ValueError(f"compiled=True: the compiled path does not apply here "
                             f"({marching.REQUIREMENTS})")
    return run_fixed(*args)


# ---------------------------------------------------------------------------- NumPy path

class _IterationMatrix:
    """S = c_m M + c_d D + c_k K (factorised) and the Woodbury data for the rank-n_nl update
    S − Φ_nlᵀ J Φ_nl."""

    def __init__(self, form, h, am, af, g, b, speed):
        self.h, self.speed = h, speed
        D, K = form.linear_at(speed)
        M = form.reduced.M if not form.reduced.speed_dependent else \
            form.reduced.matrices_at(speed)[0]
        cm, cd, ck = (1 - am) / (b * h * h), (1 - af) * g / (b * h), (1 - af)
        S = cm * M + cd * D + ck * K
        self.lu = LU(sp.csc_matrix(S) if sp.issparse(S) else S,
                      f"Newmark iteration matrix (h = {h:.3g})")
        form.nlu += 1
        B = form.nl_basis
        if form.n_nl:
            Bt = as_dense(B.T) if sp.issparse(B) else B.T
            self.W = self.lu.solve(Bt)                   # S⁻¹ Φ_nlᵀ  (n × n_nl)
            self.BW = np.asarray(B @ self.W)             # Φ_nl S⁻¹ Φ_nlᵀ
        self.cu, self.cv = ck, cd  # J_eff = c_k Ju + c_d Jv

    def solve(self, form, rhs, Ju, Jv):
        y = self.lu.solve(rhs)
        if not form.n_nl:
            return y
        J = self.cu * Ju + self.cv * Jv
        if not np.any(J):
            return y
        By = np.asarray(form.nl_basis @ y).ravel()
        A = np.eye(J.shape[0]) - J @ self.BW
        return y + self.W @ np.linalg.solve(A, J @ By)


class _StepFail(Exception):
    def __init__(self, t, residual):
        self.t, self.residual = t, residual


def run_fixed(form, t0, t1, q0, v0, t_eval, h, method, rho_inf, rtol, atol, newton_tol,
              max_newton, max_cuts, bar: Progress, start=None):
    """The vectorized step loop of Newmark / generalized-α (``start``: (a0, r0) of a state
    carried over instead of the initial acceleration); stats["state"] = (q, v, a, r, njev) at
    t1."""
    am, af, g, b = (0.0, 0.0, 0.5, 0.25) if method == "newmark" else \
        generalized_alpha_parameters(rho_inf)
    law = form.speed_law
    M = form.reduced.M

    def lin(t):
        speed = float(law.omega(np.array([t]))[0])
        D, K = form.linear_at(speed)
        return speed, D, K

    a0, r0 = initial_acceleration(form, t0, q0, v0) if start is None else start
    mats: dict = {}  # iteration matrices per step size (cuts use smaller ones)

    def iteration_matrix(hh, speed):
        key = float(f"{hh:.10g}")
        S = mats.get(key)
        stale = S is not None and abs(S.speed - speed) > 1e-3 * max(abs(speed), 1e-300)
        if S is None or stale:
            S = _IterationMatrix(form, hh, am, af, g, b, speed)
            mats[key] = S
        return S

    stats = dict(nfev=0, njev=0, nlu=0, n_steps=0)

    def step(t, q, v, a, r, hh, retry=True):
        """One step of size hh from t; returns (q1, v1, a1, r1) or raises _StepFail."""
        t1_ = t + hh
        speed1, D1, K1 = lin(t1_)
        tt = np.array([t1_])
        phi1 = law.phi(tt)
        fext = form.external_force(t1_)[:, 0]
        S = iteration_matrix(hh, speed1)
        q1 = q + hh * v + 0.5 * hh * hh * a
        c1 = 1.0 / (b * hh * hh)
        base_a = -(q + hh * v) * c1 - (0.5 / b - 1.0) * a
        last = np.inf
        for it in range(max_newton):
            a1 = q1 * c1 + base_a
            v1 = v + hh * ((1 - g) * a + g * a1)
            rn, Ju, Jv = balance_residual(form, q1, v1, speed1, phi1, D1, K1, fext,
                                          jacobian=True)
            R = M @ ((1 - am) * a1 + am * a) + (1 - af) * rn + af * r
            if not np.all(np.isfinite(R)):
                raise _StepFail(t1_, np.inf)
            dq = S.solve(form, -R, Ju, Jv)
            stats["njev"] += 1
            q1 = q1 + dq
            err = np.sqrt(np.mean((dq / (atol + rtol * np.abs(q1))) ** 2))
            rate = err / last if it else 1.0
            if err <= newton_tol or not form.n_nl or (
                    it and rate < 0.5 and rate / (1 - rate) * err <= newton_tol):
                a1 = q1 * c1 + base_a
                v1 = v + hh * ((1 - g) * a + g * a1)
                # r_{n+1} from the balance itself (no extra force evaluation)
                r1 = -(M @ ((1 - am) * a1 + am * a) + af * r) / (1 - af)
                if it >= 4 and S.speed != speed1:  # slow convergence: refresh the matrix
                    mats.pop(float(f"{hh:.10g}"), None)
                return q1, v1, a1, r1
            if not np.isfinite(err) or (it > 3 and err > 1e3 * last):
                break
            last = err
        if S.speed != speed1 and retry:  # stale iteration matrix: refresh and retry once
            mats.pop(float(f"{hh:.10g}"), None)
            return step(t, q, v, a, r, hh, retry=False)
        raise _StepFail(t1_, float(np.linalg.norm(R)))

    def advance(t, q, v, a, r, hh, depth):
        try:
            return step(t, q, v, a, r, hh)
        except _StepFail as fail:
            if depth >= max_cuts:
                raise ConvergenceError(
                    f"Newton did not converge (residual norm {fail.residual:.3e}) after "
                    f"{max_cuts} step cuts (step {hh:.3e} s)",
                    f"{method} at t = {fail.t:.9g} s") from None
            half = 0.5 * hh
            s1 = advance(t, q, v, a, r, half, depth + 1)
            return advance(t + half, *s1, half, depth + 1)

    # the step loop (the only Python loop over time)
    n_steps = int(round((t1 - t0) / h))
    te, Q, V, j = output_buffers(t_eval, t0, q0, v0)
    t, q, v, a, r = t0, q0, v0, a0, r0
    try:
        for k in range(n_steps):
            tn1 = t0 + (k + 1) * h
            q1, v1, a1, r1 = advance(t, q, v, a, r, tn1 - t, 0)
            stats["n_steps"] += 1
            j = hermite_samples(Q, V, te, j, t, np.array([tn1]), q, v, q1[:, None],
                                v1[:, None])
            t, q, v, a, r = tn1, q1, v1, a1, r1
            if k % 64 == 0:
                bar.update(t)
    except KeyboardInterrupt:  # keep the samples so far (a partial, unsuccessful result)
        return Q[:, :j], V[:, :j], interrupted_stats(form, t, stats["n_steps"], h,
                                                     stats["njev"])
    stats.update(nfev=form.nfev, nlu=form.nlu, success=True,
                 message=f"{stats['n_steps']} steps of {h:.4g} s",
                 state=(q, v, a, r, stats["njev"]))
    return Q[:, :j], V[:, :j], stats


# ---------------------------------------------------------------------------- compiled loop

def run_fixed_compiled(form, t0, t1, q0, v0, t_eval, h, method, rho_inf, rtol, atol,
                       newton_tol, max_newton, max_cuts, bar: Progress, python_step):
    """:func:`run_fixed` by the compiled step loop (:func:`marching.newmark_march`, chunks of
    ``marching.CHUNK`` steps): (Q, V, stats), or None when the compiled path does not apply
    (then the caller runs the vectorized path). ``python_step(t_a, t_b, q, v, a, r) -> (q, v,
    a, r, njev)`` takes over a step whose Newton iteration failed (it cuts the step, or raises
    ConvergenceError as the vectorized path does)."""
    kern = marching.compiled_kernels(form)
    lin = marching.dense_linear(form) if kern is not None else None
    if lin is None:
        return None
    M, C, K, G, B = lin
    am, af, g, b = (0.0, 0.0, 0.5, 0.25) if method == "newmark" else \
        generalized_alpha_parameters(rho_inf)
    law = form.speed_law
    n = form.n
    a0, r0 = initial_acceleration(form, t0, q0, v0)
    params = np.array([am, af, g, b, rtol, atol, newton_tol, max_newton], float)
    state = np.ascontiguousarray(np.stack([q0, v0, a0, r0]).astype(float))
    nn = B.shape[0]
    S_lu, S_piv = np.empty((n, n)), np.empty(n, np.int64)
    W, BW, S_info = np.empty((n, nn)), np.empty((nn, nn)), np.zeros(3)
    counts = np.zeros(4, np.int64)
    march = marching.newmark_march.dispatcher
    n_steps = int(round((t1 - t0) / h))
    te, Q, V, j = output_buffers(t_eval, t0, q0, v0)
    njev_py = 0
    k, t_prev = 0, t0
    try:
        while k < n_steps:
            ends = t0 + (np.arange(k, min(k + marching.CHUNK, n_steps)) + 1) * h
            m = ends.size
            speeds = np.ascontiguousarray(law.omega(ends), dtype=float)
            phis = np.ascontiguousarray(law.phi(ends), dtype=float)
            F = np.ascontiguousarray(form.external_force(ends), dtype=float)
            Qs, Vs = np.empty((n, m)), np.empty((n, m))
            q_start, v_start = state[0].copy(), state[1].copy()
            done = marching.call_compiled(
                march, kern.functions, kern.fp, kern.foff, kern.ip, kern.ioff, kern.pos,
                kern.poff, M, C, K, G, B, ends, float(t_prev), speeds, phis, F, params, state,
                S_lu, S_piv, W, BW, S_info, Qs, Vs, counts)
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
            j = hermite_samples(Q, V, te, j, t_prev, ends, q_start, v_start, Qs[:, :m],
                                Vs[:, :m])
            k += m
            t_prev = float(ends[-1])
            bar.update(t_prev)
    except KeyboardInterrupt:  # keep the samples so far, as the Python loop does
        form.nfev += int(counts[0])
        form.nlu += int(counts[2])
        return Q[:, :j], V[:, :j], interrupted_stats(form, t_prev, k, h,
                                                     int(counts[1]) + njev_py)
    form.nfev += int(counts[0])
    form.nlu += int(counts[2])
    stats = dict(nfev=form.nfev, njev=int(counts[1]) + njev_py, nlu=form.nlu, n_steps=n_steps,
                 success=True, message=f"{n_steps} steps of {h:.4g} s")
    return Q[:, :j], V[:, :j], stats


# ---------------------------------------------------------------------------- explicit RK4

def _rk4_python_step(rhs, t, y, h):
    """One classical RK4 step with a Python right-hand side (the same arithmetic)."""
    k1 = rhs(t, y)
    k2 = rhs(t + 0.5 * h, y + 0.5 * h * k1)
    k3 = rhs(t + 0.5 * h, y + 0.5 * h * k2)
    k4 = rhs(t + h, y + h * k3)
    return y + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def run_rk4(form, t0, t1, q0, v0, t_eval, h, bar: Progress, compiled=None):
    """The explicit fixed-step method 'rk4' (classical Runge–Kutta, order 4, on the first-order
    form; for non-stiff — usually reduced — problems, the counterpart of Exudyn's RK44): the
    compiled loop where it applies (:func:`marching.rk4_setup`), else the same steps with
    ``form.rhs``. Outputs by cubic Hermite interpolation of (q, v) between steps, as for the
    implicit fixed-step methods. Returns (Q, V, stats); a non-finite state raises
    ConvergenceError (the step is too large for the contact stiffness)."""
    n = form.n
    na = form.mass_idx.size
    fast = None if compiled is False else marching.rk4_setup(form)
    if fast is None and compiled:
        raise ValueError(f"compiled=True: the compiled 'rk4' does not apply here "
                         f"({marching.REQUIREMENTS}, no massless coordinates, a constant or ramp "
                         "speed law)")
    n_steps = int(round((t1 - t0) / h))
    te, Q, V, j = output_buffers(t_eval, t0, q0, v0)
    y = np.ascontiguousarray(form.state(q0, v0), dtype=float)
    vel = (lambda t, yy: yy[n:]) if not form.massless_idx.size else \
        (lambda t, yy: form.velocities(t, yy[:n], yy[n:]))
    k, t_prev = 0, t0
    q_prev, v_prev = q0.copy(), v0.copy()
    try:
        while k < n_steps:
            ends = t0 + (np.arange(k, min(k + marching.CHUNK, n_steps)) + 1) * h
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
            j = hermite_samples(Q, V, te, j, t_prev, ends, q_prev, v_prev, Qs, Vs)
            q_prev, v_prev = Qs[:, -1].copy(), Vs[:, -1].copy()
            k += m
            t_prev = float(ends[-1])
            bar.update(t_prev)
    except KeyboardInterrupt:  # keep the samples so far, as the Python loop does
        return Q[:, :j], V[:, :j], interrupted_stats(form, t_prev, k, h, 0)
    stats = dict(nfev=form.nfev, njev=0, nlu=0, n_steps=n_steps, success=True,
                 message=f"{n_steps} RK4 steps of {h:.4g} s")
    return Q[:, :j], V[:, :j], stats
