"""Campbell diagrams: modes tracked over speed by MAC assignment, critical speeds refined by
Brent's method (:func:`campbell`)."""
from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from windmill_fe.linear.arguments import check_positive_int, check_speeds
from windmill_fe.linear.eigensolver import (CAMPBELL_DENSE_MAX_DOFS, CAMPBELL_PART_DENSE_MAX_DOFS,
                                            EigenSolver, mac)
from windmill_fe.results import Campbell

_FLOAT_MAX = float(np.finfo(float).max)  # what np.nan_to_num maps +inf to


def campbell(system, speeds, n_modes: int = 8, engine_orders=(1.0,), *,
             sparse: bool | None = None, n_extra: int | None = None, refine: int = 2,
             rigid_tol: float = 1e-6, whirl_tol: float = 1e-3, sigma: float | None = None,
             tol: float = 1e-12) -> Campbell:
    """Campbell diagram over ``speeds`` [rad/s] with MAC mode tracking and critical speeds.

    The ``n_modes`` lowest modes (by |λ|) at EVERY speed are shown, each column of the result
    one tracked mode: the modes are followed from speed to speed by the MAC of their shapes
    against ``n_modes + n_extra`` candidates computed at the next speed (optimal one-to-one
    assignment, ``scipy.optimize.linear_sum_assignment``, on 1 − MAC + 1e-3 |Δf|/f_max: the
    small frequency term only breaks ties between equal MACs), not by sorting, so crossing
    modes keep their identity. A tracked mode whose match is no longer among the n_modes
    lowest leaves (its column is NaN from there on); one of the n_modes lowest that no tracked
    mode matched (e.g. a backward mode falling into the window as the speed rises) enters as
    a new column (NaN before). So every row holds exactly the n_modes lowest modes at its
    speed and there may be more than n_modes columns. ``n_extra`` (default
    max(4, n_modes // 2)) keeps a tracked mode among the candidates when it leaves the
    window, so that it is not mistaken for another.

    Critical speeds: for every tracked mode k and engine order e, each sign change of
    f_k(Ω) − e Ω / 2π between neighbouring speeds is bracketed there and its root found by
    Brent's method (``scipy.optimize.brentq``, to 1e-10 relative), each evaluation a modal
    solve at the current estimate (the tracked mode found again by MAC; sparse systems: block
    inverse iteration at the interpolated eigenvalue, one complex LU); independent of the
    speed grid to ~1e-10. ``refine`` = 0: linear interpolation only (any positive value: the
    root finder; the number of steps it takes is its own). ``tol`` is the
    sparse solver's residual tolerance (1e-12: far below plotting or critical-speed accuracy).
    Dense solves up to 40 DOFs (:data:`CAMPBELL_DENSE_MAX_DOFS`, the measured crossover),
    sparse above: every speed after the first started from every pair found at the previous
    speed (compiled kernels on a band: first the Newton warm path of
    :mod:`windmill_fe.linear.warm`, each pair refined from its extrapolated prediction and
    checked; else, or if that fails, Krylov–Schur with the compiled Arnoldi expansion on the
    band LU, else ARPACK,
    :func:`~windmill_fe.system.linalg.arpack_eigs`), each result checked as a cold solve's
    (residuals, inertia count of the window) and redone cold, verified, if it fails. On the
    Newton path only the shown ``n_modes`` pairs are refined to full accuracy, the other
    candidates (read only by the MAC assignment) to ~1e-9, and the window count covers the
    shown modes up to the widest gap above them among the candidates.

    Returns a :class:`~windmill_fe.results.Campbell`; ``mac`` holds the MAC of each tracked
    shape with its predecessor (low values flag uncertain tracking, e.g. at veering; 1 where
    a track starts, NaN where it is absent, like its eigenvalues and whirl "none").
    """
    speeds = check_speeds(speeds)
    n_modes = check_positive_int(n_modes, "n_modes")
    orders = [float(e) for e in np.atleast_1d(np.asarray(engine_orders, dtype=float))]
    if n_extra is None:
        n_extra = max(4, n_modes // 2)
    if isinstance(n_extra, bool) or int(n_extra) < 0:
        raise ValueError(f"n_extra must be ≥ 0, got {n_extra!r}")
    if int(refine) < 0:
        raise ValueError(f"refine must be ≥ 0, got {refine!r}")
    n_cand = n_modes + int(n_extra)
    s = EigenSolver(system, sparse=sparse, rigid_tol=rigid_tol, sigma=sigma, tol=tol,
                    whirl_tol=whirl_tol, dense_max=CAMPBELL_DENSE_MAX_DOFS, band=True,
                    part_dense_max=CAMPBELL_PART_DENSE_MAX_DOFS)
    with s.threads():
        return _campbell(s, speeds, n_modes, n_cand, orders, int(refine))


def _campbell(s, speeds, n_modes, n_cand, orders, refine):
    """Tracks (columns) of the ``n_modes`` lowest modes at every speed: a tracked mode goes on
    by the MAC assignment among ``n_cand`` candidates as long as its match is among the
    n_modes lowest there; it leaves (NaN from then on) when its match is not, and every one of
    the n_modes lowest that no tracked mode matched starts a new track (NaN before)."""
    found = []  # the last eigen-solution (every pair found: the next speed's Krylov start)

    def candidates(speed, v0=None):
        e = s.eig(speed, n_cand, v0=v0, n_accurate=n_modes)  # the extras: tracking only
        found[:] = [e]
        lam, Q, _, real, _ = s.select(e, n_cand)
        lam, Q, wh = s.finish(lam, Q, real)[:3]
        # the n_modes lowest |λ| (select's ranking) form the window, listed by Im λ
        low = np.sort(np.argsort(np.abs(lam), kind="stable")[:n_modes])
        return lam, Q, wh, low

    ns = len(speeds)
    lam0, Q0, w0, win0 = candidates(speeds[0])
    if win0.size == 0:
        raise ValueError(f"the system has no oscillating modes at {speeds[0]:g} rad/s")
    cols_lam, cols_wh, cols_mac = [], [], []
    SQ = [None] * ns  # speed index → the candidates' shapes there
    SC = [dict() for _ in range(ns)]  # speed index → {track: its candidate's column}

    def new_track(i, lam, wh, c):
        k = len(cols_lam)
        cols_lam.append(np.full(ns, complex(np.nan, np.nan)))
        cols_wh.append(np.full(ns, "none", dtype="<U8"))
        cols_mac.append(np.full(ns, np.nan))
        cols_lam[k][i], cols_wh[k][i], cols_mac[k][i] = lam[c], wh[c], 1.0
        SC[i][k] = int(c)
        return k

    SQ[0] = Q0
    lams = [lam0]
    active = [new_track(0, lam0, w0, c) for c in win0]
    for i in range(1, ns):
        at = [SC[i - 1][k] for k in active]
        prev, lam_prev = SQ[i - 1][:, at], lams[i - 1][at]
        # the Krylov start: every pair found at the previous speed (the subspace wanted now),
        # built only if a Krylov solve needs it (not when the Newton warm path succeeds)
        v0 = (lambda e=found[0]: _start_vector(e.Q, e.lam)) if s.sparse else None
        lam, Q, wh, win = candidates(speeds[i], v0)
        SQ[i] = Q
        lams.append(lam)
        in_win = np.zeros(len(lam), bool)
        in_win[win] = True
        rows, cols, macs = _assign(prev, lam_prev, Q, lam)
        taken, still = set(), []
        for r, c, mv in zip(rows.tolist(), cols.tolist(), macs.tolist()):
            if in_win[c]:  # the tracked mode is still among the n lowest
                k = active[r]
                cols_lam[k][i], cols_wh[k][i], cols_mac[k][i] = lam[c], wh[c], mv
                SC[i][k] = c
                taken.add(c)
                still.append(k)
        entering = [new_track(i, lam, wh, c) for c in win.tolist() if c not in taken]
        active = sorted(still) + entering
    LAM = np.column_stack(cols_lam)
    WH = np.column_stack(cols_wh)
    MAC = np.column_stack(cols_mac)

    crit = []
    f = LAM.imag / (2 * np.pi)
    for e in orders:
        g = f - e * speeds[:, None] / (2 * np.pi)
        # each finite g = 0 (a critical speed on the grid) and each sign change between
        # neighbouring finite values (refined), mode by mode then by speed
        fin = np.isfinite(g)
        on_grid = fin & (g == 0.0)
        change = np.zeros_like(fin)
        change[:-1] = fin[:-1] & fin[1:] & (g[:-1] * g[1:] < 0)
        for k, i in zip(*np.nonzero((on_grid | change).T)):
            k, i = int(k), int(i)
            if on_grid[i, k]:
                crit.append(_crit(k, e, speeds[i], f[i, k], WH[i, k]))
            else:
                crit.append(_refine_critical(s, k, e, speeds[i], speeds[i + 1], g[i, k],
                                             g[i + 1, k], SQ[i][:, SC[i][k]],
                                             SQ[i + 1][:, SC[i + 1][k]],
                                             LAM[i, k], LAM[i + 1, k], WH[i, k],
                                             WH[i + 1, k], n_cand, refine))
    crit.sort(key=lambda c: (c["speed_rad_s"], c["mode"]))
    return Campbell(speeds=speeds, eigenvalues=LAM, whirl=WH, mac=MAC, engine_orders=orders,
                    critical_speeds=crit)


def _start_vector(Q, lam):
    """Real Krylov start vector in the span of the previous speed's modes z = [φ; λφ]."""
    ok = np.isfinite(lam)
    if not ok.all():
        Q, lam = Q[:, ok], lam[ok]
    # Σ_j z_j / ‖z_j‖ with z_j = [φ_j; λ_j φ_j], ‖z_j‖ = ‖φ_j‖ (1 + |λ_j|²)^½: two products
    scale = np.linalg.norm(Q, axis=0) * np.sqrt(1.0 + np.abs(lam) ** 2)
    c = 1.0 / np.where(scale > 0, scale, np.inf)
    v = np.concatenate([Q @ c, Q @ (lam * c)])
    v = v.real + v.imag
    return v if np.linalg.norm(v) > 0 else None


def _assign(prev, lam_prev, Q, lam):
    """Rows (tracked modes), columns (candidates) and MACs of the optimal assignment."""
    M = mac(prev, Q)
    fp = np.abs(lam_prev.imag)[:, None]
    fc = np.abs(lam.imag)[None, :]
    top = 1.0
    if lam.size:
        fa = np.abs(lam.imag)
        top = fa.max()
        top = np.nanmax(fa) if top != top else top  # NaN among them: the largest other one
    scale = max(top, 1e-300)
    fp = np.where(np.isnan(fp), 0.0, np.minimum(fp, _FLOAT_MAX))  # np.nan_to_num, cheaper
    cost = 1.0 - M + 1e-3 * np.abs(fp - fc) / scale
    rows, cols = linear_sum_assignment(cost)
    return rows, cols, M[rows, cols]


def _crit(k, e, speed, f, whirl):
    return {"mode": int(k), "engine_order": float(e), "speed_rad_s": float(speed),
            "speed_rpm": float(speed * 30 / np.pi), "frequency_hz": float(f),
            "whirl": str(whirl)}


class _LostMode(Exception):
    """The tracked mode was not found again during critical-speed refinement."""


class _Converged(Exception):
    """A critical-speed evaluation landed on the root (within the tolerance)."""


CRITICAL_XTOL = 1e-10  # relative tolerance on a critical speed (Brent's method): far below
                       # any use (the 1e-6 acceptance), ~2-3 solves per critical speed (5 at
                       # 1e-12, the eigen-solver's own limit ~1e-11)


def _refine_critical(s, k, e, a, b, ga, gb, sha, shb, la, lb, wa, wb, n_cand, refine):
    """Critical speed of tracked mode k on engine order e in [a, b], g(a) g(b) < 0 with
    g(Ω) = f_k(Ω) − eΩ/2π [Hz]: the root of g by Brent's method (scipy.optimize.brentq, a
    bracketing root finder: it cannot leave [a, b] nor stall on coincident points), each
    evaluation a modal solve at Ω (sparse: block inverse iteration at the eigenvalue
    interpolated from the nearest evaluated speeds, :meth:`EigenSolver.near`) with the tracked
    mode found again by its MAC with the shapes at the bracket ends and at the last evaluated
    speed. ``refine`` = 0: linear interpolation of g only. If the mode is lost (MAC < 0.5),
    the secant root of the tightest bracket evaluated so far. The search stops early where
    the Newton step |g/g'| (g' from the bracket around the evaluation) is below 100 times
    the tolerance, at the end of that step."""
    from scipy.optimize import brentq
    two_pi = 2 * np.pi
    pts = {a: (ga, la, sha, wa), b: (gb, lb, shb, wb)}  # Ω → (g, λ, shape, whirl)
    xtol = CRITICAL_XTOL * max(abs(a), abs(b))
    refs = [sha, shb]

    def evaluate(c):
        if c in pts:
            return pts[c][0]
        lo = max((x for x in pts if x < c), default=a)
        hi = min((x for x in pts if x > c), default=b)
        t = (c - lo) / (hi - lo)
        target = (1 - t) * pts[lo][1] + t * pts[hi][1]
        if s.sparse:
            lam, Q, _, real, _ = s.select(
                s.near(c, target, starts=[(pts[lo][2], pts[lo][1]), (pts[hi][2], pts[hi][1])]),
                None)
        else:
            lam, Q, _, real, _ = s.select(s.eig(c, n_cand), n_cand)
        lam, Q, wh = s.finish(lam, Q, real)[:3]
        if lam.size == 0:
            raise _LostMode
        M = np.max(mac(np.column_stack(refs), Q), axis=0)
        df = np.abs(lam - target) / max(abs(target), 1e-300)
        j = int(np.argmax(M - 0.1 * df))
        if M[j] < 0.5:
            raise _LostMode
        g = float(lam[j].imag / two_pi - e * c / two_pi)
        pts[c] = (g, lam[j], Q[:, j], wh[j])
        refs[2:] = [Q[:, j]]
        # the Newton step from c with the slope of the bracket around it: when it is small
        # (≤ 100 xtol) its end is the root to ~xtol (the slope's error, ≲ 1 %, times the
        # step), which saves the bracket-closing evaluations
        slope = (pts[hi][0] - pts[lo][0]) / (hi - lo)
        if slope != 0 and abs(g / slope) <= 100 * xtol:
            raise _Converged(c - g / slope)
        return g

    def secant_of_tightest():
        xs = sorted(pts)
        pairs = [(x0, x1) for x0, x1 in zip(xs[:-1], xs[1:]) if pts[x0][0] * pts[x1][0] <= 0]
        x0, x1 = min(pairs, key=lambda p: p[1] - p[0])
        g0, g1 = pts[x0][0], pts[x1][0]
        return (x0 * g1 - x1 * g0) / (g1 - g0) if g1 != g0 else 0.5 * (x0 + x1)

    lo_, hi_ = (a, b) if a < b else (b, a)
    if refine <= 0:
        c = (a * gb - b * ga) / (gb - ga)
    else:
        try:
            c = brentq(evaluate, a, b, xtol=xtol, rtol=4 * np.finfo(float).eps, maxiter=60)
        except _Converged as done:
            c = done.args[0]
        except (_LostMode, RuntimeError):
            c = secant_of_tightest()
    c = float(min(max(c, lo_), hi_))
    near = min(pts, key=lambda x: abs(x - c))
    whirl = pts[near][3]
    if e != 0:
        fc = e * c / two_pi  # on the engine-order line (= the mode at the crossing)
    else:
        t = (c - a) / (b - a)
        fc = ((1 - t) * la.imag + t * lb.imag) / two_pi
    return _crit(k, e, c, fc, whirl)
