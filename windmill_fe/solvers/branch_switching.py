"""Branch switching at period doubling and at sub-harmonic resonances (issue 22.2), and the
whole picture over a range, :func:`follow_picture` (issue 22.4).

Period doubling (multiplier −1 on a ν branch). Written in the ν' = 2ν harmonic balance (the
same problem, harmonics 0..2H of Ω/2ν: the ν orbit's harmonic k becomes 2k), the ν orbit is a
solution whose odd harmonics vanish; the Jacobian J' of that balance at it is block diagonal
in even / odd harmonics (the orbit's time-varying stiffness has only even ones), and its odd
block J'_odd is the harmonic balance of the linearised flow over anti-periodic perturbations:
det J'_odd = 0 exactly where a Floquet multiplier of the truncated problem is −1 (the Hill
exponent iω/2). So

* the point is located by Brent's method on g(λ) = sign(det J'_odd) σ_min(J'_odd) along the ν
  branch (each λ solved by Newton on the ν balance; ``xtol`` 1e-10 relative), bracketed by the
  continuation's stability change (:mod:`.branch_events`);
* the critical direction φ is the right singular vector of σ_min (the critical eigenvector
  of the 2ν balance, odd harmonics only, unit norm in scaled units);
* the bifurcated branch is reached by the corrector on [R'(y, λ) = 0, φ·(y − y*) = δ] from
  (y* + δφ, λ*) (Newton on the bordered system: the trivial branch never satisfies the
  second equation, its odd part being zero) with δ = ``delta`` (scaled units);
* it is continued (:func:`~windmill_fe.solvers.continuation.continue_branch`) away from λ*
  until it merges back into the ν branch (its odd part changes sign between two points: a
  second period doubling) or leaves the range.

Sub-harmonic resonance of a Neimark–Sacker pair μ = e^{±2πi p/q}, q ≤ ``q_max`` (32): the same
construction with ν' = qν and the harmonics not multiple of q as the "odd" block (its null
space is where the resonant multipliers live); the ν' = qν branch is tried from there
(``subharmonic='auto'``) or only offered (the event names p/q).
A Neimark–Sacker point is reported as such, with the torus born there continued by the
two-frequency HBM (:mod:`windmill_fe.solvers.quasi_periodic`, :func:`_torus_from`).
"""
from __future__ import annotations

import math
import time
import warnings
from fractions import Fraction

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import brentq

from windmill_fe.errors import ConvergenceError
from windmill_fe.results.periodic import Branch, BranchPicture
from windmill_fe.solvers.adaptive_harmonics import (continue_adaptive, hbm_variant,
                                                    merge_segments, transfer)
from windmill_fe.solvers.continuation import ContinuationWarning, continue_branch
from windmill_fe.solvers.newton import solve_point

__all__ = ["multiplied_formulation", "new_harmonics_blocks", "critical_direction",
           "resonance_of",
           "locate_period_doubling", "switch_branch", "follow_picture", "Q_MAX"]

#: tori continued from one Neimark–Sacker point, at most
TORUS_MAX_POINTS = 40
#: largest q of a sub-harmonic resonance μ = e^{2πi p/q} that is followed (issue 22.2)
Q_MAX = 32
#: |arg μ / 2π − p/q| below which a Neimark–Sacker multiplier is resonant with p/q (the
#: fractions of denominator ≤ 32 are ~1e-3 apart: a looser bound would call every angle
#: resonant)
RESONANCE_TOL = 1e-4


def multiplied_formulation(form, ratio: int):
    """The HBM of ``form``'s problem with ν' = ratio·ν and harmonics 0..ratio·k_max (the ν
    orbit's harmonic k is harmonic ratio·k there)."""
    return hbm_variant(form, ratio * int(form.harmonics.max()), nu=ratio * form.nu)


def new_harmonics_blocks(form2, ratio: int) -> np.ndarray:
    """Indices of the unknowns of ``form2`` at harmonics k' not multiple of ``ratio`` (the
    frequencies the ν orbit does not have)."""
    blocks = [k for k in form2.harmonics for _ in ((0,) if k == 0 else (0, 1))]
    blocks = np.asarray(blocks, int)
    new = np.repeat(blocks % ratio != 0, form2.n_u)
    return np.flatnonzero(new)


def _dense(J):
    return J.toarray() if sp.issparse(J) else np.asarray(J)


def critical_direction(form2, y2, lam, ratio: int = 2):
    """(g, φ): g = sign(det J'_new) σ_min(J'_new) of the Jacobian block on the new harmonics
    (zero at the bifurcation) and φ (n_unknowns,) its right singular vector, unit norm."""
    idx = new_harmonics_blocks(form2, ratio)
    J = _dense(form2.jacobian(y2, lam)[0])[np.ix_(idx, idx)]
    _, s, vt = np.linalg.svd(J)
    sign, _ = np.linalg.slogdet(J)
    phi = np.zeros(form2.n_unknowns)
    phi[idx] = vt[-1]
    return float(sign * s[-1]), phi


def locate_period_doubling(form, lam_a, y_a, lam_b, y_b, ratio: int = 2, xtol=1e-10):
    """(λ*, y*, form2, φ) of the bifurcation between two points (λ_a, y_a), (λ_b, y_b) of the
    ν branch: Brent on g(λ) (module doc); None when g does not change sign there."""
    form2 = multiplied_formulation(form, ratio)
    cache = {}

    def solve(lam):
        w = (lam - lam_a) / (lam_b - lam_a) if lam_b != lam_a else 0.0
        y, _ = solve_point(form, lam, (1 - w) * y_a + w * y_b)
        g, phi = critical_direction(form2, transfer(y, lam, form, form2), lam, ratio)
        cache[lam] = (y, phi)
        return g

    ga, gb = solve(lam_a), solve(lam_b)
    if not ga * gb < 0:
        return None
    lam_s = brentq(solve, lam_a, lam_b, xtol=xtol * max(1.0, abs(lam_a)), rtol=1e-12)
    solve(lam_s)
    y, phi = cache[lam_s]
    return lam_s, y, form2, phi


def _bordered_newton(form2, y0, lam0, phi, y_ref, delta, tol, max_iter=30):
    """Newton on [R'(y, λ); φ·(y − y_ref) − δ] = 0 from (y0, λ0): (y, λ) or None."""
    y, lam = np.array(y0, float), float(lam0)
    for _ in range(max_iter):
        R, J, dR = form2.residual_and_jacobian(y, lam, dlam=True)
        c = float(phi @ (y - y_ref) - delta)
        if np.linalg.norm(R) <= tol and abs(c) <= tol:
            return y, lam
        if sp.issparse(J):
            A = sp.bmat([[J, dR[:, None]], [phi[None, :], None]], format="csc")
            step = spla.spsolve(A, -np.r_[R, c])
        else:
            A = np.block([[J, dR[:, None]], [phi[None, :], np.zeros((1, 1))]])
            try:
                step = sla.solve(A, -np.r_[R, c])
            except (sla.LinAlgError, ValueError):
                return None
        if not np.all(np.isfinite(step)):
            return None
        y, lam = y + step[:-1], lam + float(step[-1])
    return None


def _new_part(form2, y, ratio):
    return np.asarray(y)[new_harmonics_blocks(form2, ratio)]


def switch_branch(form, lam_s, y_s, lo, hi, *, ratio: int = 2, form2=None, phi=None,
                  delta: float | None = None, adaptive: dict | None = None, **continue_kw):
    """The bifurcated ν' = ratio·ν branch from the bifurcation point (λ*, y*) of ``form``'s
    branch, continued within [lo, hi] away from λ* until it merges back (module doc).
    ``adaptive``: options of :func:`continue_adaptive` (adaptive H on the new branch).
    Returns (Branch, info) or (None, reason)."""
    if form2 is None:
        form2 = multiplied_formulation(form, ratio)
    y2 = transfer(y_s, lam_s, form, form2)
    if phi is None:
        _, phi = critical_direction(form2, y2, lam_s, ratio)
    tol = float(form2.default_tol)
    scale = max(1.0, float(np.abs(y2).max()))
    found = None
    for d in ((delta,) if delta is not None else (1e-2 * scale, 3e-3 * scale, 3e-2 * scale)):
        got = _bordered_newton(form2, y2 + d * phi, lam_s, phi, y2, d, tol)
        if got is not None and np.abs(_new_part(form2, got[0], ratio)).max() > 0.25 * d \
                and lo <= got[1] <= hi:
            found = (got, d)
            break
    if found is None:
        return None, (f"no {ratio}ν solution near {form.parameter.name} = {lam_s:.8g} "
                      f"from the critical direction")
    (y_new, lam_new), d = found
    side = math.copysign(1.0, lam_new - lam_s) if lam_new != lam_s else 1.0
    target = hi if side > 0 else lo
    if target == lam_new:
        return None, "the bifurcated branch starts on the bound of the range"
    prev = {"odd": _new_part(form2, y_new, ratio)}
    merged = {}

    def stop(point):
        # (an adaptive-H segment's own formulation; the harmonic-major unknowns of two H
        # share their leading entries, compared over the common ones)
        f_pt = point.get("formulation", form2)
        odd = _new_part(f_pt, point["y"], ratio)
        m = min(odd.size, prev["odd"].size)
        s = float(odd[:m] @ prev["odd"][:m])
        small = np.abs(odd).max() < 1e-8 * max(1.0, float(np.abs(point["y"]).max()))
        if s < 0 or small:
            merged.update(parameter=point["parameter"], a=prev.get("point"))
            return True
        prev["odd"] = odd
        prev["point"] = (float(point["parameter"]), np.array(point["y"]), f_pt)
        return False

    kw = dict(continue_kw)
    kw["lam_bounds"] = (lo, hi)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ContinuationWarning)
        if adaptive:
            br = _adaptive_from_bifurcation(form2, lam_new, target, y_new, stop, merged,
                                            ratio, adaptive, kw)
        else:
            br = continue_branch(form2, lam_new, target, y_new, stop=stop, **kw)
    info = {"delta": d, "start": float(lam_new)}
    if merged:
        # the last point crossed back through the ν branch: drop it, locate the merge (the
        # ν branch's other bifurcation) and end the branch on it
        info["merge"] = float(merged["parameter"])
        if br.n_points > 1:
            n = br.n_points - 1
            where = merged["parameter"]
            br = _replace(
                br, events=[e for e in br.events if int(e.get("index", 0)) < n],
                status="complete", stop_reason="stopped",
                **{f: getattr(br, f)[:n] for f in br._arrays if getattr(br, f) is not None})
            end = _merge_point(form, merged, ratio, lo, hi) if merged.get("a") else None
            if end is not None:
                lam_m, y_m = end
                f_a = merged["a"][2]
                br = _append_point(br, f_a, transfer(y_m, lam_m, form, f_a), lam_m,
                                   continue_kw.get("stability", True))
                info["merge"] = where = float(lam_m)
                info["merge_located"] = True
            br.message = (f"merged back into the {form.nu}ν branch at {form.parameter.name} "
                          f"{'=' if end is not None else '≈'} {where:.8g}")
    return br, info


def _adaptive_from_bifurcation(form2, lam_new, target, y_new, stop, merged, ratio, adaptive,
                               kw):
    """Adaptive H on a switched branch: first at the switching H until its new harmonics are
    well away from zero (≥ 5 % of the orbit's largest unknown: a re-solve by Newton at fixed λ
    next to the pitchfork could fall back onto the ν branch or its mirror), then
    :func:`continue_adaptive` from there; one Branch of both."""
    def away(point):
        if stop(point):
            return True
        odd = _new_part(form2, point["y"], ratio)
        return bool(np.abs(odd).max() >= 0.05 * np.abs(point["y"]).max())

    pre = continue_branch(form2, lam_new, target, y_new, stop=away, **kw)
    if merged or pre.stop_reason != "stopped" or pre.n_points < 2:
        return _with_h(pre, form2)
    lam_a, y_a = float(pre.parameters[-1]), pre.states[-1]
    lo, hi = kw["lam_bounds"]
    tgt = hi if pre.dlam_ds[-1] >= 0 else lo
    if tgt == lam_a:
        return _with_h(pre, form2)
    rest = continue_adaptive(form2, lam_a, tgt, y_a, stop=stop, **{**adaptive, **kw})
    head = _replace(pre, **{f: getattr(pre, f)[:-1] for f in pre._arrays
                            if getattr(pre, f) is not None},
                    events=[e for e in pre.events if int(e.get("index", 0)) < pre.n_points - 1])
    return merge_segments([(int(form2.harmonics.max()), head), (None, rest)])


def _with_h(br, form):
    """An adaptive-H branch of one segment (H of ``form`` at every point)."""
    return _replace(br, harmonics_per_point=np.full(br.n_points, int(form.harmonics.max())),
                    truncation_error=np.full(br.n_points, np.nan))


def _replace(br, **kw):
    import dataclasses
    return dataclasses.replace(br, **kw)


def _merge_point(form, merged, ratio, lo, hi):
    """(λ*, y*) of the ν branch where the bifurcated branch merged back, between its last
    point a and the point past the merge (the path turns through the pitchfork, so λ* may lie
    a step beyond either): the critical block's zero (:func:`locate_period_doubling`) in
    the bracket between them, else in the steps beyond; None if not found."""
    lam_a, y_a, f_a = merged["a"]
    lam_b = float(merged["parameter"])
    y_nu = transfer(y_a, lam_a, f_a, form)          # the ν part (even harmonics)
    span = lam_b - lam_a
    for a, b in ((lam_a, lam_b), (lam_b, lam_b + span), (lam_b + span, lam_b + 2 * span),
                 (lam_a - span, lam_a)):
        a, b = min(max(a, lo), hi), min(max(b, lo), hi)
        if a == b:
            continue
        try:
            ya, _ = solve_point(form, a, y_nu)
            yb, _ = solve_point(form, b, ya)
            loc = locate_period_doubling(form, a, ya, b, yb, ratio)
        except (ConvergenceError, ValueError, np.linalg.LinAlgError):
            continue
        if loc is not None:
            return loc[0], loc[1]
    return None


def _append_point(br, form, y, lam, stability):
    """The branch with one more point (y, λ) of ``form`` at its end (the merge point)."""
    from windmill_fe.solvers.branch_events import spectral_radius
    sol = form.solution(y, lam, bool(stability))
    amps = sol.amplitudes()
    n_y = br.states.shape[1]
    st = np.full((1, max(n_y, y.size)), np.nan)
    st[0, :y.size] = y
    states = br.states
    if y.size > n_y:
        states = np.hstack([states, np.full((br.n_points, y.size - n_y), np.nan)])
    kw = dict(
        parameters=np.r_[br.parameters, lam], speeds=np.r_[br.speeds, sol.speed],
        states=np.vstack([states, st]),
        amplitudes=np.vstack([br.amplitudes, [[amps.get(k, np.nan) for k in br.output_names]]]),
        stable=np.r_[br.stable, bool(sol.stable) if sol.stable is not None else False],
        spectral_radius=np.r_[br.spectral_radius, spectral_radius(sol)],
        residual_norms=np.r_[br.residual_norms, float(np.linalg.norm(form.residual(y, lam)))],
        iterations=np.r_[br.iterations, 0], arclength=np.r_[br.arclength, br.arclength[-1]],
        dlam_ds=np.r_[br.dlam_ds, br.dlam_ds[-1]], arc=np.r_[br.arc, br.arc[-1]])
    if br.harmonics_per_point is not None:
        kw["harmonics_per_point"] = np.r_[br.harmonics_per_point, int(form.harmonics.max())]
        kw["truncation_error"] = np.r_[br.truncation_error, np.nan]
    return _replace(br, **kw)


# ============================================================================ the picture

def _torus_from(form, branch, event, lo, hi, max_points=TORUS_MAX_POINTS):
    """The torus born at a Neimark–Sacker event of ``branch`` (issue 22.3: the two-frequency
    HBM of :mod:`windmill_fe.solvers.quasi_periodic`, started from the branch point nearest
    the event by :func:`~windmill_fe.solvers.torus_continuation.quasi_periodic_from_neimark_sacker`
    and continued by :func:`~windmill_fe.solvers.torus_continuation.continue_torus` towards
    the end of the range on the side where the periodic orbit is unstable, at most
    ``max_points`` tori). Returns (TorusBranch or None, a note)."""
    try:
        from windmill_fe.solvers.torus_continuation import (continue_torus,
                                                            quasi_periodic_from_neimark_sacker)
    except ImportError:
        return None, "no torus computed (two-frequency HBM not available)"
    i = int(event.get("index", 0))
    if not 1 <= i < branch.n_points:
        return None, "no torus computed (the event is at the end of the branch)"
    lam_e = float(event["parameter"])
    j = min((i - 1, i), key=lambda k: abs(float(branch.parameters[k]) - lam_e))
    unstable = i if not branch.stable[i] else i - 1
    target = hi if float(branch.parameters[unstable]) > lam_e else lo
    try:
        qp, start = quasi_periodic_from_neimark_sacker(_fixed(form, branch, j),
                                                       branch.state_of(j),
                                                       float(branch.parameters[j]))
        tb = continue_torus(qp, start, target, max_points=max_points)
    except (ConvergenceError, ValueError, np.linalg.LinAlgError) as exc:
        return None, f"no torus found: {exc}"
    return tb, f"torus continued ({len(tb)} tori, {tb.status})"


def _torus_summary(tb) -> dict:
    """JSON of a TorusBranch for the picture's event: its extent, rotation numbers ω₂/Ω and
    largest amplitudes."""
    lam = np.asarray(tb.parameters, float)
    rho = tb.rotation_numbers
    amps = np.asarray(tb.amplitudes, float)
    return {"n_points": len(tb), "status": tb.status, "message": tb.message,
            "parameter": [float(lam.min()), float(lam.max())],
            "rotation_number": [float(rho.min()), float(rho.max())],
            "max_amplitudes": {name: float(amps[:, k].max())
                               for k, name in enumerate(tb.output_names)}}


def resonance_of(mu):
    """(p, q) when |arg μ| / 2π is within RESONANCE_TOL of p/q with 3 ≤ q ≤ Q_MAX, else None
    (μ = ±1 are the fold and the period doubling)."""
    if mu is None:
        return None
    frac = abs(math.atan2(float(np.imag(mu)), float(np.real(mu)))) / (2 * math.pi)
    f = Fraction(frac).limit_denominator(Q_MAX)
    if f.denominator > 2 and abs(frac - float(f)) < RESONANCE_TOL:   # (q = 1, 2: ±1)
        return f.numerator, f.denominator
    return None


def follow_picture(form, lam0: float, lam1: float, y0=None, *, adaptive: dict | None = None,
                   subharmonic: str | None = "auto", max_branches: int = 8,
                   nu_max: int = 64, tori: bool = True, progress: bool | None = False,
                   **continue_kw) -> BranchPicture:
    """Every periodic branch from the ν branch of ``form`` over [λ0, λ1]: the branch itself
    (adaptive H with ``adaptive`` = options of :func:`continue_adaptive`, else ``form``'s
    set), then from every period doubling on it the 2ν branch (located, switched and
    continued: :func:`switch_branch`), recursively (a cascade) up to ``max_branches``
    branches and ν ≤ ``nu_max``; at a Neimark–Sacker multiplier e^{2πi p/q} (q ≤ Q_MAX) the
    qν branch is tried too (``subharmonic='auto'``; else the event only names p/q); from every
    Neimark–Sacker point the torus is continued (``tori``; :func:`_torus_from`: its summary in
    the event's ``torus``, the TorusBranch in ``picture.tori[event['torus_index']]``). Returns
    a :class:`~windmill_fe.results.periodic.BranchPicture` (branches and linking events)."""
    t0 = time.perf_counter()
    lo, hi = min(lam0, lam1), max(lam0, lam1)
    kw = dict(continue_kw, progress=progress)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ContinuationWarning)
        root = (continue_adaptive(form, lam0, lam1, y0, **{**adaptive, **kw}) if adaptive
                else continue_branch(form, lam0, lam1, y0, **kw))
    branches = [root]
    forms = [form]
    events = []
    children = {}      # branch index -> (parent, ratio, λ where it merged back or None)
    torus_branches = []
    todo = [0]
    while todo:
        b = todo.pop(0)
        br, f = branches[b], forms[b]
        if any(x.status == "interrupted" for x in branches):
            break       # Ctrl-C: the branches so far, nothing more
        for ev in _branch_events(br, b):
            events.append(ev)
        for e in br.events:
            if e["kind"] != "stability_change":
                continue
            kind = e.get("bifurcation")
            i = int(e.get("index", 0))
            if kind == "period_doubling":
                ratio, label = 2, "period_doubling"
            elif kind == "neimark_sacker":
                res = resonance_of(complex(*e.get("multiplier", [0.0, 0.0])))
                ev = {"kind": "neimark_sacker", "parameter": float(e["parameter"]),
                      "links": [b], "detail": e.get("detail", "")}
                torus, note = ((None, "tori not followed (tori=False)") if not tori else
                               _torus_from(f, br, e, lo, hi))
                ev["torus"] = None if torus is None else _torus_summary(torus)
                ev["detail"] += "; " + note
                if torus is not None:
                    ev["torus_index"] = len(torus_branches)
                    torus_branches.append(torus)
                if res is not None:
                    ev["resonance"] = {"p": res[0], "q": res[1]}
                events.append(ev)
                if res is None or subharmonic != "auto":
                    continue
                ratio, label = res[1], "subharmonic_resonance"
            else:
                continue
            if len(branches) >= max_branches or ratio * f.nu > nu_max or not 1 <= i < br.n_points:
                if label == "period_doubling":
                    events.append({"kind": "period_doubling", "parameter": float(e["parameter"]),
                                   "links": [b], "detail": "not followed (limits)"})
                continue
            ev = {"kind": "period_doubling" if label == "period_doubling" else "branch_point",
                  "parameter": float(e["parameter"]), "links": [b], "nu": [f.nu, ratio * f.nu]}
            if label != "period_doubling":
                ev["detail"] = f"sub-harmonic resonance p/q = {res[0]}/{res[1]}"
            # the critical block's zero (this truncation's own bifurcation) may lie a step
            # away from the stability change located on Hill's multipliers: the bracket
            # around the event first, then its neighbours
            loc = None
            for j in (i, i + 1, i - 1, i + 2, i - 2):
                if not 1 <= j < br.n_points:
                    continue
                try:
                    fb = _fixed(f, br, j - 1)
                    fa = _fixed(f, br, j)
                    loc = locate_period_doubling(
                        fb, br.parameters[j - 1], br.state_of(j - 1), br.parameters[j],
                        transfer(br.state_of(j), br.parameters[j], fa, fb), ratio)
                except (ConvergenceError, ValueError, np.linalg.LinAlgError) as exc:
                    ev["detail"] = f"not located: {exc}"
                if loc is not None:
                    ev.pop("detail", None) if label == "period_doubling" else None
                    break
            if loc is None:
                ev.setdefault("detail", "the critical block does not change sign between the "
                              "points: not switched")
                events.append(ev)
                continue
            lam_s, y_s, form2, phi = loc
            ev["parameter"] = float(lam_s)
            ev["located"] = "critical_block"
            # the far end of a branch switched already (it merged back into b here)
            twin = next((c for c, (pa, r, m) in children.items() if pa == b and r == ratio
                         and m is not None and abs(m - lam_s) <= 0.02 * (hi - lo)), None)
            if twin is not None:
                ev.update(links=[b, twin], detail=f"where branch {twin} merges back")
                events.append(ev)
                continue
            child, info = switch_branch(fb, lam_s, y_s, lo, hi, ratio=ratio, form2=form2,
                                        phi=phi, adaptive=_scaled(adaptive, ratio), **kw)
            if child is None:
                ev["detail"] = (ev.get("detail", "") + "; " + info).strip("; ")
                events.append(ev)
                continue
            branches.append(child)
            forms.append(form2)
            children[len(branches) - 1] = (b, ratio, info.get("merge"))
            ev["links"] = [b, len(branches) - 1]
            if "merge" in info:
                ev["merge"] = info["merge"]
            events.append(ev)
            todo.append(len(branches) - 1)
    status = ("complete" if all(x.status == "complete" for x in branches) else
              "interrupted" if any(x.status == "interrupted" for x in branches) else
              next(x.status for x in branches if x.status != "complete"))
    msgs = [f"branch {k} (ν = {x.nu}): {x.status}, {x.message}" for k, x in enumerate(branches)]
    pic = BranchPicture.from_branches(branches, events, status=status,
                                      message="; ".join(msgs),
                                      elapsed=time.perf_counter() - t0,
                                      harmonics=[int(x.harmonics.max()) for x in forms])
    pic.tori = torus_branches     # the TorusBranch of each event's ``torus_index`` (not saved)
    return pic


def _scaled(adaptive, ratio):
    """The adaptive-H bounds of a ν' = ratio·ν branch: the same engine orders (H in
    harmonics of Ω/ν', so ratio times as many)."""
    if not adaptive:
        return adaptive
    out = dict(adaptive)
    for key in ("h_min", "h_max"):
        if out.get(key) is not None:
            out[key] = int(out[key]) * ratio
    return out


def _fixed(form, br, i):
    """The formulation of point i of a branch (its own H on an adaptive branch)."""
    if br.harmonics_per_point is None or int(br.harmonics_per_point[i]) == int(
            form.harmonics.max()):
        return form
    return hbm_variant(form, int(br.harmonics_per_point[i]))


def _branch_events(br: Branch, b: int) -> list:
    """The picture's events of one branch: folds and branch points (linked to it)."""
    out = []
    for e in br.events:
        if e["kind"] in ("fold", "branch_point"):
            d = {"kind": e["kind"], "parameter": float(e["parameter"]), "links": [b]}
            if e.get("grazing") is not None:
                d["grazing"] = bool(e["grazing"])
            out.append(d)
    return out
