"""The adaptive methods of :func:`windmill_fe.solvers.time.integrate`: SciPy's ``solve_ivp``
integrators on the first-order form x = [q; v] — implicit 'Radau' | 'BDF' | 'LSODA' with the
analytic Jacobian (sparse for the physical model with a lumped mass, dense otherwise), explicit
'RK45' | 'RK23' | 'DOP853' — with the compiled right-hand side
(:func:`windmill_fe.solvers.marching.compiled_rhs`) where it applies. SciPy's solver class is
stepped here as ``solve_ivp`` steps it, so that an interrupt keeps the samples so far.
"""
from __future__ import annotations

import numpy as np
import scipy.integrate as _ivp

from windmill_fe.system.linalg import as_dense
from windmill_fe.progress import Progress
from windmill_fe.solvers import marching

__all__ = ["IVP_METHODS", "IMPLICIT_METHODS", "run_ivp", "march_ivp"]

IVP_METHODS = ("Radau", "BDF", "LSODA", "RK45", "RK23", "DOP853")
#: the implicit ones (given the analytic Jacobian)
IMPLICIT_METHODS = ("Radau", "BDF", "LSODA")


def run_ivp(form, t0, t1, q0, v0, t_eval, method, rtol, atol, max_step, first_step,
            bar: Progress, need_v, compiled=None):
    """``method`` (one of IVP_METHODS) from t0 to t1 [s] with the samples at ``t_eval``:
    (Q, V or None, stats); ``compiled`` None: the compiled right-hand side where it applies,
    True: required (else ValueError), False: ``form.rhs``."""
    n = form.n
    y0 = form.state(q0, v0)
    fast = None
    if compiled is not False:
        fast = marching.compiled_rhs(form)
        if fast is None and compiled:
            raise ValueError(f"compiled=True: the compiled right-hand side does not apply here "
                             f"({marching.REQUIREMENTS}, no massless coordinates, a constant "
                             "or ramp speed law)")
    rhs, rhs_jacobian = fast if fast is not None else (form.rhs, form.rhs_jacobian)

    def fun(t, y):
        bar.update(t)
        return rhs(t, y)

    kw = dict(rtol=rtol, atol=atol)
    if max_step is not None:
        kw["max_step"] = max_step
    if first_step is not None:
        kw["first_step"] = first_step
    if method in IMPLICIT_METHODS:
        if method == "LSODA":
            kw["jac"] = lambda t, y: as_dense(rhs_jacobian(t, y))
        else:
            kw["jac"] = rhs_jacobian
    ts, Y, stats = march_ivp(fun, t0, t1, y0, method, np.asarray(t_eval, float), kw)
    Q = Y[:n]
    V = None
    if need_v:
        if form.massless_idx.size:
            V = np.stack([form.velocities(t, Y[:n, j], Y[n:, j]) for j, t in enumerate(ts)],
                         axis=1) if Y.shape[1] else np.zeros((n, 0))
        else:
            V = Y[n:]
    return Q, V, stats


def march_ivp(fun, t0, t1, y0, method, t_eval, options):
    """SciPy's adaptive solver ``method`` (its OdeSolver class, stepped as ``solve_ivp`` steps
    it: the same steps and the same dense-output samples at ``t_eval``, ascending in [t0, t1])
    — with an interrupt (KeyboardInterrupt) keeping the samples of the steps done, flagged
    unsuccessful, as the fixed-step loops do. Returns (t, y (2n × n_t), stats)."""
    solver = getattr(_ivp, method)(fun, t0, y0, t1, **options)
    ts, ys, i = [], [], 0
    success, message, interrupted = True, "", False
    try:
        while True:
            message = solver.step()
            if solver.status == "failed":
                success = False
                break
            k = int(np.searchsorted(t_eval, solver.t, side="right"))
            if k > i:
                ts.append(t_eval[i:k])
                ys.append(solver.dense_output()(t_eval[i:k]))
                i = k
            if solver.status == "finished":
                message = "The solver successfully reached the end of the integration interval."
                break
    except KeyboardInterrupt:
        success, interrupted = False, True
        message = f"interrupted at t = {solver.t:.6g} s"
    t = np.concatenate(ts) if ts else np.zeros(0)
    y = np.concatenate(ys, axis=1) if ys else np.zeros((len(y0), 0))
    stats = dict(success=success, message=message, nfev=solver.nfev, njev=solver.njev,
                 nlu=solver.nlu, n_steps=0)
    if interrupted:
        stats["interrupted"] = True
    return t, y, stats
