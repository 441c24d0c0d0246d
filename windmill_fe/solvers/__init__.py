"""Periodic-response and time-domain solvers; each consumes a NonlinearProblem.

The main entry points are re-exported here and imported lazily on first use (PEP 562), so
``import windmill_fe.solvers`` (or any one solver module) does not load the others::

    from windmill_fe.solvers import HarmonicBalance, continue_branch, hill_stability

=========================  ==========================================================
time marching              integrate, sweep, TimeHistory
harmonic balance           HarmonicBalance
shooting                   Shooting, floquet_stable
formulation contract       PeriodicFormulation, Parameter, SolveStatus (solvers.base);
                           formulation(name) (solvers.methods: entry-point plugins)
Newton at fixed λ          solve_point, newton_homotopy
continuation               continue_branch, Branch, ContinuationWarning
stability (Hill)           hill_stability, HillResult
multiple solutions         multi_start, Solutions
quasi-periodic (tori)      QuasiPeriodicBalance, quasi_periodic_from_neimark_sacker,
                           continue_torus
algebraic equilibria       JeffcottParameters, forward_whirl, forward_whirl_branch,
                           backward_whirl, backward_whirl_at
=========================  ==========================================================
"""
from importlib import import_module

from windmill_fe.solvers.base import Parameter, PeriodicFormulation, PeriodicSolution, SolveStatus

#: public name -> submodule that defines it
_LAZY = {
    "integrate": "time", "sweep": "time", "TimeHistory": "time",
    "HarmonicBalance": "hbm",
    "Shooting": "shooting", "floquet_stable": "shooting",
    "continue_branch": "continuation", "Branch": "continuation",
    "solve_point": "newton", "newton_homotopy": "newton",
    "ContinuationWarning": "continuation",
    "hill_stability": "stability", "HillResult": "stability",
    "multi_start": "search", "Solutions": "search",
    "JeffcottParameters": "equilibria", "forward_whirl": "equilibria",
    "forward_whirl_branch": "equilibria", "backward_whirl": "equilibria",
    "backward_whirl_at": "equilibria",
    "QuasiPeriodicBalance": "quasi_periodic",
    "quasi_periodic_from_neimark_sacker": "torus_continuation",
    "continue_torus": "torus_continuation",
}

__all__ = ["Parameter", "PeriodicFormulation", "PeriodicSolution", "SolveStatus", *_LAZY]


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f".{module}", __name__), name)
    globals()[name] = value     # later look-ups skip __getattr__
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))
