"""Rigid-ring rub: a rigid circular rotor ring inside a rigid circular stator ring (seed 2.1–2.11,
2.19–2.20, 4.1–4.7).

Geometry (complex notation r = y + i z, seed Fig. 2.1). The rotor ring centre is
c_r = r_r + ε_r e^{iφ_r}, the stator ring centre c_s = r_s + ε_s e^{iφ_s}, where r_r, r_s are the
(uy, uz) displacements of ``rotor_node`` and ``stator_node`` (0 for a grounded stator), ε_r the
rotor offset (magnitude ``rotor_offset``, angle ``rotor_offset_phase`` at φ = 0) turning with the
rotor spool angle φ_r (the element's ``spool``; none: the reference angle), ε_s the stator offset
(fixed, or turning with ``stator_spool`` for an inter-shaft contact between two rigid rings).
With a = c_r − c_s = |a| e^{iψ} (2.5), n = e^{iψ} the contact normal (from the stator centre to the
rotor centre) and t = i n the tangent (counter-clockwise):

    δ  = |a| − h                         signed penetration depth (2.1), > 0 in contact
    ȧ  = ṙ_r + iΩ_r ε_r e^{iφ_r} − ṙ_s − iΩ_s ε_s e^{iφ_s}                        (2.6)
    δ̇  = Re(ȧ e^{−iψ}),   ψ̇ = Im(ȧ e^{−iψ}) / |a|                                (2.8, 2.9)

δ̇ is the normal component of the seed's 2.9 (δ̇ = δ̇_n n + δ ψ̇ t), computed analytically.

Forces. The normal force f_n = law(δ, δ̇) ≥ 0 (``linear`` 2.2, ``hunt_crossley`` 2.3,
``smooth_linear``; safeguard 4.7 — see ``contact_laws``). The contact force *on the stator*
(the seed's perspective, 2.10) is

    F_s = f_n n + (μ f_n s + f_ct) t,        the force on the rotor F_r = −(f_n n + (μ f_n s + f_ct) t)

so with s = +1 this is f_c = (1 + iμ) f_n e^{iψ} of eq. 2.10: friction on the stator leads the
normal force by 90°. With ``friction_on_stator: false`` (seed 2.20, Isaksson's variant) the μ term
is dropped from F_s only (the rotor still feels it; the pair is then not action–reaction).

Friction direction. Friction opposes the slip of the rotor surface relative to the stator surface
at the contact point. If ``rotor_radius`` R_r is given, the slip velocity is computed from the
material velocities of the two contact points (rotor ring spinning at Ω_r about its centre, stator
ring at Ω_s with radius R_r + h):

    v_t = Im(ȧ e^{−iψ}) + Ω_r R_r − Ω_s (R_r + h) = |a| ψ̇ + Ω_r R_r − Ω_s R_s,

s = sign(v_t) (or tanh(v_t / ``slip_regularization``)); sliding stops only at the whirl speed
ψ̇ = −Ω R/h of seed 2.11. Without ``rotor_radius`` the seed's simplification R ≫ h holds:
s = sign(Ω_r − Ω_s), the spin alone sets the direction (rotor at +Ω counter-clockwise ⇒ s = +1).

Tangential contact damping (4.4, 4.6): f_ct = c_t g(δ) v_d with the law's damping gate g (the same
as for the normal damping c_c) and v_d the seed's δ̇_t = δ₊ ψ̇ (``tangential_velocity:
penetration``, default; δ₊ is the law's regularized penetration) or the relative whirl velocity of
the ring centres |a| ψ̇ (``whirl``). It acts on rotor and stator (action–reaction).

Jacobians ∂f/∂u, ∂f/∂v are analytic and vectorized over samples (time last, as every element).
Local DOFs: (rotor uy, rotor uz[, stator uy, stator uz]).
"""
from __future__ import annotations

import cmath
import math

import numpy as np

from windmill_fe.element import Field, NonlinearElement, first_sample, time_last_states
from windmill_fe.element.glyphs import ContactMarkers, ContactRing
from windmill_fe.element.motion import cos_sin, phase_slice, spool_motion

from windmill_fe.element.kernels import ElementKernel, jitted

from .contact_laws import (LAWS, friction_direction, friction_direction_scalar, gate_scalar,
                           law_kernel_parameters, normal_law, normal_law_scalar,
                           penetration_scalar, with_defaults)

_TINY = 1e-300
_CHUNK = 1024   # samples per chunk of a long batch


class RingContact(NonlinearElement):
    type_name = "ring_contact"
    summary = "rigid rotor ring in a rigid stator ring (or ground): clearance rub with friction"
    fields = {
        "rotor_node": Field("node", required=True, doc="node of the rotor ring centre (uy, uz)"),
        "stator_node": Field("node", doc="node of the stator ring centre; omitted: a rigid "
                             "grounded stator (bearing clearance)"),
        "clearance": Field("float", required=True, unit="length", check="positive",
                           doc="radial gap h between the concentric rings [m]"),
        "law": Field("choice", default="linear", choices=tuple(LAWS),
                     doc="normal contact law: linear (2.2), hunt_crossley (2.3), smooth_linear "
                     "(softplus-regularized linear, for Newton-based solvers)"),
        "k_c": Field("float", required=True, check="positive",
                     doc="contact stiffness [N/m] (linear, smooth_linear) or [N/m^1.5] "
                     "(hunt_crossley)"),
        "c_c": Field("float", default=0.0, check="nonnegative",
                     doc="normal contact damping c_n: [N s/m] (linear, smooth_linear) or [s/m] "
                     "(hunt_crossley, f = k δ^1.5 (1 + 1.5 c δ̇))"),
        "c_t": Field("float", default=0.0, check="nonnegative",
                     doc="tangential contact damping (seed 4.4), same units as c_c"),
        "tangential_velocity": Field("choice", default="penetration",
                                     choices=("penetration", "whirl"),
                                     doc="velocity of the tangential damping: the seed's "
                                     "δ̇_t = δ ψ̇ (4.6) or the whirl velocity |a| ψ̇"),
        "epsilon": Field("float", unit="length", check="positive",
                         doc="regularization length of smooth_linear [m] (default 1e-3 h)"),
        "safeguard": Field("bool", default=True,
                           doc="clip the normal force at zero: no attracting force (seed 4.7)"),
        "mu": Field("float", default=0.0, check="nonnegative", doc="Coulomb friction coefficient"),
        "friction_on_stator": Field("bool", default=True,
                                    doc="friction acts on rotor and stator (2.19); false: ignored "
                                    "on the stator (2.20)"),
        "rotor_radius": Field("float", unit="length", check="positive",
                              doc="rotor ring outer radius R_r [m]: friction direction from the "
                              "surface slip velocity; omitted: from the sign of the spin (R ≫ h)"),
        "slip_regularization": Field("float", default=0.0, check="nonnegative",
                                     doc="slip velocity [m/s] of the regularized friction "
                                     "direction tanh(v/v_reg); 0: sign(v) (needs rotor_radius)"),
        "rotor_offset": Field("float", default=0.0, unit="length", check="nonnegative",
                              doc="|ε_r|: rotor ring centre offset from the rotor node [m], "
                              "turning with the spool angle"),
        "rotor_offset_phase": Field("float", default=0.0, unit="angle",
                                    doc="angle of ε_r at φ = 0 [rad]"),
        "stator_offset": Field("float", default=0.0, unit="length", check="nonnegative",
                               doc="|ε_s|: stator ring centre offset from the stator node [m]"),
        "stator_offset_phase": Field("float", default=0.0, unit="angle",
                                     doc="angle of ε_s [rad]"),
        "stator_spool": Field("str", doc="spool the stator ring spins with (inter-shaft contact); "
                              "omitted: the stator does not spin"),
    }

    def __init__(self, params, name="", spool=None, group=None):
        super().__init__(with_defaults(type(self), params), name, spool, group)
        self.refresh()

    def refresh(self):
        """Re-read ``params`` after a change (``Parameter.element('rub', 'mu')``, continuation
        in μ, k_c or the clearance h): validates them as the constructor does (ValueError) and
        rebuilds the cached law, friction data and offsets — no other state is kept."""
        self.params = with_defaults(type(self), self.params)
        p = self.params
        self.h = float(p["clearance"])
        law_params = dict(k=float(p["k_c"]), c=float(p["c_c"]), safeguard=bool(p["safeguard"]))
        if p["law"] == "smooth_linear":
            law_params["eps"] = float(p.get("epsilon") or 1e-3 * self.h)
        self.law = normal_law(p["law"], **law_params)
        self.mu = float(p["mu"])
        self.c_t = float(p["c_t"])
        self.radius = None if p.get("rotor_radius") is None else float(p["rotor_radius"])
        self.v_reg = float(p["slip_regularization"])
        self.er = float(p["rotor_offset"]) * cmath.exp(1j * float(p["rotor_offset_phase"]))
        self.es = float(p["stator_offset"]) * cmath.exp(1j * float(p["stator_offset_phase"]))
        self._er_abs, self._er_phase = abs(self.er), cmath.phase(self.er)
        self._es_abs, self._es_phase = abs(self.es), cmath.phase(self.es)
        self._es_yz = np.array([[self.es.real], [self.es.imag]])
        self.grounded = p.get("stator_node") is None
        self._stator_spool = p.get("stator_spool")
        self._whirl = p["tangential_velocity"] == "whirl"
        self._on_stator = bool(p["friction_on_stator"])

    @classmethod
    def cross_check(cls, p):
        out = []
        if p.get("stator_node") is not None and p.get("stator_node") == p.get("rotor_node"):
            out.append(("stator_node", "the stator node must differ from the rotor node"))
        if p.get("epsilon") is not None and p.get("law", "linear") != "smooth_linear":
            out.append(("epsilon", "epsilon is the regularization length of law smooth_linear "
                        f"only (law is {p.get('law', 'linear')})"))
        if p.get("slip_regularization") and p.get("rotor_radius") is None:
            out.append(("slip_regularization", "a regularized slip direction needs rotor_radius "
                        "(without it the direction is the sign of the spin)"))
        if p.get("stator_spool") is not None and p.get("stator_node") is None:
            out.append(("stator_spool", "a grounded stator cannot spin (give stator_node)"))
        return out

    def check(self, ctx):
        out = []
        for key, name in (("spool", self.spool), ("stator_spool", self.params.get("stator_spool"))):
            if name is None:
                continue
            try:
                ctx.spool_ratio(name)
            except (KeyError, AttributeError):
                out.append((key, f"unknown spool {name!r}"))
        return out

    # --- protocol ---------------------------------------------------------------------
    @property
    def nodes(self):
        r = (int(self.params["rotor_node"]),)
        return r if self.grounded else r + (int(self.params["stator_node"]),)

    def dofs(self):
        return tuple((n, d) for n in self.nodes for d in ("uy", "uz"))

    def clearance(self):
        """The radial clearance h [m]."""
        return self.h

    def glyphs(self, coords):
        """The stator ring at clearance h around the rotor node, offset by ε_s."""
        p = self.params
        es = float(p.get("stator_offset") or 0.0) * np.exp(
            1j * float(p.get("stator_offset_phase") or 0.0))
        sn = p.get("stator_node")
        return [ContactRing(int(p["rotor_node"]), self.h, None if sn is None else int(sn),
                            (es.real, es.imag), self.radius)]

    def contact_markers(self, u, v, phase):
        """The contact point at the angle ψ of the rotor–stator offset, normal force f_n."""
        st = self.kinematics(u, v, phase)
        return ContactMarkers(np.asarray(st["f_n"]), np.asarray(st["psi"]))

    @property
    def velocity_dependent(self) -> bool:
        """The force depends on the velocities only through contact damping (c_c, c_t) and
        the slip direction of friction with ``rotor_radius``."""
        return bool(self.law.c or self.c_t or (self.mu > 0 and self.radius is not None))

    def compiled_kernel(self, spool_ratio):
        """The compiled per-sample kernel (:func:`ring_contact_kernel`) with this element's
        parameters (windmill_fe.element.kernels): every variant of the element."""
        return _ring_kernel_parameters(self, spool_ratio)

    def force(self, u, v, phase):
        return self.evaluate(u, v, phase, jacobian=False)[0]

    def jacobian(self, u, v, phase):
        return self.evaluate(u, v, phase, jacobian=True)[1:]

    # --- spool angles and speeds ---------------------------------------------------------
    def _spin(self, phase, spool, nt, needed: bool):
        """(φ, Ω) of ``spool`` (None: reference) as read-only (n_t,) arrays."""
        return spool_motion(phase, spool, nt, need_speed=needed, copy=False,
                            who=f"{self.name}: ring_contact",
                            why="offset velocity, friction direction")

    def _centres(self, u, v, phase):
        """a = c_r − c_s and ȧ as (2, n_t) arrays of (y, z) rows, and Ω_r, Ω_s ((n_t,) arrays;
        Ω_s is the scalar 0.0 when the stator does not spin)."""
        nt = u.shape[1]
        rotor_needs = self.er != 0 or self.mu > 0
        phr, wr = self._spin(phase, self.spool, nt, rotor_needs)
        if self.grounded:
            a, ad = u[0:2].copy(), v[0:2].copy()
        else:
            a, ad = u[0:2] - u[2:4], v[0:2] - v[2:4]
        if self.er != 0:
            self._add_offset(a, ad, phr, wr, self._er_abs, self._er_phase)   # + ε_r e^{iφ_r}
        ss = self._stator_spool
        if ss is not None:
            phs, ws = self._spin(phase, ss, nt, True)
        else:
            phs, ws = None, 0.0
        if self.es != 0:
            if phs is None:
                a -= self._es_yz
            else:
                self._add_offset(a, ad, phs, ws, -self._es_abs, self._es_phase)
        return a, ad, wr, ws

    @staticmethod
    def _add_offset(a, ad, phi, omega, size, angle):
        """a += ε e^{i(φ + angle)} and ȧ += iΩ ε e^{i(φ + angle)} in place, |ε| = ``size``
        (negative: subtract), as (y, z) rows."""
        e = cos_sin(phi + angle if angle else phi, out=np.empty_like(a))
        e *= size
        a += e
        e *= omega
        ad[0] -= e[1]; ad[1] += e[0]

    # --- the element ----------------------------------------------------------------------
    def kinematics(self, u, v, phase):
        """Contact state per sample, for post-processing: dict of (n_t,) arrays ``delta``
        (signed penetration), ``delta_dot``, ``psi``, ``psi_dot``, ``slip`` (v_t, or the relative
        spin without rotor_radius), ``f_n`` (normal force), ``f_t`` (tangential force on the
        stator along t), ``f_raw`` (normal law before the safeguard)."""
        return self._evaluate(np.atleast_2d(np.asarray(u, float)),
                              np.atleast_2d(np.asarray(v, float)), phase, False, True)

    def evaluate(self, u, v, phase, jacobian: bool = True):
        u, v, single = time_last_states(u, v)
        if single:
            return first_sample(self._evaluate(u, v, phase, jacobian))
        nt = u.shape[1]
        if nt <= 2 * _CHUNK:
            return self._evaluate(u, v, phase, jacobian)
        # long batches in chunks whose ~50 temporaries stay in cache (2x faster at 4096)
        parts = [self._evaluate(u[:, i:i + _CHUNK], v[:, i:i + _CHUNK],
                                phase_slice(phase, slice(i, i + _CHUNK)), jacobian)
                 for i in range(0, nt, _CHUNK)]
        return tuple(None if parts[0][j] is None else
                     np.concatenate([p[j] for p in parts], axis=-1) for j in range(3))

    def _evaluate(self, u, v, phase, jacobian, want_state=False):
        a, ad, wr, ws = self._centres(u, v, phase)
        (ay, az), (vy, vz) = a, ad
        nt = ay.shape[0]
        d = np.sqrt(ay * ay + az * az)
        if d.min(initial=np.inf) > _TINY:
            dd = d
            inv = 1.0 / d
            ny, nz = a * inv
        else:  # exactly concentric rings: any normal will do (the force is 0 or ~k ε e^{−h/ε})
            pos = d > _TINY
            dd = np.where(pos, d, 1.0)
            inv = 1.0 / dd
            ny, nz = np.where(pos, ay * inv, 1.0), np.where(pos, az * inv, 0.0)
        # t = i n = (−nz, ny)
        delta = d - self.h
        ddot = ny * vy + nz * vz                     # δ̇ = n·ȧ
        w = ny * vz - nz * vy                        # |a| ψ̇ = t·ȧ
        law = self.law
        if jacobian:
            N, Nd, Nv = law.evaluate(delta, ddot)
        else:
            N = law.value(delta, ddot)
        mu, ct = self.mu, self.c_t
        slip = None
        Tf = Td = 0.0
        if mu > 0:
            if self.radius is not None:
                slip = w + wr * self.radius
                if self._stator_spool is not None:
                    slip -= ws * (self.radius + self.h)
                s, ds = friction_direction(slip, self.v_reg, derivative=jacobian)
            else:  # the seed's simplification R >> h: the direction of the relative spin
                slip = wr - ws
                s, ds = np.sign(slip), None
            Tf = mu * N * s                          # friction on the stator along t
        if ct > 0:
            whirl = self._whirl
            if whirl:
                vd = w
            else:
                p, dp = law.penetration(delta, jacobian)
                vd = w * (p * inv)                   # δ̇_t = δ₊ ψ̇ (4.6)
            if jacobian:
                Td, Tdd, Tdv = law.tangential(delta, vd, ct)
            else:
                Td = law.tangential(delta, vd, ct, derivatives=False)
        on_stator = self._on_stator
        T_rot = Tf + Td
        T_sta = T_rot if on_stator else Td
        if want_state:
            return dict(delta=delta, delta_dot=ddot, psi=np.arctan2(nz, ny), psi_dot=w / dd,
                        slip=slip, f_n=N, f_t=T_rot + np.zeros(nt),
                        f_raw=law.raw(delta, ddot)[0] + np.zeros(nt))
        # on the stator N n + T t (t = (−n_z, n_y)); on the rotor −(N n + T_rot t)
        f = np.empty((2 if self.grounded else 4, nt))
        if self.grounded or T_sta is not T_rot:
            fy, fz = f[0], f[1]
            np.multiply(N, ny, out=fy); fy -= T_rot * nz
            np.multiply(N, nz, out=fz); fz += T_rot * ny
            np.negative(f[0:2], out=f[0:2])
        if not self.grounded:
            fy, fz = f[2], f[3]
            np.multiply(N, ny, out=fy); fy -= T_sta * nz
            np.multiply(N, nz, out=fz); fz += T_sta * ny
            if T_sta is T_rot:
                np.negative(f[2:4], out=f[0:2])
        if not jacobian:
            return f, None, None

        # gradients wrt a and ȧ as (y, z) component pairs
        c1 = Nv * w / dd
        gNa = (Nd * ny - c1 * nz, Nd * nz + c1 * ny)  # ∇_a N = N_δ n + N_δ̇ (w/d) t
        gNv = (Nv * ny, Nv * nz)
        zero = np.zeros(nt)
        gTfa = gTfv = (zero, zero)
        if mu > 0:
            gTfa = (mu * s * gNa[0], mu * s * gNa[1])
            gTfv = (mu * s * gNv[0], mu * s * gNv[1])
            if ds is not None and self.v_reg:
                c2 = mu * N * ds
                c3 = c2 * ddot / dd                   # ∇_a v_t = ∇_a w = −(δ̇/d) t
                gTfa = (gTfa[0] + c3 * nz, gTfa[1] - c3 * ny)
                gTfv = (gTfv[0] - c2 * nz, gTfv[1] + c2 * ny)  # ∇_ȧ v_t = t
        gTda = gTdv = (zero, zero)
        if ct > 0:
            if whirl:   # ∇_a w = −(δ̇/d) t, ∇_ȧ w = t
                ka, kn, kv = -ddot / dd, 0.0, 1.0
            else:       # ∇(w p/d) = (p/d) ∇w + w (p' − p/d)/d n
                r = p / dd
                ka, kn, kv = -r * ddot / dd, w * (dp - r) / dd, r
            # ∇_a T_d = T_dδ n + T_dv (ka t + kn n), ∇_ȧ T_d = T_dv kv t
            an, at = Tdd + Tdv * kn, Tdv * ka
            gTda = (an * ny - at * nz, an * nz + at * ny)
            gTdv = (-Tdv * kv * nz, Tdv * kv * ny)

        def jac_a(T, gTa):
            # ∂(N n + T t)/∂a = n⊗∇N + (N/d) t⊗t + t⊗∇T − (T/d) n⊗t
            Nd_, Td_ = N / dd, T / dd
            J = np.empty((2, 2, nt))
            ty, tz = -nz, ny
            J[0, 0] = ny * gNa[0] + Nd_ * ty * ty + ty * gTa[0] - Td_ * ny * ty
            J[0, 1] = ny * gNa[1] + Nd_ * ty * tz + ty * gTa[1] - Td_ * ny * tz
            J[1, 0] = nz * gNa[0] + Nd_ * tz * ty + tz * gTa[0] - Td_ * nz * ty
            J[1, 1] = nz * gNa[1] + Nd_ * tz * tz + tz * gTa[1] - Td_ * nz * tz
            return J

        def jac_v(gTv):
            J = np.empty((2, 2, nt))
            J[0, 0] = ny * gNv[0] - nz * gTv[0]
            J[0, 1] = ny * gNv[1] - nz * gTv[1]
            J[1, 0] = nz * gNv[0] + ny * gTv[0]
            J[1, 1] = nz * gNv[1] + ny * gTv[1]
            return J

        gTa = (gTfa[0] + gTda[0], gTfa[1] + gTda[1])
        gTv = (gTfv[0] + gTdv[0], gTfv[1] + gTdv[1])
        Ar, Br = jac_a(T_rot, gTa), jac_v(gTv)
        if self.grounded:
            return f, -Ar, -Br
        if on_stator:
            As, Bs = Ar, Br
        else:  # friction ignored on the stator: only the tangential damping there
            As, Bs = jac_a(T_sta, gTda), jac_v(gTdv)
        Ju = np.empty((4, 4, nt)); Jv = np.empty((4, 4, nt))
        for J, X, Y in ((Ju, Ar, As), (Jv, Br, Bs)):
            J[0:2, 0:2] = -X; J[0:2, 2:4] = X
            J[2:4, 0:2] = Y;  J[2:4, 2:4] = -Y
        return f, Ju, Jv

    # --- reference ------------------------------------------------------------------------
    def force_reference(self, u, v, phase):
        """The same force by a straightforward per-sample loop in complex arithmetic, following
        the seed's formulas literally (2.5–2.10, 4.4, 4.6). An independent oracle for tests and
        the baseline of ``benchmarks/contact.py`` — not for production use."""
        u = np.atleast_2d(np.asarray(u, float)); v = np.atleast_2d(np.asarray(v, float))
        nt = u.shape[1]
        phr, wr = self._spin(phase, self.spool, nt, self.er != 0 or self.mu > 0)
        ss = self.params.get("stator_spool")
        phs, ws = self._spin(phase, ss, nt, True) if ss is not None else (np.zeros(nt),) * 2
        law, h, mu, ct = self.law, self.h, self.mu, self.c_t
        kind = law.name
        k, c = law.k, law.c
        eps = getattr(law, "eps", None)
        R = self.radius
        out = np.zeros((2 if self.grounded else 4, nt))
        for j in range(nt):
            rr = complex(u[0, j], u[1, j]); vr = complex(v[0, j], v[1, j])
            rs = vs = 0j
            if not self.grounded:
                rs = complex(u[2, j], u[3, j]); vs = complex(v[2, j], v[3, j])
            Wr, Ws = float(wr[j]), float(ws[j])
            er = self.er * cmath.exp(1j * float(phr[j]))
            es = self.es * cmath.exp(1j * float(phs[j]))
            a = rr + er - rs - es                                   # 2.5
            adot = vr + 1j * Wr * er - vs - 1j * Ws * es            # 2.6
            da = abs(a)
            e = a / da if da > 0 else 1.0 + 0j                      # e^{iψ}
            psidot = (adot.imag * a.real - a.imag * adot.real) / da ** 2 if da > 0 else 0.0  # 2.8
            delta = da - h
            ddot_c = adot - 1j * psidot * h * e                     # 2.9 (complex δ̇)
            ddn = (ddot_c * e.conjugate()).real                     # δ̇_n (4.5)
            # normal law, scalar
            if kind == "linear":
                pen, gate = max(delta, 0.0), (1.0 if delta > 0 else 0.0)
                fraw = (k * pen + c * gate * ddn) if delta > 0 else 0.0
            elif kind == "hunt_crossley":
                pen = max(delta, 0.0)
                gate = 1.5 * k * pen ** 1.5
                fraw = k * pen ** 1.5 * (1.0 + 1.5 * c * ddn)
            else:
                x = delta / eps
                sp = x + math.log1p(math.exp(-x)) if x > 0 else math.log1p(math.exp(x))
                pen, gate = eps * sp, 1.0 / (1.0 + math.exp(-x)) if x > -700 else 0.0
                fraw = k * pen + c * gate * ddn
            fn = max(fraw, 0.0) if law.safeguard else fraw
            # friction direction
            if R is not None:
                slip = (adot * e.conjugate()).imag + Wr * R - Ws * (R + h)
                s = math.tanh(slip / self.v_reg) if self.v_reg else math.copysign(1.0, slip) \
                    if slip != 0 else 0.0
            else:
                dW = Wr - Ws
                s = math.copysign(1.0, dW) if dW != 0 else 0.0
            # tangential damping velocity
            if self.params["tangential_velocity"] == "penetration":
                vd = pen * psidot
            else:
                vd = da * psidot
            fct = ct * gate * vd
            f_rotor_side = fn * e * (1 + 1j * mu * s) + 1j * e * fct   # on the stator, 2.10
            f_stator = f_rotor_side if self.params["friction_on_stator"] else \
                fn * e + 1j * e * fct
            out[0, j], out[1, j] = -f_rotor_side.real, -f_rotor_side.imag
            if not self.grounded:
                out[2, j], out[3, j] = f_stator.real, f_stator.imag
        return out


# --------------------------------------------------------------------------- compiled kernel
# fp: [h, k, c, eps, mu, c_t, R, v_reg, |ε_r|, ∠ε_r, |ε_s|, ∠ε_s, Re ε_s, Im ε_s, r_rotor, r_stator]
# ip: [law kind, safeguard, grounded, has stator spool, whirl, friction on stator, has R]

def _ring_kernel_parameters(el: "RingContact", spool_ratio) -> ElementKernel:
    ratio = lambda s: 1.0 if s is None else float(spool_ratio(s))  # noqa: E731
    (k, c, eps), (kind, safe) = law_kernel_parameters(el.law)
    fp = [el.h, k, c, eps, el.mu, el.c_t, 0.0 if el.radius is None else el.radius, el.v_reg,
          el._er_abs, el._er_phase, el._es_abs, el._es_phase, el.es.real, el.es.imag,
          ratio(el.spool), ratio(el._stator_spool) if el._stator_spool is not None else 0.0]
    ip = [kind, safe, int(el.grounded), int(el._stator_spool is not None), int(el._whirl),
          int(el._on_stator), int(el.radius is not None)]
    return ElementKernel(ring_contact_kernel, np.array(fp), np.array(ip, np.int64))


@jitted
def _half_angle_cos_sin(theta):
    """(cos θ, sin θ) as :func:`windmill_fe.problem.nonlinear.cos_sin` computes them."""
    t = math.tan(0.5 * theta)
    r = 1.0 / (1.0 + t * t)
    return r * 2.0 - 1.0, t * (2.0 * r)


@jitted
def _ring_jac_a(N, T, dd, ny, nz, gNa0, gNa1, gTa0, gTa1, sign, J, r0, c0):
    """J[r0:r0+2, c0:c0+2] = sign · ∂(N n + T t)/∂a (see RingContact._evaluate)."""
    Nd_, Td_ = N / dd, T / dd
    ty, tz = -nz, ny
    J[r0, c0] = sign * (ny * gNa0 + Nd_ * ty * ty + ty * gTa0 - Td_ * ny * ty)
    J[r0, c0 + 1] = sign * (ny * gNa1 + Nd_ * ty * tz + ty * gTa1 - Td_ * ny * tz)
    J[r0 + 1, c0] = sign * (nz * gNa0 + Nd_ * tz * ty + tz * gTa0 - Td_ * nz * ty)
    J[r0 + 1, c0 + 1] = sign * (nz * gNa1 + Nd_ * tz * tz + tz * gTa1 - Td_ * nz * tz)


@jitted
def _ring_jac_v(ny, nz, gNv0, gNv1, gTv0, gTv1, sign, J, r0, c0):
    J[r0, c0] = sign * (ny * gNv0 - nz * gTv0)
    J[r0, c0 + 1] = sign * (ny * gNv1 - nz * gTv1)
    J[r0 + 1, c0] = sign * (nz * gNv0 + ny * gTv0)
    J[r0 + 1, c0 + 1] = sign * (nz * gNv1 + ny * gTv1)


@jitted
def ring_contact_kernel(u, v, phi, omega, fp, ip, f, Ju, Jv, jac):
    """One sample of :meth:`RingContact.evaluate` (same formulas, same order of operations)."""
    h, k, c, eps, mu, ct, R, v_reg = fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], fp[6], fp[7]
    er_abs, er_ph, es_abs, es_ph, es_y, es_z = fp[8], fp[9], fp[10], fp[11], fp[12], fp[13]
    kind, safe, grounded, spins, whirl, on_stator, has_r = (ip[0], ip[1], ip[2], ip[3], ip[4],
                                                            ip[5], ip[6])
    phr, wr = fp[14] * phi, fp[14] * omega
    if grounded:
        ay, az, vy, vz = u[0], u[1], v[0], v[1]
    else:
        ay, az, vy, vz = u[0] - u[2], u[1] - u[3], v[0] - v[2], v[1] - v[3]
    if er_abs != 0:
        cy, cz = _half_angle_cos_sin(phr + er_ph if er_ph else phr)
        ey, ez = cy * er_abs, cz * er_abs
        ay += ey
        az += ez
        vy -= ez * wr
        vz += ey * wr
    phs = ws = 0.0
    if spins:
        phs, ws = fp[15] * phi, fp[15] * omega
    if es_abs != 0:
        if not spins:
            ay -= es_y
            az -= es_z
        else:
            cy, cz = _half_angle_cos_sin(phs + es_ph if es_ph else phs)
            ey, ez = cy * -es_abs, cz * -es_abs
            ay += ey
            az += ez
            vy -= ez * ws
            vz += ey * ws
    d = math.sqrt(ay * ay + az * az)
    if d > 1e-300:
        dd = d
        inv = 1.0 / d
        ny, nz = ay * inv, az * inv
    else:
        dd, inv, ny, nz = 1.0, 1.0, 1.0, 0.0
    delta = d - h
    ddot = ny * vy + nz * vz
    w = ny * vz - nz * vy
    N, Nd, Nv = normal_law_scalar(kind, k, c, eps, safe, delta, ddot)
    Tf = Td = 0.0
    s = ds = 0.0
    if mu > 0:
        if has_r:
            slip = w + wr * R
            if spins:
                slip -= ws * (R + h)
            s, ds = friction_direction_scalar(slip, v_reg)
        else:
            s, ds = friction_direction_scalar(wr - ws, 0.0)
        Tf = mu * N * s
    p = dp = 0.0
    Tdd = Tdv = 0.0
    if ct > 0:
        if whirl:
            vd = w
        else:
            p, dp = penetration_scalar(kind, eps, delta)
            vd = w * (p * inv)
        g, dg = gate_scalar(kind, k, eps, delta)
        Td, Tdd, Tdv = ct * g * vd, ct * dg * vd, ct * g + 0.0 * vd
    T_rot = Tf + Td
    T_sta = T_rot if on_stator else Td
    f[0] = -(N * ny - T_rot * nz)
    f[1] = -(N * nz + T_rot * ny)
    if not grounded:
        f[2] = N * ny - T_sta * nz
        f[3] = N * nz + T_sta * ny
    if not jac:
        return
    c1 = Nv * w / dd
    gNa0, gNa1 = Nd * ny - c1 * nz, Nd * nz + c1 * ny
    gNv0, gNv1 = Nv * ny, Nv * nz
    gTfa0 = gTfa1 = gTfv0 = gTfv1 = 0.0
    if mu > 0:
        gTfa0, gTfa1 = mu * s * gNa0, mu * s * gNa1
        gTfv0, gTfv1 = mu * s * gNv0, mu * s * gNv1
        if has_r and v_reg:
            c2 = mu * N * ds
            c3 = c2 * ddot / dd
            gTfa0, gTfa1 = gTfa0 + c3 * nz, gTfa1 - c3 * ny
            gTfv0, gTfv1 = gTfv0 - c2 * nz, gTfv1 + c2 * ny
    gTda0 = gTda1 = gTdv0 = gTdv1 = 0.0
    if ct > 0:
        if whirl:
            ka, kn, kv = -ddot / dd, 0.0, 1.0
        else:
            r = p / dd
            ka, kn, kv = -r * ddot / dd, w * (dp - r) / dd, r
        an, at = Tdd + Tdv * kn, Tdv * ka
        gTda0, gTda1 = an * ny - at * nz, an * nz + at * ny
        gTdv0, gTdv1 = -Tdv * kv * nz, Tdv * kv * ny
    gTa0, gTa1 = gTfa0 + gTda0, gTfa1 + gTda1
    gTv0, gTv1 = gTfv0 + gTdv0, gTfv1 + gTdv1
    _ring_jac_a(N, T_rot, dd, ny, nz, gNa0, gNa1, gTa0, gTa1, -1.0, Ju, 0, 0)
    _ring_jac_v(ny, nz, gNv0, gNv1, gTv0, gTv1, -1.0, Jv, 0, 0)
    if grounded:
        return
    for i in range(2):
        for j in range(2):
            Ju[i, j + 2] = -Ju[i, j]
            Jv[i, j + 2] = -Jv[i, j]
    if on_stator:
        for i in range(2):
            for j in range(2):
                Ju[i + 2, j] = -Ju[i, j]
                Jv[i + 2, j] = -Jv[i, j]
    else:
        _ring_jac_a(N, T_sta, dd, ny, nz, gNa0, gNa1, gTda0, gTda1, 1.0, Ju, 2, 0)
        _ring_jac_v(ny, nz, gNv0, gNv1, gTdv0, gTdv1, 1.0, Jv, 2, 0)
    for i in range(2):
        for j in range(2):
            Ju[i + 2, j + 2] = -Ju[i + 2, j]
            Jv[i + 2, j + 2] = -Jv[i + 2, j]
