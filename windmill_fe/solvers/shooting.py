"""Shooting for periodic solutions with Floquet multipliers (seed 3.7–3.8).

Unknowns and residual. For a period T = 2πν/Ω (ν the sub-harmonic index, seed 3.9) the unknowns
are the first-order state x₀ at t = 0 and the residual is (seed 3.8)

    R(x₀, λ) = x₀ − x(T; x₀, λ).

With ``segments = m > 1`` (multiple shooting) the period is cut into m equal arcs, the unknowns
are the states x_j at t_j = jT/m and R_j = x_{j+1} − x(t_{j+1}; x_j) with x_m ≡ x₀; the m arcs
are integrated *simultaneously* as one batched ODE (one element evaluation per right-hand side
for all arcs), which is the main speed lever of this module: the number of sequential integrator
steps drops roughly m-fold. ``segments = 1`` is the seed's single shooting.

Forced systems (unbalance, rotating offsets: anything depending on the spool angle φ) have no
phase freedom and need no phase condition. ``autonomous=True`` (e.g. a self-excited backward whirl
without unbalance) adds the period T as an unknown and the phase condition
g(x_ref)·(x₀ − x_ref) = 0 (a Poincaré plane through a reference point, updated to each accepted
continuation point by :meth:`Shooting.update_reference`).

First-order form (:mod:`windmill_fe.problem.first_order`). The state is x = [q; v_a]: all
(generalized) displacements and the velocities of the DOFs with mass. DOFs whose row of M is
zero (the seed's γ_m = 0 stator) are first-order DOFs when damped: their velocity solves
D_bb v_b + D_ba v_a + K_b q = f_b(q, v) (directly when the forces do not depend on v_b, else by
Newton) — the same form as :class:`windmill_fe.problem.reduced.ReducedProblem`, which may be
passed instead of a NonlinearProblem (then the shooting runs in its modal / Craig–Bampton
coordinates and the solutions are expanded to physical DOFs). Massless *undamped* DOFs make an algebraic system: a ValueError says so.

Time is normalised, τ = t/T ∈ [0, 1], so dx/dτ = T g(Tτ, x) and the spool angle is φ = 2πντ
whatever the speed: a change of Ω changes the integrand, not the interval.

Monodromy matrix (``monodromy='variational'``, default): Φ' = T J(τ, x) Φ, Φ(0) = I, integrated
alongside the state with the analytic Jacobian J = ∂g/∂x assembled from the elements' Jacobians
(vectorized over arcs). ``monodromy='fd'``: central differences of the flow, all 2N perturbed
trajectories integrated in the same batched ODE (so they share the step sequence and the
difference quotient is free of step-size noise).

∂R/∂λ. For λ = the reference speed: central finite differences with step ε = ``fd_step``·max(1, |Ω|)
on trajectories at Ω ± ε integrated *in the same batched ODE* as the nominal one (same steps:
noise-free difference quotient; error O(ε²)). For a custom parameter (``Parameter.element``): two
extra state-only integrations at λ ± ε after ``parameter.apply`` (the integrator's step-size noise,
≈ rtol/ε relative, then enters ∂R/∂λ — harmless for the predictor and the corrector's convergence).

Integrators. ``method='radau_iia'`` (recommended for continuation; the default is the adaptive
'DOP853' below, whose accuracy is set by a tolerance rather than a step count): fixed-step
3-stage Radau IIA (order 5, L-stable, so stiff FE modes and the γ_m = 0 stator's fast
first-order mode cost nothing) with ``steps`` steps per revolution (ν·steps per period of a
ν-sub-harmonic orbit, so that its resolution does not fall with ν; per period for an autonomous
system), the stage equations solved by Newton with the elements' Jacobians, and the
monodromy as the *exact* derivative of the discrete map (so Newton on R converges to ~1e-13 and
FD and variational monodromies agree to round-off); ~1e-10 relative on the seed's smooth rub
orbits at 128 steps, less across the kinks of partial contact (use more steps or an adaptive
method there). Or any SciPy ``solve_ivp`` method by name ('DOP853' — explicit, 8th order, best
for tight tolerances on non-stiff systems with kinks; 'Radau' / 'BDF' for stiff FE models, given
the block-diagonal Jacobian of the augmented system) with ``rtol`` (default 1e-10) and ``atol``
(default ``rtol`` times the largest state magnitude of the initial states; the monodromy columns
get ``rtol``), tight as seed 4.7.1 urges.

Stability: Floquet multipliers μ = eig(Φ(T)) (for m arcs the product Φ_{m−1}⋯Φ₀); the solution is
stable iff max |μ| < 1 + ``stability_tol`` (default 1e-6: multipliers that close to the unit
circle are numerically neutral); for an autonomous system the trivial multiplier closest to 1 is
left out. Non-smooth contact (the kinked linear law) needs no saltation matrix: its force is
continuous in the state, so the flow is C¹ across transversal contact switches and the variational
equations hold piecewise (the adaptive integrator resolves the kinks by step-size control).
"""
from __future__ import annotations

import math
import pickle
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np

from windmill_fe.element import problem_clearance
from windmill_fe.errors import ConvergenceError
from windmill_fe.solvers.base import Parameter, PeriodicFormulation, PeriodicSolution
from windmill_fe.solvers.newton import solve_point
from windmill_fe.problem.first_order import StateSpace, evaluate_batch
from windmill_fe.solvers.shooting_integrators import (FIXED_METHODS, SCIPY_METHODS,
                                                      integrate_adaptive, integrate_radau_iia)

__all__ = ["Shooting", "StateSpace", "floquet_stable", "largest_clearance", "SCIPY_METHODS"]


def floquet_stable(multipliers, tol: float = 1e-6, autonomous: bool = False) -> bool:
    """True iff every Floquet multiplier lies inside the unit circle (max |μ| < 1 + tol); for an
    autonomous system the trivial multiplier (the one closest to +1) is ignored."""
    mu = np.asarray(multipliers, complex)
    if autonomous and mu.size:
        mu = np.delete(mu, int(np.argmin(np.abs(mu - 1.0))))
    return bool(mu.size == 0 or np.max(np.abs(mu)) < 1.0 + tol)


# ============================================================================ shooting

@dataclass
class _Flow:
    """One evaluation of the shooting map at (y, λ)."""

    y: np.ndarray
    lam: float
    R: np.ndarray
    J: Any = None  # ∂R/∂y
    Rlam: np.ndarray | None = None  # ∂R/∂λ
    Phi: list | None = None  # monodromy of each arc
    nfev: int = 0


class NonPositiveSpeed(ConvergenceError, ValueError):
    """Shooting asked for at Ω ≤ 0 (no period): a ValueError for a caller's bad speed, and a
    ConvergenceError for a corrector that strayed there (a continuation step on a singular
    branch), which then cuts its step instead of crashing."""


class Shooting(PeriodicFormulation):
    """Shooting formulation F(y, λ) = 0 of periodic solutions (implements PeriodicFormulation).

    Parameters
    ----------
    problem
        A NonlinearProblem (or a ReducedProblem) at constant speed.
    nu
        Sub-harmonic index: period T = 2πν/Ω.
    parameter
        The continuation parameter λ (default: the reference speed).
    method
        A SciPy ``solve_ivp`` method — 'DOP853' (default: adaptive, accuracy set by ``rtol``),
        'RK45', 'Radau', 'BDF', 'LSODA' — or 'radau_iia' (fixed-step implicit; 10–100× faster
        on the seed's systems, the choice for continuation; accuracy set by ``steps``).
    rtol, atol
        Tolerances of the SciPy integrators (atol default: rtol × the largest initial state
        magnitude).
    monodromy
        'variational' (default; variational equations integrated alongside) or 'fd'.
    segments
        Number of shooting arcs m (1: single shooting, seed 3.8).
    speed
        The reference speed when λ is not the speed (default: the problem's speed law at t = 0).
    n_samples
        Samples per period of the orbits returned by :meth:`solution`.
    autonomous
        Add the period as an unknown and a phase condition (self-excited systems only).
    fd_step
        Relative step of the finite differences (∂R/∂λ, and the monodromy with 'fd').
    stability_tol
        Multipliers with |μ| < 1 + stability_tol count as inside the unit circle.
    steps
        'radau_iia': fixed steps per revolution, ν·steps per period (per period if autonomous;
        default 128; the error of the 5th-order scheme
        falls like steps⁻⁵ on smooth orbits: ~1e-10 relative at 128 steps for the seed's
        4-DOF system; kinks of a non-smooth contact law reduce the order).
    warmup_periods
        :meth:`initial_guess` marches this many periods from the linear response before
        shooting (default 0): a start near an attracting orbit when the linear response is far
        from it (deep in a contact range).
    """

    method_name = "shooting"
    #: radau_iia: a step whose stage equations fail is halved, at most this many levels deep ...
    MAX_SPLIT_DEPTH = 6
    #: ... and at most this many halvings per step of the integration on average (a bound on
    #: the cost of one trajectory: ≤ ~3× the unsplit work; beyond it a ConvergenceError)
    MAX_SPLITS_PER_STEP = 1
    #: Newton budget of the first of the two starts (:func:`continuation.solve_point`)
    first_start_iterations = 8

    def __init__(self, problem, nu: int = 1, parameter: Parameter | None = None, *,
                 method: str = "DOP853", rtol: float = 1e-10, atol: float | None = None,
                 monodromy: str = "variational", segments: int = 1, speed: float | None = None,
                 n_samples: int = 256, autonomous: bool = False, period: float | None = None,
                 fd_step: float = 1e-6, stability_tol: float = 1e-6, max_step: float = np.inf,
                 steps: int = 128, warmup_periods: int = 0):
        if method not in SCIPY_METHODS + FIXED_METHODS:
            raise ValueError(f"unknown integration method {method!r}; available: "
                             f"{', '.join(FIXED_METHODS + SCIPY_METHODS)}")
        if monodromy not in ("variational", "fd"):
            raise ValueError(f"monodromy must be 'variational' or 'fd', got {monodromy!r}")
        if int(nu) < 1 or int(segments) < 1:
            raise ValueError("nu and segments must be positive integers")
        self.problem = problem
        self.nu = int(nu)
        self.parameter = parameter if parameter is not None else Parameter.speed()
        self.method = method
        self.rtol = float(rtol)
        self.atol = atol
        self.monodromy = monodromy
        self.segments = int(segments)
        self.n_samples = int(n_samples)
        self.autonomous = bool(autonomous)
        self.fd_step = float(fd_step)
        self.stability_tol = float(stability_tol)
        self.max_step = max_step
        self.steps = int(steps)
        #: Radau IIA steps per period: ``steps`` per revolution of the reference spool
        self.steps_per_period = self.steps * (1 if autonomous else self.nu)
        self.warmup_periods = int(warmup_periods)
        self.fixed_step = method in FIXED_METHODS
        law = problem.speed_law
        self.fixed_speed = float(speed) if speed is not None else float(
            np.asarray(law.omega(np.array([0.0])))[0])
        if self.parameter.kind != "speed" and np.any(np.asarray(law.omega_dot(
                np.array([0.0, 1.0]))) != 0):
            raise ValueError("periodic solutions need a constant speed (the problem's speed law "
                             "accelerates)")
        self._kernels: dict[float, StateSpace] = {}
        k0 = self._kernel(self.fixed_speed if self.parameter.kind != "speed" else
                          max(self.fixed_speed, 1e-3))
        self.n_state = k0.N
        self.n_unknowns = self.segments * k0.N + (1 if self.autonomous else 0)
        self._period0 = period
        self._ref = None  # phase-condition reference (x_ref, g(x_ref)) of autonomous systems
        self._applied = None
        self._last: _Flow | None = None
        self._fallback_hbm: dict = {}  # thread id -> HarmonicBalance of fallback_guess
        self.nfev = 0  # right-hand-side evaluations (batched)
        self.n_integrations = 0
        #: acceptance ‖R‖₂ for Newton and continuation: the fixed-step map is deterministic
        #: (its Newton floor is ~1e-13); adaptive steps add noise of ~rtol × |x| to R
        self.default_tol = 1e-10 if self.fixed_step else max(1e-9, 100 * self.rtol)
        #: arclength scaling for continuation: the RMS over the arcs of the state norm
        self.default_y_scale = math.sqrt(self.segments)

    # ------------------------------------------------------------------ parameter handling
    def _kernel(self, speed: float) -> StateSpace:
        key = float(speed)
        kern = self._kernels.get(key)
        if kern is None:
            if len(self._kernels) > 12:
                self._kernels.clear()
            kern = StateSpace(self.problem, key)
            self._kernels[key] = kern
        return kern

    def _set(self, lam: float) -> float:
        """Apply λ (custom parameters) and return the speed Ω."""
        if self.parameter.kind == "speed":
            return float(lam)
        if self._applied != lam:
            self.parameter.apply(self.problem, float(lam))
            self._applied = float(lam)
            self._kernels.clear()  # a model parameter may change the linear part too
        return self.fixed_speed

    def speed_of(self, lam: float) -> float:
        return float(lam) if self.parameter.kind == "speed" else self.fixed_speed

    def period(self, lam: float, y=None) -> float:
        if self.autonomous:
            if y is not None:
                return float(y[-1])
            return float(self._period0) if self._period0 else 2 * np.pi * self.nu / max(
                abs(self.speed_of(lam)), 1e-12)
        Om = self.speed_of(lam)
        if Om <= 0:
            raise NonPositiveSpeed(f"shooting needs a positive speed (period 2πν/Ω), got "
                                   f"Ω = {Om}", f"shooting at λ = {float(lam):.8g}")
        return 2 * np.pi * self.nu / Om

    # ------------------------------------------------------------------ unknowns
    def split(self, y) -> tuple[np.ndarray, float | None]:
        """(X (m, N) arc start states, period or None)."""
        y = np.asarray(y, float)
        m, N = self.segments, self.n_state
        X = y[:m * N].reshape(m, N)
        return X, (float(y[-1]) if self.autonomous else None)

    def initial_guess(self, lam: float) -> np.ndarray:
        """The linear steady state (nonlinear forces left out) sampled at the arc starts."""
        Om = self._set(lam)
        kern = self._kernel(Om)
        T = self.period(lam)
        n = kern.n
        t = np.arange(self.segments) * T / self.segments
        q = np.zeros((n, len(t)))
        v = np.zeros((n, len(t)))
        sysm = kern.sysm
        # unbalance harmonics, one per spool ratio
        ratios = {}
        for u in getattr(getattr(sysm, "system", sysm), "unbalances", []) or []:
            ratios.setdefault(u.ratio, None)
        if not ratios and hasattr(sysm, "unbalance_amplitude"):
            ratios = {1.0: None}
        for r in ratios:
            w = r * Om
            if w == 0:
                continue
            # amplitude F with f(t) = Re(F e^{iwt}): from samples of the force
            ph = np.linspace(0, 2 * np.pi, 8, endpoint=False)
            fs = np.asarray(sysm.unbalance_force(ph / r, Om, 0.0)) if r else 0
            if np.ndim(fs) < 2 or not np.any(fs):
                continue
            F = (fs @ np.exp(-1j * ph)) * 2 / len(ph)
            Z = kern.K - w ** 2 * kern.M + 1j * w * kern.D
            try:
                Q = np.linalg.solve(Z, F)
            except np.linalg.LinAlgError:
                Q = np.linalg.lstsq(Z, F, rcond=None)[0]
            e = np.exp(1j * w * t)
            q += np.real(Q[:, None] * e)
            v += np.real(1j * w * Q[:, None] * e)
        if np.any(kern.f0):
            q += np.linalg.lstsq(kern.K, kern.f0, rcond=None)[0][:, None]
        X = kern.state(q, v).T  # (m, N)
        if self.warmup_periods > 0:
            X = self._warmup(kern, X, T)
        y = X.ravel()
        if self.autonomous:
            y = np.append(y, self.period(lam))
        return y

    @property
    def fallback_first(self) -> bool:
        """Start Newton from the HBM orbit (:meth:`fallback_guess`) before the linear
        response: it is the linear response out of contact and far better in contact (on the
        rig's Craig–Bampton model at 17.5 Hz, 0.4 s against 5 s through the failed linear
        start). Not with ``warmup_periods`` (the user asked for the marched start) nor for an
        autonomous system (no HBM start)."""
        return self.warmup_periods == 0 and not self.autonomous

    def fallback_guess(self, lam: float) -> np.ndarray:
        """The start tried when Newton from :meth:`initial_guess` fails (deep in a contact
        range the linear response is far from the orbit, and marching from it need not help:
        on Table 4.1 at Ω = 1 the large first penetration with friction starts a growing
        backward whirl): the harmonic-balance solution at λ (harmonics 0..5ν of Ω/ν,
        converged from its own linear guess), sampled at the arc starts. For a problem in
        reduced coordinates (ReducedProblem) the HBM runs on the physical problem behind it
        (condensed onto the contact DOFs: exact, and as cheap) and its orbit is projected
        onto the reduced basis."""
        if self.autonomous:
            raise ConvergenceError("no fallback start for an autonomous system",
                                   f"shooting at λ = {lam:.8g}")
        hb = self._fallback_formulation()
        return self.state_from_solution(hb.solve(lam, stability=False), lam)

    def _fallback_formulation(self):
        """The HarmonicBalance of :meth:`fallback_guess`: built once per thread and kept when λ
        is the speed of a speed-independent model (its per-speed caches then stay valid and
        it answers as a new one would, bit for bit); a new one per call otherwise (a model
        parameter changes the matrices it caches)."""
        from windmill_fe.solvers.hbm import HarmonicBalance
        physical = getattr(self.problem, "problem", self.problem)
        speed_only = self.parameter.kind == "speed" and not getattr(
            getattr(physical, "system", None), "speed_dependent", True)
        key = threading.get_ident()
        hb = self._fallback_hbm.get(key) if speed_only else None
        if hb is None:
            kw = {} if self.parameter.kind == "speed" else {"speed": self.fixed_speed}
            hb = HarmonicBalance(physical, 5 * self.nu, nu=self.nu, parameter=self.parameter,
                                 **kw)
            if speed_only:
                self._fallback_hbm[key] = hb
        return hb

    #: the continuation corrector's second start (:func:`continuation._restart`): the HBM orbit
    restart_guess = fallback_guess

    def _warmup(self, kern, X, T):
        """March ``warmup_periods`` periods from the first arc start (the transient decays
        towards an attracting orbit), then take the arc starts along one more period."""
        m = self.segments
        run = self._integrate_fixed if self.fixed_step else self._integrate
        one = np.zeros(1, int)
        x = X[:1].copy()
        for _ in range(self.warmup_periods):
            x = run([kern], one, np.full(1, T), x, 0, 1.0, np.zeros(1))[0]
        out = np.empty_like(X)
        for j in range(m):
            out[j] = x[0]
            if j < m - 1:
                x = run([kern], one, np.full(1, T), x, 0, 1.0 / m, np.full(1, j / m))[0]
        return out

    def random_guess(self, lam: float, rng, spread: float = 1.0, scale: float | None = None
                     ) -> np.ndarray:
        """A random start for multi-start searches: the linear guess plus normally distributed
        displacements (std ``spread``·scale) and velocities (std ``spread``·scale·Ω/ν) on every
        DOF, scale = ``scale`` or the linear response's largest displacement (at least the
        largest contact clearance)."""
        y = self.initial_guess(lam)
        X, T = self.split(y)
        kern = self._kernel(self.speed_of(lam))
        n = kern.n
        if scale is None:
            scale = max(float(np.max(np.abs(X[:, :n]))) if X.size else 0.0,
                        largest_clearance(self.problem), 1e-12)
        w = 2 * np.pi / self.period(lam, y)
        X = X.copy()
        if self.segments > 1:  # one random circular-ish orbit sampled at the arc starts
            q0 = rng.normal(size=(n,)) + 1j * rng.normal(size=(n,))
            t = np.arange(self.segments) * self.period(lam, y) / self.segments
            e = np.exp(1j * w * t)
            qq = spread * scale * np.real(q0[None] * e[:, None])
            vv = spread * scale * np.real(1j * w * q0[None] * e[:, None])
            X[:, :n] += qq
            X[:, n:] += vv[:, kern.a]
        else:
            X[:, :n] += spread * scale * rng.normal(size=(1, n))
            X[:, n:] += spread * scale * w * rng.normal(size=(1, kern.na))
        out = X.ravel()
        return np.append(out, T) if self.autonomous else out

    # ------------------------------------------------------------------ integration
    def _atol(self, X0: np.ndarray) -> float:
        if self.atol is not None:
            return float(self.atol)
        return self.rtol * max(float(np.max(np.abs(X0))) if X0.size else 1.0, 1e-300)

    def _integrate(self, kernels, kidx, periods, X0, n_var, span, tau0, t_eval=None):
        """:func:`~windmill_fe.solvers.shooting_integrators.integrate_adaptive` with this
        formulation's method and tolerances (counted in nfev, n_integrations)."""
        return integrate_adaptive(kernels, kidx, periods, X0, n_var, span, tau0, nu=self.nu,
                                  autonomous=self.autonomous, method=self.method,
                                  rtol=self.rtol, atol=self._atol(X0), max_step=self.max_step,
                                  t_eval=t_eval, tally=self._tally)

    def _integrate_fixed(self, kernels, kidx, periods, X0, n_var, span, tau0, n_out=False,
                         n_steps=None):
        """:func:`~windmill_fe.solvers.shooting_integrators.integrate_radau_iia` with this
        formulation's steps (``steps_per_period``) and split limits (counted in nfev,
        n_integrations)."""
        out = integrate_radau_iia(kernels, kidx, periods, X0, n_var, span, tau0, nu=self.nu,
                                  autonomous=self.autonomous,
                                  steps_per_period=self.steps_per_period, steps=self.steps,
                                  max_split_depth=self.MAX_SPLIT_DEPTH,
                                  max_splits_per_step=self.MAX_SPLITS_PER_STEP, n_out=n_out,
                                  n_steps=n_steps)
        self._tally(out[3])
        return out

    def _tally(self, nfev: int) -> None:
        self.nfev += nfev
        self.n_integrations += 1

    def _flow(self, y, lam, jacobian: bool = True) -> _Flow:
        y = np.asarray(y, float)
        last = self._last
        if last is not None and last.lam == lam and np.array_equal(last.y, y) and (
                last.J is not None or not jacobian):
            return last
        m, N = self.segments, self.n_state
        X, Tfree = self.split(y)
        Om = self._set(lam)
        T = self.period(lam, y)
        tau0 = np.arange(m) / m
        span = 1.0 / m
        speed_param = self.parameter.kind == "speed"
        kernels = [self._kernel(Om)]
        cols_X = [X]
        kidx = [np.zeros(m, int)]
        per = [np.full(m, T)]
        t0 = [tau0]
        n_var = m if (jacobian and self.monodromy == "variational") else 0
        epsl = self.fd_step * max(1.0, abs(lam))
        fd_pert = None
        if jacobian and self.monodromy == "fd":
            h = self.fd_step * np.maximum(1.0, np.abs(X))  # (m, N)
            fd_pert = h
            Xp = X[:, None, :] + np.eye(N)[None] * h[:, None, :]  # (m, N, N): arc, direction
            Xm = X[:, None, :] - np.eye(N)[None] * h[:, None, :]
            cols_X += [Xp.reshape(m * N, N), Xm.reshape(m * N, N)]
            kidx += [np.zeros(2 * m * N, int)]
            per += [np.full(2 * m * N, T)]
            t0 += [np.tile(np.repeat(tau0, N), 2)]
        if jacobian and speed_param and not self.autonomous:
            kernels += [self._kernel(Om + epsl), self._kernel(Om - epsl)]
            cols_X += [X, X]
            kidx += [np.ones(m, int), np.full(m, 2)]
            per += [np.full(m, self.period(lam + epsl)), np.full(m, self.period(lam - epsl))]
            t0 += [tau0, tau0]
        Xall = np.concatenate(cols_X)
        run = self._integrate_fixed if self.fixed_step else self._integrate
        XT, PT, _, nfev = run(kernels, np.concatenate(kidx), np.concatenate(per), Xall, n_var,
                              span, np.concatenate(t0))
        ends = XT[:m]
        nxt = np.roll(X, -1, axis=0)
        R = (nxt - ends).ravel()
        flow = _Flow(y.copy(), float(lam), R, nfev=nfev)
        if self.autonomous:
            xr, gr = self._reference(lam, X)
            R = np.append(R, gr @ (X[0] - xr))
            flow.R = R
        if not jacobian:
            self._last = flow if last is None or not (last.lam == lam and np.array_equal(
                last.y, y)) else last
            return flow
        pos = m
        if self.monodromy == "variational":
            Phi = [PT[j] for j in range(m)]
        else:
            Xp_end = XT[pos:pos + m * N].reshape(m, N, N)
            Xm_end = XT[pos + m * N:pos + 2 * m * N].reshape(m, N, N)
            pos += 2 * m * N
            Phi = [((Xp_end[j] - Xm_end[j]) / (2 * fd_pert[j][:, None])).T for j in range(m)]
        if speed_param and not self.autonomous:
            ep, em = XT[pos:pos + m], XT[pos + m:pos + 2 * m]
            dends = (ep - em) / (2 * epsl)
            Rlam = -dends.ravel()
        elif self.autonomous:
            Rlam = self._fd_lambda(y, lam, epsl, pos_end=None)
        else:
            Rlam = self._fd_lambda(y, lam, epsl)
        Jy = self._assemble_jacobian(Phi, X, ends, T, lam)
        flow.J, flow.Rlam, flow.Phi = Jy, Rlam, Phi
        self._last = flow
        return flow

    def _fd_lambda(self, y, lam, eps, pos_end=None) -> np.ndarray:
        """∂R/∂λ by central differences of two state-only shooting maps (custom parameters and
        autonomous systems)."""
        saved = self._last
        try:
            Rp = self._flow_plain(y, lam + eps)
            Rm = self._flow_plain(y, lam - eps)
        finally:
            self._set(lam)
            self._last = saved
        return (Rp - Rm) / (2 * eps)

    def _flow_plain(self, y, lam) -> np.ndarray:
        self._last = None
        return self._flow(y, lam, jacobian=False).R

    def _assemble_jacobian(self, Phi, X, ends, T, lam):
        m, N = self.segments, self.n_state
        n_u = self.n_unknowns
        J = np.zeros((n_u, n_u))
        for j in range(m):
            r = slice(j * N, (j + 1) * N)
            J[r, j * N:(j + 1) * N] -= Phi[j]
            jn = (j + 1) % m
            J[r, jn * N:(jn + 1) * N] += np.eye(N)
        if self.autonomous:
            # ∂R_j/∂T = −(1/m) g(x_end) for an autonomous field (no explicit time dependence)
            kern = self._kernel(self.speed_of(lam))
            phi = np.zeros(m)
            g, _ = evaluate_batch([kern], np.zeros(m, int), phi, ends, 0)
            J[:m * N, -1] = -(g / m).ravel()
            xr, gr = self._reference(lam, X)
            J[-1, :N] = gr
        return J

    def _reference(self, lam, X):
        if self._ref is None:
            self.update_reference(X.ravel(), lam)
        return self._ref

    def update_reference(self, y, lam=None):
        """Phase-condition reference of autonomous systems: the plane through x₀ of ``y``
        normal to the vector field there."""
        if not self.autonomous:
            return
        y = np.asarray(y, float)
        x0 = y[:self.n_state].copy()
        lam = self.fixed_speed if lam is None else lam
        kern = self._kernel(self.speed_of(lam))
        g, _ = evaluate_batch([kern], np.zeros(1, int), np.zeros(1), x0[None], 0)
        gn = g[0] / max(np.linalg.norm(g[0]), 1e-300)
        self._ref = (x0, gn)

    # ------------------------------------------------------------------ protocol
    def residual(self, y, lam) -> np.ndarray:
        return self._flow(y, lam, jacobian=False).R.copy()

    def jacobian(self, y, lam):
        f = self._flow(y, lam, jacobian=True)
        return f.J, f.Rlam

    def residual_and_jacobian(self, y, lam, dlam: bool = False):
        """(R, ∂R/∂y[, ∂R/∂λ]) from one batched integration (the HBM convention)."""
        f = self._flow(y, lam, jacobian=True)
        return (f.R.copy(), f.J, f.Rlam) if dlam else (f.R.copy(), f.J)

    def state_from_solution(self, sol, lam=None) -> np.ndarray:
        """Unknowns y of this formulation from a PeriodicSolution of any method (e.g. an HBM
        point, to check its stability by Floquet multipliers): the arc start states from the
        solution's harmonics (or, without them, from its samples by FFT), on the same DOFs."""
        lam = sol.parameter if lam is None else lam
        Om = self._set(lam)
        kern = self._kernel(Om)
        T = self.period(lam)
        m = self.segments
        t = np.arange(m) * T / m
        sysm = self.problem.system
        q, v = sol.state_at(t)
        if hasattr(sysm, "coordinates") and hasattr(sysm, "basis"):
            q, v = sysm.coordinates(q), sysm.coordinates(v)
        Xs = kern.state(q, v).T
        y = Xs.ravel()
        return np.append(y, sol.period) if self.autonomous else y

    def monodromy_matrix(self, y, lam) -> np.ndarray:
        """Φ(T) = Φ_{m−1} ⋯ Φ₀ at (y, λ)."""
        f = self._flow(y, lam, jacobian=True)
        P = np.eye(self.n_state)
        for Pj in f.Phi:
            P = Pj @ P
        return P

    def multipliers(self, y, lam) -> np.ndarray:
        """Floquet multipliers, sorted by decreasing modulus."""
        mu = np.linalg.eigvals(self.monodromy_matrix(y, lam))
        return mu[np.argsort(-np.abs(mu), kind="stable")]

    def _outputs(self) -> dict:
        sysm = self.problem.system
        outs = getattr(sysm, "outputs", None) or {}
        return {name: [int(i) for i in idx] for name, idx in outs.items()}

    def solution(self, y, lam, stability: bool = True, *, iterations: int = 0
                 ) -> PeriodicSolution:
        """The periodic solution at (y, λ): the orbit sampled at ``n_samples`` points of one
        period (physical DOFs), Floquet multipliers and stability when asked."""
        y = np.asarray(y, float)
        Om = self._set(lam)
        kern = self._kernel(Om)
        m = self.segments
        X, _ = self.split(y)
        T = self.period(lam, y)
        if self.fixed_step:
            XT, _, samples, _ = self._integrate_fixed([kern], np.zeros(m, int), np.full(m, T), X,
                                                      0, 1.0 / m, np.arange(m) / m, n_out=True)
            ns = m * (samples.shape[2] - 1)
        else:
            ns = int(math.ceil(self.n_samples / m)) * m
            per_arc = ns // m
            sig = np.arange(per_arc) / ns
            t_eval = np.append(sig, 1.0 / m)
            XT, _, samples, _ = self._integrate([kern], np.zeros(m, int), np.full(m, T), X, 0,
                                                1.0 / m, np.arange(m) / m, t_eval=t_eval)
        R = (np.roll(X, -1, axis=0) - XT).ravel()
        if self.autonomous:
            xr, gr = self._reference(lam, X)
            R = np.append(R, gr @ (X[0] - xr))
        qs = samples[:, :kern.n, :-1]  # (m, n, per_arc)
        q = np.concatenate(list(qs), axis=1)  # (n, ns)
        sysm = self.problem.system
        if hasattr(sysm, "expand") and hasattr(sysm, "basis"):
            q = np.asarray(sysm.expand(q))
        t = np.arange(ns) * T / ns
        mult = None
        stable = None
        if stability:
            mult = self.multipliers(y, lam)
            stable = floquet_stable(mult, self.stability_tol, self.autonomous)
        return PeriodicSolution(parameter=float(lam), speed=float(Om), nu=self.nu,
                                method=f"shooting/{self.method}", t=t, q=q, stable=stable,
                                multipliers=mult, residual_norm=float(np.linalg.norm(R)),
                                iterations=int(iterations), outputs=self._outputs(),
                                parameter_name=self.parameter.name)

    # ------------------------------------------------------------------ standalone solve
    def solve(self, lam: float, y0=None, *, tol: float | None = None, max_iter: int = 40,
              stability: bool = True) -> PeriodicSolution:
        """Newton (with backtracking) on R(y, λ) = 0 at fixed λ; raises ConvergenceError."""
        y, info = solve_point(self, lam, y0, tol=tol, max_iter=max_iter)
        sol = self.solution(y, lam, stability, iterations=info["iterations"])
        sol.residual_norm = info["residual_norm"]
        self.last_y = y
        return sol

    # ------------------------------------------------------------------ pickling
    def __getstate__(self):
        """Picklable for process executors: the problem (whose speed law and YAML locator are
        closures) travels through cloudpickle when installed, else through pickle with its
        constant speed law stored as a number."""
        d = self.__dict__.copy()
        d["_kernels"] = {}
        d["_last"] = None
        d["_fallback_hbm"] = {}
        try:
            import cloudpickle
            d["problem"] = ("cloudpickle", cloudpickle.dumps(self.problem))
        except ImportError:  # pragma: no cover - cloudpickle ships with most environments
            d["problem"] = ("pickle", pickle.dumps(_PicklableProblem.wrap(self.problem)))
        return d

    def __setstate__(self, d):
        kind, blob = d["problem"]
        p = pickle.loads(blob)
        d["problem"] = _PicklableProblem.unwrap(p) if kind == "pickle" else p
        self.__dict__.update(d)


def largest_clearance(problem) -> float:
    """The largest clearance [m] the problem's nonlinear elements declare (0 without)."""
    return problem_clearance(getattr(problem, "elements", None), max) or 0.0


class _PicklableProblem:
    """Pickle support for NonlinearProblem objects whose constant speed law holds lambdas: the
    law is stored as its constant speed and rebuilt on unpickling."""

    def __init__(self, problem, speed):
        self.problem, self.speed = problem, speed

    @classmethod
    def wrap(cls, problem):
        law = getattr(problem, "speed_law", None)
        if law is None:
            return problem
        t = np.array([0.0, 1.0])
        if np.any(np.asarray(law.omega_dot(t)) != 0):
            return problem  # leave it to pickle (fails loudly if it cannot)
        speed = float(np.asarray(law.omega(t))[0])
        import copy
        p = copy.copy(problem)
        p.speed_law = None
        for attr in ("_mass_lu",):
            if hasattr(p, attr):
                setattr(p, attr, None)
        if hasattr(p, "_lin_cache"):
            p._lin_cache = {}
        if hasattr(p, "problem") and getattr(p, "problem", None) is not None:  # ReducedProblem
            p.problem = cls.wrap(p.problem)
        return cls(p, speed)

    @classmethod
    def unwrap(cls, obj):
        if not isinstance(obj, cls):
            return obj
        from windmill_fe.problem.nonlinear import SpeedLaw
        p = obj.problem
        if hasattr(p, "problem") and isinstance(p.problem, cls):
            p.problem = cls.unwrap(p.problem)
        p.speed_law = SpeedLaw.constant(obj.speed)
        return p
