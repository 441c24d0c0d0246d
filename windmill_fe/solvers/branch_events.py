"""Events between consecutive points of a continuation (used by :mod:`.continuation`).

* fold: dλ/ds changes sign; located by cubic Hermite interpolation, then by false position on
  dλ/ds = 0 along the branch, or — at a kink-fold of a non-smooth law, where dλ/ds jumps
  through 0 — where the two sides' lines meet; at the end of the branch only one fold per
  real turning point of λ is kept (``confirm_folds``, hysteresis ``fold_tol``), a corner one
  marked ``grazing`` (``mark_grazing``); (``split_minor_folds``, the earlier rule: pairs of
  folds closer than ``fold_tol`` in λ);
* branch point: det [[F_y F_λ], [tᵀ]] changes sign (linear interpolation);
* stability change: the formulation's stable flag changes; located by false position on the
  spectral radius along the branch (``refine_stability_change``); the critical multiplier's
  kind by the pair structure of the multipliers (``classify_multiplier``).

Points are the tracer's (z, t, det, R, it, s) records; ``tr`` maps z to (y, λ) and corrects.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["detect_events", "refine_fold", "refine_deferred_folds", "hermite_fold", "split_minor_folds",
           "turning_points", "confirm_folds", "mark_grazing", "classify_multiplier",
           "refine_stability_change",
           "spectral_radius", "critical_multiplier", "multipliers"]


def split_minor_folds(events, fold_tol):
    """(events, minor): successive fold pairs closer than fold_tol in λ, and the stability
    changes located at those folds, move to ``minor``."""
    if fold_tol <= 0:
        return events, []
    folds = [e for e in events if e["kind"] == "fold"]
    drop = set()
    i = 0
    while i < len(folds) - 1:
        a, b = folds[i], folds[i + 1]
        if abs(a["parameter"] - b["parameter"]) < fold_tol:
            drop.update({id(a), id(b)})
            i += 2
        else:
            i += 1
    if not drop:
        return events, []
    return _split_off(events, folds, drop)


def _split_off(events, folds, drop):
    """(kept, minor): the folds whose id is in ``drop`` and the stability changes located at
    them move to minor."""
    idx = {e["index"] for e in folds if id(e) in drop}
    keep, minor = [], []
    for e in events:
        if id(e) in drop or (e["kind"] == "stability_change" and e["index"] in idx
                             and "at the fold" in e.get("detail", "")):
            minor.append(e)
        else:
            keep.append(e)
    return keep, minor


def turning_points(lam, fold_tol) -> list[tuple[int, float, int, int]]:
    """Where a path λ_0, λ_1, … (the accepted points in order) really turns back: the extrema
    of λ from which λ retreats by more than ``fold_tol`` before the path turns again
    (hysteresis: a wiggle smaller than fold_tol is no turn, a turn is confirmed by the points
    after it, not by one tangent). Returns [(k, direction, first, confirm)]: the extremal
    point k, +1 for a maximum of λ (−1 a minimum), the first point of the monotone run that
    ends at k and the point that confirmed the turn."""
    lam = np.asarray(lam, float)
    out = []
    if lam.size < 3:
        return out
    moved = np.flatnonzero(np.abs(lam - lam[0]) > fold_tol)
    if not moved.size:
        return out
    direction = 1.0 if lam[moved[0]] > lam[0] else -1.0
    ext, first = 0, 0
    for i in range(1, lam.size):
        if direction * (lam[i] - lam[ext]) > 0:
            ext = i
        elif direction * (lam[ext] - lam[i]) > fold_tol:
            out.append((ext, direction, first, i))
            direction, first, ext = -direction, ext, i
    return out


def confirm_folds(events, lam, dlam, fold_tol, kink_jump=0.1):
    """(events, minor): keep one fold per real turning point of the path (``turning_points``
    of the accepted points' λ with hysteresis ``fold_tol``) — of the candidate folds (sign
    changes of the tangent's dλ/ds) between the run's start and the point that confirmed the
    turn, the one with the extreme λ (none: the extremal point itself, ``located`` 'extremum')
    —, and move every other candidate fold to ``minor`` with the stability changes located at
    them (on a kinked contact law the tangent's dλ/ds flips sign at points where the branch
    does not turn back: the Jacobian jumps where a sample enters contact). A kept fold whose
    located at a corner (``located`` 'kink' by :func:`refine_fold`, or reached by the
    continuation's corner crossing, ``corner``) where the tangent's dλ/ds jumps by more than
    ``kink_jump`` between the points around it (``dlam``) gets ``grazing`` = True
    (:func:`mark_grazing`): the turn of a kinked law where a contact starts or ends, not a
    smooth fold (``grazing`` = False; through a smooth fold dλ/ds passes 0 continuously, and
    the AFT's sample-by-sample kinks near it jump dλ/ds by a few 1e-2 at most on the peer
    case of :mod:`benchmarks.periodic`, the grazing corner by 0.3 there and ~2 on the rig)."""
    folds = [e for e in events if e["kind"] == "fold"]
    keep_ids, added = set(), False
    for k, direction, first, confirm in turning_points(lam, fold_tol):
        cands = [e for e in folds if first < e["index"] <= confirm and id(e) not in keep_ids]
        if cands:
            best = max(cands, key=lambda e: direction * e["parameter"])
            if direction * (lam[k] - best["parameter"]) > 0:   # the point is beyond it
                best["parameter"] = float(lam[k])
                best["located"] = "extremum"
        else:
            best = {"kind": "fold", "index": k + 1, "parameter": float(lam[k]),
                    "detail": "λ turns back", "located": "extremum"}
            events.append(best)
            folds.append(best)
            added = True
        keep_ids.add(id(best))
        i = min(max(int(best["index"]), 1), len(dlam) - 1)
        if best.get("located") == "kink" or best.get("corner"):
            mark_grazing(best, dlam[i - 1], dlam[i], kink_jump)
        else:
            best["grazing"] = False
    keep, minor = _split_off(events, folds, {id(e) for e in folds if id(e) not in keep_ids})
    if added:   # a fold placed at an extremum was appended: back into path order
        keep.sort(key=lambda e: e["index"])
    return keep, minor


def mark_grazing(fold, dlam_before, dlam_after, kink_jump=0.1):
    """Label a fold ``grazing`` when dλ/ds changes sign with a jump larger than ``kink_jump``
    between the points on its two sides (a corner of the branch: the tangent jumps)."""
    g = bool(dlam_before * dlam_after < 0 and abs(dlam_after - dlam_before) > kink_jump)
    fold["grazing"] = g
    if g:
        fold["detail"] = ("the branch turns back at a corner (a kinked law: a contact starts "
                          "or ends, grazing)")
    return g


def spectral_radius(sol) -> float:
    mu = multipliers(sol)
    return float(np.max(np.abs(mu))) if mu is not None and len(mu) else float("nan")


def multipliers(sol):
    mu = getattr(sol, "multipliers", None)
    if mu is not None:
        return np.asarray(mu, complex)
    ex = getattr(sol, "exponents", None)
    if ex is not None:
        T = getattr(sol, "period", None)
        if T and np.isfinite(T):
            return np.exp(np.asarray(ex, complex) * T)
    return None


def critical_multiplier(sol):
    mu = multipliers(sol)
    if mu is None or not len(mu):
        return None
    return complex(mu[int(np.argmax(np.abs(mu)))])


def hermite_fold(p, q):
    """(w, λ) at the extremum of λ(s) by cubic Hermite interpolation on [p, q], w ∈ (0, 1)."""
    h = q.s - p.s
    l0, l1 = p.z[-1], q.z[-1]
    d0, d1 = p.t[-1] * h, q.t[-1] * h
    # λ(w) = h00 l0 + h10 d0 + h01 l1 + h11 d1; derivative quadratic a w² + b w + c
    a = 6 * l0 + 3 * d0 - 6 * l1 + 3 * d1
    b = -6 * l0 - 4 * d0 + 6 * l1 - 2 * d1
    c = d0
    roots = np.roots([a, b, c]) if abs(a) > 1e-300 else (np.array([-c / b]) if b else [])
    roots = [float(r.real) for r in np.atleast_1d(roots) if abs(np.imag(r)) < 1e-12
             and 0 <= r.real <= 1]
    w = roots[0] if roots else 0.5
    lam = ((2 * w ** 3 - 3 * w ** 2 + 1) * l0 + (w ** 3 - 2 * w ** 2 + w) * d0
           + (-2 * w ** 3 + 3 * w ** 2) * l1 + (w ** 3 - w ** 2) * d1)
    return w, lam


def refine_fold(tr, p, q, max_iter=8):
    """Point with dλ/ds = 0 between p and q by false position (Illinois) on the projected
    arclength along p's tangent: (point, how) with how "secant" (|dλ/ds| < 1e-7), "kink" or
    None (not converged; point is the last iterate), or (None, None) if a corrector fails
    first. At a kink-fold of a non-smooth law dλ/ds jumps through 0 and is flat on either
    side: two iterates that leave it within 1 % of the bracket end on their side stop the
    search, and the point is the branch point where the two sides' lines meet (or the
    iterate with the extreme λ, if that is more extreme): more iterations would only bisect
    the jump."""
    s1 = float(p.t @ (q.z - p.z))
    if s1 <= 0:
        return None, None
    up = 1.0 if p.t[-1] > 0 else -1.0   # λ rises to the fold (a maximum) or falls to it
    extreme = None
    sides = {}
    a, fa = 0.0, p.t[-1]
    b, fb = s1, q.t[-1]
    ends = {1.0 if fa > 0 else -1.0: fa, 1.0 if fb > 0 else -1.0: fb}  # unhalved end values
    w, _ = hermite_fold(p, q)
    s = w * s1
    best = None
    side = 0
    flat = 0
    for _ in range(max_iter):
        res = tr.correct(p.z + s * p.t, p.t)
        if res is None:
            return best, None
        z, rn, it, A = res
        t, det = tr.tangent(A, p.t)
        f = t[-1]
        best = (z, t, det, rn, it)
        if extreme is None or up * z[-1] > up * extreme[0][-1]:
            extreme = best
        if abs(f) < 1e-7:
            return best, "secant"
        sgn = 1.0 if f > 0 else -1.0
        sides[sgn] = (s, z[-1], f / float(t @ p.t))   # (σ, λ, dλ/dσ) of the last iterate
        end = ends.get(sgn)
        if end is not None and abs(f - end) < 0.01 * abs(end):
            flat += 1
            if flat >= 2:
                if len(sides) == 2:   # the corner: where the two sides' lines meet
                    (sa, la, ma), (sb, lb, mb) = sides[1.0], sides[-1.0]
                    if ma != mb:
                        sc = (lb - la + ma * sa - mb * sb) / (ma - mb)
                        res = tr.correct(p.z + sc * p.t, p.t) if 0 < sc < s1 else None
                        if res is not None and up * res[0][-1] > up * extreme[0][-1]:
                            zc, rnc, itc, Ac = res
                            tc, detc = tr.tangent(Ac, p.t)
                            extreme = (zc, tc, detc, rnc, itc)
                return extreme, "kink"
        ends[1.0 if f > 0 else -1.0] = f
        if np.sign(f) == np.sign(fa):
            a, fa = s, f
            if side == -1:
                fb *= 0.5
            side = -1
        else:
            b, fb = s, f
            if side == 1:
                fa *= 0.5
            side = 1
        s = (a * fb - b * fa) / (fb - fa)
        if abs(b - a) < 1e-12 * max(1.0, s1):
            break
    return best, None


def _refine_fold_event(tr, form, ev, p, q):
    """Locate the fold event ``ev`` between the accepted points p and q by :func:`refine_fold`
    (in place: parameter, arclength, located, residual_norm, amplitudes); it keeps its
    Hermite location when the search does not settle."""
    best, how = refine_fold(tr, p, q)
    if best is not None and (how == "kink" or abs(best[1][-1]) < 0.1 * max(
            abs(p.t[-1]), abs(q.t[-1]))):
        z, t, det, rn, it = best
        ev["parameter"] = tr.lam(z)
        ev["arclength"] = float(p.s + np.linalg.norm(z - p.z))
        ev["located"] = "kink" if how == "kink" else "secant"
        ev["residual_norm"] = rn
        try:
            sol = form.solution(tr.y(z), tr.lam(z), False)
            ev["amplitudes"] = sol.amplitudes()
        except Exception:  # amplitudes are a convenience
            pass


def refine_deferred_folds(tr, form, events, deferred, lam, fold_tol, hook=None) -> int:
    """Locate (:func:`refine_fold`) only those deferred fold candidates that
    :func:`confirm_folds` can keep — on a kinked law most sign changes of dλ/ds are not turns
    of the branch (issue 17: 20 of 22 on the NLvib case), and each search costs ~14
    evaluations. ``deferred``: [(event, p, q, y_q, λ_q)] as :func:`detect_events` left them
    (Hermite-located); ``lam``: the accepted points' λ.

    Per turning point (the windows of :func:`confirm_folds`, in its order and with its
    exclusion of already kept folds) the candidate with the most extreme λ is wanted. A
    deferred one is bounded by the most extreme of λ_p, λ_q and its Hermite estimate plus
    ``fold_tol`` (the located fold lies on the branch between p and q; a bulge beyond both
    ends and the cubic by more than the hysteresis is not resolved by the steps anyway):
    candidates are located in the order of that bound until the best located one beats the
    bounds of all others — then :func:`confirm_folds` keeps the same fold as if every
    candidate had been located, and the rest stay Hermite-located (they go to
    ``Branch.minor_events``). ``hook(y, λ)`` (the formulation's ``update_reference``) is called
    with each candidate's q before its search, as at detection. Returns how many were
    located."""
    pend = {id(d[0]): d for d in deferred}
    if not pend:
        return 0
    folds = [e for e in events if e["kind"] == "fold"]
    keep_ids, n = set(), 0
    for k, direction, first, confirm in turning_points(lam, fold_tol):
        cands = [e for e in folds if first < e["index"] <= confirm and id(e) not in keep_ids]
        best = None
        while cands:
            def key(e):
                d = pend.get(id(e))
                if d is None:
                    return direction * e["parameter"]
                _, p, q, _, lq = d
                return max(direction * tr.lam(p.z), direction * lq,
                           direction * e["parameter"]) + fold_tol
            best = max(cands, key=key)
            d = pend.pop(id(best), None)
            if d is None:
                break
            ev, p, q, yq, lq = d
            if hook is not None:
                hook(yq, lq)
            try:
                _refine_fold_event(tr, form, ev, p, q)
            except (RuntimeError, ArithmeticError, ValueError, np.linalg.LinAlgError):
                pass   # (a failed search: the Hermite location stays, as when it does not settle)
            n += 1
        if best is not None:
            keep_ids.add(id(best))
    return n


def detect_events(tr, form, p, q, recs, events, index, refine, stability, hook,
                  deferred=None):
    """Append to ``events`` the fold, branch point and stability change between the accepted
    points p and q (records ``recs[-2:]``), with ``tr`` the continuation's tracer.
    ``deferred``: a list to which fold candidates are appended unlocated (with their points)
    for :func:`refine_deferred_folds` — except where the stability changes in the same step
    (the stability change is placed at the located fold); None: locate every fold now."""
    rp, rq = recs[-2], recs[-1]
    lp, lq = tr.lam(p.z), tr.lam(q.z)
    # ---------------------------------------------------------------- fold
    if np.sign(p.t[-1]) != np.sign(q.t[-1]) and p.t[-1] != 0:
        ev = {"kind": "fold", "index": index, "detail": "dλ/ds changes sign"}
        w, lam_h = hermite_fold(p, q)
        ev["parameter"] = float(lam_h * tr.ls)
        ev["arclength"] = float(p.s + w * (q.s - p.s))
        ev["located"] = "hermite"
        stability_flips = (stability and rp["stable"] is not None and rq["stable"] is not None
                           and bool(rp["stable"]) != bool(rq["stable"]))
        if refine and deferred is not None and not stability_flips:
            # located later, and only if it can be a reported fold (refine_deferred_folds)
            deferred.append((ev, p, q, tr.y(q.z), lq))
        elif refine:
            _refine_fold_event(tr, form, ev, p, q)
        events.append(ev)
    # ---------------------------------------------------------------- branch point
    if p.det != 0 and q.det != 0 and p.det != q.det:
        events.append({"kind": "branch_point", "index": index,
                       "parameter": float(0.5 * (lp + lq)), "arclength": 0.5 * (p.s + q.s),
                       "detail": "det [[F_y F_λ], [tᵀ]] changes sign"})
    # ---------------------------------------------------------------- stability change
    if stability and rp["stable"] is not None and rq["stable"] is not None and \
            bool(rp["stable"]) != bool(rq["stable"]):
        ra, rb = rp["rho"], rq["rho"]
        if np.isfinite(ra) and np.isfinite(rb) and ra > 0 and rb > 0 and \
                math.log(ra) != math.log(rb):
            w = min(max(-math.log(ra) / (math.log(rb) - math.log(ra)), 0.0), 1.0)
        else:
            w = 0.5
        lam_sc = float(lp + w * (lq - lp))
        s_sc = float(p.s + w * (q.s - p.s))
        located = "interpolated"
        crit = rq if not rq["stable"] else rp   # the unstable side's multipliers
        mu, mults = crit["mu"], crit.get("mults")
        folds_here = [e for e in events if e["kind"] == "fold" and e["index"] == index]
        kind_c = None if mu is None else classify_multiplier(mu, mults)
        if folds_here and kind_c == "real_plus_one":
            lam_sc = folds_here[-1]["parameter"]  # the multiplier +1 crossing is the fold
            w = (lam_sc - lp) / (lq - lp) if lq != lp else 0.5
            s_sc = float(p.s + w * (q.s - p.s))
            detail = "a real multiplier crosses +1 at the fold"
            located = "fold"
        else:
            if refine and np.isfinite(ra) and np.isfinite(rb):
                found = refine_stability_change(tr, form, p, q, ra, rb)
                if found is not None:
                    z, sigma, sol_c = found[:3]   # (z, σ, solution, log ρ)
                    lam_sc = tr.lam(z)
                    s_sc = float(p.s + np.linalg.norm(z - p.z))
                    located = "secant"
                    m_c = critical_multiplier(sol_c)
                    if m_c is not None:   # classify where the multiplier crosses
                        mu, mults = m_c, multipliers(sol_c)
                        kind_c = classify_multiplier(mu, mults)
            detail = _multiplier_detail(mu, kind_c)
        ev = {"kind": "stability_change", "index": index, "parameter": lam_sc,
              "arclength": s_sc, "detail": detail,
              "to": "stable" if rq["stable"] else "unstable", "located": located}
        if kind_c is not None:
            ev["bifurcation"] = kind_c
            if mu is not None:
                ev["multiplier"] = [float(mu.real), float(mu.imag)]
        events.append(ev)


#: a conjugate partner of the critical multiplier μ is a multiplier closer to μ̄ than
#: PAIR_FRACTION |μ − μ̄| (and μ is not real to REAL_TOL |μ|): a complex pair (Neimark–Sacker);
#: otherwise μ is a real multiplier whose small imaginary part is truncation (Hill on a
#: kinked law: angle 3.07–3.14 rad for a multiplier through −1)
PAIR_FRACTION = 0.25
REAL_TOL = 1e-9


def classify_multiplier(mu, mults=None) -> str:
    """'real_plus_one' (a real multiplier through +1: fold or symmetry-breaking branch point),
    'period_doubling' (a real multiplier through −1) or 'neimark_sacker' (a complex pair),
    from the critical multiplier ``mu`` and all multipliers ``mults`` of the point: by the
    pair structure — a complex multiplier of a real system has its conjugate among the
    multipliers, a real one has none (Hill's exponent of a multiplier through −1, λ = σ + iω/2,
    is its own conjugate modulo iω: one exponent, one multiplier, with an imaginary part only
    from the truncation) —, not by its angle alone."""
    mu = complex(mu)
    a = abs(mu)
    if a == 0 or abs(mu.imag) <= REAL_TOL * a:
        return "real_plus_one" if mu.real >= 0 else "period_doubling"
    if mults is not None and len(mults):
        m = np.asarray(mults, complex)
        gap = abs(mu - mu.conjugate())
        d = np.abs(m - mu.conjugate())
        partner = np.any(d < PAIR_FRACTION * gap)
        if not partner:
            return "real_plus_one" if mu.real >= 0 else "period_doubling"
        return "neimark_sacker"
    # no multiplier set to check the pair: by the angle (within 1e-3 rad of the real axis)
    ang = abs(np.angle(mu))
    if ang < 1e-3:
        return "real_plus_one"
    if abs(ang - np.pi) < 1e-3:
        return "period_doubling"
    return "neimark_sacker"


def _multiplier_detail(mu, kind) -> str:
    if mu is None:
        return "stability changes"
    if kind == "real_plus_one":
        return "a real multiplier crosses +1 (fold or branch point)"
    if kind == "period_doubling":
        return "a real multiplier crosses -1 (period doubling)"
    return (f"a complex pair crosses the unit circle at angle {abs(np.angle(mu)):.4g} rad "
            "(Neimark-Sacker)")


def refine_stability_change(tr, form, p, q, ra, rb, max_iter=3, rtol=1e-6, stol=1e-3):
    """Where the spectral radius ρ of the multipliers crosses 1 between the accepted points p
    (ρ = ra) and q (ρ = rb): false position (Illinois) on g(σ) = log ρ along p's tangent
    (σ the projected arclength, each iterate corrected onto the branch and its stability
    computed by the formulation's own method), stopped when |g| ≤ ``rtol`` or the bracket is
    below ``stol`` of the step; ``max_iter`` stability evaluations at most (each is a Hill or
    Floquet solve: on a kinked law ρ is rough along the branch and the bracket, not g,
    ends the search; smooth g converges superlinearly well within the budget). Returns
    (z, σ, solution) of the best iterate, or None when a corrector or a stability
    evaluation fails first (the caller then interpolates)."""
    s1 = float(p.t @ (q.z - p.z))
    if s1 <= 0 or ra <= 0 or rb <= 0:
        return None
    a, fa = 0.0, math.log(ra)
    b, fb = s1, math.log(rb)
    if fa * fb > 0:
        return None
    best, side = None, 0
    for _ in range(int(max_iter)):
        s = (a * fb - b * fa) / (fb - fa) if fb != fa else 0.5 * (a + b)
        if not a < s < b:
            s = 0.5 * (a + b)
        res = tr.correct(p.z + s * p.t, p.t)
        if res is None:
            return best
        z = res[0]
        try:
            sol = form.solution(tr.y(z), tr.lam(z), True)
        except (RuntimeError, ArithmeticError, np.linalg.LinAlgError, ValueError):
            return best
        rho = spectral_radius(sol)
        if not np.isfinite(rho) or rho <= 0:
            return best
        f = math.log(rho)
        if best is None or abs(f) < abs(best[3]):
            best = (z, s, sol, f)
        if abs(f) <= rtol:
            break
        if (f > 0) == (fb > 0):
            b, fb = s, f
            if side == 1:
                fa *= 0.5
            side = 1
        else:
            a, fa = s, f
            if side == -1:
                fb *= 0.5
            side = -1
        if b - a <= stol * s1:
            break
    return None if best is None else best[:3]
