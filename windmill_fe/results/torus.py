"""Result types of the two-frequency harmonic balance (:mod:`windmill_fe.solvers.quasi_periodic`):
one quasi-periodic response on the 2-torus (:class:`TorusSolution`) and a continued family of
them (:class:`TorusBranch`).

A torus is q(θ₁, θ₂) = Re Σ_{(k₁, k₂) ∈ I} X_{k₁k₂} e^{i(k₁θ₁ + k₂θ₂)} with θ₁ = ω₁t, θ₂ = ω₂t,
ω₁ = Ω/ν the forcing's fundamental (Ω the reference speed [rad/s]) and ω₂ [rad/s] the second,
incommensurate frequency; the index set I is a half plane (k₂ > 0, or k₂ = 0 and k₁ ≥ 0), so
every line of the response sits at the signed frequency k₁ω₁ + k₂ω₂ [rad/s]. Value types only
(numpy); ``plot`` resolves its drawing function by name (:func:`windmill_fe.results.base.plotting`).
Amplitudes in the model's length unit.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from windmill_fe.results.base import Result, plotting

__all__ = ["TorusSolution", "TorusBranch", "torus_field"]

#: torus grid per direction on which the amplitude envelope is evaluated (at least 4× the
#: largest index |k| + 1 of the solution: the maximum of a trigonometric polynomial sampled
#: that finely is within ~1e-4 relative of its supremum for the smooth tori solved here)
ENVELOPE_GRID = 128


def torus_field(pairs, coefficients, n1: int, n2: int) -> np.ndarray:
    """q(θ₁_i, θ₂_j) (n_dof, n1, n2) on the uniform grid θ = 2π·index/n of the torus with
    index pairs ``pairs`` (n_p, 2) and complex coefficients (n_dof, n_p), by one inverse 2-D
    FFT (numpy.fft.ifft2 of the Hermitian-completed spectrum). n1, n2 must exceed twice the
    largest |k₁|, |k₂| (no aliasing)."""
    pairs = np.asarray(pairs, np.int64).reshape(-1, 2)
    X = np.asarray(coefficients, complex)
    if pairs.size and (2 * np.abs(pairs[:, 0]).max() >= n1 or 2 * np.abs(pairs[:, 1]).max() >= n2):
        raise ValueError(f"torus grid {n1} x {n2} too coarse for indices up to "
                         f"{np.abs(pairs).max(0).tolist()}")
    S = np.zeros((X.shape[0], n1, n2), complex)
    k1, k2 = pairs[:, 0], pairs[:, 1]
    zero = (k1 == 0) & (k2 == 0)
    half = np.where(zero, 1.0, 0.5)
    np.add.at(S, (slice(None), k1 % n1, k2 % n2), X * half)
    nz = ~zero
    np.add.at(S, (slice(None), (-k1[nz]) % n1, (-k2[nz]) % n2), np.conj(X[:, nz]) * 0.5)
    return np.fft.ifft2(S, axes=(1, 2)).real * (n1 * n2)


@dataclass(eq=False)
class TorusSolution(Result):
    """One quasi-periodic response: ``pairs`` (n_p, 2) the index set (k₁, k₂), ``coefficients``
    (n_dof, n_p) complex X on all DOFs of the physical system, at ``parameter`` λ
    (``parameter_name``), reference speed ``speed`` Ω [rad/s], sub-harmonic index ``nu``
    (ω₁ = Ω/ν), second frequency ``omega2`` ω₂ [rad/s]; ``residual_norm`` ‖R‖∞ of the scaled
    two-frequency balance at acceptance, ``iterations`` of its Newton solve, ``outputs`` output
    name → DOF indices (a (uy, uz) pair = radial whirl r = uy + i uz)."""

    parameter: float
    speed: float
    nu: int
    omega2: float
    pairs: np.ndarray
    coefficients: np.ndarray
    residual_norm: float = float("nan")
    iterations: int = 0
    outputs: dict[str, list[int]] = field(default_factory=dict)
    parameter_name: str = "speed"

    _arrays: ClassVar[tuple[str, ...]] = ("pairs", "coefficients")

    @property
    def omega1(self) -> float:
        """ω₁ = Ω/ν [rad/s]."""
        return self.speed / self.nu

    @property
    def rotation_number(self) -> float:
        """ω₂/Ω (the ratio of the torus's two frequencies, in engine orders)."""
        return self.omega2 / self.speed if self.speed else float("nan")

    @property
    def frequencies(self) -> np.ndarray:
        """Signed line frequencies k₁ω₁ + k₂ω₂ [rad/s] of ``pairs``."""
        p = np.asarray(self.pairs, float).reshape(-1, 2)
        return p[:, 0] * self.omega1 + p[:, 1] * self.omega2

    def sample(self, n1: int | None = None, n2: int | None = None) -> np.ndarray:
        """q(θ₁, θ₂) on an n1 × n2 grid of the torus, (n_dof, n1, n2)."""
        n1 = ENVELOPE_GRID if n1 is None else int(n1)
        n2 = ENVELOPE_GRID if n2 is None else int(n2)
        return torus_field(self.pairs, self.coefficients, n1, n2)

    def _output(self, name, q):
        idx = self.outputs[name]
        if len(idx) == 2:
            return np.hypot(q[idx[0]], q[idx[1]])
        return np.abs(q[idx[0]])

    def amplitude(self, name: str) -> float:
        """Maximum radial amplitude of an output over the torus (single DOF: max |q|), on the
        :data:`ENVELOPE_GRID` grid."""
        return float(np.max(self._output(name, self.sample())))

    def amplitudes(self) -> dict[str, float]:
        """{output: maximum amplitude over the torus} (the amplitude envelope's top)."""
        q = self.sample()
        return {name: float(np.max(self._output(name, q))) for name in self.outputs}

    def envelope(self, name: str) -> tuple[float, float]:
        """(min, max) of the output's amplitude over the torus."""
        a = self._output(name, self.sample())
        return float(a.min()), float(a.max())

    def spectrum(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """Spectral lines (frequency [rad/s], amplitude) of an output, by decreasing amplitude.
        A (uy, uz) output: the full spectrum of r = uy + i uz (signed frequencies: forward
        whirl > 0), each line of index (k₁, k₂) split into its ±(k₁ω₁ + k₂ω₂) components; a
        single DOF: |X| at |k₁ω₁ + k₂ω₂| (the (0, 0) line at 0)."""
        idx = self.outputs[name]
        X = np.asarray(self.coefficients, complex)
        w = self.frequencies
        if len(idx) == 2:
            xy, xz = X[idx[0]], X[idx[1]]
            zero = np.all(np.asarray(self.pairs).reshape(-1, 2) == 0, axis=1)
            fwd = np.where(zero, xy + 1j * xz, 0.5 * (xy + 1j * xz))
            bwd = np.where(zero, 0.0, 0.5 * (np.conj(xy) + 1j * np.conj(xz)))
            f = np.concatenate([w, -w[~zero]])
            a = np.abs(np.concatenate([fwd, bwd[~zero]]))
        else:
            f, a = np.abs(w), np.abs(X[idx[0]])
        order = np.argsort(-a, kind="stable")
        return f[order], a[order]

    def poincare(self, n: int = 256) -> np.ndarray:
        """The Poincaré section θ₁ = 0 of the torus (the stroboscopic section once per forcing
        period 2π/ω₁) over n angles θ₂: q(0, θ₂), (n_dof, n)."""
        p = np.asarray(self.pairs).reshape(-1, 2)
        E = np.exp(1j * np.outer(p[:, 1], 2 * np.pi * np.arange(int(n)) / int(n)))
        return (np.asarray(self.coefficients, complex) @ E).real

    def plot(self, kind: str = "poincare", ax=None, output=None, **kw):
        """``kind``: 'poincare' (the section θ₁ = 0 over a sampled trajectory of the torus,
        default) or 'spectrum' (the lines) — :func:`windmill_fe.viz.plots.plot`."""
        plot = plotting('plot')
        return plot(self, kind, output=output, ax=ax, **kw)


@dataclass(eq=False)
class TorusBranch(Result):
    """A continued family of tori (:func:`windmill_fe.solvers.quasi_periodic.continue_torus`).

    Per point (path order): ``parameters`` λ, ``speeds`` Ω [rad/s], ``omega2`` ω₂ [rad/s],
    ``amplitudes`` (n_points, n_outputs) the maximum amplitude over the torus of each output in
    ``output_names``, ``residual_norms`` ‖R‖∞ (scaled), ``coefficients`` (n_points, n_dof, n_p)
    on the index set ``pairs``. ``status`` 'complete' (reached ``target``), 'ds_min' (the step
    fell below its minimum), 'max_points', 'collapsed' (the torus shrank back onto the periodic
    orbit: a Neimark–Sacker point), with ``message``."""

    parameter_name: str
    nu: int
    parameters: np.ndarray
    speeds: np.ndarray
    omega2: np.ndarray
    amplitudes: np.ndarray
    residual_norms: np.ndarray
    pairs: np.ndarray
    coefficients: np.ndarray
    output_names: list[str] = field(default_factory=list)
    outputs: dict[str, list[int]] = field(default_factory=dict)
    status: str = "complete"
    message: str = ""
    target: float = float("nan")

    _arrays: ClassVar[tuple[str, ...]] = ("parameters", "speeds", "omega2", "amplitudes",
                                          "residual_norms", "pairs", "coefficients")

    def __len__(self) -> int:
        return len(np.asarray(self.parameters))

    @property
    def rotation_numbers(self) -> np.ndarray:
        """ω₂/Ω per point."""
        return np.asarray(self.omega2, float) / np.asarray(self.speeds, float)

    def torus(self, i: int) -> TorusSolution:
        """Point ``i`` as a :class:`TorusSolution`."""
        return TorusSolution(parameter=float(self.parameters[i]), speed=float(self.speeds[i]),
                             nu=int(self.nu), omega2=float(self.omega2[i]),
                             pairs=np.asarray(self.pairs), coefficients=self.coefficients[i],
                             residual_norm=float(self.residual_norms[i]),
                             outputs=dict(self.outputs), parameter_name=self.parameter_name)

    def plot(self, kind: str = "envelope", ax=None, output=None, **kw):
        """``kind``: 'envelope' (max amplitude and ω₂/Ω against λ) —
        :func:`windmill_fe.viz.plots.plot`."""
        plot = plotting('plot')
        return plot(self, kind, output=output, ax=ax, **kw)
