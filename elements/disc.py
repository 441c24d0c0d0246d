"""Rigid disc on one node (spin axis x): mass m, polar inertia Ip, diametral inertia Id.

M = diag(m, m, m, Ip, Id, Id) on (ux, uy, uz, rx, ry, rz); gyroscopic matrix per unit spin speed
on (ry, rz): [[0, Ip], [−Ip, 0]] (angular momentum Ip Ω along the tilted axis). From geometry
and material: m = ρπw(d_o² − d_i²)/4, Ip = m(d_o² + d_i²)/8, Id = Ip/2 + m w²/12.
"""
from __future__ import annotations

import numpy as np

from windmill_fe.element import ElementMatrices, Field, LinearElement, node_dofs
from windmill_fe.element.glyphs import Disc as DiscGlyph
from windmill_fe.model import Material


class Disc(LinearElement):
    """Rigid disc from (mass, Ip, Id) or from (outer_diameter, inner_diameter, width, material)."""

    type_name = "disc"
    summary = "rigid disc on one node: mass, polar and diametral inertia, gyroscopic term"
    fields = {
        "node": Field("node", required=True, doc="node id"),
        "mass": Field("float", unit="mass", check="nonnegative", doc="mass m [kg]"),
        "Ip": Field("float", check="nonnegative", doc="polar moment of inertia [kg m²]"),
        "Id": Field("float", check="nonnegative", doc="diametral moment of inertia [kg m²]"),
        "material": Field("material", doc="material (geometry form)"),
        "outer_diameter": Field("float", unit="length", check="positive", doc="[m]"),
        "inner_diameter": Field("float", unit="length", check="nonnegative", default=0.0,
                                doc="[m]"),
        "width": Field("float", unit="length", check="positive", doc="axial width [m]"),
    }

    @property
    def nodes(self):
        return (int(self.params["node"]),)

    def dofs(self):
        return node_dofs(self.nodes[0])

    def glyphs(self, coords):
        """The disc from its geometry fields, else the solid disc with its m, Ip, Id:
        r = sqrt(2 Ip / m), w = sqrt(12 (Id − Ip/2) / m) (a steel cylinder of width r/5
        without Ip); thin discs get a visible width (4 % of r)."""
        p = self.params
        if p.get("outer_diameter") is not None:
            return [DiscGlyph(self.nodes[0], 0.5 * float(p["outer_diameter"]),
                              0.5 * float(p.get("inner_diameter") or 0.0), float(p["width"]))]
        m, Ip, Id = (float(p.get("mass") or 0.0), float(p.get("Ip") or 0.0),
                     float(p.get("Id") or 0.0))
        if m > 0 and Ip > 0:
            ro = np.sqrt(2 * Ip / m)
            w = np.sqrt(max(12 * (Id - Ip / 2) / m, 0.0))
        elif m > 0:  # a steel cylinder of width r/5
            ro = (5 * m / (7800.0 * np.pi)) ** (1 / 3)
            w = ro / 5
        else:        # no size: the viewer fits it to the shaft
            return [DiscGlyph(self.nodes[0], None)]
        return [DiscGlyph(self.nodes[0], float(ro), 0.0, float(max(w, 0.04 * ro)))]

    @classmethod
    def cross_check(cls, p):
        geo = [k for k in ("material", "outer_diameter", "width") if p.get(k) is not None]
        inert = [k for k in ("mass", "Ip", "Id") if p.get(k) is not None]
        if geo and inert:
            return [(geo[0], "give either mass, Ip, Id or the geometry (material, "
                     "outer_diameter, inner_diameter, width), not both")]
        if geo:
            missing = [k for k in ("material", "outer_diameter", "width") if p.get(k) is None]
            out = [(k, f"a disc from geometry needs {k}") for k in missing]
            if not missing and p.get("inner_diameter", 0.0) >= p["outer_diameter"]:
                out.append(("inner_diameter", "inner diameter must be smaller than the outer"))
            return out
        if p.get("mass") is None:
            return [("mass", "a disc needs mass (and Ip, Id) or its geometry")]
        return []

    def inertia(self):
        """(m [kg], Ip, Id [kg m²])."""
        p = self.params
        if p.get("mass") is not None:
            return p["mass"], p.get("Ip") or 0.0, p.get("Id") or 0.0
        do, di, w = p["outer_diameter"], p.get("inner_diameter") or 0.0, p["width"]
        m = p["material"].rho * np.pi * w * (do ** 2 - di ** 2) / 4
        Ip = m * (do ** 2 + di ** 2) / 8
        return m, Ip, Ip / 2 + m * w ** 2 / 12

    def matrices(self, ctx):
        m, Ip, Id = self.inertia()
        G = np.zeros((6, 6))
        G[4, 5], G[5, 4] = Ip, -Ip
        return ElementMatrices(self.dofs(), M=np.diag([m, m, m, Ip, Id, Id]), G=G)

    @classmethod
    def contract_examples(cls):
        steel = Material("steel", E=211e9, rho=7810.0, nu=0.3)
        return [
            # inertia form, spinning
            ({1: (0.5, 0.0, 0.0)}, {"node": 1, "mass": 12.0, "Ip": 0.3, "Id": 0.16}, "rotor"),
            # geometry form (hollow), spinning
            ({2: (0.0, 0.0, 0.0)}, {"node": 2, "material": steel, "outer_diameter": 0.3,
                                    "inner_diameter": 0.05, "width": 0.04}, "rotor"),
            # geometry form (solid, inner diameter defaulted), not spinning
            ({5: (0.1, 0.0, 0.0)}, {"node": 5, "material": steel, "outer_diameter": 0.2,
                                    "width": 0.1}, None),
        ]
