"""The processing of raw eigenpairs into modes (:class:`ModeProcessing`, a base of
:class:`~windmill_fe.linear.eigensolver.EigenSolver`): selection of the kept modes,
circularisation of degenerate pairs, normalisation and the whirl classification. Every speed
of a Campbell diagram goes through it: written with few NumPy calls on the (n × m) shapes."""
from __future__ import annotations

import numpy as np
import scipy.linalg as sla

from windmill_fe.element.kernels import jitted
from windmill_fe.linear.shapes import eigenvalue_clusters, normalise_shapes
from windmill_fe.system.linalg import use_compiled

REAL_RTOL = 1e-10  # |Im λ| ≤ this · |λ|: a real (overdamped) eigenvalue
_WHIRL_LABELS = np.array(["none", "forward", "backward"])  # by code 0, 1, 2 (see finish)


class ModeProcessing:
    """select / finish of :class:`~windmill_fe.linear.eigensolver.EigenSolver` (it needs
    ``rigid_tol``, ``whirl_tol`` and ``geom``, the solver's DofGeometry)."""

    def select(self, e, n_modes: int | None, include_overdamped: bool = False):
        """(λ, Q, n_rigid, is_real mask, indices) of the kept modes of the EigenPairs ``e``,
        raw shapes."""
        lam = e.lam
        a = np.abs(lam)
        rigid = a < self.rigid_tol * e.omega_ref
        n_rigid = int(round(np.count_nonzero(rigid) / 2))
        real = np.abs(lam.imag) <= REAL_RTOL * a
        cplx = ~(rigid | real) & (lam.imag > 0)
        pool = np.flatnonzero(cplx | (~rigid & real)) if include_overdamped \
            else np.flatnonzero(cplx)
        if n_modes is not None:
            # the n_modes of lowest |λ| (what shift-invert finds first; excludes heavily
            # damped high modes whose Im λ is small), then listed by damped frequency
            pool = pool[np.argsort(a[pool], kind="stable")][:n_modes]
        pc = cplx[pool]
        ci = pool[pc]
        ci = ci[np.argsort(lam.imag[ci], kind="stable")]
        if pc.all():  # no real eigenvalue kept (every Campbell speed of a rotor)
            idx = ci.astype(int, copy=False)
        else:
            ri = pool[~pc]
            ri = ri[np.argsort(a[ri], kind="stable")]
            idx = np.concatenate([ci, ri]).astype(int, copy=False)
        return lam[idx], e.Q[:, idx], n_rigid, real[idx], idx

    def finish(self, lam, Q, is_real):
        """Circularise degenerate complex clusters, normalise, classify whirl: (λ, Q, whirl
        labels, whirl index)."""
        lam = lam.copy()
        is_real = np.asarray(is_real, bool)
        cx = np.flatnonzero(~is_real)
        clusters = eigenvalue_clusters(lam[cx], multiple_only=True)
        # a copy only where columns are rewritten here (normalise_shapes returns a new array)
        Q = Q.astype(complex, copy=bool(clusters) or Q.shape[1] == 0)
        for c in clusters:
            cols = cx[c]
            Q[:, cols] = self._circularise(Q[:, cols])
        if use_compiled() and Q.shape[1]:
            Q, rot_only, windex = self._normalise_whirl_compiled(Q)
        else:
            Q, rot_only = normalise_shapes(Q, self.geom.trans)
            windex = self._whirl_index(Q, rot_only)
        tol = self.whirl_tol  # |w| ≤ 1 or NaN (NaN compares False: "none")
        code = (windex > tol).astype(np.intp)
        code[windex < -tol] = 2
        code[is_real] = 0
        return lam, Q, _WHIRL_LABELS[code].tolist(), windex

    def _normalise_whirl_compiled(self, Q):
        """:func:`normalise_shapes` then :meth:`_whirl_index` in one compiled call (the same
        operations; sums in index order: the whirl index to ~1e-16)."""
        g = self.geom
        n, m = Q.shape
        out = np.empty((n, m), complex, order="F")
        rot_only = np.empty(m, np.bool_)
        windex = np.empty(m)
        _normalise_whirl.dispatcher(np.asfortranarray(Q), g.trans, g.iy, g.iz, g.iry, g.irz,
                                    out, rot_only, windex)
        return out, rot_only, windex

    def _fb(self, Q, rotations=False):
        g = self.geom
        if rotations:
            a, b = Q[g.irz], -Q[g.iry]  # slopes (duy/dx, duz/dx) = (rz, −ry)
        else:
            a, b = Q[g.iy], Q[g.iz]
        return a + 1j * b, a - 1j * b

    def _circularise(self, Phi):
        for rot in (False, True):
            if (self.geom.iry.size if rot else self.geom.iy.size) == 0:
                continue
            F, B = self._fb(Phi, rot)
            W = F.conj().T @ F - B.conj().T @ B
            G = F.conj().T @ F + B.conj().T @ B
            ev = np.linalg.eigvalsh(G)
            # every combination must move the pairs (not just solver noise, 1e-6 in amplitude)
            if ev.min() <= 1e-12 * np.linalg.norm(Phi, 2) ** 2:
                continue
            _, V = sla.eigh(W, G)
            return Phi @ V
        return Phi

    def _whirl_index(self, Q, rot_only):
        """(|F|² − |B|²) / (|F|² + |B|²) per column, F, B = a ± i b the forward and backward
        parts of the lateral pairs (a, b) (displacements; the slopes for rotation-only
        columns), summed over the nodes; NaN where the pairs carry ≤ 1e-12 of ‖q‖². With
        |a ± i b|² = |a|² + |b|² ∓ 2 Im(ā b): −2 Σ Im(ā b) / Σ (|a|² + |b|²)."""
        m = Q.shape[1]
        out = np.full(m, np.nan)
        ref = None
        g = self.geom
        for rot in (False, True):
            use = rot_only == rot  # the columns this pass may write
            if (g.iry if rot else g.iy).size == 0 or not use.any():
                continue
            if ref is None:
                ref = (Q.real ** 2 + Q.imag ** 2).sum(0)
            a, b = (Q[g.irz], -Q[g.iry]) if rot else (Q[g.iy], Q[g.iz])
            half = (a.real ** 2 + a.imag ** 2 + b.real ** 2 + b.imag ** 2).sum(0)
            cross = (a.real * b.imag - a.imag * b.real).sum(0)  # Σ Im(ā b)
            ok = (2.0 * half > 1e-12 * ref) & use
            out[ok] = -2.0 * cross[ok] / half[ok]
        return out


@jitted
def _normalise_whirl(Q, trans, iy, iz, iry, irz, out, rot_only, windex):
    """Compiled :func:`~windmill_fe.linear.shapes.normalise_shapes` of the columns of ``Q``
    into ``out`` / ``rot_only``, then :meth:`ModeProcessing._whirl_index` of ``out`` into
    ``windex`` (NaN where undefined)."""
    n, m = Q.shape
    for j in range(m):
        at, amax = 0.0, 0.0
        for i in range(n):
            a = abs(Q[i, j])
            amax = max(amax, a)
            if trans[i]:
                at = max(at, a)
        ro = not at > 1e-6 * amax
        mx = amax if ro else at
        if not mx > 0:
            mx = 1.0
        thr = (1 - 1e-6) * mx
        p = 0  # the first row reaching thr (row 0 if none, as argmax of all False)
        for i in range(n):
            if (ro or trans[i]) and abs(Q[i, j]) >= thr:
                p = i
                break
        qp = Q[p, j]
        aq = abs(qp)
        ph = np.conj(qp) / aq if aq > 0 else 1.0 + 0.0j
        sc = ph / mx
        for i in range(n):
            out[i, j] = Q[i, j] * sc
        rot_only[j] = ro
        windex[j] = np.nan
        ref = 0.0
        for i in range(n):
            ref += out[i, j].real ** 2 + out[i, j].imag ** 2
        ia, ib = (irz, iry) if ro else (iy, iz)
        if ia.size == 0:
            continue
        sign = -1.0 if ro else 1.0  # rotations: (a, b) = (rz, −ry)
        half, cross = 0.0, 0.0
        for t in range(ia.size):
            a = out[ia[t], j]
            b = sign * out[ib[t], j]
            half += a.real ** 2 + a.imag ** 2 + b.real ** 2 + b.imag ** 2
            cross += a.real * b.imag - a.imag * b.real
        if 2.0 * half > 1e-12 * ref:
            windex[j] = -2.0 * cross / half
