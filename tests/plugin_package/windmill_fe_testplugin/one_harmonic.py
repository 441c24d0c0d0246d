"""A third-party periodic formulation, written against the docstrings of
:class:`windmill_fe.solvers.base.PeriodicFormulation` alone: a one-harmonic balance on every DOF
with its own Floquet stability (docs/extending.md, "A third-party periodic formulation").

Unknowns y = [a; b] (2n values): q(t) = a cos θ + b sin θ, θ = Ωt, ν = 1, λ = the speed Ω
[rad/s]. Residual (the k = 1 balance of M q̈ + D q̇ + K q = f_u(t) + f_nl(q, q̇), D = C + ΩG)::

    R = [[K − Ω²M, ΩD], [−ΩD, K − Ω²M]] [a; b] − [Re F; −Im F] − [F_c; F_s]

with F the unbalance amplitude (f_u = Re F e^{iθ}, one spool of ratio 1) and F_c, F_s the
cos/sin coefficients of the nonlinear force sampled on N angles (alternating frequency/time,
one vectorized element call). ∂R/∂y is analytic through the AFT, ∂R/∂Ω a central difference.

Stability: the monodromy matrix of the linearised first-order system
x' = A(t) x, A = [[0, I], [−M⁻¹(K − ∂f/∂q), −M⁻¹(D − ∂f/∂v)]], over one period by the
fourth-order Magnus scheme on N steps (two Gauss points per step, every Jacobian in one element
call, the N step exponentials by one batched expm, their product by pairwise reduction); stable
when every multiplier has |μ| < 1 + 1e-6. Needs a nonsingular mass matrix.
"""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from windmill_fe.solvers.base import Parameter, PeriodicFormulation, PeriodicSolution

__all__ = ["OneHarmonicBalance"]


class OneHarmonicBalance(PeriodicFormulation):
    """One-harmonic balance of a NonlinearProblem, continued in the speed: ``n_time`` AFT
    samples and ``n_steps`` Magnus steps per period. Built like the shipped formulations,
    ``OneHarmonicBalance(problem, nu=1, parameter=None, **options)``; only ν = 1 and the speed
    as λ."""

    method_name = "one_harmonic"
    default_tol = 1e-9          # ‖R‖₂ [N]: the residual is in physical units

    def __init__(self, problem, nu: int = 1, parameter: Parameter | None = None, *,
                 n_time: int = 64, n_steps: int = 256):
        if nu != 1:
            raise ValueError(f"one_harmonic: only nu = 1 (the synchronous harmonic), got {nu}")
        if parameter is not None and parameter.kind != "speed":
            raise ValueError(f"one_harmonic: only the speed as parameter, got {parameter.name}")
        self.problem = problem
        self.parameter = Parameter.speed()
        self.system = problem.system
        self.n = self.system.n
        self.n_unknowns = 2 * self.n
        self.nl = np.asarray(problem.nl_index, int)
        self.theta = 2 * np.pi * np.arange(n_time) / n_time
        self.n_steps = int(n_steps)

    # ------------------------------------------------------------------ pieces
    def _linear(self, speed):
        M, C, K, G = (np.asarray(A.todense()) for A in self.system.matrices_at(speed))
        return M, C + speed * G, K

    def _samples(self, y, speed, theta):
        """q, v on the nonlinear DOFs at angles θ, and the element forces/Jacobians there."""
        a, b = y[:self.n, None], y[self.n:, None]
        c, s = np.cos(theta), np.sin(theta)
        q = a * c + b * s
        v = speed * (b * c - a * s)
        f, Ju, Jv = self.problem.evaluate_nl(q[self.nl], v[self.nl], theta, jacobian=True,
                                             speed=speed)
        return f, Ju, Jv

    def _residual_and_jacobian(self, y, speed):
        y = np.asarray(y, float)
        n, nl, N = self.n, self.nl, self.theta.size
        M, D, K = self._linear(speed)
        P, Q = K - speed ** 2 * M, speed * D
        L = np.block([[P, Q], [-Q, P]])
        F = self.system.unbalance_amplitude(speed)
        R = L @ y - np.concatenate([F.real, -F.imag])
        J = L.copy()
        if nl.size:
            f, Ju, Jv = self._samples(y, speed, self.theta)
            c, s = np.cos(self.theta), np.sin(self.theta)
            w = 2.0 / N
            R[nl] -= w * f @ c
            R[n + nl] -= w * f @ s
            # ∂q/∂a = cos θ, ∂q/∂b = sin θ; ∂v/∂a = −Ω sin θ, ∂v/∂b = Ω cos θ
            da = Ju * c - speed * Jv * s
            db = Ju * s + speed * Jv * c
            for rows, proj in ((nl, c), (n + nl, s)):
                J[np.ix_(rows, nl)] -= w * da @ proj
                J[np.ix_(rows, n + nl)] -= w * db @ proj
        return R, J

    # ------------------------------------------------------------------ required
    def residual(self, y, lam):
        return self._residual_and_jacobian(y, float(lam))[0]

    def jacobian(self, y, lam):
        lam = float(lam)
        h = 1e-6 * max(1.0, abs(lam))
        dR = (self.residual(y, lam + h) - self.residual(y, lam - h)) / (2 * h)
        return self._residual_and_jacobian(y, lam)[1], dR

    def initial_guess(self, lam):
        speed = float(lam)
        M, D, K = self._linear(speed)
        X = np.linalg.solve(K - speed ** 2 * M + 1j * speed * D,
                            self.system.unbalance_amplitude(speed))
        return np.concatenate([X.real, -X.imag])        # X = a − i b

    def solution(self, y, lam, stability=True, iterations=0):
        speed = float(lam)
        y = np.asarray(y, float)
        a, b = y[:self.n], y[self.n:]
        q = a[:, None] * np.cos(self.theta) + b[:, None] * np.sin(self.theta)
        mult = self.multipliers(y, speed) if stability else None
        stable = None if mult is None else bool(np.max(np.abs(mult)) < 1 + 1e-6)
        return PeriodicSolution(
            parameter=speed, speed=speed, nu=1, method=self.method_name,
            t=self.theta / speed, q=q, harmonics=(a - 1j * b)[:, None],
            frequencies=np.array([speed]), stable=stable, multipliers=mult,
            residual_norm=float(np.linalg.norm(self.residual(y, speed))),
            iterations=int(iterations),
            outputs={k: list(v) for k, v in self.system.outputs.items()},
            parameter_name=self.parameter.name)

    # ------------------------------------------------------------------ stability
    def multipliers(self, y, speed):
        """Floquet multipliers: eigenvalues of the monodromy matrix (module doc)."""
        n, N = self.n, self.n_steps
        T = 2 * np.pi / speed
        h = T / N
        g = np.array([0.5 - np.sqrt(3) / 6, 0.5 + np.sqrt(3) / 6])
        t = (np.arange(N)[:, None] + g[None, :]).ravel() * h            # (2N,) Gauss points
        M, D, K = self._linear(speed)
        Kt = np.broadcast_to(K, (t.size, n, n)).copy()
        Dt = np.broadcast_to(D, (t.size, n, n)).copy()
        if self.nl.size:
            _, Ju, Jv = self._samples(np.asarray(y, float), speed, speed * t)
            idx = np.ix_(np.arange(t.size), self.nl, self.nl)
            Kt[idx] -= Ju.transpose(2, 0, 1)
            Dt[idx] -= Jv.transpose(2, 0, 1)
        Minv = np.linalg.inv(M)
        A = np.zeros((t.size, 2 * n, 2 * n))
        A[:, :n, n:] = np.eye(n)
        A[:, n:, :n] = -Minv @ Kt
        A[:, n:, n:] = -Minv @ Dt
        A1, A2 = A[0::2], A[1::2]
        Om = 0.5 * h * (A1 + A2) + (np.sqrt(3) / 12) * h * h * (A2 @ A1 - A1 @ A2)
        E = sla.expm(Om)                                   # (N, 2n, 2n), step by step
        while E.shape[0] > 1:                              # Φ = E_{N−1} ⋯ E_1 E_0
            if E.shape[0] % 2:
                E = np.concatenate([E[:-2], (E[-1] @ E[-2])[None]])
            E = E[1::2] @ E[0::2]
        return np.linalg.eigvals(E[0])
