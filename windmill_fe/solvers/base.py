"""What every periodic-response solver shares: the continuation parameter λ (:class:`Parameter`)
and the formulation contract (:class:`PeriodicFormulation`).

A periodic solution is a root of F(y, λ) = 0 (seed 3.18). HBM's residual (3.11) and shooting's
(3.8) are both :class:`PeriodicFormulation` subclasses; the drivers — Newton at fixed λ
(:func:`windmill_fe.solvers.newton.solve_point`), continuation
(:func:`windmill_fe.solvers.continuation.continue_branch`), the multi-start search
(:func:`windmill_fe.solvers.search.multi_start`) — call only the methods and hooks declared
here. λ is described by a :class:`Parameter`: usually the reference spool speed, but any model
parameter works.

Period convention: T = 2πν/Ω for sub-harmonic index ν (frequencies kΩ/ν, seed 3.9).

Threads. A driver may run several points of one formulation at once on threads (``multi_start``
on a thread pool). Whatever a formulation caches between calls (factorizations per speed, the
last evaluation) belongs in :meth:`PeriodicFormulation.thread_state`, one namespace per thread,
never in a plain attribute; a copy or a pickle of a formulation starts with empty states. (A
non-speed :class:`Parameter` changes the problem itself: points at different values of such a
parameter need one formulation *and* problem per thread.)
"""
from __future__ import annotations

import threading
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Callable

import numpy as np

from windmill_fe.element import problem_clearance
from windmill_fe.results.periodic import PeriodicSolution  # noqa: F401 (re-exported)

__all__ = ["Parameter", "PeriodicFormulation", "OnePassFormulation", "PeriodicSolution",
           "SolveStatus", "per_thread_attribute", "require_formulation"]


@dataclass(frozen=True)
class Parameter:
    """The continuation parameter λ.

    ``kind`` is 'speed' (the reference speed [rad/s]; ``apply`` sets the problem's speed law) or
    'custom' (``apply(problem, value)`` changes the problem in place, e.g. an element's friction
    coefficient or gap). ``name`` labels plots and JSON.
    """

    name: str = "speed"
    kind: str = "speed"
    apply: Callable[[Any, float], None] | None = None

    @classmethod
    def speed(cls) -> "Parameter":
        return cls()

    @classmethod
    def element(cls, element_name: str, key: str) -> "Parameter":
        """λ = ``params[key]`` of the (nonlinear) element named ``element_name``."""
        def apply(problem, value):
            for el in problem.elements:
                if el.name == element_name:
                    el.params[key] = float(value)
                    if hasattr(el, "refresh"):
                        el.refresh()
                    return
            names = ", ".join(e.name for e in problem.elements)
            raise KeyError(f"no nonlinear element named {element_name!r} (have: {names})")
        return cls(f"{element_name}.{key}", "custom", apply)


@dataclass(frozen=True)
class SolveStatus:
    """The outcome of the last Newton solve at fixed λ of a formulation (in this thread):
    ``success``, ``status`` ('converged', 'failed' or 'not run') and a ``message`` saying where
    and how (the iterations and ‖F‖₂, or why it failed)."""

    success: bool
    status: str
    message: str


class _ThreadStates(threading.local):
    """One namespace per thread (``ns``, built on first use by the formulation's
    :meth:`PeriodicFormulation.new_thread_state`); copies and pickles are empty."""

    ns = None

    def __reduce_ex__(self, protocol):
        return (_ThreadStates, ())

    def __deepcopy__(self, memo):
        return _ThreadStates()


def require_formulation(obj, caller: str) -> None:
    """TypeError naming ``caller`` unless ``obj`` is a :class:`PeriodicFormulation` (the drivers
    call its declared hooks; a duck-typed object would fail later, somewhere inside)."""
    if not isinstance(obj, PeriodicFormulation):
        raise TypeError(f"{caller} needs a PeriodicFormulation subclass "
                        f"(windmill_fe.solvers.base), got {type(obj).__name__}")


def per_thread_attribute(name: str, doc: str | None = None) -> property:
    """A property reading and writing ``name`` of :meth:`PeriodicFormulation.thread_state`
    (e.g. ``_last_jac = per_thread_attribute("last_jac")`` in a subclass whose
    :meth:`~PeriodicFormulation.new_thread_state` sets ``last_jac``)."""
    return property(lambda self: getattr(self.thread_state(), name),
                    lambda self, value: setattr(self.thread_state(), name, value), doc=doc)


class PeriodicFormulation:
    """Base class of the root-finding formulations of periodic solutions, F(y, λ) = 0.

    A subclass sets ``n_unknowns`` and ``parameter`` and implements the four required methods
    (:meth:`residual`, :meth:`jacobian`, :meth:`solution`, :meth:`initial_guess`); every other
    method or attribute below is an optional hook with a working default, read by the drivers
    exactly as documented (nothing is probed with ``getattr``). Units: y is whatever the
    formulation chooses (scaled harmonic coefficients, arc start states); λ in the unit of its
    :class:`Parameter` (rad/s for the speed); F in the formulation's own scaled units — the
    tolerances (:attr:`default_tol`) are in those units.

    The hooks the drivers use (continuation, :func:`~windmill_fe.solvers.newton.solve_point`):

    ========================  ==========================================================
    residual_and_jacobian     one evaluation of (F, ∂F/∂y[, ∂F/∂λ]) (default: the two calls)
    default_tol               acceptance ‖F‖₂ of Newton and of every continuation point
    parameter                 λ: its name labels branches and messages
    fallback_guess            a second Newton start at λ (default: none)
    first_start_iterations    Newton budget of the first of two starts (default: no cap)
    fallback_first            try the fallback start first (default: False)
    default_y_scale           arclength scale of y (default 1)
    update_reference          called with every accepted point (default: nothing)
    restart_guess             the corrector's second chance at λ_pred (default: none)
    method_name               the method recorded in ``Branch.method``
    nu                        sub-harmonic index ν recorded in ``Branch.nu`` (default 1)
    problem                   the NonlinearProblem behind it (default None)
    clearance                 the contact gap drawn by ``Branch.plot`` (default: from problem)
    arclength_operator        (F, A) of the corrector's bordered systems solved by the
                              formulation itself (default: None, the Tracer's dense/sparse A)
    ========================  ==========================================================

    The multi-start search also uses :attr:`autonomous` and :meth:`random_guess`. Work done is
    counted in :attr:`counters`, the last solve's outcome is :attr:`last_status`. A hook is
    switched off by its default's answer (``fallback_guess`` / ``restart_guess`` returning
    None), not by replacing the method with None.

    Construction: a formulation registered by name (:mod:`windmill_fe.solvers.methods`, entry
    point group ``windmill_fe.formulations``) takes the problem first and the shipped
    formulations' keywords, ``cls(problem, nu=1, parameter=None, **options)``, refusing with a
    ValueError what it does not support.
    """

    #: number of unknowns n (the length of y and of F)
    n_unknowns: int = 0
    #: the continuation parameter λ (a :class:`Parameter`; default: the reference speed)
    parameter: Parameter = Parameter()
    #: the NonlinearProblem behind the formulation, or None (read by :meth:`clearance`)
    problem: Any = None
    #: sub-harmonic index ν: period T = 2πν/Ω (recorded in ``Branch.nu``)
    nu: int = 1
    #: the method's name, recorded in ``Branch.method`` ('' → the class name)
    method_name: str = ""
    #: acceptance threshold on ‖F(y, λ)‖₂ (the formulation's units) of Newton and of every
    #: continuation point, when the caller gives no ``tol``
    default_tol: float = 1e-8
    #: scale c of y in the continuation's arclength, u = y / c (scalar or (n,)): y of order c
    #: weighs like λ of order ``lam_scale`` (shooting with m arcs: √m)
    default_y_scale: Any = 1.0
    #: Newton iterations granted to the first of two starts (:meth:`initial_guess`, then
    #: :meth:`fallback_guess`, or the reverse with :attr:`fallback_first`) when the formulation
    #: has a fallback; None: the caller's full budget
    first_start_iterations: int | None = None
    #: start Newton from :meth:`fallback_guess` before :meth:`initial_guess` (when the fallback
    #: is both better and cheap: shooting's HBM orbit)
    fallback_first: bool = False
    #: the period is an unknown (an autonomous system: no forcing fixes it); the search then
    #: builds no forced orbits as starts
    autonomous: bool = False

    # ------------------------------------------------------------------ required
    def residual(self, y: np.ndarray, lam: float) -> np.ndarray:
        """F(y, λ), shape (n_unknowns,), in the formulation's scaled units."""
        raise NotImplementedError(f"{type(self).__name__} must implement residual(y, lam)")

    def jacobian(self, y: np.ndarray, lam: float) -> tuple[Any, np.ndarray]:
        """(∂F/∂y (n, n) dense array or scipy.sparse matrix, ∂F/∂λ (n,))."""
        raise NotImplementedError(f"{type(self).__name__} must implement jacobian(y, lam)")

    def solution(self, y: np.ndarray, lam: float, stability: bool = True,
                 iterations: int = 0) -> PeriodicSolution:
        """The :class:`PeriodicSolution` of unknowns y at λ (q on all DOFs of the physical
        system over one period), with ``stable`` and ``multipliers`` (or ``exponents``) filled
        in when ``stability``: the driver reads its ``amplitudes()``, ``speed``, ``stable`` and
        multipliers for every accepted point (stability changes, their kind)."""
        raise NotImplementedError(f"{type(self).__name__} must implement solution(y, lam, "
                                  f"stability, iterations)")

    def initial_guess(self, lam: float) -> np.ndarray:
        """A Newton start y0 at λ (e.g. the linear response, nonlinear forces left out)."""
        raise NotImplementedError(f"{type(self).__name__} must implement initial_guess(lam)")

    # ------------------------------------------------------------------ optional hooks
    def residual_and_jacobian(self, y: np.ndarray, lam: float, dlam: bool = False):
        """(F, ∂F/∂y, ∂F/∂λ) when ``dlam`` (a continuation step), else (F, ∂F/∂y) (Newton at
        fixed λ: a formulation may skip the λ-derivative's work). Default: :meth:`residual` and
        :meth:`jacobian`; override it when one pass gives both (HBM's AFT, shooting's
        integration)."""
        R = self.residual(y, lam)
        Jy, Jl = self.jacobian(y, lam)
        return (R, Jy, Jl) if dlam else (R, Jy)

    def fallback_guess(self, lam: float) -> np.ndarray | None:
        """A second Newton start at λ, tried when Newton from :meth:`initial_guess` fails (or
        first, with :attr:`fallback_first`); data only — it may solve something of its own
        (HBM: the end of the Newton homotopy from the linear response; shooting: the HBM
        orbit) but never calls a driver. A ConvergenceError (or any error) counts as that
        start's failure. Default: None, no second start."""
        return None

    def arclength_operator(self, y, lam, ys, ls):
        """(F, A) for the pseudo-arclength corrector when the formulation solves the bordered
        systems itself (A has ``bordered_solve`` and ``tangent``: the sparse HBM step,
        :class:`~windmill_fe.solvers.hbm_sparse_branch.SparseBorderedOperator`); y, λ unscaled,
        ys, ls the Tracer's scales. Default: None, the Tracer builds A = [∂F/∂y ys, ∂F/∂λ ls]."""
        return None

    def restart_guess(self, lam: float) -> np.ndarray | None:
        """The continuation corrector's second chance: when the pseudo-arclength corrector
        fails at the predicted λ_pred, Newton at fixed λ_pred from this guess is tried before
        the step is cut, and its point accepted if it lies within ds of the predictor (the same
        branch). Default: None, no restart (the step is cut at once)."""
        return None

    def update_reference(self, y: np.ndarray, lam: float) -> None:
        """Called with every accepted continuation point (and after the events between two
        points were located): e.g. the phase condition of an autonomous system is re-anchored
        there. Default: nothing."""
        return None

    def clearance(self) -> float | None:
        """The contact gap [model length unit] the branch records and ``Branch.plot`` draws:
        the smallest of the gaps the :attr:`problem`'s elements declare through their
        ``clearance()`` hook (:func:`windmill_fe.element.problem_clearance`), None without."""
        return problem_clearance(getattr(self.problem, "elements", None))

    def random_guess(self, lam: float, rng: np.random.Generator, spread: float = 1.0,
                     scale: float | None = None) -> np.ndarray:
        """A random start of the multi-start search at λ: :meth:`initial_guess` plus a normal
        perturbation of standard deviation ``spread`` · s, s = ``scale`` or max(‖y0‖∞, 1)."""
        y = np.asarray(self.initial_guess(lam), float)
        s = scale if scale is not None else max(float(np.max(np.abs(y))) if y.size else 0.0,
                                                1.0)
        return y + spread * s * rng.normal(size=y.shape)

    # ------------------------------------------------------------------ driver's entry
    def evaluate(self, y, lam, jacobian: bool = True, dlam: bool = True):
        """What the drivers call (not a hook: override :meth:`residual_and_jacobian`):
        (F, ∂F/∂y, ∂F/∂λ); ``dlam=False``: (F, ∂F/∂y); ``jacobian=False``: (F, None, None).
        Counted in :attr:`counters`."""
        c = self.counters
        c["residuals"] += 1
        if not jacobian:
            return np.asarray(self.residual(y, lam), float), None, None
        c["jacobians"] += 1
        if dlam:
            R, Jy, Jl = self.residual_and_jacobian(y, lam, dlam=True)
            return np.asarray(R, float), Jy, np.asarray(Jl, float).ravel()
        R, Jy = self.residual_and_jacobian(y, lam, dlam=False)[:2]
        return np.asarray(R, float), Jy

    # ------------------------------------------------------------------ per-thread state
    def new_thread_state(self) -> SimpleNamespace:
        """A fresh per-thread state (:meth:`thread_state`): the counters and the last status.
        Subclasses add their caches: ``ns = super().new_thread_state(); ns.cache = {}``."""
        return SimpleNamespace(counters={"residuals": 0, "jacobians": 0},
                               status=SolveStatus(False, "not run", "no solve yet"))

    def thread_state(self) -> SimpleNamespace:
        """This thread's state of the formulation (built by :meth:`new_thread_state` on first
        use): whatever is cached between calls. Other threads, copies and unpickled copies of
        the formulation have their own."""
        local = self.__dict__.get("_thread_states")
        if local is None:
            local = self.__dict__.setdefault("_thread_states", _ThreadStates())
        ns = local.ns
        if ns is None:
            ns = local.ns = self.new_thread_state()
        return ns

    def __copy__(self):
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.__dict__.pop("_thread_states", None)
        return new

    @property
    def counters(self) -> dict:
        """Work done in this thread through :meth:`evaluate` (by the drivers, and by a
        formulation's own Newton when it goes through it, as HBM's does): {'residuals':
        evaluations of F, 'jacobians': of which with ∂F/∂y}; reset with
        :meth:`reset_counters`."""
        return self.thread_state().counters

    def reset_counters(self) -> None:
        for k in self.counters:
            self.counters[k] = 0

    @property
    def last_status(self) -> SolveStatus:
        """The outcome of the last :func:`~windmill_fe.solvers.newton.solve_point` on this
        formulation in this thread (success, status, message)."""
        return self.thread_state().status

    @last_status.setter
    def last_status(self, value: SolveStatus) -> None:
        self.thread_state().status = value


class OnePassFormulation(PeriodicFormulation):
    """A formulation whose residual F, ∂F/∂y and ∂F/∂λ come from one pass
    ``_evaluate(y, lam, jacobian, dlam) -> (F, ∂F/∂y or None, ∂F/∂λ or None)`` (HBM's AFT, the
    two-frequency AFT of the torus): residual, jacobian and residual_and_jacobian from it."""

    def _evaluate(self, y, lam, jacobian: bool, dlam: bool):
        raise NotImplementedError(f"{type(self).__name__} must implement _evaluate")

    def residual(self, y, lam) -> np.ndarray:
        """The scaled residual F(y, λ), shape (n_unknowns,)."""
        return self._evaluate(y, lam, False, False)[0]

    def jacobian(self, y, lam):
        """(∂F/∂y dense or sparse, ∂F/∂λ (n_unknowns,))."""
        _, J, dR = self._evaluate(y, lam, True, True)
        return J, dR

    def residual_and_jacobian(self, y, lam, dlam: bool = False):
        """(F, ∂F/∂y[, ∂F/∂λ]) from one pass."""
        R, J, dR = self._evaluate(y, lam, True, dlam)
        return (R, J, dR) if dlam else (R, J)

    def _central_dlam(self, y, lam) -> np.ndarray:
        """∂F/∂λ by a central difference, step 1e-6 max(1, |λ|), for parameters the pass does
        not differentiate; ``_apply(lam)`` puts the parameter back afterwards."""
        h = 1e-6 * max(1.0, abs(float(lam)))
        try:
            Rp = self._evaluate(y, lam + h, False, False)[0]
            Rm = self._evaluate(y, lam - h, False, False)[0]
        finally:
            self._apply(lam)
        return (Rp - Rm) / (2 * h)
