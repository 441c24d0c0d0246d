"""First-order form of a (reduced) NonlinearProblem for the shooting method (seed 3.7):
x = [q; v_a] (all displacements and the velocities of the DOFs with mass), x' = g(t, x), with
the velocities of damped massless DOFs (the seed's γ_m = 0 stator) solved from their first-order
equations. :class:`StateSpace` holds one constant speed's matrices; :func:`evaluate_batch` gives g
and ∂g/∂x on a batch of states spread over several such kernels in one element evaluation —
the right-hand side of :mod:`windmill_fe.solvers.shooting`'s batched integrators and of the
monodromy route of :mod:`windmill_fe.solvers.stability`. :func:`first_order_jacobian` is the
block elimination of ∂g/∂x shared with the time-domain form of one state along a speed law
(:meth:`ReducedProblem.rhs <windmill_fe.problem.reduced.ReducedProblem.rhs>`, which
:meth:`NonlinearProblem.rhs <windmill_fe.problem.nonlinear.NonlinearProblem.rhs>` calls on the
identity basis).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from windmill_fe.errors import ConvergenceError, ModelError, Problem
from windmill_fe.system.linalg import as_dense

__all__ = ["StateSpace", "evaluate_batch", "first_order_jacobian"]


class StateSpace:
    """First-order form x' = g(t, x), x = [q; v_a], of a (reduced) NonlinearProblem at one
    constant reference speed, evaluated on batches of states (batch first: X (k, N)).

    ``problem`` is a :class:`~windmill_fe.problem.nonlinear.NonlinearProblem` or a
    :class:`~windmill_fe.problem.reduced.ReducedProblem` (generalized coordinates; the nonlinear
    elements see Φ_nl q). Dense matrices: the first-order form is meant for small or reduced
    systems.
    """

    def __init__(self, problem, speed: float):
        self.problem = problem
        self.speed = float(speed)
        sysm = problem.system
        M, C, K, G = sysm.matrices_at(self.speed)
        M, C, K = as_dense(M), as_dense(C), as_dense(K)
        G = as_dense(G if G is not None else sysm.G_total())
        D = C + self.speed * G
        n = M.shape[0]
        self.n = n
        b = np.flatnonzero(np.all(M == 0.0, axis=1))
        a = np.setdiff1d(np.arange(n), b)
        self.a, self.b = a, b
        self.na = len(a)
        self.N = n + self.na
        if b.size and np.any(M[np.ix_(a, b)] != 0.0):
            raise ModelError([Problem("a massless DOF is coupled through the mass matrix to a "
                                      "DOF with mass: no first-order form", path="elements")])
        self.M, self.D, self.K = M, D, K
        self.Minv = np.linalg.inv(M[np.ix_(a, a)]) if self.na else np.zeros((0, 0))
        if b.size:
            Dbb = D[np.ix_(b, b)]
            if np.linalg.cond(Dbb) > 1e13:
                raise ValueError(
                    "massless DOFs without damping (zero rows of M and of C + ΩG): the "
                    "first-order form is a differential-algebraic system that shooting does not "
                    "integrate; condense them (windmill_fe.system.reduction.guyan) or give them damping "
                    "or mass")
            self.Dbb_inv = np.linalg.inv(Dbb)
        # nonlinear DOFs: q_nl = B q (selection for a physical problem, Φ_nl for a reduced one)
        if hasattr(problem, "nl_basis"):
            self.B = as_dense(problem.nl_basis)
        else:
            nl = np.asarray(problem.nl_index, int)
            self.B = np.zeros((len(nl), n))
            self.B[np.arange(len(nl)), nl] = 1.0
        self.n_nl = self.B.shape[0]
        f0 = getattr(sysm, "f0", None)
        self.f0 = np.zeros(n) if f0 is None else np.asarray(f0, float).ravel()
        self.sysm = sysm
        self.has_f0 = bool(np.any(self.f0))

        self._setup_forcing()
        # index helpers
        self.nl_sel = None  # physical problem: q_nl = q[nl_sel]
        if not hasattr(problem, "nl_basis"):
            self.nl_sel = np.asarray(problem.nl_index, int)
        self.Dab = D[np.ix_(a, b)] if b.size else None
        self.Dbb = D[np.ix_(b, b)] if b.size else None
        self.DaT = D[:, a].T.copy()
        self.KT = K.T.copy()
        self.MinvT = self.Minv.T.copy()

    # ------------------------------------------------------------------ forcing
    def _setup_forcing(self):
        """f_u(φ) = Σ_r Re(F_r e^{i r φ}) at this constant speed (per spool ratio r), from the
        system's unbalances; checked against ``unbalance_force``, else that is called as is."""
        sysm = self.sysm
        base = getattr(sysm, "system", sysm)  # a ReducedSystem wraps the physical system
        unb = getattr(base, "unbalances", None)
        self._harm = None
        if unb is None:
            return
        harm = {r: np.asarray(base.unbalance_amplitude(self.speed, ratio=r))
                for r in dict.fromkeys(float(u.ratio) for u in unb)}
        if base is not sysm:  # project onto the generalized coordinates
            harm = {r: np.asarray(sysm.project(F.real)) + 1j * np.asarray(sysm.project(F.imag))
                    for r, F in harm.items()}
        self._harm = [(r, F) for r, F in harm.items() if np.any(F)]
        phi = np.array([0.37, 2.1])
        ref = np.asarray(sysm.unbalance_force(phi, self.speed, 0.0)).T
        if not np.allclose(self._external_harm(phi), ref, rtol=1e-12,
                           atol=1e-12 * (1 + np.abs(ref).max())):
            self._harm = None  # an unbalance model this shortcut does not know

    def _external_harm(self, phi):
        f = np.zeros((len(phi), self.n))
        for r, F in self._harm:
            e = np.exp(1j * r * phi)
            f += np.real(e[:, None] * F[None, :])
        return f

    def external(self, phi: np.ndarray, speed: float | None = None) -> np.ndarray:
        """f_u(φ, Ω) + f_0 at this kernel's constant speed, (k, n)."""
        phi = np.atleast_1d(np.asarray(phi, float))
        if self._harm is not None:
            f = self._external_harm(phi)
        else:
            f = np.asarray(self.sysm.unbalance_force(phi, self.speed, 0.0)).T
        if self.has_f0:
            f = f + self.f0[None, :]
        return f

    def state(self, q, v) -> np.ndarray:
        """[q; v_a] from full q, v (n,) or (n, k) -> (N,) or (N, k)."""
        q, v = np.asarray(q, float), np.asarray(v, float)
        return np.concatenate([q, v[self.a]], axis=0)

    def to_nl(self, x):
        """Nonlinear-DOF values of generalized vectors x (k, n) -> (n_nl, k)."""
        if self.nl_sel is not None:
            return x[:, self.nl_sel].T
        return self.B @ x.T

    def gen_force(self, f):
        """Generalized force of nonlinear-DOF forces f (n_nl, k) -> (k, n)."""
        if self.nl_sel is not None:
            out = np.zeros((f.shape[1], self.n))
            out[:, self.nl_sel] = f.T
            return out
        return f.T @ self.B

    def gen_jac(self, J):
        """Generalized Jacobian Bᵀ J B of (n_nl, n_nl, k) -> (k, n, n)."""
        Jk = J.transpose(2, 0, 1)
        if self.nl_sel is not None:
            out = np.zeros((J.shape[2], self.n, self.n))
            s = self.nl_sel
            out[:, s[:, None], s[None, :]] = Jk
            return out
        return self.B.T[None] @ Jk @ self.B[None]


def _groups(kidx, n_kernels):
    """Contiguous column slices per kernel (kidx must be non-decreasing)."""
    if n_kernels == 1:
        return [(0, slice(0, len(kidx)))]
    out = []
    for i in range(n_kernels):
        lo, hi = np.searchsorted(kidx, i, "left"), np.searchsorted(kidx, i, "right")
        if hi > lo:
            out.append((i, slice(int(lo), int(hi))))
    return out


def evaluate_batch(kernels: Sequence[StateSpace], kidx: np.ndarray, phi: np.ndarray,
                   X: np.ndarray, n_jac: int = 0, speeds=None):
    """Vector field g (k, N) for states X (k, N) at spool angles φ (k,), column j on kernel
    ``kernels[kidx[j]]`` (same problem, other speeds; kidx non-decreasing), and the Jacobians
    ∂g/∂x (n_jac, N, N) of the first ``n_jac`` columns. One element evaluation for all columns
    (plus Newton iterations for massless DOFs with velocity-dependent forces)."""
    k0 = kernels[0]
    n, a, b = k0.n, k0.a, k0.b
    nb = b.size
    k = X.shape[0]
    q, va = X[:, :n], X[:, n:]
    groups = [(kernels[i], sl) for i, sl in _groups(kidx, len(kernels))]
    if speeds is None:
        speeds = k0.speed if len(kernels) == 1 else np.array([kk.speed for kk in kernels])[kidx]
    lin = np.empty((k, n))  # f_ext − K q − D_·a v_a (before the nonlinear and v_b terms)
    for kern, sl in groups:
        lin[sl] = kern.external(phi[sl]) - q[sl] @ kern.KT - va[sl] @ kern.DaT
    if nb:
        v = np.empty((k, n))
        v[:, a] = va
        for kern, sl in groups:
            v[sl, b] = lin[sl][:, b] @ kern.Dbb_inv.T  # linear guess
    else:
        v = va
    want_jac = n_jac > 0 or nb > 0
    fg = 0.0
    Jq = Jv = None
    if k0.n_nl:
        qn = k0.to_nl(q)

        def nl(vv):
            f, Ju, Jvv = k0.problem.evaluate_nl(qn, k0.to_nl(vv), phi, jacobian=want_jac,
                                                speed=speeds)
            if not want_jac:
                return k0.gen_force(f), None, None
            return k0.gen_force(f), k0.gen_jac(Ju), k0.gen_jac(Jvv)

        fg, Jq, Jv = nl(v)
        if nb:
            dep = np.any(Jv[:, :, b] != 0.0)  # forces depend on v_b
            for kern, sl in groups:  # exact where the forces do not depend on v_b
                v[sl, b] = (lin[sl][:, b] + fg[sl][:, b]) @ kern.Dbb_inv.T
            if dep:
                for it in range(30):
                    fg, Jq, Jv = nl(v)
                    res = np.empty((k, nb))
                    S = np.empty((k, nb, nb))
                    for kern, sl in groups:
                        res[sl] = lin[sl][:, b] + fg[sl][:, b] - v[sl][:, b] @ kern.Dbb.T
                        S[sl] = kern.Dbb[None] - Jv[sl][:, b][:, :, b]
                    dv = np.linalg.solve(S, res[:, :, None])[:, :, 0]
                    v[:, b] += dv
                    if np.max(np.abs(dv)) <= 1e-13 * (1.0 + np.max(np.abs(v[:, b]))):
                        break
                else:
                    raise ConvergenceError("velocities of the massless DOFs did not converge "
                                           "(velocity-dependent contact on massless DOFs)",
                                           "shooting first-order form")
                fg, Jq, Jv = nl(v)
    r = lin + fg
    acc = np.empty((k, k0.na))
    for kern, sl in groups:
        ra = r[sl][:, a] if nb else r[sl]
        if nb:
            ra = ra - v[sl][:, b] @ kern.Dab.T
        acc[sl] = ra @ kern.MinvT
    g = np.concatenate([v, acc], axis=1)
    if not n_jac:
        return g, None
    # Jacobian of the first n_jac columns
    N = k0.N
    J = np.zeros((n_jac, N, N))
    for kern, sl in groups:
        lo, hi = sl.start, min(sl.stop, n_jac)
        if hi <= lo:
            continue
        c = slice(lo, hi)
        if Jq is None:
            Aqq = np.repeat(-kern.K[None], hi - lo, axis=0)
            Aqv = np.repeat(-kern.D[None], hi - lo, axis=0)
        else:
            Aqq = Jq[c] - kern.K[None]
            Aqv = Jv[c] - kern.D[None]
        first_order_jacobian(Aqq, Aqv, a, b, lambda X, Mi=kern.Minv: Mi[None] @ X, J[c])
    return g, J


def first_order_jacobian(Aqq, Aqv, a, b, mass_apply, J=None) -> np.ndarray:
    """∂x'/∂x (k, N, N) of the first-order form x = [q; v_a], x' = [v; M_aa⁻¹ r_a], from the
    derivatives of the net force r(q, v) (external − linear + nonlinear) Aqq = ∂r/∂q and
    Aqv = ∂r/∂v (k, n, n), for DOFs with mass ``a`` and massless damped DOFs ``b`` (whose
    velocities solve r_b = 0: ∂v_b = −(∂r_b/∂v_b)⁻¹ (∂r_b/∂q ∂q + ∂r_b/∂v_a ∂v_a)).
    ``mass_apply(X)`` = M_aa⁻¹ X for X (k, n_a, ·); ``J`` (k, N, N) zeros to fill, or None.
    The one block elimination of the first-order Jacobian (:func:`evaluate_batch` and
    :meth:`ReducedProblem.rhs_jacobian <windmill_fe.problem.reduced.ReducedProblem.rhs_jacobian>`)."""
    k, n = Aqq.shape[0], Aqq.shape[1]
    na = len(a)
    if J is None:
        J = np.zeros((k, n + na, n + na))
    if len(b):
        J[:, a, n:] = np.eye(na)[None]
        S = -Aqv[:, b][:, :, b]  # D_bb − Jv_bb
        dvb_dq = np.linalg.solve(S, Aqq[:, b, :])
        dvb_dva = np.linalg.solve(S, Aqv[:, b][:, :, a])
        J[:, b, :n] = dvb_dq
        J[:, b, n:] = dvb_dva
        Aab = Aqv[:, a][:, :, b]
        dFa_dq = Aqq[:, a, :] + Aab @ dvb_dq
        dFa_dva = Aqv[:, a][:, :, a] + Aab @ dvb_dva
    else:
        J[:, :n, n:] = np.eye(n)[None]
        dFa_dq, dFa_dva = Aqq, Aqv
    J[:, n:, :n] = mass_apply(dFa_dq)
    J[:, n:, n:] = mass_apply(dFa_dva)
    return J
