"""Periodic-response and time-domain solvers; each consumes a NonlinearProblem."""
from .base import Parameter, PeriodicFormulation, PeriodicSolution

__all__ = ["Parameter", "PeriodicFormulation", "PeriodicSolution"]
