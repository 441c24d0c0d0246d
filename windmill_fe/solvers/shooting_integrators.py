"""The batched integrators of the shooting map (:class:`windmill_fe.solvers.shooting.Shooting`,
seed 3.7–3.8): the first-order field g(τ, x) of every column of a batch of start states (arcs,
perturbed trajectories, neighbouring speeds; :func:`windmill_fe.problem.first_order.evaluate_batch`)
integrated over normalised time σ ∈ [0, span] together with the variational equations
Φ' = T J Φ, Φ(0) = I of the first ``n_var`` columns:

- :func:`integrate_radau_iia`: fixed-step 3-stage Radau IIA (order 5, L-stable, stiffly
  accurate), stage equations by Newton with the exact stage Jacobians, Φ the exact derivative of
  the discrete map;
- :func:`integrate_adaptive`: any SciPy ``solve_ivp`` method (the implicit ones given the
  block-diagonal Jacobian of the batch).

Time is normalised, τ = t/T, so dx/dτ = T g(Tτ, x) and the spool angle is φ = 2πντ (forced) or
φ = Ω T τ (autonomous).
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
from scipy.integrate import solve_ivp

from windmill_fe.errors import ConvergenceError
from windmill_fe.problem.first_order import evaluate_batch

__all__ = ["SCIPY_METHODS", "FIXED_METHODS", "IMPLICIT_METHODS", "RADAU_A", "RADAU_C",
           "RADAU_EXTRAP", "integrate_adaptive", "integrate_radau_iia"]

#: SciPy ``solve_ivp`` methods (adaptive)
SCIPY_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
#: fixed-step methods
FIXED_METHODS = ("radau_iia",)
_S6 = math.sqrt(6.0)
#: 3-stage Radau IIA (order 5): nodes c and coefficients A
RADAU_C = np.array([(4 - _S6) / 10, (4 + _S6) / 10, 1.0])
RADAU_A = np.array([[(88 - 7 * _S6) / 360, (296 - 169 * _S6) / 1800, (-2 + 3 * _S6) / 225],
                     [(296 + 169 * _S6) / 1800, (88 + 7 * _S6) / 360, (-2 - 3 * _S6) / 225],
                     [(16 - _S6) / 36, (16 + _S6) / 36, 1.0 / 9.0]])


def _extrapolation_matrix():
    """L with P(1 + c_j) = Σ_i L_ji Z_i for the cubic P through (0, 0), (c_i, Z_i)."""
    nodes = np.concatenate([[0.0], RADAU_C])
    L = np.zeros((3, 3))
    for j, x in enumerate(1.0 + RADAU_C):
        for i in range(1, 4):
            others = [nodes[m] for m in range(4) if m != i]
            L[j, i - 1] = np.prod([(x - o) / (nodes[i] - o) for o in others])
    return L


#: stage values of the next step from the collocation polynomial of the last one
RADAU_EXTRAP = _extrapolation_matrix()
#: the implicit SciPy methods (given the block-diagonal Jacobian of the batch)
IMPLICIT_METHODS = ("Radau", "BDF", "LSODA")


def integrate_adaptive(kernels, kidx, periods, X0, n_var, span, tau0, *, nu, autonomous, method,
                       rtol, atol, max_step, t_eval=None, tally=None):
    """Integrate the batch X0 (k, N) over local time σ ∈ [0, span] (τ = τ0 + σ); column j on
    kernel kidx[j] with period periods[j]; the first n_var columns carry Φ (N × N).
    ``method`` one of SCIPY_METHODS with ``rtol``, ``atol`` (of the states; the columns of Φ get
    ``rtol``) and ``max_step``; ``nu`` the sub-harmonic index (φ = 2πντ), ``autonomous``: φ =
    Ω T τ. ``tally(nfev)`` is told the number of right-hand sides evaluated, also when the
    integration fails (ConvergenceError).
    Returns (X_end (k, N), Φ_end (n_var, N, N), samples (k, N, n_eval) or None, nfev)."""
    k, N = X0.shape
    count = [0]
    auto = autonomous
    speeds = np.array([kk.speed for kk in kernels])[kidx]

    def phases(s):
        tau = tau0 + s
        if auto:  # φ = Ω t = Ω T τ
            return speeds * periods * tau
        return 2 * np.pi * nu * tau

    def fun(s, z):
        count[0] += 1
        X = z[:k * N].reshape(k, N)
        g, J = evaluate_batch(kernels, kidx, phases(s), X, n_var)
        out = (g * periods[:, None]).ravel()
        if not n_var:
            return out
        P = z[k * N:].reshape(n_var, N, N)
        dP = (periods[:n_var, None, None] * J) @ P
        return np.concatenate([out, dP.ravel()])

    z0 = X0.ravel()
    if n_var:
        z0 = np.concatenate([z0, np.broadcast_to(np.eye(N), (n_var, N, N)).ravel()])
    atols = np.full(z0.shape, rtol)
    atols[:k * N] = atol
    kw = {}
    if method in IMPLICIT_METHODS:
        def jac(s, z):
            X = z[:k * N].reshape(k, N)
            _, J = evaluate_batch(kernels, kidx, phases(s), X, k)
            blocks = [sp.csr_matrix(periods[j] * J[j]) for j in range(k)]
            eye = sp.identity(N, format="csr")
            blocks += [sp.kron(sp.csr_matrix(periods[j] * J[j]), eye, format="csr")
                       for j in range(n_var)]
            return sp.block_diag(blocks, format="csc")
        kw["jac"] = jac
    sol = solve_ivp(fun, (0.0, span), z0, method=method, rtol=rtol, atol=atols,
                    t_eval=t_eval, max_step=max_step, **kw)
    if tally is not None:
        tally(count[0])
    if sol.status != 0:
        raise ConvergenceError(f"time integration failed: {sol.message}",
                               f"shooting at Ω = {kernels[0].speed:.6g}")
    zT = sol.y[:, -1] if t_eval is None or t_eval[-1] == span else None
    if zT is None:
        raise RuntimeError("t_eval must end at the arc end")
    XT = zT[:k * N].reshape(k, N)
    PT = zT[k * N:].reshape(n_var, N, N) if n_var else None
    samples = sol.y[:k * N].reshape(k, N, -1) if t_eval is not None else None
    return XT, PT, samples, count[0]


def integrate_radau_iia(kernels, kidx, periods, X0, n_var, span, tau0, *, nu, autonomous,
                        steps_per_period, steps, max_split_depth, max_splits_per_step,
                        n_out=False, n_steps=None):
    """Fixed-step 3-stage Radau IIA (order 5, L-stable, stiffly accurate) over σ ∈ [0, span]
    in ceil(``steps_per_period``·span) equal steps, batched over the columns of X0 (k, N). The stage
    equations are solved by Newton with the exact stage Jacobians (one element evaluation per
    iteration for all columns and stages); the sensitivity Φ of the first n_var columns is
    the exact derivative of the discrete map (the same matrix as Newton's, at the converged
    stages). A step whose Newton iteration does not converge is split in two (recursively,
    at most ``max_split_depth`` levels and ``max_splits_per_step`` splits per step of the
    integration in all: a contact too stiff for the step, e.g. k_c = 1e6 on the 4-DOF rotor
    at 128 steps, otherwise cost minutes per trajectory — it is a ConvergenceError).
    Returns (X_end, Φ_end, samples (k, N, n_steps + 1) if n_out, element evaluations)."""
    k, N = X0.shape
    auto = autonomous
    if n_steps is None:
        n_steps = max(1, int(math.ceil(steps_per_period * span)))
    h0 = span / n_steps
    A, c = RADAU_A, RADAU_C
    speeds = np.array([kk.speed for kk in kernels])[kidx]
    kidx3 = np.repeat(kidx, 3)
    per3 = np.repeat(periods, 3)
    tau03 = np.repeat(tau0, 3)
    count = [0]
    splits = [0]
    max_splits = max_splits_per_step * n_steps

    def phases(s, tz):
        if auto:
            return np.repeat(speeds * periods, 3 if tz is tau03 else 1) * (tz + s)
        return 2 * np.pi * nu * (tz + s)

    def field(s_arr, X, tz, kk, per, n_jac):
        count[0] += 1
        phi = phases(s_arr, tz)
        g, J = evaluate_batch(kernels, kk, phi, X, n_jac)
        g = g * per[:, None]
        if J is not None:
            J = J * per[:n_jac, None, None]
        return g, J

    X = X0.copy()
    S = np.broadcast_to(np.eye(N), (n_var, N, N)).copy() if n_var else None
    f_n, _ = field(np.zeros(k), X, tau0, kidx, periods, 0)
    samples = [X.copy()] if n_out else None
    eye3 = np.eye(3 * N)
    tol = 1e-13

    def step(s0, h, X, f_n, S, depth=0, Zp=None):
        if Zp is None:
            Z = (c[None, :, None] * h) * f_n[:, None, :]
        else:  # extrapolated collocation polynomial of the previous (equal) step
            Z = np.einsum("ij,kjn->kin", RADAU_EXTRAP, Zp) - Zp[:, 2:3, :]
        scale = 1.0 + np.max(np.abs(X))
        conv = False
        for it in range(10):
            Xs = (X[:, None, :] + Z).reshape(3 * k, N)
            sarr = s0 + np.tile(c * h, k)
            F, J = field(sarr, Xs, tau03, kidx3, per3, 3 * k)
            F = F.reshape(k, 3, N)
            J = J.reshape(k, 3, N, N)
            G = Z - h * np.einsum("ij,kjn->kin", A, F)
            err = np.max(np.abs(G))
            if not np.isfinite(err):
                break
            if err <= tol * scale and it > 0:
                conv = True
                break
            W = eye3[None] - h * np.einsum("ij,kjab->kiajb", A, J).reshape(k, 3 * N, 3 * N)
            try:
                dZ = np.linalg.solve(W, -G.reshape(k, 3 * N, 1))[:, :, 0]
            except np.linalg.LinAlgError:
                break
            Z = Z + dZ.reshape(k, 3, N)
            if np.max(np.abs(dZ)) <= tol * scale:
                # one more evaluation below gives the Jacobians at the converged stages
                continue
        if not conv:
            if depth >= max_split_depth:
                raise ConvergenceError("Radau IIA stage equations did not converge",
                                       f"shooting at Ω = {kernels[0].speed:.6g}")
            splits[0] += 1
            if splits[0] > max_splits:
                raise ConvergenceError(
                    f"Radau IIA stage equations did not converge on more than "
                    f"{max_splits} step halvings of {n_steps} steps (the system is too "
                    f"stiff for steps = {steps} per revolution, e.g. a stiff contact: "
                    "raise --steps, or use --method hbm)",
                    f"shooting at Ω = {kernels[0].speed:.6g}")
            X1, f1, S1, _ = step(s0, h / 2, X, f_n, S, depth + 1)
            return step(s0 + h / 2, h / 2, X1, f1, S1, depth + 1)
        Xn = X + Z[:, 2, :]
        Sn = None
        if n_var:
            Jv = J[:n_var]
            W = eye3[None] - h * np.einsum("ij,kjab->kiajb", A, Jv).reshape(
                n_var, 3 * N, 3 * N)
            JS = np.einsum("kjab,kbc->kjac", Jv, S)  # J_j S, (n_var, 3, N, N)
            rhs = h * np.einsum("ij,kjac->kiac", A, JS).reshape(n_var, 3 * N, N)
            Y = np.linalg.solve(W, rhs)
            Sn = S + Y[:, 2 * N:, :]
        return Xn, F[:, 2, :], Sn, (Z if depth == 0 else None)

    Zp = None
    for i in range(n_steps):
        X, f_n, S, Zp = step(i * h0, h0, X, f_n, S, 0, Zp)
        if n_out:
            samples.append(X.copy())
    smp = np.stack(samples, axis=2) if n_out else None
    return X, S, smp, count[0]
