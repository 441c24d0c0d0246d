"""2-node 3D Timoshenko frame element (6 DOF per node), vectorized over all beams of a model.

Local axes: x' along the element (node 1 -> node 2), y' from ``orientation`` (default global y,
or global z for elements parallel to y), z' = x' × y'. Bending in the x'y' plane (v, θz) uses
I_z and shear parameter Φ_y = 12 E I_z / (κ G A L²); the x'z' plane (w, θy, θy = −dw/dx) uses I_y.

Matrices (consistent, Friedman & Kosmatka 1993 interpolation, exact for a uniform beam):
- stiffness: the closed-form Timoshenko element (reduces to Euler–Bernoulli for Φ = 0);
- mass: translational ρA ∫NᵀN dx + rotary ρI ∫RᵀR dx (R: rotation shape functions), by 4-point
  Gauss quadrature (exact: integrands are of degree ≤ 6);
- gyroscopic (per unit spin speed, spin about the element axis = global x): ρ I_p ∫(N_θyᵀN_θz −
  N_θzᵀN_θy) dx with I_p = I_y + I_z (Nelson 1980), skew-symmetric;
- damping: C = α M + β K (``alpha`` [1/s], ``beta`` [s]).

Shear coefficient κ (Cowper 1966): hollow circle κ = 6(1+ν)(1+r²)² / [(7+6ν)(1+r²)² + (20+12ν)r²],
r = d_i/d_o (κ = 0.886 solid, ν = 0.3; the same as ROSS); rectangle κ = 10(1+ν)/(12+11ν);
general sections give ``shear_coefficient`` explicitly.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from windmill_fe.element import (AssemblyContext, BatchMatrices, ElementMatrices, Field,
                                 LinearElement, line_frames, node_dofs)
from windmill_fe.element.glyphs import Tube
from windmill_fe.model import Material

_XY = np.array([1, 5, 7, 11])  # v1, θz1, v2, θz2
_XZ = np.array([2, 4, 8, 10])  # w1, θy1, w2, θy2
_AX = np.array([0, 6])
_TO = np.array([3, 9])
_S = np.array([1.0, -1.0, 1.0, -1.0])  # (w, θy) -> (w, −θy) behaves like (v, θz)
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_XI = 0.5 * (_GAUSS_X + 1.0)
_WXI = 0.5 * _GAUSS_W


def cowper_circular(nu, ratio):
    """Cowper's shear coefficient of a hollow circular section, ratio = inner/outer diameter."""
    r2 = np.asarray(ratio, float) ** 2
    return 6 * (1 + nu) * (1 + r2) ** 2 / ((7 + 6 * nu) * (1 + r2) ** 2 + (20 + 12 * nu) * r2)


def cowper_rectangular(nu):
    """Cowper's shear coefficient of a rectangular section."""
    return 10 * (1 + nu) / (12 + 11 * nu)


def _shapes(L, Phi):
    """Timoshenko shape functions at the Gauss points: N (translation), R (rotation), shape
    (n_el, n_q, 4) for DOFs (v1, θ1, v2, θ2)."""
    x = _XI[None, :]
    L = L[:, None]
    P = Phi[:, None]
    d = 1.0 / (1.0 + P)
    N = np.stack([d * (2 * x ** 3 - 3 * x ** 2 - P * x + 1 + P),
                  L * d * (x ** 3 - (2 + P / 2) * x ** 2 + (1 + P / 2) * x),
                  d * (-2 * x ** 3 + 3 * x ** 2 + P * x),
                  L * d * (x ** 3 - (1 - P / 2) * x ** 2 - (P / 2) * x)], axis=-1)
    R = np.stack([6 * d / L * (x ** 2 - x),
                  d * (3 * x ** 2 - (4 + P) * x + 1 + P),
                  -6 * d / L * (x ** 2 - x),
                  d * (3 * x ** 2 - (2 - P) * x)], axis=-1)
    return N, R


def _integrate(A, B, L):
    """∫₀ᴸ Aᵀ B dx for shapes (n_el, n_q, 4) -> (n_el, 4, 4)."""
    return np.einsum("q,nqi,nqj->nij", _WXI, A, B) * L[:, None, None]


def _bending_stiffness(EI, L, Phi):
    """Closed-form Timoshenko bending stiffness (v, θz plane), shape (n_el, 4, 4)."""
    c = EI / (L ** 3 * (1 + Phi))
    k = np.empty((len(L), 4, 4))
    L2 = L * L
    k[:, 0] = np.stack([12 + 0 * L, 6 * L, -12 + 0 * L, 6 * L], -1)
    k[:, 1] = np.stack([6 * L, (4 + Phi) * L2, -6 * L, (2 - Phi) * L2], -1)
    k[:, 2] = np.stack([-12 + 0 * L, -6 * L, 12 + 0 * L, -6 * L], -1)
    k[:, 3] = np.stack([6 * L, (2 - Phi) * L2, -6 * L, (4 + Phi) * L2], -1)
    return c[:, None, None] * k


class TimoshenkoBeam(LinearElement):
    """2-node 3D Timoshenko beam: circular hollow, rectangular or general section."""

    type_name = "timoshenko_beam"
    summary = "2-node 3D Timoshenko frame element, 6 DOF/node, shear, rotary inertia, gyroscopics"
    fields = {
        "nodes": Field("nodes", required=True, length=2, doc="node ids [first, second]"),
        "material": Field("material", required=True, doc="material name"),
        "outer_diameter": Field("float", unit="length", check="positive",
                                doc="circular section: outer diameter [m]"),
        "inner_diameter": Field("float", unit="length", check="nonnegative", default=0.0,
                                doc="circular section: inner diameter [m] (0 = solid)"),
        "width": Field("float", unit="length", check="positive",
                       doc="rectangular section: width along local y' [m]"),
        "height": Field("float", unit="length", check="positive",
                        doc="rectangular section: height along local z' [m]"),
        "area": Field("float", check="positive", doc="general section: area A [m²]"),
        "Iy": Field("float", check="positive", doc="general section: I about y' [m⁴]"),
        "Iz": Field("float", check="positive", doc="general section: I about z' [m⁴]"),
        "J": Field("float", check="positive", doc="general section: torsion constant [m⁴]"),
        "shear_coefficient": Field("float", check="positive",
                                   doc="κ; default Cowper's value of the section"),
        "shear_deformation": Field("bool", default=True, doc="include shear (Timoshenko)"),
        "rotary_inertia": Field("bool", default=True, doc="include rotary inertia"),
        "orientation": Field("floats", length=3, default=None,
                             doc="a vector in the local x'y' plane (default global y)"),
        "alpha": Field("float", check="nonnegative", default=0.0,
                       doc="mass-proportional damping [1/s]"),
        "beta": Field("float", check="nonnegative", default=0.0,
                      doc="stiffness-proportional damping [s]"),
    }

    @property
    def nodes(self):
        return tuple(int(n) for n in self.params["nodes"])

    def dofs(self):
        n1, n2 = self.nodes
        return node_dofs(n1) + node_dofs(n2)

    def glyphs(self, coords):
        """A tube of the section along the element (general sections: the circle of area A)."""
        p = self.params
        ori = p.get("orientation")
        if p.get("outer_diameter") is not None:
            return [Tube(self.nodes, 0.5 * float(p["outer_diameter"]),
                         0.5 * float(p.get("inner_diameter") or 0.0), orientation=ori)]
        if p.get("width") is not None:
            return [Tube(self.nodes, 0.5 * float(max(p["width"], p["height"])),
                         width=float(p["width"]), height=float(p["height"]), orientation=ori)]
        return [Tube(self.nodes, float(np.sqrt(float(p["area"]) / np.pi)), orientation=ori)]

    # --- section -----------------------------------------------------------------------
    @classmethod
    def cross_check(cls, p):
        out = []
        circ = p.get("outer_diameter") is not None
        rect = p.get("width") is not None or p.get("height") is not None
        gen = any(p.get(k) is not None for k in ("area", "Iy", "Iz", "J"))
        if circ + rect + gen != 1:
            out.append(("outer_diameter", "give exactly one section: outer_diameter "
                        "(+ inner_diameter), width + height, or area + Iy + Iz + J"))
            return out
        if circ and p.get("inner_diameter", 0.0) >= p["outer_diameter"]:
            out.append(("inner_diameter", f"inner diameter {p['inner_diameter']:g} m must be "
                        f"smaller than the outer diameter {p['outer_diameter']:g} m"))
        if rect and (p.get("width") is None or p.get("height") is None):
            out.append(("width", "a rectangular section needs both width and height"))
        if gen:
            for k in ("area", "Iy", "Iz", "J"):
                if p.get(k) is None:
                    out.append((k, f"a general section needs {k}"))
        return out

    def section(self):
        """(A, Iy, Iz, J_torsion, kappa) of the section [SI]."""
        p = self.params
        mat = p["material"]
        if p.get("outer_diameter") is not None:
            do, di = p["outer_diameter"], p.get("inner_diameter") or 0.0
            A = np.pi * (do ** 2 - di ** 2) / 4
            I = np.pi * (do ** 4 - di ** 4) / 64
            kappa = cowper_circular(mat.nu, di / do)
            Iy = Iz = I
            J = 2 * I
        elif p.get("width") is not None:
            b, h = p["width"], p["height"]
            A = b * h
            Iz, Iy = h * b ** 3 / 12, b * h ** 3 / 12
            a, c = max(b, h), min(b, h)  # torsion constant, Roark's approximation
            J = a * c ** 3 * (1 / 3 - 0.21 * c / a * (1 - c ** 4 / (12 * a ** 4)))
            kappa = cowper_rectangular(mat.nu)
        else:
            A, Iy, Iz, J = p["area"], p["Iy"], p["Iz"], p["J"]
            kappa = None
        if p.get("shear_coefficient") is not None:
            kappa = p["shear_coefficient"]
        return A, Iy, Iz, J, kappa

    def check(self, ctx: AssemblyContext):
        p1, p2 = ctx.coords(self.nodes)
        L = float(np.linalg.norm(p2 - p1))
        out = []
        if not L > 0:
            out.append(("nodes", f"nodes {self.nodes[0]} and {self.nodes[1]} coincide: "
                        "the beam has zero length"))
            return out
        ref = self.params.get("orientation")
        if ref is not None:
            e1 = (p2 - p1) / L
            r = np.asarray(ref, float)
            if np.linalg.norm(r - r.dot(e1) * e1) < 1e-9 * max(np.linalg.norm(r), 1e-300):
                out.append(("orientation", "orientation vector is parallel to the beam axis"))
        if self.spool is not None and np.linalg.norm(np.cross((p2 - p1) / L, [1, 0, 0])) > 1e-9:
            out.append(("spool", "a spinning beam must lie along the spin axis x (gyroscopic "
                        "terms of beams at an angle to the spin axis are not modelled)"))
        A, Iy, Iz, J, kappa = self.section()
        if kappa is None and self.params.get("shear_deformation", True):
            out.append(("shear_coefficient", "a general section with shear deformation needs "
                        "shear_coefficient"))
        return out

    # --- matrices ----------------------------------------------------------------------
    def matrices(self, ctx: AssemblyContext) -> ElementMatrices:
        bm = self.matrices_batch([self], ctx)[0]
        return ElementMatrices(bm.dofs[0], bm.M[0], bm.C[0] if bm.C is not None else None,
                               bm.K[0], bm.G[0] if bm.G is not None else None)

    @classmethod
    def matrices_batch(cls, elements: Sequence["TimoshenkoBeam"], ctx: AssemblyContext):
        n = len(elements)
        # κ is None only for a general section without shear, where it is not used
        sec = np.array([[1.0 if v is None else v for v in e.section()] for e in elements])
        A, Iy, Iz, J, kappa = sec.T
        E = np.array([e.params["material"].E for e in elements])
        Gm = np.array([e.params["material"].G for e in elements])
        rho = np.array([e.params["material"].rho for e in elements])
        shear = np.array([bool(e.params.get("shear_deformation", True)) for e in elements])
        rotary = np.array([bool(e.params.get("rotary_inertia", True)) for e in elements], float)
        alpha = np.array([e.params.get("alpha") or 0.0 for e in elements])
        beta = np.array([e.params.get("beta") or 0.0 for e in elements])
        ids = np.array([e.nodes for e in elements])
        xyz = ctx.coords(ids.ravel()).reshape(n, 2, 3)
        ref = np.array([(0.0, 0.0, 0.0) if e.params.get("orientation") is None
                        else e.params["orientation"] for e in elements], float)
        lam, L = line_frames(xyz[:, 0], xyz[:, 1], ref)

        kGA = kappa * Gm * A
        Phi_y = np.where(shear, 12 * E * Iz / (kGA * L ** 2), 0.0)  # x'y' plane
        Phi_z = np.where(shear, 12 * E * Iy / (kGA * L ** 2), 0.0)  # x'z' plane

        K = np.zeros((n, 12, 12))
        M = np.zeros((n, 12, 12))
        G = np.zeros((n, 12, 12))
        ax = np.array([[1.0, -1.0], [-1.0, 1.0]])
        ax_m = np.array([[2.0, 1.0], [1.0, 2.0]]) / 6
        K[:, _AX[:, None], _AX] = (E * A / L)[:, None, None] * ax
        K[:, _TO[:, None], _TO] = (Gm * J / L)[:, None, None] * ax
        M[:, _AX[:, None], _AX] = (rho * A * L)[:, None, None] * ax_m
        M[:, _TO[:, None], _TO] = (rho * (Iy + Iz) * L)[:, None, None] * ax_m

        S = _S
        K[:, _XY[:, None], _XY] = _bending_stiffness(E * Iz, L, Phi_y)
        K[:, _XZ[:, None], _XZ] = S[:, None] * _bending_stiffness(E * Iy, L, Phi_z) * S
        N_y, R_y = _shapes(L, Phi_y)
        N_z, R_z = _shapes(L, Phi_z)
        M[:, _XY[:, None], _XY] = ((rho * A)[:, None, None] * _integrate(N_y, N_y, L)
                                   + (rotary * rho * Iz)[:, None, None] * _integrate(R_y, R_y, L))
        M[:, _XZ[:, None], _XZ] = S[:, None] * (
            (rho * A)[:, None, None] * _integrate(N_z, N_z, L)
            + (rotary * rho * Iy)[:, None, None] * _integrate(R_z, R_z, L)) * S
        # θz = R_y q_xy ; θy = −R_z S q_xz  ->  G[xz, xy] = −ρIp S ∫R_zᵀR_y, G[xy, xz] = −G[xz, xy]ᵀ
        cross = (rho * (Iy + Iz))[:, None, None] * _integrate(R_z, R_y, L)
        G[:, _XZ[:, None], _XY] = -S[:, None] * cross
        G[:, _XY[:, None], _XZ] = np.swapaxes(S[:, None] * cross, 1, 2)

        T = np.zeros((n, 12, 12))
        for b in range(4):
            T[:, 3 * b:3 * b + 3, 3 * b:3 * b + 3] = lam
        rot = lambda X: np.einsum("nki,nkl,nlj->nij", T, X, T, optimize=True)  # noqa: E731
        Kg, Mg = rot(K), rot(M)
        spinning = np.array([e.spool is not None for e in elements])
        Gg = rot(G) if spinning.any() else None
        C = None
        if np.any(alpha) or np.any(beta):
            C = alpha[:, None, None] * Mg + beta[:, None, None] * Kg
        dofs = [e.dofs() for e in elements]
        return [BatchMatrices(dofs, Mg, C, Kg, Gg)]

    # --- contract-test examples ----------------------------------------------------------
    @classmethod
    def contract_examples(cls):
        steel = Material("steel", E=211e9, rho=7810.0, nu=0.3)
        alu = Material("alu", E=70e9, rho=2700.0, nu=0.33, G_given=26e9)
        solid = {"material": steel, "outer_diameter": 0.05}
        return [
            # solid circular shaft spinning about x
            ({1: (0.0, 0.0, 0.0), 2: (0.1, 0.0, 0.0)}, {"nodes": [1, 2], **solid}, "rotor"),
            # hollow circular, non-spinning, Rayleigh damping
            ({1: (0.2, 0.0, 0.0), 2: (0.45, 0.0, 0.0)},
             {"nodes": [1, 2], "material": steel, "outer_diameter": 0.08,
              "inner_diameter": 0.05, "alpha": 2.0, "beta": 1e-5}, None),
            # hollow spinning (the usual rotor tube)
            ({3: (0.0, 0.0, 0.0), 7: (0.3, 0.0, 0.0)},
             {"nodes": [3, 7], "material": steel, "outer_diameter": 0.08,
              "inner_diameter": 0.06}, "rotor"),
            # rectangular along x, default orientation (y' = global y)
            ({1: (0.0, 0.0, 0.0), 2: (0.2, 0.0, 0.0)},
             {"nodes": [1, 2], "material": alu, "width": 0.03, "height": 0.01}, None),
            # rectangular spinning about x, section turned by 30 degrees about x (Iy != Iz)
            ({1: (0.0, 0.0, 0.0), 2: (0.15, 0.0, 0.0)},
             {"nodes": [1, 2], "material": steel, "width": 0.04, "height": 0.015,
              "orientation": [0.0, np.cos(np.pi / 6), np.sin(np.pi / 6)]}, "rotor"),
            # rectangular at an arbitrary orientation in space
            ({4: (0.1, -0.2, 0.3), 9: (0.35, 0.05, 0.12)},
             {"nodes": [4, 9], "material": steel, "width": 0.02, "height": 0.05,
              "orientation": [1.0, -1.0, 2.0], "beta": 2e-5}, None),
            # general section at an arbitrary orientation, explicit shear coefficient
            ({1: (-0.1, 0.4, 0.2), 2: (0.2, 0.1, -0.3)},
             {"nodes": [1, 2], "material": alu, "area": 3e-4, "Iy": 2e-8, "Iz": 5e-8,
              "J": 4e-8, "shear_coefficient": 0.6, "orientation": [0.0, 0.0, 1.0]}, None),
            # general section without shear deformation (no shear coefficient needed)
            ({1: (0.0, 0.0, 0.0), 2: (0.0, 0.0, 0.4)},
             {"nodes": [1, 2], "material": steel, "area": 1e-4, "Iy": 1e-9, "Iz": 3e-9,
              "J": 2e-9, "shear_deformation": False}, None),
            # Euler-Bernoulli beam along y (default orientation switches to global z)
            ({1: (0.0, 0.0, 0.0), 2: (0.0, 0.25, 0.0)},
             {"nodes": [1, 2], **solid, "shear_deformation": False, "rotary_inertia": False},
             None),
        ]
