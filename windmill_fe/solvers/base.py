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

from ..results import Result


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


@dataclass(eq=False)
class PeriodicSolution(Result):
    """One periodic solution.

    ``t`` (n_t,) samples of one period T = 2πν/Ω [s]; ``q`` (n_dof, n_t) displacements at all
    DOFs of the (physical) system; ``harmonics`` (n_dof, n_h) complex coefficients at
    frequencies ``frequencies`` [rad/s] when the method is spectral; ``stable`` and the Floquet
    ``multipliers`` (or Hill exponents in ``exponents``); ``residual_norm`` of the accepted
    point; ``outputs`` maps output names to DOF indices (a (uy, uz) pair = radial whirl).
    """

    parameter: float
    speed: float
    nu: int
    method: str
    t: np.ndarray
    q: np.ndarray
    harmonics: np.ndarray | None = None
    frequencies: np.ndarray | None = None
    stable: bool | None = None
    multipliers: np.ndarray | None = None
    exponents: np.ndarray | None = None
    residual_norm: float = float("nan")
    iterations: int = 0
    outputs: dict[str, list[int]] = field(default_factory=dict)
    parameter_name: str = "speed"

    _arrays: ClassVar[tuple[str, ...]] = ("t", "q", "harmonics", "frequencies", "multipliers",
                                          "exponents")

    @property
    def period(self) -> float:
        return 2 * np.pi * self.nu / self.speed if self.speed else float("nan")

    def state_at(self, t=0.0) -> tuple[np.ndarray, np.ndarray]:
        """(q, q') at time(s) ``t`` [s] from the Fourier series of the orbit — the harmonics
        when the method is spectral, else the rFFT of the samples: (n_dof,) each for a scalar
        t, (n_dof, n_t) for an array (e.g. an initial state for time marching or shooting)."""
        if self.harmonics is not None and self.frequencies is not None:
            X = np.asarray(self.harmonics, complex)
            w = np.asarray(self.frequencies, float)
        else:
            nt = self.q.shape[1]
            X = np.fft.rfft(self.q, axis=1) / nt
            X[:, 1:] *= 2
            if nt % 2 == 0:
                X[:, -1] /= 2
            w = 2 * np.pi * np.arange(X.shape[1]) / self.period
        E = np.exp(1j * np.multiply.outer(w, np.asarray(t, float)))
        return np.real(np.tensordot(X, E, 1)), np.real(np.tensordot(X * (1j * w), E, 1))

    def radial(self, name: str) -> np.ndarray:
        """Radial displacement |uy + i uz| over the period for a (uy, uz) output."""
        idx = self.outputs[name]
        if len(idx) != 2:
            raise ValueError(f"output {name!r} is not a radial (uy, uz) pair")
        return np.hypot(self.q[idx[0]], self.q[idx[1]])

    def amplitude(self, name: str) -> float:
        """Maximum radial amplitude of an output over the period (single DOF: max |q|)."""
        idx = self.outputs[name]
        if len(idx) == 2:
            return float(np.max(self.radial(name)))
        return float(np.max(np.abs(self.q[idx[0]])))

    def amplitudes(self) -> dict[str, float]:
        return {name: self.amplitude(name) for name in self.outputs}

    def plot(self, kind: str = "orbit", ax=None, output=None, **kw):
        """``kind``: 'orbit' (uy vs uz over the period with the 1/rev strobe, the default),
        'spectrum' (full spectrum), 'multipliers' (Floquet multipliers), 'compass' / 'depth'
        (force phasors / contact penetration; pass ``problem=``) —
        :func:`windmill_fe.viz.plots.plot`."""
        from ..viz.plots import plot
        return plot(self, kind, output=output, ax=ax, **kw)
