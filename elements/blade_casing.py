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

from windmill_fe.element import Field
from windmill_fe.element.glyphs import Blades, ContactMarkers, GapNodes, NodeBand
from windmill_fe.element.motion import spool_motion

from windmill_fe.element.kernels import ElementKernel, jitted

from .bound_contact import CoordinateBoundContact, coords_callable
from .contact_laws import (build_law, contact_law_fields, coulomb, friction_direction_scalar,
                           gate_scalar, law_cross_check, law_kernel_parameters,
                           normal_law_scalar,
                           law_tangential, with_defaults)
from .fourier_ring import FourierRing, ring_geometry

_BLOCK = 128


class _DenseShape:
    """Casing shape functions N, N', N'' at the contact angles as dense (T, B, n_c) arrays
    (Fourier interpolation)."""

    def __init__(self, N, Np, Npp, ca, sa):
        self.M = (N, Np, Npp)
        self.ca, self.sa = ca, sa

    def dot(self, k, field):
        """Σ_j N⁽ᵏ⁾_j field_j: field (T, n_c) -> (T, B)."""
        return np.einsum("tbc,tc->tb", self.M[k], field)

    def proj(self, k):
        """(Σ_j N⁽ᵏ⁾_j cos α_j, Σ_j N⁽ᵏ⁾_j sin α_j), each (T, B)."""
        return self.M[k] @ self.ca, self.M[k] @ self.sa

    def scatter(self, k, w):
        """Σ_b w_b N⁽ᵏ⁾_b: w (T, B) -> (T, n_c)."""
        return np.einsum("tb,tbc->tc", w, self.M[k])

    def fields(self):
        """The four casing field vectors E_rᵀN, E_rᵀN', E_tᵀN, E_tᵀN' per blade, dense
        (T, B, 4, 2 n_c)."""
        N, Np = self.M[0], self.M[1]
        T, B, nc = N.shape
        P = np.empty((T, B, 4, 2 * nc))
        for k, (M_, radial) in enumerate(((N, True), (Np, True), (N, False), (Np, False))):
            if radial:
                P[:, :, k, 0::2], P[:, :, k, 1::2] = M_ * self.ca, M_ * self.sa
            else:
                P[:, :, k, 0::2], P[:, :, k, 1::2] = -M_ * self.sa, M_ * self.ca
        return P


class _LazyProducts:
    """``[S_k @ A]`` indexed by k, each product formed when first asked for."""

    def __init__(self, S, A):
        self.S, self.A, self._done = S, A, {}

    def __getitem__(self, k):
        if k not in self._done:
            self._done[k] = self.S[k] @ self.A
        return self._done[k]


class _FourierShape(_DenseShape):
    """Fourier interpolation evaluated in coefficient space: N⁽ᵏ⁾(θ) = S⁽ᵏ⁾(θ) A, so sums
    against nodal fields go through their n_q coefficients and the dense (T, B, n_c) shape
    arrays are only built for the Jacobian's field vectors."""

    def __init__(self, S, A, ca, sa):
        self.S, self.A = S, A                         # S: (S, S', S'') each (T, B, n_q)
        self.ca, self.sa = ca, sa
        self.Aca, self.Asa = A @ ca, A @ sa
        self._M = None

    @property
    def M(self):
        """(N, N', N'') as dense (T, B, n_c) arrays, each formed on first use."""
        if self._M is None:
            self._M = _LazyProducts(self.S, self.A)
        return self._M

    def dot(self, k, field):
        return np.einsum("tbq,tq->tb", self.S[k], field @ self.A.T)

    def proj(self, k):
        return self.S[k] @ self.Aca, self.S[k] @ self.Asa

    def scatter(self, k, w):
        return np.einsum("tb,tbq->tq", w, self.S[k]) @ self.A


class _LinearShape:
    """Linear shape functions in angle: per blade two casing nodes j0, j1 with N = (1 − ξ, ξ),
    N' = (−1, 1)/Δα, N'' = 0 — stored sparse (no (T, B, n_c) arrays)."""

    def __init__(self, j0, j1, xi, width, nc, ca, sa):
        self.j = (j0, j1)
        self.w = ((1.0 - xi, xi), (-1.0 / width, 1.0 / width))
        self.nc, self.ca, self.sa = nc, ca, sa
        base = np.arange(j0.shape[0])[:, None] * nc
        self._flat = (base + j0, base + j1)       # indices into a (T, n_c) field, flattened
        self._gathered = {}

    def _gather(self, field):
        """(field at j0, field at j1), each (T, B); cached per field (a field is asked for with
        N and N')."""
        key = id(field)
        hit = self._gathered.get(key)
        if hit is None or hit[0] is not field:
            flat = np.ascontiguousarray(field).reshape(-1)
            hit = (field, flat[self._flat[0]], flat[self._flat[1]])
            self._gathered[key] = hit
        return hit[1], hit[2]

    def dot(self, k, field):
        if k == 2:
            return np.zeros(self.j[0].shape)
        (w0, w1) = self.w[k]
        g0, g1 = self._gather(field)
        return w0 * g0 + w1 * g1

    def proj(self, k):
        (w0, w1), (j0, j1) = self.w[k], self.j
        return (w0 * self.ca[j0] + w1 * self.ca[j1], w0 * self.sa[j0] + w1 * self.sa[j1])

    def scatter(self, k, w):
        (w0, w1), (j0, j1) = self.w[k], self.j
        T = w.shape[0]
        base = np.arange(T)[:, None] * self.nc
        idx = np.concatenate([(base + j0).ravel(), (base + j1).ravel()])
        return np.bincount(idx, np.concatenate([(w * w0).ravel(), (w * w1).ravel()]),
                           T * self.nc).reshape(T, self.nc)

    def fields(self):
        """(values (T, B, 4 fields, 4 entries), local casing indices (T, B, 4)) of the four
        field vectors on the entries (j0 y, j0 z, j1 y, j1 z)."""
        j0, j1 = self.j
        c0, s0, c1, s1 = self.ca[j0], self.sa[j0], self.ca[j1], self.sa[j1]
        vals = np.empty(j0.shape + (4, 4))
        for k, (v0, v1) in enumerate(self.w):
            vals[:, :, k] = np.stack([v0 * c0, v0 * s0, v1 * c1, v1 * s1], -1)
            vals[:, :, k + 2] = np.stack([-v0 * s0, v0 * c0, -v1 * s1, v1 * c1], -1)
        idx = np.stack([2 * j0, 2 * j0 + 1, 2 * j1, 2 * j1 + 1], -1)
        return vals, idx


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
                return _FourierShape((S0, z, z), F.A, self.ca, self.sa)
            b = F.bases(theta, 2 if second else 1)
            if not second:
                b.append(np.zeros_like(b[0]))
            return _FourierShape(tuple(b), F.A, self.ca, self.sa)
        s = self._sorted
        if self.geo.uniform:   # equally spaced nodes: the interval by division, no search
            step = 2 * np.pi / nc
            x = np.mod(theta - s[0], 2 * np.pi) / step
            k = np.minimum(x.astype(np.intp), nc - 1)
            return _LinearShape(self._order[k], self._order[(k + 1) % nc], x - k,
                                np.full(theta.shape, step), nc, self.ca, self.sa)
        th = np.mod(theta, 2 * np.pi)
        k = np.searchsorted(s, th, side="right") - 1          # −1: below the first node
        kk = np.where(k < 0, nc - 1, k)                        # interval start (sorted index)
        k1 = (kk + 1) % nc
        lo = s[kk] - np.where(k < 0, 2 * np.pi, 0.0)
        hi = s[k1] + np.where(k == nc - 1, 2 * np.pi, 0.0)
        width = hi - lo
        return _LinearShape(self._order[kk], self._order[k1], (th - lo) / width, width, nc,
                            self.ca, self.sa)

    # --- evaluation ---------------------------------------------------------------------
    def compiled_kernel(self, spool_ratio):
        """The compiled per-sample kernel (:func:`blade_casing_kernel`, windmill_fe.element.kernels) for a
        rigid casing or a casing ring with linear shape functions; None with Fourier
        interpolation (then the solvers use :meth:`evaluate`)."""
        self._require_bound()
        ratio = 1.0 if self.spool is None else float(spool_ratio(self.spool))
        (k, c, eps), (kind, safe) = law_kernel_parameters(self.law)
        head = [self.c0[0], self.c0[1], self.Rc, k, c, eps, self.mu, self.c_t, self.v_reg, ratio]
        if self.rigid:
            fp = np.concatenate([head, self.rho, self.beta])
            ip = [kind, safe, int(self.torsion), len(self.rho), 0, 1, 1]
            return ElementKernel(blade_casing_kernel, fp, np.array(ip, np.int64))
        if self.params["interpolation"] != "linear":
            return None
        fp = np.concatenate([head, self.rho, self.beta, self.Cw, self.ca, self.sa, self.Rn,
                             self._sorted])
        ip = np.concatenate([[kind, safe, int(self.torsion), len(self.rho), self.nc,
                              int(self.geo.uniform), int(bool(self.params["friction_on_casing"]))],
                             self._order])
        return ElementKernel(blade_casing_kernel, fp, np.array(ip, np.int64))

    def evaluate(self, u, v, phase, jacobian: bool = True):
        u = np.asarray(u, float)
        v = np.asarray(v, float)
        if u.ndim == 1:
            out = self.evaluate(u[:, None], v[:, None], phase, jacobian)
            return tuple(None if x is None else x[..., 0] for x in out)
        self._require_bound()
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

    def _block(self, u, v, phi, om, jacobian, state=False, out=None):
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
        if out is None:
            out = (np.empty((T, f.shape[1], f.shape[1])), np.empty((T, f.shape[1], f.shape[1])))
        self._expand(Ku, Pc, out[0])
        self._expand(Kv, Pc, out[1])
        return f, out[0], out[1]

    def _expand(self, K, Pc, J):
        """Local-DOF matrix Σ_b (D s + P γ)(D s' + P γ')ᵀ from per-blade compact K (T, B, 9, 9),
        written into J (T, n_loc, n_loc). Shared directions D (n_loc, 5): disc uy, uz, ψ (= rx
        with torsion, else dropped), casing rigid translation y, z (−C on the casing y / z
        entries); P: the blades' casing fields. With the blade sums Ks = Σ_b K_ss,
        SP = Σ_b K_sγ Pᵀ, PS = Σ_b P K_γs and CC = Σ_b P K_γγ Pᵀ (scattered for linear shape
        functions, dense products for Fourier ones):

            J = CC + D (Ks Dᵀ + SP) + PS Dᵀ,

        the D products as single GEMMs over all samples (D is constant)."""
        nc = self.nc
        nd = 3 if self.torsion else 2
        T, B = K.shape[:2]
        Ks = K[:, :, :5, :5].sum(axis=1)
        if not nc:
            J[...] = Ks[:, :nd, :nd]
            return J
        n2 = 2 * nc
        nl = nd + n2
        Ksg, Kgs, Kgg = K[:, :, :5, 5:], K[:, :, 5:, :5], K[:, :, 5:, 5:]
        D = self._shared_directions(nd)                           # (n_loc, 5)
        linear = isinstance(Pc, tuple)
        SP = np.zeros((T, 5, nl))
        PS = np.zeros((T, nl, 5))
        if linear:                     # linear shape functions: 2 nodes per blade (scatter)
            vals, idx = Pc                                        # (T, B, 4, 4), (T, B, 4)
            SPb = np.matmul(Ksg, vals)                            # (T, B, 5, 4 entries)
            PSb = np.matmul(np.swapaxes(vals, 2, 3), Kgs)         # (T, B, 4 entries, 5)
            CCb = np.matmul(np.swapaxes(vals, 2, 3), np.matmul(Kgg, vals))
            tt = np.arange(T)[:, None, None, None]
            cols = nd + idx[:, :, None, :]                        # (T, B, 1, 4)
            five = np.arange(5)[:, None]
            np.add.at(SP.reshape(-1), ((tt * 5 + five) * nl + cols).ravel(), SPb.ravel())
            np.add.at(PS.reshape(-1), ((tt * nl + np.swapaxes(cols, 2, 3)) * 5
                                       + five.T).ravel(), PSb.ravel())
        else:
            P2 = Pc.reshape(T, B * 4, n2)
            P2T = np.ascontiguousarray(np.swapaxes(P2, 1, 2))
            SP[:, :, nd:] = np.matmul(
                np.ascontiguousarray(np.moveaxis(Ksg, 2, 1).reshape(T, 5, B * 4)), P2)
            PS[:, nd:] = np.matmul(P2T, Kgs.reshape(T, B * 4, 5))
        SP += (Ks.reshape(T * 5, 5) @ D.T).reshape(T, 5, nl)      # Y = Ks Dᵀ + SP
        # J = [D, PS] [Y; Dᵀ] (one batched GEMM writing J) + CC
        Lm = np.concatenate([np.broadcast_to(D, (T, nl, 5)), PS], axis=2)
        Rm = np.concatenate([SP, np.broadcast_to(D.T, (T, 5, nl))], axis=1)
        np.matmul(Lm, Rm, out=J)
        if linear:
            rows = (nd + idx) * nl + (np.arange(T) * nl * nl)[:, None, None]
            flat = J.reshape(-1)           # a view: J is a C-contiguous block of samples
            assert np.shares_memory(flat, J)
            np.add.at(flat, (rows[:, :, :, None] + nd + idx[:, :, None, :]).ravel(),
                      CCb.ravel())
        else:
            J[:, nd:, nd:] += np.matmul(P2T, np.matmul(Kgg, Pc).reshape(T, B * 4, n2))
        return J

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


# --------------------------------------------------------------------------- compiled kernel
# fp: [c0y, c0z, R_c, k, c, eps, μ, c_t, v_reg, spool ratio, ρ_b…, β_b…, and for a casing ring
# C_w, cos α, sin α, R_n, sorted angles]; ip: [law kind, safeguard, torsion, B, n_c (0: rigid),
# uniform spacing, friction on casing, node order…]. Compact 9-vectors per blade as in _block.

@jitted
def _cv9(out, rho, mtp0, mtp1, x0, x1, p, c, E, unmasked):
    """One compact 9-vector of ``_block``'s ``cv``: (x_y, x_z, ψ entry, X_y, X_z, γ_ar, γ_br,
    γ_at, γ_bt); ``c`` the four γ weights (NaN: absent), ``E`` (4, 2) the fields' projections
    ΣN e_r, ΣN' e_r, ΣN e_t, ΣN' e_t; X = x + Σ c_k E_k only when ``unmasked``."""
    out[0], out[1] = x0, x1
    out[2] = rho * (mtp0 * x0 + mtp1 * x1) + p
    out[3] = out[4] = 0.0
    for k in range(4):
        out[5 + k] = 0.0
    if unmasked:
        X0, X1 = x0, x1
        for k in range(4):
            if c[k] == c[k]:
                out[5 + k] = c[k]
                X0 += c[k] * E[k, 0]
                X1 += c[k] * E[k, 1]
        out[3], out[4] = X0, X1


@jitted
def _outer9(K, a, w, b):
    """K += a ⊗ (w b) for compact 9-vectors."""
    for i in range(9):
        ai = a[i]
        if ai != 0.0:
            for j in range(9):
                K[i, j] += ai * (w * b[j])


@jitted
def blade_casing_kernel(u, v, phi, omega, fp, ip, f, Ju, Jv, jac):
    """One sample of :meth:`BladeCasingContact.evaluate` for a rigid casing (n_c = 0) or a
    casing ring with linear shape functions (same formulas as ``_block``: per blade the force
    −f_n ∇δ + F_t ∇v_s with the reaction on the two neighbouring casing nodes and the rigid
    translation a_0 row, and the Jacobian Σ_b (D s + P γ)(D s' + P γ')ᵀ of compact 9 × 9
    blocks)."""
    c0y, c0z, Rc, k, c, eps = fp[0], fp[1], fp[2], fp[3], fp[4], fp[5]
    mu, ct, v_reg, ratio = fp[6], fp[7], fp[8], fp[9]
    kind, safe, torsion, nb, nc, uniform, on_c = ip[0], ip[1], ip[2], ip[3], ip[4], ip[5], ip[6]
    o = 10
    rhos, betas = fp[o:o + nb], fp[o + nb:o + 2 * nb]
    o += 2 * nb
    Cw, ca, sa = fp[o:o + nc], fp[o + nc:o + 2 * nc], fp[o + 2 * nc:o + 3 * nc]
    Rn, srt = fp[o + 3 * nc:o + 4 * nc], fp[o + 4 * nc:o + 5 * nc]
    order = ip[7:7 + nc]
    cas = nc > 0
    nd = 3 if torsion else 2
    n_loc = nd + 2 * nc
    ph, om = ratio * phi, ratio * omega
    two_pi = 2 * np.pi
    # casing rigid translation (a_0 row) and the radial / tangential fields
    Uy = Uz = Vy = Vz = 0.0
    for j in range(nc):
        Uy += u[nd + 2 * j] * Cw[j]
        Uz += u[nd + 2 * j + 1] * Cw[j]
        Vy += v[nd + 2 * j] * Cw[j]
        Vz += v[nd + 2 * j + 1] * Cw[j]
    wr = np.empty(nc); wrd = np.empty(nc); wtd = np.empty(nc)
    for j in range(nc):
        dy, dz = u[nd + 2 * j] - Uy, u[nd + 2 * j + 1] - Uz
        wr[j] = ca[j] * dy + sa[j] * dz
        dvy, dvz = v[nd + 2 * j] - Vy, v[nd + 2 * j + 1] - Vz
        wrd[j] = ca[j] * dvy + sa[j] * dvz
        wtd[j] = -sa[j] * dvy + ca[j] * dvz
    f[:n_loc] = 0.0
    if jac:
        Ju[:n_loc, :n_loc] = 0.0
        Jv[:n_loc, :n_loc] = 0.0
    cy_sum = cz_sum = 0.0
    yr = np.zeros(nc); yt = np.zeros(nc)
    E = np.empty((4, 2)); cc = np.empty(4); nan = np.nan
    Gd = np.empty(9); Jt = np.empty(9); An = np.empty(9); At = np.empty(9); Ep = np.empty(9)
    Hd = np.empty(9); Vz9 = np.empty(9); Br = np.empty(9); Bt = np.empty(9)
    Jl = np.empty(9); Anl = np.empty(9); dFn = np.empty(9); r9 = np.empty(9)
    Kn = np.empty(9); Ke = np.empty(9)
    Ku = np.empty((9, 9)); Kv = np.empty((9, 9))
    P4 = np.empty((4, 4))
    Ks_u = np.zeros((5, 5)); Ks_v = np.zeros((5, 5))
    SP_u = np.zeros((5, n_loc)); SP_v = np.zeros((5, n_loc))
    PS_u = np.zeros((n_loc, 5)); PS_v = np.zeros((n_loc, 5))
    for bl in range(nb):
        rho, beta = rhos[bl], betas[bl]
        psi = beta + ph
        zpsi = om
        if torsion:
            psi = psi + u[2]
            zpsi = zpsi + v[2]
        cp, sp = math.cos(psi), math.sin(psi)
        ay = c0y + u[0] + rho * cp - Uy
        az = c0z + u[1] + rho * sp - Uz
        ady = v[0] - rho * zpsi * sp - Vy
        adz = v[1] + rho * zpsi * cp - Vz
        d = math.hypot(ay, az)
        ny, nz = ay / d, az / d
        ty, tz = -nz, ny
        j0 = j1 = 0
        w00 = w01 = w10 = w11 = 0.0
        xi, width = 0.0, 1.0
        if not cas:   # rigid circle
            h, hp, Nwr, Nwt = Rc, 0.0, 0.0, 0.0
        # linear shape functions: nodes j0, j1, N = (1 − ξ, ξ), N' = (−1, 1)/width
        elif uniform:
            theta = math.atan2(az, ay)
            step = two_pi / nc
            x = ((theta - srt[0]) % two_pi) / step
            kk = min(int(x), nc - 1)
            j0, j1 = order[kk], order[(kk + 1) % nc]
            xi, width = x - kk, step
        else:
            th = math.atan2(az, ay) % two_pi
            kq = np.searchsorted(srt, th, side="right") - 1
            ks = nc - 1 if kq < 0 else kq
            k1 = (ks + 1) % nc
            lo = srt[ks] - (two_pi if kq < 0 else 0.0)
            hi = srt[k1] + (two_pi if kq == nc - 1 else 0.0)
            width = hi - lo
            xi = (th - lo) / width
            j0, j1 = order[ks], order[k1]
        if cas:
            w00, w01 = 1.0 - xi, xi
            w10, w11 = -1.0 / width, 1.0 / width
            rv0, rv1 = Rn[j0] + wr[j0], Rn[j1] + wr[j1]
            h = w00 * rv0 + w01 * rv1
            hp = w10 * rv0 + w11 * rv1
            Nwr = w00 * wrd[j0] + w01 * wrd[j1]
            Nwt = w00 * wtd[j0] + w01 * wtd[j1]
        hpp = 0.0
        delta = d - h
        gay, gaz = ny - hp / d * ty, nz - hp / d * tz
        adn = ady * ny + adz * nz
        adt = ady * ty + adz * tz
        ddot = gay * ady + gaz * adz - Nwr
        vs = adt - Nwt
        fn, fnd, fndd = normal_law_scalar(kind, k, c, eps, safe, delta, ddot)
        Ftc = Ftc_fn = Ftc_v = 0.0
        if mu > 0:
            s_, ds_ = friction_direction_scalar(vs, v_reg)
            Ftc, Ftc_fn, Ftc_v = -mu * fn * s_, -mu * s_, -mu * fn * ds_
        Ftd = Ftd_d = Ftd_v = 0.0
        if ct:
            g, dg = gate_scalar(kind, k, eps, delta)
            Ftd, Ftd_d, Ftd_v = -(ct * g * vs), -(ct * dg * vs), -(ct * g + 0.0 * vs)
        Ft = Ftc + Ftd
        Ft_cas = Ft if on_c else Ftd + 0.0 * fn
        x2y = -fn * gay + Ft * ty
        x2z = -fn * gaz + Ft * tz
        f[0] += x2y
        f[1] += x2z
        if torsion:
            f[2] += rho * (-sp * x2y + cp * x2z)
        cy_sum += -fn * gay + Ft_cas * ty
        cz_sum += -fn * gaz + Ft_cas * tz
        if cas:
            yr[j0] += fn * w00
            yr[j1] += fn * w01
            yt[j0] += -Ft_cas * w00
            yt[j1] += -Ft_cas * w01
        if not jac:
            continue
        # projections Σ_k e_r(α_k) N_k, … of the blade's casing fields
        pc = ps = pcp = psp = 0.0
        if cas:
            pc, ps = w00 * ca[j0] + w01 * ca[j1], w00 * sa[j0] + w01 * sa[j1]
            pcp, psp = w10 * ca[j0] + w11 * ca[j1], w10 * sa[j0] + w11 * sa[j1]
        E[0, 0], E[0, 1] = pc, ps
        E[1, 0], E[1, 1] = pcp, psp
        E[2, 0], E[2, 1] = -ps, pc
        E[3, 0], E[3, 1] = -psp, pcp
        mtp0, mtp1 = -sp, cp
        cc[:] = nan; cc[0] = -1.0
        _cv9(Gd, rho, mtp0, mtp1, gay, gaz, 0.0, cc, E, cas)
        cc[:] = nan; cc[2] = -1.0
        _cv9(Jt, rho, mtp0, mtp1, ty, tz, 0.0, cc, E, cas)
        cc[:] = nan
        _cv9(An, rho, mtp0, mtp1, ny, nz, 0.0, cc, E, cas)
        _cv9(At, rho, mtp0, mtp1, ty, tz, 0.0, cc, E, cas)
        _cv9(Ep, rho, mtp0, mtp1, 0.0, 0.0, 1.0, cc, E, cas)
        c1 = (1.0 - hpp / d) / d
        c2 = hp / d ** 2
        cpsi = -rho * (gay * cp + gaz * sp)
        Hy = c1 * adt * ty + c2 * (adt * ny + adn * ty)
        Hz = c1 * adt * tz + c2 * (adt * nz + adn * tz)
        Npwr = Npwt = 0.0
        if cas:
            Npwr = w10 * wrd[j0] + w11 * wrd[j1]
            Npwt = w10 * wtd[j0] + w11 * wtd[j1]
        Hy = Hy - ty * Npwr / d
        Hz = Hz - tz * Npwr / d
        cc[:] = nan; cc[1] = -adt / d
        _cv9(Hd, rho, mtp0, mtp1, Hy, Hz, cpsi * zpsi, cc, E, cas)
        ect = -rho * (cp * ty + sp * tz)
        cc[:] = nan
        _cv9(Vz9, rho, mtp0, mtp1, -ty * (adn + Npwt) / d, -tz * (adn + Npwt) / d, ect * zpsi,
             cc, E, True)
        cc[:] = nan; cc[1] = 1.0
        _cv9(Br, rho, mtp0, mtp1, 0.0, 0.0, 0.0, cc, E, cas)
        cc[:] = nan; cc[3] = 1.0
        _cv9(Bt, rho, mtp0, mtp1, 0.0, 0.0, 0.0, cc, E, cas)
        for i in range(9):
            dFn[i] = fnd * Gd[i] + fndd * Hd[i]
        Ku[:, :] = 0.0
        Kv[:, :] = 0.0
        _outer9(Ku, Gd, -1.0, dFn)
        for i in range(9):
            r9[i] = -fn * c1 * At[i] + -fn * c2 * An[i] + fn / d * Br[i]
        _outer9(Ku, At, 1.0, r9)
        _outer9(Ku, Br, fn / d, At)
        _outer9(Kv, Gd, -fndd, Gd)
        for i in range(9):
            Kn[i] = -fn * c2 * At[i]
            Ke[i] = -fn * cpsi * Ep[i]
        for part in range(2):
            if part == 0:
                if not mu > 0:
                    continue
                Fv, F_fn, F_d, F_v, on_casing = Ftc, Ftc_fn, 0.0, Ftc_v, on_c
            else:
                if not ct > 0:
                    continue
                Fv, F_fn, F_d, F_v, on_casing = Ftd, 0.0, Ftd_d, Ftd_v, 1
            if on_casing:
                Jl[:] = Jt
                Anl[:] = An
            else:
                cc[:] = nan
                _cv9(Jl, rho, mtp0, mtp1, ty, tz, 0.0, cc, E, False)
                _cv9(Anl, rho, mtp0, mtp1, ny, nz, 0.0, cc, E, False)
            for i in range(9):
                r9[i] = F_fn * dFn[i] + F_d * Gd[i] + F_v * Vz9[i]
            _outer9(Ku, Jl, 1.0, r9)
            if not on_casing:
                _outer9(Ku, Anl, -Fv / d, At)
                _outer9(Ku, Ep, Fv * ect, Ep)
            else:
                for i in range(9):
                    Kn[i] = Kn[i] + -Fv / d * At[i]
                    Ke[i] = Ke[i] + Fv * ect * Ep[i]
                _outer9(Ku, Bt, -Fv / d, At)
            for i in range(9):
                r9[i] = F_fn * fndd * Gd[i] + F_v * Jt[i]
            _outer9(Kv, Jl, 1.0, r9)
        _outer9(Ku, An, 1.0, Kn)
        _outer9(Ku, Ep, 1.0, Ke)
        # J += (D s + P γ)(D s' + P γ')ᵀ: the shared block Σ_b K_ss is expanded once after the
        # blade loop; the blade's fields P (4 casing entries j0 y, j0 z, j1 y, j1 z) here
        if not cas:   # rigid: the shared block only
            for a_ in range(5):
                for b_ in range(5):
                    Ks_u[a_, b_] += Ku[a_, b_]
                    Ks_v[a_, b_] += Kv[a_, b_]
            continue
        ent = (nd + 2 * j0, nd + 2 * j0 + 1, nd + 2 * j1, nd + 2 * j1 + 1)
        for kf in range(4):
            w0, w1 = (w00, w01) if kf % 2 == 0 else (w10, w11)
            if kf < 2:   # radial fields E_rᵀ N
                P4[0, kf], P4[1, kf] = w0 * ca[j0], w0 * sa[j0]
                P4[2, kf], P4[3, kf] = w1 * ca[j1], w1 * sa[j1]
            else:        # tangential fields E_tᵀ N
                P4[0, kf], P4[1, kf] = -w0 * sa[j0], w0 * ca[j0]
                P4[2, kf], P4[3, kf] = -w1 * sa[j1], w1 * ca[j1]
        for KK, Ks, SP, PS, JJ in ((Ku, Ks_u, SP_u, PS_u, Ju), (Kv, Ks_v, SP_v, PS_v, Jv)):
            for a_ in range(5):
                for b_ in range(5):
                    Ks[a_, b_] += KK[a_, b_]
            for e_ in range(4):       # SP[:, e] += K_sγ P4[e]ᵀ, PS[e, :] += P4[e] K_γs
                r_ = ent[e_]
                for a_ in range(5):
                    s1 = 0.0
                    s2 = 0.0
                    for g_ in range(4):
                        s1 += KK[a_, 5 + g_] * P4[e_, g_]
                        s2 += P4[e_, g_] * KK[5 + g_, a_]
                    SP[a_, r_] += s1
                    PS[r_, a_] += s2
            for e_ in range(4):       # CC = P4 K_γγ P4ᵀ on the 4 entries
                for e2 in range(4):
                    s3 = 0.0
                    for g_ in range(4):
                        t_ = 0.0
                        for g2 in range(4):
                            t_ += KK[5 + g_, 5 + g2] * P4[e2, g2]
                        s3 += P4[e_, g_] * t_
                    JJ[ent[e_], ent[e2]] += s3
    if jac:   # J += D (Ks Dᵀ + SP) + PS Dᵀ with the shared directions D (n_loc × 5)
        D5 = np.zeros((n_loc, 5))
        D5[0, 0] = D5[1, 1] = 1.0
        if torsion:
            D5[2, 2] = 1.0
        for j in range(nc):
            D5[nd + 2 * j, 3] = -Cw[j]
            D5[nd + 2 * j + 1, 4] = -Cw[j]
        for Ks, SP, PS, JJ in ((Ks_u, SP_u, PS_u, Ju), (Ks_v, SP_v, PS_v, Jv)):
            Y = np.empty((5, n_loc))
            for a_ in range(5):
                for i in range(n_loc):
                    s4 = SP[a_, i]
                    for b_ in range(5):
                        s4 += Ks[a_, b_] * D5[i, b_]
                    Y[a_, i] = s4
            for i in range(n_loc):
                for j in range(n_loc):
                    s5 = 0.0
                    for a_ in range(5):
                        s5 += D5[i, a_] * Y[a_, j] + PS[i, a_] * D5[j, a_]
                    JJ[i, j] += s5
    # casing nodal forces (as _casing_part)
    Xy, Xz = cy_sum, cz_sum
    for j in range(nc):
        Xy += yr[j] * ca[j] - yt[j] * sa[j]
        Xz += yr[j] * sa[j] + yt[j] * ca[j]
    for j in range(nc):
        f[nd + 2 * j] = -Xy * Cw[j] + ca[j] * yr[j] - sa[j] * yt[j]
        f[nd + 2 * j + 1] = -Xz * Cw[j] + sa[j] * yr[j] + ca[j] * yt[j]
