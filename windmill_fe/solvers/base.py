"""What every periodic-response solver shares.

A periodic solution is a root of F(y, λ) = 0 (seed 3.18). HBM's residual (3.11) and shooting's
(3.8) both implement :class:`PeriodicFormulation`; continuation follows either along λ with the
same predictor, corrector, step control and event detection. λ is described by a
:class:`Parameter`: usually the reference spool speed, but any model parameter works.

Period convention: T = 2πν/Ω for sub-harmonic index ν (frequencies kΩ/ν, seed 3.9).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, ClassVar, Protocol, runtime_checkable

import numpy as np

from windmill_fe.results.periodic import PeriodicSolution  # noqa: F401 (re-exported)

from windmill_fe.results import Result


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


@runtime_checkable
class PeriodicFormulation(Protocol):
    """The root-finding shape shared by HBM and shooting.

    ``residual(y, lam)`` -> (n,); ``jacobian(y, lam)`` -> (∂R/∂y (n, n) dense or sparse,
    ∂R/∂λ (n,)); ``solution(y, lam)`` -> :class:`PeriodicSolution` (with stability filled in
    when ``stability=True``); ``initial_guess(lam)`` -> y0 (e.g. the linear response).
    """

    n_unknowns: int
    parameter: Parameter

    def residual(self, y: np.ndarray, lam: float) -> np.ndarray: ...

    def jacobian(self, y: np.ndarray, lam: float) -> tuple[Any, np.ndarray]: ...

    def solution(self, y: np.ndarray, lam: float, stability: bool = True) -> "PeriodicSolution": ...

    def initial_guess(self, lam: float) -> np.ndarray: ...


