"""Quasi-periodic responses by two-frequency harmonic balance on the 2-torus (issue 22 item 3;
the seed's quasi-periodic rig responses, chapters 6–7; docs/quasi-periodic.md).

Unknowns. A response with the forcing's fundamental ω₁ = Ω/ν and a second, incommensurate
frequency ω₂ is written on the torus θ₁ = ω₁t, θ₂ = ω₂t as

    q(θ₁, θ₂) = Re Σ_{(k₁,k₂) ∈ I} X_{k₁k₂} e^{i(k₁θ₁ + k₂θ₂)},    X = a − i b

over the half-plane index set I: k₂ = 0 with 0 ≤ k₁ ≤ H₁ (the periodic harmonics) and
1 ≤ k₂ ≤ H₂ with |k₁| ≤ H₁ (``index_set='box'``) or also |k₁| + k₂ ≤ H₁ (``'diamond'``). Each
pair carries a cos and a sin block (the (0, 0) pair one constant block) of the nonlinear DOFs;
the linear DOFs are condensed exactly per line frequency w = k₁ω₁ + k₂ω₂ (seed 3.14–3.17, the
HBM's :class:`~windmill_fe.system.condensation.Condensation`, negative w allowed), the balance
per pair being Ẑ(w) X − F̂ − F_nl = 0 (seed 3.11 with kω replaced by w). The unknowns are
z = [y, ω₂], y the HBM-scaled blocks (length L, stiffness k_ref of the periodic formulation).

AFT. q, v = ω₁ ∂q/∂θ₁ + ω₂ ∂q/∂θ₂ on an N₁ × N₂ grid by one inverse 2-D real FFT
(numpy.fft.irfft2: the half plane k₂ ≥ 0 is exactly rfft2's storage), all N₁N₂ samples through
the elements' vectorized ``evaluate`` in one call (reference angle φ = νθ₁), back by rfft2.
The Jacobian is analytic: ∂F_a/∂Y_b = Σ_j Γ_aj [∂f/∂q(θ_j) Γ⁻¹_jb + ∂f/∂v(θ_j) ∂_t Γ⁻¹_jb] by
the Toeplitz + Hankel gather of the 2-D FFT of the sampled element Jacobians (the 1-D HBM's
identity with k ± j taken per index component, modulo (N₁, N₂)); ∂F/∂ω₂ through ∂v/∂ω₂ =
∂q/∂θ₂ and the condensed d Ẑ/dw · k₂; ∂F/∂λ by a central difference (step 1e-6 max(1, |λ|)).

Phase condition. q(θ₁, θ₂ + c) solves the balance for every c: ω₂ is fixed by b = 0 of one
anchor coefficient (the sin block of pair (k₁*, 1) on DOF j*, the largest entry of the critical
eigenvector), i.e. the θ₂-origin is where that line has zero phase.

Start at a Neimark–Sacker point (:func:`~windmill_fe.solvers.torus_continuation.
quasi_periodic_from_neimark_sacker`). The critical Floquet multiplier μ = e^{ηT} fixes ω₂ only
modulo ω₁ (ω₂ = ω₁(arg μ/2π + m)): every ω₂ + jω₁ describes the same torus with k₁ shifted by
−jk₂, but a truncated index set holds one of them best. First guess, as in Hill's method (Lanza,
von Groll & Ewins 2001; Peletan et al. 2013): the critical exponent η = σ + iω_F whose
eigenvector is centred on the fundamental harmonic block ('centre' selection of
:func:`~windmill_fe.solvers.stability.hill_stability`), ω₂ = |ω_F|. Then the critical
eigenvector is taken in the torus's own basis — the null vector of the k₂ = 1 block of the
torus Jacobian at the periodic orbit (Hill's matrix at η = iω₂) — and ω₂ is moved by jω₁ so
that the k₁ range of its lines (k₁, 1) is centred on k₁ = 0 (midpoint of the support, entries
above 1e-6 of the largest; then the null vector again). For the isotropic 4-DOF rub model
Hill's centre gives ω₂ = 7.04 rad/s with lines at k₁ ∈ {0, 2}; the centred representative is
8.24 rad/s, lines at k₁ = ±1 — the torus's frequency in the frame whirling with the rotor,
where every higher k₂ stays at k₁ = ±1 (with 7.04 it drifts to k₁ = k₂ ± 1 and needs
H₁ > H₂). The torus is started at a small amplitude ε of that eigenvector with λ an unknown
(amplitude pinned: the anchor's cos coefficient = ε), then continued in λ by pseudo-arclength
(:func:`~windmill_fe.solvers.torus_continuation.continue_torus`,
:class:`~windmill_fe.solvers.arclength.Tracer`).
"""
from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np
import scipy.sparse as sp

from windmill_fe.errors import ConvergenceError
from windmill_fe.results.torus import TorusBranch, TorusSolution
from windmill_fe.solvers.base import (OnePassFormulation, PeriodicFormulation,
                                      per_thread_attribute)
from windmill_fe.solvers.newton import damped_newton
from windmill_fe.system.condensation import (DENSE_SLAVES, Condensation, band_order,
                                             condensation_blocks, partition_all)

__all__ = ["QuasiPeriodicBalance"]

_CACHE = 4          # linear data (factorizations) kept for this many (Ω, ω₂)


class QuasiPeriodicBalance(OnePassFormulation):
    """Two-frequency HBM–AFT of the problem behind a periodic formulation ``hbm`` (a
    :class:`~windmill_fe.solvers.hbm.HarmonicBalance`: its problem, parameter λ, fixed speed,
    sub-harmonic index ν and scaling are taken over). Unknowns z = [y, ω₂] (n_unknowns), the
    residual [R (scaled, as the HBM's), phase condition].

    Parameters
    ----------
    hbm : HarmonicBalance, or a NonlinearProblem (then ``HarmonicBalance(problem, H1)``)
    harmonics : int
        H₁, the largest |k₁| (default: the HBM's largest harmonic).
    torus_harmonics : int
        H₂, the largest k₂ (default 3).
    index_set : 'box' or 'diamond'
    n_grid : (N₁, N₂), optional
        AFT grid (default: the smallest powers of 2 ≥ ``oversample`` (2H + 1) each).
    tol, max_iter : Newton acceptance on ‖R‖∞ (scaled) and iteration limit.
    """

    method_name = "qp-hbm"

    def __init__(self, hbm, harmonics: int | None = None, torus_harmonics: int = 3, *,
                 index_set: str = "box", n_grid=None, oversample: float = 4.0,
                 tol: float = 1e-9, max_iter: int = 40):
        if not isinstance(hbm, PeriodicFormulation):
            from windmill_fe.solvers.hbm import HarmonicBalance
            hbm = HarmonicBalance(hbm, 5 if harmonics is None else int(harmonics))
        self.hbm = hbm
        self.problem, self.system = hbm.problem, hbm.problem.system
        self.parameter, self.nu, self.speed = hbm.parameter, int(hbm.nu), float(hbm.speed)
        self.length_scale, self.force_scale = hbm.length_scale, hbm.force_scale
        H1 = int(np.max(hbm.harmonics)) if harmonics is None else int(harmonics)
        H2 = int(torus_harmonics)
        if H1 < 1 or H2 < 1:
            raise ValueError(f"harmonics and torus_harmonics must be >= 1, got {H1}, {H2}")
        if index_set not in ("box", "diamond"):
            raise ValueError(f"index_set must be 'box' or 'diamond', got {index_set!r}")
        pairs = [(k1, 0) for k1 in range(H1 + 1)]
        pairs += [(k1, k2) for k2 in range(1, H2 + 1) for k1 in range(-H1, H1 + 1)
                  if index_set == "box" or abs(k1) + k2 <= H1]
        self.pairs = np.asarray(pairs, np.int64)
        self.H1, self.H2, self.index_set = H1, H2, index_set
        # real blocks: (0, 0) one constant block, every other pair cos and sin
        zero = np.all(self.pairs == 0, axis=1)
        bp = np.concatenate([[0], np.repeat(np.arange(1, len(pairs)), 2)])
        self.block_pair = bp
        self.block_sin = np.r_[False, np.tile([False, True], len(pairs) - 1)]
        self.n_blocks = nb = len(bp)
        kb1, kb2 = self.pairs[bp, 0], self.pairs[bp, 1]
        self.block_k2 = kb2
        if n_grid is None:
            n_grid = tuple(1 << max(2, math.ceil(math.log2(max(oversample, 1.0) * (2 * h + 1))))
                           for h in (H1, H2))
        N1, N2 = (int(n) for n in n_grid)
        if N1 < 2 * H1 + 1 or N2 < 2 * H2 + 1:
            raise ValueError(f"n_grid = {(N1, N2)} < (2 H1 + 1, 2 H2 + 1) = "
                             f"{(2 * H1 + 1, 2 * H2 + 1)}: the AFT would alias")
        self.n_grid = (N1, N2)
        self._r1, self._r2 = self.pairs[:, 0] % N1, self.pairs[:, 1]
        self._neg0 = np.flatnonzero((self.pairs[:, 1] == 0) & (self.pairs[:, 0] > 0))
        self._weight = np.where(zero, 1.0, 2.0)          # X from the rfft2 coefficients
        self._half = np.where(zero, 1.0, 0.5)            # ... and back
        # Toeplitz + Hankel gather of the AFT Jacobian (hbm._harmonic_operator's identity in
        # 2-D): indices of k_a ∓ k_b modulo the grid into [Re Ĵ, Im Ĵ] (length 2 N₁N₂)
        d1 = (kb1[:, None] - kb1[None, :]) % N1 * N2 + (kb2[:, None] - kb2[None, :]) % N2
        s1 = (kb1[:, None] + kb1[None, :]) % N1 * N2 + (kb2[:, None] + kb2[None, :]) % N2
        so, si = self.block_sin[:, None], self.block_sin[None, :]
        case = so.astype(int) * 2 + si.astype(int)          # 0 cc, 1 cs, 2 sc, 3 ss
        off = np.where((case == 1) | (case == 2), N1 * N2, 0)
        self._gather_d, self._gather_s = d1 + off, s1 + off
        row_half = np.where(np.arange(nb) == 0, 0.5, 1.0)[:, None]
        self._sign_d = np.where(case == 2, -1.0, 1.0) * row_half
        self._sign_s = np.where(case == 0, 1.0, -1.0) * row_half
        partner = np.arange(nb)
        partner[1::2] += 1
        partner[2::2] -= 1
        self._partner = partner
        # DOFs: the nonlinear ones are the unknowns, the others condensed
        self.nl_index = np.asarray(self.problem.nl_index, np.int64)
        self.n_nl = m = len(self.nl_index)
        if m == 0:
            raise ValueError("the two-frequency balance needs nonlinear elements (no "
                             "nonlinear DOFs: a linear system has no torus)")
        self.n = self.system.n
        mask = np.ones(self.n, bool)
        mask[self.nl_index] = False
        self._slave = np.nonzero(mask)[0]
        self._dense = self._slave.size <= DENSE_SLAVES
        if not self._dense:
            self._slave = band_order(self.system.matrices_at(self.speed), self._slave)
        self.n_y = nb * m
        self.n_unknowns = self.n_y + 1
        self.tol, self.max_iter = float(tol), int(max_iter)
        self.set_anchor(1 + 2 * int(np.flatnonzero((self.pairs[:, 0] == 0) &
                                                   (self.pairs[:, 1] == 1))[0] - 1), 0)
        th1 = 2 * np.pi * np.arange(N1) / N1
        self._phi = np.repeat(self.nu * th1, N2)
        self._forcing_pairs()

    # ------------------------------------------------------------------ set-up
    def new_thread_state(self):
        ns = super().new_thread_state()
        ns.linear = OrderedDict()
        ns.parts = None
        return ns

    _cache = per_thread_attribute("linear")

    def set_anchor(self, cos_block: int, dof: int) -> None:
        """The phase condition's anchor: the sin block following ``cos_block`` (a cos block of
        a k₂ = 1 pair) on nonlinear DOF ``dof`` has b = 0; its cos block measures the torus's
        amplitude (:func:`quasi_periodic_from_neimark_sacker` pins it at the start)."""
        cos_block, dof = int(cos_block), int(dof)
        if self.block_sin[cos_block] or self.block_k2[cos_block] != 1:
            raise ValueError(f"block {cos_block} is not a cos block of a k2 = 1 pair")
        self.amp_index = cos_block * self.n_nl + dof
        self.phase_index = (cos_block + 1) * self.n_nl + dof

    @property
    def anchor(self) -> tuple[int, int]:
        """(cos block, nonlinear DOF) of the phase condition (:meth:`set_anchor`): give it to
        another formulation of the same index set (e.g. in another parameter) to reuse its
        tori as starts."""
        return self.amp_index // self.n_nl, self.amp_index % self.n_nl

    def _forcing_pairs(self):
        """[(pair, spool, conj)] of the unbalance (pair (ν|ratio|, 0)) and f0 at (0, 0)."""
        ratios = {u.spool: u.ratio for u in self.system.unbalances}
        where = {(int(a), int(b)): i for i, (a, b) in enumerate(self.pairs)}
        self._spools = []
        for spool, r in ratios.items():
            k = self.nu * abs(r)
            if abs(k - round(k)) > 1e-9 or (int(round(k)), 0) not in where:
                raise ValueError(f"the unbalance of spool {spool!r} (ratio {r}) excites "
                                 f"k1 = {k:g}, not in the index set (H1 = {self.H1})")
            self._spools.append((where[(int(round(k)), 0)], spool, r < 0))

    def speed_of(self, lam: float) -> float:
        """Ω [rad/s] at λ (λ itself for speed continuation, else the fixed speed)."""
        return float(lam) if self.parameter.kind == "speed" else self.speed

    def _apply(self, lam):
        if self.parameter.kind != "speed":
            self.parameter.apply(self.problem, float(lam))

    def frequencies(self, speed: float, omega2: float) -> np.ndarray:
        """Signed line frequencies k₁Ω/ν + k₂ω₂ [rad/s] of the pairs."""
        return self.pairs[:, 0] * (speed / self.nu) + self.pairs[:, 1] * float(omega2)

    # ------------------------------------------------------------------ linear part
    def _linear(self, speed, omega2):
        key = (float(speed), float(omega2))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        st = self.thread_state()
        mats = self.system.matrices_at(speed)
        if self.system.speed_dependent or st.parts is None:
            st.parts = partition_all(mats, self.nl_index, self._slave, self._dense)
        ws = self.frequencies(speed, omega2)
        F = np.zeros((len(self.pairs), self.n), complex)
        for p, spool, conj in self._spools:
            a1 = self.system.unbalance_amplitude(1.0, spool=spool)     # F(Ω) = Ω² F(1)
            F[p] += speed ** 2 * (a1.conj() if conj else a1)
        if self.system.f0 is not None:
            F[0] += self.system.f0
        hc = Condensation(condensation_blocks(st.parts, speed, self._dense), self.nl_index,
                          self._slave, ws, speed, F=F, remedy="no torus at this frequency set")
        M, C, _, G = (sp.csr_matrix(A) for A in mats)
        data = dict(hc=hc, F=F, ws=ws, M=M, D=(C + speed * G).tocsr(),
                    L=self._real_operator(hc.Z), Fr=self._to_real(hc.force(F)).ravel())
        self._cache[key] = data
        while len(self._cache) > _CACHE:
            self._cache.popitem(last=False)
        return data

    def _real_operator(self, Z):
        """[[P, Q], [−Q, P]] per pair (P = Re Ẑ, Q = Im Ẑ; (0, 0): P), dense (n_y, n_y)."""
        m, nb = Z.shape[1], self.n_blocks
        L = np.zeros((nb, m, nb, m))
        b = np.arange(nb)
        L[b, :, b, :] = Z[self.block_pair].real
        c = np.arange(1, nb, 2)
        L[c, :, c + 1, :] = Z[self.block_pair[c]].imag
        L[c + 1, :, c, :] = -Z[self.block_pair[c]].imag
        return L.reshape(nb * m, nb * m)

    def _to_real(self, X):
        """Complex per pair (n_p, m) → real blocks (n_b, m): cos = Re, sin = −Im."""
        Xb = X[self.block_pair]
        return np.where(self.block_sin[:, None], -Xb.imag, Xb.real)

    def _to_complex(self, Yb):
        """Real blocks (n_b, m) → complex X = a − ib per pair (n_p, m)."""
        X = np.zeros((len(self.pairs), Yb.shape[1]), complex)
        X[0] = Yb[0]
        X[1:] = Yb[1::2] - 1j * Yb[2::2]
        return X

    # ------------------------------------------------------------------ AFT
    def _synthesis(self, X):
        """Fields (m, N₁N₂) on the grid of complex pair coefficients X (n_p, m): irfft2."""
        N1, N2 = self.n_grid
        S = np.zeros((X.shape[1], N1, N2 // 2 + 1), complex)
        S[:, self._r1, self._r2] = (X * self._half[:, None]).T
        S[:, (-self.pairs[self._neg0, 0]) % N1, 0] = 0.5 * np.conj(X[self._neg0]).T
        return np.fft.irfft2(S, s=(N1, N2)).reshape(X.shape[1], N1 * N2) * (N1 * N2)

    def _analysis(self, f):
        """Complex pair coefficients (n_p, m) of sampled fields f (m, N₁N₂): rfft2."""
        N1, N2 = self.n_grid
        Sf = np.fft.rfft2(f.reshape(-1, N1, N2)) / (N1 * N2)
        return (Sf[:, self._r1, self._r2] * self._weight).T

    def _operator(self, J):
        """Real operator (m, m, n_b, n_b) of a sampled matrix J (m, m, N₁N₂): Γ J Γ⁻¹."""
        N1, N2 = self.n_grid
        m = J.shape[0]
        Jh = np.fft.fft2(J.reshape(m, m, N1, N2)).reshape(m, m, N1 * N2) / (N1 * N2)
        R = np.concatenate([Jh.real, Jh.imag], axis=-1)
        return R[:, :, self._gather_d] * self._sign_d + R[:, :, self._gather_s] * self._sign_s

    def _nonlinear(self, Yb, speed, omega2, jacobian):
        X = self._to_complex(Yb)
        ws = self.frequencies(speed, omega2)
        q = self._synthesis(X)
        v = self._synthesis(1j * ws[:, None] * X)
        f, Ju, Jv = self.problem.evaluate_nl(q, v, self._phi, jacobian=jacobian, speed=speed)
        Fnl = self._to_real(self._analysis(f))
        if not jacobian:
            return Fnl, None, None
        m, nb = self.n_nl, self.n_blocks
        E = self._operator(Ju)
        dF = np.zeros_like(Fnl)
        if np.any(Jv):
            wb = ws[self.block_pair]
            E = E + np.where(self.block_sin, wb, -wb) * self._operator(Jv)[:, :, :, self._partner]
            dq2 = self._synthesis(1j * self.pairs[:, 1][:, None] * X)     # ∂q/∂θ₂ = ∂v/∂ω₂
            dF = self._to_real(self._analysis(np.einsum("ijt,jt->it", Jv, dq2)))
        return Fnl, E.transpose(2, 0, 3, 1).reshape(nb * m, nb * m), dF

    # ------------------------------------------------------------------ protocol
    def _split(self, z):
        z = np.asarray(z, float)
        if z.shape != (self.n_unknowns,):
            raise ValueError(f"z must have shape ({self.n_unknowns},), got {z.shape}")
        return (z[:-1] * self.length_scale).reshape(self.n_blocks, self.n_nl), float(z[-1])

    def _evaluate(self, z, lam, jacobian: bool, dlam: bool):
        self._apply(lam)
        speed = self.speed_of(lam)
        Yb, w2 = self._split(z)
        if not (np.isfinite(w2) and w2 > 0):
            raise ConvergenceError(f"omega2 = {w2:.6g} rad/s left the positive axis",
                                   f"{self.parameter.name} = {float(lam):.10g}")
        d = self._linear(speed, w2)
        Fnl, E, dFnl = self._nonlinear(Yb, speed, w2, jacobian)
        Rb = (d["L"] @ Yb.ravel() - d["Fr"]).reshape(Yb.shape) - Fnl
        R = np.append(Rb.ravel() / self.force_scale, z[self.phase_index])
        if not jacobian:
            return R, None, None
        c = self.length_scale / self.force_scale
        J = np.zeros((self.n_unknowns, self.n_unknowns))
        J[:-1, :-1] = (d["L"] - E) * c
        # ∂R/∂ω₂: the condensed dẐ/dw k₂ on the expanded solution, and the velocity term
        hc = d["hc"]
        Xf = hc.recover(self._to_complex(Yb), d["F"])                  # (n_p, n)
        ws, k2 = d["ws"], self.pairs[:, 1].astype(float)
        r = (-2 * ws * k2)[:, None] * (d["M"] @ Xf.T).T + 1j * k2[:, None] * (d["D"] @ Xf.T).T
        J[:-1, -1] = (self._to_real(hc.condense_rows(r)) - dFnl).ravel() / self.force_scale
        J[-1, self.phase_index] = 1.0
        dR = self._central_dlam(z, lam) if dlam else None
        return R, J, dR

    @property
    def default_tol(self) -> float:
        """‖F‖₂ accepted by the arclength corrector: tol √n_unknowns."""
        return self.tol * math.sqrt(self.n_unknowns)

    def initial_guess(self, lam):
        raise NotImplementedError("a torus has no linear-response start: use "
                                  "quasi_periodic_from_neimark_sacker or a neighbouring torus")

    def embed(self, y_periodic, lam, omega2: float) -> np.ndarray:
        """z of the periodic HBM solution y at λ as a torus with no k₂ ≠ 0 content."""
        X = self.hbm.harmonics_of(y_periodic, lam)[self.nl_index]       # (m, n_h)
        Xp = np.zeros((len(self.pairs), self.n_nl), complex)
        for j, k in enumerate(np.asarray(self.hbm.harmonics)):
            if k * 1 <= self.H1:
                Xp[int(k)] = X[:, j]
        y = self._to_real(Xp).ravel() / self.length_scale
        return np.append(y, float(omega2))

    def torus_content(self, z) -> float:
        """max |coefficient| of the k₂ ≠ 0 blocks (scaled): 0 on the periodic orbit."""
        Yb = np.asarray(z[:-1]).reshape(self.n_blocks, self.n_nl)
        return float(np.abs(Yb[self.block_k2 > 0]).max())

    def residual_norm(self, z, lam) -> float:
        return float(np.abs(self.residual(z, lam)).max())

    def solution(self, z, lam, stability: bool = False, iterations: int = 0,
                 _residual_norm: float | None = None) -> TorusSolution:
        """The :class:`TorusSolution` of z at λ (coefficients expanded to all DOFs)."""
        lam = float(lam)
        self._apply(lam)
        speed = self.speed_of(lam)
        Yb, w2 = self._split(z)
        d = self._linear(speed, w2)
        Xf = d["hc"].recover(self._to_complex(Yb), d["F"])
        rn = self.residual_norm(z, lam) if _residual_norm is None else float(_residual_norm)
        return TorusSolution(parameter=lam, speed=speed, nu=self.nu, omega2=w2,
                             pairs=self.pairs.copy(), coefficients=Xf.T.copy(),
                             residual_norm=rn, iterations=int(iterations),
                             outputs={k: list(v) for k, v in self.system.outputs.items()},
                             parameter_name=self.parameter.name)

    def solve(self, lam, z0, *, tol: float | None = None, max_iter: int | None = None):
        """Newton at fixed λ from z0 → :class:`TorusSolution` (‖R‖∞ ≤ tol checked), or
        ConvergenceError saying where and why. A start on the periodic orbit (no k₂ ≠ 0
        content) is refused: there ω₂ is undetermined."""
        lam = float(lam)
        where = f"torus at {self.parameter.name} = {lam:.10g}"
        if self.torus_content(z0) == 0.0:
            raise ConvergenceError("the start has no k2 != 0 content (the periodic orbit, "
                                   "where omega2 is undetermined)", where)
        z, it, rn = damped_newton(lambda u: self.evaluate(u, lam, dlam=False),
                                  lambda u: self.evaluate(u, lam, jacobian=False)[0],
                                  np.asarray(z0, float), norm=np.inf,
                                  tol=self.tol if tol is None else float(tol),
                                  max_iter=self.max_iter if max_iter is None else int(max_iter),
                                  where=where, hint="no torus near the start (a torus that "
                                  "collapsed onto the periodic orbit, or too few harmonics)")
        return self.solution(z, lam, iterations=it, _residual_norm=rn)

    def pack(self, torus: TorusSolution) -> np.ndarray:
        """z of a :class:`TorusSolution` of this index set."""
        if not np.array_equal(np.asarray(torus.pairs), self.pairs):
            raise ValueError("the torus has another index set than this formulation")
        Xm = np.asarray(torus.coefficients, complex)[self.nl_index].T
        return np.append(self._to_real(Xm).ravel() / self.length_scale, torus.omega2)

    def solve_pinned(self, z0, lam0, amplitude: float, *, tol: float | None = None,
                     max_iter: int | None = None):
        """Newton on [R; phase; z[amp_index] − amplitude] in (z, λ): the torus of the given
        anchor amplitude (scaled), λ found. Returns (z, λ, iterations, ‖·‖∞)."""
        n = self.n_unknowns
        where = f"torus of amplitude {amplitude:.3g} near {self.parameter.name} = {lam0:.10g}"

        def evaluate(x):
            R, J, dR = self.evaluate(x[:-1], x[-1])
            A = np.zeros((n + 1, n + 1))
            A[:n, :n], A[:n, n] = J, dR
            A[n, self.amp_index] = 1.0
            return np.append(R, x[self.amp_index] - amplitude), A

        def residual(x):
            R = self.evaluate(x[:-1], x[-1], jacobian=False)[0]
            return np.append(R, x[self.amp_index] - amplitude)
        x, it, rn = damped_newton(evaluate, residual, np.append(z0, float(lam0)), norm=np.inf,
                                  tol=self.tol if tol is None else float(tol),
                                  max_iter=self.max_iter if max_iter is None else int(max_iter),
                                  where=where, hint="amplitude too large for the local "
                                  "expansion, or not a Neimark-Sacker point")
        return x[:-1], float(x[-1]), it, rn
