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
vectorized NumPy path runs.

Plugin integrators: any other ``method`` name is looked up among the integrators registered in
the entry-point group ``windmill_fe.integrators`` (:mod:`windmill_fe.solvers.methods`, e.g. the
Exudyn backend's 'exudyn-rk44', 'exudyn-dopri5', 'exudyn-genalpha'), which receive every keyword
of :func:`integrate`.

Where the code is: this module is the API (:func:`integrate`, :func:`sweep`, output sampling
and envelopes); :mod:`~windmill_fe.solvers.ivp` steps the SciPy methods,
:mod:`~windmill_fe.solvers.fixed_step` runs Newmark / generalized-α / rk4,
:mod:`~windmill_fe.solvers.marching` holds their compiled kernels and
:mod:`~windmill_fe.solvers.integration_common` what they share (coordinates, initial state,
residual, Hermite sampling).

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

import math
import time as _time

import numpy as np

from windmill_fe.errors import ConvergenceError
from windmill_fe.problem.nonlinear import SpeedLaw
from windmill_fe.progress import Progress
from windmill_fe.results.time import TimeHistory, stored_rows
from windmill_fe.solvers import methods
from windmill_fe.solvers.fixed_step import FIXED_STEP_METHODS, run_newmark, run_rk4
from windmill_fe.solvers.integration_common import (consistent_state,
                                                    generalized_alpha_parameters,
                                                    initial_state, integration_form,
                                                    linear_initial_state)
from windmill_fe.solvers.ivp import IVP_METHODS, run_ivp
from windmill_fe.system.linalg import single_blas

__all__ = ["integrate", "sweep", "TimeHistory", "IVP_METHODS", "FIXED_STEP_METHODS",
           "linear_initial_state", "generalized_alpha_parameters"]


# ============================================================================ sampling

def end_time_for_revolutions(law: SpeedLaw, t0: float, n_rev: float) -> float:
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


def sample_times(law: SpeedLaw, t0, t1, samples_per_rev, max_samples=5_000_000):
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


def resolve_span(law: SpeedLaw, t_span, n_revolutions, t_eval, samples_per_rev: int):
    """(t0, t1, t_eval) of a march [s]: ``t_span`` = (t0, t1), or ``n_revolutions`` from
    t0 = 0 (one of the two); ``t_eval`` checked to increase within the span, or by default
    ``samples_per_rev`` samples per revolution uniform in φ (:func:`sample_times`)."""
    if t_span is None:
        if n_revolutions is None:
            raise ValueError("give t_span or n_revolutions")
        t0 = 0.0
        t1 = end_time_for_revolutions(law, t0, n_revolutions)
    else:
        if n_revolutions is not None:
            raise ValueError("give t_span or n_revolutions, not both")
        t0, t1 = map(float, t_span)
    if not t1 > t0:
        raise ValueError(f"t_span must be increasing (got {t0}, {t1})")
    if t_eval is None:
        return t0, t1, sample_times(law, t0, t1, int(samples_per_rev))
    t_eval = np.asarray(t_eval, float)
    if t_eval.ndim != 1 or np.any(np.diff(t_eval) <= 0) or t_eval[0] < t0 or t_eval[-1] > t1:
        raise ValueError("t_eval must be increasing and lie within t_span")
    return t0, t1, t_eval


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

    An interrupt (KeyboardInterrupt: Ctrl-C, or SIGTERM under the ``windmill`` command)
    returns the samples up to there with ``success=False`` and a message starting with
    'interrupted' (with ``raise_on_failure`` the KeyboardInterrupt propagates).

    Parameters
    ----------
    t_span : (t0, t1) [s], or give ``n_revolutions`` (from t0 = 0) instead.
    x0 : None (rest), ``'linear'`` (the linear steady state at the initial speed: few
        transients), or [q; v] in physical (2·n_dof) or generalized (2·n) coordinates.
    speed_law : a SpeedLaw or a constant speed; default the problem's.
    method : 'Radau' | 'BDF' | 'LSODA' | 'RK45' | 'RK23' | 'DOP853' | 'newmark' |
        'generalized_alpha' | 'rk4', or the name of a plugin integrator (entry-point group
        ``windmill_fe.integrators``, :mod:`windmill_fe.solvers.methods`, e.g. 'exudyn-rk44'):
        then ``methods.integrator(method)(problem, t_span, x0, **every other keyword)``
        returns the TimeHistory.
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
    if method not in IVP_METHODS + FIXED_STEP_METHODS:
        options = {k: v for k, v in locals().items() if k not in ("problem", "t_span", "x0")}
        return _plugin_integrate(method, problem, t_span, x0, options)
    wall0 = _time.perf_counter()
    form = integration_form(problem, reduced, speed_law)
    law = form.speed_law
    t0, t1, t_eval = resolve_span(law, t_span, n_revolutions, t_eval, samples_per_rev)
    q0, v0 = initial_state(form, x0, t0)
    q0, v0 = consistent_state(form, t0, q0, v0)

    system = form.reduced.system
    rows, outs, labels = stored_rows(system, form.nl_index, dofs)

    bar = Progress(f"integrate ({method})", total=float(t1), start=float(t0), unit="t [s]",
                   enabled=progress)
    try:
        if method in IVP_METHODS:
            Q, V, stats = run_ivp(form, t0, t1, q0, v0, t_eval, method, rtol, atol, max_step,
                                  first_step, bar, store_velocity, compiled)
            step = float("nan")
        elif method == "rk4":
            step = fixed_step_size(law, t0, t1, dt, steps_per_rev)
            Q, V, stats = run_rk4(form, t0, t1, q0, v0, t_eval, step, bar, compiled)
        else:
            step = fixed_step_size(law, t0, t1, dt, steps_per_rev)
            Q, V, stats = run_newmark(form, t0, t1, q0, v0, t_eval, step, method, rho_inf, rtol,
                                      atol, newton_tol, max_newton, max_cuts, bar, compiled)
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
    return TimeHistory.from_samples(te, q_phys, phi, omega, dof_index=rows, dof_labels=labels,
                                    outputs=outs, v=v_phys, method=method, stats=stats,
                                    success=bool(success), message=str(message),
                                    reduction=form.reduced.describe(), rtol=float(rtol),
                                    atol=float(atol), step=float(step),
                                    wall_time=_time.perf_counter() - wall0)


def fixed_step_size(law, t0, t1, dt, steps_per_rev) -> float:
    """The step [s] of a fixed-step method: ``dt``, or 2π / (|Ω|max · steps_per_rev), rounded
    down to a whole number of steps in [t0, t1]."""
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


def _plugin_integrate(method, problem, t_span, x0, options) -> TimeHistory:
    """A plugin integrator (:func:`windmill_fe.solvers.methods.integrator`) called with every
    keyword of :func:`integrate`; ValueError naming the native and the plugin names if there
    is none of that name."""
    try:
        integrator = methods.integrator(method)
    except KeyError:
        plugins = ", ".join(methods.integrator_names()) or "none installed"
        raise ValueError(f"unknown method {method!r}: expected one of "
                         f"{', '.join(IVP_METHODS + FIXED_STEP_METHODS)} or a plugin integrator "
                         f"({plugins})") from None
    out = integrator(problem, t_span, x0, **options)
    if not isinstance(out, TimeHistory):
        raise TypeError(f"the plugin integrator {method!r} returned {type(out).__name__}, "
                        f"not a TimeHistory")
    return out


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
