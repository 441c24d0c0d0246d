"""The nonlinear problem in reduced (generalized) coordinates: :class:`ReducedProblem` wraps a
:class:`~windmill_fe.problem.nonlinear.NonlinearProblem` and a :class:`~windmill_fe.system.reduction.ReducedSystem`
and offers the NonlinearProblem interface (``rhs``, ``rhs_jacobian``, ``evaluate_nl``,
``force``, ``external_force``, ``speed_law``) in the reduced coordinates, so that the time
integrators (and any solver using that interface) run in modal coordinates. Massless
coordinates are first-order: their velocities come from their own rows (a Newton solve when
the forces depend on velocities). :func:`full_coordinates` gives the same interface for the
unreduced problem (identity basis; dense matrices up to ``reduction.DENSE_MAX`` = 300 DOFs,
sparse above), which is how the time integrators treat every problem alike.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from windmill_fe.errors import ConvergenceError
from windmill_fe.element.motion import SpoolState
from windmill_fe.problem.first_order import first_order_jacobian
from windmill_fe.system.assembly import unbalance_components
from windmill_fe.system.linalg import LU, as_dense, massless_dofs
from windmill_fe.system.reduction import ReducedSystem, guyan, identity

__all__ = ["ReducedProblem", "full_coordinates"]


class ReducedProblem:
    """A NonlinearProblem in the generalized coordinates of a :class:`ReducedSystem`.

    Equation of motion: M_r η'' + (C_r + Ω G_r) η' + K_r η = Φᵀ f_u(t) + Φᵀ f_0 +
    Φ_nlᵀ f_nl(Φ_nl η, Φ_nl η', φ), with Φ_nl the rows of Φ at the physical nonlinear DOFs
    (``nl_basis``). ``evaluate_nl`` takes states on the *physical* nonlinear DOFs, exactly as
    :meth:`NonlinearProblem.evaluate_nl`; ``force`` returns generalized forces.

    First-order form (``rhs``/``rhs_jacobian``): x = [η; η'_a] where a are the coordinates with
    mass. Massless coordinates b (zero rows of M_r) with damping are first-order DOFs: their
    velocity solves D_bb η'_b = f_b − K_b η − D_ba η'_a (+ nonlinear forces, by Newton when these
    depend on velocity). Without massless coordinates x = [η; η'] as usual. Massless undamped
    coordinates with nonlinear forces make an algebraic system: use the fixed-step implicit
    integrators (``method='newmark'|'generalized_alpha'``), which handle any massless DOF.
    """

    def __init__(self, problem, reduced: ReducedSystem):
        self.problem = problem
        self.reduced = reduced
        self.system = reduced
        self.elements = problem.elements
        self.spool_names = problem.spool_names
        self.speed_law = problem.speed_law
        if len(reduced.nl_index) and not np.array_equal(
                np.intersect1d(reduced.nl_index, problem.nl_index), problem.nl_index):
            pass  # a basis built for other DOFs still works (Φ_nl below), just less exactly
        self.nl_index = problem.nl_index  # physical nonlinear DOFs
        B = reduced.basis[problem.nl_index] if problem.n_nl else \
            (sp.csr_matrix((0, reduced.n)) if reduced.sparse else np.zeros((0, reduced.n)))
        if sp.issparse(B):
            B = sp.csr_matrix(B)
            B.eliminate_zeros()
        self.nl_basis = B
        self._single = None
        els = list(problem.elements)
        if len(els) == 1 and problem.n_nl and hasattr(els[0], "evaluate"):
            try:
                idx = np.array([problem.system.index(nd, d) for nd, d in els[0].dofs()])
            except KeyError:  # a constrained DOF: the general path holds it at zero
                idx = None
            if idx is not None and np.array_equal(idx, problem.nl_index):
                self._single = els[0]
        self._dense = not reduced.sparse
        self._setup_mass()
        self._lin = None  # (speed, D, K)
        self._unb = None
        self.nfev = 0
        self.njev = 0
        self.nlu = 0

    # --- basics -----------------------------------------------------------------------
    @property
    def n(self) -> int:
        return self.reduced.n

    @property
    def n_nl(self) -> int:
        return self.problem.n_nl

    @property
    def n_state(self) -> int:
        return self.n + len(self.mass_idx)

    def speed_at(self, phi):
        law = self.speed_law
        if law.omega_of_phi is None:
            raise ValueError("this speed law does not give Ω(φ): pass speed= explicitly")
        return np.asarray(law.omega_of_phi(np.atleast_1d(np.asarray(phi, float))), float)

    def phases(self, phi, speed=None):
        phi = np.atleast_1d(np.asarray(phi, float))
        omega = self.speed_at(phi) if speed is None else speed
        return self.problem.phases(phi, omega)

    def nl_state(self, q) -> np.ndarray:
        """Physical nonlinear-DOF values Φ_nl q, (n_nl, n_t)."""
        return np.asarray(self.nl_basis @ np.asarray(q).reshape(self.n, -1))

    def expand(self, q, rows=None) -> np.ndarray:
        return self.reduced.expand(q, rows)

    def coordinates(self, q) -> np.ndarray:
        return self.reduced.coordinates(q)

    # --- forces -----------------------------------------------------------------------
    def evaluate_nl(self, q_nl, v_nl, phi, jacobian: bool = True, speed=None):
        """Forces on the physical nonlinear DOFs (see NonlinearProblem.evaluate_nl)."""
        if speed is None:
            speed = self.speed_at(np.broadcast_to(np.asarray(phi, float),
                                                  (np.atleast_2d(q_nl).shape[1],)))
        return self.problem.evaluate_nl(q_nl, v_nl, phi, jacobian=jacobian, speed=speed)

    def force(self, q, v, phi, speed=None) -> np.ndarray:
        """Generalized nonlinear force Φ_nlᵀ f_nl(Φ_nl q, Φ_nl v), (n, n_t)."""
        q = np.asarray(q, float).reshape(self.n, -1)
        v = np.asarray(v, float).reshape(self.n, -1)
        if not self.n_nl:
            return np.zeros_like(q)
        f = self.evaluate_nl(self.nl_state(q), self.nl_state(v), phi, jacobian=False,
                             speed=speed)[0]
        return np.asarray(self.nl_basis.T @ f)

    def external_force(self, t) -> np.ndarray:
        """Φᵀ (f_u(t) + f_0), (n, n_t), along this problem's speed law.

        Per unbalance on spool s (ratio r, angle θ = r φ + phase): F_y + i F_z =
        m e (Ω_s² − i Ω̇_s) e^{iθ} (system.assembly.unbalance_components), applied through the
        precomputed rows Φ_y, Φ_z of the basis (no full-length vector per call)."""
        t = np.atleast_1d(np.asarray(t, float))
        law = self.speed_law
        if self._unb is None:
            self._setup_unbalance()
        phi, om, od = law.phi(t), law.omega(t), law.omega_dot(t)
        f = np.zeros((self.n, t.size)) + self._f0[:, None]
        for (ratio, phase, me), Py, Pz in zip(*self._unb):
            fy, fz = unbalance_components(me, ratio, phase, phi, om, od)
            f += np.outer(Py, fy) + np.outer(Pz, fz)
        return f

    def _setup_unbalance(self):
        sysm = self.reduced.system
        P = self.reduced.basis
        rows = lambda i: np.asarray(as_dense(P[[i]])).ravel()  # noqa: E731
        unb = getattr(sysm, "unbalances", [])
        self._unb = ([(u.ratio, u.phase, u.me) for u in unb], [rows(u.iy) for u in unb],
                     [rows(u.iz) for u in unb])
        f0 = getattr(sysm, "f0", None)
        self._f0 = np.zeros(self.n) if f0 is None else np.asarray(self.reduced.project(f0)).ravel()

    # --- linear part ------------------------------------------------------------------
    def linear_at(self, speed: float):
        """(D = C + ΩG, K) at reference speed Ω (last one cached)."""
        if self._lin is not None and self._lin[0] == speed:
            return self._lin[1], self._lin[2]
        M, C, K, G = self.reduced.matrices_at(speed)
        D = C + speed * G
        if sp.issparse(D):
            D, K = sp.csr_matrix(D), sp.csr_matrix(K)
        self._lin = (speed, D, K)
        self._mblocks = None
        return D, K

    def _massless_blocks(self):
        """(D_bb, D_ba dense, K_b rows) of the massless coordinates at the cached speed."""
        if getattr(self, "_mblocks", None) is None:
            _, D, K = self._lin
            b, a = self.massless_idx, self.mass_idx
            self._mblocks = (_block(D, b, b), _block(D, b, a), _rows(K, b))
        return self._mblocks

    def _setup_mass(self):
        M = self.reduced.M
        n = self.n
        b = massless_dofs(M) if sp.issparse(M) else np.flatnonzero(np.all(M == 0, axis=1))
        a = np.setdiff1d(np.arange(n), b)
        self.mass_idx, self.massless_idx = a, b
        Maa = M[a][:, a] if sp.issparse(M) else M[np.ix_(a, a)]
        self._M = M
        self._diag_mass = False
        if sp.issparse(Maa):
            Maa = sp.csc_matrix(Maa)
            off = Maa - sp.diags(Maa.diagonal())
            self._diag_mass = off.nnz == 0 or abs(off).max() == 0
        else:
            self._diag_mass = np.count_nonzero(Maa - np.diag(np.diag(Maa))) == 0
        if self._diag_mass:
            d = np.asarray(Maa.diagonal()).ravel()
            self._minv_diag = 1.0 / d
            self._mass_lu = None
        else:
            self._minv_diag = None
            self._mass_lu = LU(Maa, "mass matrix")

    def mass_solve(self, b):
        """M_aa⁻¹ b on the coordinates with mass."""
        if self._diag_mass:
            b = np.asarray(b)
            return self._minv_diag.reshape((-1,) + (1,) * (b.ndim - 1)) * b
        return self._mass_lu.solve(b)

    # --- first-order form ----------------------------------------------------------------
    def _nl_eval(self, q, v, phi, speed, jacobian):
        """Nonlinear forces and Jacobians on the physical nonlinear DOFs for one state. A
        single element covering every nonlinear DOF in order (the common case) is called
        directly; otherwise through ``problem.evaluate_nl`` (same result)."""
        self.nfev += 1
        qn = np.asarray(self.nl_basis @ q).reshape(-1, 1)
        vn = np.asarray(self.nl_basis @ v).reshape(-1, 1)
        if self._single is not None:
            phase = SpoolState.make(phi, speed, self.problem.system.spool_ratio)
            f, Ju, Jv = self._single.evaluate(qn, vn, phase, jacobian=jacobian)
        else:
            f, Ju, Jv = self.problem.evaluate_nl(qn, vn, phi, jacobian=jacobian, speed=speed)
        return f[:, 0], (None if Ju is None else Ju[:, :, 0]), (None if Jv is None else Jv[:, :, 0])

    def _project_jac(self, J):
        """Φ_nlᵀ J Φ_nl (n × n), sparse for a sparse basis."""
        B = self.nl_basis
        if sp.issparse(B):
            return (B.T @ sp.csr_matrix(J) @ B).tocsr()
        return B.T @ J @ B

    def split_state(self, x):
        """(q, v_a) of a first-order state."""
        return x[:self.n], x[self.n:]

    def velocities(self, t, q, va, f_ext=None):
        """Full generalized velocity for (q, v_a): v_b of the massless damped coordinates from
        their first-order equations (Newton if the nonlinear forces depend on velocity)."""
        return self._velocities(t, q, va, f_ext)[0]

    def _velocities(self, t, q, va, f_ext=None):
        """(v, Φ_nlᵀ f_nl(q, v)): the velocities and the generalized nonlinear force at them.
        Warm-started from the last v_b; Newton (backtracking on the residual) on the massless
        rows until the step is at round-off. When no element's force depends on velocities at all
        (``velocity_dependent`` False, e.g. no contact damping), one evaluation gives both
        exactly. (∂f/∂v_b = 0 at one iterate is not enough: a clipped damping force may act
        at the next one.)"""
        b, a = self.massless_idx, self.mass_idx
        v = np.zeros(self.n)
        v[a] = va
        law = self.speed_law
        tt = np.array([t])
        speed = float(law.omega(tt)[0])
        phi = law.phi(tt)
        if not b.size:
            fnl = np.asarray(self.nl_basis.T @ self._nl_eval(q, v, phi, speed, False)[0]).ravel() \
                if self.n_nl else np.zeros(self.n)
            return v, fnl
        D, K = self.linear_at(speed)
        if f_ext is None:
            f_ext = self.external_force(t)[:, 0]
        Dbb, Dba, Kb = self._massless_blocks()
        base = f_ext[b] - Kb @ q - Dba @ va
        vb_last = getattr(self, "_vb_last", None)
        if vb_last is not None and vb_last.shape == (b.size,):
            v[b] = vb_last
        dep = bool(self.n_nl) and any(getattr(e, "velocity_dependent", True)
                                      for e in self.problem.elements)

        def residual(vb):
            """(res, fnl, ∂res/∂v_b) of the massless rows at v_b."""
            v[b] = vb
            fnl, Jvb = np.zeros(self.n), 0.0
            if self.n_nl:
                f, _, Jv = self._nl_eval(q, v, phi, speed, jacobian=dep)
                fnl = np.asarray(self.nl_basis.T @ f).ravel()
                if dep:
                    Jvb = as_dense(self._project_jac(Jv))[np.ix_(b, b)]
            return base + fnl[b] - Dbb @ vb, fnl, Jvb - Dbb

        vb = v[b].copy()
        res, fnl, dres = residual(vb)
        for it in range(60):
            try:
                dv = -np.linalg.solve(dres, res)
            except np.linalg.LinAlgError:
                raise ValueError("massless coordinates without damping: the first-order form "
                                 "is a differential-algebraic system; use "
                                 "method='newmark' or 'generalized_alpha'") from None
            if not dep:  # f does not depend on velocities: fnl is the force at any v
                vb = vb + dv
                break
            if np.linalg.norm(dv) <= 1e-13 * (np.linalg.norm(vb) + 1e-300):
                vb = vb + dv   # fnl is that of vb to round-off
                break
            # backtracking on |res|: Newton alone can cycle on saturating laws (tanh friction)
            norm0, alpha = np.linalg.norm(res), 1.0
            while True:
                trial = residual(vb + alpha * dv)
                if np.linalg.norm(trial[0]) < (1 - 1e-4 * alpha) * norm0:
                    break
                if alpha < 1e-8:
                    trial = None
                    break
                alpha *= 0.5
            if trial is None:   # no descent: converged to the residual's round-off, or stuck
                scale = np.linalg.norm(base) + np.linalg.norm(Dbb @ vb) + np.linalg.norm(fnl[b])
                if norm0 <= 1e-10 * (scale + 1e-300):
                    break
                raise ConvergenceError("the velocities of the massless DOFs: no descent of "
                                       f"the residual ({norm0:.3e}) along the Newton step",
                                       f"t = {t:.9g} s")
            vb = vb + alpha * dv
            res, fnl, dres = trial
        else:
            raise ConvergenceError("the velocities of the massless DOFs did not converge "
                                   "(velocity-dependent forces on massless DOFs); give them "
                                   "a small mass or use method='newmark'",
                                   f"t = {t:.9g} s")
        v[b] = vb
        self._vb_last = v[b].copy()
        return v, fnl

    def rhs(self, t: float, x: np.ndarray) -> np.ndarray:
        """x' for x = [q; v_a] (SciPy's ``fun(t, y)``)."""
        n = self.n
        q, va = x[:n], x[n:]
        law = self.speed_law
        speed = float(law.omega(np.array([t]))[0])
        D, K = self.linear_at(speed)
        f = self.external_force(t)[:, 0]
        v, fnl = self._velocities(t, q, va, f)
        r = f - D @ v - K @ q + fnl
        acc = self.mass_solve(r[self.mass_idx] if self.massless_idx.size else r)
        return np.concatenate([v, acc])

    def rhs_jacobian(self, t: float, x: np.ndarray):
        """∂x'/∂x: dense for dense (reduced) coordinates or a non-diagonal mass matrix, else
        sparse CSR."""
        self.njev += 1
        n = self.n
        q, va = x[:n], x[n:]
        law = self.speed_law
        tt = np.array([t])
        speed = float(law.omega(tt)[0])
        phi = law.phi(tt)
        D, K = self.linear_at(speed)
        b, a = self.massless_idx, self.mass_idx
        v = self.velocities(t, q, va) if b.size else va
        Kt, Dt = -K, -D
        if self.n_nl:
            _, Ju, Jv = self._nl_eval(q, v, phi, speed, jacobian=True)
            Kt = Kt + self._project_jac(Ju)
            Dt = Dt + self._project_jac(Jv)
        sparse_out = sp.issparse(Kt) and self._diag_mass
        if not b.size:
            if sparse_out:
                Minv = sp.diags(self._minv_diag)
                lower = sp.hstack([Minv @ Kt, Minv @ Dt])
                upper = sp.hstack([sp.csr_matrix((n, n)), sp.identity(n, format="csr")])
                return sp.vstack([upper, lower]).tocsr()
        # dense: the block elimination of the first-order form (massless damped coordinates:
        # v_b = V(q, v_a) from their rows), one state
        return first_order_jacobian(as_dense(Kt)[None], as_dense(Dt)[None], a, b,
                                    lambda X: self.mass_solve(X[0])[None])[0]

    def state(self, q, v) -> np.ndarray:
        """First-order state [q; v_a] from generalized q, v."""
        return np.concatenate([np.asarray(q, float), np.asarray(v, float)[self.mass_idx]])


def _rows(A, r):
    return A[r] if sp.issparse(A) else A[r]


def _block(A, r, c):
    if sp.issparse(A):
        return A[r][:, c].toarray()
    return A[np.ix_(r, c)]


def full_coordinates(problem) -> ReducedProblem:
    """The unreduced problem behind the ReducedProblem interface (identity basis).
    Massless DOFs without damping, gyroscopic coupling and nonlinear forces are condensed
    statically (exact for them), so that the first-order form exists."""
    system = problem.system
    M = system.M
    ml = massless_dofs(M)
    if ml.size:
        D = abs(sp.csr_matrix(system.C)) + abs(sp.csr_matrix(system.G_total()))
        undamped = ml[np.asarray(D[ml].sum(axis=1)).ravel() == 0]
        cond = np.setdiff1d(undamped, problem.nl_index)
        f_on = np.zeros(system.n, bool)
        for u in getattr(system, "unbalances", []):
            f_on[[u.iy, u.iz]] = True
        cond = cond[~f_on[cond]]
        if cond.size:
            return ReducedProblem(problem, guyan(system, cond, problem.nl_index))
    return ReducedProblem(problem, identity(system, problem.nl_index))
