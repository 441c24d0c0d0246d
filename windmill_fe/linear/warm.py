"""The Newton warm path of the Campbell diagram (:class:`NewtonWarmStart`): every eigenpair
found at the previous speed predicts its successor (λ extrapolated in Ω by the polynomial
through the last four speeds where the pairs were tracked one from the other — fewer if
fewer; x on the straight line through the last two vectors), refined by compiled residual
inverse iteration on the band (:func:`~windmill_fe.system.linalg.qep_refine`, one complex
band LU per pair; only the upper half plane: the matrices are real, the conjugates follow and
are not returned — every consumer of the pairs reads the upper half plane only, and their
residuals are the same).
Before it is used, what comes out is checked here (every pair converged, each to the
eigenvalue nearest its own prediction, none twice, none conjugated) and then by the solver's
own verification (residuals — the backward errors from the kernel's own last P(λ)x, the same
definition and tolerance as every sparse solution's, without a second product pass —, inertia
count of the window); any failure and
:class:`~windmill_fe.linear.EigenSolver` solves by Krylov–Schur as before. Predictions that
are close to each other compared with how far they moved (veering, crossing) are not tried.
"""
from __future__ import annotations

import numpy as np

from windmill_fe.system.linalg import BAND_MAX, REFINE_TOL, EigenPairs, qep_refine, use_compiled

EXTRAPOLATION_ORDER = 4  # points of the polynomial predicting λ(Ω): cubic (measured on the
                         # benchmark rotor, mean solves a pair with 2 / 3 / 4 / 5 points:
                         # 3.96 / 3.58 / 3.43 / 3.31; the same frequencies to 2e-12)
PREDICTION_SEPARATION = 4.0  # try Newton only where every prediction is at least this many
                             # times its own move |λ_pred − λ_prev| from every other one:
                             # then the basin of each pair (about half the distance to its
                             # neighbour) holds its prediction with room for the extrapolation
                             # error (measured: ≲ 1 % of the move on the benchmark rotor)
ACCEPT_TOL = REFINE_TOL  # largest last relative change of λ of a pair passed on (one
                         # stopped after REFINE_MAXIT steps above it: not converged)
TRACKING_TOL = 1e-7  # the stopping tolerance of the pairs beyond the ``n_accurate`` lowest
                     # (the extra tracking candidates: never shown, read only by the MAC
                     # assignment and for the window's gap): λ then within ~1e-9 of its limit
                     # (measured on the benchmark rotor: 1.1e-9 at most, those pairs from 3.8
                     # to 2.8 solves), its backward error checked as every other's


class NewtonWarmStart:
    """History (the last two solutions at one system) and the Newton refinement of the next
    speed's eigenpairs (module doc). ``taken`` / ``refused`` count the speeds solved by
    Newton / handed back to Krylov–Schur (``why`` holds the last reason)."""

    def __init__(self):
        self.prev = None  # (speed, λ (upper half plane), X) of the last solution
        self.trail = []  # [(speed, λ, X)] before it, the same pairs in the same order
        self.taken, self.refused, self.why = 0, 0, None
        self._mk_norms = None  # (pattern, ‖M‖₁, ‖K‖₁) of the backward errors

    def record(self, speed, e: EigenPairs, by_newton: bool, thr: float):
        """Remember the solution ``e`` at ``speed`` (``thr``: the rigid-body threshold).
        Only a solution of oscillating flexible pairs predicts (no real or rigid-body
        eigenvalues, whose window bookkeeping Newton does not follow)."""
        lam = e.lam
        a = np.abs(lam)
        up = lam.imag > 1e-10 * a
        if (a < thr).any() or (~up & (lam.imag >= -1e-10 * a)).any():
            self.prev, self.trail = None, []
            return
        lam_up, X = lam[up], e.Q[:, up]
        trail = []
        if self.prev is not None and speed != self.prev[0]:
            l0 = self.prev[1]
            if by_newton:  # the same order as the predictions
                trail = (self.trail + [self.prev])[-(EXTRAPOLATION_ORDER - 1):]
            elif l0.size == lam_up.size:
                # a Krylov–Schur solution: its pairs matched to the previous ones when each is
                # the nearest of the other (one to one), else no history
                d = np.abs(lam_up[:, None] - l0[None, :])
                j, i = np.argmin(d, axis=1), np.argmin(d, axis=0)
                if np.array_equal(i[j], np.arange(lam_up.size)):
                    trail = [(self.prev[0], l0[j], self.prev[2][:, j])]
        self.prev, self.trail = (float(speed), lam_up, X), trail

    def predict(self, speed):
        """(λ predicted at ``speed``: the polynomial in Ω through the recorded speeds, each
        pair's |move| from the last one, the vectors predicted: the straight line through the
        last two, the older one turned to the newer one's phase; the last ones alone without
        history)."""
        pts = self.trail + [self.prev]
        pred = np.zeros_like(self.prev[1])
        for i, (si, li, _) in enumerate(pts):  # Lagrange form (≤ EXTRAPOLATION_ORDER points)
            w = 1.0
            for k, (sk, _, _) in enumerate(pts):
                if k != i:
                    w *= (speed - sk) / (si - sk)
            pred = pred + w * li
        s0, _, X0 = self.prev
        if self.trail:   # measured on the benchmark rotor: 2.99 → 2.71 solves a pair
            s1, _, X1 = self.trail[-1]
            inner = np.einsum("ij,ij->j", X1.conj(), X0)
            X1 = X1 * (inner / np.where(inner != 0, np.abs(inner), 1.0))
            X0 = X0 + ((speed - s0) / (s0 - s1)) * (X0 - X1)
        return pred, np.abs(pred - self.prev[1]), X0

    @staticmethod
    def check(lam, pred, near) -> str | None:
        """Why the refined ``lam`` cannot be used (None: it can): each must be its own
        prediction's eigenvalue — nearer it than half the distance ``near`` to any other
        prediction, in the upper half plane — and no two the same (relative 1e-8). (Two
        predictions converged to one eigenvalue hide a missed one from the window's
        inertia count: the count matches with the duplicate counted twice.)"""
        if (np.abs(lam - pred) >= 0.5 * near).any() or (lam.imag <= 0).any():
            return "a prediction converged to another eigenvalue"
        d = np.abs(lam[:, None] - lam[None, :])
        d.flat[::d.shape[0] + 1] = np.inf  # the diagonal (np.fill_diagonal, cheaper)
        if (d.min(axis=1) <= 1e-8 * np.abs(lam)).any():
            return "two predictions converged to the same eigenvalue"
        return None

    def refuse(self, why):
        self.refused += 1
        self.why = why
        return None

    def solve(self, solver, speed, n_accurate: int | None = None,
              n_keep: int | None = None) -> EigenPairs | None:
        """The eigenpairs at ``speed`` refined from the history, checked (module doc), or
        None (with the reason in ``why``). ``n_accurate``: only the pairs predicted lowest in
        |λ| (that many) are refined to :data:`REFINE_TOL`, the others to :data:`TRACKING_TOL`;
        if the refined order differs, the loose ones that came among the lowest are refined
        again (None: every pair to REFINE_TOL). ``n_keep``: only the pairs predicted lowest
        (that many) are refined at all (the Krylov solution's guard values beyond them are
        dropped; the caller's window count then ends below them)."""
        if self.prev is None or solver.system.speed_dependent or not use_compiled():
            # no compiled kernel: Krylov–Schur (the Python loop does not pay); speed-dependent
            # matrices: no stacked [M; C; G; K]
            return None
        s0, lam0, X0 = self.prev
        if speed == s0 or lam0.size == 0:
            return None
        pred, move, Xp = self.predict(speed)  # move 0 without history: only the checks after
        if n_keep is not None and pred.size > n_keep:
            keep = np.sort(np.argsort(np.abs(pred), kind="stable")[:n_keep])
            pred, move, Xp = pred[keep], move[keep], Xp[:, keep]
            self.prev = (s0, lam0[keep], X0[:, keep])
            self.trail = [(si, li[keep], Xi[:, keep]) for si, li, Xi in self.trail]
        dist = np.abs(pred[:, None] - pred[None, :])
        dist.flat[::dist.shape[0] + 1] = np.inf  # the diagonal (np.fill_diagonal, cheaper)
        near = dist.min(axis=1)
        if (near <= PREDICTION_SEPARATION * move).any():
            return self.refuse("predictions too close for their move (veering or crossing)")
        pat, dm, dd, dk = solver.ops.parts(speed)
        kl, ku = pat.band[:2]
        if pat.mostly_full or kl + ku > BAND_MAX or 4 * (2 * kl + ku + 1) > pat.n:
            return None  # not a narrow band: the band LU of each step would not pay
        tol = np.where(self.loose_pairs(pred, n_accurate), TRACKING_TOL, REFINE_TOL)
        mcgk = solver.stacked_mcgk()[0]
        out = qep_refine(pat, (dm, dd, dk), mcgk, speed, pred, Xp, tol=tol, residuals=True)
        lam, X, corr, self.steps, res1, x1 = out
        if (tol > REFINE_TOL).any():
            low = np.argsort(np.abs(lam), kind="stable")[:n_accurate]
            again = low[tol[low] > REFINE_TOL]
            if again.size:  # the order changed: those lowest now to the full tolerance
                more = qep_refine(pat, (dm, dd, dk), mcgk, speed, lam[again], X[:, again],
                                  residuals=True)
                lam[again], X[:, again], corr[again] = more[:3]
                self.steps[again] += more[3]
                res1[again], x1[again] = more[4:]
                tol[again] = REFINE_TOL
        if not (corr <= np.maximum(tol, ACCEPT_TOL)).all():
            return self.refuse(f"not converged (relative change of λ {np.nanmax(corr):.1e})")
        why = self.check(lam, pred, near)
        if why is not None:
            return self.refuse(why)
        wref = max(float(np.abs(lam).max()), abs(solver.sigma), solver.spectral_scale(speed))
        if self._mk_norms is None or self._mk_norms[0] is not pat:
            self._mk_norms = (pat, pat.norm1(dm), pat.norm1(dk))  # speed-independent
        norms = (self._mk_norms[1], pat.norm1(dd), self._mk_norms[2])
        return EigenPairs(lam, X, None, wref, "sparse", solver.sigma,
                          self.backward_errors(norms, lam, res1, x1))

    @staticmethod
    def loose_pairs(pred, n_accurate):
        """Which pairs are refined to :data:`TRACKING_TOL` only: all but the ``n_accurate``
        lowest predictions in |λ| (none if ``n_accurate`` is None)."""
        loose = np.zeros(pred.size, bool)
        if n_accurate is not None:
            loose[np.argsort(np.abs(pred), kind="stable")[n_accurate:]] = True
        return loose

    @staticmethod
    def backward_errors(norms, lam, res1, x1):
        """The backward errors of :func:`~windmill_fe.system.linalg.backward_errors` (the
        same definition: ‖P(λ)x‖₁ / ((|λ|²‖M‖₁ + |λ|‖D‖₁ + ‖K‖₁) ‖x‖₁), ``norms`` = (‖M‖₁,
        ‖D‖₁, ‖K‖₁)) from the kernel's final ‖P(λ)x‖₁ = ``res1`` and ‖x‖₁ = ``x1`` (no second
        pass over the pairs); λ there is the Rayleigh-functional root of the returned x, i.e.
        what the verification's polish would give."""
        a = np.abs(lam)
        nM, nD, nK = norms
        den = (a * a * nM + a * nD + nK) * x1
        pos = den > 0  # (no 0/0 nor x/0 below: no floating-point warnings to silence)
        return np.where(pos, res1 / np.where(pos, den, 1.0), np.inf)
