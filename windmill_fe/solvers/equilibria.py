"""Single-harmonic (quasi-static) rub equilibria of the isotropic, concentric 4-DOF Jeffcott rotor +
stator (seed 2.12–2.15, 2.21–2.32, Table 2.1).

System, per unit rotor mass m_r, complex notation r = y + i z (seed 2.14–2.15)::

    r_r'' + 2ζ_r ω_r r_r' + ω_r² r_r      = −f_r + Ω² ε_m e^{iΩt}
    γ_m r_s'' + 2ζ_s ω_s r_s' + ω_s² r_s  =  f_s                       ω_s² ≡ γ_k ω_r² (hybrid)

with the contact of ``ring_contact`` (linear law, k_c = γ_c ω_r² m_r, clearance h, Coulomb μ with
the friction direction of the spin, s = sign Ω): with a = r_r + ε_r e^{iΩt} − r_s = |a| e^{iψ},
δ = |a| − h > 0, the force on the stator is f_s = c_s f_n e^{iψ} and on the rotor −f_r =
−(1 + i s μ) f_n e^{iψ}, f_n = k_c δ, where c_s = 1 + i s μ (friction acts on the stator, 2.19)
or c_s = 1 (friction ignored on the stator, 2.20). Contact damping c_c plays no role (δ̇ = 0 on a
circular orbit); tangential damping c_t is not supported (ValueError from the problem reader).

Dynamic stiffnesses Z_r(ω) = ω_r² − ω² + 2iζ_r ω_r ω, Z_s(ω) = ω_s² − γ_m ω² + 2iζ_s ω_s ω and the
compliance of the contact pair W(ω) = (1 + i s μ)/Z_r + c_s/Z_s.

Forward whirl (2.21–2.24; the seed prints 2.22 with a sign/i typo: the dynamic stiffness is
Z_r(Ω), not Ω² + 2ζΩ + 1). With r = r̂ e^{iΩt}: r̂_r = (Ω² ε_m − (1 + i s μ) f_n e^{iψ})/Z_r,
r̂_s = c_s f_n e^{iψ}/Z_s, so the ring-centre distance â = r̂_r + ε_r − r̂_s must equal
(h + f_n/k_c) e^{iψ}::

    A e^{iα} := Ω² ε_m / Z_r(Ω) + ε_r = e^{iψ} g(f_n),     g(f_n) = h + f_n (1/k_c + W(Ω)).

A is the free (out-of-contact) ring-centre response. Taking moduli gives one real equation in the
contact force amplitude, |g(f_n)|² = A², a quadratic a f_n² + b f_n + c = 0 with
a = |1/k_c + W|², b = 2h Re(1/k_c + W), c = h² − A²; every root f_n > 0 is an equilibrium, with
ψ = α − arg g(f_n). A > h: exactly one root (the rub branch where the free response exceeds the
gap); A < h: zero or two (the overhang of seed Fig. 1.5: the upper stable and middle unstable
branch of a fold pair) besides the out-of-contact solution. The roots are computed in closed form
(cancellation-free quadratic formula) and polished by Newton on the complex equations.

Backward whirl (2.25–2.28), no unbalance, ε_r = 0, whirl frequency ω (ω < 0: backward for Ω > 0).
With r = r̂ e^{iωt}: r̂_r − r̂_s = −f_n e^{iψ} W(ω) must equal (h + f_n/k_c) e^{iψ}, i.e.
f_n (−W(ω) − 1/k_c) = h with f_n, h real and positive::

    Im W(ω) = 0      and      f_n = h / (−Re W(ω) − 1/k_c) > 0.

Im W is linear in μ: Im W = μ P(ω) + Q(ω) (for c_s = 1 + iμ s both terms carry μ), so for a given
ω the friction coefficient that sustains the whirl is μ*(ω) = −Q/P (:func:`backward_whirl_at`),
and for a given μ the whirl frequencies are the roots of Im W (:func:`backward_whirl`, bracketed
on a scan and refined with brentq). The phase is fixed by ∠r̂_r = 0 (isotropy).

Classification (2.29–2.32, Table 2.1). Regular mode shape |r̂_r| > |r̂_s|, inverted otherwise. Lead
of body X over body Y in the whirl direction: sign(ω) ∠(r̂_X / r̂_Y) > 0. Table 2.1 leaves B2 (both
whirl backward, the rotor leads) for the regular shape and the mirrored arrangement (both
backward, the stator leads) for the inverted one; mixed whirl directions cannot be quasi-static.
With ζ → 0, the contact-force angle ρ + ψ (ρ = atan μ) is 0° relative to ∠r̂_r = 0 for
ω_r < |ω| and 180° for |ω| < ω_r (2.30), and φ or φ + 180° relative to ∠r̂_s = φ for
|ω| < ω_s,own or |ω| > ω_s,own (ω_s,own² = k_s/m_s = (γ_k/γ_m) ω_r², 2.32). The seed writes these
conditions with ω for |ω|.

Where they exist (tests/test_equilibria.py). In-phase states (both centres on the same side, the
arrangement of seed Fig. 2.5) exist for |ω| between the lower own natural frequency and the joint
frequency ω_rs (Im W = 0 needs one body above its own resonance, f_n > 0 needs |ω| below the
joint mode): [ω_r, ω_rs] for a stiff stator (ω_r < ω_rs < ω_s,own — the seed's 4.4.2 interval,
regular shape, rotor leading: Table 2.1's B2), [ω_s,own, ω_rs] for a soft stator (inverted
shape, stator leading). With the seed's light damping the bounds are sharp; with ζ ≈ 0.05 they
leak by ~1 %, only for friction coefficients μ* > 5. Equations 2.25–2.28 have a second family
the seed does not discuss: anti-phase states (rotor and stator on opposite sides of the origin,
|ω| above both own natural frequencies, near the contact's out-of-phase mode), reported with
``phase_relation = 'anti-phase'``.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

__all__ = ["JeffcottParameters", "ForwardWhirl", "BackwardWhirl", "forward_whirl",
           "forward_whirl_branch", "backward_whirl", "backward_whirl_at"]


@dataclass(frozen=True)
class JeffcottParameters:
    """Nondimensional parameters of the isotropic, concentric 4-DOF system (seed 2.14–2.15).

    ``eps_m`` complex unbalance eccentricity (m e / m_r at its angle), ``eps_r`` complex rotor-ring
    offset (turning with the rotor, as ring_contact's ``rotor_offset``), ``spin`` the sign of Ω
    (friction direction), ``m_r`` the rotor mass that scales forces back to physical units
    (everything else is per unit m_r; frequencies in rad/s, lengths in the model's units).
    """

    omega_r: float = 1.0
    zeta_r: float = 0.05
    zeta_s: float = 0.07
    gamma_m: float = 0.5
    gamma_k: float = 2.0
    gamma_c: float = 20.0
    mu: float = 0.1
    h: float = 2.0
    eps_m: complex = 1j
    eps_r: complex = 0j
    friction_on_stator: bool = True
    spin: float = 1.0
    m_r: float = 1.0

    @classmethod
    def table_4_1(cls, **changes) -> "JeffcottParameters":
        """The seed's defaults (Table 4.1), with optional changes."""
        return replace(cls(), **changes)

    # --- derived ----------------------------------------------------------------------
    @property
    def omega_s(self) -> float:
        """The seed's hybrid stator frequency sqrt(k_s/m_r) = sqrt(γ_k) ω_r (2.14)."""
        return math.sqrt(self.gamma_k) * self.omega_r

    @property
    def omega_s_own(self) -> float:
        """The stator's own frequency sqrt(k_s/m_s) = sqrt(γ_k/γ_m) ω_r (used in 2.32)."""
        return math.inf if self.gamma_m == 0 else math.sqrt(self.gamma_k / self.gamma_m) * \
            self.omega_r

    @property
    def omega_rs(self) -> float:
        """Joint in-phase frequency for γ_c → ∞ (2.17)."""
        return self.omega_r * math.sqrt((1 + self.gamma_k) / (1 + self.gamma_m))

    @property
    def k_c(self) -> float:
        return self.gamma_c * self.omega_r ** 2

    @property
    def _fr(self) -> complex:   # rotor friction factor 1 + i s μ
        return 1 + 1j * math.copysign(1.0, self.spin) * self.mu if self.spin else 1.0

    @property
    def _fs(self) -> complex:   # stator friction factor c_s
        return self._fr if self.friction_on_stator else 1.0

    def Z_r(self, w):
        w = np.asarray(w, float)
        return self.omega_r ** 2 - w ** 2 + 2j * self.zeta_r * self.omega_r * w

    def Z_s(self, w):
        w = np.asarray(w, float)
        return self.omega_s ** 2 - self.gamma_m * w ** 2 + 2j * self.zeta_s * self.omega_s * w

    def W(self, w):
        """Contact-pair compliance W(ω) = (1 + i s μ)/Z_r + c_s/Z_s."""
        return self._fr / self.Z_r(w) + self._fs / self.Z_s(w)

    # --- from a model -----------------------------------------------------------------
    @classmethod
    def from_problem(cls, problem, contact=None, rtol: float = 1e-9) -> "JeffcottParameters":
        """Read the parameters of a NonlinearProblem built like ``models/jeffcott_4dof.yaml``
        plus one ``ring_contact`` (rotor node: point mass + bearing; stator node: stator
        suspension). Checks isotropy (uy/uz equal, no cross-coupling, no gyroscopic term at the
        two nodes, within ``rtol``), a linear law, no tangential damping, no stator offset;
        raises ValueError naming what does not fit."""
        els = [e for e in problem.elements if getattr(e, "type_name", "") == "ring_contact"]
        if contact is None:
            if len(els) != 1:
                raise ValueError(f"expected one ring_contact element, found {len(els)}")
            contact = els[0]
        p = contact.params
        if contact.grounded:
            raise ValueError("the 4-DOF equilibria need a stator node (grounded stator given)")
        if contact.law.name not in ("linear", "smooth_linear"):
            raise ValueError(f"the algebraic equilibria assume the linear law (2.2), "
                             f"got {contact.law.name!r}")
        if contact.c_t:
            raise ValueError("tangential contact damping c_t is not part of the algebraic "
                             "equilibria (2.21-2.28)")
        if contact.es != 0:
            raise ValueError("stator offset eps_s != 0: no single-harmonic equilibrium (case D)")
        if contact.radius is not None:
            raise ValueError("rotor_radius given: the equilibria use the friction direction of "
                             "the spin (R >> h)")
        sysm = problem.system
        M, C, K, G = sysm.matrices_at(problem.speed_law.omega(np.array([0.0]))[0])
        G = G.toarray()
        M, C, K = M.toarray(), C.toarray(), K.toarray()
        n1, n2 = int(p["rotor_node"]), int(p["stator_node"])
        idx = [sysm.index(n1, "uy"), sysm.index(n1, "uz"), sysm.index(n2, "uy"),
               sysm.index(n2, "uz")]
        if sysm.n != 4:
            raise ValueError(f"the 4-DOF equilibria need exactly the 4 DOFs (rotor, stator) x "
                             f"(uy, uz); the system has {sysm.n}")
        vals = {}
        for name, A in (("M", M), ("C", C), ("K", K)):
            B = A[np.ix_(idx, idx)]
            scale = np.abs(B).max() or 1.0
            for (i, j) in ((0, 1), (1, 0), (2, 3), (3, 2), (0, 2), (0, 3), (1, 2), (1, 3),
                           (2, 0), (3, 0), (2, 1), (3, 1)):
                if abs(B[i, j]) > rtol * scale:
                    raise ValueError(f"{name} couples DOFs {i} and {j} (not isotropic/uncoupled)")
            if abs(B[0, 0] - B[1, 1]) > rtol * scale or abs(B[2, 2] - B[3, 3]) > rtol * scale:
                raise ValueError(f"{name} differs between uy and uz (not isotropic)")
            vals[name] = (B[0, 0], B[2, 2])
        if np.abs(G).max() > 0:
            raise ValueError("gyroscopic terms present: not the 4-DOF Jeffcott system")
        (mr, ms), (cr, cs), (kr, ks) = vals["M"], vals["C"], vals["K"]
        if mr <= 0 or kr <= 0 or ks <= 0:
            raise ValueError("the rotor needs mass and stiffness, the stator stiffness")
        wr = math.sqrt(kr / mr)
        ws = math.sqrt(ks / mr)
        eps_m = 0j
        for u in sysm.unbalances:
            if u.iy != idx[0]:
                raise ValueError("an unbalance off the rotor node")
            if u.ratio != 1.0:
                raise ValueError("the unbalance spool must turn at the reference speed")
            eps_m += u.me / mr * cmath.exp(1j * u.phase)
        if contact.spool is not None and sysm.spool_ratio.get(contact.spool, 1.0) != 1.0:
            raise ValueError("the contact's spool must turn at the reference speed")
        return cls(omega_r=wr, zeta_r=cr / (2 * mr * wr), zeta_s=cs / (2 * mr * ws),
                   gamma_m=ms / mr, gamma_k=ks / kr, gamma_c=float(p["k_c"]) / kr,
                   mu=contact.mu, h=contact.h, eps_m=eps_m, eps_r=complex(contact.er),
                   friction_on_stator=bool(p["friction_on_stator"]), m_r=mr)


# ------------------------------------------------------------------------------- forward whirl

@dataclass(frozen=True)
class ForwardWhirl:
    """One forward-whirl (synchronous, circular) steady state at speed Ω.

    ``rotor``, ``stator`` complex amplitudes r̂ (r(t) = r̂ e^{iΩt}); ``force`` the contact force on
    the stator f̂_s (its physical value is m_r times it); ``f_n`` normal force per unit m_r,
    ``delta`` penetration, ``psi`` contact angle at t = 0; ``in_contact`` False for the free
    (out-of-contact) solution; ``residual`` max modulus of the complex equations.
    """

    speed: float
    rotor: complex
    stator: complex
    force: complex
    f_n: float
    delta: float
    psi: float
    in_contact: bool
    residual: float

    @property
    def amplitude(self) -> float:
        return abs(self.rotor)


def _fw_residual(p: JeffcottParameters, W, rr, rs, fn, psi):
    e = cmath.exp(1j * psi)
    r1 = p.Z_r(W) * rr - (W ** 2 * p.eps_m - p._fr * fn * e)
    r2 = p.Z_s(W) * rs - p._fs * fn * e
    r3 = (rr + p.eps_r - rs) - (p.h + fn / p.k_c) * e
    return max(abs(r1), abs(r2), abs(r3))


def forward_whirl(params: JeffcottParameters, speed: float, include_free: bool = True
                  ) -> list[ForwardWhirl]:
    """All forward-whirl equilibria (2.21–2.24) at reference speed Ω = ``speed``: the
    full-annular-rub states (every root f_n > 0 of |g(f_n)| = A) and, if ``include_free`` and the
    free response stays inside the clearance, the out-of-contact one. Sorted by rotor amplitude."""
    p = params
    W = float(speed)
    Zr, Zs = complex(p.Z_r(W)), complex(p.Z_s(W))
    Wc = p._fr / Zr + p._fs / Zs
    free = W ** 2 * p.eps_m / Zr
    A_c = free + p.eps_r
    A = abs(A_c)
    out = []
    if include_free and A <= p.h:
        out.append(ForwardWhirl(W, free, 0j, 0j, 0.0, A - p.h, cmath.phase(A_c), False, 0.0))
    g1 = 1.0 / p.k_c + Wc
    a = abs(g1) ** 2
    b = 2 * p.h * g1.real
    c = p.h ** 2 - A ** 2
    disc = b * b - 4 * a * c
    roots = []
    if disc >= 0:
        sq = math.sqrt(disc)
        qq = -0.5 * (b + math.copysign(sq, b))   # cancellation-free
        cand = [qq / a] + ([c / qq] if qq != 0 else [])
        roots = sorted({r for r in cand if r > 0})
    for fn in roots:
        fn = _polish(p, W, A, g1, fn)
        g = p.h + fn * g1
        psi = cmath.phase(A_c) - cmath.phase(g)
        e = cmath.exp(1j * psi)
        rr = (W ** 2 * p.eps_m - p._fr * fn * e) / Zr
        rs = p._fs * fn * e / Zs
        out.append(ForwardWhirl(W, rr, rs, p._fs * fn * e, fn, fn / p.k_c, psi, True,
                                _fw_residual(p, W, rr, rs, fn, psi)))
    return sorted(out, key=lambda s: s.amplitude)


def _polish(p, W, A, g1, fn):
    """Two Newton steps on |g(f)|² − A² (the closed form loses digits near a double root)."""
    for _ in range(2):
        g = p.h + fn * g1
        F = abs(g) ** 2 - A ** 2
        dF = 2 * (g.conjugate() * g1).real
        if dF == 0:
            break
        step = F / dF
        if abs(step) > 1e-3 * fn:
            break
        fn -= step
    return fn


def forward_whirl_branch(params: JeffcottParameters, speeds) -> list[list[ForwardWhirl]]:
    """:func:`forward_whirl` at each speed (a list of lists)."""
    return [forward_whirl(params, s) for s in np.atleast_1d(speeds)]


# ------------------------------------------------------------------------------ backward whirl

@dataclass(frozen=True)
class BackwardWhirl:
    """A self-sustained single-frequency rub whirl without unbalance (2.25–2.28).

    ``w`` whirl frequency ω (< 0: backward for Ω > 0), ``rotor`` r̂_r (real, > 0: ∠r̂_r = 0),
    ``stator`` r̂_s, ``force`` contact force on the stator (per unit m_r), ``f_n``, ``delta``,
    ``psi``; ``mu`` the friction coefficient of the state; ``mode_shape`` 'regular'
    (|r̂_r| > |r̂_s|) or 'inverted'; ``phase_relation`` 'in-phase' (|∠(r̂_r/r̂_s)| < 90°: both
    centres on the same side, the arrangement of seed Fig. 2.5) or 'anti-phase' (rotor and
    stator whirl on opposite sides of the origin, both above their own natural frequencies — a
    second family of solutions of 2.25–2.28 that the seed does not discuss); ``leader`` the body
    ahead in the whirl direction ('rotor' or 'stator', meaningful for in-phase states);
    ``rotor_whirl``/``stator_whirl`` 'BW'/'FW' relative to the spin; ``configuration``: 'B2'
    (Table 2.1: in phase, regular, rotor leads), 'B2-inverted' (the seed's mirrored inverted
    arrangement: in phase, inverted, stator leads), 'anti-phase', or 'other' (an in-phase state
    against Table 2.1; with heavy damping it occurs only for friction coefficients μ* ≫ 1).
    ``force_angle_rotor`` = ρ + ψ − ∠r̂_r, ``force_angle_stator`` = ρ + ψ − ∠r̂_s (2.30, 2.32).
    """

    w: float
    rotor: complex
    stator: complex
    force: complex
    f_n: float
    delta: float
    psi: float
    mu: float
    mode_shape: str
    phase_relation: str
    leader: str
    rotor_whirl: str
    stator_whirl: str
    configuration: str
    force_angle_rotor: float
    force_angle_stator: float
    residual: float


def _bw_state(p: JeffcottParameters, w: float) -> BackwardWhirl | None:
    Wc = complex(p.W(w))
    den = -Wc.real - 1.0 / p.k_c
    if den <= 0:
        return None
    fn = p.h / den
    # ∠r̂_r = 0: r̂_r = −(1 + i s μ) f_n e^{iψ}/Z_r real positive
    Zr, Zs = complex(p.Z_r(w)), complex(p.Z_s(w))
    rr_unit = -p._fr * fn / Zr
    psi = -cmath.phase(rr_unit)
    e = cmath.exp(1j * psi)
    rr = rr_unit * e
    rs = p._fs * fn * e / Zs
    r1 = Zr * rr + p._fr * fn * e
    r2 = Zs * rs - p._fs * fn * e
    r3 = (rr - rs) - (p.h + fn / p.k_c) * e
    res = max(abs(r1), abs(r2), abs(r3)) / max(abs(rr), p.h)
    regular = abs(rr) > abs(rs)
    sgn = math.copysign(1.0, w)
    lead_rotor = sgn * cmath.phase(rr / rs) > 0
    spin = math.copysign(1.0, p.spin) if p.spin else 1.0
    whirl = "BW" if sgn != spin else "FW"
    in_phase = abs(cmath.phase(rr / rs)) < 0.5 * math.pi
    if not in_phase:
        cfg = "anti-phase"
    elif whirl == "BW" and regular and lead_rotor:
        cfg = "B2"
    elif whirl == "BW" and not regular and not lead_rotor:
        cfg = "B2-inverted"
    else:
        cfg = "other"
    rho_psi = cmath.phase(p._fs * e) if p.friction_on_stator else cmath.phase(p._fr * e)
    wrap = lambda x: (x + math.pi) % (2 * math.pi) - math.pi  # noqa: E731
    return BackwardWhirl(float(w), rr, rs, p._fs * fn * e, fn, fn / p.k_c, psi, p.mu,
                         "regular" if regular else "inverted",
                         "in-phase" if in_phase else "anti-phase",
                         "rotor" if lead_rotor else "stator", whirl, whirl, cfg,
                         wrap(rho_psi - cmath.phase(rr)), wrap(rho_psi - cmath.phase(rs)), res)


def _imW_parts(p: JeffcottParameters, w):
    """Im W = μ P(ω) + Q(ω)."""
    s = math.copysign(1.0, p.spin) if p.spin else 0.0
    Zr, Zs = p.Z_r(w), p.Z_s(w)
    ir, is_ = 1 / Zr, 1 / Zs
    P = s * ir.real + (s * is_.real if p.friction_on_stator else 0.0)
    Q = ir.imag + is_.imag
    return P, Q


def backward_whirl_at(params: JeffcottParameters, w: float) -> BackwardWhirl | None:
    """The self-sustained whirl at whirl frequency ω = ``w`` if one exists for *some* friction
    coefficient: μ*(ω) = −Q/P from Im W = 0 must be positive and the normal force positive; the
    state is computed with μ = μ*(ω) (returned in ``mu``). None if no equilibrium exists at ω."""
    p = params
    P, Q = _imW_parts(p, w)
    if P == 0:
        return None
    mu = -Q / P
    if not mu > 0:
        return None
    return _bw_state(replace(p, mu=float(mu)), w)


def backward_whirl(params: JeffcottParameters, w_range: tuple[float, float] | None = None,
                   n_scan: int = 4001) -> list[BackwardWhirl]:
    """All single-frequency self-sustained whirls (no unbalance) for the given μ: the roots of
    Im W(ω) on ``w_range`` (default ±3 max(ω_r, ω_rs, ω_s,own finite)) with f_n > 0, found by
    scanning ``n_scan`` points for sign changes and refining with brentq (xtol 1e-14)."""
    p = params
    if p.eps_r != 0:
        raise ValueError("backward whirl equilibria need eps_r = 0 (concentric rings)")
    if w_range is None:
        top = 3 * max(p.omega_r, p.omega_rs, p.omega_s_own if math.isfinite(p.omega_s_own)
                      else p.omega_s)
        w_range = (-top, top)
    ws = np.linspace(w_range[0], w_range[1], n_scan)
    ws = ws[ws != 0]
    f = lambda w: float(np.imag(p.W(w)))  # noqa: E731
    vals = np.array([f(w) for w in ws])
    out = []
    for i in np.nonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)[0]:
        if ws[i] * ws[i + 1] <= 0:
            continue
        w = brentq(f, ws[i], ws[i + 1], xtol=1e-14, rtol=4 * np.finfo(float).eps)
        st = _bw_state(p, w)
        if st is not None:
            out.append(st)
    return out
