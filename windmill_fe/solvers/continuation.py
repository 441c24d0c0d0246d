"""Pseudo-arclength continuation of periodic solutions F(y, λ) = 0 (seed 3.18–3.23): the driver,
:func:`continue_branch`.

Works on any :class:`~windmill_fe.solvers.base.PeriodicFormulation` subclass — harmonic balance
or shooting alike — through the methods and hooks that class declares, and any
:class:`~windmill_fe.solvers.base.Parameter` λ (the reference speed, a friction coefficient, a
gap, …). The tangent, the corrector and the corner step are :mod:`.arclength`'s; Newton at fixed
λ (the first point, restarts, landing on a bound) is :func:`.newton.solve_point`.

Algorithm (Seydel; Allgower & Georg). Variables are scaled, u = y / ``y_scale``,
μ = λ / ``lam_scale``, and the arclength s is measured in (u, μ).

* Tangent. The unit null vector t of A = [F_u F_μ] from the bordered system
  [[A], [t_prevᵀ]] t = [0, 1]: its orientation follows the previous tangent (t·t_prev > 0), so
  the path direction comes from the tangent alone and is *never* flipped because a fold was
  detected (the trap pyHarm fell into). The first tangent points towards ``lam1``.
* Predictor: z_pred = z + ds t.
* Corrector: Newton on the augmented system [F(z); t·(z − z_pred)] = 0 (pseudo-arclength, the
  linearised form of the seed's sphere 3.22), at least one update per point. A point is
  accepted only when ‖F‖₂ ≤ ``tol`` (the residual norm itself, evaluated at the accepted point
  — never a solver's own claim of success), within
  ``max_iterations``, and when the new tangent turns by less than ``max_angle`` (else the step is
  cut: it might have jumped to another branch or skipped a sharp fold) — unless the turn does
  not shrink when the step is halved and the corrector moved as around a corner: that is a kink
  of the branch (a non-smooth law in the residual), which no smaller step resolves.
* Restart: when the corrector fails and the formulation offers ``restart_guess(λ)`` (shooting:
  the HBM solution), Newton at fixed λ_pred from that guess is tried before the step is cut;
  its point is accepted if it lies within ds of the predictor (the same branch), whatever the
  turn there (the corner that made the corrector fail: a circular orbit grazing a kinked
  contact law).
* First point: Newton from ``y0`` or the formulation's initial guess, then from its
  ``fallback_guess(λ)`` (HBM: the end of a Newton homotopy from the linear response,
  :func:`newton_homotopy`; shooting: the HBM solution) — :func:`solve_point`.
* Step control aims at ``target_iterations`` corrector iterations (seed 3.23: α_{k+1} = α_k + p/q
  with q ≈ 4–6; here as ratio control ds_{k+1} = ds_k · q_target/q_k, the ratio clipped to
  [1/2, 2], ds within [ds_min, ds_max]); a failed corrector halves the step. When the step
  falls below ``ds_min`` at a point, a corner crossing is tried once
  (:func:`.arclength.corner_step`: at a kink-fold of a kinked contact law — a circular orbit grazing the linear law turns the
  branch back in λ — no hyperplane corrector converges beyond the corner; the other smooth
  piece's tangent is taken from the Jacobians the cycling corrector visits); if it fails
  the continuation stops with status ``'ds_min'``, a message naming the parameter value,
  and a :class:`ContinuationWarning` (never silently).
* Events, between consecutive accepted points:
  - ``fold``: sign change of dλ/ds (the tangent's λ component), located by a secant/false-position
    search for dλ/ds = 0 on the branch (``refine_events=True``; else cubic Hermite interpolation)
    or, at a kink-fold, where the two sides meet (:mod:`.branch_events`). At the end only the
    folds where λ really turns back are kept (:func:`.branch_events.confirm_folds`: turning
    points of the accepted points' λ with hysteresis ``fold_tol``, one fold each — on a
    kinked law dλ/ds flips sign where the Jacobian jumps, not only at turns); the others go
    to ``Branch.minor_events``. The secant search is deferred to the end and made only for
    the candidates that can be kept (:func:`.branch_events.refine_deferred_folds`: the same
    kept folds as searching every candidate, the minor ones keep their Hermite estimate;
    a candidate in a step where the stability also changes is searched at once, since the
    stability change is placed at it). A fold at a corner is marked ``grazing``;
  - ``branch_point``: sign change of det [[F_u F_μ], [tᵀ]] with the oriented tangent (constant
    along regular branches and through folds, it changes sign at simple bifurcation points);
    located by linear interpolation;
  - ``stability_change``: the stable flag of the formulation's own stability analysis (Floquet or
    Hill) changes; located by false position on log ρ (ρ the spectral radius of the
    multipliers) along the branch (``refine_events``), else interpolated; ``bifurcation``
    says whether the critical multiplier left through +1 ('real_plus_one': fold /
    symmetry-breaking), −1 ('period_doubling') or as a complex pair ('neimark_sacker'),
    classified by the multipliers' pair structure (:func:`.branch_events.classify_multiplier`).
* Stopping: λ leaves [min(λ0, λ1), max(λ0, λ1)] (or ``lam_bounds``) — the last point is then
  solved exactly on the bound —, ``max_points``, the branch closes on itself (an isola), a user
  ``stop(point) -> bool`` rule, ``ds_min``, a KeyboardInterrupt (the partial branch, status
  'interrupted') or a solver error after the first point (the partial branch, status
  'failed'). Every pass of the loop accepts a point or halves the step, and the passes are
  bounded (max_points × (log₂(ds_max/ds_min) + 3)); arguments that would make it endless
  (inf/NaN ends or steps, ds_max ≤ 0, …) are refused up front with a ValueError naming them.
  ``Branch.status`` is 'complete' for the first four ends (``stop_reason`` says which).

Progress: windmill_fe.progress (a bar on a terminal, a periodic log line on stderr otherwise;
off with ``progress=False``, ``--quiet`` or WINDMILL_QUIET=1).
"""
from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from windmill_fe.errors import ConvergenceError
from windmill_fe.results.periodic import Branch
from windmill_fe.solvers.arclength import Tracer, cross_corner, det_sign
from windmill_fe.solvers.base import require_formulation
from windmill_fe.solvers.branch_events import (confirm_folds, critical_multiplier, detect_events,
                                               multipliers, refine_deferred_folds,
                                               spectral_radius)
# solve_point and newton_homotopy are part of this module's public API (they live in .newton)
from windmill_fe.solvers.newton import newton_homotopy, solve_point

__all__ = ["continue_branch", "solve_point", "newton_homotopy", "Branch",
           "ContinuationWarning"]

class ContinuationWarning(UserWarning):
    """The continuation stopped before reaching its target (e.g. the step fell below ds_min)."""


# ============================================================================ progress

class _Progress:
    """The continuation's report through windmill_fe.progress (one reporter for every solver)."""

    def __init__(self, enabled, lam0, lam1, name):
        from windmill_fe.progress import Progress
        self.bar = Progress("continuation", total=lam1, start=lam0, unit=name, enabled=enabled,
                            heartbeat=True)  # also while one point takes long (shooting)

    def update(self, lam, n, ds, force=False):
        self.bar.set(lam, f"points {n}  ds {ds:.2e}")

    def close(self):
        self.bar.close()


# ============================================================================ continuation

@dataclass
class _Point:
    z: np.ndarray  # scaled (u, μ)
    t: np.ndarray  # unit tangent (scaled)
    det: float  # sign of det [[A], [tᵀ]]
    R: float  # residual norm
    it: int
    s: float
    sol: Any = None


def continue_branch(formulation, lam0: float, lam1: float, y0=None, *, ds: float | None = None,
                    ds_min: float | None = None, ds_max: float | None = None,
                    target_iterations: int = 5, max_iterations: int | None = None,
                    max_points: int = 1000, tol: float | None = None, stability: bool = True,
                    progress: bool | None = None, lam_bounds: tuple[float, float] | None = None,
                    y_scale=None, lam_scale: float = 1.0, max_angle: float = 30.0,
                    refine_events: bool = True, stop: Callable[[dict], bool] | None = None,
                    gap: float | None = None, fold_tol: float | None = None) -> Branch:
    """Trace the branch of F(y, λ) = 0 from λ0 towards λ1 by pseudo-arclength continuation.

    Parameters
    ----------
    formulation
        A :class:`~windmill_fe.solvers.base.PeriodicFormulation` (HBM, shooting, …).
    lam0, lam1
        Start and target values of λ; the branch is followed from λ0 in the direction of λ1 and
        stops on leaving [min, max] of the two (or ``lam_bounds``).
    y0
        Start guess at λ0 (default ``formulation.initial_guess(lam0)``); solved by Newton first.
    ds, ds_min, ds_max
        Initial, smallest and largest arclength steps in scaled variables (defaults: 1/100
        and 1e-6 of |λ1 − λ0|/lam_scale; ds_max 1/10 of the branch length estimated from
        the first tangent, |λ1 − λ0| / (lam_scale |dμ/ds|), at most that of 10 |λ1 − λ0|).
    target_iterations
        Corrector iterations the step control aims at (seed: q ≈ 4–6).
    max_iterations
        Corrector iterations before a step counts as failed (default 2·target + 2).
    tol
        Acceptance threshold on ‖F(y, λ)‖₂ (default: the formulation's ``default_tol`` or 1e-8).
    stability
        Compute each point's stability with the formulation's own method.
    progress
        Progress report on stderr (windmill_fe.progress): None = on unless silenced.
    y_scale, lam_scale
        Scaling of the unknowns and of λ in the arclength (y_scale default: the
        formulation's ``default_y_scale`` if it has one — √m for m-arc shooting, so that the
        arclength sees one state, not m — else 1).
    max_angle
        Largest turn of the tangent between accepted points [degrees]; larger turns cut the step.
    refine_events
        Locate folds by a secant search on the branch (else by interpolation); only the
        folds that are reported are searched (the minor ones stay interpolated).
    stop
        ``stop(point) -> bool`` with point = {parameter, amplitudes, stable, residual_norm,
        y (the unknowns), dlam (dλ/ds)}:
        stop after a point for which it returns True.
    gap
        Clearance drawn by ``Branch.plot`` (default: the problem's contact clearance, if any).
    fold_tol
        λ must retreat by more than this from an extremum for a fold to be reported there
        (default 1e-4 |λ1 − λ0|): one fold per such turning point; the other sign changes of
        dλ/ds go to ``Branch.minor_events`` and the message says how many.
    """
    t_start = time.perf_counter()
    require_formulation(formulation, "continue_branch")
    lam0, lam1 = _finite("lam0", lam0), _finite("lam1", lam1)
    if lam0 == lam1:
        raise ValueError(f"lam0 and lam1 must differ (both {lam0:g})")
    lam_scale = _finite("lam_scale", lam_scale, positive=True)
    direction = 1.0 if lam1 > lam0 else -1.0
    if lam_bounds is not None:
        b = [_finite("lam_bounds", v) for v in np.ravel(np.asarray(lam_bounds, float))]
        if len(b) != 2 or b[0] == b[1]:
            raise ValueError(f"lam_bounds must be two different values, got {lam_bounds!r}")
        lam_bounds = (b[0], b[1])
    lo, hi = (min(lam0, lam1), max(lam0, lam1)) if lam_bounds is None else (
        float(min(lam_bounds)), float(max(lam_bounds)))
    span = abs(lam1 - lam0) / lam_scale
    if not math.isfinite(span) or span == 0:
        raise ValueError(f"|lam1 - lam0| / lam_scale = {span:g} must be finite and nonzero")
    ds = 0.01 * span if ds is None else _finite("ds", ds, positive=True)
    ds_min = 1e-6 * span if ds_min is None else _finite("ds_min", ds_min, positive=True)
    ds_max_given = ds_max is not None
    ds_max = 0.1 * span if ds_max is None else _finite("ds_max", ds_max, positive=True)
    if ds_min > ds_max:
        raise ValueError(f"ds_min = {ds_min:g} must not exceed ds_max = {ds_max:g}")
    ds = min(max(ds, ds_min), ds_max)
    max_points = _count("max_points", max_points, 1)
    target_iterations = _count("target_iterations", target_iterations, 1)
    max_it = 2 * target_iterations + 2 if max_iterations is None else _count(
        "max_iterations", max_iterations, 1)
    tol = float(formulation.default_tol) if tol is None else _finite("tol", tol,
                                                                     positive=True)
    max_angle = _finite("max_angle", max_angle, positive=True)
    if max_angle > 180:
        raise ValueError(f"max_angle must be in (0, 180] degrees, got {max_angle:g}")
    if fold_tol is not None and not (math.isfinite(float(fold_tol)) and float(fold_tol) >= 0):
        raise ValueError(f"fold_tol must be finite and >= 0, got {fold_tol!r}")
    n_y = formulation.n_unknowns
    if y_scale is None:
        y_scale = formulation.default_y_scale
    ys = np.asarray(y_scale, float) if np.ndim(y_scale) else float(y_scale)
    tr = Tracer(formulation, ys, float(lam_scale), tol, max_it)
    cos_max = math.cos(math.radians(max_angle))
    pname = formulation.parameter.name
    prog = _Progress(progress, lam0, lam1, pname)

    # ---------------------------------------------------------------- first point
    y, info = solve_point(formulation, lam0, y0, tol=tol, max_iter=max(40, max_it))
    formulation.update_reference(y, lam0)
    z = np.append(y / ys, lam0 / lam_scale)
    R, A = tr.eval(z)
    t_prev = np.zeros(n_y + 1)
    t_prev[-1] = direction
    t, det = tr.tangent(A, t_prev)
    if t[-1] * direction < 0:
        t = -t
        det = det_sign(tr.bordered(A, t))
    if not ds_max_given:
        # ~10 points along the branch's length, estimated from the first tangent as
        # span / |dμ/ds| (a steep start, e.g. deep in contact, needs more arclength than the
        # span of λ alone), at most 10 × span
        ds_max = 0.1 * span / max(abs(float(t[-1])), 0.1)
    first = _Point(z, t, det, float(np.linalg.norm(R)), info["iterations"], 0.0)

    recs: list[dict] = []
    events: list[dict] = []
    deferred_folds: list = []   # fold candidates located at the end, only where they count

    def record(p: _Point):
        lam, y = tr.lam(p.z), tr.y(p.z)   # (y: one fresh array, read only by both)
        sol = formulation.solution(y, lam, stability)
        p.sol = sol
        rec = {"parameter": lam, "speed": float(sol.speed), "y": y,
               "amplitudes": sol.amplitudes(), "stable": sol.stable, "rho": spectral_radius(sol),
               "mu": critical_multiplier(sol), "mults": multipliers(sol),
               "residual_norm": p.R, "iterations": p.it,
               "s": p.s, "dlam": p.t[-1]}
        recs.append(rec)
        return rec

    record(first)
    pts = [first]
    status, message = "max_points", f"stopped after max_points = {max_points} points"
    prog.update(lam0, 1, ds, force=True)
    stability_known = bool(stability)

    turn_probe = None  # (point count, turn angle) of the last step cut for a sharp turn
    corner_tried = None  # the point from which a corner crossing was last tried
    # every pass either accepts a point or halves ds (at most log2(ds_max/ds_min) times
    # in a row): the bound below is never reached by a working continuation
    attempts, max_attempts = 0, max_points * (int(math.log2(ds_max / ds_min)) + 3)
    try:
        while len(pts) < max_points and attempts < max_attempts:
            attempts += 1
            p = pts[-1]
            z_pred = p.z + ds * p.t
            res = tr.correct(z_pred, p.t)
            restarted = False
            if res is None:
                res, restarted = _restart(tr, formulation, z_pred, ds, tol, max_it)
            ok = res is not None
            corner_crossed = False
            if ok:
                z_new, rn, it, A_new = res
                t_new, det_new = tr.tangent(A_new, p.t)
                cosang = float(t_new @ p.t)
                dist = float(np.linalg.norm(z_new - p.z))
                turn = math.acos(min(max(cosang, -1.0), 1.0))
                # (a restart's point is on the branch within ds of the predictor: a turn there is
                # the corner that made the corrector fail, not a step too long for the curvature)
                if ((cosang < cos_max and not restarted) or dist > 2.0 * ds) and ds > 4 * ds_min:
                    ok = False  # too sharp a turn or a jump: resolve with a smaller step
                    # A turn from curvature shrinks with the step (∝ ds). One that stays after a
                    # halving, with the corrector's offset of a corner (dist ≈ ds / cos(turn)),
                    # is a kink of the branch (a non-smooth law: the Jacobian jumps where a sample
                    # enters contact) that no smaller step resolves: accept it.
                    corner = turn < 0.5 * math.pi and abs(dist * math.cos(turn) / ds - 1) < 0.25
                    if (corner and turn_probe is not None and turn_probe[0] == len(pts)
                            and turn > 0.75 * turn_probe[1]):
                        ok = True
                    elif corner:
                        turn_probe = (len(pts), turn)
            if not ok:
                ds *= 0.5
                if ds < ds_min and corner_tried is not p:
                    # the step fell to ds_min at a corner the hyperplane corrector cannot turn
                    # (a kink-fold: a circular orbit grazing a kinked law turns back in λ):
                    # step onto the branch's other smooth piece instead
                    corner_tried = p
                    res = cross_corner(tr, p, ds_min)
                    if res is not None:
                        z_new, rn, it, A_new, t_new, det_new = res
                        ds = max(float(np.linalg.norm(z_new - p.z)), ds_min)
                        ok = corner_crossed = True
                if not ok and ds < ds_min:
                    status = "ds_min"
                    message = (f"step size fell below ds_min = {ds_min:.3g} at {pname} = "
                               f"{tr.lam(p.z):.8g} (corrector failed to converge to ‖F‖ ≤ "
                               f"{tol:.1e}); the branch ends there")
                    warnings.warn(message, ContinuationWarning, stacklevel=2)
                    break
                if not ok:
                    continue
            s_new = p.s + float(np.linalg.norm(z_new - p.z))
            q = _Point(z_new, t_new, det_new, rn, it, s_new)
            lam_new = tr.lam(z_new)
            # ------------------------------------------------------------ bounds
            crossed = None
            if lam_new > hi or lam_new < lo:
                crossed = hi if lam_new > hi else lo
                landed = _land(tr, formulation, p, q, crossed, tol, max_it)
                if landed is not None:
                    q = landed
                    lam_new = tr.lam(q.z)
            formulation.update_reference(tr.y(q.z), lam_new)
            # ------------------------------------------------------------ events
            rec = record(q)
            n_events = len(events)
            detect_events(tr, formulation, pts[-1], q, recs, events, len(pts), refine_events,
                          stability, formulation.update_reference, deferred=deferred_folds)
            if corner_crossed:
                for e in events[n_events:]:
                    if e["kind"] == "fold":
                        e["corner"] = True
            # (the events' refinement may have moved the reference)
            formulation.update_reference(tr.y(q.z), lam_new)
            pts.append(q)
            prog.update(lam_new, len(pts), ds)
            if crossed is not None:
                if (crossed - lam0) * direction > 0 or (lam_bounds is not None and crossed == (
                        hi if direction > 0 else lo)):
                    status, message = "completed", f"reached {pname} = {crossed:.8g}"
                else:
                    status, message = "bounds", (f"the branch turned back and left the range "
                                                 f"through {pname} = {crossed:.8g}")
                break
            if stop is not None and stop(_public(rec)):
                status, message = "stopped", f"stop rule met at {pname} = {lam_new:.8g}"
                break
            if len(pts) > 10 and np.linalg.norm(q.z - first.z) < 0.9 * ds and q.t @ first.t > 0:
                status, message = "closed_loop", "the branch closed on itself (an isola)"
                break
            # ------------------------------------------------------------ step control
            factor = target_iterations / max(it, 1)
            factor = min(max(factor, 0.5), 2.0)
            ds = min(max(ds * factor, ds_min), ds_max)
    except KeyboardInterrupt:
        status = "interrupted"
        message = (f"interrupted after {len(recs)} points at {pname} = "
                   f"{recs[-1]['parameter']:.8g}; the branch ends there")
    except (RuntimeError, ArithmeticError, np.linalg.LinAlgError) as exc:
        # (ConvergenceError is a RuntimeError; a singular factorization is one too)
        status = "failed"
        message = (f"the solver failed after {len(recs)} points, beyond {pname} = "
                   f"{recs[-1]['parameter']:.8g}: {type(exc).__name__}: {exc}")
        warnings.warn(message, ContinuationWarning, stacklevel=2)
    if status == "max_points":
        bound = (f"max_points = {max_points} points" if attempts < max_attempts else
                 f"{attempts} step attempts (the bound on attempts for max_points = "
                 f"{max_points})")
        message = (f"stopped after {bound} at {pname} = {recs[-1]['parameter']:.8g}, "
                   f"before reaching {pname} = {lam1:.8g}")
        warnings.warn(message, ContinuationWarning, stacklevel=2)
    prog.close()

    fold_tol = 1e-4 * abs(lam1 - lam0) if fold_tol is None else float(fold_tol)
    _locate_deferred_folds(tr, formulation, events, deferred_folds, recs, pts, fold_tol)
    events, minor = confirm_folds(events, [r["parameter"] for r in recs],
                                  [r["dlam"] for r in recs], fold_tol)
    n_minor = sum(e["kind"] == "fold" for e in minor)
    if n_minor:
        message += (f"; {n_minor} sign change(s) of dλ/ds where {pname} does not turn back by "
                    f"fold_tol = {fold_tol:.3g} ignored as ripples of the discretization "
                    f"(Branch.minor_events)")
    gap_v = gap if gap is not None else formulation.clearance()
    names = list(recs[0]["amplitudes"].keys()) if recs else []
    return Branch(
        parameter_name=pname,
        parameters=np.array([r["parameter"] for r in recs]),
        speeds=np.array([r["speed"] for r in recs]),
        states=np.array([r["y"] for r in recs]),
        output_names=names,
        amplitudes=np.array([[r["amplitudes"].get(k, np.nan) for k in names] for r in recs]
                            ).reshape(len(recs), len(names)),
        stable=np.array([bool(r["stable"]) if r["stable"] is not None else False
                         for r in recs]),
        stability_known=stability_known and all(r["stable"] is not None for r in recs),
        spectral_radius=np.array([r["rho"] for r in recs], float),
        residual_norms=np.array([r["residual_norm"] for r in recs], float),
        iterations=np.array([r["iterations"] for r in recs], int),
        arclength=np.array([r["s"] for r in recs], float),
        dlam_ds=np.array([r["dlam"] for r in recs], float),
        events=events,
        method=str(formulation.method_name or type(formulation).__name__),
        nu=int(formulation.nu),
        gap=None if gap_v is None else float(gap_v),
        status=status, message=message, elapsed=time.perf_counter() - t_start,
        n_evaluations=tr.nev, minor_events=minor)


def _finite(name, value, positive=False) -> float:
    """float(value), refused with a ValueError naming the argument when it is not a finite
    number (or, with ``positive``, not > 0): an inf/NaN end or step would never end the loop."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"{name} must be a finite{' positive' if positive else ''} number, "
                         f"got {value!r}")
    return v


def _count(name, value, least) -> int:
    """int(value) >= least, refused with a ValueError naming the argument otherwise."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an integer, got {value!r}") from None
    if not math.isfinite(v) or v != int(v) or v < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(v)


def _public(rec):
    # "y" (the unknowns) and "dlam": for drivers that decide on the solution itself
    # (solvers.adaptive_harmonics: the truncation error of the point)
    return {"parameter": rec["parameter"], "amplitudes": rec["amplitudes"],
            "stable": rec["stable"], "residual_norm": rec["residual_norm"],
            "y": rec["y"], "dlam": rec["dlam"]}


def _locate_deferred_folds(tr, form, events, deferred, recs, pts, fold_tol):
    """Locate the deferred fold candidates that can be reported
    (:func:`.branch_events.refine_deferred_folds`), then re-anchor the formulation's reference
    at the last accepted point (the searches move it)."""
    if not deferred:
        return
    try:
        refine_deferred_folds(tr, form, events, deferred, [r["parameter"] for r in recs],
                              fold_tol, form.update_reference)
    except KeyboardInterrupt:
        pass   # the folds not located yet keep their Hermite estimate
    finally:
        form.update_reference(tr.y(pts[-1].z), tr.lam(pts[-1].z))


def _restart(tr, form, z_pred, ds, tol, max_it):
    """The corrector's second chance, for formulations whose ``restart_guess(λ)`` offers one
    (shooting: the HBM solution): Newton at fixed λ = λ_pred from that guess, accepted when it
    lands within ``ds`` of the predicted point (the branch the predictor aimed at, not
    another). Where the shooting map is only piecewise smooth — a circular orbit grazing a
    kinked contact law, every revolution at the kink at once — Newton from the predictor
    cycles between the contact states while the HBM solution, whose unknowns stay on circular
    orbits, is exact to a Newton step. Returns (the corrector's (z, ‖F‖, iterations, A) or
    None, whether a restart was tried)."""
    lam = tr.lam(z_pred)
    try:
        guess = form.restart_guess(lam)
        if guess is None:
            return None, False
        y, info = solve_point(form, lam, guess, tol=tol, max_iter=max_it)
    except ConvergenceError:
        return None, True
    z = np.append(y / tr.ys, lam / tr.ls)
    if not np.linalg.norm(z - z_pred) <= ds:
        return None, True
    R, A = tr.eval(z)
    return (z, float(np.linalg.norm(R)), info["iterations"], A), True


def _land(tr, form, p, q, lam_b, tol, max_it):
    """Solve exactly on λ = lam_b between accepted point p and the overshooting point q."""
    lp, lq = tr.lam(p.z), tr.lam(q.z)
    w = (lam_b - lp) / (lq - lp) if lq != lp else 1.0
    y_guess = tr.y(p.z + w * (q.z - p.z))
    try:
        y, info = solve_point(form, lam_b, y_guess, tol=tol, max_iter=max_it)
    except ConvergenceError:
        return None
    z = np.append(y / tr.ys, lam_b / tr.ls)
    R, A = tr.eval(z)
    t, det = tr.tangent(A, p.t)
    return _Point(z, t, det, float(np.linalg.norm(R)), info["iterations"],
                  p.s + float(np.linalg.norm(z - p.z)))
