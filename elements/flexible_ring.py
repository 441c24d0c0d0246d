"""Contact between two flexible rings: Fourier-interpolated line contact (seed 2.3, Fig. 2.2;
case E of section 4.6 — inter-shaft contact of flexible tubes, or a shaft in a flexible casing).

Rings. ``inner`` and ``outer`` are lists of FE nodes (ids in angular order, either sense) on
circles in planes x = const; centre, node angles α_j and radii R_j come from the node coordinates
(:func:`fourier_ring.ring_geometry`, bound by :meth:`check` when a model is loaded, or
:meth:`bind`). Each node contributes (uy, uz); its polar components u_r = e_r·u, u_t = e_t·u are
the ring's radial and tangential displacement fields, Fourier-interpolated (FFT-exact for any
harmonic below the Nyquist limit of the node count, :class:`fourier_ring.FourierRing`) to
``points`` contact points (default 1024) at the fixed spatial angles θ_k = α_inner,0 + 2πk/N.

Pairing. Inner point k is paired with the nearest point of the outer ring: for coaxial rings the
point at the same angle (the seed's one-to-one mapping), otherwise the projection of the inner
point onto the outer circle (normal n_k = e_r about the outer centre, tangent t_k = e_x × n_k).
The gap of pair k is linear in the displacements (small-displacement pairing, the seed's "any
difference in angular position for each node-pair is negligible"; its error is O(|Δ|²/R)):

    g_k = n_k·(P_o,k − P_i,k) − offset + n_k·(Δ_o,k − Δ_i,k),     δ_k = −g_k (penetration)
    Δ_X,k = u_r,X(θ_X,k) e_r(θ_X,k) + u_t,X(θ_X,k) e_t(θ_X,k)

with P the reference surface points (interpolated node radii, so an out-of-round ring keeps its
shape) and ``offset`` the distance between node circles and contact surfaces (wall half
thicknesses). Normal law and friction come from ``contact_laws`` (``law``, ``k_c``, ``c_c``,
``c_t``, ``mu``, ``slip_regularization``, ``safeguard``); with ``stiffness_per: length`` (default)
the law coefficients are per unit circumference and each pair carries its arc length ℓ = π(R̄_i +
R̄_o)/N, so results do not depend on N. The pair force is f_n n_k + F_t t_k on the outer ring and
its opposite on the inner ring (action–reaction), F_t = −μ f_n s(v_s) − c_t g(δ) v_s with v_s
the slip velocity t_k·(V_o − V_i) of the material points (spin surface speed Ω R included).

Rotation. A ring on a spool turns with its spool angle φ (``rotating`` names the ring on the
element's ``spool``; ``other_spool`` makes the other ring spin too, e.g. LP/IP shafts). Its nodes
are material points: node j is at spatial angle α_j + φ, so the spatial point θ_k samples the
material angle θ_k − φ and the pairing shifts with φ. This is done exactly in Fourier space:
the ring's n_q coefficients are rotated per sample, q ↦ R(φ) q (harmonic m turned by mφ,
:meth:`FourierRing.rotate`) — P(φ) = S(θ) R(φ) A, never rebuilt per sample. The DOFs of a
spinning ring are in global (inertial) axes (``frame: inertial``, like every element) — their
polar components are taken at the current node angle α_j + φ — or in the ring's co-rotating
axes (``frame: rotating``). Rates are exact: ġ = ∂g/∂u·v + Σ_s Ω_s ∂g/∂φ_s (the convective term
of a pattern carried round by the spin), the speeds Ω_s being read from the SpoolState.

Forces and Jacobians. Nodal forces are Pᵀ applied to the point forces (the same virtual work on
points and nodes; the resultant force is conserved because a rigid translation is harmonic 1).
In coefficient space per sample: Q = M(φ) u (M = R(φ) A T(φ), T the nodal Cartesian→polar
projection), g = g0 + L_n Q, v_s = L_t Q_v, f = Mᵀ (L_nᵀ f_n + L_tᵀ F_t) and

    ∂f/∂u = Mᵀ [G_nn(a) + G_tn(∂F_t/∂g)] M + Mᵀ [G_nn(b) + G_tn(∂F_t/∂ġ)] Ω M_φ + Mᵀ G_tt(e) Ω N
    ∂f/∂v = Mᵀ [G_nn(b) + G_tn(∂F_t/∂ġ) + G_tt(e)] M,          G_xy(w) = L_xᵀ diag(w) L_y

(a = ∂f_n/∂g, b = ∂f_n/∂ġ, e = ∂F_t/∂v_s; N the rotating-frame velocity coupling). For coaxial
rings L_n = [−S, 0, S, 0], L_t = [0, −S, 0, S] on the uniform grid: every G has only the four
±K(w) blocks of K(w) = Sᵀ diag(w) S, computed by one real FFT of w per sample and a constant
matrix (:class:`fourier_ring.UniformGram`), so the products are taken on those blocks alone
(:meth:`FlexibleRingContact._jacobian_coaxial`) and the L products on S alone; non-coaxial rings
use batched matrix products. No Python loop over samples or points (samples are processed in
blocks of ``block`` to bound memory).

Local DOFs: (uy, uz) of every inner node, then of every outer node, node by node.
"""
from __future__ import annotations

import math

import numpy as np

from windmill_fe.element import Field
from windmill_fe.element.glyphs import ContactMarkers, GapNodes, NodeBand, NodeRingContact
from windmill_fe.element.kernels import ElementKernel
from windmill_fe.element.motion import spool_motion

from .bound_contact import CoordinateBoundContact, coords_callable
from .contact_laws import (build_law, contact_law_fields, friction_direction, law_cross_check,
                           law_kernel_parameters, law_tangential, with_defaults)
from .flexible_ring_kernel import flexible_ring_kernel, flexible_ring_kernel_general
from .fourier_ring import FourierRing, UniformGram, polar_basis, ring_geometry

_BLOCK = 256


# --------------------------------------------------------------------------- one ring

class _Ring:
    """A ring's geometry, Fourier operator and per-sample coefficient maps."""

    def __init__(self, nodes, xyz, spool, frame):
        self.nodes = tuple(int(n) for n in nodes)
        self.geo = ring_geometry(xyz)
        self.F = FourierRing(self.geo.angles, uniform=self.geo.uniform)
        self.n = len(self.nodes)
        self.nq = self.F.n_q
        self.spool = spool
        self.inertial = frame == "inertial"
        self.qR = self.F.coefficients(self.geo.radii)          # reference radius field
        self.dqR = self.F.derivative(self.qR)

    def maps(self, phi, spins: bool, want_rates: bool):
        """M (T, 2nq, 2n); M_φ and N (or None). T = n_t for a spinning ring, else 1."""
        F, nq = self.F, self.nq
        if spins:
            RA = np.moveaxis(F.rotate(F.A[:, :, None], phi), -1, 0)       # (T, nq, n)
            gam = self.geo.angles[None, :] + (phi[:, None] if self.inertial else 0.0)
        else:
            RA = F.A[None]
            gam = self.geo.angles[None, :]
        c, s = np.cos(gam)[:, None, :], np.sin(gam)[:, None, :]
        T = RA.shape[0]
        M = np.empty((T, 2 * nq, 2 * self.n))
        M[:, :nq, 0::2] = RA * c
        M[:, :nq, 1::2] = RA * s
        M[:, nq:, 0::2] = -RA * s
        M[:, nq:, 1::2] = RA * c
        Mp = Nm = None
        if spins and want_rates:
            dRA = -np.moveaxis(F.rotate(F.derivative(F.A)[:, :, None], phi), -1, 0)
            Mp = np.empty_like(M)
            if self.inertial:   # ∂c/∂φ = −s, ∂s/∂φ = c
                Mp[:, :nq, 0::2] = dRA * c - RA * s
                Mp[:, :nq, 1::2] = dRA * s + RA * c
                Mp[:, nq:, 0::2] = -dRA * s - RA * c
                Mp[:, nq:, 1::2] = dRA * c - RA * s
            else:
                Mp[:, :nq, 0::2] = dRA * c
                Mp[:, :nq, 1::2] = dRA * s
                Mp[:, nq:, 0::2] = -dRA * s
                Mp[:, nq:, 1::2] = dRA * c
                Nm = np.empty_like(M)   # material velocity (u̇_r − Ω u_t, u̇_t + Ω u_r)
                Nm[:, :nq] = -M[:, nq:]
                Nm[:, nq:] = M[:, :nq]
        return M, Mp, Nm

    def radius_coefficients(self, phi, spins: bool):
        """Rotated reference-radius coefficients and their φ-derivative, (T, nq) each."""
        if not spins:
            return self.qR[None], np.zeros((1, self.nq))
        q = self.F.rotate(self.qR, phi).T
        dq = -self.F.rotate(self.dqR, phi).T
        return q, dq


# --------------------------------------------------------------------------- element

class FlexibleRingContact(CoordinateBoundContact):
    type_name = "flexible_ring_contact"
    summary = ("two flexible rings (shaft tubes, casing): Fourier-interpolated line contact "
               "with friction, rotating contact points")
    fields = {
        "inner": Field("nodes", required=True,
                       doc="nodes of the inner ring, in angular order (uy, uz of each)"),
        "outer": Field("nodes", required=True,
                       doc="nodes of the outer ring, in angular order"),
        "points": Field("int", default=1024, check="positive",
                        doc="contact points per ring (Fourier-interpolated), default 1024"),
        "rotating": Field("choice", default="inner", choices=("inner", "outer"),
                          doc="the ring that spins with the element's spool"),
        "other_spool": Field("str", doc="spool of the other ring (both spinning, e.g. LP/IP "
                             "shafts); omitted: the other ring does not spin"),
        "frame": Field("choice", default="inertial", choices=("inertial", "rotating"),
                       doc="axes of a spinning ring's DOFs: global (inertial) or co-rotating"),
        "offset": Field("float", default=0.0, unit="length",
                        doc="distance between the node circles and the contact surfaces, "
                        "subtracted from the geometric clearance (e.g. wall half thicknesses) "
                        "[m]"),
        "stiffness_per": Field("choice", default="length", choices=("length", "point"),
                               doc="law coefficients per unit circumference (each pair carries "
                               "its arc length) or per contact point"),
        **contact_law_fields(" per unit circumference with stiffness_per: length"),
        "block": Field("int", default=_BLOCK, check="positive",
                       doc="samples evaluated together (memory bound)"),
    }

    def refresh(self):
        """Re-read ``params`` after a change (continuation in μ, k_c, offset …): validates them
        as the constructor does (ValueError) and rebuilds the cached friction data, and — for
        an element already bound to its node coordinates — the rings, pairing and law."""
        self.params = with_defaults(type(self), self.params)
        p = self.params
        self.mu = float(p["mu"])
        self.c_t = float(p["c_t"])
        self.v_reg = float(p["slip_regularization"])
        self.K = int(p["points"])
        self._rebind()

    @classmethod
    def cross_check(cls, p):
        out = law_cross_check(p)
        a, b = list(p.get("inner") or []), list(p.get("outer") or [])
        for key, lst in (("inner", a), ("outer", b)):
            if len(lst) < 3:
                out.append((key, f"a ring needs at least 3 nodes, found {len(lst)}"))
            elif len(set(lst)) != len(lst):
                out.append((key, "a ring lists a node twice"))
        if set(a) & set(b):
            out.append(("outer", f"nodes {sorted(set(a) & set(b))} are on both rings"))
        K = p.get("points", 1024)
        need = 2 * max(len(a), len(b))
        if K is not None and len(a) >= 3 and len(b) >= 3 and K < need:
            out.append(("points", f"{K} points cannot resolve the rings' harmonics: give at "
                        f"least {need} (twice the larger node count)"))
        return out

    # --- protocol ---------------------------------------------------------------------
    @property
    def nodes(self):
        return tuple(int(n) for n in self.params["inner"]) + tuple(
            int(n) for n in self.params["outer"])

    def dofs(self):
        return tuple((n, d) for n in self.nodes for d in ("uy", "uz"))

    def clearance(self):
        """The mean radial gap between the rings [m] at rest (None before binding)."""
        return self._clearance if self._bound else None

    def glyphs(self, coords):
        """Bands through both rings; the outer nodes stand their gap R_o − r̄_i − offset off
        the inner ring (radii about the inner ring's centre); markers on the inner ring."""
        p = self.params
        inner_ids = tuple(int(n) for n in p["inner"])
        outer_ids = tuple(int(n) for n in p["outer"])
        inner = np.asarray(coords(inner_ids), float)
        outer = np.asarray(coords(outer_ids), float)
        c = inner[:, 1:].mean(axis=0)
        ri = float(np.mean(np.hypot(*(inner[:, 1:] - c).T)))
        d = outer[:, 1:] - c
        R = np.hypot(d[:, 0], d[:, 1])
        offset = float(p.get("offset") or 0.0)
        ro = float(np.mean(R))
        dirs = np.column_stack([np.zeros(len(R)), d / R[:, None]])
        return [NodeRingContact(inner_ids, ri, ro - ri - offset), NodeBand(inner_ids),
                NodeBand(outer_ids), GapNodes(outer_ids, dirs, R - ri - offset)]

    def contact_markers(self, u, v, phase):
        """One contact point per pair, at its angle θ on the inner ring, normal force f_n."""
        st = self.kinematics(u, v, phase)
        return ContactMarkers(np.asarray(st["f_n"]), np.asarray(st["theta"]))

    # --- geometry -------------------------------------------------------------------------
    def bind(self, coords) -> list[tuple[str, str]]:
        """Build the rings and the pairing from node coordinates (a callable ids -> (n, 3), a
        Model or a dict). Returns the problems found (as ``check``); binds only if none."""
        self._coords = coords  # as given: a dict or a Model method pickles, a lambda may not
        coords = coords_callable(coords)
        p = self.params
        self._gram = None      # the FFT Gram operator of the (re)bound rings
        spin_in = self.spool if p["rotating"] == "inner" else p.get("other_spool")
        spin_out = self.spool if p["rotating"] == "outer" else p.get("other_spool")
        ri = _Ring(p["inner"], coords(p["inner"]), spin_in, p["frame"])
        ro = _Ring(p["outer"], coords(p["outer"]), spin_out, p["frame"])
        problems = [("inner", m) for m in ri.geo.problems] + [("outer", m) for m in
                                                               ro.geo.problems]
        scale = max(ri.geo.mean_radius, ro.geo.mean_radius)
        if abs(ri.geo.x - ro.geo.x) > 1e-6 * scale:
            problems.append(("outer", f"the rings are not in one plane: x = {ri.geo.x:g} "
                             f"(inner) and {ro.geo.x:g} (outer)"))
        if ri.geo.mean_radius >= ro.geo.mean_radius:
            problems.append(("outer", f"the outer ring (mean radius {ro.geo.mean_radius:g} m) "
                             f"is not outside the inner ring ({ri.geo.mean_radius:g} m)"))
        if problems:
            return problems
        self.ring_i, self.ring_o = ri, ro
        self._pairing()
        clear = float(np.mean(self.g0c + self.Ln @ self._QR_static()))
        self._clearance = clear
        self.law = build_law(p, max(abs(clear), 1e-6 * scale))
        self._bound = True
        return []

    def _QR_static(self):
        ri, ro = self.ring_i, self.ring_o
        return np.concatenate([ri.qR, np.zeros(ri.nq), ro.qR, np.zeros(ro.nq)])

    def _pairing(self):
        ri, ro = self.ring_i, self.ring_o
        K = self.K
        theta0 = float(ri.geo.angles[0])
        th_i = theta0 + 2 * np.pi * np.arange(K) / K
        ci, co = ri.geo.centre, ro.geo.centre
        scale = ro.geo.mean_radius
        self.coaxial = bool(np.hypot(*(co - ci)) <= 1e-9 * scale)
        if self.coaxial:
            th_o = th_i.copy()
        else:
            pts = ci[:, None] + ri.geo.mean_radius * np.stack([np.cos(th_i), np.sin(th_i)])
            th_o = np.arctan2(pts[1] - co[1], pts[0] - co[0])
        n, t = polar_basis(th_o)
        eri, eti = polar_basis(th_i)
        ero, eto = polar_basis(th_o)
        dot = lambda a, b: (a * b).sum(axis=0)
        Si, So = ri.F.basis(th_i), ro.F.basis(th_o)
        self.theta0 = theta0
        self.theta_inner, self.theta_outer = th_i, th_o
        self.normal, self.tangent = n, t
        nqi, nqo = ri.nq, ro.nq
        self.slots = (slice(0, nqi), slice(nqi, 2 * nqi), slice(2 * nqi, 2 * nqi + nqo),
                      slice(2 * nqi + nqo, 2 * nqi + 2 * nqo))
        self.nQ = 2 * nqi + 2 * nqo
        Ln = np.zeros((K, self.nQ))
        Lt = np.zeros((K, self.nQ))
        sri, sti, sro, sto = self.slots
        Ln[:, sri] = -dot(n, eri)[:, None] * Si
        Ln[:, sti] = -dot(n, eti)[:, None] * Si
        Ln[:, sro] = dot(n, ero)[:, None] * So
        Ln[:, sto] = dot(n, eto)[:, None] * So
        Lt[:, sri] = -dot(t, eri)[:, None] * Si
        Lt[:, sti] = -dot(t, eti)[:, None] * Si
        Lt[:, sro] = dot(t, ero)[:, None] * So
        Lt[:, sto] = dot(t, eto)[:, None] * So
        if self.coaxial:  # exact structure (round-off free) for the FFT Gram path
            Ln[:] = 0.0
            Lt[:] = 0.0
            Ln[:, sri], Ln[:, sro] = -Si, So
            Lt[:, sti], Lt[:, sto] = -Si, So
        self.Ln, self.Lt = Ln, Lt
        # coaxial rings: L_n = [−S_i, 0, S_o, 0], L_t = [0, −S_i, 0, S_o]; the products with
        # L are then taken with the synthesis blocks alone (a quarter of the work)
        self._S = (Si, So) if self.coaxial else None
        self._same_S = bool(self.coaxial and Si.shape == So.shape and np.array_equal(Si, So))
        self.g0c = dot(n, (co - ci)[:, None]) - float(self.params["offset"])
        if self.params["stiffness_per"] == "length":
            self.ell = np.full(K, np.pi * (ri.geo.mean_radius + ro.geo.mean_radius) / K)
        else:
            self.ell = np.ones(K)
        big = ro if ro.nq >= ri.nq else ri
        self._big = big

    # --- evaluation ---------------------------------------------------------------------
    def compiled_kernel(self, spool_ratio):
        """The compiled per-sample kernel (windmill_fe.element.kernels): for coaxial rings
        :func:`flexible_ring_kernel` (the Grams K(w) by a direct DFT of the J + 1 frequencies
        they need), otherwise :func:`flexible_ring_kernel_general` (the full pair rows L_n,
        L_t)."""
        self._require_bound()
        if not self.coaxial:
            return self._general_kernel(spool_ratio)
        ri, ro = self.ring_i, self.ring_o
        big = self._big
        J = 2 * big.F.M
        G = UniformGram(self.theta0, self.K, big.F).G
        kk = np.arange(self.K)[:, None] * np.arange(J + 1)[None, :]
        ang = 2 * np.pi * kk / self.K            # rfft: R_j = Σ_k w_k e^{−2πijk/N}
        (k, c, eps), (kind, safe) = law_kernel_parameters(self.law)
        ratio = lambda sp: 0.0 if sp is None else float(spool_ratio(sp))  # noqa: E731
        Si, So = self._S
        arrays = [self.g0c, self.ell, Si.ravel(), So.ravel(), ri.F.A.ravel(), ri.geo.angles,
                  ri.qR, ri.dqR, ro.F.A.ravel(), ro.geo.angles, ro.qR, ro.dqR, G.ravel(),
                  np.cos(ang).ravel(), np.sin(ang).ravel()]
        offs = np.cumsum([9] + [a.size for a in arrays])[:-1]
        fp = np.concatenate([[k, c, eps, self.mu, self.c_t, self.v_reg, ratio(ri.spool),
                              ratio(ro.spool), 0.0]] + arrays)
        ip = np.concatenate([[kind, safe, self.K, ri.n, ro.n, ri.nq, ro.nq, big.nq, J,
                              int(ri.spool is not None), int(ro.spool is not None),
                              int(ri.inertial), int(ro.inertial), int(self.velocity_dependent),
                              int(self._same_S)], offs])
        return ElementKernel(flexible_ring_kernel, fp, np.array(ip, np.int64))

    def _general_kernel(self, spool_ratio):
        """:class:`ElementKernel` of :func:`flexible_ring_kernel_general` (non-coaxial rings)."""
        ri, ro = self.ring_i, self.ring_o
        (k, c, eps), (kind, safe) = law_kernel_parameters(self.law)
        ratio = lambda sp: 0.0 if sp is None else float(spool_ratio(sp))  # noqa: E731
        arrays = [self.g0c, self.ell, self.Ln.ravel(), self.Lt.ravel(), ri.F.A.ravel(),
                  ri.geo.angles, ri.qR, ri.dqR, ro.F.A.ravel(), ro.geo.angles, ro.qR, ro.dqR]
        offs = np.cumsum([9] + [a.size for a in arrays])[:-1]
        fp = np.concatenate([[k, c, eps, self.mu, self.c_t, self.v_reg, ratio(ri.spool),
                              ratio(ro.spool), 0.0]] + arrays)
        ip = np.concatenate([[kind, safe, self.K, ri.n, ro.n, ri.nq, ro.nq,
                              int(ri.spool is not None), int(ro.spool is not None),
                              int(ri.inertial), int(ro.inertial), int(self.velocity_dependent)],
                             offs])
        return ElementKernel(flexible_ring_kernel_general, fp, np.array(ip, np.int64))

    def evaluate_bound(self, u, v, phase, jacobian: bool):
        nt = u.shape[1]
        spins = self._spins(phase, nt)
        block = int(self.params["block"])
        n = u.shape[0]
        f = np.empty((nt, n))
        Ju = np.empty((nt, n, n)) if jacobian else None   # time first while computing
        Jv = np.empty((nt, n, n)) if jacobian else None
        ut, vt = np.ascontiguousarray(u.T), np.ascontiguousarray(v.T)
        for s0 in range(0, nt, block):   # blocks of samples bound the memory, not a sample loop
            sl = slice(s0, min(nt, s0 + block))
            sp = {k: (a[sl], w[sl]) for k, (a, w) in spins.items()}
            r = self._block(ut[sl], vt[sl], sp, jacobian,
                            out=(Ju[sl], Jv[sl]) if jacobian else None)
            f[sl] = r[0]
            if jacobian and not np.shares_memory(r[1], Ju):
                Ju[sl], Jv[sl] = r[1], r[2]
        if not jacobian:
            return f.T, None, None
        return f.T, np.moveaxis(Ju, 0, -1), np.moveaxis(Jv, 0, -1)   # time last (views)

    def kinematics(self, u, v, phase):
        """Per-pair state, each (N, n_t): ``delta`` (penetration), ``delta_dot``, ``slip``
        (v_s), ``f_n``, ``f_t`` (tangential force on the outer ring along t); plus the pair
        angles ``theta`` (N,)."""
        self._require_bound()
        u, v = np.asarray(u, float), np.asarray(v, float)
        if u.ndim == 1:
            u, v = u[:, None], v[:, None]
        spins = self._spins(phase, u.shape[1])
        st = self._block(u.T, v.T, spins, False, state=True)
        out = {k: x.T for k, x in st.items()}
        out["theta"] = self.theta_inner
        return out

    def _spins(self, phase, nt):
        out = {}
        for key, ring in (("i", self.ring_i), ("o", self.ring_o)):
            if ring.spool is not None:
                out[key] = spool_motion(phase, ring.spool, nt, need_speed=self.velocity_dependent,
                                        who=f"{self.name}: flexible_ring_contact",
                                        why="spinning contact points with friction or damping")
        return out

    def _block(self, u, v, spins, jacobian, state=False, out=None):
        """Time-first block: u, v (T, n_loc) -> f (T, n_loc), Ju, Jv (T, n_loc, n_loc) (written
        into ``out`` = (Ju, Jv) when given, for coaxial rings)."""
        ri, ro = self.ring_i, self.ring_o
        T = u.shape[0]
        ni2 = 2 * ri.n
        want_rates = self.velocity_dependent
        parts = []
        for key, ring, uu, vv in (("i", ri, u[:, :ni2], v[:, :ni2]),
                                  ("o", ro, u[:, ni2:], v[:, ni2:])):
            sp = key in spins
            phi, om = spins[key] if sp else (np.zeros(T), np.zeros(T))
            M, Mp, Nm = ring.maps(phi, sp, want_rates)
            qR, dqR = ring.radius_coefficients(phi, sp)
            Q = np.matmul(M, uu[:, :, None])[:, :, 0]
            Qv = np.matmul(M, vv[:, :, None])[:, :, 0]
            Qdot = Qv.copy()
            Qmat = Qv.copy()
            nq = ring.nq
            if sp and want_rates:
                Qdot += om[:, None] * np.matmul(Mp, uu[:, :, None])[:, :, 0]
                Qdot[:, :nq] += om[:, None] * dqR
                if Nm is not None:
                    Qmat += om[:, None] * np.matmul(Nm, uu[:, :, None])[:, :, 0]
                Qmat[:, nq:] += om[:, None] * qR          # surface speed Ω R(θ − φ) e_t
            QR = np.zeros((max(T, qR.shape[0]), 2 * nq))
            QR[:, :nq] = qR
            parts.append(dict(M=M, Mp=Mp, Nm=Nm, Q=Q + QR, Qdot=Qdot, Qmat=Qmat,
                              om=om if sp else None))
        Qall = np.concatenate([parts[0]["Q"], parts[1]["Q"]], axis=1)
        Qdot = np.concatenate([parts[0]["Qdot"], parts[1]["Qdot"]], axis=1)
        Qmat = np.concatenate([parts[0]["Qmat"], parts[1]["Qmat"]], axis=1)
        delta = -self._times_L(Qall, "r") - self.g0c[None, :]   # δ = −g = −(g0 + L_n Q)
        ddot = -self._times_L(Qdot, "r")
        law, ell, mu = self.law, self.ell[None, :], self.mu
        if jacobian:
            lf, ldf, ldv = law.evaluate(delta, ddot)
        else:   # force only: no derivatives
            lf = law.value(delta, ddot)
        fn = ell * lf
        Ft = None
        vs = None
        if mu > 0 or self.c_t > 0:
            vs = self._times_L(Qmat, "t")
            if mu > 0:
                sgn, dsgn = friction_direction(vs, self.v_reg)
                Ft = -mu * fn * sgn                        # −μ f_n s(v_s) (seed 2.10)
                if jacobian:
                    dft_dfn = -mu * sgn                    # ∂F_t/∂f_n; ∂F_t/∂v_s = 0 for sign
                    dft_dv = -mu * fn * dsgn if self.v_reg else None
            if self.c_t > 0:
                td, tdd, tdv = law_tangential(law, delta, vs, self.c_t)
                Ft = ell * td if Ft is None else Ft + ell * td
        if state:
            return dict(delta=delta, delta_dot=ddot, slip=vs if vs is not None else
                        np.zeros_like(fn), f_n=fn, f_t=np.zeros_like(fn) if Ft is None else Ft)
        Fhat = self._times_LT(fn, Ft)                      # L_nᵀ f_n + L_tᵀ F_t, (T, nQ)
        nqi2 = 2 * ri.nq
        f = np.concatenate([np.matmul(Fhat[:, None, :nqi2], parts[0]["M"])[:, 0],
                            np.matmul(Fhat[:, None, nqi2:], parts[1]["M"])[:, 0]], axis=1)
        if not jacobian:
            return f, None, None
        # per-pair derivative weights
        a = -ell * ldf                 # ∂f_n/∂g
        b = -ell * ldv                 # ∂f_n/∂ġ
        has_t = mu > 0 or self.c_t > 0
        Ftg = Ftgd = e = None          # ∂F_t/∂g, ∂F_t/∂ġ, ∂F_t/∂v_s (None: identically 0)
        if mu > 0:
            Ftg, Ftgd, e = dft_dfn * a, dft_dfn * b, dft_dv
        if self.c_t > 0:
            Ftg = -ell * tdd if Ftg is None else Ftg - ell * tdd   # ∂/∂g = −∂/∂δ
            e = ell * tdv if e is None else e + ell * tdv
        if self.coaxial:
            return (f, *self._jacobian_coaxial(parts, a, b, Ftg, Ftgd, e, has_t, want_rates, T,
                                               out))
        zero = np.zeros_like(fn)
        Ftg, Ftgd, e = (zero if x is None else x for x in (Ftg, Ftgd, e))
        Gpos = self._gram_nn(a) + (self._gram_tn(Ftg) if has_t else 0.0)
        Grate = self._gram_nn(b) + (self._gram_tn(Ftgd) if has_t else 0.0)
        Gmat = self._gram_tt(e) if has_t else None
        Mfull = self._blockdiag(parts[0]["M"], parts[1]["M"], T)
        MT = np.ascontiguousarray(np.swapaxes(Mfull, 1, 2))  # BLAS path of matmul
        Gv = Grate if Gmat is None else Grate + Gmat
        Jv = MT @ Gv @ Mfull
        Ju = MT @ Gpos @ Mfull
        if want_rates and any(pp["Mp"] is not None for pp in parts):
            Mp = self._blockdiag(*(self._scaled(pp, "Mp", T) for pp in parts), T)
            Ju += MT @ Grate @ Mp
            if Gmat is not None and any(pp["Nm"] is not None for pp in parts):
                Nm = self._blockdiag(*(self._scaled(pp, "Nm", T) for pp in parts), T)
                Ju += MT @ Gmat @ Nm
        return f, Ju, Jv

    def _jacobian_coaxial(self, parts, a, b, Ftg, Ftgd, e, has_t, want_rates, T, out):
        """∂f/∂u, ∂f/∂v of coaxial rings without forming the (nQ, nQ) Grams: with
        Δ_r = [−M_i,r, M_o,r], Δ_t = [−M_i,t, M_o,t] (each ring's radial / tangential
        coefficient rows, zero-padded to the larger ring's harmonics) and K(w) = Sᵀ diag(w) S
        (one FFT per sample, :class:`fourier_ring.UniformGram`),

            ∂f/∂u = [Δ_r; Δ_t]ᵀ [K(a) Δ_r + K(b) Δ'_r ; K(F_t,g) Δ_r + K(F_t,ġ) Δ'_r + K(e) N_t]
            ∂f/∂v = [Δ_r; Δ_t]ᵀ [K(b) Δ_r ; K(F_t,ġ) Δ_r + K(e) Δ_t]

        (Δ' and N from Ω M_φ and Ω N, the rate terms of a spinning ring) — the same products
        as Mᵀ G M of the general path, on the nonzero blocks only."""
        nq = self._big.nq
        D = self._delta_maps(parts, "M", T)                       # (2, T, nq, n_loc)
        left_t = np.ascontiguousarray(np.swapaxes(np.concatenate([D[0], D[1]], axis=1), 1, 2))
        n_loc = D.shape[-1]
        # all Grams of nonzero weights from one FFT call and one matrix product
        weights = {k: w for k, w in (("a", a), ("b", b), ("tg", Ftg), ("tgd", Ftgd), ("e", e))
                   if w is not None}
        Kw = dict(zip(weights, self._kernel(np.stack(list(weights.values())))))
        Ru = np.zeros((T, 2 * nq, n_loc))
        Rv = np.zeros((T, 2 * nq, n_loc))
        Ru[:, :nq] = Kw["a"] @ D[0]
        Rv[:, :nq] = Kw["b"] @ D[0]
        if "tg" in Kw:
            Ru[:, nq:] = Kw["tg"] @ D[0]
        if "tgd" in Kw:
            Rv[:, nq:] += Kw["tgd"] @ D[0]
        if "e" in Kw:
            Rv[:, nq:] += Kw["e"] @ D[1]
        if want_rates and any(pp["Mp"] is not None for pp in parts):
            Dp = self._delta_maps(parts, "Mp", T, scaled=True)
            Ru[:, :nq] += Kw["b"] @ Dp[0]
            if "tgd" in Kw:
                Ru[:, nq:] += Kw["tgd"] @ Dp[0]
            if "e" in Kw and any(pp["Nm"] is not None for pp in parts):
                Ru[:, nq:] += Kw["e"] @ self._delta_maps(parts, "Nm", T, scaled=True)[1]
        if out is None:
            return left_t @ Ru, left_t @ Rv
        np.matmul(left_t, Ru, out=out[0])
        np.matmul(left_t, Rv, out=out[1])
        return out

    def _delta_maps(self, parts, key, T, scaled=False):
        """(Δ_r, Δ_t) stacked (2, T, nq, n_loc) from the rings' maps ``key`` ('M', 'Mp', 'Nm';
        ``scaled``: times the ring's Ω), inner ring negated, rows zero-padded to nq."""
        ri, ro = self.ring_i, self.ring_o
        n2 = 2 * ri.n
        out = np.zeros((2, T, self._big.nq, n2 + 2 * ro.n))
        for sign, part, ring, cols in ((-1.0, parts[0], ri, slice(0, n2)),
                                       (1.0, parts[1], ro, slice(n2, None))):
            X = part[key]
            if X is None:
                continue
            w = sign * (part["om"][:, None, None] if scaled else 1.0)
            q = ring.nq
            out[0, :, :q, cols] = w * X[:, :q]
            out[1, :, :q, cols] = w * X[:, q:]
        return out

    def _times_L(self, Q, kind):
        """L_n Q or L_t Q (kind 'r' / 't') for coefficient rows Q (T, nQ) -> (T, K)."""
        if self._S is None:
            return Q @ (self.Ln if kind == "r" else self.Lt).T
        sri, sti, sro, sto = self.slots
        Si, So = self._S
        qi, qo = (Q[:, sri], Q[:, sro]) if kind == "r" else (Q[:, sti], Q[:, sto])
        if self._same_S:
            return (qo - qi) @ So.T
        return qo @ So.T - qi @ Si.T

    def _times_LT(self, fn, Ft):
        """L_nᵀ f_n + L_tᵀ F_t for pair forces (T, K) -> (T, nQ) (F_t None: no tangential)."""
        if self._S is None:
            out = fn @ self.Ln
            return out if Ft is None else out + Ft @ self.Lt
        sri, sti, sro, sto = self.slots
        Si, So = self._S
        out = np.zeros((fn.shape[0], self.nQ))
        if self._same_S:
            fS = fn @ So
            out[:, sri], out[:, sro] = -fS, fS
            if Ft is not None:
                tS = Ft @ So
                out[:, sti], out[:, sto] = -tS, tS
            return out
        out[:, sri], out[:, sro] = -(fn @ Si), fn @ So
        if Ft is not None:
            out[:, sti], out[:, sto] = -(Ft @ Si), Ft @ So
        return out

    @staticmethod
    def _scaled(part, key, T):
        X = part[key]
        if X is None:
            return None
        return part["om"][:, None, None] * X

    def _blockdiag(self, A, B, T):
        ri, ro = self.ring_i, self.ring_o
        out = np.zeros((T, self.nQ, 2 * (ri.n + ro.n)))
        n2 = 2 * ri.n
        q2 = 2 * ri.nq
        if A is not None:
            out[:, :q2, :n2] = A
        if B is not None:
            out[:, q2:, n2:] = B
        return out

    # --- Gram matrices G_xy(w) = L_xᵀ diag(w) L_y, (T, nQ, nQ) ---------------------------
    def _kernel(self, w):
        """Sᵀ diag(w) S on the largest ring's harmonics (coaxial rings), by FFT."""
        if self._gram is None:
            self._gram = UniformGram(self.theta0, self.K, self._big.F)
        return self._gram(w)

    def _place(self, Kw, rows, cols):
        """Signed blocks of a coaxial Gram: rows/cols are ('r'|'t') slot kinds."""
        ri, ro = self.ring_i, self.ring_o
        T = Kw.shape[0]
        G = np.zeros((T, self.nQ, self.nQ))
        sri, sti, sro, sto = self.slots
        si = {"r": sri, "t": sti}
        so = {"r": sro, "t": sto}
        nqi, nqo = ri.nq, ro.nq
        G[:, si[rows], si[cols]] = Kw[:, :nqi, :nqi]
        G[:, si[rows], so[cols]] = -Kw[:, :nqi, :nqo]
        G[:, so[rows], si[cols]] = -Kw[:, :nqo, :nqi]
        G[:, so[rows], so[cols]] = Kw[:, :nqo, :nqo]
        return G

    def _gram_general(self, Lx, Ly, w):
        T = w.shape[0]
        out = np.empty((T, self.nQ, self.nQ))
        step = max(1, int(2 ** 22 // max(1, self.K * self.nQ)))
        for s0 in range(0, T, step):   # memory blocks of samples
            ww = w[s0:s0 + step]
            out[s0:s0 + step] = (Lx.T[None] * ww[:, None, :]) @ Ly
        return out

    def _gram_nn(self, w):
        if self.coaxial:
            return self._place(self._kernel(w), "r", "r")
        return self._gram_general(self.Ln, self.Ln, w)

    def _gram_tn(self, w):
        if self.coaxial:
            return self._place(self._kernel(w), "t", "r")
        return self._gram_general(self.Lt, self.Ln, w)

    def _gram_tt(self, w):
        if self.coaxial:
            return self._place(self._kernel(w), "t", "t")
        return self._gram_general(self.Lt, self.Lt, w)

    # --- reference ----------------------------------------------------------------------
    def force_reference(self, u, v, phase):
        """The same force by a straightforward per-sample loop (explicit interpolation matrix
        P(φ) = S(θ − φ) A built per sample, a scalar loop over the contact pairs) — an
        independent oracle for tests and the baseline of ``benchmarks/contact.py``."""
        self._require_bound()
        u, v = np.asarray(u, float), np.asarray(v, float)
        if u.ndim == 1:
            u, v = u[:, None], v[:, None]
        nt = u.shape[1]
        spins = self._spins(phase, nt)
        ri, ro = self.ring_i, self.ring_o
        law, mu, ct, vreg = self.law, self.mu, self.c_t, self.v_reg
        K = self.K
        out = np.zeros_like(u)
        ni2 = 2 * ri.n
        n, tvec = self.normal, self.tangent
        for j in range(nt):
            rings = []
            for key, ring, th, sl in (("i", ri, self.theta_inner, slice(0, ni2)),
                                      ("o", ro, self.theta_outer, slice(ni2, None))):
                phi, om = (spins[key][0][j], spins[key][1][j]) if key in spins else (0.0, 0.0)
                F = ring.F
                P = F.basis(th - phi) @ F.A                         # (K, n) per sample
                dP = -F.basis(th - phi, 1) @ F.A                    # ∂P/∂φ
                gam = ring.geo.angles + (phi if ring.inertial else 0.0)
                c, s = np.cos(gam), np.sin(gam)
                uy, uz = u[sl][0::2, j], u[sl][1::2, j]
                vy, vz = v[sl][0::2, j], v[sl][1::2, j]
                ur, ut = c * uy + s * uz, -s * uy + c * uz
                vr, vt = c * vy + s * vz, -s * vy + c * vz
                if ring.inertial:
                    dur, dut = vr + om * ut, vt - om * ur    # d/dt of the polar components
                else:
                    dur, dut = vr, vt
                R = P @ ring.geo.radii
                pur, put = P @ ur, P @ ut
                # spatial rate at a fixed point: material rate + φ̇ ∂/∂φ
                rur = P @ dur + om * (dP @ ur)
                rut = P @ dut + om * (dP @ ut)
                rR = om * (dP @ ring.geo.radii)
                # material velocity (polar): (u̇_r − Ω u_t, u̇_t + Ω (R + u_r))
                mvr = P @ dur - om * put
                mvt = P @ dut + om * (R + pur)
                er = np.stack([np.cos(th), np.sin(th)])
                et = np.stack([-np.sin(th), np.cos(th)])
                rings.append(dict(P=P, R=R, ur=pur, ut=put, rur=rur, rut=rut, rR=rR,
                                  mvr=mvr, mvt=mvt, er=er, et=et, c=c, s=s))
            fi = np.zeros((ri.n, 2))
            fo = np.zeros((ro.n, 2))
            A_, B_ = rings
            pts_i = np.zeros((K, 2))
            pts_o = np.zeros((K, 2))
            for k in range(K):
                nk, tk = n[:, k], tvec[:, k]
                Xi = ri.geo.centre + A_["R"][k] * A_["er"][:, k]
                Xo = ro.geo.centre + B_["R"][k] * B_["er"][:, k]
                Di = A_["ur"][k] * A_["er"][:, k] + A_["ut"][k] * A_["et"][:, k]
                Do = B_["ur"][k] * B_["er"][:, k] + B_["ut"][k] * B_["et"][:, k]
                g = nk @ (Xo - Xi) - float(self.params["offset"]) + nk @ (Do - Di)
                rDi = ((A_["rur"][k] + A_["rR"][k]) * A_["er"][:, k]
                       + A_["rut"][k] * A_["et"][:, k])
                rDo = ((B_["rur"][k] + B_["rR"][k]) * B_["er"][:, k]
                       + B_["rut"][k] * B_["et"][:, k])
                gd = nk @ (rDo - rDi)
                Vi = A_["mvr"][k] * A_["er"][:, k] + A_["mvt"][k] * A_["et"][:, k]
                Vo = B_["mvr"][k] * B_["er"][:, k] + B_["mvt"][k] * B_["et"][:, k]
                vs = tk @ (Vo - Vi)
                fn = float(law.evaluate(np.array(-g), np.array(-gd))[0]) * self.ell[k]
                ft = 0.0
                if mu > 0:
                    sgn = math.tanh(vs / vreg) if vreg else (math.copysign(1.0, vs)
                                                             if vs != 0 else 0.0)
                    ft -= mu * fn * sgn
                if ct > 0:
                    gate = float(law.gate(np.array(-g))[0])
                    ft -= ct * gate * vs * self.ell[k]
                Fo = fn * nk + ft * tk
                pts_o[k] = Fo
                pts_i[k] = -Fo
            for ring, d, pts, fnode in ((ri, A_, pts_i, fi), (ro, B_, pts_o, fo)):
                Fr = (pts * d["er"].T).sum(axis=1)
                Ft = (pts * d["et"].T).sum(axis=1)
                nr, ntg = d["P"].T @ Fr, d["P"].T @ Ft       # Pᵀ: point forces -> nodes
                fnode[:, 0] = d["c"] * nr - d["s"] * ntg
                fnode[:, 1] = d["s"] * nr + d["c"] * ntg
            out[:ni2, j] = fi.ravel()
            out[ni2:, j] = fo.ravel()
        return out
