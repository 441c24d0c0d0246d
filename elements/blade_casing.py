"""Blade-tip / casing rub: the blades of a rotating disc against a (flexible) casing ring
(seed 2.3: "the contact load on the blade can then be distributed among the two neighbouring
casing nodes, be they interpolated … or actual nodes"; section 4.6: blades of irregular lengths).

Blades. ``blades`` B blades on the disc node ``disc_node``, blade b at angle β_b at φ = 0
(``blade_angles``, default 2πb/B) with tip radius ρ_b = ``hub_radius`` + L_b (``blade_length``,
or per blade ``blade_lengths`` for mistuning / wear); ``missing`` lists blade indices that are
absent (a lost blade). The tips turn with the element's spool angle φ (none: the reference):

    p_b = X_d + r_d + ρ_b e_r(ψ_b),     ψ_b = β_b + φ [+ r_x if ``torsion``]

with X_d the disc node's position and r_d its (uy, uz) displacement. With ``torsion: true`` the
disc node's rx is a DOF: it twists the tip angle and receives the friction (and normal) moment.

Casing. ``casing`` is a ring of FE nodes (angular order; centre, angles, radii from the
coordinates) — or, without nodes, a rigid grounded circle of ``casing_radius`` about the disc
node's axis (``casing_centre`` to offset it). The casing moves rigidly with the a_0 (mean)
translation U_c of its nodes and deforms with the radial field w_r = e_r·(u − U_c) interpolated
in angle by ``interpolation``: ``linear`` shape functions between the two neighbouring casing
nodes (the seed's default) or ``fourier`` — the exact Fourier interpolant of the ring
(``points: N`` snaps the contact to the nearest of N interpolated points instead).

Contact per blade (exact geometry, no small-angle pairing): a = p_b − (c_c + U_c) = |a| n,
t = e_x × n, θ = ∠a the contact angle about the (moving) casing centre,

    δ_b = |a| − ρ_c(θ),     ρ_c(θ) = Σ_j N_j(θ) (R_j + w_r,j)      (penetration, > 0 in contact)

so a rigid casing gives the closed form δ = |tip − centre| − R_casing, and a rigid translation of
disc and casing together leaves δ unchanged (objectivity). δ̇ is the exact time derivative
(tip velocity ṙ_d + ρ_b ψ̇ e_t(ψ), ψ̇ = Ω + ṙ_x, casing velocities); the slip velocity of the tip
over the casing is v_s = t·(ȧ) − Σ_j N_j ẇ_t,j. Normal law and friction from ``contact_laws``
(same keys as ``ring_contact``); ``k_blade`` puts the blade's radial stiffness in series with the
contact (k_eff = 1/(1/k_c + 1/k_blade); linear and smooth_linear laws).

Forces. The generalized force is f = −f_n ∇δ + F_t ∇v_s with F_t = −μ f_n s(v_s) − c_t g(δ) v_s:
on the blade (disc node) the force −f_n n + F_t t at the tip — plus its moment about x on rx
with ``torsion`` — and on the casing nodes the reaction distributed by the shape functions N_j
(and the rigid-translation part by the a_0 row). Using ∇δ (which includes the casing surface
slope ρ_c′(θ)) makes a frictionless elastic contact exactly conservative. ``friction_on_casing:
false`` drops the Coulomb force from the casing (the seed's 2.20 variant).

Jacobians are analytic (Hessian of δ and derivative of ∇v_s included), vectorized over samples ×
blades and summed over blades by one batched matrix product per block of samples. With
``interpolation: linear`` the casing shape functions have kinks at the node angles (the Jacobian
is exact away from them).

Local DOFs: disc (uy, uz[, rx]) then every casing node's (uy, uz).
"""
from __future__ import annotations

import math

import numpy as np

from windmill_fe.element import Field, time_last_states
from windmill_fe.element.compact import CompactJacobian
from windmill_fe.element.glyphs import Blades, ContactMarkers, GapNodes, NodeBand
from windmill_fe.element.kernels import ElementKernel
from windmill_fe.element.motion import spool_motion

from .blade_casing_jacobian import compact, expand
from .blade_casing_kernel import blade_casing_kernel
from .bound_contact import CoordinateBoundContact, coords_callable
from .casing_shapes import FourierShape, LinearShape
from .contact_laws import (build_law, contact_law_fields, coulomb, law_cross_check,
                           law_kernel_parameters, law_tangential, with_defaults)
from .fourier_ring import FourierRing, ring_geometry

_BLOCK = 128


class BladeCasingContact(CoordinateBoundContact):
    type_name = "blade_casing_contact"
    summary = ("blade tips of a rotating disc against a casing ring (mistuning, missing blades, "
               "flexible casing, friction)")
    fields = {
        "disc_node": Field("node", required=True, doc="node of the disc centre carrying the "
                           "blades (uy, uz; rx with torsion)"),
        "blades": Field("int", required=True, check="positive", doc="number of blade slots B"),
        "blade_angles": Field("floats", unit="angle",
                              doc="angle of each blade at φ = 0 [rad] (default 2πb/B)"),
        "hub_radius": Field("float", default=0.0, unit="length", check="nonnegative",
                            doc="radius of the blade roots [m] (tip radius = hub + length)"),
        "blade_length": Field("float", unit="length", check="positive",
                              doc="nominal blade length [m]"),
        "blade_lengths": Field("floats", unit="length",
                               doc="length of each blade [m] (mistuning, wear)"),
        "missing": Field("floats", doc="indices (0-based) of absent blades"),
        "casing": Field("nodes", doc="casing ring nodes, in angular order; omitted: a rigid "
                        "grounded circle of casing_radius"),
        "casing_radius": Field("float", unit="length", check="positive",
                               doc="radius of a rigid grounded casing [m] (no casing nodes)"),
        "casing_centre": Field("floats", length=2, unit="length",
                               doc="(y, z) of the rigid casing centre [m] (default: the disc "
                               "node's axis)"),
        "interpolation": Field("choice", default="linear", choices=("linear", "fourier"),
                               doc="distribution to the casing nodes: linear shape functions "
                               "between the two neighbouring nodes, or the Fourier interpolant"),
        "points": Field("int", check="positive",
                        doc="with fourier: snap the contact to the nearest of N interpolated "
                        "points (default: the exact contact angle)"),
        "k_blade": Field("float", check="positive",
                         doc="radial blade stiffness in series with the contact [N/m]"),
        "torsion": Field("bool", default=False,
                         doc="the disc node's rx is a DOF: twists the tips, takes the moment"),
        "friction_on_casing": Field("bool", default=True,
                                    doc="friction acts on blade and casing; false: ignored on the "
                                    "casing (seed 2.20)"),
        **contact_law_fields(),
        "block": Field("int", default=_BLOCK, check="positive",
                       doc="samples evaluated together (memory bound)"),
    }

    def refresh(self):
        """Re-read ``params`` after a change (continuation in μ, k_c, blade length …):
        validates them as the constructor does (ValueError) and rebuilds the cached blades and
        friction data, and — for an element already bound to its node coordinates — the
        casing geometry and law."""
        self.params = with_defaults(type(self), self.params)
        p = self.params
        B = int(p["blades"])
        ang = (np.asarray(p["blade_angles"], float) if p.get("blade_angles") is not None
               else 2 * np.pi * np.arange(B) / B)
        if p.get("blade_lengths") is not None:
            L = np.asarray(p["blade_lengths"], float)
        else:
            L = np.full(B, float(p["blade_length"]))
        missing = sorted({int(round(m)) for m in (p.get("missing") or [])})
        keep = np.setdiff1d(np.arange(B), missing)
        self.blade_index = keep
        self.beta = ang[keep]
        self.rho = float(p["hub_radius"]) + L[keep]
        self.mu = float(p["mu"])
        self.c_t = float(p["c_t"])
        self.v_reg = float(p["slip_regularization"])
        self.torsion = bool(p["torsion"])
        self.rigid = p.get("casing") is None
        self._rebind()

    @classmethod
    def cross_check(cls, p):
        out = law_cross_check(p)
        B = p.get("blades")
        if B is None:
            return out
        for key in ("blade_angles", "blade_lengths"):
            if p.get(key) is not None and len(p[key]) != B:
                out.append((key, f"{len(p[key])} values given for {B} blades"))
        if p.get("blade_lengths") is not None:
            if any(x <= 0 for x in p["blade_lengths"]):
                out.append(("blade_lengths", "blade lengths must be > 0"))
            if p.get("blade_length") is not None:
                out.append(("blade_length", "give blade_length or blade_lengths, not both"))
        elif p.get("blade_length") is None:
            out.append(("blade_length", "give blade_length (or blade_lengths per blade)"))
        miss = p.get("missing") or []
        bad = [m for m in miss if float(m) != int(round(float(m))) or not 0 <= m < B]
        if bad:
            out.append(("missing", f"blade indices must be integers in 0..{B - 1}, found {bad}"))
        elif len({int(m) for m in miss}) >= B:
            out.append(("missing", "every blade is missing"))
        if (p.get("casing") is None) == (p.get("casing_radius") is None):
            out.append(("casing", "give casing (ring nodes) or casing_radius (rigid grounded "
                        "casing), exactly one"))
        if p.get("casing") is not None:
            cas = list(p["casing"])
            if len(cas) < 3:
                out.append(("casing", f"a casing ring needs at least 3 nodes, found {len(cas)}"))
            elif len(set(cas)) != len(cas):
                out.append(("casing", "the casing lists a node twice"))
            if p.get("disc_node") in cas:
                out.append(("casing", "the disc node cannot be a casing node"))
            if p.get("casing_centre") is not None:
                out.append(("casing_centre", "casing_centre is for a rigid casing_radius casing "
                            "(a casing ring's centre comes from its nodes)"))
        if p.get("interpolation", "linear") == "fourier" and p.get("casing") is None:
            out.append(("interpolation", "fourier interpolation needs casing nodes"))
        if p.get("points") is not None and p.get("interpolation", "linear") != "fourier":
            out.append(("points", "points is for interpolation: fourier"))
        if p.get("k_blade") is not None and p.get("law", "linear") == "hunt_crossley":
            out.append(("k_blade", "a blade stiffness in series needs a linear law (linear, "
                        "smooth_linear)"))
        return out

    # --- protocol ---------------------------------------------------------------------
    @property
    def nodes(self):
        d = (int(self.params["disc_node"]),)
        return d if self.rigid else d + tuple(int(n) for n in self.params["casing"])

    def dofs(self):
        d = int(self.params["disc_node"])
        out = [(d, "uy"), (d, "uz")] + ([(d, "rx")] if self.torsion else [])
        if not self.rigid:
            out += [(int(n), c) for n in self.params["casing"] for c in ("uy", "uz")]
        return tuple(out)

    def clearance(self):
        """The mean tip clearance R_c − |a_b| [m] at rest (None before binding)."""
        return self._clearance if self._bound else None

    def glyphs(self, coords):
        """The blades on the disc node; the rigid casing ring, or the band through the casing
        nodes, which stand their gap (node radius − largest tip radius) off the tips."""
        p = self.params
        dn = int(p["disc_node"])
        xd = np.asarray(coords([dn])[0], float)
        tip = float(np.max(self.rho)) if len(self.rho) else float(p.get("hub_radius") or 0.0)
        hub = float(p.get("hub_radius") or 0.0)
        if self.rigid:
            cc = (np.asarray(p["casing_centre"], float) if p.get("casing_centre") is not None
                  else xd[1:])
            Rc = float(p["casing_radius"])
            return [Blades(dn, self.beta, hub, self.rho, Rc - tip, (cc, Rc), self.blade_index)]
        cas = [int(n) for n in p["casing"]]
        pts = np.asarray(coords(cas), float)
        d = pts[:, 1:] - pts[:, 1:].mean(axis=0)
        R = np.hypot(d[:, 0], d[:, 1])
        dirs = np.column_stack([np.zeros(len(R)), d / R[:, None]])
        return [Blades(dn, self.beta, hub, self.rho, float(np.min(R)) - tip,
                       index=self.blade_index),
                NodeBand(tuple(cas)), GapNodes(tuple(cas), dirs, R - tip)]

    def contact_markers(self, u, v, phase):
        """One contact point per blade present (at its tip), normal force f_n (B, n_t)."""
        return ContactMarkers(np.asarray(self.kinematics(u, v, phase)["f_n"]))

    # --- geometry -------------------------------------------------------------------------
    def bind(self, coords) -> list[tuple[str, str]]:
        """Geometry from node coordinates (callable ids -> (n, 3), a Model or a dict)."""
        self._coords = coords  # as given: a dict or a Model method pickles, a lambda may not
        self._D_key = None     # the cached shared directions depend on the casing
        coords = coords_callable(coords)
        p = self.params
        xd = coords([p["disc_node"]])[0]
        self.disc_xyz = xd
        problems = []
        if self.rigid:
            cc = (np.asarray(p["casing_centre"], float) if p.get("casing_centre") is not None
                  else xd[1:].copy())
            self.cc = cc
            self.nc = 0
            self.Rc = float(p["casing_radius"])
            scale = self.Rc
        else:
            geo = ring_geometry(coords(p["casing"]))
            problems += [("casing", m) for m in geo.problems]
            if problems:
                return problems
            self.geo = geo
            self.cc = geo.centre
            self.nc = geo.n
            self.F = FourierRing(geo.angles, uniform=geo.uniform)
            self.Cw = self.F.A[0].copy()                     # a_0 row: rigid translation
            self.ca, self.sa = np.cos(geo.angles), np.sin(geo.angles)
            self.Rn = geo.radii
            self.Rc = geo.mean_radius
            scale = self.Rc
            if abs(geo.x - xd[0]) > 1e-6 * scale:
                problems.append(("casing", f"the casing ring (x = {geo.x:g}) is not in the disc "
                                 f"node's plane (x = {xd[0]:g})"))
            order = np.argsort(np.mod(geo.angles, 2 * np.pi))
            self._order = order
            self._sorted = np.mod(geo.angles, 2 * np.pi)[order]
        self.c0 = xd[1:] - self.cc                                # disc axis − casing centre
        tip = np.hypot(*(self.c0[:, None] + self.rho * np.stack([np.cos(self.beta),
                                                                   np.sin(self.beta)])))
        clear = float(np.mean(self.Rc - tip))
        if np.any(self.rho >= 2 * self.Rc):
            problems.append(("blade_length", "blade tips reach beyond the casing diameter"))
        if problems:
            return problems
        self._clearance = clear
        kb = p.get("k_blade")
        kscale = 1.0 if kb is None else float(kb) / (float(kb) + float(p["k_c"]))
        self.law = build_law(p, max(abs(clear), 1e-6 * scale), k_scale=kscale)
        self._bound = True
        return []

    # --- spool ----------------------------------------------------------------------------
    def _spin(self, phase, nt):
        return spool_motion(phase, self.spool, nt, need_speed=self.velocity_dependent,
                            who=f"{self.name}: blade_casing_contact",
                            why="friction, contact damping")

    # --- casing shape functions -----------------------------------------------------------
    def _shape(self, theta, second: bool = True):
        """Shape-function evaluator at contact angles θ (T, B): linear (sparse) or Fourier
        (dense; N'' only if ``second``; ``points`` snaps θ to the interpolation grid)."""
        nc = self.nc
        if self.params["interpolation"] == "fourier":
            F = self.F
            K = self.params.get("points")
            if K:
                a0 = float(self.geo.angles[0])
                step = 2 * np.pi / int(K)
                th = a0 + np.round((theta - a0) / step) * step
                S0 = F.basis(th)
                z = np.zeros_like(S0)
                return FourierShape((S0, z, z), F.A, self.ca, self.sa)
            b = F.bases(theta, 2 if second else 1)
            if not second:
                b.append(np.zeros_like(b[0]))
            return FourierShape(tuple(b), F.A, self.ca, self.sa)
        s = self._sorted
        if self.geo.uniform:   # equally spaced nodes: the interval by division, no search
            step = 2 * np.pi / nc
            x = np.mod(theta - s[0], 2 * np.pi) / step
            k = np.minimum(x.astype(np.intp), nc - 1)
            return LinearShape(self._order[k], self._order[(k + 1) % nc], x - k,
                                np.full(theta.shape, step), nc, self.ca, self.sa)
        th = np.mod(theta, 2 * np.pi)
        k = np.searchsorted(s, th, side="right") - 1          # −1: below the first node
        kk = np.where(k < 0, nc - 1, k)                        # interval start (sorted index)
        k1 = (kk + 1) % nc
        lo = s[kk] - np.where(k < 0, 2 * np.pi, 0.0)
        hi = s[k1] + np.where(k == nc - 1, 2 * np.pi, 0.0)
        width = hi - lo
        return LinearShape(self._order[kk], self._order[k1], (th - lo) / width, width, nc,
                            self.ca, self.sa)

    # --- evaluation ---------------------------------------------------------------------
    def compiled_kernel(self, spool_ratio):
        """The compiled per-sample kernel (:func:`blade_casing_kernel`,
        windmill_fe.element.kernels) for a rigid casing or a casing ring with linear shape
        functions or Fourier interpolation (the shape functions N⁽ᵏ⁾ = S⁽ᵏ⁾(θ) A per blade;
        ``points``: θ snapped to the grid)."""
        self._require_bound()
        ratio = 1.0 if self.spool is None else float(spool_ratio(self.spool))
        (k, c, eps), (kind, safe) = law_kernel_parameters(self.law)
        head = [self.c0[0], self.c0[1], self.Rc, k, c, eps, self.mu, self.c_t, self.v_reg, ratio]
        if self.rigid:
            fp = np.concatenate([head, self.rho, self.beta])
            ip = [kind, safe, int(self.torsion), len(self.rho), 0, 1, 1]
            return ElementKernel(blade_casing_kernel, fp, np.array(ip, np.int64))
        fourier = self.params["interpolation"] == "fourier"
        fp = np.concatenate([head, self.rho, self.beta, self.Cw, self.ca, self.sa, self.Rn,
                             self._sorted] + (self._fourier_kernel_parameters() if fourier
                                              else []))
        ip = np.concatenate([[kind, safe, int(self.torsion), len(self.rho), self.nc,
                              int(self.geo.uniform), int(bool(self.params["friction_on_casing"]))],
                             self._order, [int(fourier), self.F.n_q if fourier else 0,
                                           int(self.params.get("points") or 0) if fourier
                                           else 0]])
        return ElementKernel(blade_casing_kernel, fp, np.array(ip, np.int64))

    def _fourier_kernel_parameters(self):
        """The kernel's Fourier-casing parameters: A (n_q × n_c), α_0 and the snapping step
        2π/N of ``points`` (0 without)."""
        K = self.params.get("points")
        return [self.F.A.ravel(), [float(self.geo.angles[0]), 2 * np.pi / int(K) if K else 0.0]]

    def evaluate_bound(self, u, v, phase, jacobian: bool):
        nt = u.shape[1]
        phi, om = self._spin(phase, nt)
        n = u.shape[0]
        ut, vt = np.ascontiguousarray(u.T), np.ascontiguousarray(v.T)
        f = np.empty((nt, n))
        Ju = np.empty((nt, n, n)) if jacobian else None
        Jv = np.empty((nt, n, n)) if jacobian else None
        block = int(self.params["block"])
        for s0 in range(0, nt, block):   # blocks of samples bound the memory, not a sample loop
            sl = slice(s0, min(nt, s0 + block))
            r = self._block(ut[sl], vt[sl], phi[sl], om[sl], jacobian,
                            out=(Ju[sl], Jv[sl]) if jacobian else None)
            f[sl] = r[0]
        if not jacobian:
            return f.T, None, None
        return f.T, np.moveaxis(Ju, 0, -1), np.moveaxis(Jv, 0, -1)

    def evaluate_compact(self, u, v, phase):
        """(f, ∂f/∂u, ∂f/∂v) with the Jacobians as
        :class:`~windmill_fe.element.compact.CompactJacobian` (S on :meth:`local_pattern`,
        Q = :meth:`shared_directions`): linear shape functions on a flexible casing; None
        otherwise (Fourier or rigid casing: every pair is coupled, the dense arrays)."""
        if not self.nc or self.params["interpolation"] != "linear":
            return None
        u, v, single = time_last_states(u, v)
        if single:
            return None
        self._require_bound()
        nt = u.shape[1]
        phi, om = self._spin(phase, nt)
        n = u.shape[0]
        slot, rows, cols = self._pattern_slots()
        ut, vt = np.ascontiguousarray(u.T), np.ascontiguousarray(v.T)
        f = np.empty((nt, n))
        parts = [(np.empty((nt, rows.size)), np.empty((nt, 2, n)), np.empty((nt, n, 2)))
                 for _ in range(2)]
        block = int(self.params["block"])
        for s0 in range(0, nt, block):   # blocks of samples bound the memory, not a sample loop
            sl = slice(s0, min(nt, s0 + block))
            f[sl] = self._block(ut[sl], vt[sl], phi[sl], om[sl], True, out=tuple(
                tuple(x[sl] for x in p) for p in parts), slot=slot)[0]
        Q = self.shared_directions()
        return (f.T,) + tuple(CompactJacobian(rows, cols, S, Q, A, B) for S, A, B in parts)

    def _pattern_slots(self):
        """(slot (n_loc, n_loc) column of each local-pattern pair, −1 off it; rows, cols of
        the pairs in row-major order), cached."""
        P = self.local_pattern()
        if getattr(self, "_slots_for", None) is None or self._slots_for[0].shape != P.shape \
                or not np.array_equal(self._slots_for[0], P):
            rows, cols = np.nonzero(P)
            slot = np.full(P.shape, -1, np.int64)
            slot[rows, cols] = np.arange(rows.size)
            self._slots_for = (P, slot, rows, cols)
        return self._slots_for[1:]

    def kinematics(self, u, v, phase):
        """Per-blade state, each (B_present, n_t): ``delta`` (penetration), ``delta_dot``,
        ``slip`` (v_s), ``f_n``, ``f_t`` (tangential force on the blade along t), ``theta``
        (contact angle about the casing centre), ``tip_radius`` |a|; plus ``blade`` (indices
        of the blades present)."""
        self._require_bound()
        u, v = np.asarray(u, float), np.asarray(v, float)
        if u.ndim == 1:
            u, v = u[:, None], v[:, None]
        phi, om = self._spin(phase, u.shape[1])
        st = self._block(u.T, v.T, phi, om, False, state=True)
        out = {k: x.T for k, x in st.items()}
        out["blade"] = self.blade_index
        return out

    def _block(self, u, v, phi, om, jacobian, state=False, out=None, slot=None):
        T = u.shape[0]
        nd = 3 if self.torsion else 2
        nc = self.nc
        rho = self.rho[None, :]
        psi = self.beta[None, :] + phi[:, None]
        zpsi = np.broadcast_to(om[:, None], psi.shape).copy()         # ψ̇
        if self.torsion:
            psi = psi + u[:, 2:3]
            zpsi = zpsi + v[:, 2:3]
        cp, sp = np.cos(psi), np.sin(psi)
        ay = self.c0[0] + u[:, 0:1] + rho * cp
        az = self.c0[1] + u[:, 1:2] + rho * sp
        ady = v[:, 0:1] - rho * zpsi * sp
        adz = v[:, 1:2] + rho * zpsi * cp
        if nc:
            uc, vc = u[:, nd:], v[:, nd:]
            Uy, Uz = uc[:, 0::2] @ self.Cw, uc[:, 1::2] @ self.Cw
            Vy, Vz = vc[:, 0::2] @ self.Cw, vc[:, 1::2] @ self.Cw
            ay = ay - Uy[:, None]; az = az - Uz[:, None]
            ady = ady - Vy[:, None]; adz = adz - Vz[:, None]
            dy, dz = uc[:, 0::2] - Uy[:, None], uc[:, 1::2] - Uz[:, None]
            wr = self.ca * dy + self.sa * dz                          # (T, n_c)
            dvy, dvz = vc[:, 0::2] - Vy[:, None], vc[:, 1::2] - Vz[:, None]
            wrd = self.ca * dvy + self.sa * dvz
            wtd = -self.sa * dvy + self.ca * dvz
        d = np.hypot(ay, az)
        ny, nz = ay / d, az / d
        ty, tz = -nz, ny
        theta = np.arctan2(az, ay)
        if nc:
            S = self._shape(theta, second=jacobian)
            rv = self.Rn[None, :] + wr
            h, hp = S.dot(0, rv), S.dot(1, rv)
            hpp = S.dot(2, rv) if jacobian else None
            Nwr, Nwt = S.dot(0, wrd), S.dot(0, wtd)
        else:
            h = np.full_like(d, self.Rc)
            hp = hpp = Nwr = Nwt = np.zeros_like(d)
        delta = d - h
        gay, gaz = ny - hp / d * ty, nz - hp / d * tz                  # ∂δ/∂a
        adn = ady * ny + adz * nz
        adt = ady * ty + adz * tz
        ddot = gay * ady + gaz * adz - Nwr
        vs = adt - Nwt
        law, mu = self.law, self.mu
        if jacobian:
            fn, fnd, fndd = law.evaluate(delta, ddot)
        else:   # force only: no derivatives
            fn = law.value(delta, ddot)
        Ftc = Ftc_fn = Ftc_v = 0.0
        if mu > 0:
            Ftc, Ftc_fn, Ftc_v = coulomb(fn, vs, mu, self.v_reg)
        Ftd, Ftd_d, Ftd_v = law_tangential(law, delta, vs, self.c_t)
        if state:
            return dict(delta=delta, delta_dot=ddot, slip=vs, f_n=fn, f_t=Ftc + Ftd,
                        theta=theta, tip_radius=d)
        on_c = bool(self.params["friction_on_casing"])
        Ft = Ftc + Ftd
        Ft_cas = Ft if on_c else Ftd + 0.0 * fn
        # --- force: f = −f_n ∇δ + F_t ∇v_s, summed over blades -------------------------
        x2y = -fn * gay + Ft * ty
        x2z = -fn * gaz + Ft * tz
        f = np.zeros((T, nd + 2 * nc))
        f[:, 0] = x2y.sum(axis=1)
        f[:, 1] = x2z.sum(axis=1)
        if self.torsion:   # ψ component: ρ t_ψ·x2 (moment about x)
            f[:, 2] = (rho * (-sp * x2y + cp * x2z)).sum(axis=1)
        if nc:
            cy = (-fn * gay + Ft_cas * ty).sum(axis=1)
            cz = (-fn * gaz + Ft_cas * tz).sum(axis=1)
            yr = S.scatter(0, fn)                                      # −f_n·(−N)
            yt = S.scatter(0, -Ft_cas)
            f[:, nd:] = self._casing_part(cy, cz, yr, yt)
        if not jacobian:
            return f, None, None
        # --- Jacobian: Σ_blades of outer products, in a compact basis per blade -----------
        # every z-space vector is D s + Σ_i γ_i P_i: s = (x_y, x_z, ψ, X_y, X_z) on the shared
        # directions (disc, ψ, casing rigid translation −C), γ on the blade's casing fields
        # P = (E_rᵀN, E_rᵀN', E_tᵀN, E_tᵀN') — so Σ_b is a 9×9 product per blade.
        if nc:
            (pc, ps), (pcp, psp) = S.proj(0), S.proj(1)
            ErN = np.stack([pc, ps], -1)                            # Σ_k e_r(α_k) N_k
            ErNp = np.stack([pcp, psp], -1)
            EtN = np.stack([-ps, pc], -1)
            EtNp = np.stack([-psp, pcp], -1)
        mtp = (-sp, cp)

        def cv(x=None, psi=None, ar=None, br=None, at=None, bt=None, masked=False):
            out = np.zeros((T, d.shape[1], 9))
            X = np.zeros((T, d.shape[1], 2))
            if x is not None:
                out[..., 0], out[..., 1] = x
                out[..., 2] = rho * (mtp[0] * x[0] + mtp[1] * x[1])
                X[..., 0], X[..., 1] = x
            if psi is not None:
                out[..., 2] += psi
            if nc and not masked:
                for k, (c, E) in enumerate(((ar, ErN), (br, ErNp), (at, EtN), (bt, EtNp))):
                    if c is not None:
                        c = np.broadcast_to(np.asarray(c, float), d.shape)
                        out[..., 5 + k] = c
                        X += c[..., None] * E
                out[..., 3:5] = X
            return out

        G_d = cv(x=(gay, gaz), ar=-1.0)                          # ∇δ
        J_t = cv(x=(ty, tz), at=-1.0)                            # ∇v_s
        A_n = cv(x=(ny, nz))
        A_t = cv(x=(ty, tz))
        E_p = cv(psi=1.0)
        c1 = (1.0 - hpp / d) / d
        c2 = hp / d ** 2
        cpsi = -rho * (gay * cp + gaz * sp)
        Hy = c1 * adt * ty + c2 * (adt * ny + adn * ty)          # ∇²δ ż
        Hz = c1 * adt * tz + c2 * (adt * nz + adn * tz)
        if nc:
            Npwr, Npwt = S.dot(1, wrd), S.dot(1, wtd)
        else:
            Npwr = Npwt = np.zeros_like(d)
        Hy = Hy - ty * Npwr / d
        Hz = Hz - tz * Npwr / d
        Hd = cv(x=(Hy, Hz), br=-adt / d, psi=cpsi * zpsi)
        ect = -rho * (cp * ty + sp * tz)                         # −ρ e_ψ·t
        Vz = cv(x=(-ty * (adn + Npwt) / d, -tz * (adn + Npwt) / d), psi=ect * zpsi)
        B_r = cv(br=1.0)
        B_t = cv(bt=1.0)
        dFn_z = fnd[..., None] * G_d + fndd[..., None] * Hd
        sc = lambda w, X: np.asarray(w)[..., None] * X
        # Ku = Σ_m left_m ⊗ right_m per (sample, blade), summed by one batched matmul
        ku = [(G_d, -dFn_z), (A_t, sc(-fn * c1, A_t) + sc(-fn * c2, A_n) + sc(fn / d, B_r)),
              (B_r, sc(fn / d, A_t))]
        kv = [(G_d, sc(-fndd, G_d))]
        Kn_right = sc(-fn * c2, A_t)
        Ke_right = sc(-fn * cpsi, E_p)
        parts = []
        if mu > 0:
            parts.append((Ftc, Ftc_fn, 0.0, Ftc_v, on_c))
        if self.c_t > 0:
            parts.append((Ftd, 0.0, Ftd_d, Ftd_v, True))
        for Fv, F_fn, F_d, F_v, on_casing in parts:
            F_fn, F_d, F_v = (np.broadcast_to(np.asarray(x_, float), fn.shape)
                              for x_ in (F_fn, F_d, F_v))
            masked = not on_casing
            Jl = J_t if not masked else cv(x=(ty, tz), masked=True)
            An_l = A_n if not masked else cv(x=(ny, nz), masked=True)
            dFt = sc(F_fn, dFn_z) + sc(F_d, G_d) + sc(F_v, Vz)
            ku.append((Jl, dFt))
            if masked:
                ku.append((An_l, sc(-Fv / d, A_t)))
                ku.append((E_p, sc(Fv * ect, E_p)))
            else:
                Kn_right = Kn_right + sc(-Fv / d, A_t)
                Ke_right = Ke_right + sc(Fv * ect, E_p)
            if nc and not masked:
                ku.append((B_t, sc(-Fv / d, A_t)))
            kv.append((Jl, sc(F_fn * fndd, G_d) + sc(F_v, J_t)))
        ku += [(A_n, Kn_right), (E_p, Ke_right)]

        def outer_sum(pairs):   # Σ_m l_m ⊗ r_m: stacked along a new leading axis (cheap)
            return np.einsum("mtbi,mtbj->tbij", np.stack([l_ for l_, _ in pairs]),
                             np.stack([r_ for _, r_ in pairs]), optimize=True)
        Ku, Kv = outer_sum(ku), outer_sum(kv)
        Pc = S.fields() if nc else None
        if slot is not None:     # the compact form (evaluate_compact): out = ((S, A, B),) × 2
            D = self._shared_directions(nd)
            for Kx, o in ((Ku, out[0]), (Kv, out[1])):
                compact(Kx, Pc, D, nc, nd, slot, *o)
            return f, out[0], out[1]
        if out is None:
            out = (np.empty((T, f.shape[1], f.shape[1])), np.empty((T, f.shape[1], f.shape[1])))
        self._expand(Ku, Pc, out[0])
        self._expand(Kv, Pc, out[1])
        return f, out[0], out[1]

    def _expand(self, K, Pc, J):
        """Local-DOF matrix (T, n_loc, n_loc) from the per-blade compact K (T, B, 9, 9)
        (:func:`.blade_casing_jacobian.expand`), written into J."""
        nd = 3 if self.torsion else 2
        return expand(K, Pc, self._shared_directions(nd) if self.nc else None, self.nc, nd, J)

    def shared_directions(self) -> np.ndarray:
        """(n_loc, r): the shared coordinates q·u the force depends on besides the local ones
        — the casing's rigid translation U_c (y, z; −C on the casing y / z entries), none for a
        rigid casing. Solvers make them unknowns to keep the Jacobian sparse
        (windmill_fe/solvers/hbm_sparse.py)."""
        self._require_bound()
        nd = 3 if self.torsion else 2
        return self._shared_directions(nd)[:, 3:5] if self.nc else np.zeros((nd, 0))

    def local_pattern(self) -> np.ndarray:
        """(n_loc, n_loc) bool: the DOF pairs the Jacobian couples besides the shared
        coordinates' terms q aᵀ + b qᵀ — the disc rows and columns, and with linear shape
        functions each casing node with itself and its two neighbours (a blade touches the two
        nodes of its interval); all pairs with Fourier ones."""
        self._require_bound()
        nd = 3 if self.torsion else 2
        n = nd + 2 * self.nc
        if not self.nc or self.params["interpolation"] != "linear":
            return np.ones((n, n), bool)
        P = np.zeros((n, n), bool)
        P[:nd, :] = P[:, :nd] = True
        o = self._order
        for shift in (-1, 0, 1):
            a, b = o, np.roll(o, shift)
            for ca in (0, 1):
                for cb in (0, 1):
                    P[nd + 2 * a + ca, nd + 2 * b + cb] = True
        return P

    def _shared_directions(self, nd):
        """D (n_loc, 5): disc uy, uz, ψ (rx with torsion; dropped without), and the casing rigid
        translation y, z (−C on the casing y / z entries)."""
        nl = nd + 2 * self.nc
        key = (nd, nl)
        if getattr(self, "_D_key", None) != key:
            D = np.zeros((nl, 5))
            D[0, 0] = D[1, 1] = 1.0
            if nd == 3:
                D[2, 2] = 1.0
            D[nd::2, 3] = -self.Cw
            D[nd + 1::2, 4] = -self.Cw
            self._D, self._D_key = D, key
        return self._D

    # --- helpers ----------------------------------------------------------------------
    def _casing_part(self, cy, cz, yr, yt):
        """Casing nodal forces (T, 2 n_c) of blade-summed compact parts (x = (cy, cz), radial
        and tangential nodal fields yr, yt (T, n_c))."""
        Xy = cy + yr @ self.ca - yt @ self.sa
        Xz = cz + yr @ self.sa + yt @ self.ca
        out = np.empty((cy.shape[0], 2 * self.nc))
        out[:, 0::2] = -Xy[:, None] * self.Cw + self.ca * yr - self.sa * yt
        out[:, 1::2] = -Xz[:, None] * self.Cw + self.sa * yr + self.ca * yt
        return out

    # --- reference ----------------------------------------------------------------------
    def force_reference(self, u, v, phase):
        """The same force by a straightforward loop over samples and blades in complex
        arithmetic (explicit shape functions per blade) — an independent oracle for tests and
        the baseline of ``benchmarks/contact.py``."""
        self._require_bound()
        u, v = np.asarray(u, float), np.asarray(v, float)
        if u.ndim == 1:
            u, v = u[:, None], v[:, None]
        nt = u.shape[1]
        phi, om = self._spin(phase, nt)
        nd = 3 if self.torsion else 2
        nc = self.nc
        law, mu, ct, vreg = self.law, self.mu, self.c_t, self.v_reg
        on_c = bool(self.params["friction_on_casing"])
        out = np.zeros_like(u)
        c0 = complex(*self.c0)
        for j in range(nt):
            rd = complex(u[0, j], u[1, j]); vd = complex(v[0, j], v[1, j])
            tw, twd = (u[2, j], v[2, j]) if self.torsion else (0.0, 0.0)
            if nc:
                ucj = u[nd:, j].reshape(-1, 2); vcj = v[nd:, j].reshape(-1, 2)
                U = complex(*(self.Cw @ ucj)); V = complex(*(self.Cw @ vcj))
                wr = [self.ca[k] * (ucj[k, 0] - U.real) + self.sa[k] * (ucj[k, 1] - U.imag)
                      for k in range(nc)]
                wrd = [self.ca[k] * (vcj[k, 0] - V.real) + self.sa[k] * (vcj[k, 1] - V.imag)
                       for k in range(nc)]
                wtd = [-self.sa[k] * (vcj[k, 0] - V.real) + self.ca[k] * (vcj[k, 1] - V.imag)
                       for k in range(nc)]
            else:
                U = V = 0j
            fdisc = 0j
            mom = 0.0
            fcas = np.zeros((max(nc, 1), 2))
            for b in range(len(self.rho)):
                rho = float(self.rho[b])
                psi = float(self.beta[b]) + float(phi[j]) + tw
                ep = complex(math.cos(psi), math.sin(psi))
                psid = float(om[j]) + twd
                a = c0 + rd + rho * ep - U
                ad = vd + 1j * rho * psid * ep - V
                d = abs(a)
                n = a / d
                t = 1j * n
                th = math.atan2(a.imag, a.real)
                if nc:
                    Nr, Nrp = self._shape_scalar(th)
                    h = sum(Nr[k] * (self.Rn[k] + wr[k]) for k in range(nc))
                    hp = sum(Nrp[k] * (self.Rn[k] + wr[k]) for k in range(nc))
                    Nwr = sum(Nr[k] * wrd[k] for k in range(nc))
                    Nwt = sum(Nr[k] * wtd[k] for k in range(nc))
                else:
                    Nr = []; h = self.Rc; hp = 0.0; Nwr = Nwt = 0.0
                delta = d - h
                ga = n - hp / d * t
                ddot = (ad * ga.conjugate()).real - Nwr
                vs = (ad * t.conjugate()).real - Nwt
                fn = float(law.evaluate(np.array(delta), np.array(ddot))[0])
                ftc = 0.0
                if mu > 0:
                    s = math.tanh(vs / vreg) if vreg else (math.copysign(1.0, vs) if vs else 0.0)
                    ftc = -mu * fn * s
                ftd = -ct * float(law.gate(np.array(delta))[0]) * vs if ct else 0.0
                ft = ftc + ftd
                F = -fn * ga + ft * t                   # force on the blade tip (complex)
                fdisc += F
                mom += rho * ((1j * ep).conjugate() * F).real
                if nc:
                    ftcas = ft if on_c else ftd
                    # casing: radial field load f_n N_k, tangential −F_t N_k, and the rigid
                    # translation (a_0 row C) takes the rest: −C_k X
                    X = -fn * ga + ftcas * t
                    for k in range(nc):
                        er = complex(self.ca[k], self.sa[k])
                        loc = er * (fn * Nr[k]) + 1j * er * (-ftcas * Nr[k])
                        fcas[k, 0] += loc.real
                        fcas[k, 1] += loc.imag
                        X += loc
                    for k in range(nc):
                        fcas[k, 0] -= self.Cw[k] * X.real
                        fcas[k, 1] -= self.Cw[k] * X.imag
            out[0, j], out[1, j] = fdisc.real, fdisc.imag
            if self.torsion:
                out[2, j] = mom
            if nc:
                out[nd:, j] = fcas.ravel()
        return out

    def _shape_scalar(self, th):
        """N, N' at one angle (lists), for the reference loop."""
        nc = self.nc
        if self.params["interpolation"] == "fourier":
            K = self.params.get("points")
            if K:
                a0 = float(self.geo.angles[0])
                step = 2 * math.pi / int(K)
                th = a0 + round((th - a0) / step) * step
                return list(self.F.basis(np.array(th)) @ self.F.A), [0.0] * nc
            return (list(self.F.basis(np.array(th)) @ self.F.A),
                    list(self.F.basis(np.array(th), 1) @ self.F.A))
        a = [x % (2 * math.pi) for x in self.geo.angles]
        t = th % (2 * math.pi)
        order = sorted(range(nc), key=lambda k: a[k])
        N = [0.0] * nc
        Np = [0.0] * nc
        for i in range(nc):
            j0, j1 = order[i], order[(i + 1) % nc]
            lo, hi = a[j0], a[j1] + (2 * math.pi if i == nc - 1 else 0.0)
            tt = t if t >= lo else t + 2 * math.pi
            if lo <= tt < hi:
                w = hi - lo
                xi = (tt - lo) / w
                N[j0], N[j1] = 1 - xi, xi
                Np[j0], Np[j1] = -1 / w, 1 / w
                break
        return N, Np
