"""Time marching of a NonlinearProblem (seed 3.1–3.2, 4.7.1): adaptive SciPy integrators and
fixed-step implicit Newmark / generalized-α, constant speed or run-up / run-down, in physical or
reduced (modal, Craig–Bampton) coordinates, with per-revolution envelopes.

Equation of motion (ARCHITECTURE.md) along a speed law Ω(t), φ = ∫Ω dt:
    M q'' + (C + Ω(t) G) q' + K q = f_u(φ, Ω, Ω̇) + f_0 + f_nl(q, q', φ, Ω)
with the unbalance carrying its Ω̇ term (``problem.external_force``).

Methods
-------
``'Radau' | 'BDF' | 'LSODA'`` (implicit, with the analytic Jacobian of the first-order form:
sparse for the physical model with a lumped mass, dense otherwise) and ``'RK45' | 'RK23' |
'DOP853'`` (explicit: only for non-stiff, usually modal-reduced, problems): SciPy's
``solve_ivp`` with the seed's tight default tolerances rtol = 1e-4, atol = 1e-6 (4.7.1 — looser
ones make the step control fail at light contact).

``'newmark'`` (average acceleration, γ = 1/2, β = 1/4: second order, no numerical
dissipation, energy-conserving for linear undamped systems) and ``'generalized_alpha'``
(Chung & Hulbert 1993, spectral radius ``rho_inf`` at infinite frequency: α_m = (2ρ∞ − 1)/
(ρ∞ + 1), α_f = ρ∞/(ρ∞ + 1), γ = 1/2 − α_m + α_f, β = (1 − α_m + α_f)²/4; second order,
damps the unresolved high modes). Both solve, per step, for q_{n+1}:
    M[(1 − α_m) a_{n+1} + α_m a_n] + (1 − α_f) r(t_{n+1}, q_{n+1}, v_{n+1}) + α_f r_n = 0,
    r(t, q, v) = (C + ΩG) v + K q − f_u(t) − f_0 − f_nl(q, v, t)
by Newton with the elements' Jacobians (∂f/∂q, ∂f/∂v from ``evaluate_nl``): the linear part of
the iteration matrix is factorised once (per step size and speed; refreshed when Ω changes by
more than 1e-3 relative during a ramp) and the nonlinear DOFs enter by a Woodbury update of
rank n_nl, so a Newton iteration costs one back-substitution. Convergence: the RMS of
Δq / (atol + rtol |q|) below ``newton_tol``. A step whose Newton iteration fails is retried as
two half steps, recursively up to ``max_cuts`` times; then :class:`~windmill_fe.ConvergenceError`
(with the time and the residual) is raised. Massless DOFs need no special treatment here (a
damped massless DOF is integrated by the trapezoidal rule of its first-order equation); the
initial state is made consistent on them.

``'rk4'`` (classical Runge–Kutta of order 4 at a fixed step, explicit, on the first-order
form: the counterpart of Exudyn's RK44 for non-stiff, usually reduced, problems).

Compiled path (``compiled=None``, the default, where it applies): with numba installed and a
compiled per-sample kernel for every nonlinear element (:mod:`windmill_fe.element.kernels`: every
``ring_contact``, ``blade_casing_contact`` on a rigid casing or a casing ring with linear shape
functions, coaxial ``flexible_ring_contact``), dense coordinates and speed-independent
matrices, the step loops
of Newmark / generalized-α / rk4 and the right-hand side (and Jacobian) handed to SciPy run
compiled (:mod:`windmill_fe.solvers.marching`) — the same algorithm, the same answers to
round-off, ~100× faster on the 4-DOF rub (benchmarks/time_marching.py); otherwise the
vectorized NumPy path below runs.

Which method. Small or modal-reduced models: LSODA / Radau (``sweep`` defaults to LSODA,
the fastest on the seed's sweeps); non-stiff reduced models also RK45 / DOP853. Physical FE
models keep undamped high modes (10⁵–10⁶ rad/s for the rig shaft) that every contact event
excites: an adaptive method then resolves them with tiny steps (measured: 34 000 evaluations
for 0.2 revolution of the 166-DOF rig model with Radau) — integrate those in modal coordinates
(``reduced=n``), or with generalized-α (ρ∞ < 1 damps what the step does not resolve; 0.2 s for
3 revolutions of the same model).

Sampling and envelopes
----------------------
Outputs are sampled ``samples_per_rev`` times per shaft revolution (uniform in φ) unless
``t_eval`` is given; the fixed-step methods interpolate between steps by cubic Hermite
interpolation (O(h⁴), below their O(h²) error). The envelope of an output is its maximum radial
amplitude |uy + i uz| (single DOF: |q|) over each complete revolution, against the mean speed of
that revolution (2π / its duration).
"""
from __future__ import annotations

import copy
import math
import sys
import time as _time
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from windmill_fe.results.time import TimeHistory
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import scipy.integrate as _ivp

from windmill_fe.errors import ConvergenceError
from windmill_fe.problem.nonlinear import SpeedLaw
from windmill_fe.problem.reduced import ReducedProblem, full_coordinates
from windmill_fe.system.linalg import LU, as_dense, single_blas
from windmill_fe.system.reduction import ReducedSystem, modal_truncation
from windmill_fe.results import Result, _dofs_from_json

__all__ = ["integrate", "sweep", "TimeHistory", "IVP_METHODS", "FIXED_STEP_METHODS",
           "linear_initial_state", "generalized_alpha_parameters"]

IVP_METHODS = ("Radau", "BDF", "LSODA", "RK45", "RK23", "DOP853")
FIXED_STEP_METHODS = ("newmark", "generalized_alpha", "rk4")
_IMPLICIT = ("Radau", "BDF", "LSODA")


# ============================================================================ result



# ============================================================================ helpers

def generalized_alpha_parameters(rho_inf: float) -> tuple[float, float, float, float]:
    """(α_m, α_f, γ, β) of Chung & Hulbert's generalized-α for spectral radius ρ∞ ∈ [0, 1]
    (ρ∞ = 1: Newmark's average acceleration)."""
    r = float(rho_inf)
    if not 0.0 <= r <= 1.0:
        raise ValueError(f"rho_inf must lie in [0, 1] (got {rho_inf})")
    am = (2 * r - 1) / (r + 1)
    af = r / (r + 1)
    g = 0.5 - am + af
    b = 0.25 * (1 - am + af) ** 2
    return am, af, g, b


class _Progress:
    """Time marching's report through windmill_fe.progress (simulated time from t0 to t1)."""

    def __init__(self, t0, t1, enabled, desc):
        from windmill_fe.progress import Progress
        self.bar = Progress(desc, total=float(t1), start=float(t0), unit="t [s]",
                            enabled=enabled)
        # report every 1/1000 of the span only: update runs once per right-hand side
        self.step = (float(t1) - float(t0)) / 1000 if self.bar.on else math.inf
        self.next = float(t0)

    def update(self, t):
        if t >= self.next:
            self.bar.set(t)
            self.next = t + self.step

    def close(self):
        self.bar.close()


def _form(problem, reduced, speed_law) -> ReducedProblem:
    """The problem in the coordinates to integrate (a ReducedProblem in every case)."""
    if isinstance(problem, ReducedProblem):
        if reduced is not None:
            raise ValueError("the problem is already reduced: pass reduced=None")
        form = copy.copy(problem)
    elif reduced is None:
        form = full_coordinates(problem)
    elif isinstance(reduced, ReducedSystem):
        form = ReducedProblem(problem, reduced)
    elif isinstance(reduced, (int, np.integer)):
        form = ReducedProblem(problem, modal_truncation(problem.system, int(reduced),
                                                        problem.nl_index))
    else:
        raise ValueError(f"reduced must be None, a number of modes or a ReducedSystem "
                         f"(got {reduced!r})")
    if speed_law is not None:
        if not isinstance(speed_law, SpeedLaw):
            speed_law = SpeedLaw.constant(float(speed_law))
        form.speed_law = speed_law
    form._lin = None
    form.nfev = form.njev = form.nlu = 0
    return form


def _t_end_for_revolutions(law: SpeedLaw, t0: float, n_rev: float) -> float:
    target = law.phi(np.array([t0]))[0] + 2 * np.pi * float(n_rev)
    w0 = abs(float(law.omega(np.array([t0]))[0]))
    if w0 == 0 and float(law.omega_dot(np.array([t0]))[0]) == 0:
        raise ValueError("n_revolutions needs a nonzero speed")
    # bracket then bisect (φ is monotone while Ω keeps its sign)
    dt = 2 * np.pi * n_rev / max(w0, 1e-12) if w0 else 1.0
    hi = t0 + dt
    for _ in range(200):
        if abs(law.phi(np.array([hi]))[0] - law.phi(np.array([t0]))[0]) >= abs(
                target - law.phi(np.array([t0]))[0]):
            break
        hi = t0 + 2 * (hi - t0)
    lo = t0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if abs(law.phi(np.array([mid]))[0] - law.phi(np.array([t0]))[0]) < abs(
                target - law.phi(np.array([t0]))[0]):
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-14 * max(abs(hi), 1.0):
            break
    return hi


def _sample_times(law: SpeedLaw, t0, t1, samples_per_rev, max_samples=5_000_000):
    """Times uniform in φ (``samples_per_rev`` per revolution) in [t0, t1], or uniform in t
    where the shaft does not turn."""
    tf = np.linspace(t0, t1, 4097)
    ph = law.phi(tf)
    total = abs(ph[-1] - ph[0])
    n_rev = total / (2 * np.pi)
    if n_rev * samples_per_rev < 2 or np.any(np.diff(ph) * np.sign(ph[-1] - ph[0]) < 0):
        n = max(int(samples_per_rev * max(n_rev, 1.0)), 2)
        return np.linspace(t0, t1, min(n + 1, max_samples))
    n = int(math.floor(n_rev * samples_per_rev + 1e-9))
    if n + 1 > max_samples:
        raise ValueError(f"{n + 1} output samples: lower samples_per_rev or pass t_eval")
    target = ph[0] + np.sign(ph[-1] - ph[0]) * 2 * np.pi / samples_per_rev * np.arange(n + 1)
    s = np.sign(ph[-1] - ph[0])
    # invert φ(t) on the fine grid, then one Newton correction with Ω = dφ/dt
    t = np.interp(s * target, s * ph, tf)
    for _ in range(3):
        w = law.omega(t)
        ok = np.abs(w) > 0
        t = np.where(ok, t - (law.phi(t) - target) / np.where(ok, w, 1.0), t)
    t = np.clip(t, t0, t1)
    t[0] = t0
    if t1 - t[-1] > 1e-9 * max(abs(t1), 1.0):
        t = np.append(t, t1)
    return t


def _default_outputs(system, nl_index) -> dict:
    outs = {k: list(v) for k, v in getattr(system, "outputs", {}).items()}
    if outs:
        return outs
    dofs = system.dofs
    pairs = {}
    for i in nl_index:
        node, d = dofs[i]
        pairs.setdefault(node, {})[d] = int(i)
    for node, dd in pairs.items():
        if "uy" in dd and "uz" in dd:
            outs[f"node{node}"] = [dd["uy"], dd["uz"]]
        else:
            for d, i in dd.items():
                outs[f"node{node}.{d}"] = [i]
    return outs


def _envelopes(t, phi, q_rows: dict, q):
    """Per-revolution max radial amplitude and mean speed (vectorized over revolutions)."""
    names = list(q_rows)
    if t.size < 2:
        return names, np.zeros(0), np.zeros(0), np.zeros((len(names), 0))
    s = 1.0 if phi[-1] >= phi[0] else -1.0
    rev = np.floor(s * (phi - phi[0]) / (2 * np.pi) + 1e-9).astype(np.int64)
    n_full = int(rev[-1])  # revolutions 0..n_full-1 are complete
    if n_full < 1:
        return names, np.zeros(0), np.zeros(0), np.zeros((len(names), 0))
    keep = rev < n_full
    starts = np.searchsorted(rev[keep], np.arange(n_full))
    bounds = phi[0] + s * 2 * np.pi * np.arange(n_full + 1)
    tb = np.interp(s * bounds, s * phi, t)
    speed = s * 2 * np.pi / np.diff(tb)
    amp = np.zeros((len(names), n_full))
    for j, nme in enumerate(names):
        r = q_rows[nme]
        x = np.hypot(q[r[0]], q[r[1]]) if len(r) == 2 else np.abs(q[r[0]])
        amp[j] = np.maximum.reduceat(x[keep], starts)
    return names, speed, tb[:-1], amp


def linear_initial_state(form: ReducedProblem, t0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) in the form's coordinates of the linear steady state at the speed of t0: the
    unbalance response Re(X e^{i r φ}) per spool (ratio r) plus the static response to f_0
    (if K is nonsingular). The Ω̇ term and the nonlinear forces are ignored."""
    law = form.speed_law
    tt = np.array([t0])
    speed = float(law.omega(tt)[0])
    phi0 = float(law.phi(tt)[0])
    red = form.reduced
    n = red.n
    q = np.zeros(n)
    v = np.zeros(n)
    sysm = red.system
    spools = {}
    for u in getattr(sysm, "unbalances", []):
        spools.setdefault(u.spool, u.ratio)
    for spool, ratio in spools.items():
        F = red.unbalance_amplitude(speed, spool=spool)
        if not np.any(F):
            continue
        w = ratio * speed
        Z = red.dynamic_stiffness(w, speed)
        X = spla.spsolve(sp.csc_matrix(Z), F) if sp.issparse(Z) else np.linalg.solve(Z, F)
        e = np.exp(1j * ratio * phi0)
        q += (X * e).real
        v += (1j * w * X * e).real
    f0 = red.f0
    if f0 is not None and np.any(f0):
        K = red.matrices_at(speed)[2]
        try:
            q += LU(sp.csc_matrix(K) if sp.issparse(K) else K, "K").solve(f0)
        except np.linalg.LinAlgError:
            pass  # free-free: no static state
    return q, v


def _initial(form: ReducedProblem, x0, t0):
    n, red = form.n, form.reduced
    if x0 is None:
        return np.zeros(n), np.zeros(n)
    if isinstance(x0, str):
        if x0 != "linear":
            raise ValueError(f"x0 must be None, 'linear' or a state vector (got {x0!r})")
        return linear_initial_state(form, t0)
    x0 = np.asarray(x0, float).ravel()
    if x0.size == 2 * n:
        return x0[:n].copy(), x0[n:].copy()
    if x0.size == 2 * red.n_phys:
        m = red.n_phys
        return red.coordinates(x0[:m]), red.coordinates(x0[m:])
    raise ValueError(f"x0 must have 2·{n} (generalized) or 2·{red.n_phys} (physical) "
                     f"entries; got {x0.size}")


def _consistent(form: ReducedProblem, t, q, v):
    """Make v (damped) or q (undamped) consistent on the massless coordinates."""
    b = form.massless_idx
    if not b.size:
        return q, v
    D, K = form.linear_at(float(form.speed_law.omega(np.array([t]))[0]))
    Dbb = as_dense(D[b][:, b]) if sp.issparse(D) else D[np.ix_(b, b)]
    damped = np.abs(np.diag(Dbb)) > 0
    if damped.all():
        v = form.velocities(t, q, v[form.mass_idx])
        return q, v
    # undamped massless coordinates: Newton on r_b(q_b) = 0 (algebraic), then the damped ones
    law = form.speed_law
    tt = np.array([t])
    speed = float(law.omega(tt)[0]); phi = law.phi(tt)
    ub = b[~damped]
    for _ in range(30):
        r, Kt, _ = _residual(form, t, q, v, speed, phi, D, K, jac=True)
        Kb = as_dense(Kt)[np.ix_(ub, ub)]
        dq = np.linalg.solve(Kb, -r[ub])
        q = q.copy(); q[ub] += dq
        if np.linalg.norm(dq) <= 1e-13 * (np.linalg.norm(q[ub]) + 1e-300):
            break
    if damped.any():
        v = form.velocities(t, q, v[form.mass_idx])
    return q, v


def _residual(form, t, q, v, speed, phi, D, K, jac, f_ext=None):
    """r = D v + K q − f_ext − f_nl and (if jac) its ∂/∂q = K − Ju, ∂/∂v = D − Jv (n × n)."""
    if f_ext is None:
        f_ext = form.external_force(t)[:, 0]
    r = D @ v + K @ q - f_ext
    Ju = Jv = None
    if form.n_nl:
        f, Ju, Jv = form._nl_eval(q, v, phi, speed, jacobian=jac)
        r = r - np.asarray(form.nl_basis.T @ f).ravel()
    if not jac:
        return r, None, None
    Kt, Dt = K, D
    if form.n_nl:
        Kt = Kt - form._project_jac(Ju)
        Dt = Dt - form._project_jac(Jv)
    return r, Kt, Dt


# ============================================================================ integrate

@single_blas
def integrate(problem, t_span=None, x0=None, *, n_revolutions: float | None = None,
              speed_law=None, method: str = "Radau", rtol: float = 1e-4, atol: float = 1e-6,
              max_step: float | None = None, first_step: float | None = None,
              samples_per_rev: int = 64, t_eval=None, dt: float | None = None,
              steps_per_rev: int = 128, rho_inf: float = 0.8, newton_tol: float = 1e-3,
              max_newton: int = 12, max_cuts: int = 10, reduced=None, dofs="all",
              store_velocity: bool = False, progress: bool | None = None,
              raise_on_failure: bool = False, compiled: bool | None = None) -> TimeHistory:
    """Integrate ``problem`` (a NonlinearProblem or ReducedProblem) in time.

    An interrupt (KeyboardInterrupt: Ctrl-C, or SIGTERM under the ``windmill`` command) of a
    fixed-step method returns the samples up to there with ``success=False`` and a message
    starting with 'interrupted' (with ``raise_on_failure`` the KeyboardInterrupt propagates);
    the adaptive SciPy methods keep nothing and let it propagate.

    Parameters
    ----------
    t_span : (t0, t1) [s], or give ``n_revolutions`` (from t0 = 0) instead.
    x0 : None (rest), ``'linear'`` (the linear steady state at the initial speed: few
        transients), or [q; v] in physical (2·n_dof) or generalized (2·n) coordinates.
    speed_law : a SpeedLaw or a constant speed; default the problem's.
    method : 'Radau' | 'BDF' | 'LSODA' | 'RK45' | 'RK23' | 'DOP853' | 'newmark' |
        'generalized_alpha'.
    rtol, atol : tolerances (seed 4.7.1 defaults); for the fixed-step methods they weight the
        Newton convergence test.
    max_step, first_step : passed to solve_ivp.
    samples_per_rev : output samples per revolution (uniform in φ); ``t_eval`` overrides.
    dt, steps_per_rev : fixed step of Newmark / generalized-α: ``dt`` [s], or
        2π / (|Ω|max · steps_per_rev).
    rho_inf : spectral radius at infinite frequency of generalized-α.
    reduced : None (physical coordinates), a number of modes (modal truncation) or a
        ReducedSystem (e.g. Craig–Bampton).
    dofs : 'all', 'outputs' (output and nonlinear DOFs only) or a list of global DOF indices
        to store.
    store_velocity : also store velocities.
    progress : progress report (windmill_fe.progress; None: on unless silenced).
    raise_on_failure : raise ConvergenceError instead of returning ``success=False`` when an
        adaptive solver stops early (the fixed-step methods always raise).
    compiled : the numba-compiled step loop / right-hand side with the elements' compiled
        kernels (:mod:`windmill_fe.solvers.marching`; same results to round-off): None (default)
        where it applies, False never (the vectorized NumPy path), True required (ValueError
        where it does not apply: no numba, an element without a kernel, sparse or
        speed-dependent matrices).
    """
    wall0 = _time.perf_counter()
    form = _form(problem, reduced, speed_law)
    law = form.speed_law
    if t_span is None:
        if n_revolutions is None:
            raise ValueError("give t_span or n_revolutions")
        t0 = 0.0
        t1 = _t_end_for_revolutions(law, t0, n_revolutions)
    else:
        if n_revolutions is not None:
            raise ValueError("give t_span or n_revolutions, not both")
        t0, t1 = map(float, t_span)
    if not t1 > t0:
        raise ValueError(f"t_span must be increasing (got {t0}, {t1})")
    if t_eval is None:
        t_eval = _sample_times(law, t0, t1, int(samples_per_rev))
    else:
        t_eval = np.asarray(t_eval, float)
        if t_eval.ndim != 1 or np.any(np.diff(t_eval) <= 0) or t_eval[0] < t0 or t_eval[-1] > t1:
            raise ValueError("t_eval must be increasing and lie within t_span")
    q0, v0 = _initial(form, x0, t0)
    q0, v0 = _consistent(form, t0, q0, v0)

    system = form.reduced.system
    outputs_global = _default_outputs(system, form.nl_index)
    if isinstance(dofs, str):
        if dofs == "all":
            rows = np.arange(form.reduced.n_phys)
        elif dofs == "outputs":
            rows = np.unique(np.concatenate([np.asarray(v, np.int64) for v in
                                             outputs_global.values()] + [form.nl_index]))
        else:
            raise ValueError(f"dofs must be 'all', 'outputs' or a list of indices (got {dofs!r})")
    else:
        rows = np.unique(np.asarray(dofs, np.int64))
    outs = {}
    for k, g in outputs_global.items():
        pos = np.searchsorted(rows, g)
        if np.all(pos < rows.size) and np.all(rows[np.minimum(pos, rows.size - 1)] == g):
            outs[k] = [int(p) for p in pos]

    bar = _Progress(t0, t1, progress, f"integrate ({method})")
    try:
        if method in IVP_METHODS:
            Q, V, stats = _run_ivp(form, t0, t1, q0, v0, t_eval, method, rtol, atol, max_step,
                                   first_step, bar, store_velocity, compiled)
            step = float("nan")
        elif method == "rk4":
            from windmill_fe.solvers.marching import run_rk4
            h = _fixed_step(law, t0, t1, dt, steps_per_rev)
            Q, V, stats = run_rk4(form, t0, t1, q0, v0, t_eval, h, bar, compiled)
            step = h
        elif method in FIXED_STEP_METHODS:
            h = _fixed_step(law, t0, t1, dt, steps_per_rev)
            args = (form, t0, t1, q0, v0, t_eval, h, method, rho_inf, rtol, atol, newton_tol,
                    max_newton, max_cuts, bar)
            out = None
            if compiled is not False:
                from windmill_fe.solvers.marching import fixed_step_compiled
                out = fixed_step_compiled(*args, python_step=lambda ta, tb, q, v, a, r: _run_fixed(
                    form, ta, tb, q, v, np.zeros(0), tb - ta, *args[7:14], _NoProgress,
                    start=(a, r))[2]["state"])
                if out is None and compiled:
                    raise ValueError("compiled=True: the compiled path does not apply here (needs "
                                     "numba, a kernel for every nonlinear element, dense "
                                     "speed-independent matrices)")
            Q, V, stats = out if out is not None else _run_fixed(*args)
            step = h
        else:
            raise ValueError(f"unknown method {method!r}: expected one of "
                             f"{', '.join(IVP_METHODS + FIXED_STEP_METHODS)}")
    finally:
        bar.close()
    success, message = stats["success"], stats["message"]
    finite = np.isfinite(Q).all(axis=0)
    if V is not None:
        finite &= np.isfinite(V).all(axis=0)
    if not finite.all():  # a diverged march is a failure, never a result with NaN states
        bad = int(np.argmin(finite))
        success = False
        message = (f"the state became non-finite at t = {t_eval[bad]:.6g} s (the march "
                   f"diverged: a step too large for the contact stiffness, or an unbounded "
                   f"response); samples up to there are kept")
        Q = Q[:, :bad]
        V = V[:, :bad] if V is not None else None
    nt = Q.shape[1]
    te = t_eval[:nt]
    if stats.get("interrupted") and (raise_on_failure or nt == 0):
        raise KeyboardInterrupt(message)
    if not success and raise_on_failure:
        t_end = te[-1] if nt else t_eval[0] if len(t_eval) else t0
        raise ConvergenceError(message, f"time integration ({method}) at t = {t_end:.6g} s")
    q_phys = form.reduced.expand(Q, rows)
    v_phys = form.reduced.expand(V, rows) if (store_velocity and V is not None) else None
    phi = law.phi(te)
    omega = law.omega(te)
    names, es, et, ea = _envelopes(te, phi, outs, q_phys)
    labels = [tuple(d) for d in np.asarray(system.dofs, dtype=object)[rows].tolist()] \
        if hasattr(system, "dofs") else [(int(i), "?") for i in rows]
    return TimeHistory(t=te, q=q_phys, phi=phi, omega=omega, dof_index=rows,
                       dof_labels=[(int(a), str(b)) for a, b in labels], outputs=outs,
                       env_names=names, env_speed=es, env_time=et, env_amplitude=ea,
                       v=v_phys, method=method, nfev=int(stats["nfev"]),
                       njev=int(stats["njev"]), nlu=int(stats["nlu"]),
                       n_steps=int(stats["n_steps"]), success=bool(success),
                       message=str(message), reduction=form.reduced.describe(),
                       rtol=float(rtol), atol=float(atol), step=float(step),
                       wall_time=_time.perf_counter() - wall0)


def _fixed_step(law, t0, t1, dt, steps_per_rev):
    if dt is not None:
        h = float(dt)
    else:
        tt = np.linspace(t0, t1, 257)
        wmax = float(np.max(np.abs(law.omega(tt))))
        if wmax == 0:
            raise ValueError("the shaft does not turn: give the fixed step dt")
        h = 2 * np.pi / (wmax * int(steps_per_rev))
    if not h > 0:
        raise ValueError(f"dt must be positive (got {dt})")
    n = max(int(math.ceil((t1 - t0) / h - 1e-9)), 1)
    return (t1 - t0) / n


# ---------------------------------------------------------------------------- solve_ivp

def _run_ivp(form, t0, t1, q0, v0, t_eval, method, rtol, atol, max_step, first_step, bar,
             need_v, compiled=None):
    n = form.n
    y0 = form.state(q0, v0)
    fast = None
    if compiled is not False:
        from windmill_fe.solvers.marching import compiled_rhs
        fast = compiled_rhs(form)
        if fast is None and compiled:
            raise ValueError("compiled=True: the compiled right-hand side does not apply here "
                             "(needs numba, a kernel for every nonlinear element, dense "
                             "speed-independent matrices, no massless coordinates, a constant "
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
    if method in _IMPLICIT:
        if method == "LSODA":
            kw["jac"] = lambda t, y: as_dense(rhs_jacobian(t, y))
        else:
            kw["jac"] = rhs_jacobian
    ts, Y, stats = _march_ivp(fun, t0, t1, y0, method, np.asarray(t_eval, float), kw)
    Q = Y[:n]
    V = None
    if need_v:
        if form.massless_idx.size:
            V = np.stack([form.velocities(t, Y[:n, j], Y[n:, j]) for j, t in enumerate(ts)],
                         axis=1) if Y.shape[1] else np.zeros((n, 0))
        else:
            V = Y[n:]
    return Q, V, stats


def _march_ivp(fun, t0, t1, y0, method, t_eval, options):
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


# ---------------------------------------------------------------------------- Newmark / α

class _IterationMatrix:
    """S = c_m M + c_d D + c_k K (factorised) and the Woodbury data for the rank-n_nl update
    S − Φ_nlᵀ J Φ_nl."""

    def __init__(self, form, h, am, af, g, b, speed):
        self.h, self.speed = h, speed
        D, K = form.linear_at(speed)
        M = form.reduced.M if not form.reduced.speed_dependent else \
            form.reduced.matrices_at(speed)[0]
        cm, cd, ck = (1 - am) / (b * h * h), (1 - af) * g / (b * h), (1 - af)
        S = cm * M + cd * D + ck * K
        self.lu = LU(sp.csc_matrix(S) if sp.issparse(S) else S,
                      f"Newmark iteration matrix (h = {h:.3g})")
        form.nlu += 1
        B = form.nl_basis
        if form.n_nl:
            Bt = as_dense(B.T) if sp.issparse(B) else B.T
            self.W = self.lu.solve(Bt)                   # S⁻¹ Φ_nlᵀ  (n × n_nl)
            self.BW = np.asarray(B @ self.W)             # Φ_nl S⁻¹ Φ_nlᵀ
        self.cu, self.cv = ck, cd  # J_eff = c_k Ju + c_d Jv

    def solve(self, form, rhs, Ju, Jv):
        y = self.lu.solve(rhs)
        if not form.n_nl:
            return y
        J = self.cu * Ju + self.cv * Jv
        if not np.any(J):
            return y
        By = np.asarray(form.nl_basis @ y).ravel()
        A = np.eye(J.shape[0]) - J @ self.BW
        return y + self.W @ np.linalg.solve(A, J @ By)


def _initial_acceleration(form, t0, q0, v0):
    """(a0, r0): the acceleration of the coordinates with mass from the balance at t0 (zero on
    the massless ones) and the residual r0 = D v + K q − f_ext − f_nl there."""
    law = form.speed_law
    speed = float(law.omega(np.array([t0]))[0])
    D, K = form.linear_at(speed)
    r0, _, _ = _residual(form, t0, q0, v0, speed, law.phi(np.array([t0])), D, K, jac=False)
    a0 = np.zeros(form.n)
    mass_idx = form.mass_idx
    a0[mass_idx] = form.mass_solve(-r0[mass_idx]) if form.massless_idx.size else \
        form.mass_solve(-r0)
    return a0, r0


def _run_fixed(form, t0, t1, q0, v0, t_eval, h, method, rho_inf, rtol, atol, newton_tol,
               max_newton, max_cuts, bar, start=None):
    """The step loop (``start``: (a0, r0) of a state carried over instead of the initial
    acceleration); stats["state"] = (q, v, a, r, njev) at t1."""
    am, af, g, b = (0.0, 0.0, 0.5, 0.25) if method == "newmark" else \
        generalized_alpha_parameters(rho_inf)
    law = form.speed_law
    n = form.n
    M = form.reduced.M

    def lin(t):
        speed = float(law.omega(np.array([t]))[0])
        D, K = form.linear_at(speed)
        return speed, D, K

    a0, r0 = _initial_acceleration(form, t0, q0, v0) if start is None else start
    mats: dict = {}  # iteration matrices per step size (cuts use smaller ones)

    def iteration_matrix(hh, speed):
        key = float(f"{hh:.10g}")
        S = mats.get(key)
        stale = S is not None and abs(S.speed - speed) > 1e-3 * max(abs(speed), 1e-300)
        if S is None or stale:
            S = _IterationMatrix(form, hh, am, af, g, b, speed)
            mats[key] = S
        return S

    stats = dict(nfev=0, njev=0, nlu=0, n_steps=0)

    def step(t, q, v, a, r, hh, retry=True):
        """One step of size hh from t; returns (q1, v1, a1, r1) or raises _StepFail."""
        t1_ = t + hh
        speed1, D1, K1 = lin(t1_)
        tt = np.array([t1_])
        phi1 = law.phi(tt)
        fext = form.external_force(t1_)[:, 0]
        S = iteration_matrix(hh, speed1)
        q1 = q + hh * v + 0.5 * hh * hh * a
        c1 = 1.0 / (b * hh * hh)
        base_a = -(q + hh * v) * c1 - (0.5 / b - 1.0) * a
        last = np.inf
        for it in range(max_newton):
            a1 = q1 * c1 + base_a
            v1 = v + hh * ((1 - g) * a + g * a1)
            rn, Ju, Jv = _residual_nl(form, t1_, q1, v1, speed1, phi1, D1, K1, fext)
            R = M @ ((1 - am) * a1 + am * a) + (1 - af) * rn + af * r
            if not np.all(np.isfinite(R)):
                raise _StepFail(t1_, np.inf)
            dq = S.solve(form, -R, Ju, Jv)
            stats["njev"] += 1
            q1 = q1 + dq
            err = np.sqrt(np.mean((dq / (atol + rtol * np.abs(q1))) ** 2))
            rate = err / last if it else 1.0
            if err <= newton_tol or not form.n_nl or (
                    it and rate < 0.5 and rate / (1 - rate) * err <= newton_tol):
                a1 = q1 * c1 + base_a
                v1 = v + hh * ((1 - g) * a + g * a1)
                # r_{n+1} from the balance itself (no extra force evaluation)
                r1 = -(M @ ((1 - am) * a1 + am * a) + af * r) / (1 - af)
                if it >= 4 and S.speed != speed1:  # slow convergence: refresh the matrix
                    mats.pop(float(f"{hh:.10g}"), None)
                return q1, v1, a1, r1
            if not np.isfinite(err) or (it > 3 and err > 1e3 * last):
                break
            last = err
        if S.speed != speed1 and retry:  # stale iteration matrix: refresh and retry once
            mats.pop(float(f"{hh:.10g}"), None)
            return step(t, q, v, a, r, hh, retry=False)
        raise _StepFail(t1_, float(np.linalg.norm(R)))

    def advance(t, q, v, a, r, hh, depth):
        try:
            return step(t, q, v, a, r, hh)
        except _StepFail as fail:
            if depth >= max_cuts:
                raise ConvergenceError(
                    f"Newton did not converge (residual norm {fail.residual:.3e}) after "
                    f"{max_cuts} step cuts (step {hh:.3e} s)",
                    f"{method} at t = {fail.t:.9g} s") from None
            half = 0.5 * hh
            s1 = advance(t, q, v, a, r, half, depth + 1)
            return advance(t + half, *s1, half, depth + 1)

    # the step loop (the only Python loop over time)
    n_steps = int(round((t1 - t0) / h))
    te = np.asarray(t_eval)
    Q = np.empty((n, te.size))
    V = np.empty((n, te.size))
    j = 0
    while j < te.size and te[j] <= t0 + 1e-12 * max(abs(t0), 1.0):
        Q[:, j], V[:, j] = q0, v0
        j += 1
    t, q, v, a, r = t0, q0, v0, a0, r0
    try:
        for k in range(n_steps):
            tn1 = t0 + (k + 1) * h
            q1, v1, a1, r1 = advance(t, q, v, a, r, tn1 - t, 0)
            stats["n_steps"] += 1
            # cubic Hermite interpolation of the samples in (t, tn1]
            jj = j
            while jj < te.size and te[jj] <= tn1 + 1e-12 * max(abs(tn1), 1.0):
                jj += 1
            if jj > j:
                hh = tn1 - t
                s = (te[j:jj] - t) / hh
                h00 = 2 * s ** 3 - 3 * s ** 2 + 1; h10 = s ** 3 - 2 * s ** 2 + s
                h01 = -2 * s ** 3 + 3 * s ** 2; h11 = s ** 3 - s ** 2
                Q[:, j:jj] = (np.outer(q, h00) + np.outer(v, hh * h10) + np.outer(q1, h01)
                              + np.outer(v1, hh * h11))
                d00 = (6 * s ** 2 - 6 * s) / hh; d10 = 3 * s ** 2 - 4 * s + 1
                d01 = (-6 * s ** 2 + 6 * s) / hh; d11 = 3 * s ** 2 - 2 * s
                V[:, j:jj] = (np.outer(q, d00) + np.outer(v, d10) + np.outer(q1, d01)
                              + np.outer(v1, d11))
                j = jj
            t, q, v, a, r = tn1, q1, v1, a1, r1
            if k % 64 == 0:
                bar.update(t)
    except KeyboardInterrupt:  # keep the samples so far (a partial, unsuccessful result)
        stats.update(nfev=form.nfev, nlu=form.nlu, success=False, interrupted=True,
                     message=f"interrupted at t = {t:.6g} s after {stats['n_steps']} steps "
                     f"of {h:.4g} s")
        return Q[:, :j], V[:, :j], stats
    stats.update(nfev=form.nfev, nlu=form.nlu, success=True,
                 message=f"{stats['n_steps']} steps of {h:.4g} s",
                 state=(q, v, a, r, stats["njev"]))
    return Q[:, :j], V[:, :j], stats


class _NoProgress:
    @staticmethod
    def update(t):
        pass


class _StepFail(Exception):
    def __init__(self, t, residual):
        self.t, self.residual = t, residual


def _residual_nl(form, t, q, v, speed, phi, D, K, fext):
    """(r, Ju, Jv) with r = D v + K q − f_ext − Φ_nlᵀ f_nl; Ju, Jv on the nonlinear DOFs."""
    r = D @ v + K @ q - fext
    Ju = Jv = None
    if form.n_nl:
        f, Ju, Jv = form._nl_eval(q, v, phi, speed, jacobian=True)
        r = r - np.asarray(form.nl_basis.T @ f).ravel()
    return r, Ju, Jv


# ============================================================================ sweep

def sweep(problem, speed_from: float, speed_to: float, accel: float, x0="linear", *,
          method: str = "LSODA", dofs="outputs", **kw) -> TimeHistory:
    """Run-up (speed_to > speed_from) or run-down at constant |Ω̇| = ``accel`` [rad/s²]:
    Ω(t) = Ω_from ± |Ω̇| t, φ = ∫Ω dt, the unbalance with its Ω̇ term. Starts from the linear
    steady state at ``speed_from`` unless ``x0`` is given; returns the TimeHistory whose
    envelopes (max radial amplitude per revolution vs the revolution's mean speed) are the
    run-up / run-down curves. Other keywords as :func:`integrate`.

    The default method is LSODA (automatic stiff / non-stiff switching): on the seed's 4-DOF
    model over Ω ∈ [0.2, 3] at Ω̇ = 0.001 it needed 48 000 evaluations against Radau's
    121 000, for the same envelope and jump speeds."""
    a = abs(float(accel))
    if a == 0:
        raise ValueError("accel must be nonzero")
    if speed_to == speed_from:
        raise ValueError("speed_to must differ from speed_from")
    sgn = 1.0 if speed_to > speed_from else -1.0
    law = SpeedLaw.ramp(float(speed_from), sgn * a)
    T = abs(float(speed_to) - float(speed_from)) / a
    return integrate(problem, (0.0, T), x0, speed_law=law, method=method, dofs=dofs, **kw)
