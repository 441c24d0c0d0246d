"""Lumped mass and rotary inertia on one node (collets, sensors, added masses).

M = diag(m on the translational DOFs listed in ``dofs``, Ix, Iy, Iz on rx, ry, rz when given).
Non-spinning: no gyroscopic term (use ``disc`` for a spinning inertia).
"""
from __future__ import annotations

import numpy as np

from windmill_fe.element import ElementMatrices, Field, LinearElement
from windmill_fe.element.glyphs import Mass

_TRANS = ("ux", "uy", "uz")


class PointMass(LinearElement):
    type_name = "point_mass"
    summary = "lumped mass (and optional rotary inertia) on one node"
    fields = {
        "node": Field("node", required=True, doc="node id"),
        "mass": Field("float", unit="mass", check="nonnegative", required=True, doc="[kg]"),
        "dofs": Field("dofs", default=["ux", "uy", "uz"],
                      doc="translational DOFs carrying the mass (e.g. [uy, uz] for a lateral model)"),
        "Ix": Field("float", check="nonnegative", doc="inertia about x on rx [kg m²]"),
        "Iy": Field("float", check="nonnegative", doc="inertia about y on ry [kg m²]"),
        "Iz": Field("float", check="nonnegative", doc="inertia about z on rz [kg m²]"),
    }

    @classmethod
    def cross_check(cls, p):
        bad = [d for d in p.get("dofs") or () if d not in _TRANS]
        if bad:
            return [("dofs", f"a point mass acts on translational DOFs only ({', '.join(_TRANS)}); "
                     f"found {', '.join(bad)} (give rotary inertia as Ix, Iy, Iz)")]
        return []

    @property
    def nodes(self):
        return (int(self.params["node"]),)

    def glyphs(self, coords):
        return [Mass(self.nodes[0])]

    def _diag(self):
        p = self.params
        n = self.nodes[0]
        out = [((n, d), p["mass"]) for d in (p.get("dofs") or _TRANS)]
        out += [((n, r), p[k]) for r, k in (("rx", "Ix"), ("ry", "Iy"), ("rz", "Iz"))
                if p.get(k) is not None]
        return out

    def dofs(self):
        return tuple(d for d, _ in self._diag())

    def matrices(self, ctx):
        diag = self._diag()
        return ElementMatrices(tuple(d for d, _ in diag), M=np.diag([v for _, v in diag]))

    @classmethod
    def contract_examples(cls):
        return [
            ({1: (0.0, 0.0, 0.0)}, {"node": 1, "mass": 2.0}, None),  # no inertia, all 3 DOFs
            ({4: (0.3, 0.0, 0.0)}, {"node": 4, "mass": 0.5, "dofs": ["uy", "uz"]}, None),
            ({2: (0.1, 0.2, 0.0)}, {"node": 2, "mass": 1.5, "Ix": 0.01, "Iy": 0.02, "Iz": 0.03},
             None),
        ]
