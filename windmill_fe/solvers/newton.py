"""Damped Newton on R(y) = 0 at a fixed parameter: the one corrector behind
``HarmonicBalance.newton`` / ``solve``, ``Shooting.solve``, the start point of a continuation and
every start of the multi-start search (:func:`windmill_fe.solvers.continuation.solve_point`).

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
from typing import Callable

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from windmill_fe.errors import ConvergenceError

__all__ = ["damped_newton", "newton_step", "first_converged", "is_linear_algebra_failure",
           "linear_algebra_stage"]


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
    """(dy, singular) with J dy = −R; least squares when the dense J is singular."""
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
