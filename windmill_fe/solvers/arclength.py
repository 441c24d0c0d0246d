"""Pseudo-arclength machinery in scaled variables (seed 3.18–3.23): the tangent, the bordered
corrector, the step across a corner of a piecewise-smooth branch, and the Newton homotopy
system H(y, s) that the same machinery follows.

Variables are scaled, u = y / ``ys``, μ = λ / ``ls``, z = (u, μ), and the arclength s is
measured in z. The pieces work on any :class:`~windmill_fe.solvers.base.PeriodicFormulation`
through its :meth:`~windmill_fe.solvers.base.PeriodicFormulation.evaluate`; the drivers
(:mod:`.continuation`, :func:`.newton.newton_homotopy`) decide what to do with their answers.

* Tangent: the unit null vector t of A = [F_u F_μ] from the bordered system
  [[A], [t_prevᵀ]] t = [0, 1], oriented along the previous tangent (t·t_prev > 0), with
  sign det [[A], [tᵀ]] (constant along regular branches and through folds, it changes sign at
  simple bifurcation points).
* Corrector: Newton on the augmented system [F(z); t·(z − z_pred)] = 0 (the linearised form of
  the seed's sphere 3.22), at least one update per point, accepted when ‖F‖₂ ≤ tol.
* Corner step (:func:`corner_step`): across a corner of the branch that no hyperplane
  corrector turns (a kink-fold of a kinked contact law).
"""
from __future__ import annotations

import math

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg.lapack import dgetrf as _getrf, dgetrs as _getrs

from windmill_fe.errors import ConvergenceError

__all__ = ["Tracer", "NewtonHomotopy", "solve_linear", "det_sign", "corner_step",
           "cross_corner"]


def solve_linear(A, b):
    """A x = b for dense or sparse A (b may be 2-D); least squares for a singular dense A."""
    if sp.issparse(A):
        lu = spla.splu(sp.csc_matrix(A))
        return lu.solve(np.asarray(b, float))
    try:
        return np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, b, rcond=None)[0]


def det_sign(A) -> float:
    """sign(det A) (0 if singular), dense or sparse."""
    if sp.issparse(A):
        try:
            lu = spla.splu(sp.csc_matrix(A), permc_spec="NATURAL", diag_pivot_thresh=1.0,
                           options={"SymmetricMode": False})
        except RuntimeError:
            return 0.0
        d = lu.U.diagonal()
        s = np.prod(np.sign(d))
        s *= _perm_sign(lu.perm_r) * _perm_sign(lu.perm_c)
        return float(s)
    s, _ = np.linalg.slogdet(A)
    return float(s)


def _perm_sign(p) -> int:
    p = np.asarray(p)
    seen = np.zeros(len(p), bool)
    sign = 1
    for i in range(len(p)):
        if seen[i]:
            continue
        j, L = i, 0
        while not seen[j]:
            seen[j] = True
            j = p[j]
            L += 1
        if L % 2 == 0:
            sign = -sign
    return sign


def _norm(x) -> float:
    """‖x‖₂ of a real 1-D array: √(x·x), what ``np.linalg.norm`` computes for one, without
    its dispatch (complex or other shapes go through it)."""
    if x.ndim == 1 and x.dtype == np.float64:
        return math.sqrt(float(x @ x))
    return float(np.linalg.norm(x))


_ARANGE: dict = {}


def _arange(n: int) -> np.ndarray:
    """0, 1, …, n − 1 (cached: the identity pivot sequence of an n × n LU)."""
    a = _ARANGE.get(n)
    if a is None:
        a = _ARANGE[n] = np.arange(n, dtype=np.int32)
    return a


class Tracer:
    """The pieces of a pseudo-arclength path that work in scaled variables z = (y/ys, λ/ls):
    ``eval`` (F and A = [F_u F_μ]), ``tangent``, ``correct``; ``nev`` counts evaluations."""

    def __init__(self, form, ys, ls, tol, max_it):
        self.form = form
        self.ys = ys  # scalar or (n,)
        self.ls = ls
        self.tol = tol
        self.max_it = max_it
        self.min_it = 1  # at least one Newton update per point (accuracy beyond tol)
        self.nev = 0

    def y(self, z):
        return z[:-1] * self.ys

    def lam(self, z):
        return float(z[-1] * self.ls)

    def eval(self, z):
        self.nev += 1
        # a formulation's own bordered systems (PeriodicFormulation.arclength_operator; the
        # Newton homotopy's object of solvers/newton.py has no hooks, hence the default)
        own = getattr(self.form, "arclength_operator", None)
        out = None if own is None else own(self.y(z), self.lam(z), self.ys, self.ls)
        if out is not None:
            return out
        R, Jy, Jl = self.form.evaluate(self.y(z), self.lam(z))
        if sp.issparse(Jy):
            Au = Jy @ sp.diags(np.broadcast_to(self.ys, (Jy.shape[1],)).astype(float))
            A = sp.hstack([Au, sp.csr_matrix((Jl * self.ls)[:, None])]).tocsr()
        else:
            Jy = np.asarray(Jy)
            n = Jy.shape[1]
            A = np.empty((Jy.shape[0], n + 1), np.result_type(Jy, Jl, float))
            # (the same products as Jy · ys and Jl · ls, written in place: no broadcast views
            # and no stacking copy per evaluation)
            np.multiply(Jy, self.ys, out=A[:, :n])
            np.multiply(Jl, self.ls, out=A[:, n])
        return R, A

    @staticmethod
    def bordered(A, t):
        if sp.issparse(A):
            return sp.vstack([A, sp.csr_matrix(t[None, :])]).tocsc()
        return np.vstack([A, t[None, :]])

    def newton_step(self, R, A, t, offset):
        """The bordered Newton step δ with [[A], [tᵀ]] δ = [R; t·offset] (the update is
        z − δ): for a dense A the bordered matrix and right-hand side are written once into
        fresh arrays (the same values as ``bordered`` and ``np.append``) and solved by one
        LU without argument checks."""
        if sp.issparse(A):
            return solve_linear(self.bordered(A, t), np.append(R, t @ offset))
        if hasattr(A, "bordered_solve"):   # an operator solving its own bordered systems
            x = A.bordered_solve(R, t, t @ offset)
            if x is not None:
                return x
            A = np.asarray(A)            # ... or declining (near a fold): the dense path
        n = A.shape[0]
        B = np.empty((n + 1, A.shape[1]), np.result_type(A, t))
        B[:n] = A
        B[n] = t
        G = np.empty(n + 1, np.result_type(R, t))
        G[:n] = R
        G[n] = t @ offset
        if B.dtype == np.float64 and G.dtype == np.float64 and B.shape[0] == B.shape[1]:
            # LAPACK getrf + getrs on the fresh B, what np.linalg.solve runs, without its
            # dispatch; an exactly singular B (info > 0) goes to solve_linear's least squares
            lu, piv, info = _getrf(B, overwrite_a=True)
            if info == 0:
                x, info = _getrs(lu, piv, G)
                if info == 0:
                    return x
            B[:n] = A
            B[n] = t
        return solve_linear(B, G)

    def tangent(self, A, t_prev):
        """Unit null vector of A oriented along t_prev, and sign det [[A], [tᵀ]].

        Dense A: one LU factorization B = [[A], [t_prevᵀ]] = P L U (LAPACK getrf, no
        argument checks) gives both the solution t̃ = B⁻¹ eₙ and sign det B; with t = σ t̃/‖t̃‖
        (σ = ±1 orienting t along t_prev), [[A], [tᵀ]] = B + eₙ (t − t_prev)ᵀ and the matrix
        determinant lemma gives det [[A], [tᵀ]] = det B (1 + (t − t_prev)·t̃) = det B · σ‖t̃‖
        (t_prev·t̃ = 1 is B's last row): its sign is σ sign det B, with no second
        factorization. A singular B or a non-finite t̃ takes the general path below."""
        if hasattr(A, "tangent"):   # an operator with its own tangent (None: declined)
            out = A.tangent(t_prev)
            if out is not None:
                return out
            A = np.asarray(A)
        if not sp.issparse(A) and A.dtype == np.float64:
            n = A.shape[0]
            B = np.empty((n + 1, A.shape[1]))
            B[:n] = A
            B[n] = t_prev
            lu, piv, info = _getrf(B, overwrite_a=True)
            if info == 0 and lu.shape[0] == lu.shape[1]:
                d = lu.diagonal()
                rhs = np.zeros(n + 1)
                rhs[-1] = 1.0
                t, info = _getrs(lu, piv, rhs)
                nt = math.sqrt(float(t @ t))
                if info == 0 and math.isfinite(nt) and nt != 0 and np.all(d != 0):
                    t = t / nt
                    sign = -1.0 if np.count_nonzero(np.sign(d) < 0) % 2 else 1.0
                    if np.count_nonzero(piv != _arange(n + 1)) % 2:
                        sign = -sign
                    if t @ t_prev < 0:
                        t = -t
                        sign = -sign
                    return t, sign
        return self._tangent_general(A, t_prev)

    def _tangent_general(self, A, t_prev):
        """:meth:`tangent` by a bordered solve and a separate sign det (sparse or singular)."""
        n = A.shape[0]
        rhs = np.zeros(n + 1)
        rhs[-1] = 1.0
        Bm = self.bordered(A, t_prev)
        t = solve_linear(Bm, rhs)
        if not np.all(np.isfinite(t)) or np.linalg.norm(t) == 0:
            Ad = A.toarray() if sp.issparse(A) else A
            t = np.linalg.svd(Ad)[2][-1]
        t = t / np.linalg.norm(t)
        if t @ t_prev < 0:
            t = -t
        return t, det_sign(self.bordered(A, t))

    def correct(self, z_pred, t):
        """Newton on [F; t·(z − z_pred)] = 0. Returns (z, R_norm, iterations, A) or None."""
        z = z_pred.copy()
        prev = np.inf
        grow = 0
        within = None   # an iterate already within tol before the update min_it asks for
        for it in range(self.max_it + 1):
            try:
                R, A = self.eval(z)
            except ConvergenceError:
                return within
            r = _norm(R)
            if not math.isfinite(r):
                return within
            if r <= self.tol:
                if it >= self.min_it:
                    return z, r, it, A
                within = (z, r, it, A)
            elif within is not None:
                # the extra update left tol (Newton cycling at a residual floor near tol, e.g.
                # a kinked law near a bifurcation): the iterate within tol is the point
                return within
            if it == self.max_it:
                return None
            if r > prev:
                grow += 1
                if grow >= 2 or r > 1e3 * prev:
                    return None
            prev = r
            dz = self.newton_step(R, A, t, z - z_pred)
            if not np.isfinite(dz).all():
                return None
            z = z - dz
        return None


class NewtonHomotopy:
    """H(y, s) = F(y, λ) − (1 − s) F(y₀, λ) at fixed λ, with the homotopy parameter s in place
    of λ (what :class:`Tracer` follows): ∂H/∂y = ∂F/∂y, ∂H/∂s = F(y₀, λ). The s = 0 solution is
    y₀, an s = 1 solution solves F(y, λ) = 0."""

    def __init__(self, form, lam, y0):
        self.form, self.lam = form, float(lam)
        self.R0 = np.asarray(form.evaluate(y0, self.lam, jacobian=False)[0], float)

    def residual(self, y, s):
        return np.asarray(self.form.residual(y, self.lam), float) - (1.0 - s) * self.R0

    def evaluate(self, y, s, jacobian: bool = True, dlam: bool = True):
        """(H, ∂H/∂y, ∂H/∂s) — the shape of :meth:`PeriodicFormulation.evaluate`."""
        if not jacobian:
            return self.residual(y, s), None, None
        R, J = self.form.evaluate(y, self.lam, dlam=False)
        R = R - (1.0 - s) * self.R0
        return (R, J, self.R0) if dlam else (R, J)


def cross_corner(tr, p, ds_min, max_tries=3):
    """:func:`corner_step`, None when an evaluation on the way fails (an iterate outside the
    formulation's domain, e.g. a negative speed, or a singular factorization)."""
    try:
        return corner_step(tr, p, ds_min, max_tries)
    except (RuntimeError, ArithmeticError, ValueError, np.linalg.LinAlgError):
        return None


def corner_step(tr, p, ds_min, max_tries):
    """Step across a corner of the branch that the pseudo-arclength corrector cannot turn:
    where the residual is only piecewise smooth (a kinked contact law) and the branch's two
    smooth pieces meet at a large angle — at worst turning back in λ (a kink-fold: a circular
    orbit grazing the linear law), where the hyperplane through the predictor meets no
    solution beyond the corner, Newton cycles between the two pieces' Jacobians and the step
    falls to ``ds_min`` at the corner p (a point with ``z``, ``t``).

    The other piece's tangent t₂: the null vector of the Jacobian least aligned with p's
    tangent among those of the plain corrector's iterates from p + 16 ds_min t (the cycle
    visits both pieces) and of the residual just beyond the corner (8 ds_min ahead). Both
    orientations ±t₂ are tried with steps h = 16, 64, 256 ds_min; a point is accepted when
    the corrector converges within h/2 of its predictor p + h(±t₂), at least h/2 from p, and
    is not the incoming branch's own point at that distance (farther than 1e-3 h from the
    corrector's point from p − h t: the incoming branch's curvature moves that point by
    O(κh²), a second piece by h times the angle between the pieces). Returns
    (z, ‖F‖, iterations, A, t, det) with t oriented along the step taken, or None."""
    t2, best = None, 1.0
    h0 = 16.0 * ds_min
    z_pred = p.z + h0 * p.t
    z = z_pred.copy()
    Js = [tr.eval(p.z + 8.0 * ds_min * p.t)[1]]
    for _ in range(4):   # a few plain corrector iterates: they visit both pieces
        R, A = tr.eval(z)
        Js.append(A)
        dz = tr.newton_step(R, A, p.t, z - z_pred)
        if not np.isfinite(dz).all():
            break
        z = z - dz
    for A in Js:
        t, _ = tr.tangent(A, p.t)
        c = abs(float(t @ p.t))
        if c < best:
            t2, best = t, c
    if t2 is None or best > 1.0 - 1e-10:   # no corner: the same piece on both sides
        return None
    for k in range(max_tries):
        h = 16.0 * 4.0 ** k * ds_min
        back = tr.correct(p.z - h * p.t, -p.t)   # the incoming branch at distance h
        for d in (t2, -t2):
            z_pred = p.z + h * d
            res = tr.correct(z_pred, d)
            if res is None:
                continue
            z, rn, it, A = res
            if np.linalg.norm(z - z_pred) > 0.5 * h or np.linalg.norm(z - p.z) < 0.5 * h:
                continue
            if back is not None and np.linalg.norm(z - back[0]) < 1e-3 * h:
                continue   # back on the incoming piece
            t, det = tr.tangent(A, d)
            return z, rn, it, A, t, det
    return None
