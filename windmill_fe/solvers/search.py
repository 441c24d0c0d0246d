"""Multi-start search for multiple periodic solutions at one parameter value (seed 4.7.4).

Continuation follows one branch; other branches (the seed's "inverted" hula-hoop branch of
Fig. 4.42, the detached in-contact states of Table 4.1 beyond their fold) are found by starting
Newton from many physically meaningful guesses and keeping the distinct converged solutions.
:func:`multi_start` does that for any PeriodicFormulation.

* Starts (:func:`start_guesses`), all built in the calling process (``seed``: the set of starts
  does not depend on the executor), in this order:
  - the linear response (``initial_guess``, nonlinear forces left out);
  - ``seeded``: the algebraic forward-whirl equilibria (seed 2.21–2.24,
    :func:`~windmill_fe.solvers.equilibria.forward_whirl`) where they apply (a 4-DOF Jeffcott
    rotor + stator with one ring contact), and the linear response's synchronous orbit at the
    nonlinear DOFs rescaled to GAP_FACTORS × the contact clearance;
  - ``n_starts`` random starts: on every node of the nonlinear DOFs a circular whirl at the
    synchronous harmonic (forward, or backward with probability BACKWARD_SHARE) with a random
    phase and an amplitude log-uniform in [s/A, s·A], A = RANDOM_RANGE^spread, s = ``scale`` or
    the larger of the clearance and the linear response there; the rest of the unknowns from
    the linear response.
  HBM takes these as its unknowns (``pack`` of the harmonics); shooting takes the arc start
  states of the same orbits (``state_from_solution``, orbits built by a harmonic balance of
  its physical problem); other formulations take their ``random_guess`` (the base class's:
  normal perturbations of the linear guess, ``spread`` · max(‖y‖∞, 1)). ``guesses=`` / ``sampler=`` replace the
  random starts (and switch the seeds off unless ``seeded=True``).
* Each start (:func:`solve_start`) gets the robust start of ``continue``: damped Newton from the
  guess and, when that fails, Newton from the end of the Newton homotopy
  H(y, s) = F(y) − (1 − s) F(y₀) from the guess itself
  (:func:`~windmill_fe.solvers.newton.newton_homotopy`: the solution the guess is
  connected to).
* Tasks. The starts are solved in chunks by the module-level :func:`solve_starts` (picklable),
  so any executor with ``submit`` — ``concurrent.futures`` thread or *process* pools, a Dask
  ``Client`` — runs them in parallel, one copy of the formulation per chunk; ``executor=None``
  runs them in turn. The formulation travels to the workers wrapped so that it pickles
  (cloudpickle when installed, else pickle; caches of factorizations are dropped).
* Merging. Converged points (‖F‖₂ ≤ tol, re-evaluated here — a start that does not converge is
  counted, never returned) are merged when their unknowns agree to ``dedup_tol`` relative:
  ‖y_i − y_j‖∞ ≤ dedup_tol · max(‖y_i‖∞, ‖y_j‖∞, 1).
* Result: a :class:`Solutions` list of PeriodicSolution (stability from the formulation's own
  method: Hill or Floquet), sorted by the amplitude of the first output, with ``states`` (the
  unknowns, to start a continuation from), ``counts`` (starts that reached each),
  ``found_from`` (the first start that reached each), ``n_failed``, ``status`` ('complete' or
  'interrupted': Ctrl-C returns what was found so far) and ``message``.
"""
from __future__ import annotations

import copy
import math
import pickle
from typing import Callable, Sequence

import numpy as np

from windmill_fe.results.periodic import Solutions

from windmill_fe.errors import ConvergenceError
from windmill_fe.solvers.base import require_formulation
from windmill_fe.solvers.newton import is_linear_algebra_failure, newton_homotopy, solve_point

__all__ = ["multi_start", "solve_start", "solve_starts", "start_guesses", "Solutions",
           "GAP_FACTORS", "RANDOM_RANGE", "BACKWARD_SHARE"]

#: seeded starts: the linear synchronous orbit at the nonlinear DOFs rescaled to these
#: multiples of the contact clearance
GAP_FACTORS = (0.5, 1.0, 1.5, 2.0, 3.0)
#: random starts: amplitudes log-uniform within a factor RANDOM_RANGE**spread of the scale
RANDOM_RANGE = 4.0
#: random starts: share of backward circular whirls
BACKWARD_SHARE = 0.2
#: starts per task handed to an executor: about this many tasks per worker
TASKS_PER_WORKER = 4




# ============================================================================ portability

class _Portable:
    """Carries a formulation to an executor's workers: pickled with cloudpickle when available
    (lambdas in user-written speed laws or parameters), else with pickle; the caches of
    factorizations (per-speed linear operators, last flows) are dropped first — the workers
    rebuild them once per task."""

    def __init__(self, formulation):
        self.formulation = formulation

    def __getstate__(self):
        try:
            import cloudpickle as cp
            dumps = cp.dumps
        except ImportError:  # plain pickle: the shipped models, problems and formulations pickle
            dumps = pickle.dumps
        g = copy.copy(self.formulation)
        for k, v in list(vars(g).items()):
            if k.startswith("_") and isinstance(v, dict) and ("cache" in k or "kernel" in k):
                setattr(g, k, type(v)())
        return {"blob": dumps(g)}

    def __setstate__(self, d):
        self.formulation = pickle.loads(d["blob"])


def _unwrap(f):
    return f.formulation if isinstance(f, _Portable) else f


# ============================================================================ tasks

def _failure_text(exc) -> str:
    return exc.why if isinstance(exc, ConvergenceError) else f"{type(exc).__name__}: {exc}"


def _solver_failure(exc) -> bool:
    return isinstance(exc, (ConvergenceError, FloatingPointError, ValueError)) or \
        is_linear_algebra_failure(exc)


def solve_start(formulation, lam: float, y0, tol: float | None = None, max_iter: int = 30,
                homotopy: bool = True):
    """One start: damped Newton from ``y0`` at λ and, when that fails and ``homotopy``, Newton
    from the end of the Newton homotopy from ``y0`` (the robust start of ``continue``).
    Returns {"y", "residual_norm", "iterations", "route": 'newton' | 'homotopy'} or
    {"error": message} (never raises for a start that does not converge)."""
    form = _unwrap(formulation)
    y0 = np.asarray(y0, float)
    try:
        y, info = solve_point(form, lam, y0, tol=tol, max_iter=max_iter)
        return {"y": y, **info, "route": "newton"}
    except Exception as exc:  # noqa: BLE001 — sorted below: only solver failures are results
        if not _solver_failure(exc):
            raise
        first = _failure_text(exc)
    if not homotopy:
        return {"error": first}
    try:
        y1 = newton_homotopy(form, lam, y0, tol=tol)
        y, info = solve_point(form, lam, y1, tol=tol, max_iter=max_iter)
    except Exception as exc:  # noqa: BLE001
        if not _solver_failure(exc):
            raise
        return {"error": f"Newton from the guess: {first}; from the end of the homotopy from "
                         f"it: {_failure_text(exc)}"}
    return {"y": y, **info, "route": "homotopy"}


def solve_starts(formulation, lam: float, starts, tol: float | None = None,
                 max_iter: int = 30, homotopy: bool = True) -> list:
    """:func:`solve_start` for each of ``starts`` in turn (one executor task). A Ctrl-C ends
    the chunk: the starts not solved get {"error": "interrupted", "interrupted": True}."""
    out = []
    for y0 in starts:
        try:
            out.append(solve_start(formulation, lam, y0, tol, max_iter, homotopy))
        except KeyboardInterrupt:
            break
    return out + [{"error": "interrupted", "interrupted": True}] * (len(starts) - len(out))


def _solution_task(formulation, lam, y, stability, iterations):
    form = _unwrap(formulation)
    return form.solution(y, lam, stability, iterations=iterations)


def _n_workers(executor) -> int:
    n = getattr(executor, "_max_workers", None)
    if n is None:   # e.g. a Dask client
        try:
            n = sum(executor.nthreads().values())
        except Exception:  # noqa: BLE001 — unknown executor kind
            n = 4
    return max(int(n), 1)


def _run_chunks(executor, fn, fixed: tuple, items: list, chunk: int):
    """[fn(*fixed, items[i:i + chunk]) ...] concatenated, serially or on ``executor``.
    Returns (results, interrupted); a Ctrl-C keeps what has been computed."""
    chunks = [items[i:i + chunk] for i in range(0, len(items), max(chunk, 1))]
    results: list = []
    if executor is None:
        for c in chunks:
            r = fn(*fixed, c)
            results += r
            if any(x.get("interrupted") for x in r):
                return results, True
        return results, False
    futs = [executor.submit(fn, *fixed, c) for c in chunks]
    interrupted = False
    for f, c in zip(futs, chunks):
        if interrupted:
            f.cancel()
            results += [{"error": "interrupted", "interrupted": True}] * len(c)
            continue
        try:
            r = f.result()
        except KeyboardInterrupt:
            interrupted = True
            f.cancel()
            r = [{"error": "interrupted", "interrupted": True}] * len(c)
        except Exception as exc:  # noqa: BLE001 — a worker that died (BrokenProcessPool, …)
            r = [{"error": f"the task failed: {type(exc).__name__}: {exc}"}] * len(c)
        interrupted = interrupted or any(x.get("interrupted") for x in r)
        results += r
    return results, interrupted


# ============================================================================ starts

def _circular(X, iy, iz, col, A, backward=False):
    """Set a circular whirl r(t) = A e^{±iωt} (r = uy + i uz) at one node into the harmonic
    coefficients X (q(t) = Re Σ X_k e^{ikωt}): X_uy = A, X_uz = ∓iA."""
    X[iy, col] = A
    X[iz, col] = (1j if backward else -1j) * A


def _contact_clearance(problem) -> float:
    from windmill_fe.solvers.shooting import largest_clearance
    return largest_clearance(getattr(problem, "problem", problem))


def _nl_layout(system, nl_index):
    """(pairs [(node, iy, iz)], singles [i]) of the nonlinear DOFs (global indices)."""
    dofs = system.dofs
    by_node: dict = {}
    for i in nl_index:
        node, dof = dofs[int(i)]
        by_node.setdefault(node, {})[dof] = int(i)
    pairs, singles = [], []
    for node, d in by_node.items():
        if "uy" in d and "uz" in d:
            pairs.append((node, d.pop("uy"), d.pop("uz")))
        singles += list(d.values())
    return pairs, singles


def _equilibrium_orbits(hb, lam, X_lin, col) -> list:
    """[(name, X)]: the algebraic forward-whirl equilibria (seed 2.21–2.24) as harmonic
    coefficients, when the problem is the 4-DOF Jeffcott rotor + stator with one ring contact
    (:meth:`JeffcottParameters.from_problem`); else []."""
    from windmill_fe.solvers.equilibria import JeffcottParameters, forward_whirl
    problem = hb.problem
    try:
        params = JeffcottParameters.from_problem(problem)
    except (ValueError, KeyError, AttributeError, IndexError):
        return []
    speed = hb.speed_of(lam)
    if speed <= 0 or hb.nu != 1:
        return []
    contact = next(e for e in problem.elements
                   if getattr(e, "type_name", "") == "ring_contact")
    sysm = hb.system
    rn, sn = int(contact.params["rotor_node"]), int(contact.params["stator_node"])
    idx = (sysm.index(rn, "uy"), sysm.index(rn, "uz"), sysm.index(sn, "uy"),
           sysm.index(sn, "uz"))
    out = []
    for st in forward_whirl(params, speed):
        X = np.zeros_like(X_lin)
        _circular(X, idx[0], idx[1], col, complex(st.rotor))
        _circular(X, idx[2], idx[3], col, complex(st.stator))
        what = "in contact" if st.in_contact else "out of contact"
        out.append((f"the forward-whirl equilibrium {what} (|r_r| = {abs(st.rotor):.6g})", X))
    return out


def _hbm_orbits(hb, lam, n_random, rng, spread, scale, seeded):
    """[(name, X (n, n_h))] of the seeded and random starts for the harmonic balance ``hb``."""
    y_lin = np.asarray(hb.initial_guess(lam), float)
    X_lin = np.asarray(hb.harmonics_of(y_lin, lam))
    ks = list(np.asarray(hb.harmonics).tolist())
    sync = hb.unbalance_harmonics or [hb.nu]
    cols = [ks.index(k) for k in sync if k in ks]
    if not cols:
        return []
    col = cols[0]
    nl = np.asarray(hb.nl_index, np.int64)
    pairs, singles = _nl_layout(hb.system, nl)
    h = _contact_clearance(hb.problem)
    a_lin = float(np.abs(X_lin[nl, col]).max()) if nl.size else 0.0
    s = float(scale) if scale is not None else max(h, a_lin)
    if not s > 0:
        s = 1.0
    out = []
    if seeded:
        out += _equilibrium_orbits(hb, lam, X_lin, col)
        if a_lin > 0 and h > 0:
            for f in GAP_FACTORS:
                X = X_lin.copy()
                X[nl, col] *= f * h / a_lin
                out.append((f"the linear orbit scaled to {f:g} × the clearance", X))
    width = math.log(RANDOM_RANGE) * float(spread)
    for j in range(int(n_random)):
        X = X_lin.copy()
        for _, iy, iz in pairs:
            A = s * math.exp(rng.uniform(-width, width)) * np.exp(2j * np.pi * rng.uniform())
            _circular(X, iy, iz, col, A, backward=rng.uniform() < BACKWARD_SHARE)
        for i in singles:
            X[i, col] = s * math.exp(rng.uniform(-width, width)) * np.exp(
                2j * np.pi * rng.uniform())
        out.append((f"random start {j + 1}", X))
    return out


def _shooting_orbit_hbm(formulation):
    """The harmonic balance of a shooting formulation's physical problem (harmonics 0..5ν) that
    builds its seeded and random orbits, or None (autonomous systems)."""
    if formulation.autonomous:
        return None
    from windmill_fe.solvers.hbm import HarmonicBalance
    kw = {} if formulation.parameter.kind == "speed" else {"speed": formulation.fixed_speed}
    physical = getattr(formulation.problem, "problem", formulation.problem)
    try:
        return HarmonicBalance(physical, 5 * formulation.nu, nu=formulation.nu,
                               parameter=formulation.parameter, **kw)
    except (ValueError, ConvergenceError):
        return None


def start_guesses(formulation, lam: float, n_random: int, *, rng=None, spread: float = 1.0,
                  scale: float | None = None, seeded: bool = True,
                  include_linear: bool = True) -> list:
    """[(name, y0)]: the starts of :func:`multi_start` (module doc) — the linear response,
    the seeds (equilibria, clearance-scaled orbits) and ``n_random`` random orbits, as
    unknowns of ``formulation``. A seed that cannot be built is left out."""
    rng = np.random.default_rng(rng) if not isinstance(rng, np.random.Generator) else rng
    lam = float(lam)
    out = []
    if include_linear:
        out.append(("the linear response", np.asarray(formulation.initial_guess(lam), float)))
    if hasattr(formulation, "pack") and hasattr(formulation, "harmonics_of"):
        for name, X in _hbm_orbits(formulation, lam, n_random, rng, spread, scale, seeded):
            out.append((name, np.asarray(formulation.pack(X), float)))
        return out
    hb = _shooting_orbit_hbm(formulation) if hasattr(formulation, "state_from_solution") \
        else None
    if hb is not None:
        for name, X in _hbm_orbits(hb, lam, n_random, rng, spread, scale, seeded):
            orbit = hb.solution(hb.pack(X), lam, stability=False, _residual_norm=float("nan"))
            out.append((name, np.asarray(formulation.state_from_solution(orbit, lam), float)))
        return out
    for j in range(int(n_random)):
        y = formulation.random_guess(lam, rng, spread, scale)
        out.append((f"random start {j + 1}", np.asarray(y, float)))
    return out


# ============================================================================ search

def multi_start(formulation, lam: float, n_starts: int, *, seed=None, spread: float = 1.0,
                executor=None, scale: float | None = None, tol: float | None = None,
                max_iter: int = 30, stability: bool = True, dedup_tol: float = 1e-5,
                guesses: Sequence[np.ndarray] | None = None,
                sampler: Callable[[np.random.Generator], np.ndarray] | None = None,
                include_linear: bool = True, seeded: bool | None = None,
                homotopy: bool = True) -> Solutions:
    """Distinct periodic solutions at λ from the linear response, the seeds and ``n_starts``
    random starts (module doc).

    Parameters
    ----------
    formulation
        Any PeriodicFormulation (HBM, shooting).
    lam
        The parameter value (e.g. the speed Ω = 7 of the seed's Fig. 4.42).
    n_starts
        Number of random starts (besides the linear guess and the seeds).
    seed
        Seed of the random generator (reproducible starts).
    spread
        Width of the random amplitudes (log-uniform within RANDOM_RANGE**spread of the scale)
        or, for formulations without harmonics, of the random perturbations.
    executor
        Anything with ``submit(fn, *args) -> future`` (concurrent.futures thread or process
        pools, dask.distributed); None runs the starts in turn.
    scale
        Amplitude scale of the random starts (default: the larger of the contact clearance
        and the linear response at the nonlinear DOFs).
    tol, max_iter
        Newton acceptance ‖F‖₂ ≤ tol (default: the formulation's ``default_tol`` or 1e-8) and
        iteration limit per Newton run.
    stability
        Compute the stability of each distinct solution.
    dedup_tol
        Relative distance below which two converged points are the same solution.
    guesses, sampler
        Explicit start vectors, or ``sampler(rng) -> y0`` instead of the default random starts.
    include_linear
        Start from the linear response too.
    seeded
        Add the physically meaningful seeds (default: unless ``guesses``/``sampler`` given).
    homotopy
        Follow the Newton homotopy from a start whose Newton run fails.
    """
    require_formulation(formulation, "multi_start")
    rng = np.random.default_rng(seed)
    lam = float(lam)
    if seeded is None:
        seeded = guesses is None and sampler is None
    if guesses is None and sampler is None:
        named = start_guesses(formulation, lam, int(n_starts), rng=rng, spread=spread,
                              scale=scale, seeded=seeded, include_linear=include_linear)
    else:
        named = start_guesses(formulation, lam, 0, rng=rng, spread=spread, scale=scale,
                              seeded=seeded, include_linear=include_linear)
        if guesses is not None:
            named += [(f"guess {j + 1}", np.asarray(g, float)) for j, g in enumerate(guesses)]
        else:
            named += [(f"sampled start {j + 1}", np.asarray(sampler(rng), float))
                      for j in range(int(n_starts))]
    names = [n for n, _ in named]
    starts = [y for _, y in named]
    if executor is None:
        portable, chunk = formulation, max(len(starts), 1)
    else:
        portable = _Portable(formulation)
        chunk = max(1, math.ceil(len(starts) / (TASKS_PER_WORKER * _n_workers(executor))))
    results, interrupted = _run_chunks(executor, _solve_chunk,
                                       (portable, lam, tol, max_iter, homotopy), starts, chunk)
    tol_accept = float(formulation.default_tol) if tol is None else float(tol)
    distinct, counts, its, found, failures = [], [], [], [], []
    n_done = 0
    for name, r in zip(names, results):
        if r.get("interrupted"):
            continue
        n_done += 1
        if "error" in r:
            failures.append(f"{name}: {r['error']}")
            continue
        y = np.asarray(r["y"], float)
        # checked here, not taken from the worker's word
        res = float(np.linalg.norm(formulation.residual(y, lam)))
        if not (np.isfinite(res) and res <= max(tol_accept, float(r["residual_norm"])) * 10):
            failures.append(f"{name}: the converged point's residual {res:.3e} is above the "
                            f"tolerance {tol_accept:.1e}")
            continue
        for i, d in enumerate(distinct):
            ref = max(float(np.max(np.abs(y))), float(np.max(np.abs(d))), 1.0)
            if float(np.max(np.abs(y - d))) <= dedup_tol * ref:
                counts[i] += 1
                break
        else:
            distinct.append(y)
            counts.append(1)
            its.append(int(r["iterations"]))
            found.append(name)
    sols, stab_interrupted = _solutions(executor, portable, formulation, lam, distinct, its,
                                        stability and not interrupted)
    interrupted = interrupted or stab_interrupted
    for s, y in zip(sols, distinct):
        try:
            s.residual_norm = float(np.linalg.norm(formulation.residual(y, lam)))
        except Exception:  # noqa: BLE001 — keep the solution's own norm
            pass
    order = list(range(len(sols)))
    if sols and sols[0].outputs:
        first = next(iter(sols[0].outputs))
        order.sort(key=lambda i: sols[i].amplitude(first))
    pname = formulation.parameter.name
    if interrupted:
        status = "interrupted"
        message = (f"interrupted at {pname} = {lam:.8g} after {n_done} of {len(starts)} "
                   f"starts: {len(sols)} distinct solutions so far"
                   + (" (stability not computed)" if stability else ""))
    else:
        status = "complete"
        message = (f"{len(sols)} distinct solutions at {pname} = {lam:.8g} from {len(starts)} "
                   f"starts ({len(failures)} did not converge)")
    return Solutions([sols[i] for i in order], [distinct[i] for i in order],
                     [counts[i] for i in order], lam, n_done, len(failures), failures,
                     [found[i] for i in order], status, message)


def _solve_chunk(formulation, lam, tol, max_iter, homotopy, starts):
    """One executor task: :func:`solve_starts` with the chunk of starts last."""
    return solve_starts(formulation, lam, starts, tol, max_iter, homotopy)


def _solutions(executor, portable, formulation, lam, distinct, its, stability):
    """PeriodicSolution of each distinct point (stability in parallel on ``executor``);
    a Ctrl-C during the stability analyses returns the solutions without stability."""
    args = [(portable, lam, y, stability, it) for y, it in zip(distinct, its)]
    try:
        if executor is None or not stability:
            return [_solution_task(formulation, lam, y, stability, it)
                    for _, _, y, _, it in args], False
        futs = [executor.submit(_solution_task, *a) for a in args]
        return [f.result() for f in futs], False
    except KeyboardInterrupt:
        return [_solution_task(formulation, lam, y, False, it) for y, it in
                zip(distinct, its)], True
