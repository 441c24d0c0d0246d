"""Multi-start search for multiple periodic solutions at one parameter value (seed 4.7.4).

Continuation follows one branch; other branches (the seed's "inverted" hula-hoop branch of
Fig. 4.42) are found only by brute force: many random initial guesses, Newton from each, and the
distinct converged solutions kept. :func:`multi_start` does that for any PeriodicFormulation.

* Starts. ``formulation.random_guess(lam, rng, spread, scale)`` when the formulation has one
  (shooting: random displacements and velocities on every DOF around the linear response, the
  scale being the linear response or the contact clearance), else the linear guess plus
  ``spread``·s·N(0, 1) on every unknown, s = max(‖initial_guess‖∞, 1) — suited to scaled
  unknowns such as HBM's (scaled by the clearance). ``guesses=`` replaces the random starts.
  The random numbers are drawn in the calling process from ``seed``: the set of starts does not
  depend on the executor.
* Tasks. Each start is one call of the module-level function :func:`solve_start` (picklable), so
  any executor with ``submit`` — ``concurrent.futures`` thread or process pools, a Dask
  ``Client`` — can run them in parallel; ``executor=None`` runs them in turn. The formulation
  travels to the workers wrapped so that it pickles (cloudpickle when installed; caches of
  factorizations are dropped).
* Merging. Converged points (‖F‖₂ ≤ tol — a start that does not converge is counted, never
  returned) are merged when their unknowns agree to ``dedup_tol`` relative:
  ‖y_i − y_j‖∞ ≤ dedup_tol · max(‖y_i‖∞, ‖y_j‖∞, 1).
* Result: a :class:`Solutions` list of PeriodicSolution (stability from the formulation's own
  method), sorted by the amplitude of the first output, with ``states`` (the unknowns, to start
  a continuation from), ``counts`` (starts that reached each), ``n_failed``.
"""
from __future__ import annotations

import copy
import pickle
from typing import Callable, Sequence

import numpy as np

from ..errors import ConvergenceError
from .continuation import solve_point

__all__ = ["multi_start", "solve_start", "Solutions"]


class Solutions(list):
    """The distinct solutions of a multi-start search (a list of PeriodicSolution) with
    ``states`` (unknowns y of each), ``counts`` (how many starts converged to each),
    ``parameter``, ``n_starts``, ``n_converged`` and ``n_failed``."""

    def __init__(self, sols=(), states=(), counts=(), parameter=float("nan"), n_starts=0,
                 n_failed=0, failures=()):
        super().__init__(sols)
        self.states = list(states)
        self.counts = list(counts)
        self.parameter = parameter
        self.n_starts = n_starts
        self.n_failed = n_failed
        self.failures = list(failures)

    @property
    def n_converged(self) -> int:
        return self.n_starts - self.n_failed

    def plot(self, kind: str = "orbit", ax=None, output=None, **kw):
        """Orbits of every solution, one panel each ('orbit'), or their Floquet multipliers
        ('multipliers') — :func:`windmill_fe.viz.plots.plot`."""
        from ..viz.plots import plot
        return plot(self, kind, output=output, ax=ax, **kw)

    def to_dict(self) -> dict:
        """JSON-ready: {"parameter", "n_starts", "n_converged", "solutions": [{"amplitudes",
        "stable", "residual_norm", "count", "spectral_radius"}]}."""
        out = []
        for s, c in zip(self, self.counts):
            mu = s.multipliers
            rho = None
            if mu is not None and len(mu):
                rho = float(np.max(np.abs(mu)))
            elif s.exponents is not None and len(s.exponents):
                rho = float(np.max(np.abs(np.exp(np.asarray(s.exponents) * s.period))))
            out.append({"amplitudes": {k: float(v) for k, v in s.amplitudes().items()},
                        "stable": None if s.stable is None else bool(s.stable),
                        "residual_norm": float(s.residual_norm), "count": int(c),
                        "spectral_radius": rho})
        return {"parameter": float(self.parameter), "n_starts": int(self.n_starts),
                "n_converged": int(self.n_converged), "solutions": out}


# ============================================================================ portability

class _Portable:
    """Carries a formulation to an executor's workers: pickled with cloudpickle when available
    (lambdas in speed laws), else with pickle; factorization caches that do not pickle are
    dropped first."""

    def __init__(self, formulation):
        self.formulation = formulation

    def __getstate__(self):
        f = self.formulation
        try:
            import cloudpickle as cp
            dumps = cp.dumps
        except ImportError:  # pragma: no cover - cloudpickle ships with most environments
            dumps = pickle.dumps
        try:
            return {"blob": dumps(f)}
        except Exception:
            g = copy.copy(f)
            for k, v in list(vars(g).items()):
                if k.startswith("_") and isinstance(v, dict) and ("cache" in k or k == "_last"):
                    setattr(g, k, type(v)())
            return {"blob": dumps(g)}

    def __setstate__(self, d):
        self.formulation = pickle.loads(d["blob"])


def _unwrap(f):
    return f.formulation if isinstance(f, _Portable) else f


# ============================================================================ tasks

def solve_start(formulation, lam: float, y0, tol: float | None = None, max_iter: int = 30):
    """One start: Newton from ``y0`` at λ. Returns {"y", "residual_norm", "iterations"} or
    {"error": message} (never raises for a non-converging start)."""
    form = _unwrap(formulation)
    try:
        y, info = solve_point(form, lam, np.asarray(y0, float), tol=tol, max_iter=max_iter)
    except (ConvergenceError, np.linalg.LinAlgError, FloatingPointError, ValueError) as exc:
        return {"error": str(exc)}
    return {"y": y, **info}


def _solution_task(formulation, lam, y, stability, iterations):
    form = _unwrap(formulation)
    return form.solution(y, lam, stability, iterations=iterations)


def _run(executor, fn, args_list):
    if executor is None:
        return [fn(*a) for a in args_list]
    futs = [executor.submit(fn, *a) for a in args_list]
    return [f.result() for f in futs]


# ============================================================================ search

def _generic_guess(formulation, lam, rng, spread, scale):
    y = np.asarray(formulation.initial_guess(lam), float)
    s = scale if scale is not None else max(float(np.max(np.abs(y))) if y.size else 0.0, 1.0)
    return y + spread * s * rng.normal(size=y.shape)


def multi_start(formulation, lam: float, n_starts: int, *, seed=None, spread: float = 1.0,
                executor=None, scale: float | None = None, tol: float | None = None,
                max_iter: int = 30, stability: bool = True, dedup_tol: float = 1e-5,
                guesses: Sequence[np.ndarray] | None = None,
                sampler: Callable[[np.random.Generator], np.ndarray] | None = None,
                include_linear: bool = True) -> Solutions:
    """Distinct periodic solutions at λ from ``n_starts`` random initial guesses.

    Parameters
    ----------
    formulation
        Any PeriodicFormulation (HBM, shooting).
    lam
        The parameter value (e.g. the speed Ω = 7 of the seed's Fig. 4.42).
    n_starts
        Number of random starts (plus the linear guess when ``include_linear``).
    seed
        Seed of the random generator (reproducible starts).
    spread
        Size of the random perturbations relative to the scale (see the module doc).
    executor
        Anything with ``submit(fn, *args) -> future`` (concurrent.futures, dask.distributed);
        None runs the starts in turn.
    scale
        Amplitude scale of the random perturbations (default: see the module doc).
    tol, max_iter
        Newton acceptance ‖F‖₂ ≤ tol (default: the formulation's ``default_tol`` or 1e-8) and
        iteration limit per start.
    stability
        Compute the stability of each distinct solution.
    dedup_tol
        Relative distance below which two converged points are the same solution.
    guesses, sampler
        Explicit start vectors, or ``sampler(rng) -> y0`` instead of the default random starts.
    """
    rng = np.random.default_rng(seed)
    starts: list[np.ndarray] = []
    if include_linear:
        starts.append(np.asarray(formulation.initial_guess(lam), float))
    if guesses is not None:
        starts += [np.asarray(g, float) for g in guesses]
    else:
        rg = getattr(formulation, "random_guess", None)
        for _ in range(int(n_starts)):
            if sampler is not None:
                starts.append(np.asarray(sampler(rng), float))
            elif rg is not None:
                starts.append(np.asarray(rg(lam, rng, spread, scale), float))
            else:
                starts.append(_generic_guess(formulation, lam, rng, spread, scale))
    portable = formulation if executor is None else _Portable(formulation)
    results = _run(executor, solve_start,
                   [(portable, float(lam), y0, tol, max_iter) for y0 in starts])
    distinct: list[np.ndarray] = []
    counts: list[int] = []
    its: list[int] = []
    failures = []
    for r in results:
        if "error" in r:
            failures.append(r["error"])
            continue
        y = r["y"]
        for i, d in enumerate(distinct):
            ref = max(float(np.max(np.abs(y))), float(np.max(np.abs(d))), 1.0)
            if float(np.max(np.abs(y - d))) <= dedup_tol * ref:
                counts[i] += 1
                break
        else:
            distinct.append(y)
            counts.append(1)
            its.append(int(r["iterations"]))
    sols = _run(executor, _solution_task,
                [(portable, float(lam), y, stability, it) for y, it in zip(distinct, its)])
    for s, y in zip(sols, distinct):
        try:
            s.residual_norm = float(np.linalg.norm(formulation.residual(y, lam)))
        except Exception:  # keep the solution's own norm
            pass
    order = list(range(len(sols)))
    if sols and sols[0].outputs:
        first = next(iter(sols[0].outputs))
        order.sort(key=lambda i: sols[i].amplitude(first))
    return Solutions([sols[i] for i in order], [distinct[i] for i in order],
                     [counts[i] for i in order], float(lam), len(starts), len(failures),
                     failures)
