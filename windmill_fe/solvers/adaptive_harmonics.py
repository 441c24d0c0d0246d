"""Adaptive truncation H of the harmonic balance along a branch (issue 22.1; seed 4.7.3 on
choosing the harmonic set): :func:`continue_adaptive`.

Error estimate of one accepted point y (harmonics k = 0..H of ω = Ω/ν) — the residual evaluated
with more harmonics than solved for, and what it does to the orbit: y is embedded in the HBM of
the same problem with harmonics 0..H_big (H_big = 2H, capped at ``h_max``; the AFT on a grid
with the same oversampling), one Newton step of that larger balance is taken,
Δy = −J_big⁻¹ R_big(y), and the truncation error is

    e(y) = max_t |q_big(t) − q(t)| / max_t |q(t)|        (on the outputs' DOFs, else the
                                                        nonlinear ones; one period)

with q_big the orbit of y + Δy — the change of the orbit when the neglected balance is put
back (for a smooth law the harmonics decay geometrically and e is the error of the H orbit;
for a kinked law, algebraically, e underestimates the distance to H = ∞ by the tail beyond
H_big, so the rule keeps e ≤ tol / 2). The cost is one factorization of the larger balance per
accepted point.

Rule. After each accepted point: e > tol / 2 → H is raised (H_new = H (2e/tol)^{1/2}, at least
H + 1, at most 2H and ``h_max``), the point is *not* kept: the continuation stops there, the
point is re-solved at the new H by Newton (its unknowns transferred harmonic by harmonic) and
checked again, then the branch goes on from it. H is lowered to H_low = ⌊H / 1.5⌋ (not below
``h_min``) when for ``lower_after`` points in a row the orbit's own content above H_low,
Σ_{k>H_low} |X_k| / max|q|, is below tol / 8; the branch goes on from that point at H_low.
Every point kept has its residual below the formulation's tolerance at its own H and e ≤ tol/2
(or H = ``h_max``: then the point says so, ``truncation_error`` above tol/2 and a message).

The branch continues across a change of H in the direction it was going (the sign of dλ/ds at
the point of the change). The result is one :class:`~windmill_fe.results.periodic.Branch`
with ``harmonics_per_point`` (H of each point) and ``truncation_error`` (e of each point);
``states`` are padded with NaN to the largest H's size (``Branch.state_of(i)`` gives one
point's unknowns).

Helpers shared with :mod:`.branch_switching`: :func:`hbm_variant` (the same HBM with another
harmonic set or ν) and :func:`transfer` (unknowns from one harmonic set to another).
"""
from __future__ import annotations

import math
import time
import warnings

import numpy as np

from windmill_fe.errors import ConvergenceError
from windmill_fe.results.periodic import Branch
from windmill_fe.solvers.continuation import ContinuationWarning, continue_branch
from windmill_fe.solvers.hbm import HarmonicBalance
from windmill_fe.solvers.newton import newton_step, solve_point

__all__ = ["hbm_variant", "transfer", "truncation_error", "tail_share", "continue_adaptive",
           "merge_segments", "AUTO_H_MIN", "AUTO_H_MAX", "AUTO_TOL"]

#: defaults of ``--harmonics auto`` (k = 0..H of Ω/ν; per ν: H_min = 3ν, H_max = 41ν... see CLI)
AUTO_H_MIN = 3
AUTO_H_MAX = 41
AUTO_TOL = 1e-3


# ============================================================================ harmonic sets

def hbm_variant(form: HarmonicBalance, harmonics=None, nu: int | None = None
                ) -> HarmonicBalance:
    """The harmonic balance of ``form``'s problem with another harmonic set and/or ν — the same
    parameter, fixed speed, condensation, scaling (L, k_ref: the same scaled units), tolerance,
    Hill options and AFT oversampling; its harmonic forces moved to the same frequencies
    (k' = k ν'/ν, which must be an integer)."""
    nu_new = form.nu if nu is None else int(nu)
    ks = form.harmonics if harmonics is None else harmonics
    ks_arr = np.arange(int(ks) + 1) if np.isscalar(ks) else np.asarray(ks, int)
    kmax_old = int(form.harmonics.max())
    over = form.n_time / (2 * kmax_old + 1)
    n_time = 1 << max(2, math.ceil(math.log2(over * (2 * int(ks_arr.max()) + 1))))
    forces = {}
    # (HarmonicBalance keeps its extra harmonic forces in _hforces only; hbm.py is frozen in
    # this session, so they are read here)
    for k, F in getattr(form, "_hforces", {}).items():
        kf = k * nu_new / form.nu
        if abs(kf - round(kf)) > 1e-12:
            raise ValueError(f"the harmonic force at k = {k} (ν = {form.nu}) has no harmonic "
                             f"in the set of ν = {nu_new}")
        forces[int(round(kf))] = F
    return HarmonicBalance(form.problem, harmonics=ks, nu=nu_new, n_time=n_time,
                           condensed=form.condensed, parameter=form.parameter,
                           speed=form.speed, scaling=(form.length_scale, form.stiffness_scale),
                           tol=form.tol, max_iter=form.max_iter, harmonic_forces=forces or None,
                           hill=form.hill_options)


def transfer(y, lam, src: HarmonicBalance, dst: HarmonicBalance) -> np.ndarray:
    """Unknowns of ``dst`` from the unknowns y of ``src`` at λ: each harmonic of src at
    frequency kΩ/ν goes to dst's harmonic k' = k ν'/ν (if dst has it; the others are
    dropped), the missing ones are zero."""
    X = src.harmonics_of(y, lam)                     # (n, n_h src) on all DOFs
    pos = {int(k): i for i, k in enumerate(dst.harmonics)}
    Xd = np.zeros((X.shape[0], len(dst.harmonics)), complex)
    for i, k in enumerate(src.harmonics):
        kf = k * dst.nu / src.nu
        kk = int(round(kf))
        if abs(kf - kk) < 1e-12 and kk in pos:
            Xd[:, pos[kk]] = X[:, i]
    return dst.pack(Xd)


def _watched(form) -> np.ndarray:
    """The DOFs whose orbit the error is measured on: the outputs' DOFs, else the nonlinear."""
    idx = sorted({int(i) for v in form.system.outputs.values() for i in v})
    return np.asarray(idx if idx else form.nl_index, int)


def _orbit(X, ks, n_t):
    """q(θ_j) = Re Σ_k X_k e^{ikθ_j} on n_t equally spaced angles (rows of X: DOFs), by one
    inverse FFT (n_t > max k)."""
    Z = np.zeros((X.shape[0], n_t), complex)
    Z[:, np.asarray(ks, int)] = X
    return (np.fft.ifft(Z, axis=1) * n_t).real


def truncation_error(form: HarmonicBalance, y, lam, big: HarmonicBalance | None = None
                     ) -> float:
    """e(y) of the module doc: the relative change of the orbit (max over one period, on the
    outputs' DOFs) by one Newton step of the balance with harmonics 0..H_big (``big``,
    default 2H)."""
    lam = float(lam)
    if big is None:
        big = hbm_variant(form, 2 * int(form.harmonics.max()))
    yb = transfer(y, lam, form, big)
    R, J = big.residual_and_jacobian(yb, lam)
    dy, _ = newton_step(J, R)
    if not np.all(np.isfinite(dy)):
        return float("inf")
    idx = _watched(form)
    n_t = 1 << math.ceil(math.log2(8 * int(big.harmonics.max()) + 8))
    Xs = big.harmonics_of(yb, lam)[idx]
    Xb = big.harmonics_of(yb + dy, lam)[idx]
    q = _orbit(Xs, big.harmonics, n_t)
    dq = _orbit(Xb - Xs, big.harmonics, n_t)
    scale = float(np.abs(q).max())
    return float(np.abs(dq).max() / scale) if scale > 0 else 0.0


def tail_share(form: HarmonicBalance, y, lam, h_low: int) -> float:
    """Σ_{k > h_low} |X_k| / max_t |q(t)| on the outputs' DOFs (max over them): a bound on
    what dropping the harmonics above ``h_low`` changes in the orbit."""
    idx = _watched(form)
    X = form.harmonics_of(y, float(lam))[idx]
    q = _orbit(X, form.harmonics, 1 << math.ceil(math.log2(8 * int(form.harmonics.max()) + 8)))
    scale = float(np.abs(q).max())
    tail = np.abs(X[:, form.harmonics > h_low]).sum(axis=1).max() if X.size else 0.0
    return float(tail / scale) if scale > 0 else 0.0


# ============================================================================ the driver

def _h_min_of(form) -> int:
    """The smallest H the excitation allows (its harmonics must be retained)."""
    ks = list(form.unbalance_harmonics) + [int(k) for k in getattr(form, "_hforces", {})]
    return max(ks) if ks else 1


def continue_adaptive(form: HarmonicBalance, lam0: float, lam1: float, y0=None, *,
                      tol: float = AUTO_TOL, h_min: int | None = None,
                      h_max: int = AUTO_H_MAX, lower_after: int = 3,
                      max_segments: int = 60, progress: bool | None = False,
                      **continue_kw) -> Branch:
    """Continue the branch of ``form`` (its H the first guess) from λ0 towards λ1 with H
    chosen at every point by the rule of the module doc (tolerance ``tol`` on the relative
    orbit error, H within [``h_min``, ``h_max``]). ``continue_kw`` go to
    :func:`~windmill_fe.solvers.continuation.continue_branch` (ds, ds_max, stability, …).
    Returns one Branch over every segment of constant H (``harmonics_per_point``,
    ``truncation_error``; ``message`` lists the changes of H). A ``stop`` rule in
    ``continue_kw`` is asked about every point kept, with its formulation in
    ``point["formulation"]`` (the points' unknowns differ in size between segments)."""
    t0 = time.perf_counter()
    tol = float(tol)
    if not (math.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a finite positive number, got {tol!r}")
    lo_h = _h_min_of(form)
    h_min = max(lo_h, AUTO_H_MIN if h_min is None else int(h_min))
    h_max = int(h_max)
    if h_max < h_min:
        raise ValueError(f"h_max = {h_max} must be >= h_min = {h_min} (the excitation needs "
                         f"H >= {lo_h})")
    H = min(max(int(form.harmonics.max()), h_min), h_max)
    lo, hi = min(lam0, lam1), max(lam0, lam1)
    if continue_kw.get("lam_bounds") is not None:
        lo, hi = float(min(continue_kw["lam_bounds"])), float(max(continue_kw["lam_bounds"]))
    continue_kw["lam_bounds"] = (lo, hi)
    # steps of the whole range (a later segment spans less of it)
    span = abs(lam1 - lam0) / float(continue_kw.get("lam_scale", 1.0))
    continue_kw.setdefault("ds", 0.01 * span)
    continue_kw.setdefault("ds_min", 1e-6 * span)
    continue_kw.setdefault("ds_max", 0.1 * span)
    forms: dict[int, HarmonicBalance] = {}
    # the caller's stop rule sees each kept point with its formulation ("formulation")
    user_stop = continue_kw.pop("stop", None)

    def variant(h):
        if h not in forms:
            forms[h] = hbm_variant(form, h)
        return forms[h]

    def big_of(h):
        return variant(2 * h)

    # -------------------------------------------------------- the first point at the right H
    cur = variant(H)
    if y0 is not None and np.size(y0) != cur.n_unknowns:
        y0 = transfer(y0, lam0, form, cur)     # unknowns of form's own H
    y, _ = solve_point(cur, lam0, y0)
    changes = []
    for _ in range(8):
        e = truncation_error(cur, y, lam0, big_of(H))
        if e <= tol / 2 or H >= h_max:
            break
        H_new = _raised(H, e, tol, h_max)
        nxt = variant(H_new)
        y, _ = solve_point(nxt, lam0, transfer(y, lam0, cur, nxt))
        changes.append((float(lam0), H, H_new))
        cur, H = nxt, H_new
    segments, errors = [], []
    lam_a, target = float(lam0), float(lam1)
    for _seg in range(max_segments):
        decision = {}
        seg_err = [truncation_error(cur, y, lam_a, big_of(H))]
        low_run = [0]

        def rule(point, cur=cur, H=H, decision=decision, seg_err=seg_err, low_run=low_run):
            lam = point["parameter"]
            e = truncation_error(cur, point["y"], lam, big_of(H))
            if e > tol / 2 and H < h_max:
                decision.update(kind="raise", e=e, y=point["y"], lam=lam, dlam=point["dlam"])
                return True
            seg_err.append(e)
            if user_stop is not None and user_stop({**point, "formulation": cur}):
                return True     # the caller's end (no decision: the branch ends here)
            h_low = max(h_min, int(H / 1.5))
            if h_low < H and tail_share(cur, point["y"], lam, h_low) < tol / 8:
                low_run[0] += 1
            else:
                low_run[0] = 0
            if low_run[0] >= lower_after:
                decision.update(kind="lower", H=h_low, y=point["y"], lam=lam,
                                dlam=point["dlam"])
                return True
            return False

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ContinuationWarning)
            br = continue_branch(cur, lam_a, target, y, stop=rule, progress=progress,
                                 **continue_kw)
        if decision.get("kind") == "raise":
            # the point above tolerance is dropped; the branch goes on at the new H from the
            # last point kept (re-solved there: the nearest good start), so the dropped
            # point's stretch is traced again at the new H
            br = _drop_last(br)
            decision.update(lam=float(br.parameters[-1]), y=br.states[-1],
                            dlam=float(br.dlam_ds[-1]))
        # (the point landed on the end of the range is not shown to the stop rule)
        seg_err += [truncation_error(cur, br.states[i], br.parameters[i], big_of(H))
                    for i in range(len(seg_err), br.n_points)]
        segments.append((H, br))
        errors.append(np.asarray(seg_err[:br.n_points], float))
        if not decision:
            break
        lam_c, y_c = float(decision["lam"]), decision["y"]
        H_new = (_raised(H, decision["e"], tol, h_max) if decision["kind"] == "raise"
                 else decision["H"])
        nxt = variant(H_new)
        try:
            y, _ = solve_point(nxt, lam_c, transfer(y_c, lam_c, cur, nxt))
        except ConvergenceError as exc:
            segments[-1] = (H, _with_status(br, "failed", f"re-solving the point at "
                                            f"{cur.parameter.name} = {lam_c:.8g} with H = "
                                            f"{H_new} failed: {exc}"))
            break
        # the change point goes on at the new H (the old segment's copy is dropped)
        segments[-1] = (H, _drop_last(br, keep_one=False))
        errors[-1] = errors[-1][:segments[-1][1].n_points]
        if not segments[-1][1].n_points:
            segments.pop()
            errors.pop()
        changes.append((lam_c, H, H_new))
        if br.n_points >= 2:     # go on with the step the last segment had reached
            continue_kw["ds"] = max(float(br.arclength[-1] - br.arclength[-2]),
                                    continue_kw["ds_min"])
        cur, H, lam_a = nxt, H_new, lam_c
        target = hi if decision["dlam"] >= 0 else lo   # on in the direction it was going
        if target == lam_a:
            break
    out = merge_segments(segments, errors)
    _junction_events(out, [b.n_points for _, b in segments], variant)
    if changes:
        out.message += "; H changed " + ", ".join(
            f"{a} -> {b} at {form.parameter.name} = {lam:.6g}" for lam, a, b in changes)
    out.elapsed = time.perf_counter() - t0
    return out


def _junction_events(br: Branch, sizes, variant) -> None:
    """The events between the last point of a segment and the first of the next (no single
    continuation saw both): a fold where dλ/ds changes sign, a stability change where the
    stable flag does (interpolated on log ρ; classified on the unstable side's multipliers,
    :func:`.branch_events.classify_multiplier`); appended to ``br.events`` in path order."""
    from windmill_fe.solvers.branch_events import (classify_multiplier, critical_multiplier,
                                                   multipliers)
    starts = np.cumsum(sizes)[:-1]
    pname = br.parameter_name
    for k in (int(i) for i in starts if 0 < i < br.n_points):
        la, lb = float(br.parameters[k - 1]), float(br.parameters[k])
        if np.sign(br.dlam_ds[k - 1]) != np.sign(br.dlam_ds[k]) and br.dlam_ds[k - 1] != 0:
            da, db = br.dlam_ds[k - 1], br.dlam_ds[k]
            w = da / (da - db)
            br.events.append({"kind": "fold", "index": k, "parameter": la + w * (lb - la),
                              "detail": "dλ/ds changes sign (across a change of H)",
                              "located": "interpolated"})
        if br.stability_known and bool(br.stable[k - 1]) != bool(br.stable[k]):
            ra, rb = float(br.spectral_radius[k - 1]), float(br.spectral_radius[k])
            w = 0.5
            if ra > 0 and rb > 0 and np.isfinite(ra) and np.isfinite(rb) and ra != rb:
                w = min(max(-math.log(ra) / (math.log(rb) - math.log(ra)), 0.0), 1.0)
            u = k if not br.stable[k] else k - 1
            form = variant(int(br.harmonics_per_point[u]))
            sol = form.solution(br.state_of(u), float(br.parameters[u]), True)
            mu = critical_multiplier(sol)
            ev = {"kind": "stability_change", "index": k, "parameter": la + w * (lb - la),
                  "to": "stable" if br.stable[k] else "unstable", "located": "interpolated",
                  "detail": f"across a change of H at {pname} ≈ {lb:.6g}"}
            if mu is not None:
                ev["bifurcation"] = classify_multiplier(mu, multipliers(sol))
                ev["multiplier"] = [float(mu.real), float(mu.imag)]
            br.events.append(ev)
    br.events.sort(key=lambda e: int(e.get("index", 0)))


def _raised(H, e, tol, h_max):
    """H (2e/tol)^{1/2}: an algebraic decay e ∝ H^-2 (a kinked law) brought to tol/2, at least
    H + 1, at most 2H and h_max."""
    want = H * math.sqrt(max(e, 1e-300) / (tol / 2)) if math.isfinite(e) else 2 * H
    return int(min(h_max, max(H + 1, min(2 * H, math.ceil(want)))))


def _drop_last(br: Branch, keep_one: bool = True) -> Branch:
    """The branch without its last point (whose events go with it); with ``keep_one`` a
    one-point branch is kept as it is."""
    n = br.n_points - 1
    if n < 1 and keep_one:
        return br
    kw = {f: getattr(br, f)[:n] for f in br._arrays if getattr(br, f) is not None}
    events = [e for e in br.events if int(e.get("index", 0)) < n]
    return _replace(br, events=events, **kw)


def _replace(br, **kw):
    import dataclasses
    return dataclasses.replace(br, **kw)


def _with_status(br, status, message):
    return _replace(br, status=status, message=message)


def merge_segments(segments, errors=None) -> Branch:
    """One Branch from consecutive segments [(H, Branch)] of one path: the points in order
    (states padded with NaN to the largest size), the arclength continued, the events' indices
    shifted, ``harmonics_per_point`` (a segment's own when it has them, else its H) and
    ``truncation_error`` (``errors`` per segment, else the segments' own or NaN); status and
    message of the last segment."""
    brs = [b for _, b in segments]
    n_max = max(b.states.shape[1] for b in brs)
    states, s_off, events, minor = [], 0.0, [], []
    off = 0
    for (H, b) in segments:
        st = np.full((b.n_points, n_max), np.nan)
        st[:, :b.states.shape[1]] = b.states
        states.append(st)
        for e in b.events:
            events.append({**e, "index": int(e.get("index", 0)) + off,
                           "arclength": float(e.get("arclength", 0.0)) + s_off})
        minor += b.minor_events
        off += b.n_points
        s_off += float(b.arclength[-1]) if b.n_points else 0.0
    arcl, acc = [], 0.0
    for _, b in segments:
        arcl.append(np.asarray(b.arclength, float) + acc)
        acc += float(b.arclength[-1]) if b.n_points else 0.0
    last = brs[-1]
    cat = np.concatenate
    err = (cat([np.asarray(e, float) for e in errors]) if errors is not None
           else cat([np.full(b.n_points, np.nan) if b.truncation_error is None
                     else b.truncation_error for b in brs]))
    return Branch(
        parameter_name=last.parameter_name, parameters=cat([b.parameters for b in brs]),
        speeds=cat([b.speeds for b in brs]), states=np.vstack(states),
        output_names=last.output_names, amplitudes=np.vstack([b.amplitudes for b in brs]),
        stable=cat([b.stable for b in brs]),
        stability_known=all(b.stability_known for b in brs),
        spectral_radius=cat([b.spectral_radius for b in brs]),
        residual_norms=cat([b.residual_norms for b in brs]),
        iterations=cat([b.iterations for b in brs]), arclength=cat(arcl),
        dlam_ds=cat([b.dlam_ds for b in brs]), events=events, method=last.method,
        nu=last.nu, gap=last.gap, status=last.status, message=last.message,
        stop_reason=last.stop_reason,
        elapsed=sum(b.elapsed for b in brs), n_evaluations=sum(b.n_evaluations for b in brs),
        minor_events=minor,
        harmonics_per_point=cat([np.full(b.n_points, H, int) if b.harmonics_per_point is None
                                 else b.harmonics_per_point for H, b in segments]),
        truncation_error=err)
