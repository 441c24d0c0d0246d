"""What every time integrator of :mod:`windmill_fe.solvers.time` shares (the adaptive SciPy
stepping of :mod:`~windmill_fe.solvers.ivp`, the fixed-step loops of
:mod:`~windmill_fe.solvers.fixed_step` and the compiled ones of
:mod:`~windmill_fe.solvers.marching`): the problem in the coordinates to integrate, the initial
state (rest, the linear steady state, or given) made consistent on the massless coordinates, the
residual of the equation of motion (ARCHITECTURE.md, seed 3.1)

    r(t, q, v) = (C + Ω(t) G) v + K q − f_u(t) − f_0 − f_nl(q, v, t),

the initial acceleration from it, the generalized-α parameters (Chung & Hulbert 1993), the cubic
Hermite output sampling between steps and the statistics of an interrupted march.
"""
from __future__ import annotations

import copy

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from windmill_fe.problem.nonlinear import SpeedLaw
from windmill_fe.problem.reduced import ReducedProblem, full_coordinates
from windmill_fe.system.linalg import LU, as_dense
from windmill_fe.system.reduction import ReducedSystem, modal_truncation

__all__ = ["generalized_alpha_parameters", "integration_form", "linear_initial_state",
           "initial_state", "consistent_state", "balance_residual", "initial_acceleration",
           "hermite_samples", "interrupted_stats"]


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


def integration_form(problem, reduced=None, speed_law=None) -> ReducedProblem:
    """The problem in the coordinates to integrate (a ReducedProblem in every case, with its
    counters reset): ``reduced`` None (physical coordinates), a number of modes (modal
    truncation) or a ReducedSystem; ``speed_law`` a SpeedLaw, a constant speed [rad/s] or None
    (the problem's)."""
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


def initial_state(form: ReducedProblem, x0, t0: float) -> tuple[np.ndarray, np.ndarray]:
    """(q, v) in the form's coordinates from ``x0``: None (rest), ``'linear'``
    (:func:`linear_initial_state`) or [q; v] in generalized (2·n) or physical (2·n_dof)
    coordinates."""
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


def balance_residual(form, q, v, speed, phi, D, K, f_ext, jacobian):
    """(r, Ju, Jv): r = D v + K q − f_ext − Φ_nlᵀ f_nl (D = C + ΩG at ``speed`` [rad/s]) and,
    when ``jacobian``, the elements' ∂f/∂q, ∂f/∂v on the nonlinear DOFs (None without
    nonlinear DOFs)."""
    r = D @ v + K @ q - f_ext
    Ju = Jv = None
    if form.n_nl:
        f, Ju, Jv = form._nl_eval(q, v, phi, speed, jacobian=jacobian)
        r = r - np.asarray(form.nl_basis.T @ f).ravel()
    return r, Ju, Jv


def consistent_state(form: ReducedProblem, t: float, q, v):
    """Make v (damped) or q (undamped) consistent on the massless coordinates at t [s]."""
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
        r, Ju, _ = balance_residual(form, q, v, speed, phi, D, K, form.external_force(t)[:, 0],
                                    jacobian=True)
        Kt = K - form._project_jac(Ju) if form.n_nl else K
        Kb = as_dense(Kt)[np.ix_(ub, ub)]
        dq = np.linalg.solve(Kb, -r[ub])
        q = q.copy(); q[ub] += dq
        if np.linalg.norm(dq) <= 1e-13 * (np.linalg.norm(q[ub]) + 1e-300):
            break
    if damped.any():
        v = form.velocities(t, q, v[form.mass_idx])
    return q, v


def initial_acceleration(form, t0: float, q0, v0):
    """(a0, r0): the acceleration of the coordinates with mass from the balance at t0 (zero on
    the massless ones) and the residual r0 = D v + K q − f_ext − f_nl there."""
    law = form.speed_law
    speed = float(law.omega(np.array([t0]))[0])
    D, K = form.linear_at(speed)
    r0, _, _ = balance_residual(form, q0, v0, speed, law.phi(np.array([t0])), D, K,
                                form.external_force(t0)[:, 0], jacobian=False)
    a0 = np.zeros(form.n)
    mass_idx = form.mass_idx
    a0[mass_idx] = form.mass_solve(-r0[mass_idx]) if form.massless_idx.size else \
        form.mass_solve(-r0)
    return a0, r0


def hermite_samples(Q, V, te, j, t_start, ends, q_start, v_start, Qs, Vs) -> int:
    """Fill the samples te[j:] that fall in the steps (t_start, ends[0]], (ends[0], ends[1]], …
    (a sample belongs to the first step whose end it does not pass by more than 1e-12
    relative) by cubic Hermite interpolation of (q, v) between the step ends (O(h⁴)): Q, V
    (n × n_samples) from the start state (q_start, v_start) and the step-end states Qs, Vs
    (n × len(ends)); returns the next sample index."""
    tol = 1e-12 * np.maximum(np.abs(ends), 1.0)
    jj = j + int(np.searchsorted(te[j:], ends[-1] + tol[-1], side="right"))
    if jj == j:
        return j
    ts = te[j:jj]
    k = np.searchsorted(ends + tol, ts, side="left")
    starts = np.concatenate([[t_start], ends[:-1]])
    q0 = np.concatenate([q_start[:, None], Qs[:, :-1]], axis=1)[:, k]
    v0 = np.concatenate([v_start[:, None], Vs[:, :-1]], axis=1)[:, k]
    q1, v1 = Qs[:, k], Vs[:, k]
    hh = ends[k] - starts[k]
    s = (ts - starts[k]) / hh
    h00 = 2 * s ** 3 - 3 * s ** 2 + 1; h10 = s ** 3 - 2 * s ** 2 + s
    h01 = -2 * s ** 3 + 3 * s ** 2; h11 = s ** 3 - s ** 2
    Q[:, j:jj] = q0 * h00 + v0 * (hh * h10) + q1 * h01 + v1 * (hh * h11)
    d00 = (6 * s ** 2 - 6 * s) / hh; d10 = 3 * s ** 2 - 4 * s + 1
    d01 = (-6 * s ** 2 + 6 * s) / hh; d11 = 3 * s ** 2 - 2 * s
    V[:, j:jj] = q0 * d00 + v0 * d10 + q1 * d01 + v1 * d11
    return jj


def interrupted_stats(form, t: float, n_steps: int, h: float, njev: int) -> dict:
    """Statistics of a fixed-step march interrupted (KeyboardInterrupt: Ctrl-C, or SIGTERM
    under the ``windmill`` command) after ``n_steps`` steps of ``h`` [s], at t [s]: the samples
    so far are kept, flagged unsuccessful."""
    return dict(nfev=form.nfev, njev=njev, nlu=form.nlu, n_steps=n_steps, success=False,
                interrupted=True,
                message=f"interrupted at t = {t:.6g} s after {n_steps} steps of {h:.4g} s")
