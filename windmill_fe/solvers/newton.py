"""Damped Newton on R(y) = 0 at a fixed parameter: the one corrector behind
``HarmonicBalance.newton`` / ``solve``, ``Shooting.solve``, the start point of a continuation and
every start of the multi-start search (:func:`solve_point`), and the Newton homotopy that gives a
start where Newton from the formulation's guess fails (:func:`newton_homotopy`). This module
sits below both the formulations and the continuation driver: a formulation may use it (its
``fallback_guess``), it never calls a driver.

Step: J dy = −R (SuperLU for a sparse J; LAPACK for a dense one, least squares when it is
singular — the iteration goes on, and a failure then says the Jacobian was singular). Line
search: backtracking on ‖R‖₂ with the Armijo condition ‖R(y + a dy)‖₂ ≤ (1 − 1e-4 a) ‖R(y)‖₂,
a = 1, ½, ¼, … (12 trials); the full step is evaluated *with* its Jacobian, which the next
iteration reuses when the full step is taken (the usual case near a solution), the shorter
trials with the residual only. When no step length decreases ‖R‖₂ the full step is taken anyway
(non-monotone), at most ``max_forced`` times: the residual of a kinked contact law is only
piecewise smooth, and one such step usually crosses the kink. Convergence: ‖R‖ ≤ ``tol`` in
the chosen norm, or (``roundoff_floor`` given) ‖R‖ ≤ 100 tol and at the residual's own
rounding floor at y. An unconverged point is never returned: :class:`ConvergenceError` says
where, after how many iterations, at which residual norm, and why.

Linear-algebra failures. A singular matrix met while evaluating the residual or the Jacobian
(a LAPACK ``LinAlgError``, SuperLU's "exactly singular"), while solving for the Newton step or
while building a start (the linear response of a model with a free, massless DOF) is turned into
a :class:`ConvergenceError` that names the stage (:func:`linear_algebra_stage`), never passed on
as a bare ``LinAlgError``.
"""
from __future__ import annotations

import contextlib
import math
from typing import Callable

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from windmill_fe.errors import ConvergenceError
from windmill_fe.solvers.arclength import NewtonHomotopy, Tracer
from windmill_fe.solvers.base import SolveStatus, require_formulation

__all__ = ["damped_newton", "newton_step", "first_converged", "is_linear_algebra_failure",
           "linear_algebra_stage", "solve_point", "newton_homotopy"]

#: newton_homotopy: largest number of arclength steps, smallest step, largest step (in s)
HOMOTOPY_MAX_STEPS, HOMOTOPY_DS_MIN, HOMOTOPY_DS_MAX = 400, 1e-7, 0.25


def is_linear_algebra_failure(exc: BaseException) -> bool:
    """True for the errors of a singular or non-finite linear solve: numpy/SciPy's
    ``LinAlgError`` and SuperLU's RuntimeError ("Factor is exactly singular") — not a
    ConvergenceError (itself a RuntimeError)."""
    if isinstance(exc, np.linalg.LinAlgError):
        return True
    return type(exc) is RuntimeError and "singular" in str(exc).lower()


@contextlib.contextmanager
def linear_algebra_stage(stage: str, where: str = ""):
    """``with linear_algebra_stage("the linear response", "speed = 1.2"):`` turns a
    linear-algebra failure inside the block into ConvergenceError("singular matrix in
    <stage>: …", where)."""
    try:
        yield
    except (np.linalg.LinAlgError, RuntimeError) as exc:
        if not is_linear_algebra_failure(exc):
            raise
        raise ConvergenceError(f"singular matrix in {stage} ({exc}): a DOF with neither mass "
                               f"nor stiffness, or an undamped resonance? (`windmill check` "
                               f"lists free DOFs)", where) from exc


def newton_step(J, R) -> tuple[np.ndarray, bool]:
    """(dy, singular) with J dy = −R; least squares when the dense J is singular. J may be a
    factorized Jacobian with ``solve`` and ``toarray`` (solvers/hbm_sparse.py)."""
    if hasattr(J, "solve") and hasattr(J, "toarray"):
        try:
            return J.solve(-np.asarray(R, float)), False
        except RuntimeError:   # exactly singular: least squares on the dense matrix
            J = J.toarray()
    if sp.issparse(J):
        try:
            return spla.splu(sp.csc_matrix(J)).solve(-np.asarray(R, float)), False
        except RuntimeError:   # exactly singular: least squares (dense; a fold at fixed λ)
            J = J.toarray()
    try:
        return sla.solve(J, -R, check_finite=False), False
    except (np.linalg.LinAlgError, ValueError):
        # (a LinAlgError of lstsq itself — SVD not converged — is the caller's to report)
        return np.linalg.lstsq(J, -R, rcond=None)[0], True


def damped_newton(evaluate: Callable, residual: Callable, y0, *, tol: float,
                  max_iter: int = 40, max_forced: int = 3, norm: float = 2,
                  roundoff_floor: Callable | None = None, where: str = "",
                  hint: str = "") -> tuple[np.ndarray, int, float]:
    """Damped Newton from ``y0`` (module docstring): ``evaluate(y)`` → (R, ∂R/∂y),
    ``residual(y)`` → R; either may raise ConvergenceError (taken as an infinite residual in
    the line search). ``norm`` (2 or np.inf) is the convergence norm; ``roundoff_floor(y)``
    the residual's rounding level at y (optional); ``hint`` (likely causes) ends the message
    of a failure. Returns (y, iterations, ‖R‖)."""
    y = np.array(y0, float)
    try:
        with linear_algebra_stage("the residual/Jacobian at the initial guess", where):
            R, J = evaluate(y)
    except ConvergenceError as exc:
        raise ConvergenceError(f"the residual cannot be evaluated at the initial guess ({exc})",
                               where) from None
    R = np.asarray(R, float)
    if not np.all(np.isfinite(R)):
        raise ConvergenceError("the residual is not finite at the initial guess", where)

    def size(r):
        return float(np.linalg.norm(r, norm)) if r.size else 0.0
    nm = "‖R‖∞" if norm == np.inf else "‖R‖₂" if norm == 2 else f"‖R‖_{norm}"

    nr, nc = float(np.linalg.norm(R)), size(R)
    forced, singular = 0, None
    for it in range(max_iter + 1):
        if nc <= tol or (roundoff_floor is not None and nc <= 100 * tol
                         and nc <= roundoff_floor(y)):
            return y, it, nc
        if it == max_iter:
            break
        with linear_algebra_stage(f"the Newton step at iteration {it} (singular Jacobian)",
                                  where):
            dy, sing = newton_step(J, R)
        if sing and singular is None:
            singular = it
        if not np.all(np.isfinite(dy)):
            raise ConvergenceError(f"non-finite Newton step at iteration {it} "
                                   f"({nm} = {nc:.3e})", where)
        alpha, accepted, Rt, Jt = 1.0, False, None, None
        for trial in range(12):
            yt = y + alpha * dy
            try:
                if trial == 0:
                    Rt, Jt = evaluate(yt)
                else:
                    Rt, Jt = residual(yt), None
                Rt = np.asarray(Rt, float)
                nt = float(np.linalg.norm(Rt))
            except (ConvergenceError, np.linalg.LinAlgError, RuntimeError) as exc:
                if not (isinstance(exc, ConvergenceError) or is_linear_algebra_failure(exc)):
                    raise
                nt, Jt = np.inf, None
            if np.isfinite(nt) and nt <= (1 - 1e-4 * alpha) * nr:
                accepted = True
                break
            alpha *= 0.5
        if not accepted:
            forced += 1
            if forced > max_forced:
                raise ConvergenceError(
                    f"line search failed repeatedly ({nm} = {nc:.3e} after {it} iterations, "
                    f"tolerance {tol:.1e}): no descent along the Newton direction"
                    + (f" — {hint}" if hint else ""), where)
            yt, Jt = y + dy, None
        y = yt
        try:
            if Jt is not None:
                R, J = Rt, Jt
            else:
                with linear_algebra_stage(f"the residual/Jacobian at iteration {it + 1}", where):
                    R, J = evaluate(y)
            R = np.asarray(R, float)
        except ConvergenceError as exc:
            raise ConvergenceError(f"the residual cannot be evaluated at iteration {it + 1} "
                                   f"({exc})", where) from None
        if not np.all(np.isfinite(R)):
            raise ConvergenceError(f"the residual became non-finite at iteration {it + 1}",
                                   where)
        nr, nc = float(np.linalg.norm(R)), size(R)
    why = (f"; the Jacobian was singular from iteration {singular} (least-squares steps)"
           if singular is not None else "")
    raise ConvergenceError(f"Newton did not converge in {max_iter} iterations: {nm} = "
                           f"{nc:.3e} > tolerance {tol:.1e}{why}" + (f" — {hint}" if hint else ""),
                           where)


def first_converged(starts, run: Callable, where: str):
    """Newton from several starts in turn: ``starts`` = [(name, build, budget, best_effort)],
    ``build()`` → y0 (a ConvergenceError from it — or any error when ``best_effort`` — skips the
    start), ``run(y0, budget)`` → the result of a converged Newton, or ConvergenceError. Returns
    the first converged result; otherwise raises ConvergenceError at ``where`` naming every
    start and why it failed. A singular matrix while building a start or running Newton from
    it counts as that start's failure (named), whatever ``best_effort``."""
    failures = []
    for name, build, budget, best_effort in starts:
        try:
            with linear_algebra_stage(f"building the start from {name}"):
                y0 = build()
        except _NoStart:   # the formulation offers no such start
            continue
        except ConvergenceError as exc:
            failures.append(f"no start from {name} ({exc.why})")
            continue
        except Exception as exc:   # noqa: BLE001 — a best-effort start that cannot be built
            if not best_effort:
                raise
            failures.append(f"no start from {name} ({exc})")
            continue
        try:
            with linear_algebra_stage(f"Newton from {name}"):
                return run(y0, budget)
        except ConvergenceError as exc:
            failures.append(f"from {name}: {exc.why}")
    raise ConvergenceError("; ".join(failures), where)


def solve_point(formulation, lam: float, y0=None, *, tol: float | None = None,
                max_iter: int = 40, max_forced: int = 3):
    """Damped Newton (:func:`damped_newton`: backtracking Armijo line search, at most
    ``max_forced`` non-monotone full steps) on F(y, λ) = 0 at fixed λ of a
    :class:`~windmill_fe.solvers.base.PeriodicFormulation`, from ``y0`` or else from the
    formulation's two starts: ``initial_guess(λ)`` and, when that fails and the formulation
    offers one, its ``fallback_guess(λ)`` — in the opposite order when the formulation sets
    ``fallback_first`` (shooting: the HBM orbit, exact out of contact too and cheaper than one
    shooting integration). The first of two starts gets at most the formulation's
    ``first_start_iterations`` when it sets them. Returns (y, info) with
    info = {iterations, residual_norm}; raises :class:`~windmill_fe.errors.ConvergenceError`
    (with λ and the residual norm) when ‖F‖₂ does not fall below ``tol`` (default: the
    formulation's ``default_tol``). The outcome is left in ``formulation.last_status``."""
    require_formulation(formulation, "solve_point")
    tol = float(formulation.default_tol) if tol is None else float(tol)
    where = f"{formulation.parameter.name} = {float(lam):.8g}"

    def newton(start, iterations=max_iter):
        y, it, r = damped_newton(lambda u: formulation.evaluate(u, lam, dlam=False),
                                 lambda u: formulation.evaluate(u, lam, jacobian=False)[0],
                                 start, tol=tol, max_iter=iterations, max_forced=max_forced,
                                 where=where)
        return y, {"iterations": it, "residual_norm": r}

    try:
        if y0 is not None:
            out = newton(y0)
        else:
            out = first_converged(_starts(formulation, lam, max_iter), newton, where)
    except ConvergenceError as exc:
        formulation.last_status = SolveStatus(False, "failed", str(exc))
        raise
    formulation.last_status = SolveStatus(
        True, "converged", f"converged at {where} in {out[1]['iterations']} iterations, "
                           f"‖F‖₂ = {out[1]['residual_norm']:.3e} ≤ {tol:.1e}")
    return out


class _NoStart(Exception):
    """The formulation offers no fallback start (its ``fallback_guess`` returned None)."""


def _starts(formulation, lam, max_iter):
    """The [(name, build, budget, best_effort)] of :func:`solve_point` without ``y0``."""
    cap = formulation.first_start_iterations
    first_budget = max_iter if cap is None else min(max_iter, cap)
    first = formulation.fallback_first

    def fallback():
        y = formulation.fallback_guess(lam)
        if y is None:
            raise _NoStart
        return y
    starts = [("the initial guess", lambda: formulation.initial_guess(lam),
               max_iter if first else first_budget, False),
              ("the fallback guess", fallback, first_budget if first else max_iter, True)]
    return starts[::-1] if first else starts


def newton_homotopy(formulation, lam: float, y0=None, *, tol: float | None = None,
                    max_steps: int = HOMOTOPY_MAX_STEPS,
                    y_scale: float | None = None) -> np.ndarray:
    """A start for Newton at fixed λ when Newton from ``y0`` (default: the formulation's
    ``initial_guess(λ)``, e.g. the linear response) fails: the Newton (global) homotopy
    H(y, s) = F(y, λ) − (1 − s) F(y₀, λ) = 0 (:class:`~.arclength.NewtonHomotopy`), whose s = 0
    solution is y₀ and whose s = 1 solution solves F = 0, followed from s = 0 to s = 1 by
    pseudo-arclength in (y/c, s) (c the RMS of y₀; :class:`~.arclength.Tracer`'s tangent
    predictor and corrector, step doubled after ≤ 3 corrector iterations and halved on
    failure). Turning points in s are passed like folds; the path is the one through y₀, so
    the solution found is the one connected to the start (deep in a contact range: the orbit
    the linear response leads to as the contact force is phased in). Returns y on s = 1
    (interpolated between the two points around it — the caller's Newton polishes it); raises
    ConvergenceError (at λ, with the s reached) when the step falls below HOMOTOPY_DS_MIN or
    ``max_steps`` pass. ``y_scale``: the scale c of y in the arclength (default: the RMS of
    y₀; the 2-norm of y₀ makes the path O(1) long whatever the number of unknowns — HBM of
    many contact DOFs)."""
    lam = float(lam)
    tol = float(formulation.default_tol) if tol is None else float(tol)
    where = f"{formulation.parameter.name} = {lam:.8g} (Newton homotopy from the initial guess)"
    y0 = np.asarray(formulation.initial_guess(lam) if y0 is None else y0, float)
    hom = NewtonHomotopy(formulation, lam, y0)
    scale = (float(np.linalg.norm(y0)) / math.sqrt(max(y0.size, 1)) if y_scale is None
             else float(y_scale))
    tr = Tracer(hom, scale if scale > 0 else 1.0, 1.0, tol, 10)
    z = np.append(y0 / tr.ys, 0.0)
    _, A = tr.eval(z)
    ahead = np.zeros(z.size)
    ahead[-1] = 1.0
    t, _ = tr.tangent(A, ahead)
    ds = 0.05
    for _ in range(int(max_steps)):
        res = tr.correct(z + ds * t, t)
        if res is None:
            ds *= 0.5
            if ds < HOMOTOPY_DS_MIN:
                raise ConvergenceError(f"the homotopy path stalled at s = {z[-1]:.4g} (step "
                                       f"below {HOMOTOPY_DS_MIN:g})", where)
            continue
        z_new, _, it, A = res
        if z_new[-1] >= 1.0:
            w = (1.0 - z[-1]) / (z_new[-1] - z[-1])
            return tr.y(z + w * (z_new - z))
        t, _ = tr.tangent(A, t)
        z = z_new
        ds = min(ds * (2.0 if it <= 3 else 1.0 if it <= 6 else 0.5), HOMOTOPY_DS_MAX)
    raise ConvergenceError(f"the homotopy path did not reach s = 1 in {int(max_steps)} steps "
                           f"(s = {z[-1]:.4g})", where)
