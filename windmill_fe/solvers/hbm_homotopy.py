"""The contact homotopy of many-contact HBM (issue 18, Deliver 4): the nonlinear forces phased
in from the linear response, each homotopy step solved by a chord (modified) Newton that reuses
the last factorization across iterations *and* across steps.

H(y, s) = (1 − s) R_lin(y) + s R(y, λ) = Λ Y − F − s F_nl(Y)      (scaled, seed 3.14 with the
contact force weighted by s), ∂H/∂y = Λ − s ∂F_nl/∂Y.

Chord Newton: the iterate z ← z − K⁻¹ H(z, s) with K the last factorized ∂H/∂y (formed at an
earlier iterate, possibly at an earlier s). Its contraction ρ = ‖H_new‖∞ / ‖H_old‖∞ is tested
every iteration: ρ > :data:`CHORD_RATE` = 0.5 (or growth) refactorizes at the better iterate — ∂H/∂y
there, a full Newton step; a full Newton step that does not halve ‖H‖∞ fails the homotopy step
(the step in s is halved), as the plain Newton of the previous code did. A chord iteration costs
one residual evaluation (no AFT Jacobian, no LU): on the bladed family the LU of the condensed
Jacobian (dense) or of the bordered sparse form (SuperLU) and the AFT Jacobian are 2–5 × one
residual. Factorizations: dense ``scipy.linalg.lu_factor``; the sparse Jacobian object
(:class:`~windmill_fe.solvers.hbm_sparse.SparseHarmonicJacobian`) keeps its own SuperLU.

:class:`NewtonStarts`, mixed into HarmonicBalance: its Newton at fixed λ from the linear
response and, when that fails, from the end of this homotopy (or of the arclength one).
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from windmill_fe.errors import ConvergenceError
from windmill_fe.solvers.newton import (damped_newton, first_converged, newton_homotopy,
                                        newton_step)

__all__ = ["contact_homotopy", "Factorized", "NewtonStarts", "CHORD_RATE",
           "CONTACT_HOMOTOPY_MAX_STEPS", "CONTACT_HOMOTOPY_TOL", "HOMOTOPY_MANY_UNKNOWNS",
           "HOMOTOPY_Y_SCALE", "FIRST_START_ITERATIONS"]

#: at most this many steps in s
CONTACT_HOMOTOPY_MAX_STEPS = 40
CONTACT_HOMOTOPY_TOL = 1e-6     # ‖H‖∞ (scaled) accepted at the intermediate steps
#: a chord iteration whose ‖H‖∞ does not fall below this fraction of the last refactorizes
#: (at the better iterate) — the halving a full Newton step must reach. Measured on the bladed
#: family (H = 5, factorizations / CPU s): 0.1: 17 / 0.71 (48 blades); 0.25: 13 / 0.23,
#: 15 / 0.72, 21 / 2.3; 0.35: 13, –, 18; 0.5: 8 / 0.17, 13 / 0.61, 14 / 1.7 (24, 48, 96 blades)
CHORD_RATE = 0.5
#: residual evaluations per homotopy step at most (chord + full iterations); factorizations
#: per step at most (the previous code's 9 full Newton iterations)
MAX_EVALUATIONS, MAX_FACTORIZATIONS = 24, 9
#: at s = 1 a point reached by a chord step is polished by chord steps to POLISH · tol
POLISH = 1e-3
#: HarmonicBalance.fallback_guess: above this many unknowns the homotopy's arclength scale of y is
#: HOMOTOPY_Y_SCALE ‖y₀‖₂ (measured on bladed_disc_casing, 726 unknowns, to the same solution:
#: RMS of y₀ 246 steps, 0.1 ‖y₀‖ 92, 0.3 ‖y₀‖ 31; ‖y₀‖ itself steps over the fold pair near
#: s = 0.98 and ends off the path); below it the RMS of y₀ as before
HOMOTOPY_MANY_UNKNOWNS = 200
HOMOTOPY_Y_SCALE = 0.3
#: ... where the contact homotopy (solvers/hbm_homotopy.py) is tried first, and Newton from
#: the linear response gets this many iterations
FIRST_START_ITERATIONS = 8


class Factorized:
    """A factorized ∂H/∂y: ``solve(b)`` → K⁻¹ b. Dense: LU (``lu_factor``) once, an exactly
    singular matrix by least squares (:func:`~windmill_fe.solvers.newton.newton_step`); an
    object with ``solve`` / ``toarray`` (the sparse Jacobian) keeps its own factorization."""

    def __init__(self, K):
        self.K, self._lu = K, None
        if not (hasattr(K, "solve") and hasattr(K, "toarray")):
            lu = sla.lu_factor(np.asarray(K, float), check_finite=False)
            if np.all(np.diagonal(lu[0]) != 0) and np.all(np.isfinite(lu[0])):
                self._lu = lu

    def solve(self, b):
        if self._lu is not None:
            return sla.lu_solve(self._lu, b, check_finite=False)
        return -newton_step(self.K, b)[0]


def contact_homotopy(hb, lam, y0=None, *, max_steps: int = CONTACT_HOMOTOPY_MAX_STEPS,
                     tol: float | None = None, reuse: bool = True) -> np.ndarray:
    """The convex contact homotopy of :class:`~windmill_fe.solvers.hbm.HarmonicBalance` ``hb``
    (module doc) from y₀ (default: the linear response, the s = 0 solution) to s = 1 in
    natural steps of s (first 0.25, doubled after a step that needed ≤ 3 factorizations and
    ≤ 6 evaluations, at most 0.5, halved when a full Newton step does not halve ‖H‖∞ or the
    step's budget runs out), each step from the last solution, to CONTACT_HOMOTOPY_TOL on the
    way and to ``tol`` at s = 1. ``reuse`` = False: a fresh factorization every iteration
    (plain Newton, the previous code). Returns y with ‖R(y, λ)‖∞ ≤ ``tol``; raises
    ConvergenceError when the step falls below 1e-4 (a turning point in s) or after
    ``max_steps`` steps. Leaves ``hb.homotopy_steps`` and ``hb.homotopy_factorizations``."""
    lam = float(lam)
    tol = hb.tol if tol is None else float(tol)
    where = f"{hb.parameter.name} = {lam:.10g} (contact homotopy from the linear response)"
    hb._apply(lam)
    d = hb._linear(hb._speed_of(lam))
    c = hb.length_scale / hb.force_scale
    L = d["L"] * c
    F = d["F"] / hb.force_scale
    y = np.array(hb.initial_guess(lam) if y0 is None else y0, float)
    hb.homotopy_factorizations = 0
    K = None                                   # the last factorized ∂H/∂y (any iterate, any s)

    def weighted(J, s):
        return J.contact_weighted(s) if hasattr(J, "contact_weighted") else (1.0 - s) * L + s * J

    s, ds = 0.0, 0.25
    for step in range(int(max_steps)):
        hb.homotopy_steps = step + 1
        target = min(1.0, s + ds)
        goal = tol if target >= 1.0 else max(tol, CONTACT_HOMOTOPY_TOL)
        z, ok, z_ok = y.copy(), False, None
        prev, z_prev, fresh = np.inf, None, False   # ‖H‖ and iterate before the last update
        n_eval = n_fact = 0
        while n_eval < (MAX_EVALUATIONS if reuse else 9):   # (plain Newton: 9 as before)
            refresh = K is None or not reuse
            if refresh:
                R, J = hb.newton_evaluate(z, lam)
            else:
                R, J = hb.evaluate(z, lam, jacobian=False)[0], None
            n_eval += 1
            Hs = (1.0 - target) * (L @ z - F) + target * R
            r = float(np.abs(Hs).max())
            if ok and not r < CHORD_RATE * prev:   # the polish at s = 1 stopped contracting
                break
            if r <= goal:
                ok, z_ok = True, z
                # s = 1 reached by a chord step: cheap chord iterations on to POLISH tol (the
                # accuracy the previous code's last full Newton step gave), while they contract
                if target < 1.0 or not reuse or r <= POLISH * tol:
                    break
            if not np.isfinite(r) or r > (0.5 if fresh else CHORD_RATE) * prev:
                if fresh or n_fact >= MAX_FACTORIZATIONS or z_prev is None:
                    break            # a full Newton step did not halve ‖H‖∞: the step fails
                if not np.isfinite(r) or r > prev:   # back to the better iterate
                    z, r = z_prev, prev
                    R, J = hb.newton_evaluate(z, lam)
                    Hs = (1.0 - target) * (L @ z - F) + target * R
                    n_eval += 1
                refresh = True
            if refresh:
                if J is None:
                    _, J = hb.newton_evaluate(z, lam)
                K = Factorized(weighted(J, target))
                n_fact += 1
                hb.homotopy_factorizations += 1
            fresh = refresh
            prev, z_prev = r, z
            z = z - K.solve(Hs)
        if ok:
            y, s = z_ok, target
            if s >= 1.0:
                return y
            ds = min(2.0 * ds if n_fact <= 3 and n_eval <= 6 else ds, 0.5)
        else:
            ds *= 0.5
            if ds < 1e-4:
                raise ConvergenceError(f"the contact homotopy stalled at s = {s:.4g} (step "
                                       f"below 1e-4: a turning point in s)", where)
    raise ConvergenceError(f"the contact homotopy did not reach s = 1 in {int(max_steps)} "
                           f"steps (s = {s:.4g})", where)


class NewtonStarts:
    """Newton at fixed λ of :class:`~windmill_fe.solvers.hbm.HarmonicBalance` from its starts:
    the linear response, then the end of a homotopy from it (the contact homotopy above with
    many unknowns, else the arclength Newton homotopy). A mixin: it calls the formulation's
    ``newton_evaluate``, ``evaluate``, ``initial_guess`` and ``roundoff_floor``."""

    def newton(self, lam, y0=None, tol: float | None = None, max_iter: int | None = None):
        """Damped Newton (:func:`windmill_fe.solvers.newton.damped_newton`) at fixed λ:
        (y, iterations, ‖R‖∞), from ``y0`` or else from the linear response and, when that
        fails, from :meth:`fallback_guess` (the end of a Newton homotopy). Converged when
        ‖R‖∞ ≤ tol (scaled units), or within 100 tol at the residual's rounding floor; raises
        ConvergenceError otherwise."""
        lam = float(lam)
        where = f"{self.parameter.name} = {lam:.10g}"

        def run(start, budget):
            return damped_newton(
                lambda u: self.newton_evaluate(u, lam),
                lambda u: self.evaluate(u, lam, jacobian=False)[0],
                start, tol=self.tol if tol is None else float(tol), max_iter=budget,
                norm=np.inf, roundoff_floor=lambda u: self.roundoff_floor(u, lam), where=where,
                hint="a non-smooth contact law near grazing (use law smooth_linear), too few "
                     "AFT samples, or no solution nearby")
        budget = self.max_iter if max_iter is None else int(max_iter)
        if y0 is not None:
            return run(np.array(y0, float), budget)
        cap = self.first_start_iterations
        first = budget if cap is None else min(budget, cap)
        return first_converged(
            [("the linear response", lambda: self.initial_guess(lam), first, False),
             ("the homotopy's end", lambda: self.fallback_guess(lam), budget, False)],
            run, where)

    @property
    def first_start_iterations(self) -> int | None:
        """Newton iterations granted to the linear response before the homotopy takes over:
        FIRST_START_ITERATIONS with more than HOMOTOPY_MANY_UNKNOWNS unknowns (where Newton
        from the linear response either converges in a few iterations or stagnates: 34
        iterations at ‖R‖∞ ~ 3e-4 on bladed_disc_casing at 150 rad/s), else no cap (also read
        by :func:`~windmill_fe.solvers.newton.solve_point`)."""
        return FIRST_START_ITERATIONS if self.n_unknowns > HOMOTOPY_MANY_UNKNOWNS else None

    def fallback_guess(self, lam) -> np.ndarray:
        """The start tried when Newton from the linear response fails (deep in a contact
        range): the end of the Newton homotopy from the linear response
        (:func:`windmill_fe.solvers.newton.newton_homotopy`); with more than
        HOMOTOPY_MANY_UNKNOWNS unknowns :meth:`contact_homotopy` first, then the arclength
        homotopy measuring y in HOMOTOPY_Y_SCALE ‖y₀‖₂ (not the RMS of y₀, whose path length
        grows as √n_unknowns: 31 steps instead of 246 on bladed_disc_casing)."""
        if self.n_unknowns <= HOMOTOPY_MANY_UNKNOWNS:
            return newton_homotopy(self, float(lam))
        try:
            return self.contact_homotopy(lam)
        except ConvergenceError:   # a fold in s: the arclength-following Newton homotopy
            y_scale = HOMOTOPY_Y_SCALE * float(np.linalg.norm(self.initial_guess(lam)))
            return newton_homotopy(self, float(lam), y_scale=y_scale)

    def contact_homotopy(self, lam, y0=None, *, max_steps: int = CONTACT_HOMOTOPY_MAX_STEPS,
                         tol: float | None = None, reuse: bool = True) -> np.ndarray:
        """The nonlinear forces phased in from the linear response, H(y, s) = Λ Y − F −
        s F_nl(Y), by chord Newton steps in s reusing the last factorization
        (:func:`windmill_fe.solvers.hbm_homotopy.contact_homotopy`; ``reuse`` = False: plain
        Newton). Returns y with ‖R(y, λ)‖∞ ≤ ``tol``; raises ConvergenceError at a turning
        point in s; leaves ``homotopy_steps`` and ``homotopy_factorizations``."""
        return contact_homotopy(self, lam, y0, max_steps=max_steps, tol=tol, reuse=reuse)
