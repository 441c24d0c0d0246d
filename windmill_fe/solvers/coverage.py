"""Cover a requested parameter range with continuation arcs (issue 14, item 7).

A single pseudo-arclength arc (:func:`~.continuation.continue_branch`) from λ0 need not reach
λ1: the periodic-solution set of a kinked contact law can turn back for good (a kink-fold),
or consist of pieces that one arc does not connect (rig set-up D: the arc from 12 Hz turns at
a sharp corner at 18.10 Hz and runs back to 12 Hz, the one from 30 Hz grazes at 18.62 Hz and
returns to 30 Hz; solutions exist in between). :func:`cover_range` traces

1. the arc from λ0 towards λ1 — returned as it is unless it turned back for good (left
   through the start bound, or closed as an isola) before λ1: an arc that stopped short for
   its own reason (ds_min, max_points, a failure, an interrupt) keeps its status;
2. if the arcs do not cover [λ0, λ1]: an arc from λ1 traced backward towards λ0 (started like
   the first, :func:`~.continuation.solve_point`: the linear response, else the Newton
   homotopy from it);
3. for every interval still uncovered (a gap): a multi-start search at the gap's midpoint
   (:func:`~.search.multi_start`); each distinct solution found seeds an arc traced both
   ways from there (the two halves joined into one arc, each followed until it is a gap
   width beyond the gap or after GAP_ARC_MAX_TURNS folds), until the gaps close or
   ``max_arcs`` arcs have been traced.

The λ-range of an arc (a connected curve) is covered by it. The result is one
:class:`~.continuation.Branch` holding every arc (``Branch.arc`` per point, ``Branch.arcs``
per arc, ``Branch.gaps``): status 'complete' (stop_reason 'covered' for several arcs) when
the arcs together cover [λ0, λ1], 'gap' when an interval remains uncovered (named in
``message``; an incomplete status: the CLI exits 3), 'interrupted' on Ctrl-C (the arcs so
far). A single arc that reaches λ1 is returned exactly as ``continue_branch`` gives it.
"""
from __future__ import annotations

import time
import warnings

import numpy as np

from windmill_fe.errors import ConvergenceError
from windmill_fe.solvers.continuation import Branch, ContinuationWarning, continue_branch

__all__ = ["cover_range", "uncovered", "merge_arcs", "arc_span"]

#: relative (to |λ1 − λ0|) slack below which two arcs' λ-ranges count as touching: the arcs
#: land exactly on the bounds (Newton at fixed λ), so only round-off separates touching ends
COVER_RTOL = 1e-9


#: a half of a gap arc stops after this many turns of λ (folds) near the gap: on a kinked
#: law an arc can wind back and forth through kink-folds over ground already covered
#: (rig set-up D at 17.7–18.1 Hz) — that fills no gap
GAP_ARC_MAX_TURNS = 6


def uncovered(intervals, lo: float, hi: float, slack: float = 0.0) -> list[list[float]]:
    """The parts of [lo, hi] outside the union of ``intervals`` [(a, b), ...] (either order),
    ignoring pieces not longer than ``slack``: [[a, b], ...] in increasing order."""
    spans = sorted((min(a, b), max(a, b)) for a, b in intervals)
    gaps, x = [], float(lo)
    for a, b in spans:
        if a > x + slack and x < hi:
            gaps.append([x, min(a, hi)])
        x = max(x, b)
    if x < hi - slack:
        gaps.append([x, float(hi)])
    return [g for g in gaps if g[1] - g[0] > slack]


def arc_span(branch: Branch) -> tuple[float, float]:
    """The λ-interval one arc covers: its points' and its located folds' λ (a turning point
    lies between two accepted points, beyond both)."""
    lam = [float(v) for v in branch.parameters] + [float(e["parameter"]) for e in branch.events
                                                   if e["kind"] == "fold"]
    return min(lam), max(lam)


def merge_arcs(arcs: list[Branch], reports: list[dict], lam0: float, lam1: float,
               elapsed: float) -> Branch:
    """One Branch of the arcs, in the order given (``arc`` = the arc's index), with their
    events (index shifted, tagged with ``arc``), the gaps of [λ0, λ1] they leave, and the
    coverage status."""
    lo, hi = min(lam0, lam1), max(lam0, lam1)
    slack = COVER_RTOL * (hi - lo)
    arcs = [a for a in arcs if a.n_points]
    spans = [arc_span(a) for a in arcs]
    gaps = uncovered(spans, lo, hi, slack)
    first = arcs[0]
    cat = {name: np.concatenate([getattr(a, name) for a in arcs])
           for name in Branch._arrays if name != "arc"
           and all(getattr(a, name) is not None for a in arcs)}   # (optional fields: None)
    cat["arc"] = np.concatenate([np.full(a.n_points, k, int) for k, a in enumerate(arcs)])
    events, minor, offset = [], [], 0
    for k, a in enumerate(arcs):
        for src, dst in ((a.events, events), (a.minor_events, minor)):
            for e in src:
                e = dict(e, arc=k)
                if "index" in e:
                    e["index"] = int(e["index"]) + offset
                dst.append(e)
        offset += a.n_points
    pname = first.parameter_name
    if any(r["status"] == "interrupted" for r in reports):
        status, stop_reason = "interrupted", "interrupted"
    elif gaps:
        status, stop_reason = "gap", "gap"
    else:
        status, stop_reason = "complete", "covered" if len(arcs) > 1 else first.stop_reason
    parts = [f"arc {k} over {pname} in [{sp[0]:.8g}, {sp[1]:.8g}] ({a.n_points} points, "
             f"started at {r['start']}, {r['stop_reason']}: {r['message']})"
             for k, (a, r, sp) in enumerate(zip(arcs, reports, spans))]
    reports = [dict(r, range=list(sp)) for r, sp in zip(reports, spans)]
    if status == "gap":
        head = ("the arcs leave " + ", ".join(f"{pname} in ({a:.8g}, {b:.8g})" for a, b in gaps)
                + " uncovered")
    elif status == "interrupted":
        head = "interrupted before the range was covered"
    else:
        head = f"{len(arcs)} arcs cover {pname} in [{lo:.8g}, {hi:.8g}]"
    return Branch(
        parameter_name=pname, output_names=list(first.output_names),
        stability_known=all(a.stability_known for a in arcs), events=events,
        method=first.method, nu=first.nu, gap=first.gap, status=status,
        message=head + ": " + "; ".join(parts), elapsed=elapsed,
        n_evaluations=sum(a.n_evaluations for a in arcs), minor_events=minor,
        stop_reason=stop_reason, arcs=reports, gaps=gaps, **cat)


def _report(branch: Branch, start: str) -> dict:
    return {"start": start, "status": branch.status, "stop_reason": branch.stop_reason,
            "message": branch.message}


def _two_way(formulation, lam_mid, y0, lo, hi, gap, margin, kw):
    """The arc through the solution y0 at lam_mid, traced towards lo and towards hi within
    [lo, hi], joined into one path (the lo-half reversed). (Aimed at the range's ends, not
    the gap's: the default steps and fold tolerance scale with the distance to the target.)
    Each half stops once it is ``margin`` beyond the gap (a stop rule, stop_reason
    'stopped'): the arc is there to fill the gap, and beyond it, on a kinked law, it may
    wind through many kink-folds of ground already covered."""
    a, b = lo, hi
    user_stop = kw.pop("stop", None)
    step_tol = 1e-6 * (hi - lo)

    def stopper():
        # (a fresh rule per half: it counts the half's turns of λ)
        state = {"last": lam_mid, "dir": 0, "turns": 0}

        def stop(point):
            lam = point["parameter"]
            d = lam - state["last"]
            if abs(d) > step_tol:
                sign = 1 if d > 0 else -1
                state["turns"] += state["dir"] != 0 and sign != state["dir"]
                state["dir"], state["last"] = sign, lam
            return (lam < gap[0] - margin or lam > gap[1] + margin
                    or state["turns"] >= GAP_ARC_MAX_TURNS
                    or (user_stop is not None and user_stop(point)))
        return stop
    back = continue_branch(formulation, lam_mid, a, y0, lam_bounds=(lo, hi),
                           **dict(kw, stop=stopper()))
    if back.status == "interrupted" or back.stop_reason == "closed_loop":
        return back   # (an isola: the loop from lam_mid is the whole arc)
    ahead = continue_branch(formulation, lam_mid, b, y0, lam_bounds=(lo, hi),
                            **dict(kw, stop=stopper()))
    rev = slice(None, None, -1)
    cat = {name: np.concatenate([getattr(back, name)[rev][:-1], getattr(ahead, name)])
           for name in Branch._arrays if name not in ("arc", "arclength")
           and getattr(back, name) is not None and getattr(ahead, name) is not None}
    s_back = back.arclength[-1] - back.arclength[rev]
    cat["arclength"] = np.concatenate([s_back[:-1], s_back[-1] + ahead.arclength])
    cat["dlam_ds"] = np.concatenate([-back.dlam_ds[rev][:-1], ahead.dlam_ds])
    nb = back.n_points - 1
    events = [dict(e, index=nb - int(e.get("index", 0)) + 1) for e in back.events] + [
        dict(e, index=int(e.get("index", 0)) + nb) for e in ahead.events]
    minor = [dict(e, index=nb - int(e.get("index", 0)) + 1) for e in back.minor_events] + [
        dict(e, index=int(e.get("index", 0)) + nb) for e in ahead.minor_events]
    worst = next((br for br in (ahead, back) if br.status != "complete"), ahead)
    return Branch(parameter_name=ahead.parameter_name, output_names=ahead.output_names,
                  stability_known=back.stability_known and ahead.stability_known,
                  events=events, method=ahead.method, nu=ahead.nu, gap=ahead.gap,
                  status=worst.status, stop_reason=worst.stop_reason,
                  message=f"towards {a:.8g}: {back.message}; towards {b:.8g}: "
                          f"{ahead.message}",
                  elapsed=back.elapsed + ahead.elapsed,
                  n_evaluations=back.n_evaluations + ahead.n_evaluations,
                  minor_events=minor, **cat)


def cover_range(formulation, lam0: float, lam1: float, y0=None, *, max_arcs: int = 6,
                search_starts: int = 12, search_seed: int = 0, gap_margin: float = 1.0,
                **kw) -> Branch:
    """Continuation arcs that together cover [λ0, λ1] (module doc). ``y0`` starts the first
    arc; ``kw`` go to every :func:`~.continuation.continue_branch` (ds, ds_max, max_points,
    stability, progress, tol, …; not ``lam_bounds``); ``max_arcs`` bounds the number of
    arcs, ``search_starts`` / ``search_seed`` the random starts of the multi-start search
    in a gap; an arc seeded in a gap of width w is followed until it is
    ``gap_margin`` · w (at least 1e-3 |λ1 − λ0|) beyond the gap on either side. Returns
    a :class:`~.continuation.Branch` with status 'complete', 'gap' or 'interrupted'; a
    first arc that does not turn back (reaches λ1, or ends ds_min, max_points, failed,
    interrupted, stopped) is returned unchanged."""
    from windmill_fe.solvers.search import multi_start
    t0 = time.perf_counter()
    lam0, lam1 = float(lam0), float(lam1)
    lo, hi = min(lam0, lam1), max(lam0, lam1)
    kw.pop("lam_bounds", None)
    first = continue_branch(formulation, lam0, lam1, y0, **kw)
    if first.status != "complete" or first.stop_reason not in ("bounds", "closed_loop"):
        # reached λ1, or stopped short for a reason of its own (ds_min, max_points, a
        # failure, an interrupt, the user's stop rule): that arc's result and status as is
        return first
    arcs, reports = [first], [_report(first, f"{lam0:.8g}")]
    slack = COVER_RTOL * (hi - lo)

    def gaps():
        return uncovered([arc_span(a) for a in arcs if a.n_points], lo, hi, slack)

    if gaps() and len(arcs) < max_arcs:
        try:
            end = continue_branch(formulation, lam1, lam0, **kw)
        except ConvergenceError as exc:   # no start at λ1: the gap search may still find one
            warnings.warn(f"no arc from {lam1:.8g}: {exc}", ContinuationWarning, stacklevel=2)
        else:
            arcs.append(end)
            reports.append(_report(end, f"{lam1:.8g}"))
    tried = []
    while len(arcs) < max_arcs and reports[-1]["status"] != "interrupted":
        todo = [g for g in gaps() if not any(g[0] <= m <= g[1] for m in tried)]
        if not todo:
            break
        a, b = todo[0]
        mid = 0.5 * (a + b)
        tried.append(mid)
        sols = multi_start(formulation, mid, search_starts, seed=search_seed,
                           stability=False)
        if sols.status == "interrupted":
            reports[-1] = dict(reports[-1], status="interrupted")
            break
        for y in sols.states:
            if len(arcs) >= max_arcs:
                break
            arc = _two_way(formulation, mid, y, lo, hi, (a, b),
                           max(gap_margin * (b - a), 1e-3 * (hi - lo)), dict(kw))
            arcs.append(arc)
            reports.append(_report(arc, f"{mid:.8g} (multi-start in the gap)"))
            if arc.status == "interrupted" or not any(g[0] <= mid <= g[1] for g in gaps()):
                break
    return merge_arcs(arcs, reports, lam0, lam1, time.perf_counter() - t0)
